"""The face commands: ``classify`` (expressions from e) and ``fit-map`` (the
person-independent fit's face mesh -> iBUG-68 map).

Each ``cmd_*`` takes the parsed arguments and the two output streams, returns
the exit status, and raises `ModelerError` (or a `mimic_formats.FormatError`)
for bad input; `modeler.cli.main` turns those into one line and exit 2.
"""

import json
from pathlib import Path

import numpy as np

from . import _formats
from ._files import _check_output, _read_model, _rel_path
from .errors import ModelerError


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


def _write_mesh_map(path, scheme, indices, weights, ids, mean_points=None):
    """Write a face-mesh map, learnt from the faces ``ids`` or (none) the published table."""
    LandmarkMap = _formats.get("LandmarkMap")
    _formats.get("write_landmark_map")(
        path,
        LandmarkMap(
            scheme=scheme,
            source="mediapipe.face_mesh.468",
            source_points=468,
            indices=indices,
            weights=weights,
            sample_count=len(ids),
            sample_ids=ids or None,
            mean_points=mean_points,
        ),
    )


def _refine_map(args, out):
    """``modeler fit-map --refine FEATURES --points DIR --base MAP -o fit.npz``."""
    from .landmark_map import learn_refinement

    if not args.points or not args.base:
        raise ModelerError("fit-map --refine: give --points and --base too")
    if not args.refine_ridge > 0:
        raise ModelerError(f"--refine-ridge: must be > 0, found {args.refine_ridge}")
    feat_dir, pts_dir = Path(args.refine), Path(args.points)
    for d, flag in ((feat_dir, "--refine"), (pts_dir, "--points")):
        if not d.is_dir():
            raise ModelerError(f"{flag} {d}: expected a folder")
    base = _formats.get("read_landmark_map")(args.base)
    if base.mean_points is None:
        raise ModelerError(f"--base {args.base}: the map has no mean_points (learn it with modeler fit-map --mesh)")
    read_pts, read_features = _formats.get("read_pts"), _formats.get("read_fit_features")
    feats, targets, ids = [], [], []
    for fp in sorted(feat_dir.glob("*.npz")):
        tp = pts_dir / (fp.stem + ".pts")
        if not tp.is_file():
            raise ModelerError(f"{fp}: no points file {tp} for these features")
        feats.append(read_features(fp))
        targets.append(read_pts(tp, base.scheme).points)
        ids.append(fp.stem)
    if len(feats) < 10:
        raise ModelerError(
            f"--refine {feat_dir}: {len(feats)} faces' features; a refinement needs dozens (at least 10)"
        )
    refine, before, after = learn_refinement(
        feats, targets, base.mean_points, ridge=args.refine_ridge, neighbours=args.refine_neighbours
    )
    base.refine = refine
    _formats.get("write_landmark_map")(args.output, base)
    print(
        f"{args.output}: {args.base} with an appearance refinement from {len(ids)} faces "
        f"(D = {refine.weights.shape[0]}); training NME {before:.4f} → {after:.4f} (fit, not held out)",
        file=out,
    )
    return 0


def cmd_fit_map(args, out, err):
    """``modeler fit-map --mesh DIR --points DIR -o fit.npz``."""
    from .landmark_map import learn_landmark_map

    _check_output(args.output)
    if args.refine:
        return _refine_map(args, out)
    ibug = _formats.get("builtin_scheme")("ibug68")
    if args.table:
        from .landmark_map import table_map

        indices, weights = table_map()
        _write_mesh_map(args.output, ibug, indices, weights, [])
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
    from .landmark_map import apply_landmark_map, canonical_mean

    mapped = [apply_landmark_map(indices, weights, m) for m in meshes]
    _write_mesh_map(args.output, ibug, indices, weights, ids, canonical_mean(mapped))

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
