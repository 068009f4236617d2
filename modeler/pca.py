"""The expression model: PCA of aligned shapes (section 3.1, eq. 7 and 8).

The model is a point distribution model: a mean expression ``v̄`` and ``m``
eigen-expressions ``ṽ_i`` with eigenvalues ``λ_i`` (``σ_i = √λ_i``).  A shape
aligned to the mean projects to an expression vector ``e``; ``e`` clamped to
``±3σ`` (eq. 7) and reconstructed (eq. 8) gives a valid expression.

All shapes here are ``(n, 2)`` arrays in the model frame; eigen-expressions are
``(n, 2)`` arrays of unit norm as ``2n``-vectors.
"""

from dataclasses import dataclass, field

import numpy as np

from ._checks import as_shape, as_shapes, as_weights
from .align import apply_similarity, invert_similarity, similarity_align
from .errors import ModelerError
from .procrustes import generalized_procrustes

__all__ = [
    "ExpressionModel",
    "pca",
    "choose_modes",
    "project",
    "clamp",
    "reconstruct",
    "mahalanobis",
    "reconstruction_error",
    "build_model",
    "align_to_model",
    "fit",
]


@dataclass
class ExpressionModel:
    """An expression model, with the fields of the SPEC's model NPZ.

    Attributes
    ----------
    mean : (n, 2) ndarray
        ``v̄`` in the model frame.
    eigen_expressions : (m, n, 2) ndarray
        ``ṽ_i``, orthonormal as ``2n``-vectors.
    eigenvalues : (m,) ndarray
        ``λ_i``, decreasing, > 0.
    eigenvalues_all : (k,) ndarray
        Every eigenvalue of the sample covariance, decreasing (k >= m).
    weights : (n,) ndarray
        The alignment weights ``W`` of eq. 17.
    sample_count : int
    sample_ids : list of str, optional
    scheme : object, optional
        The scheme (a name, or whatever `mimic_formats` uses for one).
    """

    mean: np.ndarray
    eigen_expressions: np.ndarray
    eigenvalues: np.ndarray
    eigenvalues_all: np.ndarray
    weights: np.ndarray
    sample_count: int
    sample_ids: list | None = None
    scheme: object = None
    extra: dict = field(default_factory=dict, repr=False)

    @property
    def m(self):
        """Number of modes kept."""
        return int(self.eigen_expressions.shape[0])

    @property
    def sigma(self):
        """``σ_i = √λ_i``."""
        return np.sqrt(self.eigenvalues)

    @property
    def variance_explained(self):
        """``sum(eigenvalues) / sum(eigenvalues_all)``."""
        return float(np.sum(self.eigenvalues) / np.sum(self.eigenvalues_all))


def pca(aligned):
    """Principal components of aligned shapes.

    Parameters
    ----------
    aligned : (N, n, 2) array_like
        Shapes already aligned to a common frame (e.g. by
        `generalized_procrustes`).

    Returns
    -------
    mean : (n, 2) ndarray
        The average of the aligned shapes (the centre of the covariance).
    eigen_expressions : (k, n, 2) ndarray
        Unit eigenvectors of the sample covariance, by decreasing eigenvalue;
        ``k = min(N - 1, 2n)``.  Sign convention: each one's component of
        largest magnitude is positive, so results do not depend on the
        LAPACK build.
    eigenvalues_all : (k,) ndarray
        The eigenvalues (``1/(N-1)`` normalisation), decreasing, >= 0.

    Examples
    --------
    >>> import numpy as np
    >>> mean = np.zeros((2, 2)); mode = np.array([[1.0, 0.0], [0.0, 0.0]])
    >>> shapes = np.stack([mean + c * mode for c in (-1.0, 0.0, 1.0)])
    >>> mu, modes, lam = pca(shapes)
    >>> print(np.round(lam, 6))
    [1. 0.]
    >>> print(np.round(np.abs(modes[0]), 6))
    [[1. 0.]
     [0. 0.]]
    """
    x = as_shapes(aligned, "aligned")
    n_shapes, n, d = x.shape
    if n_shapes < 2:
        raise ModelerError(f"aligned: need at least 2 samples for a covariance, found {n_shapes}")
    flat = x.reshape(n_shapes, n * d)
    mu = flat.mean(axis=0)
    dev = flat - mu
    # SVD of the deviations rather than eigh of the covariance: it keeps the
    # precision of small eigenvalues and costs O(N (2n)^2) either way.
    _, sv, vt = np.linalg.svd(dev, full_matrices=False)
    k = min(n_shapes - 1, n * d)
    lam = (sv[:k] ** 2) / (n_shapes - 1)
    vecs = vt[:k]
    big = np.argmax(np.abs(vecs), axis=1)
    signs = np.sign(vecs[np.arange(k), big])
    signs[signs == 0] = 1.0
    vecs = vecs * signs[:, None]
    return mu.reshape(n, d), vecs.reshape(k, n, d), lam


def choose_modes(eigenvalues, variance=0.97, modes=None):
    """Number of modes to keep.

    Parameters
    ----------
    eigenvalues : (k,) array_like
        All eigenvalues, decreasing.
    variance : float
        Keep the fewest modes that hold at least this fraction of the total
        (the paper: 97% gave m = 10).  Ignored when `modes` is given.
    modes : int, optional
        Keep exactly this many.

    Returns
    -------
    int

    Raises
    ------
    ModelerError
        `variance` outside (0, 1]; `modes` < 1 or more than there are
        non-zero eigenvalues (too few samples for the modes asked); or no
        variance at all (all samples identical).

    Examples
    --------
    >>> choose_modes([5.0, 3.0, 1.5, 0.5], variance=0.8)
    2
    >>> choose_modes([5.0, 3.0, 1.5, 0.5], modes=3)
    3
    """
    lam = np.asarray(eigenvalues, dtype=np.float64).reshape(-1)
    total = lam.sum() if lam.size else 0.0
    if not total > 0:
        raise ModelerError("samples: no variation at all (all samples are identical after alignment)")
    # Eigenvalues below this are rounding noise, not modes.
    positive = int(np.sum(lam > total * 1e-12))
    if modes is not None:
        if int(modes) != modes or modes < 1:
            raise ModelerError(f"modes: must be a whole number >= 1, found {modes}")
        modes = int(modes)
        if modes > positive:
            raise ModelerError(
                f"modes: {modes} asked, but the samples give only {positive} "
                f"non-zero modes (too few samples, or too little variation)"
            )
        return modes
    if not 0 < variance <= 1:
        raise ModelerError(f"variance: must be in (0, 1], found {variance}")
    frac = np.cumsum(lam) / total
    m = int(np.searchsorted(frac, variance - 1e-12) + 1)
    return min(m, positive)


def _model_arrays(model):
    mean = np.asarray(model.mean, dtype=np.float64)
    modes = np.asarray(model.eigen_expressions, dtype=np.float64)
    return mean, modes


def project(shape_aligned, model):
    """Expression vector of an aligned shape: ``e_i = ṽ_i · (v - v̄)``.

    Parameters
    ----------
    shape_aligned : (n, 2) or (N, n, 2) array_like
        Shape(s) already aligned to ``model.mean``.
    model : ExpressionModel or any object with ``mean`` and
        ``eigen_expressions``

    Returns
    -------
    (m,) or (N, m) ndarray

    Examples
    --------
    >>> import numpy as np
    >>> mdl = ExpressionModel(np.zeros((2, 2)), np.eye(4)[:1].reshape(1, 2, 2),
    ...                       np.array([1.0]), np.array([1.0]), np.ones(2), 2)
    >>> print(project([[0.5, 0.0], [0.0, 0.0]], mdl))
    [0.5]
    """
    mean, modes = _model_arrays(model)
    v = np.asarray(shape_aligned, dtype=np.float64)
    if v.shape[-2:] != mean.shape:
        raise ModelerError(
            f"shape: expected {mean.shape[0]} points of the model, found {v.shape[-2] if v.ndim >= 2 else v.shape}"
        )
    dev = (v - mean).reshape(v.shape[:-2] + (-1,))
    return dev @ modes.reshape(modes.shape[0], dev.shape[-1]).T


def clamp(e, eigenvalues, k=3.0):
    """Clamp each ``e_i`` to ``[-kσ_i, kσ_i]`` (eq. 7, with k = 3).

    Examples
    --------
    >>> print(clamp([5.0, -0.5, -9.0], [1.0, 1.0, 4.0]))
    [ 3.  -0.5 -6. ]
    """
    e = np.asarray(e, dtype=np.float64)
    limit = k * np.sqrt(np.asarray(eigenvalues, dtype=np.float64))
    return np.clip(e, -limit, limit)


def reconstruct(e, model):
    """Shape from an expression vector: ``v' = v̄ + Σ e_i ṽ_i`` (eq. 8).

    Parameters
    ----------
    e : (m,) or (N, m) array_like
    model : ExpressionModel or any object with ``mean`` and
        ``eigen_expressions``

    Returns
    -------
    (n, 2) or (N, n, 2) ndarray, in the model frame.

    Examples
    --------
    >>> import numpy as np
    >>> mdl = ExpressionModel(np.zeros((2, 2)), np.eye(4)[:1].reshape(1, 2, 2),
    ...                       np.array([1.0]), np.array([1.0]), np.ones(2), 2)
    >>> print(reconstruct([2.0], mdl))
    [[2. 0.]
     [0. 0.]]
    """
    mean, modes = _model_arrays(model)
    e = np.asarray(e, dtype=np.float64)
    if e.shape[-1] != modes.shape[0]:
        raise ModelerError(f"e: expected {modes.shape[0]} coefficients, found {e.shape[-1]}")
    return mean + np.tensordot(e, modes, axes=([-1], [0]))


def mahalanobis(e, eigenvalues):
    """Mahalanobis distance ``sqrt(Σ e_i² / λ_i)`` of expression vector(s).

    Examples
    --------
    >>> print(mahalanobis([3.0, 4.0], [1.0, 4.0]))
    3.605551275463989
    """
    e = np.asarray(e, dtype=np.float64)
    lam = np.asarray(eigenvalues, dtype=np.float64)
    return np.sqrt(np.sum(e * e / lam, axis=-1))


def reconstruction_error(shape_aligned, model):
    """RMS point distance between aligned shape(s) and their reconstruction.

    The residual that the kept modes do not explain, in model-frame units
    (the mean has unit RMS radius, so 0.05 is 5% of the face's size).

    Examples
    --------
    >>> import numpy as np
    >>> mdl = ExpressionModel(np.zeros((2, 2)), np.eye(4)[:1].reshape(1, 2, 2),
    ...                       np.array([1.0]), np.array([1.0]), np.ones(2), 2)
    >>> print(reconstruction_error([[1.0, 0.0], [0.0, 2.0]], mdl))
    1.4142135623730951
    """
    v = np.asarray(shape_aligned, dtype=np.float64)
    r = v - reconstruct(project(v, model), model)
    return np.sqrt(np.mean(np.sum(r * r, axis=-1), axis=-1))


def align_to_model(shape, model):
    """Align a shape (e.g. in pixels) to ``model.mean`` (step 1 of 3.3).

    Returns
    -------
    aligned : (n, 2) ndarray
    transform : Similarity
        Takes `shape` to `aligned`; its inverse (eq. 18) takes model-frame
        shapes back to the shape's coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> mdl = ExpressionModel(np.array([[-1.0, 0.0], [1.0, 0.0]]),
    ...                       np.zeros((0, 2, 2)), np.zeros(0), np.ones(1),
    ...                       np.ones(2), 2)
    >>> a, t = align_to_model([[10.0, 5.0], [30.0, 5.0]], mdl)
    >>> print(np.round(a, 6))
    [[-1.  0.]
     [ 1.  0.]]
    """
    mean, _ = _model_arrays(model)
    v = as_shape(shape, "shape")
    if v.shape != mean.shape:
        raise ModelerError(f"shape: has {v.shape[0]} points, the model has {mean.shape[0]}")
    w = getattr(model, "weights", None)
    t = similarity_align(v, mean, w)
    return apply_similarity(v, t), t


def fit(shape, model, k=3.0):
    """Model-based adjustment of one shape (section 3.2).

    Align, project, clamp to ``±kσ`` (eq. 7), reconstruct (eq. 8) and
    inverse-align (eq. 18).

    Returns
    -------
    e : (m,) ndarray
        The clamped expression vector.
    adjusted : (n, 2) ndarray
        The valid shape nearest to `shape`, in `shape`'s coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> mdl = ExpressionModel(np.array([[-1.0, 0.0], [1.0, 0.0], [0.0, 1.0]]),
    ...                       np.zeros((0, 3, 2)), np.zeros(0), np.ones(1),
    ...                       np.ones(3), 2)
    >>> e, adj = fit([[0.0, 0.0], [2.0, 0.0], [1.0, 1.0]], mdl)
    >>> print(np.round(adj, 6))
    [[0. 0.]
     [2. 0.]
     [1. 1.]]
    """
    aligned, t = align_to_model(shape, model)
    e = clamp(project(aligned, model), model.eigenvalues, k)
    return e, apply_similarity(reconstruct(e, model), invert_similarity(t))


def build_model(shapes, weights=None, variance=0.97, modes=None, sample_ids=None, scheme=None, tol=1e-10, max_iter=100):
    """Build an expression model from sample shapes (section 3.1).

    Aligns the shapes to their mean (`generalized_procrustes`), runs `pca`
    on the aligned shapes and keeps `choose_modes` modes.

    Parameters
    ----------
    shapes : (N, n, 2) array_like or sequence of (n, 2) arrays
        Samples in any coordinates (pixels).
    weights : (n,) array_like, optional
        Alignment weights ``W`` (default all ones).
    variance : float
        Fraction of the total variance to keep (default 0.97, as the paper).
    modes : int, optional
        Keep exactly this many modes instead.
    sample_ids : sequence of str, optional
    scheme : optional
        Stored on the model as it is.

    Returns
    -------
    ExpressionModel
        ``mean`` is the Procrustes mean in the model frame; the modes and
        eigenvalues are those of the covariance of the aligned samples.

    Raises
    ------
    ModelerError
        Too few samples for the modes asked, all samples identical, NaN
        points, mixed point counts, mismatched `sample_ids`.

    Examples
    --------
    >>> import numpy as np
    >>> rng = np.random.default_rng(0)
    >>> base = rng.normal(size=(6, 2))
    >>> shapes = [base + rng.normal(scale=0.05, size=(6, 2)) for _ in range(20)]
    >>> mdl = build_model(shapes, modes=2)
    >>> mdl.m, mdl.eigen_expressions.shape
    (2, (2, 6, 2))
    """
    x = as_shapes(shapes, "samples")
    n_shapes, n = x.shape[:2]
    if n_shapes < 2:
        raise ModelerError(f"samples: need at least 2 samples, found {n_shapes}")
    if modes is not None and modes >= n_shapes:
        raise ModelerError(
            f"modes: {modes} asked, but {n_shapes} samples give at most {n_shapes - 1} modes (too few samples)"
        )
    if sample_ids is not None and len(sample_ids) != n_shapes:
        raise ModelerError(f"sample_ids: {len(sample_ids)} ids for {n_shapes} samples")
    w = as_weights(weights, n)
    aligned, mean, _ = generalized_procrustes(x, w, tol=tol, max_iter=max_iter)
    _, vecs, lam = pca(aligned)
    # Alignment removes 4 degrees of freedom and rounding leaves ~1e-30
    # eigenvalues; "no variation" is relative to the shape's own size (1).
    if not lam.sum() > 1e-20 * n:
        raise ModelerError(f"samples: all {n_shapes} samples are identical after alignment (no variation to model)")
    m = choose_modes(lam, variance=variance, modes=modes)
    return ExpressionModel(
        mean=mean,
        eigen_expressions=vecs[:m].copy(),
        eigenvalues=lam[:m].copy(),
        eigenvalues_all=lam,
        weights=w,
        sample_count=n_shapes,
        sample_ids=list(sample_ids) if sample_ids is not None else None,
        scheme=scheme,
    )
