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

import csv
import json
import sys
from pathlib import Path

import cv2

STEP = 4


def main(root, out, step=STEP):
    root, out = Path(root), Path(out)
    out.mkdir(parents=True, exist_ok=True)
    entries = json.load(open(root / "MANIFEST.json"))["entries"]
    for e in entries:
        if e["kind"] != "video":
            continue
        video = root / e["file"]
        rows = [r for r in csv.DictReader(open(root / e["ref68_csv"])) if r["found"] == "1"]
        keep = [r for r in rows if int(r["frame"]) % step == 0]
        if not keep:
            continue
        # Decoded in order, as the tracker's video source numbers them.
        frames = {int(r["frame"]): r for r in keep}
        cap = cv2.VideoCapture(str(video))
        index = 0
        while frames:
            ok, img = cap.read()
            if not ok:
                raise SystemExit(f"clip_frames: {video}: ended at frame {index}, expected frame {min(frames)}")
            r = frames.pop(index, None)
            index += 1
            if r is None:
                continue
            name = f"{video.stem}_f{int(r['frame']):05d}"
            png = out / f"{name}.png"
            if not cv2.imwrite(str(png), img):
                raise SystemExit(f"clip_frames: {png}: cannot write")
            pts = out / f"{name}.pts"
            body = "".join(f"{float(r[f'x{i}']) + 1} {float(r[f'y{i}']) + 1}\n" for i in range(68))
            pts.write_text(f"version: 1\nn_points: 68\n{{\n{body}}}\n")
            xs = [float(r[f"x{i}"]) for i in range(68)]
            ys = [float(r[f"y{i}"]) for i in range(68)]
            box = f"{min(xs):.0f} {min(ys):.0f} {max(xs) - min(xs):.0f} {max(ys) - min(ys):.0f}"
            print(f"{png} {pts} {box} {e['person_cluster']} {video.stem}")


if __name__ == "__main__":
    main(sys.argv[1], sys.argv[2], *(int(a) for a in sys.argv[3:4]))
