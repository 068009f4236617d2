"""Runs one peer landmark system over a video or a folder of images.

Runs inside .venv-peers (bench/peers/setup.sh), never the main .venv:

    .venv-peers/bin/python bench/peers/run_peer.py {dlib|mediapipe} INPUT --out CSV \
        [--json TIMINGS.json] [--threads 1] [--max-frames N] [--static-frames N]

INPUT is a video file (read with OpenCV) or a folder of .png/.jpg/.ppm frames
(sorted by name). CSV is in the dlib reference format of shared/data
(`frame,found,x0,y0,...,x67,y67`: iBUG-68 order, 0-based pixel centres; empty
cells where no face was found), so `mimic_formats.read_ref68` reads it. The JSON
holds the timings, decoding excluded:

dlib   HOG frontal face detector (upsample 1, as the reference tracks were made)
       on every frame, then the 68-point shape predictor on the kept box (with
       several boxes, the one nearest the previous face, as in the reference).
       Its points are the CSV. Timed: detection, predictor, and — for
       "landmarks alone" — the predictor once more on the previous frame's box.
mediapipe
       Face Mesh (legacy solution API) in video mode (static_image_mode=False,
       one face, no iris refinement): its face detector runs only on the first
       frame and when tracking is lost. The 468 mesh points are mapped to the
       iBUG 68 (MP_TO_IBUG68 below). Timed: process() per frame ("landmarks,
       detection when lost") and, on the first --static-frames frames, a second
       FaceMesh in static-image mode (detector on every frame).

--threads 1 pins the process to one CPU (sched_setaffinity, before any library
is imported) and sets OMP/TF/OpenBLAS thread variables to 1: MediaPipe's legacy
API has no thread-count option, and the affinity is what makes its graph run on
one core; dlib's HOG detector and predictor are single-threaded.
"""

from __future__ import annotations

import argparse
import ast
import json
import os
import sys
import time
from pathlib import Path


def parse_args(argv=None):
    ap = argparse.ArgumentParser(prog="run_peer.py", description=__doc__.split("\n\n")[0])
    ap.add_argument("system", choices=["dlib", "mediapipe"])
    ap.add_argument("input", help="a video file or a folder of images")
    ap.add_argument("--out", required=True, help="CSV to write (dlib reference format)")
    ap.add_argument("--json", help="timings JSON (default: CSV with .json)")
    ap.add_argument("--threads", type=int, default=1, help="1: one CPU (the only setting measured)")
    ap.add_argument("--cpu", type=int, default=None, help="which CPU --threads 1 pins to (default: the last allowed)")
    ap.add_argument("--max-frames", type=int, default=None)
    ap.add_argument(
        "--static-frames", type=int, default=200, help="mediapipe: frames timed in static-image mode too (0: none)"
    )
    return ap.parse_args(argv)


ARGS = parse_args() if __name__ == "__main__" else None
if ARGS is not None and ARGS.threads == 1:
    for var in (
        "OMP_NUM_THREADS",
        "OPENBLAS_NUM_THREADS",
        "MKL_NUM_THREADS",
        "TF_NUM_INTRAOP_THREADS",
        "TF_NUM_INTEROP_THREADS",
        "XNNPACK_NUM_THREADS",
        "DLIB_NUM_THREADS",
    ):
        os.environ[var] = "1"
    os.environ.setdefault("GLOG_minloglevel", "2")
    os.environ.setdefault("TF_CPP_MIN_LOG_LEVEL", "2")
    allowed = sorted(os.sched_getaffinity(0))
    os.sched_setaffinity(0, {ARGS.cpu if ARGS.cpu is not None else allowed[-1]})

# Imported only now: the thread limits above must be set before these load.
import cv2  # noqa: E402
import numpy as np  # noqa: E402

if ARGS is not None and ARGS.threads == 1:
    cv2.setNumThreads(1)


def _mp_to_ibug68():
    """MediaPipe Face Mesh (468 points) -> iBUG 68: the published table of
    modeler/landmark_map.py (`MP_TO_IBUG68`), read from that file as data: this
    script runs in .venv-peers, which has not the modeler's dependencies."""
    path = Path(__file__).resolve().parents[2] / "modeler" / "landmark_map.py"
    for node in ast.parse(path.read_text(encoding="utf-8")).body:
        if isinstance(node, ast.Assign) and any(getattr(t, "id", None) == "MP_TO_IBUG68" for t in node.targets):
            return ast.literal_eval(node.value)
    raise SystemExit(f"run_peer.py: {path}: no MP_TO_IBUG68 table")


MP_TO_IBUG68 = _mp_to_ibug68()
assert len(MP_TO_IBUG68) == 68


def mesh_to_ibug68(mesh: np.ndarray) -> np.ndarray:
    """(468, 2) mesh points -> (68, 2) iBUG points."""
    return np.array([mesh[list(ix)].mean(axis=0) for ix in MP_TO_IBUG68])


def frames(path: Path, limit: int | None):
    """Yields RGB frames (decoding is not timed)."""
    n = 0
    if path.is_dir():
        files = sorted(p for p in path.iterdir() if p.suffix.lower() in (".png", ".jpg", ".jpeg", ".ppm", ".bmp"))
        for p in files:
            if limit is not None and n >= limit:
                return
            bgr = cv2.imread(str(p), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
            if bgr is None:
                raise SystemExit(f"run_peer: {p}: not a readable image")
            n += 1
            yield np.ascontiguousarray(bgr[:, :, ::-1])
        return
    cap = cv2.VideoCapture(str(path))
    if not cap.isOpened():
        raise SystemExit(f"run_peer: {path}: cannot open the video")
    while limit is None or n < limit:
        ok, bgr = cap.read()
        if not ok:
            break
        n += 1
        yield np.ascontiguousarray(bgr[:, :, ::-1])
    cap.release()


def write_csv(path: Path, rows: list[np.ndarray | None]) -> None:
    head = ["frame", "found"] + [f"{a}{i}" for i in range(68) for a in "xy"]
    lines = [",".join(head)]
    for k, p in enumerate(rows):
        if p is None:
            lines.append(f"{k},0" + "," * 136)
        else:
            lines.append(f"{k},1," + ",".join(f"{v:.3f}" for v in p.reshape(-1)))
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    tmp.replace(path)


def stats_ms(v: list[float]) -> dict:
    if not v:
        return {"frames": 0}
    a = np.array(v) * 1e3
    return {
        "frames": len(v),
        "mean_ms": float(a.mean()),
        "median_ms": float(np.median(a)),
        "fps": float(1e3 / a.mean()),
    }


def run_dlib(path: Path, limit: int | None):
    import dlib
    import face_recognition_models

    detector = dlib.get_frontal_face_detector()
    predictor = dlib.shape_predictor(face_recognition_models.pose_predictor_model_location())
    rows, t_det, t_pred, t_prev = [], [], [], []
    prev_box, prev_centre = None, None
    for rgb in frames(path, limit):
        if prev_box is not None:  # landmarks alone: the predictor from the previous frame's box
            c = time.perf_counter()
            predictor(rgb, prev_box)
            t_prev.append(time.perf_counter() - c)
        c0 = time.perf_counter()
        dets = detector(rgb, 1)
        c1 = time.perf_counter()
        t_det.append(c1 - c0)
        if len(dets) == 0:
            rows.append(None)
            t_pred.append(0.0)
            continue
        if prev_centre is None or len(dets) == 1:
            box = max(dets, key=lambda r: r.area()) if prev_centre is None else dets[0]
        else:
            box = min(dets, key=lambda r: (r.center().x - prev_centre[0]) ** 2 + (r.center().y - prev_centre[1]) ** 2)
        c2 = time.perf_counter()
        shape = predictor(rgb, box)
        t_pred.append(time.perf_counter() - c2)
        rows.append(np.array([[shape.part(i).x, shape.part(i).y] for i in range(68)], dtype=np.float64))
        prev_box, prev_centre = box, (box.center().x, box.center().y)
    found = [p is not None for p in rows]
    tot = [d + p for d, p in zip(t_det, t_pred)]
    return rows, {
        "system": "dlib",
        "version": dlib.__version__,
        "method": "get_frontal_face_detector() upsample 1 on every frame + shape_predictor_68_face_landmarks.dat",
        "with_detection": stats_ms(tot),
        "detection": stats_ms(t_det),
        "landmarks_on_detected_box": stats_ms([p for p, f in zip(t_pred, found) if f]),
        "landmarks": stats_ms(t_prev),
        "landmarks_note": "the predictor alone, on the previous frame's detector box",
    }


def run_mediapipe(path: Path, limit: int | None, static_frames: int):
    import mediapipe as mp

    fm = mp.solutions.face_mesh
    rows, t = [], []
    imgs_for_static = []
    with fm.FaceMesh(
        static_image_mode=False,
        max_num_faces=1,
        refine_landmarks=False,
        min_detection_confidence=0.5,
        min_tracking_confidence=0.5,
    ) as mesh:
        for rgb in frames(path, limit):
            h, w = rgb.shape[:2]
            c = time.perf_counter()
            res = mesh.process(rgb)
            t.append(time.perf_counter() - c)
            if len(imgs_for_static) < static_frames:
                imgs_for_static.append(rgb)
            if not res.multi_face_landmarks:
                rows.append(None)
                continue
            lm = res.multi_face_landmarks[0].landmark
            # Normalised [0, 1] across the image extent -> 0-based pixel centres.
            pts = np.array([[p.x * w - 0.5, p.y * h - 0.5] for p in lm[:468]])
            rows.append(mesh_to_ibug68(pts))
    t_static = []
    if imgs_for_static:
        with fm.FaceMesh(
            static_image_mode=True, max_num_faces=1, refine_landmarks=False, min_detection_confidence=0.5
        ) as mesh:
            for rgb in imgs_for_static:
                c = time.perf_counter()
                mesh.process(rgb)
                t_static.append(time.perf_counter() - c)
    # The first call builds the graph: left out of the means.
    return rows, {
        "system": "mediapipe",
        "version": mp.__version__,
        "method": "solutions.face_mesh.FaceMesh(static_image_mode=False, max_num_faces=1, refine_landmarks=False); 468->68 by MP_TO_IBUG68",
        "landmarks": stats_ms(t[1:]),
        "landmarks_note": "video mode: the face detector runs only on the first frame and after a loss",
        "with_detection": stats_ms(t_static[1:]),
        "with_detection_note": f"static-image mode (detector on every frame), first {len(t_static)} frames",
        "first_call_ms": t[0] * 1e3 if t else None,
    }


def main(args) -> int:
    path = Path(args.input)
    if not path.exists():
        print(f"run_peer: {path}: no such file or folder", file=sys.stderr)
        return 2
    if args.system == "dlib":
        rows, info = run_dlib(path, args.max_frames)
    else:
        rows, info = run_mediapipe(path, args.max_frames, args.static_frames)
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)
    write_csv(out, rows)
    info.update(
        {
            "input": str(path),
            "frames": len(rows),
            "found": int(sum(p is not None for p in rows)),
            "threads": args.threads,
            "cpu_affinity": sorted(os.sched_getaffinity(0)),
            "opencv": cv2.__version__,
        }
    )
    js = Path(args.json) if args.json else out.with_suffix(".json")
    js.write_text(json.dumps(info, indent=2) + "\n")
    print(
        f"run_peer: {args.system} {path.name}: {info['found']}/{info['frames']} found, "
        f"landmarks {info['landmarks'].get('fps', float('nan')):.1f} fps, "
        f"with detection {info['with_detection'].get('fps', float('nan')):.1f} fps",
        file=sys.stderr,
    )
    return 0


if __name__ == "__main__":
    sys.exit(main(ARGS))
