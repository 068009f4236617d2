"""Per-frame tracker output (``mimic.track``, CSV in OpenFace's conventions).

Read into numpy arrays; no pandas needed (but ``pandas.read_csv(path,
comment="#")`` reads the files too).
"""

from __future__ import annotations

import itertools
import math
import re
import urllib.parse
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _check as C
from .atomic import atomic_write_text
from .errors import FormatError
from .scheme import BUILTIN_SCHEMES, builtin_scheme, load_scheme

__all__ = ["Track", "read_track", "write_track", "POSE_COLUMNS"]

POSE_COLUMNS = ("pose_x", "pose_y", "pose_scale", "pose_roll")
_INDEXED = re.compile(r"(x|y|p)_(\d+)|e_(\d+)")


@dataclass
class Track:
    """A track: one row per frame.

    Attributes
    ----------
    scheme : str
        A built-in name, or the path of a scheme file (as in the file's first line).
    n, m : int
        Points and expression coefficients (``m = 0`` without a model).
    frame : numpy.ndarray, int64 (F,)
    timestamp, confidence : numpy.ndarray, float64 (F,)
    success : numpy.ndarray, bool (F,)
    points : numpy.ndarray, float64 (F, n, 2)
        NaN where a lost frame's cell was empty.
    e : numpy.ndarray (F, m) or None
        None exactly when ``m == 0``.
    pose : numpy.ndarray (F, 4) or None
        ``pose_x, pose_y, pose_scale, pose_roll``.
    p : numpy.ndarray (F, n) or None
        Per-point confidence.
    model, source : str or None
    e_origin : str or None
        Where ``e = 0`` lies: ``"enrolled"`` (the tracker's default: the model
        re-centred on the enrollment's first view) or ``"model"`` (its own mean).

    Examples
    --------
    >>> t = Track("paper38", 38, 0, np.array([0]), np.array([0.0]), np.array([0.9]),
    ...           np.array([True]), np.zeros((1, 38, 2)))
    >>> len(t)
    1
    """

    scheme: str
    n: int
    m: int
    frame: np.ndarray
    timestamp: np.ndarray
    confidence: np.ndarray
    success: np.ndarray
    points: np.ndarray
    e: np.ndarray | None = None
    pose: np.ndarray | None = None
    p: np.ndarray | None = None
    model: str | None = None
    source: str | None = None
    e_origin: str | None = None

    def __len__(self) -> int:
        return int(np.asarray(self.frame).shape[0])


def _enc(s: str) -> str:
    # Header values cannot hold spaces; percent-encode them (and '%' itself, so
    # that decoding gives the value back).
    return "".join(f"%{ord(ch):02X}" if ch == "%" or ch.isspace() else ch for ch in s)


def _parse_header(line: str, path) -> dict:
    if not line.startswith("#"):
        raise FormatError(path, "format", "a first line '# format=mimic.track version=1 ...'", C.describe(line))
    kv = {}
    for tok in line[1:].split():
        k, sep, v = tok.partition("=")
        if not sep or not k:
            raise FormatError(path, "header", "key=value pairs", C.describe(tok))
        kv[k] = urllib.parse.unquote(v)
    if "format" not in kv:
        raise FormatError(path, "format", "format=mimic.track", "missing")
    if kv["format"] != "mimic.track":
        raise FormatError(path, "format", "mimic.track", C.describe(kv["format"]))
    if kv.get("version") != "1":
        raise FormatError(path, "version", "1", C.describe(kv.get("version", "missing")))
    for key in ("scheme", "n", "m"):
        if key not in kv:
            raise FormatError(path, key, "present in the first line", "missing")
    if not kv["scheme"]:
        raise FormatError(path, "scheme", "a scheme name or path", '""')
    for key, lo in (("n", 1), ("m", 0)):
        if not kv[key].isdigit() or int(kv[key]) < lo:
            raise FormatError(path, key, f"an integer >= {lo}", C.describe(kv[key]))
    return kv


def _check_scheme(kv: dict, path, expected) -> None:
    n = int(kv["n"])
    name = kv["scheme"]
    if name in BUILTIN_SCHEMES and builtin_scheme(name).n != n:
        raise FormatError(path, "n", f"{builtin_scheme(name).n} (scheme {name})", str(n))
    if expected is None:
        return
    exp = load_scheme(expected)
    if name in BUILTIN_SCHEMES:
        actual = name
    else:
        p = Path(name)
        if not p.is_absolute():
            p = Path(path).parent / p
        actual = load_scheme(p).name
    if actual != exp.name:
        raise FormatError(path, "scheme", f'scheme "{exp.name}"', C.describe(actual))
    if n != exp.n:
        raise FormatError(path, "n", f"{exp.n} (scheme {exp.name})", str(n))


def _parse(text: str, path, expected=None) -> Track:
    lines = re.split(r"\r\n|\n|\r", text)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise FormatError(path, "format", "a first line '# format=mimic.track version=1 ...'", "an empty file")
    kv = _parse_header(lines[0], path)
    _check_scheme(kv, path, expected)
    n, m = int(kv["n"]), int(kv["m"])
    if len(lines) < 2:
        raise FormatError(path, "header", "a line of column names", "end of file")
    cols = lines[1].split(",")
    where = {}
    for j, c in enumerate(cols):
        c = c.strip()
        if c in where:
            raise FormatError(path, c, "each column once", "twice")
        where[c] = j
        mt = _INDEXED.fullmatch(c)
        if mt and mt.group(1):
            if int(mt.group(2)) >= n:
                raise FormatError(path, c, f"point columns for i < n = {n}", c)
        elif mt and (int(mt.group(3)) > m or int(mt.group(3)) < 1):
            raise FormatError(path, c, f"e_1 ... e_{m} (m = {m})", c)
    # Lazily: a header claiming n = 10**12 fails at the first missing column
    # instead of building a trillion names.
    required = itertools.chain(
        ["frame", "timestamp", "confidence", "success"],
        (f"x_{i}" for i in range(n)),
        (f"y_{i}" for i in range(n)),
        (f"e_{k}" for k in range(1, m + 1)),
    )
    for c in required:
        if c not in where:
            raise FormatError(path, c, "a column", "missing")
    npose = sum(c in where for c in POSE_COLUMNS)
    if npose not in (0, 4):
        missing = next(c for c in POSE_COLUMNS if c not in where)
        raise FormatError(path, missing, "all four pose columns or none", "missing")
    has_p = any(f"p_{i}" in where for i in range(n))
    if has_p:
        for i in range(n):
            if f"p_{i}" not in where:
                raise FormatError(path, f"p_{i}", "all n per-point confidence columns or none", "missing")
    rows = lines[2:]
    F = len(rows)
    frame = np.zeros(F, dtype=np.int64)
    ts, conf = np.zeros(F), np.zeros(F)
    succ = np.zeros(F, dtype=bool)
    xy = np.full((F, n, 2), np.nan)
    e = np.full((F, m), np.nan) if m else None
    pose = np.full((F, 4), np.nan) if npose else None
    pc = np.full((F, n), np.nan) if has_p else None
    ix = [where[f"x_{i}"] for i in range(n)]
    iy = [where[f"y_{i}"] for i in range(n)]
    ie = [where[f"e_{k}"] for k in range(1, m + 1)]
    ipose = [where[c] for c in POSE_COLUMNS] if npose else []
    ip = [where[f"p_{i}"] for i in range(n)] if has_p else []
    ncols = len(cols)
    for r, line in enumerate(rows):
        rf = f"rows[{r}]"
        cells = line.split(",")
        if len(cells) != ncols:
            raise FormatError(path, rf, f"{ncols} cells (line {r + 3})", str(len(cells)))
        fr = C.parse_int_cell(cells[where["frame"]], path, rf + ".frame")
        if fr < 0 or (r and fr <= frame[r - 1]):
            raise FormatError(
                path, rf + ".frame", f"increasing frame numbers >= 0 (> {frame[r - 1]})" if r else ">= 0", str(fr)
            )
        frame[r] = fr
        s = cells[where["success"]].strip()
        if s not in ("0", "1"):
            raise FormatError(path, rf + ".success", "0 or 1", C.describe(s))
        ok = s == "1"
        succ[r] = ok
        ts[r] = C.parse_float_cell(cells[where["timestamp"]].strip(), path, rf + ".timestamp")
        conf[r] = _cell(cells, where["confidence"], path, rf + ".confidence", True, (0.0, 1.0))

        # Bound now: the cells, row name and success of this row (B023).
        def get(j, name, rng=None, cells=cells, rf=rf, ok=ok):
            return _cell(cells, j, path, f"{rf}.{name}", ok, rng)

        for i in range(n):
            xy[r, i, 0] = get(ix[i], f"x_{i}")
            xy[r, i, 1] = get(iy[i], f"y_{i}")
        for k, j in enumerate(ie):
            e[r, k] = get(j, f"e_{k + 1}")
        for k, j in enumerate(ipose):
            pose[r, k] = get(j, POSE_COLUMNS[k])
        for i, j in enumerate(ip):
            pc[r, i] = get(j, f"p_{i}", (0.0, 1.0))
    return Track(
        kv["scheme"],
        n,
        m,
        frame,
        ts,
        conf,
        succ,
        xy,
        e,
        pose,
        pc,
        kv.get("model"),
        kv.get("source"),
        kv.get("e_origin"),
    )


def _cell(cells, j, path, field, required: bool, rng=None) -> float:
    s = cells[j].strip()
    if not s:
        if required:
            raise FormatError(path, field, "a finite number (success = 1 rows are filled)", "an empty cell")
        return math.nan
    v = C.parse_float_cell(s, path, field)
    if rng is not None and not rng[0] <= v <= rng[1]:
        raise FormatError(path, field, f"a value in [{rng[0]:g}, {rng[1]:g}]", s)
    return v


def read_track(path, scheme=None) -> Track:
    """Read a ``mimic.track`` CSV.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        Expected scheme (checked against the first line's ``scheme`` and ``n``).

    Returns
    -------
    Track
        Empty cells of lost frames are NaN.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "t.csv")
    >>> t = Track("paper38", 38, 0, np.array([0, 1]), np.array([0.0, 0.04]), np.array([0.9, 0.0]),
    ...           np.array([True, False]), np.stack([np.ones((38, 2)), np.full((38, 2), np.nan)]))
    >>> write_track(p, t)
    >>> read_track(p, scheme="paper38").success.tolist()
    [True, False]
    """
    text = C.read_text(path)
    return _parse(text, path, scheme)


def _render(t: Track) -> str:
    n, m = int(t.n), int(t.m)
    head = f"# format=mimic.track version=1 scheme={_enc(t.scheme)} n={n} m={m}"
    if t.model is not None:
        head += f" model={_enc(t.model)}"
    if t.source is not None:
        head += f" source={_enc(t.source)}"
    if t.e_origin is not None:
        head += f" e_origin={_enc(t.e_origin)}"
    cols = ["frame", "timestamp", "confidence", "success"] + [f"x_{i}" for i in range(n)] + [f"y_{i}" for i in range(n)]
    cols += [f"e_{k}" for k in range(1, m + 1)]
    if t.pose is not None:
        cols += list(POSE_COLUMNS)
    if t.p is not None:
        cols += [f"p_{i}" for i in range(n)]
    out = [head, ",".join(cols)]
    F = len(t)
    pts = np.asarray(t.points, dtype=np.float64).reshape(F, n, 2)
    parts = [
        np.asarray(t.timestamp, dtype=np.float64).reshape(F, 1),
        np.asarray(t.confidence, dtype=np.float64).reshape(F, 1),
    ]
    rest = [pts[:, :, 0], pts[:, :, 1]]
    if m:
        rest.append(np.asarray(t.e, dtype=np.float64).reshape(F, m))
    if t.pose is not None:
        rest.append(np.asarray(t.pose, dtype=np.float64).reshape(F, 4))
    if t.p is not None:
        rest.append(np.asarray(t.p, dtype=np.float64).reshape(F, n))
    vals = np.concatenate(parts + rest, axis=1)
    fmt = lambda v: "" if math.isnan(v) else C.fmt_float(v)  # noqa: E731
    for r in range(F):
        row = [str(int(t.frame[r])), fmt(vals[r, 0]), fmt(vals[r, 1]), "1" if t.success[r] else "0"]
        row += [fmt(v) for v in vals[r, 2:]]
        out.append(",".join(row))
    return "\n".join(out) + "\n"


def write_track(path, t: Track) -> None:
    """Write a ``mimic.track`` CSV atomically (the text is checked by the reader first).

    NaN values are written as empty cells, which only lost (``success = 0``) rows may have.

    Examples
    --------
    See :func:`read_track`.
    """
    if (t.e is None) != (int(t.m) == 0):
        raise FormatError(
            path, "m", "e given exactly when m > 0", f"m = {t.m}, e {'missing' if t.e is None else 'given'}"
        )
    text = _render(t)
    _parse(text, path)
    atomic_write_text(path, text)
