"""The people clips' frames as training faces of the fit's appearance refinement.

Every STEP-th frame of each clip of shared/data/people where dlib found a face is
written as a PNG with its reference points (an iBUG .pts, 1-based), and one line
"image pts x y w h person_cluster clip" per frame goes to standard output (x y w h:
the reference points' box, so that the fit takes the face dlib marked). The clips add
what the stills have little of (open mouths, laughs, turned heads) from the same
people the cross-person benchmark tracks, so the benchmark measures the people
clips with fits that leave each clip's person out (clip_folds.py).

    python scripts/defaults/clip_frames.py PEOPLE_DIR OUT_DIR [STEP]
"""

import json
import sys
from pathlib import Path

import cv2
import mimic_formats as mf
import numpy as np

STEP = 4


def main(root, out, step=STEP):
    root, out = Path(root), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    ibug = mf.builtin_scheme("ibug68")
    entries = json.load(open(root / "MANIFEST.json"))["entries"]
    for e in entries:
        if e["kind"] != "video":
            continue
        video = root / e["file"]
        ref = mf.read_ref68(root / e["ref68_csv"])
        frames = {int(f): p for f, p, ok in zip(ref.frame, ref.points, ref.found) if ok and int(f) % step == 0}
        # Decoded in order, as the tracker's video source numbers them.
        cap = cv2.VideoCapture(str(video))
        index = 0
        while frames:
            ok, img = cap.read()
            if not ok:
                raise SystemExit(f"clip_frames: {video}: ended at frame {index}, expected frame {min(frames)}")
            points = frames.pop(index, None)
            index += 1
            if points is None:
                continue
            name = f"{video.stem}_f{index - 1:05d}"
            png, pts = out / f"{name}.png", out / f"{name}.pts"
            if not cv2.imwrite(str(png), img):
                raise SystemExit(f"clip_frames: {png}: cannot write")
            mf.write_pts(pts, mf.Points(ibug, np.asarray(points, dtype=np.float64)))
            lo, hi = np.min(points, axis=0), np.max(points, axis=0)
            box = " ".join(f"{v:.0f}" for v in (*lo, *(hi - lo)))
            print(f"{png} {pts} {box} {e['person_cluster']} {video.stem}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:4]))
