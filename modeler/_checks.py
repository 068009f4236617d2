"""Input checks shared by the math modules.

Every check raises `ModelerError` with a message that names the argument and
what was wrong, so that the command line can print it as it is.
"""

import json
from pathlib import Path

import numpy as np

from .errors import ModelerError


def read_json(path):
    """The parsed JSON of a small input file (labels, correspondences), or raise."""
    try:
        return json.loads(Path(path).read_text(encoding="utf-8"))
    except FileNotFoundError:
        raise ModelerError(f"{path}: no such file") from None
    except (OSError, UnicodeDecodeError, json.JSONDecodeError) as exc:
        raise ModelerError(f"{path}: not a JSON file ({exc})") from None


def as_shape(points, name="shape", dims=(2,)):
    """Return `points` as a finite float64 ``(n, d)`` array, or raise."""
    try:
        arr = np.asarray(points, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelerError(f"{name}: not a numeric array ({exc})") from None
    if arr.ndim != 2 or arr.shape[1] not in dims:
        want = " or ".join(f"(n, {d})" for d in dims)
        raise ModelerError(f"{name}: expected shape {want}, found {arr.shape}")
    if arr.shape[0] < 1:
        raise ModelerError(f"{name}: has no points")
    _check_finite(arr, name)
    return arr


def as_shapes(shapes, name="shapes", dims=(2,)):
    """Return a sequence of shapes as a finite ``(N, n, d)`` array, or raise.

    Accepts a 3-d array or a list of ``(n, d)`` arrays; a list whose shapes
    have different point counts is refused with the first offender named.
    """
    if isinstance(shapes, np.ndarray) and shapes.ndim == 3:
        arr = np.asarray(shapes, dtype=np.float64)
        if arr.shape[2] not in dims:
            raise ModelerError(f"{name}: expected shape (N, n, {dims[0]}), found {arr.shape}")
    else:
        items = [as_shape(s, f"{name}[{i}]", dims) for i, s in enumerate(shapes)]
        if not items:
            raise ModelerError(f"{name}: no shapes given")
        n0 = items[0].shape
        for i, s in enumerate(items):
            if s.shape != n0:
                raise ModelerError(
                    f"{name}[{i}]: has {s.shape[0]} points of {s.shape[1]} "
                    f"coordinates, but {name}[0] has {n0[0]} of {n0[1]} "
                    f"(mixed point counts)"
                )
        arr = np.stack(items)
    if arr.shape[0] < 1:
        raise ModelerError(f"{name}: no shapes given")
    _check_finite(arr, name)
    return arr


def as_weights(weights, n, name="weights"):
    """Return per-point weights as ``(n,)`` float64 (all ones when None)."""
    if weights is None:
        return np.ones(n)
    w = np.asarray(weights, dtype=np.float64).reshape(-1)
    if w.shape != (n,):
        raise ModelerError(f"{name}: expected {n} weights, found {w.shape[0]}")
    if not np.all(np.isfinite(w)) or np.any(w < 0):
        raise ModelerError(f"{name}: every weight must be finite and >= 0")
    if not np.any(w > 0):
        raise ModelerError(f"{name}: all weights are 0")
    return w


def _check_finite(arr, name):
    bad = ~np.isfinite(arr)
    if bad.any():
        idx = np.argwhere(bad)[0]
        where = "".join(f"[{i}]" for i in idx[:-1])
        raise ModelerError(f"{name}{where}: point is not finite (NaN or infinity)")
