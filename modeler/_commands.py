"""The newer ``modeler`` commands: prefill, character3d, render, classify.

Each ``cmd_*`` takes the parsed arguments and the two output streams, returns
the exit status, and raises `ModelerError` (or a `mimic_formats.FormatError`)
for bad input; `modeler.cli.main` turns those into one line and exit 2.
"""

import json
import re
from pathlib import Path

import numpy as np

from . import _formats
from .character import build_character
from .cli import _check_output, _mf_imitation, _model_ref, _rel_path
from .errors import ModelerError


def _read_model(path):
    return _formats.get("read_expression_model")(path)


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
    from .mesh3d import MAX_VERTICES, decimate_mesh, load_mesh, load_targets, prefill_mesh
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


def _classify_data(args, err):
    """(e, labels, sigma, note) for `cmd_classify`."""
    from .classify import read_labels
    from .inputs import input_kind, load_inputs
    from .pca import align_to_model, project

    labels = read_labels(args.labels)
    model = _read_model(args.model) if args.model else None
    kind = input_kind(args.train)
    if not Path(args.train).exists():
        raise ModelerError(f"{args.train}: no such file or folder")

    def project_all(points):
        return np.stack([project(align_to_model(p, model)[0], model) for p in points])

    if kind == "track":
        track = _formats.get("read_track")(args.train)
        ok = np.asarray(track.success, dtype=bool)
        keys = [str(int(f)) for f in track.frame]
        if model is not None:
            pts = np.asarray(track.points)
            if pts.shape[1] != model.scheme.n:
                raise ModelerError(f"{args.train}: has {pts.shape[1]} points, {args.model} has {model.scheme.n}")
            rows = [i for i in range(len(keys)) if ok[i] and keys[i] in labels]
            e = project_all(pts[rows]) if rows else np.zeros((0, model.m))
            sigma, note = np.sqrt(model.eigenvalues), f"e projected with {args.model}"
        else:
            if track.m == 0 or track.e is None:
                raise ModelerError(f"{args.train}: has no expression columns; give --model")
            rows = [i for i in range(len(keys)) if ok[i] and keys[i] in labels]
            e = np.asarray(track.e)[rows]
            sigma = None
            note = "e from the track's columns; sigma = their standard deviation (no --model)"
        ids = [keys[i] for i in rows]
    else:
        if model is None:
            raise ModelerError(f"{args.train}: points need a model to give expression vectors; give --model")
        data = load_inputs([args.train], scheme=model.scheme, progress_stream=None)
        rows = [i for i, x in enumerate(data.ids) if x in labels]
        ids = [data.ids[i] for i in rows]
        e = project_all(data.points[rows]) if rows else np.zeros((0, model.m))
        sigma, note = np.sqrt(model.eigenvalues), f"e projected with {args.model}"
    if not rows:
        raise ModelerError(
            f"{args.labels}: none of its {len(labels)} keys match a usable "
            f"{'frame' if kind == 'track' else 'sample id'} of {args.train}"
        )
    unmatched = len(labels) - len(rows)
    if unmatched:
        print(
            f"modeler: warning: {args.labels}: {unmatched} of {len(labels)} "
            f"labels match no usable sample (lost frame or unknown id); "
            f"left out",
            file=err,
        )
    if sigma is None:
        sigma = np.std(e, axis=0, ddof=1) if len(e) > 1 else np.ones(e.shape[1])
        sigma = np.where(sigma > 0, sigma, 1.0)
    return e, [labels[i] for i in ids], sigma, note, model


def cmd_classify(args, out, err):
    """``modeler classify``: nearest class mean in e / σ, cross-validated (see `modeler.classify`)."""
    from .classify import classifier_to_dict, cross_validate, fit_classifier

    if args.output:
        _check_output(args.output)
    if args.folds < 2:
        raise ModelerError(f"--folds: must be >= 2, found {args.folds}")
    e, labels, sigma, note, model = _classify_data(args, err)
    cv = cross_validate(e, labels, sigma, k=args.folds)
    clf = fit_classifier(e, labels, sigma)
    clf.cv = cv
    if args.model and args.output:
        clf.model = _rel_path(args.model, args.output)
    counts = ", ".join(f"{c}: {n}" for c, n in zip(clf.classes, clf.counts))
    print(f"{len(labels)} labelled samples, {len(clf.classes)} classes ({counts}); {note}", file=out)
    print(
        f"nearest class mean (Mahalanobis, e / sigma): {cv['folds']}-fold "
        f"stratified cross-validated accuracy {100 * cv['accuracy']:.1f}% "
        f"(sd over folds {100 * cv['accuracy_sd']:.1f}); chance (most "
        f"frequent class) {100 * cv['chance']:.1f}%, uniform guess "
        f"{100 / len(clf.classes):.1f}%",
        file=out,
    )
    width = max(len(c) for c in clf.classes)
    print("confusion (rows: true, columns: predicted):", file=out)
    print(" " * (width + 2) + " ".join(f"{c:>{max(5, len(c))}}" for c in clf.classes), file=out)
    for c in clf.classes:
        print(f"  {c:<{width}}" + "".join(f" {cv['confusion'][c][d]:>{max(5, len(d))}}" for d in clf.classes), file=out)
    if args.output:
        write = _formats.get("atomic_write_text")
        write(args.output, json.dumps(classifier_to_dict(clf), indent=1) + "\n")
        print(f"{args.output}: classifier written", file=out)
    return 0


def _mesh_scheme(vertices=468):
    """The scheme of a face mesh's vertices as an interchange .pts (``tracker fit --mesh-out``)."""
    return _formats.get("scheme_from_dict")(
        {
            "format": "mimic.scheme",
            "version": 1,
            "name": f"mediapipe{vertices}",
            "description": "MediaPipe Face Mesh vertices",
            "groups": ["mesh"],
            "points": [{"name": f"v{i}", "group": "mesh", "ibug68": None} for i in range(vertices)],
            "lines": [],
            "mirror": [],
        }
    )


def cmd_fit_map(args, out, err):
    """``modeler fit-map --mesh DIR --points DIR -o fit.npz``."""
    from .landmark_map import learn_landmark_map

    _check_output(args.output)
    LandmarkMap = _formats.get("LandmarkMap")
    ibug = _formats.get("builtin_scheme")("ibug68")
    if args.table:
        from .landmark_map import table_map

        indices, weights = table_map()
        _formats.get("write_landmark_map")(
            args.output,
            LandmarkMap(
                scheme=ibug,
                source="mediapipe.face_mesh.468",
                source_points=468,
                indices=indices,
                weights=weights,
                sample_count=0,
            ),
        )
        print(f"{args.output}: the published table (mesh 468 → ibug68, no training)", file=out)
        return 0
    if not args.mesh or not args.points:
        raise ModelerError("fit-map: give --mesh and --points (or --table)")
    mesh_dir, pts_dir = Path(args.mesh), Path(args.points)
    for d, flag in ((mesh_dir, "--mesh"), (pts_dir, "--points")):
        if not d.is_dir():
            raise ModelerError(f"{flag} {d}: expected a folder of .pts files")
    if args.neighbours < 1:
        raise ModelerError(f"--neighbours: must be >= 1, found {args.neighbours}")
    if not args.ridge >= 0:
        raise ModelerError(f"--ridge: must be >= 0, found {args.ridge}")
    read_pts = _formats.get("read_pts")
    mesh_scheme = _mesh_scheme()
    meshes, targets, ids = [], [], []
    for mp in sorted(mesh_dir.glob("*.pts")):
        tp = pts_dir / mp.name
        if not tp.is_file():
            raise ModelerError(f"{mp}: no points file {tp} for this mesh")
        meshes.append(read_pts(mp, mesh_scheme).points)
        targets.append(read_pts(tp, ibug).points)
        ids.append(mp.stem)
    if len(meshes) < 10:
        raise ModelerError(
            f"--mesh {mesh_dir}: {len(meshes)} meshes with points; a landmark map needs dozens of faces (at least 10)"
        )
    indices, weights = learn_landmark_map(
        np.array(meshes), np.array(targets), neighbours=args.neighbours, ridge=args.ridge
    )
    _formats.get("write_landmark_map")(
        args.output,
        LandmarkMap(
            scheme=ibug,
            source="mediapipe.face_mesh.468",
            source_points=468,
            indices=indices,
            weights=weights,
            sample_count=len(ids),
            sample_ids=ids,
        ),
    )
    from .landmark_map import apply_landmark_map

    err_px = [
        np.linalg.norm(apply_landmark_map(indices, weights, m) - t, axis=1).mean() / np.linalg.norm(t[36] - t[45])
        for m, t in zip(meshes, targets)
    ]
    print(
        f"{args.output}: landmark map mesh 468 → ibug68 from {len(ids)} faces, "
        f"K = {indices.shape[1]}; training NME {np.mean(err_px):.4f} (fit, not held out)",
        file=out,
    )
    return 0
