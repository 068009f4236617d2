"""Plots of `tracker bench`: NME per frame and the cumulative error curves.

Usage: python bench/plot.py OUT_DIR   (the folder tracker bench wrote)
Writes OUT_DIR/nme_per_frame.png and OUT_DIR/ced.png.
"""

import csv
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402


def read_nme(path):
    frames, values = [], []
    with open(path, newline="") as f:
        for row in csv.DictReader(f):
            frames.append(int(row["frame"]))
            values.append(float(row.get("nme_inner", row.get("nme"))))
    return np.array(frames), np.array(values)


def main(out):
    out = Path(out)
    videos = sorted(out.glob("nme_*.csv"))
    videos = [p for p in videos if p.name != "nme_stills.csv"]
    if not videos:
        print(f"plot: no nme_*.csv in {out}", file=sys.stderr)
        return 1
    fig, axes = plt.subplots(len(videos), 1, figsize=(10, 2.2 * len(videos)), sharex=False, squeeze=False)
    for ax, p in zip(axes[:, 0], videos):
        frames, v = read_nme(p)
        lost = ~np.isfinite(v)
        ax.plot(frames, np.where(lost, np.nan, v), lw=0.6)
        ax.plot(frames[lost], np.full(lost.sum(), 0.15), "r|", ms=4, label="lost")
        ax.axhline(0.08, color="grey", lw=0.5, ls="--")
        ax.set_ylim(0, 0.16)
        ax.set_ylabel("NME (inner)")
        ax.set_title(p.stem[4:], fontsize=9)
    axes[-1, 0].set_xlabel("frame")
    fig.tight_layout()
    fig.savefig(out / "nme_per_frame.png", dpi=110)

    fig, ax = plt.subplots(figsize=(6, 4.5))
    grid = np.linspace(0, 0.08, 200)
    for p in videos + ([out / "nme_stills.csv"] if (out / "nme_stills.csv").exists() else []):
        _, v = read_nme(p)
        v = np.sort(np.where(np.isfinite(v), v, np.inf))
        ax.plot(grid, np.searchsorted(v, grid, side="right") / len(v), label=p.stem[4:])
    ax.set_xlabel("NME (inner points; stills: all points)")
    ax.set_ylabel("fraction of frames")
    ax.set_title("Cumulative error distribution")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(out / "ced.png", dpi=110)
    print(f"plot: wrote {out / 'nme_per_frame.png'} and {out / 'ced.png'}")
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1] if len(sys.argv) > 1 else "out/bench"))
