"""A person's reference jets (``mimic.enrollment``, NPZ)."""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from . import _check as C
from ._npzscheme import npz_header, read_npz_scheme
from .errors import FormatError
from .scheme import Scheme

__all__ = ["Enrollment", "read_enrollment", "write_enrollment", "GABOR_K", "GABOR_PHI", "GABOR_SIGMA"]

#: Wave numbers ``k_nu = 2^(-(nu+2)/2) pi``, nu = 0..3, radians per pixel.
GABOR_K = np.array([2.0 ** (-(nu + 2) / 2) * np.pi for nu in range(4)])
#: Orientations ``phi_mu = mu pi / 6``, mu = 0..5.
GABOR_PHI = np.array([mu * np.pi / 6 for mu in range(6)])
#: ``sigma = 2 pi``.
GABOR_SIGMA = 2 * np.pi


@dataclass
class Enrollment:
    """V views of a person's jets (a "bunch").

    Attributes
    ----------
    scheme : Scheme
    jets : numpy.ndarray, complex64 (V, n, 24)
        Index ``j = mu + 6 nu`` (eq. 3).
    points : numpy.ndarray, float64 (V, n, 2)
    image_size : numpy.ndarray, int64 (V, 2)
        ``(width, height)``.
    jet_scale : numpy.ndarray, float64 (V,)
    sources, persons : list of str, length V
    gabor_k, gabor_phi : numpy.ndarray, (4,), (6,)
    gabor_sigma : float

    Examples
    --------
    >>> from mimic_formats import builtin_scheme
    >>> e = Enrollment(builtin_scheme("paper38"), np.ones((1, 38, 24), np.complex64),
    ...                np.zeros((1, 38, 2)), np.array([[640, 480]]), np.ones(1), ["me.png"], [""])
    >>> e.views
    1
    """

    scheme: Scheme
    jets: np.ndarray
    points: np.ndarray
    image_size: np.ndarray
    jet_scale: np.ndarray
    sources: list
    persons: list
    gabor_k: np.ndarray = field(default_factory=lambda: GABOR_K.copy())
    gabor_phi: np.ndarray = field(default_factory=lambda: GABOR_PHI.copy())
    gabor_sigma: float = GABOR_SIGMA

    @property
    def views(self) -> int:
        """V, the number of views."""
        return int(np.asarray(self.jets).shape[0])


def _from_arrays(arrs: dict, path, scheme=None) -> Enrollment:
    C.npz_check_format_version(arrs, "mimic.enrollment", path)
    sch = read_npz_scheme(arrs, path, scheme)
    n = sch.n
    jets = C.npz_need(arrs, "jets", path)
    if jets.ndim != 3 or jets.shape[0] < 1:
        raise FormatError(path, "jets", "shape (V, n, 24) with V >= 1", str(jets.shape))
    V = jets.shape[0]
    jets = C.npz_array(arrs, "jets", path, "c8", (V, n, 24))
    norms = np.linalg.norm(jets.reshape(V * n, 24), axis=1).reshape(V, n)
    if not np.all(norms > 0):
        v, i = np.argwhere(~(norms > 0))[0]
        raise FormatError(path, f"jets[{v}][{i}]", "a jet with non-zero norm", "all zeros")
    points = C.npz_array(arrs, "points", path, "f8", (V, n, 2))
    image_size = C.npz_array(arrs, "image_size", path, "i8", (V, 2))
    if not np.all(image_size > 0):
        v, j = np.argwhere(~(image_size > 0))[0]
        raise FormatError(path, f"image_size[{v}][{j}]", "> 0", str(image_size[v, j]))
    jet_scale = C.npz_array(arrs, "jet_scale", path, "f8", (V,))
    if not np.all(jet_scale > 0):
        v = int(np.argwhere(~(jet_scale > 0))[0][0])
        raise FormatError(path, f"jet_scale[{v}]", "> 0", repr(float(jet_scale[v])))
    sources = C.npz_array(arrs, "sources", path, "U", (V,))
    persons = C.npz_array(arrs, "persons", path, "U", (V,))
    gk = C.npz_array(arrs, "gabor_k", path, "f8", (4,))
    gp = C.npz_array(arrs, "gabor_phi", path, "f8", (6,))
    gs = C.npz_float(arrs, "gabor_sigma", path)
    if not np.all(gk > 0):
        raise FormatError(path, "gabor_k", "wave numbers > 0", gk.tolist())
    if not gs > 0:
        raise FormatError(path, "gabor_sigma", "> 0", repr(gs))
    return Enrollment(
        sch, jets, points, image_size, jet_scale, [str(s) for s in sources], [str(s) for s in persons], gk, gp, gs
    )


def read_enrollment(path, scheme=None) -> Enrollment:
    """Read a ``mimic.enrollment`` NPZ (without pickle) and check it.

    Parameters
    ----------
    path : str or os.PathLike
    scheme : Scheme or str, optional
        Expected scheme; another name or point count is rejected.

    Raises
    ------
    FormatError

    Examples
    --------
    >>> import tempfile, os
    >>> from mimic_formats import builtin_scheme
    >>> p = os.path.join(tempfile.mkdtemp(), "e.npz")
    >>> e = Enrollment(builtin_scheme("paper38"), np.ones((2, 38, 24), np.complex64),
    ...                np.zeros((2, 38, 2)), np.full((2, 2), 100), np.ones(2), ["a.png", "b.png"], ["", ""])
    >>> write_enrollment(p, e)
    >>> read_enrollment(p, scheme="paper38").views
    2
    """
    return _from_arrays(C.load_npz(path), path, scheme)


def _to_arrays(e: Enrollment) -> dict:
    return {
        **npz_header("mimic.enrollment", e.scheme),
        "jets": np.asarray(e.jets, dtype=np.complex64),
        "points": np.asarray(e.points, dtype=np.float64),
        "image_size": np.asarray(e.image_size, dtype=np.int64),
        "jet_scale": np.asarray(e.jet_scale, dtype=np.float64),
        "sources": C.u1(e.sources),
        "persons": C.u1(e.persons),
        "gabor_k": np.asarray(e.gabor_k, dtype=np.float64),
        "gabor_phi": np.asarray(e.gabor_phi, dtype=np.float64),
        "gabor_sigma": np.array(float(e.gabor_sigma), dtype=np.float64),
    }


def write_enrollment(path, e: Enrollment) -> None:
    """Write a ``mimic.enrollment`` NPZ atomically (checked first, as the reader would).

    Examples
    --------
    See :func:`read_enrollment`.
    """
    C.write_npz_checked(path, _to_arrays(e), _from_arrays)
