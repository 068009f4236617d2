"""What the fit's appearance refinement looks at for one face (``mimic.fit_features``, NPZ).

Written by ``tracker fit --features-out``; read by ``modeler fit-map --refine``,
which learns the refinement from the tracker's own feature values.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import _check as C
from ._npzscheme import npz_header, read_npz_scheme
from .errors import FormatError
from .scheme import Scheme

__all__ = ["FitFeatures", "read_fit_features", "write_fit_features"]


@dataclass
class FitFeatures:
    """One face's features at a landmark map's points, in the map's canonical frame.

    Attributes
    ----------
    scheme : Scheme
        The map's scheme (n points).
    patch, cell, bins : int
        The feature layout (as a map's refinement: ``refine_patch`` ...).
    features : numpy.ndarray, float32 (D,)
        D = n * (2 * patch // cell) ** 2 * bins.
    points : numpy.ndarray, float64 (n, 2)
        The map's points, canonical frame.
    to_image : numpy.ndarray, float64 (4,)
        Canonical -> image pixels, ``(a, b, tx, ty)``: x = a u - b v + tx, y = b u + a v + ty.
    """

    scheme: Scheme
    patch: int
    cell: int
    bins: int
    features: np.ndarray
    points: np.ndarray
    to_image: np.ndarray

    def to_canonical(self, points: np.ndarray) -> np.ndarray:
        """Image points (k, 2) in the canonical frame (the inverse of ``to_image``).

        Examples
        --------
        >>> from mimic_formats import builtin_scheme
        >>> f = FitFeatures(builtin_scheme("ibug68"), 1, 1, 1, np.zeros(68 * 4, np.float32),
        ...                 np.zeros((68, 2)), np.array([0.0, 2.0, 10.0, 0.0]))
        >>> f.to_canonical(np.array([[10.0, 2.0]])).tolist()
        [[1.0, 0.0]]
        """
        a, b, tx, ty = (float(v) for v in self.to_image)
        z = (np.asarray(points, dtype=np.float64) @ [1.0, 1j]) - (tx + 1j * ty)
        w = z / (a + 1j * b)
        return np.stack([w.real, w.imag], axis=1)


def _from_arrays(arrs: dict, path, scheme=None) -> FitFeatures:
    C.npz_check_format_version(arrs, "mimic.fit_features", path)
    sch = read_npz_scheme(arrs, path, scheme)
    n = sch.n
    patch, cell, bins = C.npz_feature_layout(arrs, path, ("patch", "cell", "bins"))
    d = n * (2 * patch // cell) ** 2 * bins
    f = C.npz_array(arrs, "features", path, "f4", (d,))
    p = C.npz_array(arrs, "points", path, "f8", (n, 2))
    t = C.npz_array(arrs, "to_image", path, "f8", (4,))
    if t[0] == 0 and t[1] == 0:
        raise FormatError(path, "to_image", "a similarity of non-zero scale", "scale 0")
    return FitFeatures(sch, patch, cell, bins, f, p, t)


def read_fit_features(path) -> FitFeatures:
    """Read a ``mimic.fit_features`` NPZ (without pickle), checking SPEC.md's invariants.

    Raises
    ------
    FormatError
    """
    return _from_arrays(C.load_npz(path), path)


def write_fit_features(path, x: FitFeatures) -> None:
    """Write a ``mimic.fit_features`` NPZ atomically (checked first, as the reader would)."""
    arrs = {
        **npz_header("mimic.fit_features", x.scheme),
        "patch": np.array(int(x.patch), dtype=np.int64),
        "cell": np.array(int(x.cell), dtype=np.int64),
        "bins": np.array(int(x.bins), dtype=np.int64),
        "features": np.asarray(x.features, dtype=np.float32),
        "points": np.asarray(x.points, dtype=np.float64),
        "to_image": np.asarray(x.to_image, dtype=np.float64),
    }
    C.write_npz_checked(path, arrs, _from_arrays)
