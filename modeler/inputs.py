"""Training shapes from the inputs ``modeler build`` and ``report`` accept.

Each input is one of

- a sample set JSON (``mimic.samples``): accepted and corrected samples;
- a folder of iBUG ``.pts`` files: each one shape, converted to the scheme;
- a mimic track CSV (``mimic.track``): rows with ``success = 1``;
- a dlib reference track (``*.ref68.csv``): rows with ``found = 1``,
  converted from iBUG-68 to the scheme.

All parsing goes through `mimic_formats`; this module only picks the reader,
chooses the rows and checks that every input is in one scheme.
"""

import os
import sys
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from . import _formats
from .errors import ModelerError

__all__ = ["TrainingSet", "load_inputs", "input_kind", "DEFAULT_SCHEME"]

DEFAULT_SCHEME = "paper38"


@dataclass
class TrainingSet:
    """Shapes gathered from the inputs, in input order.

    Attributes
    ----------
    scheme : mimic_formats.Scheme
    points : (N, n, 2) ndarray
        Source pixels.
    ids : list of str
        ``video#frame`` style ids (unique per input).
    sources : list of str
        Where each shape came from, for reports (file, and frame if any).
    counts : dict
        Shapes taken from each input path.
    """

    scheme: object
    points: np.ndarray
    ids: list = field(default_factory=list)
    sources: list = field(default_factory=list)
    counts: dict = field(default_factory=dict)

    def __len__(self):
        return int(self.points.shape[0])


def input_kind(path):
    """Which reader an input needs: ``samples``, ``pts``, ``reference``, ``track``.

    Examples
    --------
    >>> input_kind("franck.ref68.csv"), input_kind("run.csv"), input_kind("s.json")
    ('reference', 'track', 'samples')
    """
    p = Path(path)
    name = p.name.lower()
    if p.is_dir():
        return "pts"
    if name.endswith(".ref68.csv"):
        return "reference"
    if name.endswith(".csv"):
        return "track"
    if name.endswith(".json"):
        return "samples"
    if name.endswith(".pts"):
        return "pts"
    raise ModelerError(
        f"{path}: not a sample set (.json), track (.csv), reference track "
        f"(.ref68.csv), .pts file or folder of .pts files"
    )


def _stem(path):
    name = Path(path).name
    for suffix in (".ref68.csv", ".csv", ".json", ".pts"):
        if name.lower().endswith(suffix):
            return name[: -len(suffix)]
    return name


class _Progress:
    """A counter on stderr for large inputs; silent for small ones."""

    def __init__(self, label, total, stream, every=500):
        self.label, self.total, self.stream, self.every = label, total, stream, every
        self.active = stream is not None and total >= every

    def update(self, done):
        if self.active and (done % self.every == 0 or done == self.total):
            end = "\n" if done == self.total else ""
            print(f"\r{self.label}: {done}/{self.total}", end=end, file=self.stream, flush=True)


def _from_samples(path, scheme, accepted_only):
    read_samples = _formats.get("read_samples")
    sset = read_samples(path, scheme=scheme)
    wanted = ("accepted",) if accepted_only else ("accepted", "corrected")
    chosen = [s for s in sset.samples if s.status in wanted]
    pts = [np.asarray(s.points, dtype=np.float64) for s in chosen]
    ids = [s.id for s in chosen]
    srcs = []
    for s in chosen:
        src = s.source or {}
        if "video" in src:
            srcs.append(f"{src['video']}#frame={src.get('frame')}")
        else:
            srcs.append(str(src.get("image", path)))
    return sset.scheme, pts, ids, srcs


def _from_pts_folder(path, scheme, progress_stream):
    read_pts = _formats.get("read_pts")
    p = Path(path)
    files = sorted(p.glob("*.pts")) if p.is_dir() else [p]
    if not files:
        raise ModelerError(f"{path}: folder has no .pts files")
    prog = _Progress(f"reading {path}", len(files), progress_stream)
    pts, ids, srcs = [], [], []
    for i, f in enumerate(files, 1):
        shape = read_pts(f, scheme=scheme)
        pts.append(np.asarray(shape.points, dtype=np.float64))
        ids.append(f.stem)
        srcs.append(str(f))
        prog.update(i)
    return scheme, pts, ids, srcs


def _track_scheme(track, path):
    load_scheme = _formats.get("load_scheme")
    name = track.scheme
    builtin = _formats.get("BUILTIN_SCHEMES")
    if name in builtin:
        return load_scheme(name)
    # A scheme file path in a track is relative to the track's folder.
    cand = Path(name)
    if not cand.is_absolute():
        cand = Path(path).parent / cand
    return load_scheme(str(cand))


def _from_track(path, scheme, given_scheme):
    read_track = _formats.get("read_track")
    track = read_track(path, scheme=scheme if given_scheme else None)
    sch = _track_scheme(track, path)
    ok = np.flatnonzero(np.asarray(track.success, dtype=bool))
    pts = [track.points[i] for i in ok]
    frames = np.asarray(track.frame)[ok]
    stem = _stem(track.source or path) if track.source else _stem(path)
    ids = [f"{stem}#{int(f)}" for f in frames]
    srcs = [f"{track.source or path}#frame={int(f)}" for f in frames]
    return sch, pts, ids, srcs


def _from_reference(path, scheme):
    read_ref = _formats.get("read_ref68")
    ref = read_ref(path)
    found = np.asarray(ref.found, dtype=bool)
    ok = np.flatnonzero(found)
    pts = list(np.asarray(ref.to_scheme(scheme), dtype=np.float64)[ok])
    frames = np.asarray(ref.frame)[ok]
    stem = _stem(path)
    ids = [f"{stem}#{int(f)}" for f in frames]
    srcs = [f"{Path(path).name}#frame={int(f)}" for f in frames]
    return scheme, pts, ids, srcs


def load_inputs(paths, scheme=None, accepted_only=False, progress_stream=sys.stderr, max_per_input=None):
    """Gather training shapes from every input.

    Parameters
    ----------
    paths : sequence of path-like
    scheme : str or Scheme, optional
        The scheme wanted (a built-in name or a scheme file).  Default: that
        of the sample sets and tracks given, else ``paper38``.
    accepted_only : bool
        From sample sets take only ``accepted`` samples, not ``corrected``
        ones.
    progress_stream : file or None
        Where to count progress on large inputs (None: nowhere).
    max_per_input : int, optional
        Take at most this many shapes from each input, evenly spaced, so that
        one long video does not outweigh the other people in the model.

    Returns
    -------
    TrainingSet

    Raises
    ------
    ModelerError
        Missing files, unknown kinds, inputs in different schemes, no usable
        shape at all, or shapes with unplaced points.
    mimic_formats.FormatError
        A file that does not follow the SPEC.
    """
    load_scheme = _formats.get("load_scheme")
    if not paths:
        raise ModelerError("no inputs given")
    for p in paths:
        if not os.path.exists(p):
            raise ModelerError(f"{p}: no such file or folder")
    given = scheme is not None
    kinds = [input_kind(p) for p in paths]
    target = load_scheme(scheme) if given else None
    if target is None:
        # A sample set or track names its scheme; let the first one decide.
        for p, k in zip(paths, kinds):
            if k == "samples":
                target = _formats.get("read_samples")(p).scheme
                break
            if k == "track":
                target = _track_scheme(_formats.get("read_track")(p), p)
                break
    if target is None:
        target = load_scheme(DEFAULT_SCHEME)

    all_pts, ids, srcs, counts = [], [], [], {}
    for p, k in zip(paths, kinds):
        if progress_stream is not None:
            print(f"reading {p} ({k})", file=progress_stream, flush=True)
        if k == "samples":
            sch, pts, i, s = _from_samples(p, target, accepted_only)
        elif k == "pts":
            sch, pts, i, s = _from_pts_folder(p, target, progress_stream)
        elif k == "track":
            sch, pts, i, s = _from_track(p, target, True)
        else:
            sch, pts, i, s = _from_reference(p, target)
        if sch.name != target.name or sch.n != target.n:
            raise ModelerError(
                f"{p}: is in scheme '{sch.name}' ({sch.n} points), the other "
                f"inputs are in '{target.name}' ({target.n} points)"
            )
        if max_per_input is not None and len(pts) > max_per_input:
            keep = np.unique(np.linspace(0, len(pts) - 1, max_per_input).round().astype(int))
            pts, i, s = [pts[k] for k in keep], [i[k] for k in keep], [s[k] for k in keep]
        for j, shape in enumerate(pts):
            if not np.all(np.isfinite(shape)):
                raise ModelerError(f"{p}: shape {i[j]} has unplaced or non-finite points")
        all_pts += pts
        ids += i
        srcs += s
        counts[str(p)] = len(pts)
    if not all_pts:
        raise ModelerError(
            "no usable shapes in the inputs (no accepted samples, successful track rows or found reference rows)"
        )
    # Ids must be unique for reports; the same video in two inputs repeats them.
    seen = {}
    for j, x in enumerate(ids):
        if x in seen:
            seen[x] += 1
            ids[j] = f"{x}~{seen[x]}"
        else:
            seen[x] = 0
    return TrainingSet(target, np.stack(all_pts), ids, srcs, counts)
