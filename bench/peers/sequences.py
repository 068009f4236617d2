"""The annotated stills moved through synthetic sequences, written as PNG folders.

A Python port of `load_still()` and `stills()` in bench/harness/src/main.rs (and
of the helpers they call: `SimilarityTransform::centered`, `RgbImage::sample` /
`warp_similarity` in tracker/src/image.rs, `ThinPlateSpline` and
`warp_by_points` in tracker/src/testing/synthetic.rs), so that every system of
the side-by-side sees the same frames with the same, exactly known, points.
Kept step for step; when the harness changes, change this file with it.

Known differences from the Rust: the JPEG decoder (OpenCV's libjpeg-turbo here,
the `image` crate there: single grey levels may differ), f64 arithmetic where
the Rust crop uses f32. Neither moves a true point: the points are computed,
not measured.

Per still, DIR/STEM/ holds
  enroll.png, enroll.pts   frame 0: the cropped still and its points (iBUG .pts,
                           1-based), which `tracker bench` enrolls and starts on
  frames/000001.png …      frames 1..40, the sequence every system tracks
  truth.npz                k: the frame numbers written (1..40; a frame whose
                           warp is degenerate is skipped, as in the harness),
                           points: (len(k), 68, 2) true iBUG-68 points, 0-based

Usage: python sequences.py DATA/stills OUT_DIR
"""

from __future__ import annotations

import sys
from pathlib import Path

import cv2
import mimic_formats as mf
import numpy as np

FRAMES = 40


def rnd(v):
    """Rust's f64::round for the non-negative values met here (half away from zero)."""
    return np.floor(np.asarray(v) + 0.5)


def to_u8(v):
    return np.clip(rnd(v), 0, 255).astype(np.uint8)


def read_rgb(path: Path) -> np.ndarray:
    # The `image` crate ignores EXIF orientation; so does this read.
    bgr = cv2.imread(str(path), cv2.IMREAD_COLOR | cv2.IMREAD_IGNORE_ORIENTATION)
    if bgr is None:
        raise SystemExit(f"sequences: {path}: not a readable image")
    return np.ascontiguousarray(bgr[:, :, ::-1])


def sample_rgb(img: np.ndarray, x: np.ndarray, y: np.ndarray) -> np.ndarray:
    """RgbImage::sample: bilinear per channel, the border repeated outside."""
    h, w = img.shape[:2]
    xc = np.clip(x, 0.0, w - 1)
    yc = np.clip(y, 0.0, h - 1)
    x0 = np.minimum(xc.astype(np.int64), max(w - 2, 0))
    y0 = np.minimum(yc.astype(np.int64), max(h - 2, 0))
    fx = (xc - x0)[..., None]
    fy = (yc - y0)[..., None]
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    f = img.astype(np.float64)
    p00, p10, p01, p11 = f[y0, x0], f[y0, x1], f[y1, x0], f[y1, x1]
    top = p00 + fx * (p10 - p00)
    bot = p01 + fx * (p11 - p01)
    return top + fy * (bot - top)


def load_still(img_path: Path, pts_path: Path):
    """The harness's load_still: a square of 2.4 face sizes around the face, resized so
    the outer eye corners are ~70 px apart. Returns (frame0 RGB, (68,2) points)."""
    frame = read_rgb(img_path)
    shape = mf.read_pts(pts_path, "ibug68")
    if not shape.placed.all():
        raise SystemExit(f"sequences: {pts_path}: unplaced points")
    points = np.asarray(shape.points, dtype=np.float64)
    xmin, ymin = points.min(axis=0)
    xmax, ymax = points.max(axis=0)
    c = np.array([(xmin + xmax) / 2.0, (ymin + ymax) / 2.0])
    size = max(xmax - xmin, ymax - ymin) * 2.4
    eye = max(np.hypot(*(points[36] - points[45])), 1.0)
    scale = 70.0 / eye  # output px per input px
    out = int(np.clip(rnd(size * scale), 96, 400))
    # SimilarityTransform::centered(src c, dst (out/2, out/2), 1/scale, 0):
    # source = a*u + tx, with a = 1/scale, tx = c - a*out/2.
    a = 1.0 / scale
    tx, ty = c[0] - a * out / 2.0, c[1] - a * out / 2.0
    u, v = np.meshgrid(np.arange(out, dtype=np.float64), np.arange(out, dtype=np.float64))
    warped = to_u8(sample_rgb(frame, a * u + tx, a * v + ty))
    pts_out = np.stack([(points[:, 0] - tx) / a, (points[:, 1] - ty) / a], axis=1)
    return warped, pts_out


def tps_kernel(r2):
    with np.errstate(divide="ignore", invalid="ignore"):
        return np.where(r2 <= 0.0, 0.0, 0.5 * r2 * np.log(np.where(r2 <= 0, 1.0, r2)))


def tps_fit(src: np.ndarray, dst: np.ndarray):
    n = len(src)
    A = np.zeros((n + 3, n + 3))
    d2 = ((src[:, None, :] - src[None, :, :]) ** 2).sum(-1)
    # Centres that (nearly) coincide make the system singular. nalgebra's LU then
    # fails and the harness skips the frame; numpy may still return an answer when
    # they differ by rounding only (closed inner lips at the sequence's last
    # frame, where the mouth opening sin(pi) is ~1e-16), so refuse those here.
    if (d2[np.triu_indices(n, 1)] < 1e-12).any():
        return None
    A[:n, :n] = tps_kernel(d2)
    P = np.column_stack([np.ones(n), src])
    A[:n, n:] = P
    A[n:, :n] = P.T
    B = np.zeros((n + 3, 2))
    B[:n] = dst
    try:
        sol = np.linalg.solve(A, B)
    except np.linalg.LinAlgError:
        return None  # nalgebra's LU gives None too: the harness skips the frame
    if not np.isfinite(sol).all():
        return None
    return src, sol[:n], sol[n:]


def tps_apply(model, x: np.ndarray, y: np.ndarray):
    centres, w, aff = model
    ox = aff[0, 0] + aff[1, 0] * x + aff[2, 0] * y
    oy = aff[0, 1] + aff[1, 1] * x + aff[2, 1] * y
    for c, wi in zip(centres, w):
        k = tps_kernel((x - c[0]) ** 2 + (y - c[1]) ** 2)
        ox += wi[0] * k
        oy += wi[1] * k
    return ox, oy


def warp_by_points(frame: np.ndarray, src_pts: np.ndarray, dst_pts: np.ndarray) -> np.ndarray | None:
    """synthetic.rs warp_by_points: the points move from src to dst; image corners
    and edge midpoints stay put; inverse mapping through a thin-plate spline."""
    h, w = frame.shape[:2]
    W, H = float(w), float(h)
    anchors = np.array(
        [[0, 0], [W - 1, 0], [0, H - 1], [W - 1, H - 1], [W / 2, 0], [W / 2, H - 1], [0, H / 2], [W - 1, H / 2]]
    )
    back = tps_fit(np.vstack([dst_pts, anchors]), np.vstack([src_pts, anchors]))
    if back is None:
        return None
    x, y = np.meshgrid(np.arange(w, dtype=np.float64), np.arange(h, dtype=np.float64))
    sx, sy = tps_apply(back, x, y)
    sx = np.clip(sx, 0.0, W - 1)
    sy = np.clip(sy, 0.0, H - 1)
    x0 = np.floor(sx).astype(np.int64)
    y0 = np.floor(sy).astype(np.int64)
    x1 = np.minimum(x0 + 1, w - 1)
    y1 = np.minimum(y0 + 1, h - 1)
    tx = (sx - x0)[..., None]
    ty = (sy - y0)[..., None]
    f = frame.astype(np.float64)
    v = f[y0, x0] * (1 - tx) * (1 - ty) + f[y0, x1] * tx * (1 - ty) + f[y1, x0] * (1 - tx) * ty + f[y1, x1] * tx * ty
    return to_u8(v)


def _xorshift(s: np.ndarray) -> np.ndarray:
    s = s ^ (s << np.uint32(13))
    s = s ^ (s >> np.uint32(17))
    return s ^ (s << np.uint32(5))


def xorshift_stream(seed: int, count: int, block: int = 1024) -> np.ndarray:
    """The first `count` states after `seed` of the harness's xorshift32 (x ^= x<<13;
    x ^= x>>17; x ^= x<<5): state i+1 is the one the i-th byte uses. Computed in
    `block` parallel lanes (the map is linear over GF(2), so a jump of `block`
    steps is a 32×32 bit matrix), which is exact and fast in numpy."""
    lanes = -(-count // block)
    # Columns of the jump matrix M^block: the images of the 32 unit vectors.
    cols = np.uint32(1) << np.arange(32, dtype=np.uint32)
    for _ in range(block):
        cols = _xorshift(cols)
    starts = np.zeros(lanes, dtype=np.uint32)
    s = np.uint32(seed)
    bits = np.arange(32, dtype=np.uint32)
    for j in range(lanes):
        starts[j] = s
        mask = ((s >> bits) & np.uint32(1)).astype(bool)
        s = np.bitwise_xor.reduce(cols[mask]) if mask.any() else np.uint32(0)
    out = np.empty((block, lanes), dtype=np.uint32)
    st = starts
    for t in range(block):
        st = _xorshift(st)
        out[t] = st
    return out.T.reshape(-1)[:count]


def sequence(frame0: np.ndarray, p68: np.ndarray):
    """The harness's stills(): yields (k, frame k RGB, true (68,2) points) for k = 1..40."""
    h, w = frame0.shape[:2]
    c = np.array([w / 2.0, h / 2.0])
    eye = np.hypot(*(p68[36] - p68[45]))
    idx = np.arange(68)
    mouth = ((55 <= idx) & (idx <= 59)) | ((65 <= idx) & (idx <= 67)) | ((5 <= idx) & (idx <= 11))
    jaw = (5 <= idx) & (idx <= 11)
    brows = (17 <= idx) & (idx <= 26)
    for k in range(1, FRAMES + 1):
        t = k / FRAMES
        ang = 0.12 * np.sin(t * 6.0)
        s = 1.0 + 0.08 * np.sin(t * 4.0)
        shift = np.array([0.06 * w * np.sin(t * 5.0), 0.04 * h * np.cos(t * 3.0) - 0.04 * h])
        open_ = 0.12 * eye * np.sin(t * np.pi)
        q = p68.copy()
        q[mouth, 1] += open_ * np.where(jaw[mouth], 0.5, 1.0)
        q[brows, 1] -= 0.3 * open_
        dx, dy = q[:, 0] - c[0], q[:, 1] - c[1]
        moved = np.stack(
            [
                c[0] + shift[0] + s * (np.cos(ang) * dx - np.sin(ang) * dy),
                c[1] + shift[1] + s * (np.sin(ang) * dx + np.cos(ang) * dy),
            ],
            axis=1,
        )
        frame = warp_by_points(frame0, p68, moved)
        if frame is None:  # degenerate points: the harness skips the frame (`continue`)
            continue
        light = 1.0 - 0.4 * t
        seed = (k * 2654435761) & 0xFFFFFFFF
        noise = (xorshift_stream(seed, frame.size) % np.uint32(9)).astype(np.float64) - 4.0
        flat = frame.reshape(-1).astype(np.float64) * light + noise
        # Rust rounds half away from zero, then clamps; below zero both give 0 after the clamp.
        frame = (
            np.clip(np.where(flat >= 0, np.floor(flat + 0.5), np.ceil(flat - 0.5)), 0, 255)
            .astype(np.uint8)
            .reshape(frame.shape)
        )
        yield k, frame, moved


def write_pts(path: Path, pts0: np.ndarray) -> None:
    body = "\n".join(f"{x + 1:.4f} {y + 1:.4f}" for x, y in pts0)
    path.write_text(f"version: 1\nn_points: {len(pts0)}\n{{\n{body}\n}}\n")


def stills(stills_dir: Path) -> list[tuple[str, Path, Path]]:
    out = []
    for pts in sorted(stills_dir.glob("*.pts")):
        img = next(
            (
                stills_dir / f"{pts.stem}.{e}"
                for e in ("jpg", "png", "ppm")
                if (stills_dir / f"{pts.stem}.{e}").exists()
            ),
            None,
        )
        if img is not None:
            out.append((pts.stem, img, pts))
    return out


def write_all(stills_dir: Path, out_dir: Path) -> list[str]:
    """Writes every still's sequence (skips those already complete). Returns the stems."""
    stems = []
    for stem, img, pts in stills(stills_dir):
        d = out_dir / stem
        stems.append(stem)
        if (d / "truth.npz").exists():
            continue
        (d / "frames").mkdir(parents=True, exist_ok=True)
        frame0, p68 = load_still(img, pts)
        cv2.imwrite(str(d / "enroll.png"), frame0[:, :, ::-1])
        write_pts(d / "enroll.pts", p68)
        ks, truth = [], []
        for k, frame, moved in sequence(frame0, p68):
            cv2.imwrite(str(d / "frames" / f"{k:06d}.png"), frame[:, :, ::-1])
            ks.append(k)
            truth.append(moved)
        # Written last: its presence marks the sequence complete.
        np.savez(d / "truth.tmp.npz", k=np.array(ks), points=np.array(truth))
        (d / "truth.tmp.npz").replace(d / "truth.npz")
    return stems


if __name__ == "__main__":
    if len(sys.argv) != 3:
        raise SystemExit(__doc__)
    names = write_all(Path(sys.argv[1]), Path(sys.argv[2]))
    print(f"sequences: {len(names)} stills, {FRAMES} frames each, in {sys.argv[2]}")
