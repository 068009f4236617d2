"""The model commands: ``build`` (the expression model from curated samples,
PCA of the aligned shapes) and ``report``.

Each ``cmd_*`` takes the parsed arguments and the two output streams, returns
the exit status, and raises `ModelerError` (or a `mimic_formats.FormatError`)
for bad input; `modeler.cli.main` turns those into one line and exit 2.
"""

from pathlib import Path

from . import _formats
from ._files import _check_output
from .errors import ModelerError
from .inputs import load_inputs
from .pca import build_model

#: Fewer samples than this per kept mode and `modeler build` warns: the
#: later modes are then mostly the noise of the few samples.
SAMPLES_PER_MODE = 10


def _warn_few_samples(n, m, err):
    if n < SAMPLES_PER_MODE * m:
        print(
            f"modeler: warning: {n} samples for m = {m} modes, fewer than "
            f"{SAMPLES_PER_MODE} per mode ({SAMPLES_PER_MODE * m} wanted): the "
            f"modes are not reliable; add samples or keep fewer modes (--modes)",
            file=err,
        )


def _progress_stream(args, err):
    """Where to count progress: a terminal only (a log or a pipe gets the
    results and the warnings, not counters), and not with --quiet."""
    if getattr(args, "quiet", False) or not getattr(err, "isatty", lambda: False)():
        return None
    return err


def cmd_build(args, out, err):
    _check_output(args.output)
    if args.modes is None and not 0 < args.variance <= 1:
        raise ModelerError(f"--variance: must be in (0, 1], found {args.variance}")
    if args.modes is not None and args.modes < 1:
        raise ModelerError(f"--modes: must be >= 1, found {args.modes}")
    progress = _progress_stream(args, err)
    if args.max_per_input is not None and args.max_per_input < 2:
        raise ModelerError(f"--max-per-input: must be >= 2, found {args.max_per_input}")
    data = load_inputs(
        args.inputs,
        scheme=args.scheme,
        accepted_only=args.accepted_only,
        progress_stream=progress,
        max_per_input=args.max_per_input,
    )
    if progress is not None:
        print(f"aligning and analysing {len(data)} samples", file=err, flush=True)
    model = build_model(data.points, variance=args.variance, modes=args.modes, sample_ids=data.ids)
    _warn_few_samples(len(data), model.m, err)
    write = _formats.get("write_expression_model")
    MfModel = _formats.get("ExpressionModel")
    write(
        args.output,
        MfModel(
            scheme=data.scheme,
            mean=model.mean,
            eigen_expressions=model.eigen_expressions,
            eigenvalues=model.eigenvalues,
            eigenvalues_all=model.eigenvalues_all,
            variance_explained=model.variance_explained,
            weights=model.weights,
            sample_count=model.sample_count,
            sample_ids=model.sample_ids,
        ),
    )
    per_input = ", ".join(f"{Path(p).name}: {n}" for p, n in data.counts.items())
    print(
        f"{args.output}: {len(data)} samples ({per_input}), scheme "
        f"{data.scheme.name} ({data.scheme.n} points), m = {model.m} modes "
        f"holding {100 * model.variance_explained:.2f}% of the variance",
        file=out,
    )
    top = ", ".join(f"{100 * x:.1f}" for x in model.eigenvalues[:5] / model.eigenvalues_all.sum())
    print(f"  first modes' share of the variance (%): {top}", file=out)
    return 0


def cmd_report(args, out, err):
    from .report import write_report

    read = _formats.get("read_expression_model")
    model = read(args.model)
    samples = None
    if args.samples:
        samples = load_inputs(
            args.samples,
            scheme=model.scheme,
            accepted_only=args.accepted_only,
            progress_stream=_progress_stream(args, err),
        )
    files = write_report(model, args.output, model.scheme, samples, model_name=Path(args.model).name, count=args.worst)
    print(f"{args.output}: " + ", ".join(files), file=out)
    return 0
