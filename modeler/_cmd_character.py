"""The character commands: ``character`` (the imitation model from a
character's sketches, eq. 11-12), ``prefill`` (sketches pre-filled from the
mean), ``character3d`` (a mesh and its targets) and ``render``.

Each ``cmd_*`` takes the parsed arguments and the two output streams, returns
the exit status, and raises `ModelerError` (or a `mimic_formats.FormatError`)
for bad input; `modeler.cli.main` turns those into one line and exit 2.
"""

import re
from pathlib import Path

import numpy as np

from . import _formats
from ._files import _check_output, _mf_imitation, _model_ref, _read_model
from .character import build_character
from .errors import ModelerError

#: Inconsistency (see `modeler.character.mode_inconsistency`) above which a
#: mode's two sketches are reported as not mirror images about the mean.
INCONSISTENCY_WARNING = 0.25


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


def cmd_character(args, out, err):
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


def cmd_prefill(args, out, err):
    """``modeler prefill``: the 2m sketches from the mean one (see `modeler.prefill`)."""
    from .prefill import prefill_sketches, read_correspondence, resolve_correspondence

    _check_output(args.output)
    read_character = _formats.get("read_character")
    Sketch = _formats.get("Sketch")
    character = read_character(args.mean_sketch)
    if character.dims != 2:
        raise ModelerError(f"{args.mean_sketch}: is a 3D character (dims = 3); use 'modeler character3d'")
    try:
        mean = character.sketch("mean")
    except KeyError:
        raise ModelerError(f"{args.mean_sketch}: has no 'mean' sketch") from None
    model = _read_model(args.model)
    if model.m == 0:
        raise ModelerError(f"{args.model}: has no modes (m = 0)")
    pairs = None
    if args.correspondence:
        pairs = read_correspondence(args.correspondence)
    corr = resolve_correspondence(character.landmarks, model.scheme.point_names, pairs, source=str(args.correspondence))
    x0 = np.asarray(mean.landmarks, dtype=np.float64)
    xp, xm = prefill_sketches(x0, model.mean, model.eigen_expressions, np.sqrt(model.eigenvalues), corr)
    drawn = [s.slot for s in character.sketches if s.slot != "mean" and not np.allclose(s.landmarks, x0)]
    if drawn:
        print(
            f"modeler: warning: {args.mean_sketch}: sketches "
            f"{', '.join(drawn)} differ from the mean and are replaced by "
            f"pre-filled ones",
            file=err,
        )
    sketches = [Sketch("mean", x0, mean.background)]
    for i in range(model.m):
        sketches += [Sketch(f"+{i + 1}", xp[i]), Sketch(f"-{i + 1}", xm[i])]
    # The pre-filled sketches are already free of in-plane pose about x0
    # (see modeler.prefill), so no further alignment: the imitation then
    # passes through them exactly.
    im = build_character(x0, xp, xm, align=False)
    character.sketches = sketches
    character.model = _model_ref(model, args.model, args.output)
    character.imitation = _mf_imitation(im)
    _formats.get("write_character")(args.output, character)
    print(
        f"{args.output}: {2 * model.m} sketches pre-filled from "
        f"{Path(args.model).name} (m = {model.m}, {len(x0)} landmarks); "
        f"{corr.note}; imitation model built, sigma = " + " ".join(f"{s:.3g}" for s in im.sigma),
        file=out,
    )
    return 0


def _canvas_size(text):
    mt = re.fullmatch(r"\s*(\d+(?:\.\d*)?)\s*[xX]\s*(\d+(?:\.\d*)?)\s*", text)
    if not mt or float(mt.group(1)) <= 0 or float(mt.group(2)) <= 0:
        raise ModelerError(f"--canvas: expected WIDTHxHEIGHT, e.g. 640x480; found '{text}'")
    return float(mt.group(1)), float(mt.group(2))


def cmd_character3d(args, out, err):
    """``modeler character3d``: a dims = 3 character from a mesh (see `modeler.mesh3d`)."""
    from .mesh3d import (
        MAX_VERTICES,
        decimate_mesh,
        load_mesh,
        load_targets,
        prefill_mesh,
    )
    from .prefill import read_correspondence, resolve_correspondence

    _check_output(args.output)
    canvas = _canvas_size(args.canvas)
    model = _read_model(args.model)
    verts, faces = load_mesh(args.mean_mesh)
    if len(verts) > MAX_VERTICES:
        if args.targets:
            raise ModelerError(
                f"{args.mean_mesh}: has {len(verts)} vertices, more than "
                f"{MAX_VERTICES}; decimating would break its targets' vertex "
                f"order, so decimate the mean and the targets together in "
                f"your modelling tool first"
            )
        n0 = len(verts)
        verts, faces = decimate_mesh(verts, faces, MAX_VERTICES)
        print(
            f"modeler: note: {args.mean_mesh}: {n0} vertices decimated to {len(verts)} (limit {MAX_VERTICES})", file=err
        )
    names = [f"v{i}" for i in range(len(verts))]
    if args.targets:
        if args.correspondence:
            print("modeler: warning: --correspondence is only used without --targets; ignored", file=err)
        xp, xm, extra = load_targets(args.targets, model.m, len(verts))
        if extra:
            print(
                f"modeler: warning: {args.targets}: {', '.join(extra)} are "
                f"beyond the model's m = {model.m} modes; ignored",
                file=err,
            )
        how = f"targets from {args.targets}"
    else:
        pairs = read_correspondence(args.correspondence) if args.correspondence else None
        corr = resolve_correspondence(names, model.scheme.point_names, pairs, source=str(args.correspondence))
        xp, xm = prefill_mesh(verts, model.mean, model.eigen_expressions, np.sqrt(model.eigenvalues), corr)
        how = f"targets pre-filled from {Path(args.model).name} ({corr.note})"
    im = build_character(verts, xp, xm)
    Sketch = _formats.get("Sketch")
    sketches = [Sketch("mean", verts)]
    for i in range(model.m):
        sketches += [Sketch(f"+{i + 1}", xp[i]), Sketch(f"-{i + 1}", xm[i])]
    Character = _formats.get("Character")
    character = Character(
        name=args.name or Path(args.mean_mesh).stem,
        dims=3,
        canvas=canvas,
        model=_model_ref(model, args.model, args.output),
        landmarks=names,
        strokes=[],
        sketches=sketches,
        mesh=faces,
        imitation=_mf_imitation(im),
    )
    _formats.get("write_character")(args.output, character)
    for i, s in enumerate(im.sigma):
        if s == 0:
            print(
                f"modeler: warning: mode {i + 1}: targets plus{i + 1} and "
                f"minus{i + 1} are the same; the character will not move "
                f"for this mode",
                file=err,
            )
    print(
        f"{args.output}: 3D character, {len(verts)} vertices, {len(faces)} "
        f"triangles, m = {model.m}; {how}; sigma = " + " ".join(f"{s:.3g}" for s in im.sigma),
        file=out,
    )
    return 0


def _fps(timestamps):
    t = np.asarray(timestamps, dtype=np.float64)
    dt = np.diff(t[np.isfinite(t)])
    dt = dt[dt > 0]
    return float(1.0 / np.median(dt)) if len(dt) else 25.0


def cmd_render(args, out, err):
    """``modeler render``: a slot sheet, or frames driven by a track (see `modeler.render`)."""
    from .render import render_sheet, render_track

    character = _formats.get("read_character")(args.character)
    if character.dims == 3 and character.mesh is None:
        raise ModelerError(f"{args.character}: 3D character without a mesh")
    eigen = None
    if args.model:
        model = _read_model(args.model)
        if model.m != character.model.m:
            raise ModelerError(f"{args.model}: has m = {model.m}, the character was made for m = {character.model.m}")
        if not np.allclose(model.eigenvalues, character.model.eigenvalues, rtol=1e-6):
            print(
                f"modeler: warning: {args.model}'s eigenvalues differ from "
                f"those {args.character} names; using {args.model}'s",
                file=err,
            )
        eigen = model.eigenvalues
    if args.track is None:
        if not str(args.output).lower().endswith(".png"):
            raise ModelerError(f"{args.output}: without --track the output is a PNG sheet; give a name ending in .png")
        _check_output(args.output)
        h, w = render_sheet(character, args.output)
        print(f"{args.output}: sheet of {len(character.sketches)} sketches, {w}x{h} pixels", file=out)
        return 0
    track = _formats.get("read_track")(args.track)
    if track.m == 0 or track.e is None:
        raise ModelerError(f"{args.track}: has no expression columns (tracked without a model; m = 0)")
    if track.m != character.model.m:
        raise ModelerError(
            f"{args.track}: has m = {track.m} expression columns, the character was made for m = {character.model.m}"
        )
    if character.imitation is None:
        raise ModelerError(
            f"{args.character}: has no imitation model (run 'modeler character' or 'modeler prefill' first)"
        )
    outp = Path(args.output)
    if outp.suffix.lower() in (".png", ".jpg", ".jpeg", ".gif", ".avi", ".mov"):
        raise ModelerError(f"{args.output}: with --track the output is a folder of PNG frames or a file ending in .mp4")
    if outp.suffix.lower() == ".mp4":
        _check_output(outp)
    else:
        if outp.exists() and not outp.is_dir():
            raise ModelerError(
                f"{args.output}: exists and is not a folder (frames go into a folder; or end it in .mp4)"
            )
        if not outp.resolve().parent.is_dir():
            raise ModelerError(f"{args.output}: folder {outp.resolve().parent} does not exist")
    if args.fps is not None and not args.fps > 0:
        raise ModelerError(f"--fps: must be > 0, found {args.fps}")
    fps = args.fps or _fps(track.timestamp)
    n = render_track(character, track.e, outp, success=track.success, pose=track.pose, eigenvalues=eigen, fps=fps)
    lost = int(np.sum(~np.asarray(track.success, dtype=bool)))
    what = f"MP4 at {fps:.3g} fps" if outp.suffix.lower() == ".mp4" else "PNG frames"
    print(
        f"{args.output}: {n} frames ({what}; {lost} lost rows faded"
        + ("; the head's pose from the pose columns" if track.pose is not None else "")
        + ")",
        file=out,
    )
    return 0
