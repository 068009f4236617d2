"""Tests of the modeler's math (alignment, Procrustes, PCA, character)."""

import numpy as np
import pytest

from modeler import (
    ModelerError,
    Similarity,
    apply_similarity,
    build_character,
    build_model,
    character_shape,
    choose_modes,
    clamp,
    fit,
    generalized_procrustes,
    invert_similarity,
    mahalanobis,
    pca,
    project,
    reconstruct,
    reconstruction_error,
    similarity_align,
)


def face_like(rng, n=12):
    """A random, clearly non-degenerate shape in the model frame."""
    p = rng.normal(size=(n, 2))
    p -= p.mean(axis=0)
    return p / np.sqrt(np.mean(np.sum(p * p, axis=1)))


def rms(a, b):
    return float(np.sqrt(np.mean(np.sum((np.asarray(a) - b) ** 2, axis=-1))))


# --- alignment -------------------------------------------------------------


def test_alignment_recovers_known_similarity():
    rng = np.random.default_rng(1)
    src = face_like(rng) * 40 + 100
    truth = Similarity(1.7, -0.6, 12.0, -30.0)
    t = similarity_align(src, apply_similarity(src, truth))
    assert np.allclose(t, truth, atol=1e-10)


def test_alignment_inverse_is_eq18():
    t = Similarity(0.5, 2.0, 3.0, -4.0)
    inv = invert_similarity(t)
    # Written out as in eq. 18.
    s, th, tx, ty = t
    assert np.allclose(
        inv, (1 / s, -th, -(tx * np.cos(th) + ty * np.sin(th)) / s, (tx * np.sin(th) - ty * np.cos(th)) / s)
    )
    p = np.random.default_rng(2).normal(size=(5, 2))
    assert np.allclose(apply_similarity(apply_similarity(p, t), inv), p)


def test_zero_weight_points_are_ignored():
    rng = np.random.default_rng(3)
    src = face_like(rng)
    truth = Similarity(2.0, 0.4, 5.0, 6.0)
    dst = apply_similarity(src, truth)
    dst[:3] += rng.normal(scale=50.0, size=(3, 2))  # wild outliers
    w = np.ones(len(src))
    w[:3] = 0.0
    assert np.allclose(similarity_align(src, dst, w), truth, atol=1e-10)
    # Without the weights the outliers do pull the fit away.
    assert not np.allclose(similarity_align(src, dst), truth, atol=1e-3)


def test_alignment_minimises_eq17():
    rng = np.random.default_rng(4)
    src, dst = face_like(rng), face_like(rng)
    w = rng.uniform(0.1, 2.0, size=len(src))
    t = np.array(similarity_align(src, dst, w))

    def cost(p):
        r = dst - apply_similarity(src, p)
        return np.sum(w * np.sum(r * r, axis=1))

    best = cost(t)
    for _ in range(20):
        assert cost(t + rng.normal(scale=1e-3, size=4)) >= best


# --- Procrustes --------------------------------------------------------------


def test_procrustes_recovers_known_mean():
    rng = np.random.default_rng(5)
    truth = face_like(rng)
    shapes = [
        apply_similarity(truth, (rng.uniform(20, 80), rng.uniform(-0.5, 0.5), *rng.uniform(-100, 300, size=2)))
        for _ in range(15)
    ]
    aligned, mean, ts = generalized_procrustes(shapes)
    # Model frame: centred, unit RMS radius.
    assert np.allclose(mean.mean(axis=0), 0, atol=1e-12)
    assert np.isclose(np.sqrt(np.mean(np.sum(mean**2, axis=1))), 1.0)
    # truth is already in the model frame; the mean equals it up to a rotation.
    t = similarity_align(mean, truth)
    assert np.isclose(t.s, 1.0) and rms(apply_similarity(mean, t), truth) < 1e-9
    for s, a, tr in zip(shapes, aligned, ts):
        assert rms(a, mean) < 1e-9
        assert np.allclose(apply_similarity(s, tr), a)


def test_procrustes_mean_is_upright_on_average():
    rng = np.random.default_rng(6)
    truth = face_like(rng)
    # Rotations symmetric about 0 (the first one far off) keep the frame upright.
    angles = [0.8, -0.8, 0.3, -0.3, 0.0]
    shapes = [apply_similarity(truth, (10.0, a, 0.0, 0.0)) for a in angles]
    _, mean, _ = generalized_procrustes(shapes)
    assert rms(mean, truth) < 1e-9


# --- PCA -----------------------------------------------------------------------


def synthetic_set(rng, n=10, n_samples=400, sds=(0.2, 0.1, 0.05)):
    """Samples from a known mean and known orthonormal modes (orthogonal also
    to the similarity directions of the mean, so alignment leaves them be)."""
    mean = face_like(rng, n)
    flat = mean.reshape(-1)
    # Similarity directions at the mean: translation x, y, scale, rotation.
    sim = np.stack(
        [np.tile([1.0, 0.0], n), np.tile([0.0, 1.0], n), flat, np.stack([-mean[:, 1], mean[:, 0]], axis=1).reshape(-1)]
    )
    basis = np.concatenate([sim, rng.normal(size=(len(sds), 2 * n))])
    q, _ = np.linalg.qr(basis.T)
    modes = q[:, 4 : 4 + len(sds)].T
    coef = rng.normal(size=(n_samples, len(sds)))
    coef = (coef - coef.mean(0)) / coef.std(0, ddof=1) * np.array(sds)
    shapes = (flat + coef @ modes).reshape(n_samples, n, 2)
    # Then put every sample at some pixel pose, as a tracker would see it.
    posed = [
        apply_similarity(s, (rng.uniform(50, 100), rng.uniform(-0.3, 0.3), *rng.uniform(100, 200, size=2)))
        for s in shapes
    ]
    return mean, modes.reshape(len(sds), n, 2), np.array(sds) ** 2, posed


def test_pca_recovers_known_modes_and_variances():
    rng = np.random.default_rng(7)
    mean, modes, lam, posed = synthetic_set(rng)
    model = build_model(posed, modes=3)
    assert (
        rms(model.mean, mean) < 0.02
        or rms(apply_similarity(model.mean, similarity_align(model.mean, mean)), mean) < 0.02
    )
    # Compare in the frame of the true mean.
    t = similarity_align(model.mean, mean)
    rot = np.array([[np.cos(t.theta), np.sin(t.theta)], [-np.sin(t.theta), np.cos(t.theta)]])
    got = np.stack([m @ rot for m in model.eigen_expressions])
    for i in range(3):
        cos = abs(np.dot(got[i].reshape(-1), modes[i].reshape(-1)))
        assert cos > 0.99, (i, cos)
    # Second-order alignment effects shift variances by a few percent at most.
    assert np.allclose(model.eigenvalues, lam, rtol=0.05)
    # Orthonormal, decreasing, and consistent with eigenvalues_all.
    flat = model.eigen_expressions.reshape(3, -1)
    assert np.allclose(flat @ flat.T, np.eye(3), atol=1e-10)
    assert np.all(np.diff(model.eigenvalues_all) <= 0)
    assert np.allclose(model.eigenvalues_all[:3], model.eigenvalues)
    assert model.variance_explained > 0.97


def test_pca_on_aligned_shapes_exact():
    rng = np.random.default_rng(8)
    base = rng.normal(size=(5, 2))
    mode = np.zeros((5, 2))
    mode[2, 0] = 1.0
    shapes = np.stack([base + c * mode for c in (-2.0, -1.0, 0.0, 1.0, 2.0)])
    mu, vecs, lam = pca(shapes)
    assert np.allclose(mu, base)
    assert np.isclose(lam[0], 2.5) and np.allclose(lam[1:], 0, atol=1e-20)
    assert np.allclose(vecs[0], mode)  # sign: largest component positive


def test_choose_modes_by_variance_and_count():
    lam = [4.0, 3.0, 2.0, 1.0]
    assert choose_modes(lam, variance=0.7) == 2
    assert choose_modes(lam, variance=0.71) == 3
    assert choose_modes(lam, variance=1.0) == 4
    assert choose_modes(lam, modes=1) == 1
    assert choose_modes(lam, modes=4) == 4
    with pytest.raises(ModelerError, match="modes"):
        choose_modes(lam, modes=5)
    with pytest.raises(ModelerError, match="variance"):
        choose_modes(lam, variance=1.5)


def test_project_clamp_reconstruct_roundtrip():
    rng = np.random.default_rng(9)
    _, _, _, posed = synthetic_set(rng, n_samples=60)
    model = build_model(posed, modes=3)
    e = np.array([0.1, -0.05, 0.02])
    shape = reconstruct(e, model)
    assert np.allclose(project(shape, model), e)
    assert reconstruction_error(shape, model) < 1e-12
    assert np.isclose(mahalanobis(e, model.eigenvalues), np.sqrt(np.sum(e**2 / model.eigenvalues)))
    big = 10 * model.sigma * np.array([1, -1, 0.01])
    assert np.allclose(clamp(big, model.eigenvalues), [3 * model.sigma[0], -3 * model.sigma[1], big[2]])
    # fit: a posed valid shape comes back (nearly) unchanged, in its own
    # pixels.  Not exactly: aligning mean + d to the mean moves it by O(|d|^2).
    posed_shape = apply_similarity(shape, (80.0, 0.2, 300.0, 200.0))
    e2, adjusted = fit(posed_shape, model)
    assert np.allclose(e2, e, atol=1e-4)
    assert np.abs(adjusted - posed_shape).max() < 0.01  # pixels
    # A wild point is pulled back towards a valid expression.
    broken = posed_shape.copy()
    broken[0] += [40.0, -40.0]
    _, fixed = fit(broken, model)
    assert np.linalg.norm(fixed[0] - posed_shape[0]) < np.linalg.norm(broken[0] - posed_shape[0]) / 2


# --- character -----------------------------------------------------------------


def pose_free(x0, v):
    """v (l, 2) minus its projection on x0's similarity directions."""
    c = x0 - x0.mean(axis=0)
    l = len(x0)
    sim = np.stack(
        [
            np.tile([1.0, 0.0], l),
            np.tile([0.0, 1.0], l),
            c.reshape(-1),
            np.stack([-c[:, 1], c[:, 0]], axis=1).reshape(-1),
        ]
    )
    q, _ = np.linalg.qr(sim.T)
    flat = v.reshape(-1)
    return (flat - q @ (q.T @ flat)).reshape(v.shape)


def consistent_sketches(rng, l=9, m=3, d=2):
    """Sketches obeying eq. 9; in 2D the modes carry no pose change (the
    alignment of section 3.3 would take that out)."""
    x0 = rng.normal(size=(l, d)) * 50 + 200
    u = rng.normal(size=(m, l, d))
    if d == 2:
        u = np.stack([pose_free(x0, ui) for ui in u])
    u /= np.linalg.norm(u.reshape(m, -1), axis=1)[:, None, None]
    sigma = rng.uniform(1.0, 5.0, size=m)
    xp = x0 + 3 * sigma[:, None, None] * u
    xm = x0 - 3 * sigma[:, None, None] * u
    return x0, u, sigma, xp, xm


def test_eq11_12_recover_modes_and_sigma():
    rng = np.random.default_rng(10)
    x0, u, sigma, xp, xm = consistent_sketches(rng)
    for align in (False, True):  # pose-free modes: alignment changes nothing
        im = build_character(x0, xp, xm, align=align)
        assert np.allclose(im.mean, x0)
        assert np.allclose(im.modes, u) and np.allclose(im.sigma, sigma)
        assert np.allclose(im.inconsistency, 0)


def test_character_shape_at_3sigma_reproduces_sketches():
    rng = np.random.default_rng(11)
    x0, u, sigma, xp, xm = consistent_sketches(rng)
    im = build_character(x0, xp, xm, align=False)
    face_lam = np.array([0.3, 0.2, 0.1])
    for i in range(3):
        e = np.zeros(3)
        e[i] = 3 * np.sqrt(face_lam[i])
        assert np.allclose(character_shape(e, face_lam, im.mean, im.modes, im.sigma), xp[i])
        assert np.allclose(character_shape(-e, face_lam, im.mean, im.modes, im.sigma), xm[i])
    assert np.allclose(character_shape(np.zeros(3), face_lam, im.mean, im.modes, im.sigma), x0)


def test_2d_sketches_are_aligned_to_mean_first():
    rng = np.random.default_rng(12)
    x0, u, sigma, xp, xm = consistent_sketches(rng)
    # A sketch drawn moved, turned and scaled on the page is the same
    # expression: the model does not change.
    moved = xp.copy()
    moved[0] = apply_similarity(xp[0], (1.3, 0.2, 30.0, -12.0))
    im = build_character(x0, moved, xm)
    assert np.allclose(im.sigma, sigma) and np.allclose(im.modes, u)
    face_lam = np.ones(3)
    assert np.allclose(character_shape([3.0, 0, 0], face_lam, im.mean, im.modes, im.sigma), xp[0])
    unaligned = build_character(x0, moved, xm, align=False)
    assert not np.allclose(unaligned.sigma, sigma, rtol=1e-3)


def test_3d_sketches_and_asymmetric_model():
    rng = np.random.default_rng(13)
    x0, u, sigma, xp, xm = consistent_sketches(rng, d=3)
    xm = xm.copy()
    xm[1] = x0 - 0.5 * (xp[1] - x0)  # mode 2: the minus sketch moves half as far
    sym = build_character(x0, xp, xm)
    assert sym.inconsistency[1] > 0.2 and sym.inconsistency[0] < 1e-12
    asym = build_character(x0, xp, xm, asymmetric=True)
    lam = np.ones(3)
    for i in range(3):
        e = np.zeros(3)
        e[i] = 3.0
        args = (lam, asym.mean, asym.modes, asym.sigma, asym.modes_negative, asym.sigma_negative)
        assert np.allclose(character_shape(e, *args), xp[i])
        assert np.allclose(character_shape(-e, *args), xm[i])


# --- bad input -------------------------------------------------------------------


def test_too_few_samples_for_modes():
    rng = np.random.default_rng(14)
    shapes = [face_like(rng) for _ in range(4)]
    with pytest.raises(ModelerError, match="too few samples"):
        build_model(shapes, modes=5)
    with pytest.raises(ModelerError, match="at least 2"):
        build_model(shapes[:1])


def test_identical_samples():
    rng = np.random.default_rng(15)
    s = face_like(rng)
    # Identical up to pose is still identical.
    shapes = [apply_similarity(s, (k + 1.0, 0.1 * k, k, -k)) for k in range(5)]
    with pytest.raises(ModelerError, match="identical"):
        build_model(shapes)


def test_nan_points():
    rng = np.random.default_rng(16)
    shapes = [face_like(rng) for _ in range(5)]
    shapes[3][7, 1] = np.nan
    with pytest.raises(ModelerError, match=r"\[3\]\[7\].*not finite"):
        build_model(shapes)
    with pytest.raises(ModelerError, match="not finite"):
        similarity_align(shapes[3], shapes[0])


def test_mixed_point_counts():
    rng = np.random.default_rng(17)
    shapes = [face_like(rng, 12), face_like(rng, 12), face_like(rng, 11)]
    with pytest.raises(ModelerError, match="mixed point counts"):
        build_model(shapes)
    with pytest.raises(ModelerError, match="points"):
        similarity_align(shapes[0], shapes[2])


def test_sketch_sets_of_wrong_size():
    rng = np.random.default_rng(18)
    x0, u, sigma, xp, xm = consistent_sketches(rng)
    with pytest.raises(ModelerError, match="'-' sketches"):
        build_character(x0, xp, xm[:2])
    with pytest.raises(ModelerError, match="landmarks"):
        build_character(x0, xp[:, :-1], xm[:, :-1])
    with pytest.raises(ModelerError, match="sketch"):
        build_character(x0, [], [])


def test_degenerate_alignment_source():
    with pytest.raises(ModelerError, match="coincide"):
        similarity_align(np.ones((4, 2)), np.random.default_rng(0).normal(size=(4, 2)))
