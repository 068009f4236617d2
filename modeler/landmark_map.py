"""Learning the map from a landmark network's vertices to a scheme's points.

The person-independent fit of the tracker runs MediaPipe's Face Mesh (468
vertices) and turns them into the 68 iBUG points with a *landmark map*
(SPEC.md, "landmark map"): each point a weighted sum of a few vertices whose
weights sum to one, so that the map commutes with any similarity of the face.
A published one-to-one table (below) is the starting point; the weights are
learnt by least squares from many people's faces whose points are known, with
a ridge towards the table.

Learning happens in the *model frame* of each face (its mesh aligned to the
mean mesh by a similarity): there the weights are shared by x and y, and the
constraint ``sum(w) = 1`` makes the frame irrelevant, so the same weights apply
to meshes in image pixels.
"""

import numpy as np

from .errors import ModelerError

__all__ = [
    "MP_TO_IBUG68",
    "apply_landmark_map",
    "canonical_mean",
    "learn_landmark_map",
    "learn_refinement",
    "table_map",
]

#: The canonical frame of a map's appearance refinement: the training faces'
#: mean points with this outer-eye-corner distance (iBUG 36-45), centred here.
CANONICAL_EYE_DISTANCE = 50.0
CANONICAL_CENTRE = (100.0, 100.0)

#: MediaPipe Face Mesh (468 points) → iBUG 68, one or two mesh vertices per iBUG
#: point (two are averaged). Source: Peizhi Yan, "Mediapipe_2_Dlib_Landmarks"
#: (github.com/PeizhiYan/Mediapipe_2_Dlib_Landmarks, mediapipe2dlib/mp2dlib.py,
#: Sep. 2024), table ``mp2dlib_correspondence``; 0-based, iBUG order.
MP_TO_IBUG68 = (
    # jaw 0-16
    (127,),
    (234,),
    (93,),
    (132, 58),
    (58, 172),
    (136,),
    (150,),
    (176,),
    (152,),
    (400,),
    (379,),
    (365,),
    (397, 288),
    (361,),
    (323,),
    (454,),
    (356,),
    # brows 17-21 (subject's right), 22-26
    (70,),
    (63,),
    (105,),
    (66,),
    (107,),
    (336,),
    (296,),
    (334,),
    (293,),
    (300,),
    # nose 27-35
    (168, 6),
    (197, 195),
    (5,),
    (4,),
    (75,),
    (97,),
    (2,),
    (326,),
    (305,),
    # right eye 36-41, left eye 42-47
    (33,),
    (160,),
    (158,),
    (133,),
    (153,),
    (144,),
    (362,),
    (385,),
    (387,),
    (263,),
    (373,),
    (380,),
    # outer mouth 48-59
    (61,),
    (39,),
    (37,),
    (0,),
    (267,),
    (269,),
    (291,),
    (321,),
    (314,),
    (17,),
    (84,),
    (91,),
    # inner mouth 60-67
    (78,),
    (82,),
    (13,),
    (312,),
    (308,),
    (317,),
    (14,),
    (87,),
)


def _align_to(src, dst):
    """The similarity (as complex scale and centres) taking src onto dst."""
    a = src[:, 0] + 1j * src[:, 1]
    b = dst[:, 0] + 1j * dst[:, 1]
    am, bm = a.mean(), b.mean()
    a0, b0 = a - am, b - bm
    s = np.vdot(a0, b0) / np.vdot(a0, a0)
    return s, am, bm


def _apply(t, p):
    s, am, bm = t
    z = (p[:, 0] + 1j * p[:, 1] - am) * s + bm
    return np.stack([z.real, z.imag], axis=1)


def _mean_mesh(meshes, iterations=3):
    ref = meshes[0]
    for _ in range(iterations):
        ref = np.mean([_apply(_align_to(m, ref), m) for m in meshes], axis=0)
        ref = ref - ref.mean(axis=0)
        ref = ref / np.sqrt(np.mean(np.sum(ref * ref, axis=1)))
    return ref


def table_map(table=MP_TO_IBUG68):
    """The published table as a map: (indices, weights), each row padded to one K.

    Examples
    --------
    >>> ix, w = table_map()
    >>> ix.shape, float(w[3].sum()), ix[3].tolist(), w[3].tolist()
    ((68, 2), 1.0, [132, 58], [0.5, 0.5])
    """
    k = max(len(r) for r in table)
    ix = np.zeros((len(table), k), dtype=np.int64)
    w = np.zeros((len(table), k))
    for j, row in enumerate(table):
        for c in range(k):
            ix[j, c] = row[min(c, len(row) - 1)]
        w[j, : len(row)] = 1.0 / len(row)
    return ix, w


def learn_landmark_map(meshes, targets, neighbours=16, ridge=1e-3, table=MP_TO_IBUG68):
    """Learn the map from training faces.

    Parameters
    ----------
    meshes : (S, V, 2) array_like
        Each face's network vertices, image pixels.
    targets : (S, n, 2) array_like
        The same faces' points, image pixels (n = len(table)).
    neighbours : int
        Vertices per point: the table's own, then the nearest ones in the mean mesh.
    ridge : float
        Weight of the pull towards the table (relative to the data term per sample).

    Returns
    -------
    indices : (n, K) int64, weights : (n, K) float64
        Every row of weights sums to 1.

    Examples
    --------
    A map that is exactly a table is learnt back from faces moved by similarities:

    >>> rng = np.random.default_rng(0)
    >>> base = rng.normal(size=(6, 2))
    >>> table = ((0,), (1, 2), (3,))
    >>> def face(s, th, t):
    ...     r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
    ...     v = (base + 0.1 * rng.normal(size=base.shape)) @ r.T * s + t
    ...     return v, np.array([v[0], (v[1] + v[2]) / 2, v[3]])
    >>> faces = [face(rng.uniform(1, 3), rng.uniform(-.5, .5), rng.normal(size=2)) for _ in range(40)]
    >>> ix, w = learn_landmark_map([f[0] for f in faces], [f[1] for f in faces], neighbours=4, table=table)
    >>> m, t = faces[0]
    >>> bool(np.allclose(apply_landmark_map(ix, w, m), t, atol=1e-6))
    True
    """
    meshes = np.asarray(meshes, dtype=np.float64)[:, :, :2]
    targets = np.asarray(targets, dtype=np.float64)
    if meshes.ndim != 3 or targets.ndim != 3 or len(meshes) != len(targets):
        raise ModelerError(
            f"landmark map: {len(meshes)} meshes and {len(targets)} point sets, expected as many of each"
        )
    if len(meshes) < 2:
        raise ModelerError(
            f"landmark map: {len(meshes)} training faces; at least 2 are needed (dozens for a useful map)"
        )
    n, v = targets.shape[1], meshes.shape[1]
    if n != len(table):
        raise ModelerError(f"landmark map: the points have {n} entries, the table {len(table)}")
    if not np.all(np.isfinite(meshes)) or not np.all(np.isfinite(targets)):
        raise ModelerError("landmark map: a mesh or a point set holds a non-finite value")
    ref = _mean_mesh(meshes)
    frames = [_align_to(m, ref) for m in meshes]
    vn = np.stack([_apply(t, m) for t, m in zip(frames, meshes)])
    tn = np.stack([_apply(t, p) for t, p in zip(frames, targets)])
    k = max(neighbours, max(len(r) for r in table))
    indices = np.zeros((n, k), dtype=np.int64)
    weights = np.zeros((n, k))
    s = len(meshes)
    for j, row in enumerate(table):
        base = list(row)
        centre = ref[base].mean(axis=0)
        order = [int(i) for i in np.argsort(np.linalg.norm(ref - centre, axis=1))]
        cand = base + [i for i in order if i not in base][: k - len(base)]
        w0 = np.zeros(k)
        for b in base:
            w0[cand.index(b)] += 1.0 / len(base)
        a = np.concatenate([vn[:, cand, 0], vn[:, cand, 1]])
        b = np.concatenate([tn[:, j, 0], tn[:, j, 1]])
        lam = ridge * 2 * s
        h = a.T @ a + lam * np.eye(k)
        g = a.T @ b + lam * w0
        # min |a w - b|² + lam |w - w0|²  subject to  sum(w) = 1  (KKT system).
        kkt = np.block([[h, np.ones((k, 1))], [np.ones((1, k)), np.zeros((1, 1))]])
        sol = np.linalg.solve(kkt, np.concatenate([g, [1.0]]))
        indices[j] = cand
        weights[j] = sol[:k]
    if v <= indices.max():
        raise ModelerError(f"landmark map: the meshes have {v} vertices, the table names vertex {indices.max()}")
    return indices, weights


def apply_landmark_map(indices, weights, vertices):
    """The points of one mesh: (V, >=2) → (n, 2)."""
    v = np.asarray(vertices, dtype=np.float64)[:, :2]
    return np.einsum("nk,nkc->nc", weights, v[indices])


def canonical_mean(points, iterations=3):
    """The mean of many faces' points, aligned by similarities, in the canonical frame.

    Scaled so that the outer eye corners (iBUG 36 and 45) are
    :data:`CANONICAL_EYE_DISTANCE` apart, upright, centred on :data:`CANONICAL_CENTRE`.

    Examples
    --------
    >>> rng = np.random.default_rng(1)
    >>> face = rng.normal(size=(68, 2)) * 30
    >>> m = canonical_mean([face * 2 + 5, face @ [[0.0, 1.0], [-1.0, 0.0]] + 9])
    >>> round(float(np.linalg.norm(m[36] - m[45])), 6), np.round(m.mean(axis=0), 6).tolist()
    (50.0, [100.0, 100.0])
    """
    pts = np.asarray(points, dtype=np.float64)
    ref = _mean_mesh(pts, iterations)
    d = ref[45] - ref[36]
    rot = np.arctan2(d[1], d[0])
    c, s = np.cos(-rot), np.sin(-rot)
    ref = ref @ np.array([[c, -s], [s, c]]).T
    ref = ref * (CANONICAL_EYE_DISTANCE / np.linalg.norm(ref[45] - ref[36]))
    return ref - ref.mean(axis=0) + np.array(CANONICAL_CENTRE)


def learn_refinement(features, targets, mean_points, ridge=0.1, neighbours=None):
    """A map's appearance refinement from the tracker's features of many faces.

    By default every point's correction reads every feature. With
    ``neighbours``, a point reads only the features of its nearest points
    (itself included, nearest in ``mean_points``), so that a covered part of the
    face moves only the points near it; on the people clips that was as
    accurate but less honest (more frames off by more than 0.08 reported sure;
    ARCHITECTURE.md), so it is not the default.

    Parameters
    ----------
    features : list of FitFeatures
        ``tracker fit --features-out`` of each training face (one layout).
    targets : list of (n, 2) arrays
        The same faces' true points, image pixels.
    mean_points : (n, 2) array
        The map's canonical mean (what the features were taken in).
    ridge : float
        Ridge weight per training face: min |X W - Y|² + ridge · S · |W|², per point.
    neighbours : int or None
        Points whose features a point's correction reads (1: its own alone;
        None: all of them).

    Returns
    -------
    refine : Refinement
    before, after : float
        Mean training NME (outer-eye-corner distance) without and with it.
    """
    Refinement = _formats_refinement()
    layouts = {(f.patch, f.cell, f.bins) for f in features}
    if len(layouts) != 1:
        raise ModelerError(f"refinement: the features have {len(layouts)} layouts {sorted(layouts)}, expected one")
    mean_points = np.asarray(mean_points, dtype=np.float64)
    n = len(mean_points)
    neighbours = n if neighbours is None else neighbours
    if not 1 <= neighbours <= n:
        raise ModelerError(f"refinement: neighbours must be in 1..{n}, found {neighbours}")
    x = np.stack([np.asarray(f.features, dtype=np.float64) for f in features])
    per = x.shape[1] // n
    canon_t = [f.to_canonical(t) for f, t in zip(features, targets)]
    y = np.stack([(t - f.points).ravel() for f, t in zip(features, canon_t)])
    mu, ybar = x.mean(axis=0), y.mean(axis=0)
    xc = x - mu
    s = len(x)
    # The points that read the same features share one solve (all of them, by default).
    readers = {}
    for j in range(n):
        near = np.argsort(np.linalg.norm(mean_points - mean_points[j], axis=1), kind="stable")[:neighbours]
        readers.setdefault(tuple(sorted(int(i) for i in near)), []).append(j)
    w = np.zeros((x.shape[1], 2 * n))
    for near, points in readers.items():
        cols = np.concatenate([np.arange(i * per, (i + 1) * per) for i in near])
        outs = np.array([[2 * j, 2 * j + 1] for j in points]).ravel()
        a = xc[:, cols]
        # The dual form: S faces, fewer than the features read.
        alpha = np.linalg.solve(a @ a.T + ridge * s * np.eye(s), y[:, outs] - ybar[outs])
        w[np.ix_(cols, outs)] = a.T @ alpha
    pred = xc @ w + ybar

    def nme(delta):
        errs = []
        for f, t, d in zip(features, canon_t, delta):
            p = f.points + d.reshape(-1, 2)
            errs.append(np.linalg.norm(p - t, axis=1).mean() / np.linalg.norm(t[36] - t[45]))
        return float(np.mean(errs))

    patch, cell, bins = layouts.pop()
    refine = Refinement(patch, cell, bins, mu.astype(np.float32), w.astype(np.float32), ybar)
    return refine, nme(np.zeros_like(y)), nme(pred)


def _formats_refinement():
    from . import _formats

    return _formats.get("Refinement")
