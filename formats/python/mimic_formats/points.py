"""One shape: ``mimic.points`` JSON, iBUG ``.pts`` and menpo ``.ljson``.

In memory a shape is an ``(n, 2)`` float64 array of ``(x, y)``, 0-based pixel
centres. A point that is **not placed** (``[null, null]`` in JSON) is a row of
NaN; :attr:`Points.placed` is the boolean mask of the placed ones.
"""

from __future__ import annotations

import re
from dataclasses import dataclass

import numpy as np

from . import _check as C
from .atomic import atomic_write_text
from .errors import FormatError
from .scheme import (
    Scheme,
    builtin_scheme,
    check_expected,
    ibug68_to_scheme,
    load_scheme,
    scheme_from_ref,
    scheme_to_ref,
)

__all__ = [
    "ImageRef",
    "Points",
    "read_points",
    "write_points",
    "points_from_dict",
    "read_pts",
    "write_pts",
    "read_ljson",
    "write_ljson",
]


@dataclass
class ImageRef:
    """The image a shape lies on; ``path`` relative to the points file's folder, or absolute."""

    path: str
    width: int
    height: int


@dataclass
class Points:
    """A shape in a scheme.

    Attributes
    ----------
    scheme : Scheme
    points : numpy.ndarray, (n, 2) float64
        ``(x, y)`` per point; NaN rows are points not placed.
    image : ImageRef or None

    Examples
    --------
    >>> import numpy as np
    >>> p = Points(builtin_scheme("paper38"), np.zeros((38, 2)))
    >>> p.points[1] = np.nan
    >>> int(p.placed.sum())
    37
    """

    scheme: Scheme
    points: np.ndarray
    image: ImageRef | None = None

    @property
    def placed(self) -> np.ndarray:
        """Boolean mask, (n,): True where the point is placed."""
        return ~np.isnan(np.asarray(self.points, dtype=np.float64)).any(axis=1)

    @property
    def n(self) -> int:
        return self.scheme.n


def _default_scheme_for(count: int, scheme, path, field: str) -> Scheme:
    """The scheme of an interchange file: the one given, else by point count."""
    if scheme is not None:
        return load_scheme(scheme)
    if count == 68:
        return builtin_scheme("ibug68")
    if count == 38:
        return builtin_scheme("paper38")
    raise FormatError(path, field, "68 or 38 points, or an explicit scheme", str(count))


def _fit_to_scheme(pts: np.ndarray, sch: Scheme, path, field: str) -> np.ndarray:
    """A 68-point shape read for another scheme goes through its iBUG-68 correspondences."""
    if len(pts) == sch.n:
        return pts
    if len(pts) == 68:
        try:
            return ibug68_to_scheme(pts, sch)
        except FormatError as exc:
            raise FormatError(path, exc.field, exc.expected, exc.found) from None
    raise FormatError(path, field, f"{sch.n} points (scheme {sch.name}) or 68", str(len(pts)))


# ---------------------------------------------------------------- mimic.points


def points_from_dict(doc: dict, path="<points>", scheme=None) -> Points:
    """Validate a parsed ``mimic.points`` object (see :func:`read_points`).

    Examples
    --------
    >>> doc = {"format": "mimic.points", "version": 1, "scheme": "ibug68",
    ...        "image": None, "points": [[1.0, 2.0]] * 67 + [[None, None]]}
    >>> points_from_dict(doc).placed.sum()
    np.int64(67)
    """
    C.check_format_version(doc, "mimic.points", path)
    sch = scheme_from_ref(C.need(doc, "scheme", path, ""), path)
    check_expected(sch, scheme, path)
    image = doc.get("image")
    img = None
    if image is not None:
        image = C.as_obj(image, path, "image")
        ip = C.as_str(C.need(image, "path", path, "image"), path, "image.path")
        w = C.as_int(C.need(image, "width", path, "image"), path, "image.width")
        h = C.as_int(C.need(image, "height", path, "image"), path, "image.height")
        if w <= 0:
            raise FormatError(path, "image.width", "a positive integer", str(w))
        if h <= 0:
            raise FormatError(path, "image.height", "a positive integer", str(h))
        img = ImageRef(ip, w, h)
    pts = C.as_coords(C.need(doc, "points", path, ""), sch.n, path, "points", allow_null=True)
    return Points(sch, pts, img)


def _points_to_dict(obj: Points) -> dict:
    pts = np.asarray(obj.points, dtype=np.float64)
    return {
        "format": "mimic.points",
        "version": 1,
        "scheme": scheme_to_ref(obj.scheme),
        "image": None
        if obj.image is None
        else {"path": obj.image.path, "width": int(obj.image.width), "height": int(obj.image.height)},
        "points": C.coords_to_json(pts),
    }


def _check_half_nan(obj: Points, path) -> None:
    pts = np.asarray(obj.points, dtype=np.float64)
    if pts.ndim != 2 or pts.shape[1] != 2:
        raise FormatError(path, "points", "shape (n, 2)", str(pts.shape))
    for i, row in enumerate(pts):
        if np.isnan(row).any() and not np.isnan(row).all():
            raise FormatError(path, f"points[{i}]", "both coordinates or neither", row.tolist())
        if np.isinf(row).any():
            raise FormatError(path, f"points[{i}]", "finite numbers", row.tolist())


def read_points(path, scheme=None) -> Points:
    """Read a ``mimic.points`` JSON file.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        Expected scheme (name, path or object); a file in another scheme is rejected.

    Returns
    -------
    Points
        Points not placed are NaN rows.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os, numpy as np
    >>> p = os.path.join(tempfile.mkdtemp(), "a.json")
    >>> write_points(p, Points(builtin_scheme("paper38"), np.ones((38, 2))))
    >>> read_points(p, scheme="paper38").points.shape
    (38, 2)
    """
    return points_from_dict(C.load_json_object(path), path, scheme)


def write_points(path, obj: Points) -> None:
    """Write a ``mimic.points`` JSON file atomically; NaN rows become ``[null, null]``.

    Examples
    --------
    >>> import tempfile, os, numpy as np
    >>> p = os.path.join(tempfile.mkdtemp(), "a.json")
    >>> write_points(p, Points(builtin_scheme("ibug68"), np.zeros((68, 2))))
    """
    _check_half_nan(obj, path)
    C.write_json_checked(path, _points_to_dict(obj), points_from_dict)


# ---------------------------------------------------------------- iBUG .pts


def read_pts(path, scheme=None) -> Points:
    """Read an iBUG ``.pts`` file (1-based) into 0-based :class:`Points`.

    A 68-point file read for a scheme other than ``ibug68`` is converted through
    the scheme's correspondences. Without ``scheme``, 68 points mean ``ibug68``
    and 38 mean ``paper38``.

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "a.pts")
    >>> body = "\\n".join("1 1" for _ in range(68))
    >>> _ = open(p, "w").write("version: 1\\nn_points: 68\\n{\\n" + body + "\\n}\\n")
    >>> read_pts(p).points[0].tolist()      # 1-based (1, 1) is pixel (0, 0)
    [0.0, 0.0]
    >>> read_pts(p, scheme="paper38").points.shape
    (38, 2)
    """
    text = C.read_text(path)
    lines = [l.strip() for l in re.split(r"\r\n|\n|\r", text)]
    lines = [l for l in lines if l]
    if not lines:
        raise FormatError(path, "version", "a 'version: 1' header", "an empty file")

    def header(i, key):
        if i >= len(lines):
            raise FormatError(path, key, f"a '{key}:' line", "end of file")
        k, sep, v = lines[i].partition(":")
        if not sep or k.strip() != key:
            raise FormatError(path, key, f"a '{key}:' line", C.describe(lines[i]))
        return v.strip()

    v = header(0, "version")
    if v not in ("1", "1.0"):
        raise FormatError(path, "version", "1", C.describe(v))
    nv = header(1, "n_points")
    if not nv.isdigit() or int(nv) < 1:
        raise FormatError(path, "n_points", "a positive integer", C.describe(nv))
    count = int(nv)
    if len(lines) < 3 or lines[2] != "{":
        raise FormatError(path, "{", "an opening '{' line", C.describe(lines[2] if len(lines) > 2 else "end of file"))
    body = lines[3:]
    # Read as a stream, the way the Rust reader does: n_points lines of 'x y',
    # then '}'; the error names the first line that is not what it should be.
    for i in range(count):
        if i >= len(body) or body[i] == "}":
            raise FormatError(
                path, f"points[{i}]", "an 'x y' line", C.describe(body[i]) if i < len(body) else "end of file"
            )
    if len(body) <= count or body[count] != "}":
        raise FormatError(
            path,
            "}",
            f"a closing '}}' after n_points = {count} lines",
            C.describe(body[count]) if len(body) > count else "end of file",
        )
    if body[count + 1 :]:
        raise FormatError(path, "}", "nothing after the closing '}'", C.describe(body[count + 1]))
    pts = np.empty((count, 2))
    for i, line in enumerate(body[:count]):
        cells = line.split()
        if len(cells) != 2:
            raise FormatError(path, f"points[{i}]", "'x y'", C.describe(line))
        # 1-based on disk, 0-based in memory.
        pts[i, 0] = C.parse_float_cell(cells[0], path, f"points[{i}]") - 1.0
        pts[i, 1] = C.parse_float_cell(cells[1], path, f"points[{i}]") - 1.0
    sch = _default_scheme_for(count, scheme, path, "n_points")
    pts = _fit_to_scheme(pts, sch, path, "n_points")
    return Points(sch, pts, None)


def write_pts(path, obj: Points) -> None:
    """Write an iBUG ``.pts`` file (adds 1: 1-based on disk). Every point must be placed.

    Examples
    --------
    >>> import tempfile, os, numpy as np
    >>> p = os.path.join(tempfile.mkdtemp(), "a.pts")
    >>> write_pts(p, Points(builtin_scheme("ibug68"), np.zeros((68, 2))))
    >>> open(p).read().splitlines()[3]
    '1 1'
    """
    _check_half_nan(obj, path)
    pts = np.asarray(obj.points, dtype=np.float64)
    if pts.shape != (obj.scheme.n, 2):
        raise FormatError(path, "points", f"shape ({obj.scheme.n}, 2)", str(pts.shape))
    missing = np.flatnonzero(np.isnan(pts).any(axis=1))
    if len(missing):
        raise FormatError(path, f"points[{missing[0]}]", "a placed point (.pts has no 'not placed')", "null")
    out = ["version: 1", f"n_points: {len(pts)}", "{"]
    out += [f"{C.fmt_float(x + 1.0)} {C.fmt_float(y + 1.0)}" for x, y in pts]
    out.append("}")
    atomic_write_text(path, "\n".join(out) + "\n")


# ---------------------------------------------------------------- menpo .ljson


def read_ljson(path, scheme=None) -> Points:
    """Read a menpo ``.ljson`` file (``[y, x]``, 0-based; versions 1 and 2).

    ``null`` coordinates are points not placed (NaN rows). Without ``scheme``,
    68 points mean ``ibug68`` and 38 mean ``paper38``; a 68-point file read for
    another scheme is converted, as for ``.pts``.

    Examples
    --------
    >>> import tempfile, os, json
    >>> p = os.path.join(tempfile.mkdtemp(), "a.ljson")
    >>> doc = {"version": 2, "landmarks": {"points": [[2.0, 1.0]] * 38, "connectivity": []}, "labels": []}
    >>> _ = open(p, "w").write(json.dumps(doc))
    >>> read_ljson(p).points[0].tolist()    # [y, x] on disk
    [1.0, 2.0]
    """
    doc = C.load_json_object(path)
    v = C.need(doc, "version", path, "")
    if isinstance(v, bool) or v not in (1, 2) or not isinstance(v, int):
        raise FormatError(path, "version", "1 or 2", C.describe(v))
    lm = C.as_obj(C.need(doc, "landmarks", path, ""), path, "landmarks")
    raw = C.need(lm, "points", path, "landmarks")
    yx = C.as_coords(raw, None, path, "landmarks.points", allow_null=True)
    if len(yx) == 0:
        raise FormatError(path, "landmarks.points", "at least 1 point", "none")
    pts = yx[:, ::-1].copy()
    sch = _default_scheme_for(len(pts), scheme, path, "landmarks.points")
    pts = _fit_to_scheme(pts, sch, path, "landmarks.points")
    return Points(sch, pts, None)


def write_ljson(path, obj: Points) -> None:
    """Write a menpo ``.ljson`` v2 file: ``[y, x]``, connectivity from the scheme's lines, labels from its groups.

    Examples
    --------
    >>> import tempfile, os, numpy as np
    >>> p = os.path.join(tempfile.mkdtemp(), "a.ljson")
    >>> write_ljson(p, Points(builtin_scheme("paper38"), np.zeros((38, 2))))
    >>> read_ljson(p).scheme.name
    'paper38'
    """
    _check_half_nan(obj, path)
    pts = np.asarray(obj.points, dtype=np.float64)
    sch = obj.scheme
    if pts.shape != (sch.n, 2):
        raise FormatError(path, "points", f"shape ({sch.n}, 2)", str(pts.shape))
    conn = []
    for line in sch.lines:
        p = list(line.points)
        conn += [[a, b] for a, b in zip(p, p[1:])]
        if line.closed and len(p) > 2:
            conn.append([p[-1], p[0]])
    labels = [{"label": g, "mask": [i for i, sp in enumerate(sch.points) if sp.group == g]} for g in sch.groups]
    doc = {
        "version": 2,
        "landmarks": {"points": C.coords_to_json(pts[:, ::-1]), "connectivity": conn},
        "labels": labels,
    }
    atomic_write_text(path, C.dump_json(doc))
