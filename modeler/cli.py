"""The ``modeler`` command: build expression models, report on them, derive
character imitation models (2D sketches, pre-filled sketches, 3D meshes),
render characters and classify expressions.  The newer commands live in
`modeler._commands`.

A thin layer over the math modules and `mimic_formats`.  Every user mistake
ends as one line on stderr and exit status 2 -- never a traceback.
"""

import argparse
import contextlib
import sys
from pathlib import Path

import numpy as np

from . import _formats
from .character import build_character
from .errors import ModelerError
from .inputs import load_inputs
from .pca import build_model

#: Inconsistency (see `modeler.character.mode_inconsistency`) above which a
#: mode's two sketches are reported as not mirror images about the mean.
INCONSISTENCY_WARNING = 0.25


def _parser():
    p = argparse.ArgumentParser(
        prog="modeler",
        description="Expression models (Cao & Guo, section 3.1) and character imitation models (section 3.3).",
    )
    sub = p.add_subparsers(dest="command", metavar="COMMAND")
    sub.required = True

    b = sub.add_parser(
        "build",
        help="build an expression model from samples",
        description="Align the samples to their mean, run PCA and keep the "
        "modes that hold --variance of the total (or --modes).",
    )
    b.add_argument(
        "inputs",
        nargs="+",
        metavar="INPUT",
        help="sample set JSON, folder of .pts files, mimic track CSV, or dlib reference track (*.ref68.csv)",
    )
    b.add_argument(
        "--scheme",
        metavar="NAME",
        help="landmark scheme: built-in name or scheme file (default: the inputs' own, else paper38)",
    )
    g = b.add_mutually_exclusive_group()
    g.add_argument("--variance", type=float, default=0.97, help="fraction of the variance to keep (default 0.97)")
    g.add_argument("--modes", type=int, metavar="M", help="keep exactly M modes")
    b.add_argument(
        "--accepted-only",
        action="store_true",
        help="from sample sets take 'accepted' samples only, not 'corrected' ones",
    )
    b.add_argument(
        "--max-per-input",
        type=int,
        metavar="N",
        help="at most N shapes from each input, evenly spaced, so that one long video does not outweigh the others",
    )
    b.add_argument("-o", "--output", required=True, metavar="MODEL.npz")
    b.add_argument("-q", "--quiet", action="store_true", help="no progress on stderr")

    r = sub.add_parser(
        "report",
        help="variance table, scree plot and eigen-expression sheet",
        description="Write variance.md, scree.png, modes.png and index.md; "
        "with --samples also the worst-explained samples.",
    )
    r.add_argument("model", metavar="MODEL")
    r.add_argument("-o", "--output", required=True, metavar="DIR")
    r.add_argument("--samples", nargs="+", metavar="INPUT", help="score these inputs (as for build) against the model")
    r.add_argument("--accepted-only", action="store_true")
    r.add_argument("--worst", type=int, default=8, metavar="K", help="how many worst samples to show (default 8)")
    r.add_argument("-q", "--quiet", action="store_true")

    c = sub.add_parser(
        "character",
        help="derive a character's imitation model",
        description="Read a character whose 2m+1 sketches are drawn, derive "
        "the imitation model (eq. 11-12) and write the character "
        "with its 'imitation' block filled.",
    )
    c.add_argument("sketches", metavar="SKETCHES.json")
    c.add_argument("--model", required=True, metavar="MODEL.npz")
    c.add_argument("-o", "--output", required=True, metavar="CHARACTER.json")
    c.add_argument(
        "--asymmetric",
        action="store_true",
        help="model +i and -i halves separately, so the character passes through all three sketches of each mode",
    )

    f = sub.add_parser(
        "prefill",
        help="pre-fill a character's 2m sketches from its mean",
        description="Carry every eigen-expression of the face model over to "
        "the character's mean sketch with a thin-plate spline "
        "warp, write the 2m+1 sketches and build the imitation "
        "model.  The input is a character file whose 'mean' "
        "sketch is drawn (other slots, if any, are replaced).",
    )
    f.add_argument("mean_sketch", metavar="MEAN_SKETCH.json")
    f.add_argument("--model", required=True, metavar="MODEL.npz")
    f.add_argument(
        "--correspondence",
        metavar="FILE.json",
        help='{"pairs": [[character_landmark, face_point], ...]} '
        "(default: landmarks named like face points, else a "
        "bounding-box fit)",
    )
    f.add_argument("-o", "--output", required=True, metavar="CHARACTER.json")

    t = sub.add_parser(
        "character3d",
        help="a 3D (mesh) character and its imitation model",
        description="Read a mean mesh and its 2m targets plus<k>.<ext>, "
        "minus<k>.<ext> (k = 1..m; OBJ, PLY, GLB, glTF, STL, OFF; "
        "same vertices in the same order), or pre-fill the "
        "targets from the face model without --targets, and "
        "write a dims = 3 character.",
    )
    t.add_argument("mean_mesh", metavar="MEAN_MESH")
    t.add_argument("--targets", metavar="DIR", help="folder of plus1.obj, minus1.obj, ... plusM, minusM")
    t.add_argument("--model", required=True, metavar="MODEL.npz")
    t.add_argument(
        "--correspondence",
        metavar="FILE.json",
        help="pre-filling only: pairs of vertex names 'v<index>' "
        "and face points (default: bounding-box fit of the "
        "mesh's x, y)",
    )
    t.add_argument("--canvas", default="640x480", metavar="WxH", help="render viewport (default 640x480)")
    t.add_argument("--name", help="character name (default: the mesh's stem)")
    t.add_argument("-o", "--output", required=True, metavar="CHARACTER.json")

    d = sub.add_parser(
        "render",
        help="draw a character: slot sheet, or frames from a track",
        description="Without --track: a PNG sheet of the 2m+1 slots.  With "
        "--track: one frame per track row, driven by its e "
        "columns (lost rows greyed), as PNGs in the folder OUT "
        "or an MP4 when OUT ends in .mp4.",
    )
    d.add_argument("character", metavar="CHARACTER.json")
    d.add_argument("--track", metavar="TRACK.csv")
    d.add_argument(
        "--model", metavar="MODEL.npz", help="take the face eigenvalues from this model instead of the character's copy"
    )
    d.add_argument("--fps", type=float, help="MP4 frame rate (default: from the track's timestamps, else 25)")
    d.add_argument("-o", "--output", required=True, metavar="OUT")

    k = sub.add_parser(
        "classify",
        help="expression classes: nearest class mean in e / sigma",
        description="Project labelled samples into expression space, fit a "
        "nearest-class-mean classifier (Mahalanobis metric of the "
        "model) and report its stratified k-fold accuracy and "
        "the chance level.",
    )
    k.add_argument(
        "train",
        metavar="TRAIN",
        help="sample set JSON (labels keyed by sample id), .pts "
        "folder, reference track, or mimic track CSV (labels "
        "keyed by frame)",
    )
    k.add_argument("--labels", required=True, metavar="LABELS.json")
    k.add_argument(
        "--model",
        metavar="MODEL.npz",
        help="project the points with this model (needed except for a track with e columns)",
    )
    k.add_argument("--folds", type=int, default=5, metavar="K", help="cross-validation folds (default 5)")
    k.add_argument("-o", "--output", metavar="CLASSIFIER.json")
    fm = sub.add_parser(
        "fit-map",
        help="learn the map from face-mesh vertices to the 68 iBUG points",
        description="Learn the landmark map of the person-independent fit (SPEC "
        "'landmark map'): each iBUG point a weighted sum of a few "
        "mesh vertices, from faces whose points are known.",
    )
    fm.add_argument("--table", action="store_true", help="write the published one-to-one table instead (no training)")
    fm.add_argument("--mesh", metavar="DIR", help="folder of 468-point .pts files (tracker fit --mesh-out)")
    fm.add_argument("--points", metavar="DIR", help="folder of 68-point .pts files of the same faces, same names")
    fm.add_argument("--neighbours", type=int, default=16, metavar="K", help="vertices per point (default 16)")
    fm.add_argument("--ridge", type=float, default=1e-3, help="pull towards the published table (default 1e-3)")
    fm.add_argument("-o", "--output", required=True, metavar="FIT.npz")
    return p


def _check_output(path):
    """Refuse an output whose folder is missing before any work is done."""
    parent = Path(path).resolve().parent
    if not parent.is_dir():
        raise ModelerError(f"{path}: folder {parent} does not exist")
    if Path(path).is_dir():
        raise ModelerError(f"{path}: is a folder, expected a file name")


def _cmd_build(args, out, err):
    _check_output(args.output)
    if args.modes is None and not 0 < args.variance <= 1:
        raise ModelerError(f"--variance: must be in (0, 1], found {args.variance}")
    if args.modes is not None and args.modes < 1:
        raise ModelerError(f"--modes: must be >= 1, found {args.modes}")
    progress = None if args.quiet else err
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


def _cmd_report(args, out, err):
    from .report import write_report

    read = _formats.get("read_expression_model")
    model = read(args.model)
    samples = None
    if args.samples:
        samples = load_inputs(
            args.samples,
            scheme=model.scheme,
            accepted_only=args.accepted_only,
            progress_stream=None if args.quiet else err,
        )
    files = write_report(model, args.output, model.scheme, samples, model_name=Path(args.model).name, count=args.worst)
    print(f"{args.output}: " + ", ".join(files), file=out)
    return 0


def _slot_shapes(character, m):
    """x⁰, x⁺ (m, l, d) and x⁻ from the character's slot-named sketches."""
    by_slot = {}
    for i, s in enumerate(character.sketches):
        by_slot.setdefault(s.slot, []).append(i)
    want = ["mean"] + [f"{sgn}{k}" for k in range(1, m + 1) for sgn in "+-"]
    missing = [w for w in want if w not in by_slot]
    extra = sorted(set(by_slot) - set(want))
    if len(character.sketches) != 2 * m + 1 or missing or extra:
        raise ModelerError(
            f"sketches: the model has m = {m} modes, so 2m+1 = {2 * m + 1} "
            f"sketches are needed (slots mean, +1, -1, … +{m}, -{m}); found "
            f"{len(character.sketches)}"
            + (f", missing {', '.join(missing)}" if missing else "")
            + (f", unexpected {', '.join(extra)}" if extra else "")
        )
    get = lambda slot: np.asarray(character.sketches[by_slot[slot][0]].landmarks, dtype=np.float64)
    x0 = get("mean")
    xp = np.stack([get(f"+{k}") for k in range(1, m + 1)])
    xm = np.stack([get(f"-{k}") for k in range(1, m + 1)])
    return x0, xp, xm


def _rel_path(target, output):
    """`target` relative to `output`'s folder when below it, else absolute."""
    out_dir = Path(output).resolve().parent
    path = Path(target).resolve()
    try:
        return str(path.relative_to(out_dir))
    except ValueError:
        return str(path)


def _model_ref(model, model_path, output):
    """Point a character at the model it pairs with: readers check the
    eigenvalues, and the imitation divides by their square roots."""
    ModelRef = _formats.get("ModelRef")
    return ModelRef(
        path=_rel_path(model_path, output),
        m=model.m,
        scheme=model.scheme.name,
        eigenvalues=np.asarray(model.eigenvalues),
    )


def _mf_imitation(im):
    MfImitation = _formats.get("Imitation")
    return MfImitation(
        mean=im.mean, modes=im.modes, sigma=im.sigma, modes_negative=im.modes_negative, sigma_negative=im.sigma_negative
    )


def _cmd_character(args, out, err):
    _check_output(args.output)
    read_character = _formats.get("read_character")
    write_character = _formats.get("write_character")
    character = read_character(args.sketches)
    model = _formats.get("read_expression_model")(args.model)
    ref = character.model
    if ref is not None and int(ref.m) != model.m:
        raise ModelerError(
            f"{args.sketches}: drawn against a model with m = {ref.m}, but {args.model} has m = {model.m}"
        )
    if ref is not None and ref.eigenvalues is not None and len(ref.eigenvalues):
        if not np.allclose(ref.eigenvalues, model.eigenvalues, rtol=1e-6):
            print(
                f"modeler: warning: {args.sketches} names eigenvalues that "
                f"differ from {args.model}'s: drawn against another model?",
                file=err,
            )
    x0, xp, xm = _slot_shapes(character, model.m)
    im = build_character(x0, xp, xm, asymmetric=args.asymmetric)
    for i, (c, s) in enumerate(zip(im.inconsistency, im.sigma)):
        if s == 0:
            print(
                f"modeler: warning: mode {i + 1}: sketches +{i + 1} and "
                f"-{i + 1} are the same; the character will not move for "
                f"this mode",
                file=err,
            )
        elif c > INCONSISTENCY_WARNING and not args.asymmetric:
            print(
                f"modeler: warning: mode {i + 1}: sketches +{i + 1} and "
                f"-{i + 1} are not mirror images about the mean "
                f"(inconsistency {c:.2f}); the symmetric model passes "
                f"through neither; consider --asymmetric",
                file=err,
            )
    character.model = _model_ref(model, args.model, args.output)
    character.imitation = _mf_imitation(im)
    write_character(args.output, character)
    kind = "asymmetric" if args.asymmetric else "symmetric"
    print(
        f"{args.output}: {kind} imitation model, m = {im.m}, "
        f"{x0.shape[0]} landmarks, sigma = " + " ".join(f"{s:.3g}" for s in im.sigma),
        file=out,
    )
    return 0


def main(argv=None, out=None, err=None):
    """Run the command line; return the exit status (0 ok, 2 user error)."""
    out = sys.stdout if out is None else out
    err = sys.stderr if err is None else err
    parser = _parser()
    try:
        # argparse prints usage and its one-line error itself; send it to err.
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(out):
            args = parser.parse_args(argv)
    except SystemExit as exc:
        return int(exc.code or 0)
    fmt_error = _formats.format_error()
    try:
        from . import _commands

        return {
            "build": _cmd_build,
            "report": _cmd_report,
            "character": _cmd_character,
            "prefill": _commands.cmd_prefill,
            "character3d": _commands.cmd_character3d,
            "render": _commands.cmd_render,
            "classify": _commands.cmd_classify,
            "fit-map": _commands.cmd_fit_map,
        }[args.command](args, out, err)
    except (ModelerError, fmt_error) as exc:
        print(f"modeler: error: {exc}", file=err)
        return 2
    except OSError as exc:
        name = exc.filename or ""
        print(f"modeler: error: {name + ': ' if name else ''}{exc.strerror or exc}", file=err)
        return 2
    except KeyboardInterrupt:
        print("modeler: interrupted", file=err)
        return 130


if __name__ == "__main__":
    sys.exit(main())
