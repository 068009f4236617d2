"""The imitation model of a drawn character (section 3.3, eq. 9-12).

From 2m+1 sketches -- the mean expression ``x⁰`` and, for each mode ``i``,
``x^{i+}`` and ``x^{i-}`` drawn at ``e_i = ±3σ_i`` -- derive the character's
own point distribution model ``ū, ũ_i, σ_i``; then any face expression ``e``
becomes a character shape ``u = ū + Σ (e_i / √λ_i) σ_i ũ_i``.
"""

from dataclasses import dataclass

import numpy as np

from ._checks import as_shape, as_shapes
from .align import apply_similarity, invert_similarity, similarity_align
from .errors import ModelerError

__all__ = ["Imitation", "build_character", "character_shape", "mode_inconsistency", "align_sketch"]


@dataclass
class Imitation:
    """A character's imitation model (the SPEC's ``imitation`` block).

    Attributes
    ----------
    mean : (l, d) ndarray
        ``ū = x⁰``.
    modes : (m, l, d) ndarray
        ``ũ_i``, unit norm (zero for a mode whose sketches do not differ).
    sigma : (m,) ndarray
        ``σ_i >= 0``.
    modes_negative, sigma_negative : ndarray or None
        Asymmetric model only: used for ``e_i < 0``, while `modes` and
        `sigma` then come from ``x^{i+} - x⁰`` and serve ``e_i >= 0``.
    inconsistency : (m,) ndarray
        Per mode, ``|a - b| / (|a| + |b|)`` with ``a = x^{i+} - x⁰`` and
        ``b = x⁰ - x^{i-}``: 0 when the two sketches are exact opposites about
        the mean (eq. 9 holds), 1 when they move the same way.  A symmetric
        model of a mode with a large value will not pass through its sketches.
    """

    mean: np.ndarray
    modes: np.ndarray
    sigma: np.ndarray
    modes_negative: np.ndarray | None = None
    sigma_negative: np.ndarray | None = None
    inconsistency: np.ndarray | None = None

    @property
    def m(self):
        return int(self.modes.shape[0])

    @property
    def asymmetric(self):
        return self.modes_negative is not None


def mode_inconsistency(x0, x_plus, x_minus):
    """How far each mode's sketches are from eq. 9, in [0, 1].

    ``|a - b| / (|a| + |b|)`` with ``a = x⁺ - x⁰``, ``b = x⁰ - x⁻`` (0 when
    both are zero).  Shapes must already be aligned.

    Examples
    --------
    >>> import numpy as np
    >>> x0 = np.zeros((2, 2)); d = np.array([[1.0, 0.0], [0.0, 0.0]])
    >>> print(mode_inconsistency(x0, np.stack([d, d]), np.stack([-d, d])))
    [0. 1.]
    """
    x0 = np.asarray(x0, dtype=np.float64)
    a = (np.asarray(x_plus, dtype=np.float64) - x0).reshape(len(x_plus), -1)
    b = (x0 - np.asarray(x_minus, dtype=np.float64)).reshape(len(x_minus), -1)
    num = np.linalg.norm(a - b, axis=1)
    den = np.linalg.norm(a, axis=1) + np.linalg.norm(b, axis=1)
    return np.where(den > 0, num / np.where(den > 0, den, 1.0), 0.0)


def align_sketch(sketch, x0):
    """Bring a 2D sketch into the frame of the mean sketch `x0`.

    Fits the similarity that maps `x0` best onto the sketch and applies its
    inverse (eq. 18) to the sketch.  The other way round -- fitting the
    sketch onto `x0` -- shrinks every sketch that differs from `x0` by an
    expression (least squares pulls the moved points in by about
    ``|d|² / |x0|²``), which would make the +i and -i sketches look
    inconsistent and keep ``character_shape`` off the drawn sketch.  This way
    a sketch that is ``x0`` plus a pose-free change, drawn at any position,
    size and angle, comes back exactly as drawn.

    Examples
    --------
    >>> import numpy as np
    >>> x0 = np.array([[-1.0, -1.0], [1.0, -1.0], [1.0, 1.0], [-1.0, 1.0],
    ...                [0.0, 0.0]])
    >>> # The centre drops, the corners rise: no translation, scale or turn.
    >>> d = np.array([[0.0, -0.1]] * 4 + [[0.0, 0.4]])
    >>> posed = apply_similarity(x0 + d, (2.0, 0.5, 10.0, 3.0))
    >>> bool(np.allclose(align_sketch(posed, x0), x0 + d))
    True
    """
    t = similarity_align(x0, sketch)
    return apply_similarity(sketch, invert_similarity(t))


def _unit(diff, scale):
    """diff / scale per mode, 0 where scale is 0 (a mode the sketch ignores)."""
    safe = np.where(scale > 0, scale, 1.0)
    out = diff / safe[:, None, None]
    out[scale == 0] = 0.0
    return out


def build_character(x0, x_plus, x_minus, asymmetric=False, align=None):
    """Derive the imitation model from 2m+1 sketches (eq. 11-12).

    Parameters
    ----------
    x0 : (l, d) array_like
        The mean-expression sketch's landmarks (d = 2 or 3).
    x_plus, x_minus : (m, l, d) array_like
        The sketches at ``e_i = +3σ_i`` and ``-3σ_i``, mode by mode.
    asymmetric : bool
        Model each half separately: ``σ⁺_i = |x^{i+} - x⁰| / 3`` and
        ``σ⁻_i = |x⁰ - x^{i-}| / 3``, so that the character passes through
        all three sketches even when they are not symmetric.
    align : bool, optional
        Align every sketch to `x0` by a similarity transform first (the paper
        says "after alignment to x⁰"; see `align_sketch` for which way).  Default: True for 2D, False for 3D
        (a mesh's sketches share one coordinate frame; a 2D similarity does
        not apply).

    Returns
    -------
    Imitation

    Raises
    ------
    ModelerError
        Wrong shapes, differing landmark counts, a different number of plus
        and minus sketches, or non-finite landmarks.

    Examples
    --------
    >>> import numpy as np
    >>> x0 = np.array([[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]])
    >>> u = np.array([[0.0, 0.0], [0.0, 0.0], [0.0, 1.0]])  # unit norm
    >>> im = build_character(x0, [x0 + 0.6 * u], [x0 - 0.6 * u], align=False)
    >>> print(np.round(im.sigma, 6), np.round(im.inconsistency, 6))
    [0.2] [0.]
    """
    x0 = as_shape(x0, "x0", dims=(2, 3))
    l, d = x0.shape
    if len(x_plus) == 0 or len(x_minus) == 0:
        raise ModelerError("sketches: need at least one +i and one -i sketch")
    xp = as_shapes(x_plus, "x_plus", dims=(2, 3))
    xm = as_shapes(x_minus, "x_minus", dims=(2, 3))
    if xp.shape[0] != xm.shape[0]:
        raise ModelerError(
            f"sketches: {xp.shape[0]} '+' sketches but {xm.shape[0]} '-' sketches; need one of each per mode"
        )
    for name, arr in (("x_plus", xp), ("x_minus", xm)):
        if arr.shape[1:] != (l, d):
            raise ModelerError(
                f"{name}: sketches have {arr.shape[1]} landmarks of {arr.shape[2]} coordinates, x0 has {l} of {d}"
            )
    if align is None:
        align = d == 2
    if align:
        if d != 2:
            raise ModelerError("align: similarity alignment is 2D only")
        xp = np.stack([align_sketch(s, x0) for s in xp])
        xm = np.stack([align_sketch(s, x0) for s in xm])
    incons = mode_inconsistency(x0, xp, xm)
    if not asymmetric:
        diff = xp - xm
        sigma = np.linalg.norm(diff.reshape(len(diff), -1), axis=1) / 6.0
        modes = _unit(diff, 6.0 * sigma)
        return Imitation(x0, modes, sigma, inconsistency=incons)
    up = xp - x0
    down = x0 - xm
    sig_p = np.linalg.norm(up.reshape(len(up), -1), axis=1) / 3.0
    sig_m = np.linalg.norm(down.reshape(len(down), -1), axis=1) / 3.0
    return Imitation(x0, _unit(up, 3.0 * sig_p), sig_p, _unit(down, 3.0 * sig_m), sig_m, inconsistency=incons)


def character_shape(e, face_eigenvalues, mean, modes, sigma, modes_negative=None, sigma_negative=None):
    """Character shape for a face expression: ``u = ū + Σ (e_i/√λ_i) σ_i ũ_i``.

    Parameters
    ----------
    e : (m,) or (N, m) array_like
        Face expression vector(s), in the expression model's units.
    face_eigenvalues : (m,) array_like
        The expression model's ``λ_i``.
    mean, modes, sigma : arrays
        The imitation model (see `Imitation`).
    modes_negative, sigma_negative : arrays, optional
        For an asymmetric model: used where ``e_i < 0``.

    Returns
    -------
    (l, d) or (N, l, d) ndarray
        In the character's (aligned) coordinates.

    Examples
    --------
    >>> import numpy as np
    >>> mean = np.zeros((1, 2)); modes = np.array([[[1.0, 0.0]]])
    >>> print(character_shape([6.0], [4.0], mean, modes, [2.0]))
    [[6. 0.]]
    """
    e = np.asarray(e, dtype=np.float64)
    lam = np.asarray(face_eigenvalues, dtype=np.float64)
    mean = np.asarray(mean, dtype=np.float64)
    modes = np.asarray(modes, dtype=np.float64)
    sigma = np.asarray(sigma, dtype=np.float64)
    m = modes.shape[0]
    if e.shape[-1] != m or lam.shape != (m,) or sigma.shape != (m,):
        raise ModelerError(
            f"e: expected {m} coefficients with {m} face eigenvalues and "
            f"{m} sigmas, found {e.shape[-1]}, {lam.shape[0]}, {sigma.shape[0]}"
        )
    if np.any(lam <= 0):
        raise ModelerError("face_eigenvalues: must all be > 0")
    z = e / np.sqrt(lam)  # the expression in standard deviations
    if modes_negative is None:
        coef = z * sigma
        return mean + np.tensordot(coef, modes, axes=([-1], [0]))
    neg = np.asarray(modes_negative, dtype=np.float64)
    sneg = np.asarray(sigma_negative, dtype=np.float64)
    pos_part = np.where(z >= 0, z, 0.0) * sigma
    neg_part = np.where(z < 0, z, 0.0) * sneg
    return mean + np.tensordot(pos_part, modes, axes=([-1], [0])) + np.tensordot(neg_part, neg, axes=([-1], [0]))
