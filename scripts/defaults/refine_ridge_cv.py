"""The ridge of the fit's appearance refinement, chosen by cross-validation on the
training faces alone: 5 folds split by person (`person_cluster` of the people
MANIFEST), each fold's faces refined by a regression learnt from the others.
With CLIPS (the lines of clip_frames.py), the clip frames named there are
training faces too, of the person given there. Prints the table to stderr and
the best ridge to stdout (for make_defaults).

    python scripts/defaults/refine_ridge_cv.py FEATURES_DIR POINTS_DIR MANIFEST.json [CLIPS]
"""

import json
import sys
from pathlib import Path

import mimic_formats as mf
import numpy as np

from modeler.landmark_map import learn_refinement

RIDGES = (0.003, 0.01, 0.03, 0.1)
FOLDS = 5


def main(feat_dir, pts_dir, manifest, clips=None):
    entries = json.load(open(manifest))["entries"]
    person = {Path(e["pts"]).stem: e["person_cluster"] for e in entries if e["kind"] == "still"}
    if clips:
        for line in open(clips):
            parts = line.split()
            person[Path(parts[1]).stem] = parts[-2]
    ibug = mf.builtin_scheme("ibug68")
    names = sorted(p.stem for p in Path(feat_dir).glob("*.npz"))
    feats = [mf.read_fit_features(Path(feat_dir) / f"{n}.npz") for n in names]
    truth = [mf.read_pts(Path(pts_dir) / f"{n}.pts", ibug).points for n in names]
    people = sorted({person[n] for n in names})
    np.random.default_rng(0).shuffle(people)
    folds = [set(people[i::FOLDS]) for i in range(FOLDS)]
    mean = np.mean([f.points for f in feats], axis=0)  # ≈ the map's mean_points: the neighbours

    def nme(f, t, d):
        t = f.to_canonical(t)
        return np.linalg.norm(f.points + d.reshape(-1, 2) - t, axis=1).mean() / np.linalg.norm(t[36] - t[45])

    best = None
    for ridge in RIDGES:
        errs, base = [], []
        for fold in folds:
            train = [i for i, n in enumerate(names) if person[n] not in fold]
            r, _, _ = learn_refinement([feats[i] for i in train], [truth[i] for i in train], mean, ridge=ridge)
            for i, n in enumerate(names):
                if person[n] in fold:
                    f = feats[i]
                    d = (f.features.astype(np.float64) - r.feature_mean) @ r.weights + r.bias
                    errs.append(nme(f, truth[i], d))
                    base.append(nme(f, truth[i], np.zeros(2 * ibug.n)))
        e = float(np.mean(errs))
        print(f"refine ridge {ridge}: held-out NME {np.mean(base):.4f} unrefined, {e:.4f} refined", file=sys.stderr)
        if best is None or e < best[1]:
            best = (ridge, e)
    print(best[0])


if __name__ == "__main__":
    main(*sys.argv[1:5])
