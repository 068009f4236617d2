"""Landmark schemes (``mimic.scheme``): built-ins, loading, validation, iBUG-68 conversion."""

from __future__ import annotations

import functools
import re
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from . import _check as C
from .errors import FormatError

__all__ = [
    "SchemePoint",
    "SchemeLine",
    "Scheme",
    "BUILTIN_SCHEMES",
    "SCHEMES_DIR",
    "builtin_scheme",
    "load_scheme",
    "read_scheme",
    "write_scheme",
    "scheme_from_dict",
    "ibug68_to_scheme",
]

#: Folder of the built-in scheme files (the install is always editable).
SCHEMES_DIR = Path(__file__).resolve().parents[2] / "schemes"
#: Names of the built-in schemes.
BUILTIN_SCHEMES = ("paper38", "ibug68")

_NAME = re.compile(r"[a-z0-9_-]+")


@dataclass(frozen=True)
class SchemePoint:
    """One landmark: its name, group and iBUG-68 correspondence (None: none)."""

    name: str
    group: str
    ibug68: tuple[int, ...] | None


@dataclass(frozen=True)
class SchemeLine:
    """A polyline to draw, by point index."""

    points: tuple[int, ...]
    closed: bool = False


@dataclass(frozen=True)
class Scheme:
    """A landmark scheme (SPEC.md, "scheme").

    Build one with :func:`builtin_scheme`, :func:`load_scheme`,
    :func:`read_scheme` or :func:`scheme_from_dict`; those validate it.

    Examples
    --------
    >>> s = builtin_scheme("paper38")
    >>> s.n, s.points[17].name
    (38, 'pupil_r')
    >>> s.index("mouth_r_corner")
    28
    """

    name: str
    description: str
    groups: tuple[str, ...]
    points: tuple[SchemePoint, ...]
    lines: tuple[SchemeLine, ...] = ()
    mirror: tuple[tuple[int, int], ...] = ()

    @property
    def n(self) -> int:
        """Number of points."""
        return len(self.points)

    @property
    def point_names(self) -> list[str]:
        """Point names in index order."""
        return [p.name for p in self.points]

    def index(self, name: str) -> int:
        """Index of the point called ``name`` (KeyError if none)."""
        for i, p in enumerate(self.points):
            if p.name == name:
                return i
        raise KeyError(name)

    @property
    def is_builtin(self) -> bool:
        """True when this is exactly one of the built-in schemes (files then name it)."""
        return self.name in BUILTIN_SCHEMES and self == builtin_scheme(self.name)

    def to_dict(self) -> dict:
        """The scheme as its JSON object."""
        return {
            "format": "mimic.scheme",
            "version": 1,
            "name": self.name,
            "description": self.description,
            "groups": list(self.groups),
            "points": [
                {"name": p.name, "group": p.group, "ibug68": None if p.ibug68 is None else list(p.ibug68)}
                for p in self.points
            ],
            "lines": [{"points": list(l.points), "closed": l.closed} for l in self.lines],
            "mirror": [list(m) for m in self.mirror],
        }

    def to_json(self) -> str:
        """The scheme as JSON text (what NPZ files store in ``scheme_json``)."""
        return C.dump_json(self.to_dict())

    def from_ibug68(self, shape68) -> np.ndarray:
        """Convert an iBUG-68 shape into this scheme; see :func:`ibug68_to_scheme`."""
        return ibug68_to_scheme(shape68, self)


def scheme_from_dict(doc, path="<scheme>", field: str = "") -> Scheme:
    """Validate a scheme JSON object and build a :class:`Scheme`.

    Parameters
    ----------
    doc : dict
        The parsed JSON object.
    path : str
        File name for error messages.
    field : str
        Field path of the object inside its file (``"scheme"`` when embedded).

    Raises
    ------
    FormatError
        Whatever SPEC.md's scheme section forbids.

    Examples
    --------
    >>> s = scheme_from_dict({"format": "mimic.scheme", "version": 1, "name": "two",
    ...     "description": "", "groups": ["g"], "points": [
    ...     {"name": "a", "group": "g", "ibug68": [36]},
    ...     {"name": "b", "group": "g", "ibug68": None}], "lines": [], "mirror": [[0, 1]]})
    >>> s.n
    2
    """
    f = lambda k: C.sub(field, k)  # noqa: E731
    doc = C.as_obj(doc, path, field or C.FILE)
    fmt = C.need(doc, "format", path, field)
    if fmt != "mimic.scheme":
        raise FormatError(path, f("format"), '"mimic.scheme"', C.describe(fmt))
    ver = C.need(doc, "version", path, field)
    if isinstance(ver, bool) or not isinstance(ver, int) or ver != 1:
        raise FormatError(path, f("version"), "1", C.describe(ver))
    name = C.as_str(C.need(doc, "name", path, field), path, f("name"))
    if not _NAME.fullmatch(name):
        raise FormatError(path, f("name"), "a name of [a-z0-9_-]+", C.describe(name))
    description = C.as_str(C.need(doc, "description", path, field), path, f("description"))
    groups_raw = C.as_list(C.need(doc, "groups", path, field), path, f("groups"))
    groups = []
    for i, g in enumerate(groups_raw):
        g = C.as_str(g, path, C.sub(f("groups"), i))
        if g in groups:
            raise FormatError(path, C.sub(f("groups"), i), "unique group names", C.describe(g))
        groups.append(g)
    pts_raw = C.as_list(C.need(doc, "points", path, field), path, f("points"))
    if not pts_raw:
        raise FormatError(path, f("points"), "at least 1 point", "none")
    points, names = [], set()
    for i, p in enumerate(pts_raw):
        pf = C.sub(f("points"), i)
        p = C.as_obj(p, path, pf)
        pn = C.as_str(C.need(p, "name", path, pf), path, pf + ".name")
        if not pn:
            raise FormatError(path, pf + ".name", "a non-empty name", '""')
        if pn in names:
            raise FormatError(path, pf + ".name", "a unique name", C.describe(pn))
        names.add(pn)
        pg = C.as_str(C.need(p, "group", path, pf), path, pf + ".group")
        if pg not in groups:
            raise FormatError(path, pf + ".group", "one of groups", C.describe(pg))
        ib = C.need(p, "ibug68", path, pf)
        if ib is not None:
            ib = C.as_list(ib, path, pf + ".ibug68")
            if not ib:
                raise FormatError(path, pf + ".ibug68", "a non-empty list of iBUG-68 indices or null", "[]")
            for j, k in enumerate(ib):
                kf = C.sub(pf + ".ibug68", j)
                k = C.as_int(k, path, kf)
                if not 0 <= k <= 67:
                    raise FormatError(path, kf, "an index in 0..67", str(k))
            ib = tuple(ib)
        points.append(SchemePoint(pn, pg, ib))
    n = len(points)

    def index(v, fld):
        v = C.as_int(v, path, fld)
        if not 0 <= v < n:
            raise FormatError(path, fld, f"a point index in 0..{n - 1}", str(v))
        return v

    lines = []
    for i, l in enumerate(C.as_list(C.need(doc, "lines", path, field), path, f("lines"))):
        lf = C.sub(f("lines"), i)
        l = C.as_obj(l, path, lf)
        lp = C.as_list(C.need(l, "points", path, lf), path, lf + ".points")
        if len(lp) < 2:
            raise FormatError(path, lf + ".points", "at least 2 points", str(len(lp)))
        lp = tuple(index(v, C.sub(lf + ".points", j)) for j, v in enumerate(lp))
        closed = C.as_bool(C.need(l, "closed", path, lf), path, lf + ".closed")
        lines.append(SchemeLine(lp, closed))
    mirror, seen = [], set()
    for i, m in enumerate(C.as_list(C.need(doc, "mirror", path, field), path, f("mirror"))):
        mf = C.sub(f("mirror"), i)
        if not isinstance(m, list) or len(m) != 2:
            raise FormatError(path, mf, "a pair [i, j]", C.describe(m))
        a, b = index(m[0], C.sub(mf, 0)), index(m[1], C.sub(mf, 1))
        if a == b:
            raise FormatError(path, mf, "two different points", f"[{a}, {b}]")
        for v in (a, b):
            if v in seen:
                raise FormatError(path, mf, "each point in at most one pair", f"point {v} again")
            seen.add(v)
        mirror.append((a, b))
    return Scheme(name, description, tuple(groups), tuple(points), tuple(lines), tuple(mirror))


@functools.cache
def _builtin(name: str) -> Scheme:
    path = SCHEMES_DIR / f"{name}.json"
    s = scheme_from_dict(C.load_json_object(path), path)
    if s.name != name:
        raise FormatError(path, "name", f'"{name}"', C.describe(s.name))
    return s


def builtin_scheme(name: str) -> Scheme:
    """Return a built-in scheme: ``"paper38"`` (the default) or ``"ibug68"``.

    Raises
    ------
    FormatError
        ``name`` is not a built-in.

    Examples
    --------
    >>> builtin_scheme("ibug68").n
    68
    """
    if name not in BUILTIN_SCHEMES:
        raise FormatError("<builtin>", "scheme", "one of " + ", ".join(BUILTIN_SCHEMES), C.describe(name))
    return _builtin(name)


def read_scheme(path) -> Scheme:
    """Read and validate a ``mimic.scheme`` JSON file.

    Examples
    --------
    >>> read_scheme(SCHEMES_DIR / "paper38.json").name
    'paper38'
    """
    return scheme_from_dict(C.load_json_object(path), path)


def write_scheme(path, scheme: Scheme) -> None:
    """Write ``scheme`` as JSON, atomically (validated first).

    Examples
    --------
    >>> import tempfile, os
    >>> p = os.path.join(tempfile.mkdtemp(), "s.json")
    >>> write_scheme(p, builtin_scheme("paper38"))
    >>> read_scheme(p) == builtin_scheme("paper38")
    True
    """
    C.write_json_checked(path, scheme.to_dict(), scheme_from_dict)


def load_scheme(name_or_path) -> Scheme:
    """A scheme from a built-in name or a file path.

    A :class:`Scheme` is returned as it is, so callers can accept all three.

    Examples
    --------
    >>> load_scheme("paper38").n
    38
    >>> load_scheme(load_scheme("ibug68")).name
    'ibug68'
    """
    if isinstance(name_or_path, Scheme):
        return name_or_path
    if isinstance(name_or_path, str) and name_or_path in BUILTIN_SCHEMES:
        return builtin_scheme(name_or_path)
    return read_scheme(name_or_path)


def scheme_from_ref(value, path, field: str = "scheme") -> Scheme:
    """A JSON file's ``"scheme"`` value: a built-in name or an embedded object."""
    if isinstance(value, str):
        if value not in BUILTIN_SCHEMES:
            raise FormatError(
                path, field, "a built-in scheme name (paper38, ibug68) or a scheme object", C.describe(value)
            )
        return builtin_scheme(value)
    if isinstance(value, dict):
        return scheme_from_dict(value, path, field)
    raise FormatError(path, field, "a built-in scheme name or a scheme object", C.describe(value))


def scheme_to_ref(scheme: Scheme):
    """What a JSON writer puts in ``"scheme"``: the name of a built-in, else the object."""
    return scheme.name if scheme.is_builtin else scheme.to_dict()


def check_expected(actual: Scheme, expected, path, field: str = "scheme") -> None:
    """Reject ``actual`` when an expected scheme was given and differs in name or size."""
    if expected is None:
        return
    exp = load_scheme(expected)
    if actual.name != exp.name:
        raise FormatError(path, field, f'scheme "{exp.name}"', C.describe(actual.name))
    if actual.n != exp.n:
        raise FormatError(path, field, f"{exp.n} points (scheme {exp.name})", f"{actual.n}")


def ibug68_to_scheme(shape68, scheme) -> np.ndarray:
    """Convert an iBUG-68 shape into ``scheme``: each point the centroid of its ``ibug68`` indices.

    Parameters
    ----------
    shape68 : array_like, (68, 2)
        0-based pixel coordinates in iBUG-68 order (NaN rows stay NaN).
    scheme : Scheme or str
        Target scheme (or a built-in name / path).

    Returns
    -------
    numpy.ndarray, (n, 2) float64

    Raises
    ------
    FormatError
        The shape is not 68 × 2, or a scheme point has no iBUG-68 correspondence.

    Examples
    --------
    >>> shape = np.arange(136, dtype=float).reshape(68, 2)
    >>> p = ibug68_to_scheme(shape, "paper38")
    >>> p.shape, p[14].tolist()          # eye_r_upper: centroid of 37 and 38
    ((38, 2), [75.0, 76.0])
    """
    sch = load_scheme(scheme)
    a = np.asarray(shape68, dtype=np.float64)
    if a.shape != (68, 2):
        raise FormatError("<ibug68 shape>", "points", "shape (68, 2)", str(a.shape))
    out = np.empty((sch.n, 2), dtype=np.float64)
    for i, p in enumerate(sch.points):
        if p.ibug68 is None:
            raise FormatError(
                f"<scheme {sch.name}>", f"points[{i}].ibug68", f"an iBUG-68 correspondence for point '{p.name}'", "null"
            )
        out[i] = a[list(p.ibug68)].mean(axis=0)
    return out
