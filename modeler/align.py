"""Similarity alignment of two feature-point shapes (the paper's Appendix).

A shape is an ``(n, 2)`` array of points ``(x, y)``; the paper's feature
vector (eq. 6) is its row-major flattening.  The alignment transform of eq. 16
scales by ``s``, rotates by ``theta`` and translates by ``(tx, ty)``::

    A(s, theta, tx, ty) (x, y) = (s cos(theta) x - s sin(theta) y + tx,
                                  s sin(theta) x + s cos(theta) y + ty)

In image coordinates (y down) a positive ``theta`` turns clockwise on screen.
"""

from typing import NamedTuple

import numpy as np

from ._checks import as_shape, as_weights
from .errors import ModelerError

__all__ = [
    "Similarity",
    "similarity_align",
    "similarity_align_many",
    "apply_similarity",
    "invert_similarity",
    "compose_similarity",
    "IDENTITY",
]


class Similarity(NamedTuple):
    """Parameters ``(s, theta, tx, ty)`` of the alignment transform (eq. 16).

    A plain named tuple, so ``s, theta, tx, ty = t`` works.
    """

    s: float
    theta: float
    tx: float
    ty: float


IDENTITY = Similarity(1.0, 0.0, 0.0, 0.0)


def similarity_align(src, dst, weights=None):
    """Find the similarity transform that takes `src` best onto `dst`.

    Minimises the weighted sum of eq. 17, ``E = sum_j w_j |dst_j - A(src_j)|^2``,
    in closed form (Cootes et al. 1995): with weighted centroids removed,
    ``a = s cos(theta)`` and ``b = s sin(theta)`` are linear least-squares
    unknowns.

    Parameters
    ----------
    src, dst : (n, 2) array_like
        Corresponding points; `src` is moved, `dst` stays.
    weights : (n,) array_like, optional
        The diagonal of ``W``; ``>= 0``, not all zero.  Points of weight 0 have
        no influence.  Default: all ones.

    Returns
    -------
    Similarity
        ``(s, theta, tx, ty)`` such that ``apply_similarity(src, t) ~ dst``.

    Raises
    ------
    ModelerError
        Shapes of different sizes, non-finite points, bad weights, or a `src`
        whose weighted points all coincide (no scale or rotation can be found).

    Examples
    --------
    >>> import numpy as np
    >>> src = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> dst = apply_similarity(src, Similarity(2.0, np.pi / 2, 5.0, -1.0))
    >>> t = similarity_align(src, dst)
    >>> print(np.round(t, 6))
    [ 2.        1.570796  5.       -1.      ]
    """
    src = as_shape(src, "src")
    dst = as_shape(dst, "dst")
    if src.shape != dst.shape:
        raise ModelerError(f"dst: has {dst.shape[0]} points but src has {src.shape[0]}")
    w = as_weights(weights, src.shape[0])
    wsum = w.sum()
    cs = w @ src / wsum
    cd = w @ dst / wsum
    x = src - cs
    y = dst - cd
    norm = np.sum(w * np.sum(x * x, axis=1))
    if norm <= 1e-300 * max(1.0, np.abs(src).max()) or norm == 0.0:
        raise ModelerError("src: all weighted points coincide, so no scale or rotation can be found")
    a = np.sum(w * (x[:, 0] * y[:, 0] + x[:, 1] * y[:, 1])) / norm
    b = np.sum(w * (x[:, 0] * y[:, 1] - x[:, 1] * y[:, 0])) / norm
    s = float(np.hypot(a, b))
    if s == 0.0:
        raise ModelerError("dst: all weighted points coincide, so the best scale is 0")
    theta = float(np.arctan2(b, a))
    # t = cd - R(s, theta) cs: the centroids correspond.
    tx = float(cd[0] - (a * cs[0] - b * cs[1]))
    ty = float(cd[1] - (b * cs[0] + a * cs[1]))
    return Similarity(s, theta, tx, ty)


def similarity_align_many(src, dst, weights=None):
    """`similarity_align` of many shapes onto one, vectorised.

    Parameters
    ----------
    src : (N, n, 2) array_like
    dst : (n, 2) array_like
    weights : (n,) array_like, optional

    Returns
    -------
    (N, 4) ndarray
        One ``(s, theta, tx, ty)`` row per shape.

    Examples
    --------
    >>> src = np.array([[[0.0, 0.0], [1.0, 0.0]], [[0.0, 0.0], [0.0, 2.0]]])
    >>> print(np.round(similarity_align_many(src, [[0.0, 0.0], [2.0, 0.0]]), 6))
    [[ 2.        0.        0.        0.      ]
     [ 1.       -1.570796  0.        0.      ]]
    """
    x = np.asarray(src, dtype=np.float64)
    y = as_shape(dst, "dst")
    if x.ndim != 3 or x.shape[1:] != y.shape:
        raise ModelerError(f"src: expected shape (N, {y.shape[0]}, 2), found {x.shape}")
    w = as_weights(weights, y.shape[0])
    wsum = w.sum()
    cs = np.einsum("j,ijk->ik", w, x) / wsum
    cd = w @ y / wsum
    xc = x - cs[:, None, :]
    yc = y - cd
    norm = np.einsum("j,ijk->i", w, xc * xc)
    bad = np.flatnonzero(~(norm > 0))
    if bad.size:
        raise ModelerError(f"src[{bad[0]}]: all weighted points coincide, so no scale or rotation can be found")
    a = np.einsum("j,ij->i", w, xc[..., 0] * yc[:, 0] + xc[..., 1] * yc[:, 1]) / norm
    b = np.einsum("j,ij->i", w, xc[..., 0] * yc[:, 1] - xc[..., 1] * yc[:, 0]) / norm
    tx = cd[0] - (a * cs[:, 0] - b * cs[:, 1])
    ty = cd[1] - (b * cs[:, 0] + a * cs[:, 1])
    return np.stack([np.hypot(a, b), np.arctan2(b, a), tx, ty], axis=1)


def apply_similarity(points, t):
    """Apply the transform of eq. 16 to every point.

    Parameters
    ----------
    points : (..., 2) array_like
        One shape ``(n, 2)`` or a stack ``(N, n, 2)``.
    t : Similarity or sequence of 4 floats
        ``(s, theta, tx, ty)``.

    Returns
    -------
    ndarray
        Transformed points, same shape as `points`.

    Examples
    --------
    >>> print(apply_similarity([[1.0, 0.0]], (2.0, 0.0, 1.0, 1.0)))
    [[3. 1.]]
    """
    p = np.asarray(points, dtype=np.float64)
    s, theta, tx, ty = (float(v) for v in t)
    a, b = s * np.cos(theta), s * np.sin(theta)
    out = np.empty_like(p)
    out[..., 0] = a * p[..., 0] - b * p[..., 1] + tx
    out[..., 1] = b * p[..., 0] + a * p[..., 1] + ty
    return out


def invert_similarity(t):
    """Return the inverse-alignment transform of eq. 18.

    ``A^-1(s, theta, tx, ty) = A(1/s, -theta, -(tx cos + ty sin)/s,
    (tx sin - ty cos)/s)``.

    Parameters
    ----------
    t : Similarity or sequence of 4 floats

    Returns
    -------
    Similarity

    Raises
    ------
    ModelerError
        If ``s`` is not a positive finite number.

    Examples
    --------
    >>> t = Similarity(2.0, 0.3, 4.0, -2.0)
    >>> p = np.array([[1.0, 2.0], [3.0, -1.0]])
    >>> back = apply_similarity(apply_similarity(p, t), invert_similarity(t))
    >>> bool(np.allclose(back, p))
    True
    """
    s, theta, tx, ty = (float(v) for v in t)
    if not np.isfinite(s) or s <= 0:
        raise ModelerError(f"transform: scale must be > 0, found {s}")
    c, sn = np.cos(theta), np.sin(theta)
    return Similarity(1.0 / s, -theta, -(tx * c + ty * sn) / s, (tx * sn - ty * c) / s)


def compose_similarity(first, then):
    """Return the transform that applies `first`, then `then`.

    Examples
    --------
    >>> t = compose_similarity((2.0, np.pi / 2, 1.0, 0.0), (0.5, 0.0, 0.0, 3.0))
    >>> print(np.round(t, 6))
    [1.       1.570796 0.5      3.      ]
    """
    s1, th1, tx1, ty1 = (float(v) for v in first)
    s2, th2, tx2, ty2 = (float(v) for v in then)
    tx, ty = apply_similarity(np.array([tx1, ty1]), (s2, th2, tx2, ty2))
    theta = (th1 + th2 + np.pi) % (2 * np.pi) - np.pi
    return Similarity(s1 * s2, float(theta), float(tx), float(ty))
