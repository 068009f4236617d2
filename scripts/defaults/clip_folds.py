"""A fixed split of the people clips' persons into FOLDS folds (a seeded shuffle
of their person_cluster), for the cross-person benchmark: it tracks a clip of fold
K with assets/bench/fit_heldout_K.npz, whose refinement never saw that person.

Reads the lines of clip_frames.py on standard input. Writes FOLDS_JSON (the
split, read by the benchmark) and, for each fold K, OUT_DIR/heldout_K/features
and OUT_DIR/heldout_K/pts: links to every training face of FEATURES_DIR and
POINTS_DIR (same names) except the frames of fold K's clips, for `modeler fit-map
--refine`.

    python scripts/defaults/clip_folds.py FOLDS_JSON FEATURES_DIR POINTS_DIR OUT_DIR < clips.txt
"""

import json
import sys
from pathlib import Path

import numpy as np

FOLDS = 3
SEED = 0


def main(folds_json, feat_dir, pts_dir, out_dir):
    rows = [line.split() for line in sys.stdin if line.strip()]
    person_of = {r[-1]: r[-2] for r in rows}
    frame_person = {Path(r[1]).stem: r[-2] for r in rows}
    people = sorted(set(person_of.values()))
    np.random.default_rng(SEED).shuffle(people)
    folds = [sorted(people[k::FOLDS]) for k in range(FOLDS)]
    split = {
        "format": "mimic.bench_folds",
        "version": 1,
        "note": "the people clips split by person (person_cluster): the benchmark tracks a clip of a fold with the "
        "fold's fit, whose appearance refinement learnt from the stills and the other folds' clips only "
        "(scripts/make_defaults); assets/default/fit.npz learnt from all of them",
        "folds": [
            {
                "fit": f"fit_heldout_{k}.npz",
                "person_clusters": fold,
                "clips": sorted(c for c, p in person_of.items() if p in fold),
            }
            for k, fold in enumerate(folds)
        ],
    }
    tmp = Path(folds_json + ".tmp")
    tmp.write_text(json.dumps(split, indent=1) + "\n")
    tmp.replace(folds_json)
    for k, fold in enumerate(folds):
        d = Path(out_dir) / f"heldout_{k}"
        (d / "features").mkdir(parents=True, exist_ok=True)
        (d / "pts").mkdir(parents=True, exist_ok=True)
        kept = 0
        for f in sorted(Path(feat_dir).glob("*.npz")):
            if frame_person.get(f.stem) in fold:
                continue
            (d / "features" / f.name).symlink_to(f.resolve())
            (d / "pts" / f"{f.stem}.pts").symlink_to((Path(pts_dir) / f"{f.stem}.pts").resolve())
            kept += 1
        print(
            f"clip_folds: fold {k}: {len(split['folds'][k]['clips'])} clips held out, {kept} training faces",
            file=sys.stderr,
        )


if __name__ == "__main__":
    main(*sys.argv[1:5])
