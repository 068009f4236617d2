"""A learned map from a landmark network's vertices to a scheme's points (``mimic.landmark_map``, NPZ)."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _check as C
from ._npzscheme import npz_header, read_npz_scheme
from .errors import FormatError
from .scheme import Scheme

__all__ = ["MAP_TOLERANCE", "LandmarkMap", "Refinement", "read_landmark_map", "write_landmark_map"]

#: Tolerance of the check that each row of weights sums to 1.
MAP_TOLERANCE = 1e-6


@dataclass
class Refinement:
    """A linear regression from gradient histograms around the mapped points to their correction.

    Both live in the canonical frame of the map's ``mean_points`` (SPEC.md,
    "landmark map"); the tracker computes the features, the modeler learns this.

    Attributes
    ----------
    patch : int
        Half the side of the square patch around each point, canonical pixels.
    cell : int
        Side of a histogram cell; divides ``2 * patch``.
    bins : int
        Orientation bins over 0..pi.
    feature_mean : numpy.ndarray, float32 (D,)
        D = n * (2 * patch // cell) ** 2 * bins.
    weights : numpy.ndarray, float32 (D, 2n)
        Correction (x0, y0, x1, y1, ...) = (f - feature_mean) @ weights + bias.
    bias : numpy.ndarray, float64 (2n,)
    """

    patch: int
    cell: int
    bins: int
    feature_mean: np.ndarray
    weights: np.ndarray
    bias: np.ndarray

    def features_per_point(self) -> int:
        """(2 * patch // cell) ** 2 * bins."""
        c = (2 * self.patch) // self.cell
        return c * c * self.bins


@dataclass
class LandmarkMap:
    """Each of a scheme's n points as a weighted sum of K source vertices.

    The weights of a point sum to one, so the map commutes with any similarity
    or affine motion of the face.

    Attributes
    ----------
    scheme : Scheme
        The target scheme (n points).
    source : str
        What the map takes, e.g. ``"mediapipe.face_mesh.468"``.
    source_points : int
        How many source vertices, >= 1.
    indices : numpy.ndarray, int64 (n, K)
        Source vertex indices, each in ``0 .. source_points - 1``.
    weights : numpy.ndarray, float64 (n, K)
        Their weights; each row sums to 1.
    sample_count : int
        Training faces the map was learned from (0 for a hand-written table).
    sample_ids : list of str or None
    mean_points : numpy.ndarray, float64 (n, 2), or None
        The training faces' mean points in the canonical frame; needed by ``refine``.
    refine : Refinement or None
        The learnt appearance refinement of the mapped points.

    Examples
    --------
    >>> from mimic_formats import builtin_scheme
    >>> lm = LandmarkMap(builtin_scheme("ibug68"), "mediapipe.face_mesh.468", 468,
    ...                  np.arange(68 * 2).reshape(68, 2), np.full((68, 2), 0.5), 0)
    >>> lm.n, lm.k
    (68, 2)
    """

    scheme: Scheme
    source: str
    source_points: int
    indices: np.ndarray
    weights: np.ndarray
    sample_count: int
    sample_ids: list | None = None
    mean_points: np.ndarray | None = None
    refine: Refinement | None = None

    @property
    def n(self) -> int:
        """Number of scheme points (rows)."""
        return int(np.asarray(self.indices).shape[0])

    @property
    def k(self) -> int:
        """K, source vertices per scheme point."""
        a = np.asarray(self.indices)
        return int(a.shape[1]) if a.ndim == 2 else 0

    def apply(self, vertices: np.ndarray) -> np.ndarray:
        """The scheme's points, (n, 2), from ``source_points`` vertices (x, y first; z and more ignored).

        Raises
        ------
        ValueError
            ``vertices`` is not (source_points, >= 2).

        Examples
        --------
        >>> from mimic_formats import builtin_scheme
        >>> lm = LandmarkMap(builtin_scheme("ibug68"), "toy", 3, np.tile([[0, 1, 2]], (68, 1)),
        ...                  np.tile([[0.5, 0.25, 0.25]], (68, 1)), 0)
        >>> v = np.array([[0.0, 0.0, 9.0], [4.0, 0.0, 9.0], [0.0, 8.0, 9.0]])
        >>> lm.apply(v)[0].tolist()
        [1.0, 2.0]
        >>> rot = np.array([[0.0, -2.0], [2.0, 0.0]])  # a similarity: 90 degrees, scale 2
        >>> bool(np.allclose(lm.apply(v[:, :2] @ rot.T + [10, 20]), lm.apply(v) @ rot.T + [10, 20]))
        True
        """
        v = np.asarray(vertices, dtype=np.float64)
        if v.ndim != 2 or v.shape[0] != self.source_points or v.shape[1] < 2:
            raise ValueError(f"vertices: expected shape ({self.source_points}, >= 2), found {v.shape}")
        ix = np.asarray(self.indices, dtype=np.int64)
        w = np.asarray(self.weights, dtype=np.float64)
        return np.einsum("nk,nkd->nd", w, v[ix][:, :, :2])


def _from_arrays(arrs: dict, path, scheme=None) -> LandmarkMap:
    C.npz_check_format_version(arrs, "mimic.landmark_map", path)
    sch = read_npz_scheme(arrs, path, scheme)
    n = sch.n
    source = C.npz_str(arrs, "source", path)
    if not source:
        raise FormatError(path, "source", "a non-empty string", '""')
    sp = C.npz_int(arrs, "source_points", path)
    if sp < 1:
        raise FormatError(path, "source_points", ">= 1", str(sp))
    ix = C.npz_need(arrs, "indices", path)
    if ix.ndim != 2 or ix.shape[0] != n or ix.shape[1] < 1:
        raise FormatError(path, "indices", f"shape ({n}, K) with K >= 1", str(ix.shape))
    K = ix.shape[1]
    ix = C.npz_array(arrs, "indices", path, "i8", (n, K))
    bad = (ix < 0) | (ix >= sp)
    if bad.any():
        j, k = np.argwhere(bad)[0]
        raise FormatError(path, f"indices[{j}][{k}]", f"a vertex index in 0..{sp - 1}", str(ix[j, k]))
    w = C.npz_array(arrs, "weights", path, "f8", (n, K))
    with np.errstate(over="ignore", invalid="ignore"):
        sums = w.sum(axis=1)
        off = ~(np.abs(sums - 1.0) <= MAP_TOLERANCE)
    if off.any():
        j = int(np.flatnonzero(off)[0])
        raise FormatError(path, f"weights[{j}]", "weights summing to 1", f"sum {float(sums[j])!r}")
    sc = C.npz_int(arrs, "sample_count", path)
    if sc < 0:
        raise FormatError(path, "sample_count", ">= 0", str(sc))
    ids = C.npz_opt_strings(arrs, "sample_ids", path, sc)
    mean = C.npz_array(arrs, "mean_points", path, "f8", (n, 2)) if "mean_points" in arrs else None
    refine = None
    if "refine_weights" in arrs:
        if mean is None:
            raise FormatError(
                path, "mean_points", "present with refine_weights (the frame the refinement looks in)", "missing"
            )
        refine = _read_refinement(arrs, path, n)
    return LandmarkMap(sch, source, sp, ix, w, sc, ids, mean, refine)


def _read_refinement(arrs: dict, path, n: int) -> Refinement:
    patch, cell, bins = C.npz_feature_layout(arrs, path, ("refine_patch", "refine_cell", "refine_bins"))
    d = n * (2 * patch // cell) ** 2 * bins
    mean = C.npz_array(arrs, "refine_feature_mean", path, "f4", (d,))
    w = C.npz_array(arrs, "refine_weights", path, "f4", (d, 2 * n))
    bias = C.npz_array(arrs, "refine_bias", path, "f8", (2 * n,))
    return Refinement(patch, cell, bins, mean, w, bias)


def read_landmark_map(path, expected_scheme=None) -> LandmarkMap:
    """Read a ``mimic.landmark_map`` NPZ (without pickle) and check every invariant of SPEC.md.

    Parameters
    ----------
    path : str or os.PathLike
    expected_scheme : Scheme or str, optional
        Expected target scheme; another name or point count is rejected.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> from mimic_formats import builtin_scheme
    >>> p = os.path.join(tempfile.mkdtemp(), "map.npz")
    >>> ix = np.stack([np.arange(68), (np.arange(68) + 1) % 468], axis=1)
    >>> write_landmark_map(p, LandmarkMap(builtin_scheme("ibug68"), "mediapipe.face_mesh.468", 468,
    ...                                   ix, np.full((68, 2), 0.5), 2, ["a", "b"]))
    >>> lm = read_landmark_map(p, expected_scheme="ibug68")
    >>> lm.k, lm.source, lm.sample_ids
    (2, 'mediapipe.face_mesh.468', ['a', 'b'])
    """
    return _from_arrays(C.load_npz(path), path, expected_scheme)


def _to_arrays(x: LandmarkMap) -> dict:
    return {
        **npz_header("mimic.landmark_map", x.scheme),
        "source": C.u0(x.source),
        "source_points": np.array(int(x.source_points), dtype=np.int64),
        "indices": np.asarray(x.indices, dtype=np.int64),
        "weights": np.asarray(x.weights, dtype=np.float64),
        **C.npz_sample_arrays(x.sample_count, x.sample_ids),
        **_optional_arrays(x),
    }


def _optional_arrays(x: LandmarkMap) -> dict:
    out = {}
    if x.mean_points is not None:
        out["mean_points"] = np.asarray(x.mean_points, dtype=np.float64)
    r = x.refine
    if r is not None:
        out.update(
            refine_patch=np.array(int(r.patch), dtype=np.int64),
            refine_cell=np.array(int(r.cell), dtype=np.int64),
            refine_bins=np.array(int(r.bins), dtype=np.int64),
            refine_feature_mean=np.asarray(r.feature_mean, dtype=np.float32),
            refine_weights=np.asarray(r.weights, dtype=np.float32),
            refine_bias=np.asarray(r.bias, dtype=np.float64),
        )
    return out


def write_landmark_map(path, lm: LandmarkMap) -> None:
    """Write a ``mimic.landmark_map`` NPZ atomically (checked first, as the reader would).

    Examples
    --------
    See :func:`read_landmark_map`.
    """
    C.write_npz_checked(path, _to_arrays(lm), _from_arrays)
