"""Content comparison of two read objects (what ``check --same-as`` uses)."""

from __future__ import annotations

import dataclasses
import math

import numpy as np

__all__ = ["first_difference", "FLOAT_RTOL", "FLOAT32_RTOL"]

#: Relative tolerance for float64 data (values below 1 in magnitude compare absolutely).
FLOAT_RTOL = 1e-6
#: Relative tolerance for float32 / complex64 data.
FLOAT32_RTOL = 1e-5


def _close(a: float, b: float, tol: float) -> bool:
    if math.isnan(a) or math.isnan(b):
        return math.isnan(a) and math.isnan(b)
    return abs(a - b) <= tol * max(1.0, abs(a), abs(b))


def first_difference(a, b, field: str = "") -> str | None:
    """The field path of the first difference between ``a`` and ``b``, or None if equal.

    Floats compare within :data:`FLOAT_RTOL` (float32 and complex64 arrays within
    :data:`FLOAT32_RTOL`), relative to ``max(1, |a|, |b|)``; NaN equals NaN.
    Sketches of a character compare by slot, whatever their order.

    Examples
    --------
    >>> first_difference({"x": [1.0, 2.0]}, {"x": [1.0, 2.0000001]}) is None
    True
    >>> first_difference({"x": [1.0, 2.0]}, {"x": [1.0, 3.0]})
    'x[1]'
    """
    name = field or "(object)"
    if dataclasses.is_dataclass(a) and not isinstance(a, type):
        if type(a) is not type(b):
            return name
        for f in dataclasses.fields(a):
            va, vb = getattr(a, f.name), getattr(b, f.name)
            if f.name == "sketches" and type(a).__name__ == "Character":
                va = sorted(va, key=lambda s: s.slot)
                vb = sorted(vb, key=lambda s: s.slot)
            d = first_difference(va, vb, f"{field}.{f.name}" if field else f.name)
            if d:
                return d
        return None
    if isinstance(a, np.ndarray) or isinstance(b, np.ndarray):
        if a is None or b is None:
            return name
        x, y = np.asarray(a), np.asarray(b)
        if x.shape != y.shape:
            return name
        if x.dtype.kind in "fc" or y.dtype.kind in "fc":
            low = {x.dtype, y.dtype} & {np.dtype(np.float32), np.dtype(np.complex64), np.dtype(np.float16)}
            tol = FLOAT32_RTOL if low else FLOAT_RTOL
            xa = (
                x.astype(np.complex128).ravel()
                if x.dtype.kind == "c" or y.dtype.kind == "c"
                else x.astype(np.float64).ravel()
            )
            ya = y.astype(xa.dtype).ravel()
            for part in ((xa.real, ya.real), (xa.imag, ya.imag)) if xa.dtype.kind == "c" else ((xa, ya),):
                p, q = part
                nan_p, nan_q = np.isnan(p), np.isnan(q)
                bad = (nan_p != nan_q) | (
                    ~nan_p & ~nan_q & (np.abs(p - q) > tol * np.maximum(1.0, np.maximum(np.abs(p), np.abs(q))))
                )
                if bad.any():
                    idx = np.unravel_index(int(np.flatnonzero(bad)[0]), x.shape)
                    return name + "".join(f"[{i}]" for i in idx)
            return None
        if x.dtype.kind != y.dtype.kind and not ({x.dtype.kind, y.dtype.kind} <= set("iub")):
            return name
        bad = x != y
        if np.any(bad):
            idx = np.argwhere(bad)[0] if x.ndim else ()
            return name + "".join(f"[{int(i)}]" for i in idx)
        return None
    if isinstance(a, dict) and isinstance(b, dict):
        if set(a) != set(b):
            missing = sorted(set(a) ^ set(b))[0]
            return f"{field}.{missing}" if field else str(missing)
        for k in a:
            d = first_difference(a[k], b[k], f"{field}.{k}" if field else str(k))
            if d:
                return d
        return None
    if isinstance(a, (list, tuple)) and isinstance(b, (list, tuple)):
        if len(a) != len(b):
            return name
        for i, (x, y) in enumerate(zip(a, b)):
            d = first_difference(x, y, f"{field}[{i}]")
            if d:
                return d
        return None
    if isinstance(a, bool) or isinstance(b, bool) or a is None or b is None or isinstance(a, str) or isinstance(b, str):
        return None if a == b and type(a) is type(b) else name
    if isinstance(a, (int, float, np.number)) and isinstance(b, (int, float, np.number)):
        return None if _close(float(a), float(b), FLOAT_RTOL) else name
    return None if a == b else name
