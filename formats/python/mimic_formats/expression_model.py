"""The PCA expression model of section 3.1 (``mimic.expression_model``, NPZ)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _check as C
from ._npzscheme import npz_header, read_npz_scheme
from .errors import FormatError
from .scheme import Scheme

__all__ = ["ExpressionModel", "read_expression_model", "write_expression_model", "MODEL_TOLERANCE"]

#: Tolerance of the unit-norm, orthogonality and "first m equal" checks: files
#: hold float64 computed by an SVD, so 1e-6 is loose for honest files and tight
#: for wrong ones.
MODEL_TOLERANCE = 1e-6


@dataclass
class ExpressionModel:
    """PCA point distribution model.

    Attributes
    ----------
    scheme : Scheme
    mean : numpy.ndarray, (n, 2)
    eigen_expressions : numpy.ndarray, (m, n, 2)
        Unit norm as 2n-vectors, mutually orthogonal.
    eigenvalues : numpy.ndarray, (m,)
        Decreasing, > 0.
    eigenvalues_all : numpy.ndarray, (k,)
        Every eigenvalue of the covariance, decreasing; starts with ``eigenvalues``.
    variance_explained : float
    weights : numpy.ndarray, (n,)
    sample_count : int
    sample_ids : list of str or None

    Examples
    --------
    >>> from mimic_formats import builtin_scheme
    >>> modes = np.zeros((1, 38, 2)); modes[0, 0, 0] = 1.0
    >>> m = ExpressionModel(builtin_scheme("paper38"), np.zeros((38, 2)), modes, np.array([4.0]),
    ...                     np.array([4.0, 1.0]), 0.8, np.ones(38), 5)
    >>> m.m, float(m.sigma[0])
    (1, 2.0)
    """

    scheme: Scheme
    mean: np.ndarray
    eigen_expressions: np.ndarray
    eigenvalues: np.ndarray
    eigenvalues_all: np.ndarray
    variance_explained: float
    weights: np.ndarray
    sample_count: int
    sample_ids: list | None = None

    @property
    def m(self) -> int:
        """Number of modes kept."""
        return int(np.asarray(self.eigen_expressions).shape[0])

    @property
    def sigma(self) -> np.ndarray:
        """``sigma_i = sqrt(lambda_i)``."""
        return np.sqrt(np.asarray(self.eigenvalues, dtype=np.float64))


def _decreasing(a: np.ndarray, path, key: str) -> None:
    # Non-increasing: equal neighbours (e.g. trailing zeros of a rank-deficient
    # covariance) are allowed.
    for i in range(1, len(a)):
        if a[i] > a[i - 1] + MODEL_TOLERANCE * max(1.0, abs(a[i - 1])):
            raise FormatError(path, f"{key}[{i}]", f"decreasing values (<= {float(a[i - 1])!r})", repr(float(a[i])))


def _from_arrays(arrs: dict, path, scheme=None) -> ExpressionModel:
    C.npz_check_format_version(arrs, "mimic.expression_model", path)
    sch = read_npz_scheme(arrs, path, scheme)
    n = sch.n
    mean = C.npz_array(arrs, "mean", path, "f8", (n, 2))
    ee = C.npz_need(arrs, "eigen_expressions", path)
    if ee.ndim != 3:
        raise FormatError(path, "eigen_expressions", f"shape (m, {n}, 2)", str(ee.shape))
    m = ee.shape[0]
    ee = C.npz_array(arrs, "eigen_expressions", path, "f8", (m, n, 2))
    mk = C.npz_int(arrs, "m", path)
    if mk != m:
        raise FormatError(path, "m", f"eigen_expressions.shape[0] ({m})", str(mk))
    if m < 1:
        raise FormatError(path, "m", "at least 1 mode", str(m))
    ev = C.npz_array(arrs, "eigenvalues", path, "f8", (m,))
    if not np.all(ev > 0):
        i = int(np.argwhere(~(ev > 0))[0][0])
        raise FormatError(path, f"eigenvalues[{i}]", "> 0", repr(float(ev[i])))
    _decreasing(ev, path, "eigenvalues")
    V = ee.reshape(m, 2 * n)
    norms = np.linalg.norm(V, axis=1)
    for i, nv in enumerate(norms):
        if abs(nv - 1.0) > MODEL_TOLERANCE:
            raise FormatError(path, f"eigen_expressions[{i}]", "unit norm", f"norm {nv:.9g}")
    gram = V @ V.T
    for i in range(m):
        for j in range(i + 1, m):
            if abs(gram[i, j]) > MODEL_TOLERANCE:
                raise FormatError(
                    path,
                    f"eigen_expressions[{j}]",
                    f"orthogonal to eigen_expressions[{i}]",
                    f"dot product {gram[i, j]:.9g}",
                )
    ea = C.npz_need(arrs, "eigenvalues_all", path)
    if ea.ndim != 1 or ea.shape[0] < m:
        raise FormatError(path, "eigenvalues_all", f"shape (k,) with k >= m = {m}", str(ea.shape))
    ea = C.npz_array(arrs, "eigenvalues_all", path, "f8", (ea.shape[0],))
    _decreasing(ea, path, "eigenvalues_all")
    for i in range(m):
        if abs(ea[i] - ev[i]) > MODEL_TOLERANCE * max(1.0, abs(ev[i])):
            raise FormatError(path, f"eigenvalues_all[{i}]", f"eigenvalues[{i}] ({float(ev[i])!r})", repr(float(ea[i])))
    ve = C.npz_float(arrs, "variance_explained", path)
    if not 0 < ve <= 1 + MODEL_TOLERANCE:
        raise FormatError(path, "variance_explained", "a value in (0, 1]", repr(ve))
    total = float(ea.sum())
    want = float(ev.sum()) / total if total > 0 else float("nan")
    if not abs(ve - want) <= MODEL_TOLERANCE * max(1.0, abs(want)):
        raise FormatError(path, "variance_explained", f"sum(eigenvalues) / sum(eigenvalues_all) = {want:.9g}", repr(ve))
    w = C.npz_array(arrs, "weights", path, "f8", (n,))
    if not np.all(w >= 0):
        i = int(np.argwhere(~(w >= 0))[0][0])
        raise FormatError(path, f"weights[{i}]", ">= 0", repr(float(w[i])))
    if not np.any(w > 0):
        raise FormatError(path, "weights", "not all 0", "all 0")
    sc = C.npz_int(arrs, "sample_count", path)
    if sc < 2:
        raise FormatError(path, "sample_count", ">= 2", str(sc))
    ids = C.npz_opt_strings(arrs, "sample_ids", path, sc)
    return ExpressionModel(sch, mean, ee, ev, ea, ve, w, sc, ids)


def read_expression_model(path, scheme=None) -> ExpressionModel:
    """Read a ``mimic.expression_model`` NPZ and check every invariant of SPEC.md.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        Expected scheme.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> from mimic_formats import builtin_scheme
    >>> p = os.path.join(tempfile.mkdtemp(), "m.npz")
    >>> modes = np.zeros((1, 38, 2)); modes[0, 0, 0] = 1.0
    >>> write_expression_model(p, ExpressionModel(builtin_scheme("paper38"), np.zeros((38, 2)), modes,
    ...     np.array([2.0]), np.array([2.0, 1.0]), 2 / 3, np.ones(38), 5))
    >>> read_expression_model(p).m
    1
    """
    return _from_arrays(C.load_npz(path), path, scheme)


def _to_arrays(x: ExpressionModel) -> dict:
    return {
        **npz_header("mimic.expression_model", x.scheme),
        "mean": np.asarray(x.mean, dtype=np.float64),
        "eigen_expressions": np.asarray(x.eigen_expressions, dtype=np.float64),
        "eigenvalues": np.asarray(x.eigenvalues, dtype=np.float64),
        "eigenvalues_all": np.asarray(x.eigenvalues_all, dtype=np.float64),
        "m": np.array(x.m, dtype=np.int64),
        "variance_explained": np.array(float(x.variance_explained), dtype=np.float64),
        "weights": np.asarray(x.weights, dtype=np.float64),
        **C.npz_sample_arrays(x.sample_count, x.sample_ids),
    }


def write_expression_model(path, x: ExpressionModel) -> None:
    """Write a ``mimic.expression_model`` NPZ atomically (checked first).

    Examples
    --------
    See :func:`read_expression_model`.
    """
    C.write_npz_checked(path, _to_arrays(x), _from_arrays)
