"""Thin-plate splines in 2D (numpy only): the smooth warp of `modeler.prefill`.

A thin-plate spline through control points ``c_j`` with values ``y_j`` is
``f(x) = a_0 + A x + Σ_j w_j U(|x - c_j|)`` with ``U(r) = r² log r``: the
interpolant of least bending energy.  With three control points or more (not
all on one line) it is unique; with exactly three it is the affine map
through them.
"""

from dataclasses import dataclass

import numpy as np

from ._checks import as_shape
from .errors import ModelerError

__all__ = ["ThinPlateSpline", "tps_fit", "tps_eval"]


@dataclass
class ThinPlateSpline:
    """A fitted thin-plate spline from 2D to ``k``-D values.

    Attributes
    ----------
    centers : (c, 2) ndarray
        Control points, in normalised coordinates (see `offset`, `scale`).
    weights : (c, k) ndarray
        Kernel weights ``w_j``.
    affine : (3, k) ndarray
        ``a_0`` (first row) and the linear part (next two rows).
    offset : (2,) ndarray
    scale : float
        Inputs are mapped to ``(x - offset) / scale`` before use, so that the
        system is well conditioned whatever the units.
    """

    centers: np.ndarray
    weights: np.ndarray
    affine: np.ndarray
    offset: np.ndarray
    scale: float

    def __call__(self, points):
        return tps_eval(self, points)


def _kernel(a, b):
    d2 = np.sum((a[:, None, :] - b[None, :, :]) ** 2, axis=-1)
    with np.errstate(divide="ignore", invalid="ignore"):
        k = 0.5 * d2 * np.log(d2)  # r² log r = ½ r² log r²
    k[d2 == 0] = 0.0
    return k


def tps_fit(sources, values, regularization=0.0):
    """Fit the thin-plate spline that takes `sources` to `values`.

    Parameters
    ----------
    sources : (c, 2) array_like
        Control points (c >= 3, not all on one line).
    values : (c, k) array_like
        What the spline must give at each control point (e.g. target points,
        k = 2, or displacements).
    regularization : float
        ``λ >= 0`` added to the kernel's diagonal: 0 interpolates exactly,
        larger values smooth (in the normalised units, where the control
        points have unit RMS radius).

    Returns
    -------
    ThinPlateSpline

    Raises
    ------
    ModelerError
        Fewer than 3 control points, all of them on one line, or repeated
        control points with different values.

    Examples
    --------
    >>> import numpy as np
    >>> src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0], [1.0, 1.0]])
    >>> f = tps_fit(src, 2 * src + 1)          # an affine map is reproduced
    >>> print(np.round(f([[0.5, 0.5], [2.0, 0.0]]), 6))
    [[2. 2.]
     [5. 1.]]
    """
    src = as_shape(sources, "control points")
    val = np.asarray(values, dtype=np.float64)
    if val.ndim == 1:
        val = val[:, None]
    if val.shape[0] != src.shape[0]:
        raise ModelerError(f"values: {val.shape[0]} values for {src.shape[0]} control points")
    if not np.all(np.isfinite(val)):
        raise ModelerError("values: not all finite")
    c = src.shape[0]
    if c < 3:
        raise ModelerError(f"control points: a thin-plate spline needs at least 3, found {c}")
    offset = src.mean(axis=0)
    scale = float(np.sqrt(np.mean(np.sum((src - offset) ** 2, axis=1))))
    if not scale > 0:
        raise ModelerError("control points: all at the same place")
    x = (src - offset) / scale
    p = np.hstack([np.ones((c, 1)), x])
    sv = np.linalg.svd(p, compute_uv=False)
    if sv[-1] < 1e-9 * sv[0]:
        raise ModelerError("control points: all on one line (a 2D warp needs points that span the plane)")
    k = _kernel(x, x) + float(regularization) * np.eye(c)
    a = np.zeros((c + 3, c + 3))
    a[:c, :c] = k
    a[:c, c:] = p
    a[c:, :c] = p.T
    b = np.vstack([val, np.zeros((3, val.shape[1]))])
    sol, *_ = np.linalg.lstsq(a, b, rcond=None)
    fitted = a @ sol
    tol = 1e-6 * max(1.0, float(np.abs(val).max()))
    if regularization == 0 and np.abs(fitted - b).max() > tol:
        raise ModelerError("control points: the same point is given twice with different values")
    return ThinPlateSpline(x, sol[:c], sol[c:], offset, scale)


def tps_eval(spline, points):
    """Evaluate a fitted spline at `points`.

    Parameters
    ----------
    spline : ThinPlateSpline
    points : (q, 2) array_like

    Returns
    -------
    (q, k) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> src = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0], [2.0, 2.0], [1.0, 1.0]])
    >>> dst = src.copy(); dst[4] += 0.5        # push the centre only
    >>> f = tps_fit(src, dst)
    >>> print(np.round(tps_eval(f, src[4:]), 6))   # interpolates exactly
    [[1.5 1.5]]
    """
    q = np.asarray(points, dtype=np.float64).reshape(-1, 2)
    x = (q - spline.offset) / spline.scale
    p = np.hstack([np.ones((len(x), 1)), x])
    return p @ spline.affine + _kernel(x, spline.centers) @ spline.weights
