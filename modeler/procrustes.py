"""Generalised Procrustes analysis: align a set of shapes to their mean.

Section 3.1: "the samples are first aligned to their mean".  Each shape is
aligned to the current mean with the weighted similarity transform of eq. 17,
the mean is recomputed, and the mean is put back into the *model frame*
(centred on the origin, unit RMS distance of its points from their centroid,
upright) until it stops moving.
"""

import numpy as np

from ._checks import as_shapes, as_weights
from .align import (
    Similarity,
    apply_similarity,  # noqa: F401 (the docstring examples use it)
    similarity_align,
    similarity_align_many,
)
from .errors import ModelerError

__all__ = ["generalized_procrustes", "to_model_frame"]


def to_model_frame(shape, reference=None, weights=None):
    """Put one shape into the model frame.

    Centres it on the origin (plain centroid) and scales it to unit RMS
    distance of its points from the centroid.  With a `reference` (already in
    the model frame) it is also rotated to the reference's orientation (the
    weighted best rotation), which is what keeps a Procrustes mean from
    drifting round.

    Parameters
    ----------
    shape : (n, 2) array_like
    reference : (n, 2) array_like, optional
    weights : (n,) array_like, optional
        Only used for the rotation to `reference`.

    Returns
    -------
    (n, 2) ndarray

    Examples
    --------
    >>> sq = to_model_frame([[0, 0], [2, 0], [2, 2], [0, 2]])
    >>> print(sq)
    [[-0.70710678 -0.70710678]
     [ 0.70710678 -0.70710678]
     [ 0.70710678  0.70710678]
     [-0.70710678  0.70710678]]
    """
    p = np.asarray(shape, dtype=np.float64)
    p = p - p.mean(axis=0)
    rms = np.sqrt(np.mean(np.sum(p * p, axis=1)))
    if not rms > 0:
        raise ModelerError("shape: all points coincide")
    p = p / rms
    if reference is not None:
        t = similarity_align(p, reference, weights)
        c, s = np.cos(t.theta), np.sin(t.theta)
        p = p @ np.array([[c, s], [-s, c]])
    return p


def generalized_procrustes(shapes, weights=None, tol=1e-10, max_iter=100):
    """Align shapes to their common mean (generalised Procrustes analysis).

    Parameters
    ----------
    shapes : (N, n, 2) array_like, or a sequence of (n, 2) arrays
        The samples, in any coordinates (pixels, usually).
    weights : (n,) array_like, optional
        Per-point alignment weights ``W`` of eq. 17 (default: all ones).
    tol : float
        Stop when the RMS change of the mean's points is below this.
    max_iter : int
        At most this many alignment rounds.

    Returns
    -------
    aligned : (N, n, 2) ndarray
        Each shape after its transform: in the model frame, close to `mean`.
    mean : (n, 2) ndarray
        The mean shape in the model frame (centred, unit RMS, upright).
    transforms : list of Similarity
        ``transforms[i]`` takes ``shapes[i]`` to ``aligned[i]``.

    Notes
    -----
    The orientation of the model frame is the average orientation of the
    input: the reference is the average of the shapes after centring and
    scaling only, so faces that are upright on average give an upright mean,
    whichever sample comes first.

    Raises
    ------
    ModelerError
        Fewer than 2 shapes, mixed point counts, non-finite points, fewer
        than 2 points, a shape whose points all coincide, or bad weights.

    Examples
    --------
    >>> import numpy as np
    >>> base = np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 2.0], [0.0, 2.0]])
    >>> moved = apply_similarity(base, (3.0, 0.2, 10.0, -5.0))
    >>> aligned, mean, ts = generalized_procrustes([base, moved])
    >>> bool(np.allclose(aligned[0], aligned[1]))
    True
    >>> print(np.round(np.sqrt(np.mean(np.sum(mean ** 2, axis=1))), 6))
    1.0
    """
    x = as_shapes(shapes, "shapes")
    n_shapes, n = x.shape[:2]
    if n_shapes < 2:
        raise ModelerError(f"shapes: need at least 2 samples, found {n_shapes}")
    if n < 2:
        raise ModelerError(f"shapes: need at least 2 points, found {n}")
    w = as_weights(weights, n)
    for i in range(n_shapes):
        spread = np.ptp(x[i][w > 0], axis=0)
        if not np.any(spread > 0):
            raise ModelerError(f"shapes[{i}]: all weighted points coincide")

    # Upright reference: shapes centred and scaled, never rotated, averaged.
    reference = to_model_frame(np.mean([to_model_frame(s) for s in x], axis=0))
    mean = reference

    def align_all(target):
        ts = similarity_align_many(x, target, w)
        a = ts[:, 0] * np.cos(ts[:, 1])
        b = ts[:, 0] * np.sin(ts[:, 1])
        out = np.empty_like(x)
        out[..., 0] = a[:, None] * x[..., 0] - b[:, None] * x[..., 1] + ts[:, 2:3]
        out[..., 1] = b[:, None] * x[..., 0] + a[:, None] * x[..., 1] + ts[:, 3:4]
        return out, ts

    for _ in range(max_iter):
        aligned, _ = align_all(mean)
        new_mean = to_model_frame(aligned.mean(axis=0), reference, w)
        change = np.sqrt(np.mean(np.sum((new_mean - mean) ** 2, axis=1)))
        mean = new_mean
        if change < tol:
            break
    # One last round so that aligned and transforms match the returned mean.
    aligned, ts = align_all(mean)
    transforms = [Similarity(*map(float, t)) for t in ts]
    return aligned, mean, transforms
