"""Pre-filled sketches: carry the face's eigen-expressions over to a character.

An author draws the mean sketch; the 2m sketches at ``e_k = ±3σ_k`` are made
here by a smooth warp, as a starting point to correct by hand (or to use as
they are):

1. Correspondence: which character landmarks stand for which face points
   (a file, else the character's own ``correspondence`` ties, else equal
   names, or -- failing all -- a bounding-box fit).
2. The face model's mean is placed onto the character by the similarity that
   fits its corresponding points onto the character's (eq. 16-17), and a
   thin-plate spline ``φ`` takes the placed points onto the character's
   landmarks exactly.
3. For slot ``±k`` the face shape ``v̄ ± 3σ_k ṽ_k`` is placed the same way and
   pushed through ``φ``; the displacements it gives at the control points are
   spread over every character landmark by a second thin-plate spline (the
   displacement field), evaluated at the landmarks.
4. The two halves are made mirror images (eq. 9; they differ only at second
   order) and the in-plane pose part (translation, scale, rotation about the
   mean sketch) is removed, so the sketches are already "aligned to x⁰".

The correspondence file is JSON::

    {"pairs": [["character_landmark_name", "face_point_name"], ...]}
"""

import json
from dataclasses import dataclass

import numpy as np

from ._checks import as_shape, as_shapes, read_json
from .align import apply_similarity, similarity_align
from .errors import ModelerError
from .tps import tps_eval, tps_fit

__all__ = ["Correspondence", "read_correspondence", "resolve_correspondence", "remove_pose", "prefill_sketches"]


@dataclass
class Correspondence:
    """Which character landmarks stand for which face points.

    Attributes
    ----------
    character : (c,) int ndarray or None
        Character landmark indices; None for the bounding-box fallback.
    face : (c,) int ndarray or None
        Face (scheme) point indices, pair by pair.
    method : str
        ``"file"``, ``"names"`` or ``"bbox"``.
    note : str
        One line saying what was used, for the command's output.
    """

    character: object
    face: object
    method: str
    note: str = ""


def read_correspondence(path):
    """Read a correspondence file: ``{"pairs": [[character, face], ...]}``.

    Returns
    -------
    list of (str, str)

    Raises
    ------
    ModelerError
        A missing or unreadable file, bad JSON, or pairs that are not two
        strings each.

    Examples
    --------
    >>> import json, os, tempfile
    >>> p = os.path.join(tempfile.mkdtemp(), "corr.json")
    >>> _ = open(p, "w").write(json.dumps({"pairs": [["eye_l", "pupil_l"]]}))
    >>> read_correspondence(p)
    [('eye_l', 'pupil_l')]
    """
    doc = read_json(path)
    if isinstance(doc, dict) and doc.get("format", "mimic.correspondence") != "mimic.correspondence":
        raise ModelerError(f"{path}: field 'format': expected \"mimic.correspondence\", found {doc['format']!r}")
    if isinstance(doc, dict) and doc.get("version", 1) != 1:
        raise ModelerError(f"{path}: field 'version': expected 1, found {doc['version']!r}")
    if not isinstance(doc, dict) or not isinstance(doc.get("pairs"), list):
        raise ModelerError(f'{path}: expected a JSON object {{"pairs": [[character_landmark, face_point], ...]}}')
    out = []
    for i, pr in enumerate(doc["pairs"]):
        if not isinstance(pr, list) or len(pr) != 2 or not all(isinstance(x, str) for x in pr):
            raise ModelerError(
                f"{path}: field 'pairs[{i}]': expected [character_landmark_name, "
                f"face_point_name], found {json.dumps(pr)[:60]}"
            )
        out.append((pr[0], pr[1]))
    return out


def resolve_correspondence(character_names, face_names, pairs=None, source="correspondence"):
    """Turn names into index pairs, with the fallbacks of ``modeler prefill``.

    Parameters
    ----------
    character_names : sequence of str
        The character's landmark names.
    face_names : sequence of str
        The face scheme's point names.
    pairs : sequence of (str, str), optional
        From `read_correspondence`.  Without it, landmarks whose names equal
        face point names are used (when there are at least 3), and failing
        that the bounding-box fit.
    source : str
        The pairs' file name, for messages.

    Returns
    -------
    Correspondence

    Raises
    ------
    ModelerError
        An unknown name, a landmark paired twice, or fewer than 3 pairs.

    Examples
    --------
    >>> c = resolve_correspondence(["a", "b", "c", "z"], ["c", "b", "a"])
    >>> c.method, c.character.tolist(), c.face.tolist()
    ('names', [0, 1, 2], [2, 1, 0])
    >>> resolve_correspondence(["p", "q"], ["a", "b", "c"]).method
    'bbox'
    """
    cidx = {n: i for i, n in enumerate(character_names)}
    fidx = {n: i for i, n in enumerate(face_names)}
    if pairs is not None:
        ci, fi, seen = [], [], set()
        for j, (cn, fn) in enumerate(pairs):
            if cn not in cidx:
                raise ModelerError(f"{source}: pairs[{j}]: the character has no landmark '{cn}'")
            if fn not in fidx:
                raise ModelerError(f"{source}: pairs[{j}]: the face scheme has no point '{fn}'")
            if cn in seen:
                raise ModelerError(f"{source}: pairs[{j}]: landmark '{cn}' is paired twice")
            seen.add(cn)
            ci.append(cidx[cn])
            fi.append(fidx[fn])
        if len(ci) < 3:
            raise ModelerError(f"{source}: {len(ci)} pairs; the warp needs at least 3")
        return Correspondence(np.array(ci), np.array(fi), "file", f"correspondence from {source}: {len(ci)} pairs")
    common = [n for n in character_names if n in fidx]
    if len(common) >= 3:
        return Correspondence(
            np.array([cidx[n] for n in common]),
            np.array([fidx[n] for n in common]),
            "names",
            f"correspondence by name: {len(common)} landmarks named like face points",
        )
    return Correspondence(
        None,
        None,
        "bbox",
        "no correspondence (no file, and fewer than 3 landmarks named like "
        "face points): the character's landmark bounding box is fitted to "
        "the face mean's",
    )


def remove_pose(x0, delta):
    """Remove the in-plane pose part of a change `delta` of shape `x0`.

    Projects out translation, scaling about the centroid and rotation (the
    tangent of the similarity transforms at `x0`), so that ``x0 + delta``
    is aligned to `x0` to first order.

    Examples
    --------
    >>> import numpy as np
    >>> x0 = np.array([[0.0, 0.0], [2.0, 0.0], [0.0, 2.0]])
    >>> print(np.round(remove_pose(x0, 0.1 * x0 + 1.0), 12))  # pure pose
    [[0. 0.]
     [0. 0.]
     [0. 0.]]
    """
    x0 = np.asarray(x0, dtype=np.float64)
    d = np.asarray(delta, dtype=np.float64)
    c = x0 - x0.mean(axis=0)
    basis = np.stack(
        [
            np.tile([1.0, 0.0], len(x0)),
            np.tile([0.0, 1.0], len(x0)),
            c.reshape(-1),
            np.stack([-c[:, 1], c[:, 0]], axis=1).reshape(-1),
        ],
        axis=1,
    )
    q, r = np.linalg.qr(basis)
    keep = np.abs(np.diag(r)) > 1e-12 * max(1.0, np.abs(r).max())
    q = q[:, keep]
    flat = d.reshape(d.shape[:-2] + (-1,))
    return (flat - (flat @ q) @ q.T).reshape(d.shape)


def _bbox_fit(face_mean, x0):
    """Per-axis scale and offset taking the face mean's box onto x0's."""
    flo, fhi = face_mean.min(axis=0), face_mean.max(axis=0)
    clo, chi = x0.min(axis=0), x0.max(axis=0)
    fs, cs = fhi - flo, chi - clo
    if not np.any(cs > 0):
        raise ModelerError("character: all landmarks at one place; nothing to fit the face to")
    scale = np.where((fs > 0) & (cs > 0), cs / np.where(fs > 0, fs, 1.0), 0.0)
    # A flat box on one axis takes the other axis's scale.
    scale[scale == 0] = scale.max()
    offset = (clo + chi) / 2 - scale * (flo + fhi) / 2
    return scale, offset


def prefill_sketches(x0, face_mean, face_modes, face_sigma, correspondence, k=3.0, regularization=0.0):
    """The 2m sketches ``x^{i±}`` at ``e_i = ±kσ_i``, carried from the face.

    Parameters
    ----------
    x0 : (l, 2) array_like
        The character's mean sketch (character pixels, y down).
    face_mean : (n, 2) array_like
        The expression model's ``v̄``.
    face_modes : (m, n, 2) array_like
        ``ṽ_i``.
    face_sigma : (m,) array_like
        ``σ_i = √λ_i``.
    correspondence : Correspondence
        From `resolve_correspondence`.
    k : float
        How many σ the sketches stand for (3, as the paper).
    regularization : float
        Smoothing of the thin-plate splines (0: interpolate).

    Returns
    -------
    x_plus, x_minus : (m, l, 2) ndarray
        ``x0 ± d_i`` with ``d_i`` free of in-plane pose (`remove_pose`).

    Raises
    ------
    ModelerError
        Correspondence points that do not span the plane, and the errors of
        `tps_fit`.

    Examples
    --------
    A character that is the face itself, twice as big, moves as the face:

    >>> import numpy as np
    >>> rng = np.random.default_rng(1)
    >>> mean = rng.normal(size=(8, 2)); mode = rng.normal(size=(1, 8, 2))
    >>> mode = remove_pose(mean, mode); mode /= np.linalg.norm(mode)
    >>> corr = resolve_correspondence(list("abcdefgh"), list("abcdefgh"))
    >>> xp, xm = prefill_sketches(2 * mean, mean, mode, [0.1], corr)
    >>> bool(np.allclose(xp[0], 2 * (mean + 0.3 * mode[0])))
    True
    """
    x0 = as_shape(x0, "mean sketch")
    fm = as_shape(face_mean, "face mean")
    modes = as_shapes(face_modes, "face modes") if len(face_modes) else np.zeros((0,) + fm.shape)
    sig = np.asarray(face_sigma, dtype=np.float64).reshape(-1)
    if modes.shape[1:] != fm.shape or sig.shape[0] != modes.shape[0]:
        raise ModelerError(
            f"face model: {modes.shape[0]} modes of {modes.shape[1:]} and "
            f"{sig.shape[0]} sigmas for a mean of {fm.shape}"
        )
    m = modes.shape[0]
    if correspondence.method == "bbox":
        scale, offset = _bbox_fit(fm, x0)
        place = lambda pts: pts * scale + offset
        ctrl = place(fm)
        phi = None
        fi = np.arange(fm.shape[0])
    else:
        ci, fi = correspondence.character, correspondence.face
        c_pts = x0[ci]
        f_pts = fm[fi]
        t = similarity_align(f_pts, c_pts)
        place = lambda pts: apply_similarity(pts, t)
        phi = tps_fit(place(f_pts), c_pts, regularization)
        ctrl = c_pts
    warp = (lambda p: p) if phi is None else (lambda p: tps_eval(phi, p))
    field_basis = None
    d = np.zeros((m,) + x0.shape)
    for i in range(m):
        halves = []
        for sgn in (1.0, -1.0):
            s = fm[fi] + sgn * k * sig[i] * modes[i][fi]
            delta = warp(place(s)) - ctrl
            halves.append(delta)
        delta = (halves[0] - halves[1]) / 2.0
        if field_basis is None:
            # The displacement field's spline depends on the control points
            # only; fit it once and reuse its weights through linearity.
            field_basis = _field_operator(ctrl, x0, regularization)
        d[i] = field_basis @ delta
    d = remove_pose(x0, d)
    return x0 + d, x0 - d


def _field_operator(ctrl, x0, regularization):
    """Matrix L (l, c) with ``L @ values = tps_fit(ctrl, values)(x0)``."""
    c = ctrl.shape[0]
    f = tps_fit(ctrl, np.eye(c), regularization)
    return tps_eval(f, x0)
