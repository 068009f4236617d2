"""dlib reference tracks (``*.ref68.csv``): import for benchmarks and model building.

Header ``frame,found,x0,y0,...,x67,y67``; rows with ``found = 0`` have empty
coordinates. 0-based pixel centres, iBUG-68 order.
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass

import numpy as np

from . import _check as C
from .atomic import atomic_write_text
from .errors import FormatError

__all__ = ["Ref68", "read_ref68", "write_ref68", "REF68_COLUMNS"]

REF68_COLUMNS = ["frame", "found"] + [f"{a}{i}" for i in range(68) for a in "xy"]


@dataclass
class Ref68:
    """A reference track.

    Attributes
    ----------
    frame : numpy.ndarray, int64 (F,)
    found : numpy.ndarray, bool (F,)
    points : numpy.ndarray, float64 (F, 68, 2)
        NaN in rows not found.

    Examples
    --------
    >>> r = Ref68(np.array([0]), np.array([True]), np.zeros((1, 68, 2)))
    >>> len(r)
    1
    """

    frame: np.ndarray
    found: np.ndarray
    points: np.ndarray

    def __len__(self) -> int:
        return int(np.asarray(self.frame).shape[0])

    def to_scheme(self, scheme) -> np.ndarray:
        """All frames converted into ``scheme`` (centroids of iBUG-68 points): (F, n, 2).

        Examples
        --------
        >>> r = Ref68(np.array([0]), np.array([True]), np.zeros((1, 68, 2)))
        >>> r.to_scheme("paper38").shape
        (1, 38, 2)
        """
        from .scheme import ibug68_to_scheme

        return np.array([ibug68_to_scheme(p, scheme) for p in self.points]).reshape(len(self), -1, 2)


def read_ref68(path) -> Ref68:
    """Read a dlib reference CSV.

    Raises
    ------
    FormatError
        Wrong header, bad cell, a found row with an empty cell, frames not increasing.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.ref68.csv")
    >>> write_ref68(p, Ref68(np.array([0, 1]), np.array([True, False]),
    ...                      np.stack([np.ones((68, 2)), np.full((68, 2), np.nan)])))
    >>> read_ref68(p).found.tolist()
    [True, False]
    """
    text = C.read_text(path)
    lines = re.split(r"\r\n|\n|\r", text)
    while lines and not lines[-1].strip():
        lines.pop()
    if not lines:
        raise FormatError(path, "header", "frame,found,x0,y0,...,x67,y67", "an empty file")
    cols = [c.strip() for c in lines[0].split(",")]
    if cols != REF68_COLUMNS:
        bad = next(
            (i for i, (a, b) in enumerate(zip(cols, REF68_COLUMNS)) if a != b), min(len(cols), len(REF68_COLUMNS))
        )
        want = REF68_COLUMNS[bad] if bad < len(REF68_COLUMNS) else "end of line"
        got = cols[bad] if bad < len(cols) else "end of line"
        raise FormatError(path, "header", f"frame,found,x0,y0,...,x67,y67 (column {bad}: {want})", C.describe(got))
    rows = lines[1:]
    F = len(rows)
    frame = np.zeros(F, dtype=np.int64)
    found = np.zeros(F, dtype=bool)
    pts = np.full((F, 68, 2), np.nan)
    for r, line in enumerate(rows):
        rf = f"rows[{r}]"
        cells = line.split(",")
        if len(cells) != 138:
            raise FormatError(path, rf, f"138 cells (line {r + 2})", str(len(cells)))
        fr = C.parse_int_cell(cells[0], path, rf + ".frame")
        if fr < 0 or (r and fr <= frame[r - 1]):
            raise FormatError(path, rf + ".frame", "increasing frame numbers >= 0", str(fr))
        frame[r] = fr
        f = cells[1].strip()
        if f not in ("0", "1"):
            raise FormatError(path, rf + ".found", "0 or 1", C.describe(f))
        found[r] = f == "1"
        for k in range(136):
            s = cells[2 + k].strip()
            name = f"{rf}.{'xy'[k % 2]}{k // 2}"
            if not s:
                if found[r]:
                    raise FormatError(path, name, "a number (found = 1)", "an empty cell")
                continue
            v = C.parse_float_cell(s, path, name)
            # A row not found has no points, whatever its cells say.
            if found[r]:
                pts[r, k // 2, k % 2] = v
    return Ref68(frame, found, pts)


def write_ref68(path, ref: Ref68) -> None:
    """Write a reference CSV (rows not found get empty coordinates), atomically.

    Examples
    --------
    See :func:`read_ref68`.
    """
    out = [",".join(REF68_COLUMNS)]
    pts = np.asarray(ref.points, dtype=np.float64).reshape(len(ref), 68, 2)
    for r in range(len(ref)):
        ok = bool(ref.found[r])
        cells = [str(int(ref.frame[r])), "1" if ok else "0"]
        for x, y in pts[r]:
            for v in (x, y):
                if ok and not math.isfinite(v):
                    raise FormatError(path, f"rows[{r}]", "finite points in a found row", repr(float(v)))
                cells.append(C.fmt_float(v) if ok else "")
        out.append(",".join(cells))
    atomic_write_text(path, "\n".join(out) + "\n")
