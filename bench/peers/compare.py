"""The side-by-side with the peers: this tracker, dlib and MediaPipe Face Mesh on the same frames.

Runs in the main .venv (the peers run in .venv-peers through run_peer.py):

    .venv/bin/python bench/peers/compare.py [--data ../shared/data] [--out out/peers]
        [--franck-frames 1000] [--stills N] [--people | --no-people] [--people-clips N]
        [--readme README.md] [--reuse]

Inputs, the same frames for every system:
  * the annotated stills moved through the synthetic sequences of `tracker bench`
    (bench/peers/sequences.py, a port of bench/harness/src/main.rs): exact
    ground truth that is no system's output;
  * franck.webm (its first --franck-frames frames) and hamilton.mp4, against the
    dlib reference tracks of shared/data (agreement, not accuracy);
  * the people clips (--people, on when shared/data/people exists): every
    people/videos/*.mp4, plus franck and hamilton, through mimic's defaults and
    MediaPipe, against their dlib references (agreement, not accuracy). dlib is
    the reference itself (0 by construction) and is not run on them.
Systems:
  * mimic, enrolled per input: `tracker enroll` on the sequence's frame 0 with its
    true points (the video's frame 0 with the reference's points) and `--init`
    from them, as `tracker bench` does — help the peers do not get;
  * mimic, defaults: `tracker track INPUT` and nothing else — no enrollment: the
    face is found by the neural detector (BlazeFace), fitted by the face mesh and
    the learnt map, the person enrolled from frames it trusts, then tracked by
    their own jets; with the default expression model, and on the stills also
    without it (--no-model). The defaults (model, map) were built from people
    stills whose person appears in no people video: every input here is a
    stranger to them;
  * dlib (HOG detector every frame + 68-point predictor), MediaPipe Face Mesh
    (video mode), through run_peer.py.
Everything runs one process at a time, pinned to one CPU, one thread.
Points are compared in paper38 (38 points): the peers' iBUG 68 are converted with
mimic_formats.ibug68_to_scheme. NME: mean point error / outer-eye-corner distance
of the truth (or reference); a frame with no face counts as a failure.
Writes OUT/peers.json, OUT/peers.md, OUT/peers.png, and (with --readme) the
section "## Compared with the peers" of the README (given a copy, only that file).
"""

from __future__ import annotations

import argparse
import hashlib
import json
import os
import platform
import subprocess
import sys
import time
from pathlib import Path

import mimic_formats as mf
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
import sequences

ROOT = Path(__file__).resolve().parents[2]
SCHEME = mf.builtin_scheme("paper38")
EYES = (SCHEME.index("eye_r_outer"), SCHEME.index("eye_l_outer"))
LIMIT = 0.08
CONFIDENT = 0.5  # the confidence below which a mimic frame counts as flagged

SYSTEMS = {
    "mimic_enrolled": "mimic tracker, enrolled on frame 0 with its true points, --init (as `tracker bench`)",
    "mimic_default": "mimic tracker, defaults: `tracker track INPUT`, no enrollment (detector, fit, enrolled from the input itself), default model",
    "mimic_default_nomodel": "mimic tracker, defaults as mimic_default but --no-model",
    "dlib": "dlib 68-point shape predictor on its HOG face detector, every frame",
    "mediapipe": "MediaPipe Face Mesh 0.10.21, video mode, 468→68 mapping",
}
LABELS = {
    "mimic_enrolled": "mimic (enrolled per input, started from the true points)",
    "mimic_default": "mimic (defaults: no enrollment, automatic start)",
    "mimic_default_nomodel": "mimic (defaults, --no-model)",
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
    r = subprocess.run([str(c) for c in cmd], preexec_fn=pin(cpu), env=e, capture_output=True, text=True, check=False)
    if r.returncode != 0:
        raise RuntimeError(f"{' '.join(map(str, cmd))} exited {r.returncode}:\n{r.stderr[-3000:]}")


# ----------------------------------------------------------------------------- running


def run_mimic(
    a,
    name: str,
    inp: Path,
    work: Path,
    kind: str,
    max_frames: int | None,
    init68: np.ndarray | None,
    enroll_image: Path | None,
    enroll_frame: int | None,
    fit_map: Path | None = None,
) -> dict:
    """Runs `tracker track` (and `tracker enroll` for kind == 'enrolled'); kind
    'default' is `tracker track INPUT` with no enrollment, 'default_nomodel' the
    same with --no-model; `fit_map`: another landmark map (a people clip's
    held-out fit). Returns {'points': (F, 38, 2) NaN where lost,
    'confidence': (F,), 'success': (F,), 'stats': …}, row k = frame k."""
    csv, stats = work / f"{name}.{kind}.csv", work / f"{name}.{kind}.stats.json"
    cmd = [a.tracker, "track", inp, "-o", csv, "--stats", stats, "--threads", "1", "-q"]
    if fit_map is not None:
        cmd += ["--fit-map", fit_map]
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
    fr = np.asarray(t.frame, dtype=np.int64)
    n = int(fr.max()) + 1 if fr.size else 0
    pts = np.full((n, SCHEME.n, 2), np.nan)
    conf, ok = np.zeros(n), np.zeros(n, bool)
    pts[fr] = np.array(t.points, dtype=np.float64)
    conf[fr] = np.asarray(t.confidence, dtype=np.float64)
    ok[fr] = np.asarray(t.success, bool)
    pts[~ok] = np.nan
    st = json.loads(stats.read_text())
    return {"points": pts, "confidence": conf, "success": ok, "frames": np.arange(n), "stats": st}


def run_peer(
    a, system: str, name: str, inp: Path, work: Path, max_frames: int | None, static_frames: int | None = None
) -> dict:
    csv, js = work / f"{name}.{system}.csv", work / f"{name}.{system}.json"
    cmd = [
        a.peers_python,
        ROOT / "bench/peers/run_peer.py",
        system,
        inp,
        "--out",
        csv,
        "--json",
        js,
        "--threads",
        "1",
        "--cpu",
        str(a.cpu),
    ]
    if max_frames is not None:
        cmd += ["--max-frames", str(max_frames)]
    if system == "mediapipe":
        cmd += ["--static-frames", str(a.static_frames if static_frames is None else static_frames)]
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


def mimic_ms(st: dict) -> tuple[int, float, int, float]:
    """From a `tracker track --stats` JSON: (frames tracked by the jets alone, their
    total ms, frames that ran the detector or the fit, their total ms). The
    tracker's `ms_per_frame` is over the first kind only (an older stats file,
    without `frames_with_fit_or_detection`, counts every frame as the first kind)."""
    n = int(st["frames"])
    k = int(st.get("frames_with_fit_or_detection", 0))
    jet = st.get("ms_per_frame")
    jet_ms = (n - k) * jet if (n - k) > 0 and jet is not None else 0.0
    fit_ms = k * (st.get("ms_per_fit_or_detection_frame") or 0.0)
    return n - k, jet_ms, k, fit_ms


def late_start(n: int) -> int:
    """Where the 'late' mean NME of a clip starts: frame 250, or the second half
    of a clip shorter than 500 frames."""
    return 250 if n >= 500 else n // 2


def people_metrics(r: dict, rpts: np.ndarray, found: np.ndarray, system: str) -> dict:
    """One system on one clip against its reference, over the frames where the
    reference has a face: found rate, mean NME, failures (NME > LIMIT or no face),
    the mean NME from late_start() on and fps; for mimic also the honesty of its
    `success` and `confidence` columns."""
    n = len(rpts)
    pts = r["points"][:n]
    if len(pts) < n:
        pts = np.concatenate([pts, np.full((n - len(pts), SCHEME.n, 2), np.nan)])
    idx = np.nonzero(found)[0]
    e = np.array([nme(pts[k], rpts[k]) for k in idx])
    fin = np.isfinite(e)
    bad = ~(e <= LIMIT)
    late = (idx >= late_start(n)) & fin
    t = timing(system, [r])
    out = {
        "reference_frames": int(idx.size),
        "found_rate": float(fin.mean()) if idx.size else None,
        "mean_nme": float(e[fin].mean()) if fin.any() else None,
        "median_nme": float(np.median(e)) if idx.size and np.isfinite(np.median(e)) else None,
        "failure_rate": float(bad.mean()) if idx.size else None,
        "late_from_frame": late_start(n),
        "late_mean_nme": float(e[late].mean()) if late.any() else None,
        "fps": t.get("tracking_fps"),
        "timing": t,
    }
    if "confidence" in r:
        conf, ok = np.zeros(n), np.zeros(n, bool)
        m = min(n, len(r["confidence"]))
        conf[:m], ok[:m] = r["confidence"][:m], r["success"][:m]
        conf, ok = conf[idx], ok[idx]
        flagged = ~ok | (conf < CONFIDENT)
        confident = ok & (conf >= CONFIDENT)
        out["honesty"] = {
            "bad_frames": int(bad.sum()),
            "bad_flagged": float((bad & flagged).sum() / bad.sum()) if bad.any() else None,
            "bad_flagged_note": f"of the frames with NME > {LIMIT} (a lost frame has no points, so counts), "
            f"the share reported lost or with confidence < {CONFIDENT}",
            "bad_with_points": int((bad & ok).sum()),
            "bad_with_points_flagged": float((bad & ok & flagged).sum() / (bad & ok).sum())
            if (bad & ok).any()
            else None,
            "confident_frames": int(confident.sum()),
            "confident_bad": float((confident & bad).sum() / confident.sum()) if confident.any() else None,
            "confident_bad_note": f"of the frames found with confidence >= {CONFIDENT}, the share with NME > {LIMIT}",
        }
    return out


PEOPLE_KEYS = {  # column -> which way is worse
    "found_rate": min,
    "mean_nme": max,
    "failure_rate": max,
    "late_mean_nme": max,
    "fps": min,
}


def people_summary(clips: dict, system: str) -> dict:
    """Mean over the clips (each clip weighs the same) and the worst value of each
    column (each from its own clip, named)."""
    rows = {k: v["systems"][system] for k, v in clips.items() if system in v["systems"]}
    mean, worst = {}, {}
    cols = dict(PEOPLE_KEYS)
    if system.startswith("mimic"):
        cols.update({"honesty.bad_flagged": min, "honesty.confident_bad": max})

    def get(x, key):
        for part in key.split("."):
            x = x.get(part) if isinstance(x, dict) else None
        return x

    for key, worse in cols.items():
        vals = {k: get(x, key) for k, x in rows.items() if get(x, key) is not None}
        if not vals:
            continue
        mean[key] = float(np.mean(list(vals.values())))
        clip = worse(vals, key=vals.get)
        worst[key] = {"value": vals[clip], "clip": clip}
    out = {
        "clips": len(rows),
        "reference_frames": int(sum(x["reference_frames"] for x in rows.values())),
        "mean": mean,
        "worst": worst,
    }
    hs = [x["honesty"] for x in rows.values() if x.get("honesty")]
    if (
        hs
    ):  # the honesty figures over the frames of every clip together (the mean over clips skips clips without failures)
        bad = sum(h["bad_frames"] for h in hs)
        conf = sum(h["confident_frames"] for h in hs)
        out["pooled"] = {
            "bad_frames": bad,
            "bad_flagged": sum((h["bad_flagged"] or 0) * h["bad_frames"] for h in hs) / bad if bad else None,
            "confident_frames": conf,
            "confident_bad": sum((h["confident_bad"] or 0) * h["confident_frames"] for h in hs) / conf
            if conf
            else None,
        }
    return out


def timing(system: str, results: list[dict]) -> dict:
    """Frames per second over several runs (frame-weighted): 'landmarks' (the
    landmark step alone) and 'with_detection' (a detector run for every frame)
    and, for the trackers, 'tracking' (every frame, detector only when needed)."""
    if system.startswith("mimic"):
        parts = [mimic_ms(r["stats"]) for r in results]
        jn, jms, fn, fms = (sum(p[i] for p in parts) for i in range(4))
        frames = sum(r["stats"]["frames"] for r in results)
        total = jms + fms
        out = {
            "frames": frames,
            "tracking_fps": 1e3 * frames / total if total > 0 else None,
            "landmarks_fps": 1e3 * jn / jms if jms > 0 else None,
            "landmarks_note": "frames that ran neither the detector nor the fit (the jets alone)",
            "frames_with_fit_or_detection": fn,
            "detections": sum(r["stats"]["detections"] for r in results),
        }
        if fn:
            out["ms_per_fit_or_detection_frame"] = fms / fn
            out["with_detection_fps"] = 1e3 * fn / fms if fms > 0 else None
            out["with_detection_note"] = (
                "the mean time of its frames that ran the detector or the fit "
                "(it runs them to start, to enroll, to verify and to recover)"
            )
        return out

    def agg(key):
        n = sum(r["stats"][key].get("frames", 0) for r in results)
        ms = sum(r["stats"][key].get("mean_ms", 0) * r["stats"][key].get("frames", 0) for r in results)
        return (1e3 * n / ms) if ms > 0 else None, n

    lm, n_lm = agg("landmarks")
    wd, n_wd = agg("with_detection")
    out = {
        "landmarks_fps": lm,
        "landmarks_frames": n_lm,
        "with_detection_fps": wd,
        "with_detection_frames": n_wd,
        "landmarks_note": results[0]["stats"].get("landmarks_note"),
        "with_detection_note": results[0]["stats"].get("with_detection_note", "detector + predictor, every frame"),
    }
    if system == "mediapipe":
        out["tracking_fps"] = lm
    return out


# ----------------------------------------------------------------------------- the people clips


PEOPLE_SYSTEMS = ["mimic_default", "mediapipe"]


def held_out_fits() -> dict:
    """{people clip stem: the fit that never saw its person} (assets/bench/folds.json,
    written by scripts/make_defaults). The default fit's refinement learnt from the
    people clips' frames too, so a people clip is tracked with its fold's fit."""
    path = ROOT / "assets" / "bench" / "folds.json"
    try:
        split = json.loads(path.read_text())
        return {c: path.parent / f["fit"] for f in split["folds"] for c in f["clips"]}
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise SystemExit(f"compare: {path}: {e}; remake it with scripts/make_defaults") from None


def defaults_training(pdir: Path) -> dict | None:
    """Whom the defaults were built from, by the rule of scripts/make_defaults: the
    still faces of shared/data/people whose person_cluster appears in no video
    (and, for the fit's refinement only, the people clips' frames, which the
    people clips are measured apart from: held_out_fits)."""
    try:
        ent = json.loads((pdir / "MANIFEST.json").read_text()).get("entries", [])
        in_videos = {e["person_cluster"] for e in ent if e.get("kind") == "video"}
        keep = [e for e in ent if e.get("kind") == "still" and e.get("person_cluster") not in in_videos]
    except (OSError, ValueError, KeyError, AttributeError):
        return None
    return {
        "faces": len(keep),
        "people": len({e["person_cluster"] for e in keep}),
        "rule": "people/stills faces whose person_cluster appears in none of people/videos (scripts/make_defaults); "
        "the fit's refinement also every 4th frame of people/videos, each clip tracked with the fit of "
        "assets/bench/folds.json that left its person out",
    }


def run_people(a, pdir: Path, peers: list[str], video_runs: dict) -> tuple[dict, dict]:
    """Every people/videos clip (the first --people-clips), then franck and hamilton
    (the runs of the videos part, the same commands), through mimic's defaults
    (`tracker track CLIP`, no enrollment, no --init) and MediaPipe (video mode).
    dlib is the reference itself and is not run. Returns (the report's 'people'
    part, {(clip, system): per-frame NME} for the plot)."""
    systems = [s for s in PEOPLE_SYSTEMS if s.startswith("mimic") or s in peers]
    paths = sorted(p for p in (pdir / "videos").glob("*.mp4") if p.with_suffix(".ref68.csv").exists())
    if a.people_clips is not None:
        paths = paths[: a.people_clips]
    pw = a.out / "work" / "people"
    pw.mkdir(parents=True, exist_ok=True)
    log(f"{len(paths)} people clips (+ franck, hamilton): {', '.join(systems)}")
    clips, errs = {}, {}
    held_out = held_out_fits()

    def add(name: str, source: str, rpts: np.ndarray, found: np.ndarray, runs: dict) -> None:
        c = {"source": source, "frames": len(rpts), "reference_found": int(found.sum()), "systems": {}}
        for s, r in runs.items():
            c["systems"][s] = people_metrics(r, rpts, found, s)
            pts = r["points"][: len(rpts)]
            errs[(name, s)] = [nme(pts[k], rpts[k]) if k < len(pts) else float("inf") for k in np.nonzero(found)[0]]
        clips[name] = c
        log(
            "  "
            + name
            + ": "
            + ", ".join(
                f"{s} NME {f4(x.get('mean_nme'))} fail {pct(x.get('failure_rate'))} fps {f0(x.get('fps'))}"
                for s, x in c["systems"].items()
            )
        )

    for path in paths:
        name = path.stem
        ref = mf.read_ref68(path.with_suffix(".ref68.csv"))
        rpts = np.array([mf.ibug68_to_scheme(p, SCHEME) for p in ref.points])
        found = np.asarray(ref.found, bool)
        runs = {}
        for s in systems:
            if s == "mimic_default":
                if name not in held_out:
                    raise SystemExit(
                        f"compare: {name} is in no fold of assets/bench/folds.json; remake it with scripts/make_defaults"
                    )
                runs[s] = run_mimic(a, name, path, pw, "default", None, None, None, None, held_out[name])
            else:
                runs[s] = run_peer(a, s, name, path, pw, None, static_frames=0)
        add(name, f"people/videos/{path.name}", rpts, found, runs)
    for name, v in video_runs.items():
        runs = {s: v["runs"][s] for s in systems if s in v["runs"]}
        if runs:
            add(
                name,
                f"video/{v['path'].name}" + (f", first {len(v['rpts'])} frames" if name == "franck" else ""),
                v["rpts"],
                v["found"],
                runs,
            )
            clips[name]["first_frames"] = len(v["rpts"])
    out = {
        "systems": systems,
        "reference": "dlib's track of each clip (people/videos/*.ref68.csv, video/*.ref68.csv): agreement, not accuracy",
        "dlib": "the reference itself: NME 0 by construction; not run on these clips",
        "defaults_built_from": defaults_training(pdir),
        "conventions": {
            "failure": f"NME > {LIMIT} or no face, over the frames where the reference has a face",
            "late": "mean NME from frame 250 on (from the middle of a clip shorter than 500 frames)",
            "fps": "every frame (mimic: its detector and fit included where it runs them; MediaPipe: video "
            "mode), one thread, one pinned CPU, decoding excluded",
            "mean": "each clip weighs the same",
            "worst": "the worst value of each column, each from its own clip",
        },
        "clips": clips,
        "summary": {s: people_summary(clips, s) for s in systems},
    }
    only = {k: c for k, c in clips.items() if c["source"].startswith("people/")}
    if only and len(only) < len(clips):
        out["summary_people_videos"] = {s: people_summary(only, s) for s in systems}
    return out, errs


# ----------------------------------------------------------------------------- main


def sha256(path: Path) -> str:
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def machine() -> str:
    cpu = ""
    try:
        with open("/proc/cpuinfo") as f:
            cpu = next(l.split(":", 1)[1].strip() for l in f if l.startswith("model name"))
    except (OSError, StopIteration):
        pass
    return f"{cpu or platform.processor()} ({os.cpu_count()} cores), one process at a time pinned to one CPU"


def parse_args(argv=None) -> argparse.Namespace:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--data", type=Path, default=ROOT.parent / "shared/data")
    ap.add_argument("--out", type=Path, default=ROOT / "out/peers")
    ap.add_argument("--tracker", type=Path, default=ROOT / "target/release/tracker")
    ap.add_argument("--peers-python", type=Path, default=ROOT / ".venv-peers/bin/python")
    ap.add_argument("--franck-frames", type=int, default=1000)
    ap.add_argument(
        "--static-frames", type=int, default=200, help="mediapipe frames also timed in static-image mode, per input"
    )
    ap.add_argument("--cpu", type=int, default=max(os.sched_getaffinity(0)))
    ap.add_argument("--stills", type=int, default=None, help="only the first N stills (a quick look)")
    ap.add_argument(
        "--people",
        action=argparse.BooleanOptionalAction,
        default=None,
        help="the people clips of DATA/people/videos, plus franck and hamilton, through mimic's defaults "
        "and MediaPipe (default: on when DATA/people exists)",
    )
    ap.add_argument("--people-clips", type=int, default=None, help="only the first N people clips (a quick look)")
    ap.add_argument("--reuse", action="store_true", help="keep outputs already in OUT/work")
    ap.add_argument(
        "--readme", type=Path, default=None, help="README to update (its '## Compared with the peers' section)"
    )
    return ap.parse_args(argv)


def available_peers(peers_python: Path) -> list[str]:
    """The peers that import in .venv-peers; a missing one is left out of every
    table (with a line on stderr) rather than failing the whole run."""
    peers = []
    if not peers_python.exists():
        log(f"{peers_python} missing (bash bench/peers/setup.sh): the peers are left out")
        return peers
    for system, mod in (("dlib", "dlib"), ("mediapipe", "mediapipe")):
        ok = (
            subprocess.run([peers_python, "-c", f"import {mod}, cv2"], capture_output=True, check=False).returncode == 0
        )
        if ok:
            peers.append(system)
        else:
            log(f"{system} does not import in {peers_python}: left out")
    return peers


def run_stills(a, work: Path, peers: list[str]) -> dict:
    """Part 1: every system on the stills' synthetic sequences, against their
    exact truth. Returns the systems, their per-frame NMEs (pooled over the
    stills, for the table and the plot), each still's summary and the runs (for
    the timings)."""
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
                r = run_mimic(a, stem, d / "frames", sw, s[len("mimic_") :], None, p0, d / "enroll.png", None)
            else:
                r = run_peer(a, s, stem, d / "frames", sw, None)
            e = [nme(r["points"][i], truth[i]) for i in range(len(truth))]
            errs[s] += e
            per_still[s][stem] = summary(e)
            runs[s].append(r)
        log(
            f"  {stem}: "
            + ", ".join(f"{s} {per_still[s][stem].get('mean_nme') or float('nan'):.4f}" for s in still_systems)
        )
    return {"systems": still_systems, "errs": errs, "per_still": per_still, "runs": runs}


def run_videos(a, work: Path, peers: list[str]) -> tuple[dict, dict, dict]:
    """Part 2: franck (its first --franck-frames frames) and hamilton against
    their dlib reference tracks. Returns (the report's 'videos' part,
    {(video, system): per-frame NME} for the plot, the runs, which the people
    part reuses rather than running the same commands again)."""
    video_systems = ["mimic_enrolled", "mimic_default"] + peers
    videos, vid_errs, video_runs = {}, {}, {}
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
        video_runs[name] = {"path": path, "rpts": rpts, "found": found, "runs": {}}
        for s in video_systems:
            log(f"  {name}: {s}")
            if s.startswith("mimic"):
                # Enrolled mimic starts from the reference's frame 0, which it needs.
                if s == "mimic_enrolled" and first != 0:
                    log(f"  {name}: the reference misses frame 0: mimic_enrolled skipped")
                    continue
                r = run_mimic(a, name, path, vw, s[len("mimic_") :], limit, ref.points[0], path, 0)
            else:
                r = run_peer(a, s, name, path, vw, limit)
            video_runs[name]["runs"][s] = r
            v["systems"][s], vid_errs[(name, s)] = video_metrics(s, r, rpts, found)
        videos[name] = v
    return videos, vid_errs, video_runs


def video_metrics(system: str, r: dict, rpts: np.ndarray, found: np.ndarray) -> tuple[dict, list[float]]:
    """One system on one video: (its entry in the report, its NME on each frame
    where the reference has a face). A run shorter than the reference is padded
    with lost frames, so that they count as failures."""
    n = len(rpts)
    pts = r["points"][:n]
    if len(pts) < n:
        pts = np.concatenate([pts, np.full((n - len(pts), SCHEME.n, 2), np.nan)])
    e = [nme(pts[k], rpts[k]) for k in range(n) if found[k]]
    entry = {
        "agreement": summary(e),
        "jitter": jitter(pts),
        "found_rate": float((~np.isnan(pts).any(axis=(1, 2))).mean()),
        "timing": timing(system, [r]),
    }
    return entry, e


def make_report(a, stills: dict, videos: dict, people: dict | None, sha0: str) -> dict:
    """Part 4: the report (peers.json), less its runtime and load, which main
    adds once everything it measures is done."""
    still_systems, errs, per_still, runs = (stills[k] for k in ("systems", "errs", "per_still", "runs"))
    report = {
        "machine": machine(),
        "date_unix": int(time.time()),
        "runtime_s": None,
        "systems": SYSTEMS,
        "tracker_binary": {"path": str(a.tracker), "sha256": sha0, "mtime_unix": int(a.tracker.stat().st_mtime)},
        "peer_versions": (ROOT / ".venv-peers/versions.txt").read_text().split("\n")
        if (ROOT / ".venv-peers/versions.txt").exists()
        else [],
        "conventions": {
            "scheme": "paper38 (38 points; the peers' iBUG 68 converted by mimic_formats.ibug68_to_scheme)",
            "nme": "mean point error / outer-eye-corner distance of the truth or reference; no face = failure",
            "failure": f"NME > {LIMIT} or no face",
            "jitter": "mean frame-to-frame point motion / own outer-eye distance, consecutive frames both found",
            "fps": "one thread on one pinned CPU, decoding excluded",
        },
        "stills": {
            s: {"all": summary(errs[s]), "per_still": per_still[s], "timing": timing(s, runs[s])} for s in still_systems
        },
        "videos": videos,
    }
    if people is not None:
        report["people"] = people
    # A rebuild during a long run would mix two binaries' results under one hash.
    if sha256(a.tracker) != sha0:
        report["tracker_binary"]["changed_during_the_run"] = True
        log(
            f"warning: {a.tracker} changed during the run (rebuilt?): its results may mix two binaries; "
            "copy it elsewhere (its folder's ../../assets/default must be the assets) and pass --tracker"
        )
    return report


def add_runtime(a, report: dict, t0: float, load0: float) -> None:
    """The run's time and load; with --reuse the systems did not run now, so
    what the run that made the outputs recorded is kept beside them."""
    report["runtime_s"] = time.time() - t0
    report["load_average_1min"] = {
        "start": load0,
        "end": os.getloadavg()[0],
        "note": "with --reuse: when the tables were remade, not when the systems ran",
    }
    if a.reuse:  # keep what the run that made the outputs recorded (runtime, load)
        try:
            old = json.loads((a.out / "peers.json").read_text())
            report["systems_ran"] = old.get("systems_ran") or {
                k: old[k] for k in ("date_unix", "runtime_s", "load_average_1min")
            }
        except (OSError, ValueError, KeyError):
            pass


def write_outputs(a, report: dict, errs: dict, vid_errs: dict, people_errs: dict) -> None:
    """peers.json, peers.md, peers.png, and the README section with --readme;
    the Markdown also goes to stdout."""
    a.out.mkdir(parents=True, exist_ok=True)
    (a.out / "peers.json").write_text(json.dumps(report, indent=2, default=float) + "\n")
    cmdline = "bash bench/peers/run_all.sh"
    md = markdown(report, cmdline)
    (a.out / "peers.md").write_text(md)
    plot(report, errs, vid_errs, a.out / "peers.png", people_errs)
    if a.readme:
        update_readme(a.readme, md)
    print(md)
    log(f"wrote {a.out}/peers.json, peers.md, peers.png in {report['runtime_s']:.0f} s")


def main(argv=None) -> int:
    a = parse_args(argv)
    t0 = time.time()
    load0 = os.getloadavg()[0]
    work = a.out / "work"
    work.mkdir(parents=True, exist_ok=True)
    if not a.tracker.exists():
        log(f"{a.tracker} is missing: cargo build --release -p mimic-tracker")
        return 2
    # The binary's hash before the run, checked again at the end (make_report).
    sha0 = sha256(a.tracker)
    if not (a.data / "stills").is_dir():
        log(f"{a.data}/stills not found: nothing to compare on")
        return 2
    peers = available_peers(a.peers_python)

    # -- 1. the stills' sequences
    stills = run_stills(a, work, peers)

    # -- 2. the videos against the reference
    videos, vid_errs, video_runs = run_videos(a, work, peers)

    # -- 3. the people clips: anyone, out of the box
    people, people_errs = None, {}
    pdir = a.data / "people"
    if a.people is None:
        a.people = (pdir / "videos").is_dir()
    if a.people:
        people, people_errs = run_people(a, pdir, peers, video_runs)

    # -- 4. the report
    report = make_report(a, stills, videos, people, sha0)
    add_runtime(a, report, t0, load0)
    write_outputs(a, report, stills["errs"], vid_errs, people_errs)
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
    la = (r.get("systems_ran") or r).get("load_average_1min", {})
    if r.get("tracker_binary", {}).get("changed_during_the_run"):
        L.append("**Warning: the tracker binary changed during this run; its rows may mix two builds.**\n")
    L.append(
        f"Made by `{cmdline}` on {r['machine']}; every system on the same frames, one thread. "
        f"Load average {la.get('start', 0):.1f} at the start and {la.get('end', 0):.1f} at the end: fps are indicative on a shared machine.\n"
    )
    L.append(
        f"**Accuracy** against ground truth that is no system's output: the {len(next(iter(st.values()))['per_still'])} "
        f"human-annotated stills moved through the synthetic sequences of `tracker bench` ({nfr} frames; "
        "similarity motion, mouth opening, a lighting ramp, noise). NME in paper38 (38 points), "
        "failure = NME > 0.08 or no face.\n"
    )
    L.append("| system | mean NME | median NME | failures | AUC@0.08 | fps, landmarks | fps, with detection |")
    L.append("|---|---|---|---|---|---|---|")
    for s in order:
        x, t = st[s]["all"], st[s]["timing"]
        L.append(
            f"| {LABELS[s]} | {f4(x.get('mean_nme'))} | {f4(x.get('median_nme'))} | {pct(x.get('failure_rate'))} | "
            f"{f4(x.get('auc_0_08'))} | {f0(t.get('landmarks_fps'))} | {f0(t.get('with_detection_fps'))} |"
        )
    if "mimic_default" in st:
        t = st["mimic_default"]["timing"]
        share = (t.get("frames_with_fit_or_detection") or 0) / max(1, t.get("frames") or 0)
        if share >= 0.5:
            L.append("")
            L.append(
                f"On these {sequences.FRAMES}-frame sequences the defaults are mostly still enrolling: "
                f"{100 * share:.0f}% of their frames ran the fit (detector + face mesh + map), whose points are "
                "the output there, not the jets'; so the model changes little, and *fps, with detection* is the fit's."
            )
    L.append("")
    if vid:
        L.append(
            "**Videos** against the dlib reference track of shared/data — agreement with dlib, *not* accuracy: "
            + ", ".join(
                f"{k} ({v['frames']} frames, the reference finds a face in {v['reference_found']})"
                for k, v in vid.items()
            )
            + ". Failures: NME vs the reference > 0.08, or no face, over the frames the reference has one. "
            "Jitter: frame-to-frame motion of the points / eye distance, real motion included (the reference's own "
            "is the yardstick; hamilton's scene cuts dominate its mean, hence the median too).\n"
        )
        L.append(
            "| video | system | face found | NME vs ref, mean | median | failures | jitter, mean | jitter, median | fps, landmarks | fps, with detection |"
        )
        L.append("|---|---|---|---|---|---|---|---|---|---|")
        for k, v in vid.items():
            for s in ["reference"] + [s for s in order if s in v["systems"]]:
                x = v["systems"][s]
                j = x["jitter"]
                if s == "reference":
                    L.append(
                        f"| {k} | {LABELS[s]} | {pct(v['reference_found'] / v['frames'])} | – | – | – | {f4(j['mean'])} | {f4(j['median'])} | – | – |"
                    )
                    continue
                g, t = x["agreement"], x["timing"]
                L.append(
                    f"| {k} | {LABELS[s]} | {pct(x['found_rate'])} | {f4(g.get('mean_nme'))} | {f4(g.get('median_nme'))} | "
                    f"{pct(g.get('failure_rate'))} | {f4(j['mean'])} | {f4(j['median'])} | {f0(t.get('landmarks_fps'))} | {f0(t.get('with_detection_fps'))} |"
                )
        L.append("")
    if r.get("people"):
        L += people_markdown(r["people"])
    L.append(
        "Notes. *mimic (enrolled…)* is enrolled on each input's frame 0 with its true (on the videos: reference) points "
        "and started from them, as `tracker bench` does: help the peers do not get. *mimic (defaults…)* is "
        "`tracker track INPUT` and nothing else: no enrollment; it finds the face with its neural detector (BlazeFace), "
        "fits it with the face mesh and the learnt map, enrolls the person from frames it trusts, then tracks them "
        "with their own Gabor jets, checked by the fit now and then; *no model* is the same with `--no-model`. "
        f"{'' if r.get('people') else defaults_sentence(r)}"
        "fps, landmarks: mimic on its frames that ran neither the detector nor the fit (the jets alone); dlib's "
        "predictor alone (on the previous frame's box); MediaPipe in video mode (its detector runs only on the first "
        "frame and after a loss). fps, with detection: dlib's HOG detector (upsample 1) + predictor on every frame; "
        "MediaPipe in static-image mode; mimic: the mean time of its frames that ran the detector or the fit (it runs "
        "them to start, to enroll, to check and to recover). MediaPipe's landmarks are its 468 mesh vertices mapped to "
        "iBUG 68 by a published table (PeizhiYan/Mediapipe_2_Dlib_Landmarks), which lays the jaw and brows a little "
        "differently from iBUG annotators. Full numbers per still, per video and per clip: `out/peers/peers.json`; "
        "plot: `out/peers/peers.png`.\n"
    )
    return "\n".join(L)


def defaults_sentence(r: dict) -> str:
    b = (r.get("people") or {}).get("defaults_built_from")
    who = (
        f"{b['faces']} still faces of {b['people']} people of shared/data/people"
        if b
        else "still faces of shared/data/people"
    )
    return (
        f"The defaults (expression model, fit map) were built by `scripts/make_defaults` from {who} whose person "
        "appears in none of its videos, and the fit's appearance refinement also from every 4th frame of those "
        "videos; so each people clip is tracked with the fit of assets/bench/folds.json whose refinement never saw "
        "its person (`--fit-map`, three folds by person): franck, hamilton, the 16 stills and every people clip "
        "are strangers to what tracks them. "
    )


SHORT = {"mimic_default": "mimic", "mediapipe": "MediaPipe"}


def people_markdown(p: dict) -> list[str]:
    """The table 'Anyone, out of the box: the people clips'."""
    systems, clips = p["systems"], p["clips"]
    if not clips:
        return []
    names = " / ".join(SHORT.get(s, s) for s in systems)
    nref = sum(c["reference_found"] for c in clips.values())
    people_n = sum(1 for c in clips.values() if c["source"].startswith("people/"))
    extra = [
        f"{k} ({c['source'].split('/', 1)[1].split(',')[0]}"
        + (f", its first {c['first_frames']} frames)" if k == "franck" else ")")
        for k, c in clips.items()
        if not c["source"].startswith("people/")
    ]
    L = [
        (
            "**Anyone, out of the box: the people clips.** mimic with its defaults (`tracker track CLIP`: no enrollment, "
            f"no `--init`) and MediaPipe Face Mesh (video mode) on {people_n} clips of shared/data/people/videos"
            + (" and " + " and ".join(extra) if extra else "")
            + f": {nref} frames where the reference has a face. "
            "The reference is dlib's track of each clip, so this is agreement with dlib, not accuracy; dlib itself is the "
            "reference (0 by construction) and is not run here. "
            + defaults_sentence({"people": p})
            + "Found: share of the reference's face frames with a face. NME in paper38 (38 points, / the reference's "
            "outer-eye distance), mean over the frames found; failures: NME > 0.08 or no face; NME from 250: the mean from "
            "frame 250 on (from the middle of a clip shorter than 500 frames). fps: every frame, one thread on one pinned "
            "CPU, decoding excluded (mimic's detector and fit included where it runs them). mimic's honesty, from its track's "
            "`success` and `confidence`: *failures flagged* = of its failures, the share it reported lost or with confidence "
            "< 0.5; *confident but wrong* = of the frames it found with confidence ≥ 0.5, the share with NME > 0.08. "
            "Mean: each clip weighs the same, except in the two honesty columns, which pool the frames of every clip "
            '("x% of n": n failures, or n confident frames); worst: the worst value of each column, each from its own clip. '
            + (
                "hamilton has scene cuts between people: a system that follows another face there scores an NME above 1, "
                "which dominates its mean (and the mean over the clips)."
                if "hamilton" in clips
                else ""
            )
        ).rstrip()
        + "\n"
    ]
    L.append(
        f"| clip | frames with a face (ref) | found: {names} | mean NME: {names} | failures: {names} | "
        f"NME from 250: {names} | fps: {names} | mimic: failures flagged | mimic: confident but wrong |"
    )
    L.append("|---|---|---|---|---|---|---|---|---|")
    fmt = {"found_rate": pct, "mean_nme": f4, "failure_rate": pct, "late_mean_nme": f4, "fps": f0}

    def row(label, frames, get, pooled=None):
        cells = [" / ".join(fmt[k](get(s, k)) for s in systems) for k in fmt]
        if pooled:  # the honesty of the mean rows: every clip's frames together
            hon = [
                f"{pct(pooled.get('bad_flagged'))} of {pooled['bad_frames']}",
                f"{pct(pooled.get('confident_bad'))} of {pooled['confident_frames']}",
            ]
        else:
            hon = [pct(get("mimic_default", "honesty.bad_flagged")), pct(get("mimic_default", "honesty.confident_bad"))]
        return f"| {label} | {frames} | " + " | ".join(cells + hon) + " |"

    def deep(x, key):
        for part in key.split("."):
            x = x.get(part) if isinstance(x, dict) else None
        return x

    for k, c in clips.items():
        L.append(row(k, c["reference_found"], lambda s, key, c=c: deep(c["systems"].get(s, {}), key)))
    sm = p["summary"]
    L.append(
        row(
            f"**mean over {len(clips)} clips**",
            nref,
            lambda s, key: sm.get(s, {}).get("mean", {}).get(key),
            sm.get("mimic_default", {}).get("pooled"),
        )
    )
    if p.get("summary_people_videos"):
        sp = p["summary_people_videos"]
        n_sp = next(iter(sp.values()))
        L.append(
            row(
                f"**mean over the {n_sp['clips']} people/videos clips**",
                n_sp["reference_frames"],
                lambda s, key: sp.get(s, {}).get("mean", {}).get(key),
                sp.get("mimic_default", {}).get("pooled"),
            )
        )
    L.append(row("**worst clip**", "–", lambda s, key: (sm.get(s, {}).get("worst", {}).get(key) or {}).get("value")))
    L.append("| dlib HOG + 68-pt predictor | – | – | reference (by construction 0) | 0 | 0 | not run | – | – |")
    worst = sm.get("mimic_default", {}).get("worst", {})
    if worst:
        L.append("")
        L.append(
            "Worst clips, mimic: "
            + "; ".join(
                f"{lab} {worst[k]['clip']}"
                for k, lab in (
                    ("mean_nme", "mean NME"),
                    ("failure_rate", "failures"),
                    ("late_mean_nme", "NME from 250"),
                )
                if k in worst
            )
            + (
                ". MediaPipe: "
                + "; ".join(
                    f"{lab} {sm['mediapipe']['worst'][k]['clip']}"
                    for k, lab in (("mean_nme", "mean NME"), ("failure_rate", "failures"))
                    if k in sm["mediapipe"]["worst"]
                )
                if "mediapipe" in sm and sm["mediapipe"].get("worst")
                else ""
            )
            + "."
        )
    L.append("")
    return L


def plot(r: dict, errs: dict, vid_errs: dict, path: Path, people_errs: dict | None = None) -> None:
    """CED on the stills' sequences, CED of the agreement with the reference on the
    videos (and, with them, on the people clips), and the frames per second."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import matplotlib.ticker

    n = 4 if people_errs else 3
    fig, ax = plt.subplots(1, n, figsize=(6 * n, 5.2))
    xs = np.linspace(0, 0.15, 301)
    colors = {
        s: f"C{i}"
        for i, s in enumerate(["mimic_enrolled", "mimic_default", "mimic_default_nomodel", "dlib", "mediapipe"])
    }
    for s, e in errs.items():
        e = np.array(e)
        ax[0].plot(xs, [(e <= x).mean() for x in xs], color=colors[s], label=LABELS[s])
    ax[0].axvline(LIMIT, color="grey", ls=":")
    ax[0].set(
        title="Stills' sequences vs ground truth (CED)",
        xlabel="NME (paper38)",
        ylabel="fraction of frames",
        ylim=(0, 1),
    )
    ax[0].legend(fontsize=7, loc="lower right")
    styles = {"franck": "-", "hamilton": "--"}
    for (name, s), e in vid_errs.items():
        e = np.array(e)
        ax[1].plot(
            xs,
            [(e <= x).mean() for x in xs],
            styles.get(name, ":"),
            color=colors[s],
            label=f"{LABELS[s].split(' (')[0]}{' (enrolled)' if s == 'mimic_enrolled' else ' (default)' if s == 'mimic_default' else ''} — {name}",
        )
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
    ax[2].xaxis.set_minor_formatter(matplotlib.ticker.NullFormatter())
    ax[2].set(title="Frames per second, one thread (stills' sequences)", xlabel="fps (log scale)")
    ax[2].legend(fontsize=7)
    if people_errs:
        pooled = {}
        for (_, s), e in people_errs.items():
            pooled.setdefault(s, []).extend(e)
        for s, e in pooled.items():
            e = np.array(e)
            ax[3].plot(
                xs, [(e <= x).mean() for x in xs], color=colors.get(s, "k"), label=f"{LABELS[s]} ({e.size} frames)"
            )
        ax[3].axvline(LIMIT, color="grey", ls=":")
        ax[3].set(
            title=f"People clips ({len({k for k, _ in people_errs})}): agreement with dlib (CED)",
            xlabel="NME vs reference (paper38)",
            ylim=(0, 1),
        )
        ax[3].legend(fontsize=7, loc="lower right")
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
