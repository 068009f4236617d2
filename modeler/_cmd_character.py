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
from ._files import _check_output, _keep_backup, _mf_imitation, _model_ref, _read_model, _same_file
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


def _static_modes(im):
    """1-based modes for which the character does not move at all (σ = 0, and
    in an asymmetric model σ⁻ = 0 too)."""
    neg = im.sigma_negative if im.sigma_negative is not None else np.zeros_like(im.sigma)
    return [i + 1 for i, (s, sn) in enumerate(zip(im.sigma, neg)) if s == 0 and sn == 0]


def _warn_modes(im, static, asymmetric, err):
    for i, c in enumerate(im.inconsistency):
        k = i + 1
        if k in static:
            print(
                f"modeler: warning: mode {k}: sketches +{k} and -{k} are the same "
                f"as the mean; the character will not move for this mode",
                file=err,
            )
        elif c > INCONSISTENCY_WARNING and not asymmetric:
            print(
                f"modeler: warning: mode {k}: sketches +{k} and "
                f"-{k} are not mirror images about the mean "
                f"(inconsistency {c:.2f}); the symmetric model passes "
                f"through neither; consider --asymmetric",
                file=err,
            )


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
    static = _static_modes(im)
    if static and not args.allow_static:
        # A character that ignores a mode imitates nothing of it, silently; the
        # usual cause is slots still holding copies of the mean.
        raise ModelerError(
            f"{args.sketches}: the character does not move for "
            f"{'mode' if len(static) == 1 else 'modes'} {', '.join(map(str, static))} "
            f"(sketches +k and -k equal the mean): draw them, pre-fill them with "
            f"'modeler prefill', or pass --allow-static"
        )
    _warn_modes(im, static, args.asymmetric, err)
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


def _prefill_correspondence(args, character, model):
    """The pairs pre-filling uses: the --correspondence file, else the
    character's own ties, else equal names, else the bounding box."""
    from .prefill import read_correspondence, resolve_correspondence

    names = model.scheme.point_names
    if args.correspondence:
        pairs = read_correspondence(args.correspondence)
        return resolve_correspondence(character.landmarks, names, pairs, source=str(args.correspondence))
    own = getattr(character, "correspondence", None)
    if own:
        corr = resolve_correspondence(
            character.landmarks, names, list(own), source=f"{args.mean_sketch}: correspondence"
        )
        corr.note = f"correspondence from the character's own ties: {len(own)} pairs"
        return corr
    return resolve_correspondence(character.landmarks, names, None)


def _merge_prefilled(character, xp, xm, m, replace_edited, source):
    """The 2m+1 sketches after pre-filling, and which slots were kept and
    which edited ones replaced.

    A slot a person edited (`Character.is_edited`) is kept unless
    `replace_edited`; every slot filled here is marked ``edited = False``.
    """
    Sketch = _formats.get("Sketch")
    wanted = {f"{sgn}{k + 1}": (xp if sgn == "+" else xm)[k] for k in range(m) for sgn in "+-"}
    dropped = [s.slot for s in character.sketches if s.slot != "mean" and s.slot not in wanted]
    dropped_edited = [slot for slot in dropped if character.is_edited(slot)]
    if dropped_edited and not replace_edited:
        raise ModelerError(
            f"{source}: sketches {', '.join(dropped_edited)} are edited by hand and "
            f"the model has m = {m} modes, so they would be dropped; pass "
            f"--replace-edited to drop them"
        )
    old = {s.slot: s for s in character.sketches}
    sketches, kept, replaced = [old["mean"]], [], []
    for slot, shape in wanted.items():
        prev = old.get(slot)
        if prev is not None and character.is_edited(slot):
            if not replace_edited:
                sketches.append(prev)
                kept.append(slot)
                continue
            replaced.append(slot)
        bg = prev.background if prev is not None else None
        sketches.append(Sketch(slot, shape, bg, False))
    return sketches, kept, replaced + dropped_edited


def cmd_prefill(args, out, err):
    """``modeler prefill``: the 2m sketches from the mean one (see `modeler.prefill`).

    Only slots nobody edited are filled, unless --replace-edited; a run whose
    output is its input keeps a backup of the input first.
    """
    from .prefill import prefill_sketches

    _check_output(args.output)
    read_character = _formats.get("read_character")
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
    corr = _prefill_correspondence(args, character, model)
    x0 = np.asarray(mean.landmarks, dtype=np.float64)
    xp, xm = prefill_sketches(x0, model.mean, model.eigen_expressions, np.sqrt(model.eigenvalues), corr)
    sketches, kept, replaced = _merge_prefilled(character, xp, xm, model.m, args.replace_edited, args.mean_sketch)
    character.sketches = sketches
    by_slot = {s.slot: np.asarray(s.landmarks, dtype=np.float64) for s in sketches}
    xp_all = np.stack([by_slot[f"+{k}"] for k in range(1, model.m + 1)])
    xm_all = np.stack([by_slot[f"-{k}"] for k in range(1, model.m + 1)])
    # Pre-filled sketches are already free of in-plane pose about x0 (see
    # modeler.prefill), so without hand-drawn ones no alignment: the imitation
    # then passes through them exactly. Hand-drawn ones are aligned as
    # 'modeler character' aligns them.
    im = build_character(x0, xp_all, xm_all, align=None if kept else False)
    character.model = _model_ref(model, args.model, args.output)
    character.imitation = _mf_imitation(im)
    if _same_file(args.mean_sketch, args.output):
        backup = _keep_backup(args.mean_sketch)
        print(f"{backup}: backup of {args.mean_sketch} (pre-filled in place)", file=out)
    _formats.get("write_character")(args.output, character)
    if replaced:
        print(
            f"modeler: warning: {args.mean_sketch}: sketches {', '.join(replaced)} count as "
            f"edited (flagged, or without a flag differing from the mean) and are replaced "
            f"(--replace-edited)",
            file=err,
        )
    if kept:
        print(
            f"{args.output}: kept {len(kept)} edited sketches ({', '.join(kept)}: flagged "
            f"edited, or without a flag differing from the mean); --replace-edited pre-fills them too",
            file=out,
        )
    filled = 2 * model.m - len(kept)
    print(
        f"{args.output}: {filled} sketches pre-filled from "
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
    if getattr(args, "target_slots", None) and (args.targets or not _is_gltf(args.mean_mesh)):
        raise ModelerError("--target-slots: only for a .glb or .gltf head with morph targets (without --targets)")
    if _is_gltf(args.mean_mesh) and not args.targets:
        return _character3d_gltf(args, out, err, canvas, model)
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
    return _write_character3d(args, out, err, canvas, model, verts, faces, names, xp, xm, how)


def _is_gltf(path):
    return Path(path).suffix.lower() in (".glb", ".gltf")


def _character3d_gltf(args, out, err, canvas, model):
    """``character3d HEAD.glb``: the base mesh is the mean, the morph targets the slots (see `modeler.gltf`)."""
    from .gltf import read_morph_mesh, read_target_slots, resolve_slots
    from .mesh3d import MAX_VERTICES

    table = read_target_slots(args.target_slots) if getattr(args, "target_slots", None) else None
    if args.correspondence:
        print("modeler: warning: --correspondence is only used when targets are pre-filled; ignored", file=err)
    mm = read_morph_mesh(args.mean_mesh)
    if len(mm.vertices) > MAX_VERTICES:
        raise ModelerError(
            f"{args.mean_mesh}: has {len(mm.vertices)} vertices, more than {MAX_VERTICES}; decimating would "
            f"break its morph targets, so decimate the head (shape keys and all) in your modelling tool first"
        )
    source = str(args.target_slots) if table is not None else str(args.mean_mesh)
    plus, minus, ignored = resolve_slots(mm.target_names, model.m, source, table)
    if ignored:
        print(
            f"modeler: warning: {args.mean_mesh}: morph targets {', '.join(map(repr, ignored))} are "
            + ("not in " + str(args.target_slots) if table is not None else f"beyond the model's m = {model.m} modes")
            + "; ignored",
            file=err,
        )
    names = [f"v{i}" for i in range(len(mm.vertices))]
    how = f"morph targets from {Path(args.mean_mesh).name}"
    return _write_character3d(
        args, out, err, canvas, model, mm.vertices, mm.faces, names, mm.targets[plus], mm.targets[minus], how
    )


def _write_character3d(args, out, err, canvas, model, verts, faces, names, xp, xm, how):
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
    if outp.suffix.lower() in (".glb", ".gltf"):
        return _render_gltf(args, out, character, track, eigen)
    if outp.suffix.lower() in (".png", ".jpg", ".jpeg", ".gif", ".avi", ".mov"):
        raise ModelerError(
            f"{args.output}: with --track the output is a folder of PNG frames or a file ending in .mp4 or .glb"
        )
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
    # A counter on a terminal only (a log or a pipe gets the summary line alone).
    progress = None
    if getattr(err, "isatty", lambda: False)():
        from .inputs import _Progress

        progress = _Progress(f"rendering {args.output}", len(track.e), err, every=25).update
    n = render_track(
        character, track.e, outp, success=track.success, pose=track.pose, eigenvalues=eigen, fps=fps, progress=progress
    )
    lost = int(np.sum(~np.asarray(track.success, dtype=bool)))
    what = f"MP4 at {fps:.3g} fps" if outp.suffix.lower() == ".mp4" else "PNG frames"
    print(
        f"{args.output}: {n} frames ({what}; {lost} lost rows faded"
        + ("; the head's pose from the pose columns" if track.pose is not None else "")
        + ")",
        file=out,
    )
    return 0


def _render_gltf(args, out, character, track, eigen):
    """``render CHARACTER3D --track T.csv -o anim.glb``: an animated glTF (see `modeler.gltf`)."""
    from .gltf import animation_weights, write_animation
    from .render import pose_transforms

    if character.dims != 3:
        raise ModelerError(f"{args.output}: a .glb animates a 3D character; {args.character} is 2D (dims = 2)")
    if Path(args.output).suffix.lower() != ".glb":
        raise ModelerError(f"{args.output}: the animation is written as binary glTF; give a name ending in .glb")
    _check_output(args.output)
    if args.fps is not None and not args.fps > 0:
        raise ModelerError(f"--fps: must be > 0, found {args.fps}")
    fps = args.fps or _fps(track.timestamp)
    e = np.asarray(track.e, dtype=np.float64)
    weights = animation_weights(character, e, success=track.success, eigenvalues=eigen)
    lost = ~np.all(np.isfinite(e), axis=1) | ~np.asarray(track.success, dtype=bool)
    roll, scale = pose_transforms(track.pose, lost)
    write_animation(args.output, character, weights, np.arange(len(e)) / fps, roll, scale)
    print(
        f"{args.output}: animated glTF, {len(e)} frames at {fps:.3g} fps ({len(weights[0]) if len(e) else 0} "
        f"morph targets; {int(lost.sum())} lost rows hold the last pose"
        + ("; the head's roll and scale from the pose columns" if track.pose is not None else "")
        + ")",
        file=out,
    )
    return 0
