"""The side-by-side with the peers: this tracker, dlib and MediaPipe Face Mesh on the same frames.

Runs in the main .venv (the peers run in .venv-peers through run_peer.py):

    .venv/bin/python bench/peers/compare.py [--data ../shared/data] [--out out/peers]
        [--franck-frames 1000] [--readme README.md]

Inputs, the same frames for every system:
  * the annotated stills moved through the synthetic sequences of `tracker bench`
    (bench/peers/sequences.py, a port of bench.rs): exact ground truth that is no
    system's output;
  * franck.webm (its first --franck-frames frames) and hamilton.mp4, against the
    dlib reference tracks of shared/data (agreement, not accuracy).
Systems:
  * mimic, enrolled per input: `tracker enroll` on the sequence's frame 0 with its
    true points (the video's frame 0 with the reference's points) and `--init`
    from them, as `tracker bench` does — help the peers do not get;
  * mimic, default enrollment (assets/default: franck, five frames of the clip),
    started automatically (its own detector); with the default expression model,
    and on the stills also without it (--no-model), since that model was built
    from these stills' annotations and both reference tracks;
  * dlib (HOG detector every frame + 68-point predictor), MediaPipe Face Mesh
    (video mode), through run_peer.py.
Everything runs one process at a time, pinned to one CPU, one thread.
Points are compared in paper38 (38 points): the peers' iBUG 68 are converted with
mimic_formats.ibug68_to_scheme. NME: mean point error / outer-eye-corner distance
of the truth (or reference); a frame with no face counts as a failure.
Writes OUT/peers.json, OUT/peers.md, OUT/peers.png, and (with --readme) the
section "## Compared with the peers" of the README.
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

import mimic_formats as mf

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sequences  # noqa: E402

ROOT = Path(__file__).resolve().parents[2]
SCHEME = mf.builtin_scheme("paper38")
EYES = (SCHEME.index("eye_r_outer"), SCHEME.index("eye_l_outer"))
LIMIT = 0.08

SYSTEMS = {
    "mimic_enrolled": "mimic tracker, enrolled on frame 0 with its true points, --init (as `tracker bench`)",
    "mimic_default": "mimic tracker, default enrollment (franck) and model, automatic start",
    "mimic_default_nomodel": "mimic tracker, default enrollment, --no-model, automatic start",
    "dlib": "dlib 68-point shape predictor on its HOG face detector, every frame",
    "mediapipe": "MediaPipe Face Mesh 0.10.21, video mode, 468→68 mapping",
}
LABELS = {
    "mimic_enrolled": "mimic (enrolled per input, started from the true points)",
    "mimic_default": "mimic (default enrollment + model, automatic start)",
    "mimic_default_nomodel": "mimic (default enrollment, no model, automatic start)",
    "dlib": "dlib HOG + 68-pt predictor",
    "mediapipe": "MediaPipe Face Mesh (video mode)",
    "reference": "dlib reference track (shared/data)",
}


def log(msg: str) -> None:
    print(f"compare: {msg}", file=sys.stderr, flush=True)


def pin(cpu: int):
    def f():
        os.sched_setaffinity(0, {cpu})
    return f


def run(cmd: list[str], cpu: int, env: dict | None = None) -> None:
    e = dict(os.environ)
    e.update({"OMP_NUM_THREADS": "1", "OPENBLAS_NUM_THREADS": "1"})
    if env:
        e.update(env)
    r = subprocess.run([str(c) for c in cmd], preexec_fn=pin(cpu), env=e, capture_output=True, text=True)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stderr[-3000:]}")


# ----------------------------------------------------------------------------- running


def run_mimic(a, name: str, inp: Path, work: Path, kind: str, max_frames: int | None, init68: np.ndarray | None,
              enroll_image: Path | None, enroll_frame: int | None) -> dict:
    """Runs `tracker track` (and `tracker enroll` for kind == 'enrolled'). Returns
    {'points': (F, 38, 2) NaN where lost, 'stats': …}."""
    csv, stats = work / f"{name}.{kind}.csv", work / f"{name}.{kind}.stats.json"
    cmd = [a.tracker, "track", inp, "-o", csv, "--stats", stats, "--threads", "1", "-q"]
    if kind == "enrolled":
        pts = work / f"{name}.init.pts"
        sequences.write_pts(pts, init68)
        enr = work / f"{name}.enrollment.npz"
        ecmd = [a.tracker, "enroll", enroll_image, "--points", pts, "-o", enr]
        if enroll_frame is not None:
            ecmd += ["--frame", str(enroll_frame)]
        run(ecmd, a.cpu)
        cmd += ["--enrollment", enr, "--init", pts]
    elif kind == "default_nomodel":
        cmd += ["--no-model"]
    if max_frames is not None:
        cmd += ["--max-frames", str(max_frames)]
    if not (a.reuse and csv.exists() and stats.exists()):
        run(cmd, a.cpu)
    t = mf.read_track(csv)
    pts = np.array(t.points, dtype=np.float64)
    pts[~np.asarray(t.success, bool)] = np.nan
    st = json.loads(stats.read_text())
    return {"points": pts, "frames": np.asarray(t.frame), "stats": st}


def run_peer(a, system: str, name: str, inp: Path, work: Path, max_frames: int | None) -> dict:
    csv, js = work / f"{name}.{system}.csv", work / f"{name}.{system}.json"
    cmd = [a.peers_python, ROOT / "bench/peers/run_peer.py", system, inp, "--out", csv, "--json", js,
           "--threads", "1", "--cpu", str(a.cpu)]
    if max_frames is not None:
        cmd += ["--max-frames", str(max_frames)]
    if system == "mediapipe":
        cmd += ["--static-frames", str(a.static_frames)]
    if not (a.reuse and csv.exists() and js.exists()):
        run(cmd, a.cpu)
    ref = mf.read_ref68(csv)
    pts = np.array([mf.ibug68_to_scheme(p, SCHEME) for p in ref.points])
    return {"points": pts, "frames": np.asarray(ref.frame), "stats": json.loads(js.read_text())}


# ----------------------------------------------------------------------------- metrics


def nme(pred: np.ndarray, truth: np.ndarray) -> float:
    if np.isnan(pred).any():
        return float("inf")
    d = np.linalg.norm(truth[EYES[0]] - truth[EYES[1]])
    return float(np.linalg.norm(pred - truth, axis=1).mean() / d)


def summary(errs: list[float]) -> dict:
    e = np.array(errs, dtype=np.float64)
    if e.size == 0:
        return {"frames": 0}
    fin = e[np.isfinite(e)]
    ts = np.linspace(0, LIMIT, 1001)[1:] - LIMIT / 2000
    return {
        "frames": int(e.size),
        "found_rate": float(np.isfinite(e).mean()),
        "mean_nme": float(fin.mean()) if fin.size else None,
        "median_nme": float(np.median(e)) if np.isfinite(np.median(e)) else None,
        "failure_rate": float((~(e <= LIMIT)).mean()),
        "auc_0_08": float(np.mean([(e <= t).mean() for t in ts])),
    }


def jitter(pts: np.ndarray) -> dict:
    """Mean frame-to-frame point motion over consecutive frames both found, / the
    outer-eye distance of the later frame (the system's own points)."""
    v = []
    for k in range(1, len(pts)):
        p, q = pts[k - 1], pts[k]
        if np.isnan(p).any() or np.isnan(q).any():
            continue
        d = np.linalg.norm(q[EYES[0]] - q[EYES[1]])
        if d > 1:
            v.append(np.linalg.norm(q - p, axis=1).mean() / d)
    return {"pairs": len(v), "mean": float(np.mean(v)) if v else None, "median": float(np.median(v)) if v else None}


def timing(system: str, results: list[dict]) -> dict:
    """Frames per second over several runs (frame-weighted): 'landmarks' (the
    landmark step alone) and 'with_detection' (a detector run for every frame)
    and, for the trackers, 'tracking' (detector only when needed)."""
    if system.startswith("mimic"):
        frames = sum(r["stats"]["frames"] for r in results)
        total_ms = sum(r["stats"]["ms_per_frame"] * r["stats"]["frames"] for r in results)
        det_ms = sum(r["stats"]["stage_ms_per_frame"]["detect"] * r["stats"]["frames"] for r in results)
        dets = sum(r["stats"]["detections"] for r in results)
        lm = (total_ms - det_ms) / frames
        out = {"frames": frames, "landmarks_fps": 1e3 / lm, "tracking_fps": 1e3 * frames / total_ms,
               "detections": dets}
        if dets:
            per_det = det_ms / dets
            out["ms_per_detection"] = per_det
            out["with_detection_fps"] = 1e3 / (lm + per_det)
            out["with_detection_note"] = "estimated: landmarks + the mean time of one of its detections"
        return out

    def agg(key):
        n = sum(r["stats"][key].get("frames", 0) for r in results)
        ms = sum(r["stats"][key].get("mean_ms", 0) * r["stats"][key].get("frames", 0) for r in results)
        return (1e3 * n / ms) if ms > 0 else None, n

    lm, n_lm = agg("landmarks")
    wd, n_wd = agg("with_detection")
    out = {"landmarks_fps": lm, "landmarks_frames": n_lm, "with_detection_fps": wd, "with_detection_frames": n_wd,
           "landmarks_note": results[0]["stats"].get("landmarks_note"),
           "with_detection_note": results[0]["stats"].get("with_detection_note", "detector + predictor, every frame")}
    if system == "mediapipe":
        out["tracking_fps"] = lm
    return out


# ----------------------------------------------------------------------------- main


def machine() -> str:
    cpu = ""
    try:
        cpu = next(l.split(":", 1)[1].strip() for l in open("/proc/cpuinfo") if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu or platform.processor()} ({os.cpu_count()} cores), one process at a time pinned to one CPU"


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared/data")
    ap.add_argument("--out", type=Path, default=ROOT / "out/peers")
    ap.add_argument("--tracker", type=Path, default=ROOT / "target/release/tracker")
    ap.add_argument("--peers-python", type=Path, default=ROOT / ".venv-peers/bin/python")
    ap.add_argument("--franck-frames", type=int, default=1000)
    ap.add_argument("--static-frames", type=int, default=200, help="mediapipe frames also timed in static-image mode, per input")
    ap.add_argument("--cpu", type=int, default=max(os.sched_getaffinity(0)))
    ap.add_argument("--stills", type=int, default=None, help="only the first N stills (a quick look)")
    ap.add_argument("--reuse", action="store_true", help="keep outputs already in OUT/work")
    ap.add_argument("--readme", type=Path, default=None, help="README to update (its '## Compared with the peers' section)")
    a = ap.parse_args(argv)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    work = a.out / "work"
    work.mkdir(parents=True, exist_ok=True)
    if not a.tracker.exists():
        log(f"{a.tracker} is missing: cargo build --release -p mimic-tracker")
        return 2
    if not (a.data / "stills").is_dir():
        log(f"{a.data}/stills not found: nothing to compare on")
        return 2
    peers = []
    if a.peers_python.exists():
        for system, mod in (("dlib", "dlib"), ("mediapipe", "mediapipe")):
            ok = subprocess.run([a.peers_python, "-c", f"import {mod}, cv2"], capture_output=True).returncode == 0
            (peers.append(system) if ok else log(f"{system} does not import in {a.peers_python}: left out"))
    else:
        log(f"{a.peers_python} missing (bash bench/peers/setup.sh): the peers are left out")

    # -- 1. the stills' sequences
    seq_dir = work / "sequences"
    stems = sequences.write_all(a.data / "stills", seq_dir)[: a.stills]
    log(f"{len(stems)} still sequences in {seq_dir}")
    still_systems = ["mimic_enrolled", "mimic_default", "mimic_default_nomodel"] + peers
    errs = {s: [] for s in still_systems}
    per_still = {s: {} for s in still_systems}
    runs = {s: [] for s in still_systems}
    sw = work / "stills"
    sw.mkdir(exist_ok=True)
    for stem in stems:
        d = seq_dir / stem
        tz = np.load(d / "truth.npz")
        truth = np.array([mf.ibug68_to_scheme(p, SCHEME) for p in tz["points"]])
        p0 = np.asarray(mf.read_pts(d / "enroll.pts", "ibug68").points, dtype=np.float64)
        for s in still_systems:
            if s.startswith("mimic"):
                r = run_mimic(a, stem, d / "frames", sw, s[len("mimic_"):], None, p0, d / "enroll.png", None)
            else:
                r = run_peer(a, s, stem, d / "frames", sw, None)
            e = [nme(r["points"][i], truth[i]) for i in range(len(truth))]
            errs[s] += e
            per_still[s][stem] = summary(e)
            runs[s].append(r)
        log(f"  {stem}: " + ", ".join(f"{s} {per_still[s][stem].get('mean_nme') or float('nan'):.4f}" for s in still_systems))

    # -- 2. the videos against the reference
    video_systems = ["mimic_enrolled", "mimic_default"] + peers
    videos, vid_errs = {}, {}
    vw = work / "video"
    vw.mkdir(exist_ok=True)
    for name, file, limit in (("franck", "franck.webm", a.franck_frames), ("hamilton", "hamilton.mp4", None)):
        path = a.data / "video" / file
        refp = a.data / "video" / f"{name}.ref68.csv"
        if not (path.exists() and refp.exists()):
            log(f"{path} or its reference missing: skipped")
            continue
        ref = mf.read_ref68(refp)
        n = len(ref) if limit is None else min(limit, len(ref))
        rpts = np.array([mf.ibug68_to_scheme(p, SCHEME) for p in ref.points[:n]])
        found = np.asarray(ref.found[:n], bool)
        first = int(np.nonzero(found)[0][0])
        v = {"frames": n, "reference_found": int(found.sum()), "systems": {}}
        v["systems"]["reference"] = {"jitter": jitter(rpts)}
        for s in video_systems:
            log(f"  {name}: {s}")
            if s.startswith("mimic"):
                if s == "mimic_enrolled" and first != 0:
                    log(f"  {name}: the reference misses frame 0: mimic_enrolled skipped")
                    continue
                r = run_mimic(a, name, path, vw, s[len("mimic_"):], limit, ref.points[0], path, 0)
            else:
                r = run_peer(a, s, name, path, vw, limit)
            pts = r["points"][:n]
            if len(pts) < n:
                pts = np.concatenate([pts, np.full((n - len(pts), SCHEME.n, 2), np.nan)])
            e = [nme(pts[k], rpts[k]) for k in range(n) if found[k]]
            vid_errs[(name, s)] = e
            v["systems"][s] = {"agreement": summary(e), "jitter": jitter(pts), "found_rate": float((~np.isnan(pts).any(axis=(1, 2))).mean()),
                               "timing": timing(s, [r])}
        videos[name] = v

    # -- 3. the report
    report = {
        "machine": machine(),
        "date_unix": int(time.time()),
        "runtime_s": None,
        "systems": SYSTEMS,
        "tracker_binary": {"path": str(a.tracker), "sha256": __import__("hashlib").sha256(a.tracker.read_bytes()).hexdigest(),
                           "mtime_unix": int(a.tracker.stat().st_mtime)},
        "peer_versions": (ROOT / ".venv-peers/versions.txt").read_text().split("\n") if (ROOT / ".venv-peers/versions.txt").exists() else [],
        "conventions": {"scheme": "paper38 (38 points; the peers' iBUG 68 converted by mimic_formats.ibug68_to_scheme)",
                        "nme": "mean point error / outer-eye-corner distance of the truth or reference; no face = failure",
                        "failure": f"NME > {LIMIT} or no face",
                        "jitter": "mean frame-to-frame point motion / own outer-eye distance, consecutive frames both found",
                        "fps": "one thread on one pinned CPU, decoding excluded"},
        "stills": {s: {"all": summary(errs[s]), "per_still": per_still[s], "timing": timing(s, runs[s])} for s in still_systems},
        "videos": videos,
    }
    report["runtime_s"] = time.time() - t0
    report["load_average_1min"] = {"start": load0, "end": os.getloadavg()[0],
                                   "note": "with --reuse: when the tables were remade, not when the systems ran"}
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "peers.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    cmdline = "bash bench/peers/run_all.sh"
    md = markdown(report, cmdline)
    (a.out / "peers.md").write_text(md)
    plot(report, errs, vid_errs, a.out / "peers.png")
    if a.readme:
        update_readme(a.readme, md)
    print(md)
    log(f"wrote {a.out}/peers.json, peers.md, peers.png in {report['runtime_s']:.0f} s")
    return 0


def f4(x):
    return "–" if x is None else f"{x:.4f}"


def f0(x):
    return "–" if x is None else (f"{x:.0f}" if x >= 10 else f"{x:.1f}")


def pct(x):
    return "–" if x is None else f"{100 * x:.1f}%"


def markdown(r: dict, cmdline: str) -> str:
    st, vid = r["stills"], r["videos"]
    order = [s for s in ["mimic_enrolled", "mimic_default", "mimic_default_nomodel", "dlib", "mediapipe"] if s in st]
    nfr = next(iter(st.values()))["all"]["frames"]
    L = []
    la = r.get("load_average_1min", {})
    L.append(f"Made by `{cmdline}` on {r['machine']}; every system on the same frames, one thread. "
             f"Load average {la.get('start', 0):.1f} at the start and {la.get('end', 0):.1f} at the end: fps are indicative on a shared machine.\n")
    L.append(f"**Accuracy** against ground truth that is no system's output: the {len(next(iter(st.values()))['per_still'])} "
             f"human-annotated stills moved through the synthetic sequences of `tracker bench` ({nfr} frames; "
             "similarity motion, mouth opening, a lighting ramp, noise). NME in paper38 (38 points), "
             "failure = NME > 0.08 or no face.\n")
    L.append("| system | mean NME | median NME | failures | AUC@0.08 | fps, landmarks | fps, with detection |")
    L.append("|---|---|---|---|---|---|---|")
    for s in order:
        x, t = st[s]["all"], st[s]["timing"]
        L.append(f"| {LABELS[s]} | {f4(x.get('mean_nme'))} | {f4(x.get('median_nme'))} | {pct(x.get('failure_rate'))} | "
                 f"{f4(x.get('auc_0_08'))} | {f0(t.get('landmarks_fps'))} | {f0(t.get('with_detection_fps'))} |")
    L.append("")
    if vid:
        L.append("**Videos** against the dlib reference track of shared/data — agreement with dlib, *not* accuracy: "
                 + ", ".join(f"{k} ({v['frames']} frames, the reference finds a face in {v['reference_found']})" for k, v in vid.items())
                 + ". Failures: NME vs the reference > 0.08, or no face, over the frames the reference has one. "
                 "Jitter: frame-to-frame motion of the points / eye distance, real motion included (the reference's own "
                 "is the yardstick; hamilton's scene cuts dominate its mean, hence the median too).\n")
        L.append("| video | system | face found | NME vs ref, mean | median | failures | jitter, mean | jitter, median | fps, landmarks | fps, with detection |")
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for k, v in vid.items():
            for s in ["reference"] + [s for s in order if s in v["systems"]]:
                x = v["systems"][s]
                j = x["jitter"]
                if s == "reference":
                    L.append(f"| {k} | {LABELS[s]} | {pct(v['reference_found'] / v['frames'])} | – | – | – | {f4(j['mean'])} | {f4(j['median'])} | – | – |")
                    continue
                g, t = x["agreement"], x["timing"]
                L.append(f"| {k} | {LABELS[s]} | {pct(x['found_rate'])} | {f4(g.get('mean_nme'))} | {f4(g.get('median_nme'))} | "
                         f"{pct(g.get('failure_rate'))} | {f4(j['mean'])} | {f4(j['median'])} | {f0(t.get('landmarks_fps'))} | {f0(t.get('with_detection_fps'))} |")
        L.append("")
    L.append("Notes. *mimic (enrolled…)* is enrolled on each input's frame 0 with its true (on the videos: reference) points "
             "and started from them, as `tracker bench` does: help the peers do not get. The default enrollment is franck "
             "himself (five frames of franck.webm, two of them within its first 1000), and the default expression model was "
             "built from both reference tracks and these stills' annotations: on franck the default line is person-specific, "
             "and the *no model* line is the one on the stills that has seen none of their points. "
             "fps, landmarks: mimic without its detector stage; dlib's predictor alone (on the previous frame's box); "
             "MediaPipe in video mode (its detector runs only on the first frame and after a loss). "
             "fps, with detection: dlib's HOG detector (upsample 1) + predictor on every frame; MediaPipe in static-image "
             "mode; mimic: estimated as landmarks + the mean time of one of its own detections (it detects only to start "
             "and to recover). MediaPipe's landmarks are its 468 mesh vertices mapped to iBUG 68 by a published table "
             "(PeizhiYan/Mediapipe_2_Dlib_Landmarks), which lays the jaw and brows a little differently from iBUG annotators. "
             "Full numbers per still and per video: `out/peers/peers.json`; plot: `out/peers/peers.png`.\n")
    return "\n".join(L)


def plot(r: dict, errs: dict, vid_errs: dict, path: Path) -> None:
    """CED on the stills' sequences, CED of the agreement with the reference on the
    videos, and the frames per second."""
    import matplotlib
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(1, 3, figsize=(18, 5.2))
    xs = np.linspace(0, 0.15, 301)
    colors = {s: f"C{i}" for i, s in enumerate(["mimic_enrolled", "mimic_default", "mimic_default_nomodel", "dlib", "mediapipe"])}
    for s, e in errs.items():
        e = np.array(e)
        ax[0].plot(xs, [(e <= x).mean() for x in xs], color=colors[s], label=LABELS[s])
    ax[0].axvline(LIMIT, color="grey", ls=":")
    ax[0].set(title="Stills' sequences vs ground truth (CED)", xlabel="NME (paper38)", ylabel="fraction of frames", ylim=(0, 1))
    ax[0].legend(fontsize=7, loc="lower right")
    styles = {"franck": "-", "hamilton": "--"}
    for (name, s), e in vid_errs.items():
        e = np.array(e)
        ax[1].plot(xs, [(e <= x).mean() for x in xs], styles.get(name, ":"), color=colors[s], label=f"{LABELS[s].split(' (')[0]}{' (enrolled)' if s == 'mimic_enrolled' else ' (default)' if s == 'mimic_default' else ''} — {name}")
    ax[1].axvline(LIMIT, color="grey", ls=":")
    ax[1].set(title="Videos: agreement with the dlib reference (CED)", xlabel="NME vs reference (paper38)", ylim=(0, 1))
    ax[1].legend(fontsize=6, loc="lower right")
    sysn = list(errs)
    lm = [r["stills"][s]["timing"].get("landmarks_fps") or 0 for s in sysn]
    wd = [r["stills"][s]["timing"].get("with_detection_fps") or 0 for s in sysn]
    y = np.arange(len(sysn))
    ax[2].barh(y - 0.2, lm, 0.4, label="landmarks")
    ax[2].barh(y + 0.2, wd, 0.4, label="with detection")
    ax[2].set_yticks(y, [LABELS[s].replace(" (", "\n(") for s in sysn], fontsize=7)
    ax[2].invert_yaxis()
    ax[2].set_xscale("log")
    ax[2].set(title="Frames per second, one thread (stills' sequences)", xlabel="fps (log scale)")
    ax[2].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


SECTION = "## Compared with the peers"


def update_readme(path: Path, md: str) -> None:
    """Replaces (or appends) the README section '## Compared with the peers', only it."""
    text = path.read_text()
    body = f"{SECTION}\n\n{md.rstrip()}\n"
    lines = text.split("\n")
    start = next((i for i, l in enumerate(lines) if l.strip() == SECTION), None)
    if start is None:
        new = text.rstrip("\n") + "\n\n" + body
    else:
        end = next((i for i in range(start + 1, len(lines)) if lines[i].startswith("## ")), len(lines))
        rest = "\n".join(lines[end:])
        new = "\n".join(lines[:start]) + "\n" + body + ("\n" + rest if rest.strip() else "")
    path.write_text(new if new.endswith("\n") else new + "\n")


if __name__ == "__main__":
    sys.exit(main())
