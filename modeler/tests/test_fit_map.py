"""`modeler fit-map`: the landmark map of the person-independent fit."""

import io

import mimic_formats as mf
import numpy as np
import pytest

from modeler.cli import main
from modeler.landmark_map import (
    MP_TO_IBUG68,
    apply_landmark_map,
    learn_landmark_map,
    table_map,
)


def _mesh_scheme():
    from modeler._cmd_face import _mesh_scheme

    return _mesh_scheme()


BASE = np.random.default_rng(0).normal(size=(468, 2)) * 50
#: The vertex nearest vertex 4 (point 30's in the table): point 30 is moved
#: towards it, something a learnt map must find and the table cannot.
NEAR4 = int(np.argsort(np.linalg.norm(BASE - BASE[4], axis=1))[1])


def _faces(rng, count, offset=None):
    """Meshes of one face shape moved by similarities (with a little noise) and
    their 68 points: the published table, point 30 moved when `offset`."""
    base = BASE
    meshes, points = [], []
    for _ in range(count):
        s, th = rng.uniform(0.5, 2.0), rng.uniform(-0.4, 0.4)
        r = np.array([[np.cos(th), -np.sin(th)], [np.sin(th), np.cos(th)]])
        v = (base + rng.normal(size=base.shape)) @ r.T * s + rng.normal(size=2) * 100 + 300
        p = np.array([v[list(ix)].mean(axis=0) for ix in MP_TO_IBUG68])
        if offset is not None:
            p[30] = 0.7 * v[4] + 0.3 * v[NEAR4]
        meshes.append(v)
        points.append(p)
    return np.array(meshes), np.array(points)


def test_learnt_map_finds_what_the_table_misses():
    rng = np.random.default_rng(1)
    meshes, points = _faces(rng, 60, offset=True)
    ix, w = learn_landmark_map(meshes, points, neighbours=8)
    assert np.allclose(w.sum(axis=1), 1.0)
    tix, tw = table_map()
    m, p = _faces(np.random.default_rng(2), 5, offset=True)
    learnt = np.mean([np.linalg.norm(apply_landmark_map(ix, w, a) - b, axis=1).mean() for a, b in zip(m, p)])
    table = np.mean([np.linalg.norm(apply_landmark_map(tix, tw, a) - b, axis=1).mean() for a, b in zip(m, p)])
    assert learnt < 0.5 * table, (learnt, table)


def test_fit_map_command_writes_a_map_both_languages_read(tmp_path):
    rng = np.random.default_rng(3)
    meshes, points = _faces(rng, 30)
    (tmp_path / "mesh").mkdir()
    (tmp_path / "pts").mkdir()
    for k, (v, p) in enumerate(zip(meshes, points)):
        mf.write_pts(tmp_path / "mesh" / f"f{k}.pts", mf.Points(_mesh_scheme(), v))
        mf.write_pts(tmp_path / "pts" / f"f{k}.pts", mf.Points(mf.builtin_scheme("ibug68"), p))
    out, err = io.StringIO(), io.StringIO()
    rc = main(
        [
            "fit-map",
            "--mesh",
            str(tmp_path / "mesh"),
            "--points",
            str(tmp_path / "pts"),
            "-o",
            str(tmp_path / "fit.npz"),
        ],
        out=out,
        err=err,
    )
    assert rc == 0, err.getvalue()
    lm = mf.read_landmark_map(tmp_path / "fit.npz")
    assert lm.scheme.name == "ibug68" and lm.source_points == 468 and lm.sample_count == 30
    assert np.allclose(lm.apply(meshes[0]), points[0], atol=0.05)
    # --table: the published one, no training data.
    rc = main(["fit-map", "--table", "-o", str(tmp_path / "table.npz")], out=out, err=err)
    assert rc == 0
    assert mf.read_landmark_map(tmp_path / "table.npz").sample_count == 0


@pytest.mark.parametrize("problem", ["missing_points", "too_few", "no_folders"])
def test_fit_map_bad_input_is_one_line_and_exit_2(tmp_path, problem):
    rng = np.random.default_rng(4)
    meshes, points = _faces(rng, 12 if problem != "too_few" else 3)
    (tmp_path / "mesh").mkdir()
    (tmp_path / "pts").mkdir()
    for k, (v, p) in enumerate(zip(meshes, points)):
        mf.write_pts(tmp_path / "mesh" / f"f{k}.pts", mf.Points(_mesh_scheme(), v))
        if not (problem == "missing_points" and k == 5):
            mf.write_pts(tmp_path / "pts" / f"f{k}.pts", mf.Points(mf.builtin_scheme("ibug68"), p))
    args = ["fit-map", "-o", str(tmp_path / "fit.npz")]
    if problem != "no_folders":
        args += ["--mesh", str(tmp_path / "mesh"), "--points", str(tmp_path / "pts")]
    out, err = io.StringIO(), io.StringIO()
    assert main(args, out=out, err=err) == 2
    msg = err.getvalue()
    assert msg.startswith("modeler: error:") and msg.count("\n") == 1, msg
    assert {"missing_points": "f5.pts", "too_few": "at least 10", "no_folders": "--mesh"}[problem] in msg
    assert not (tmp_path / "fit.npz").exists()


def test_canonical_mean_and_the_learnt_map_carries_it(tmp_path):
    from modeler.landmark_map import canonical_mean

    rng = np.random.default_rng(5)
    meshes, points = _faces(rng, 20)
    m = canonical_mean(points)
    assert np.isclose(np.linalg.norm(m[45] - m[36]), 50.0) and np.allclose(m.mean(axis=0), 100.0)
    # Upright: the outer eye corners level, the right one (36) on the left.
    assert abs(m[45, 1] - m[36, 1]) < 1e-9 and m[36, 0] < m[45, 0]
    (tmp_path / "mesh").mkdir()
    (tmp_path / "pts").mkdir()
    for k, (v, p) in enumerate(zip(meshes, points)):
        mf.write_pts(tmp_path / "mesh" / f"f{k}.pts", mf.Points(_mesh_scheme(), v))
        mf.write_pts(tmp_path / "pts" / f"f{k}.pts", mf.Points(mf.builtin_scheme("ibug68"), p))
    args = ["fit-map", "--mesh", str(tmp_path / "mesh"), "--points", str(tmp_path / "pts")]
    assert main([*args, "-o", str(tmp_path / "fit.npz")], out=io.StringIO(), err=io.StringIO()) == 0
    lm = mf.read_landmark_map(tmp_path / "fit.npz")
    assert lm.mean_points.shape == (68, 2) and lm.refine is None


def _features_of(rng, count, shift):
    """Faces whose true points lie `shift(f)` (canonical pixels) from the map's, for
    features f that say how far: what a refinement must learn."""
    scheme = mf.builtin_scheme("ibug68")
    mean = np.random.default_rng(9).normal(size=(68, 2)) * 20 + 100
    feats, targets = [], []
    for _ in range(count):
        f = rng.uniform(0, 1, 68 * 8).astype(np.float32)
        a, b = rng.uniform(0.5, 2), rng.uniform(-0.5, 0.5)
        t = np.array([a, b, rng.uniform(0, 300), rng.uniform(0, 300)])
        pts = mean + rng.normal(size=mean.shape)
        true = pts + shift(f)
        z = true @ [1.0, 1j] * (a + 1j * b) + (t[2] + 1j * t[3])
        feats.append(mf.FitFeatures(scheme, 2, 2, 2, f, pts, t))
        targets.append(np.stack([z.real, z.imag], axis=1))
    return feats, targets, mean


def test_refinement_learns_a_correction_the_features_carry(tmp_path):
    from modeler.landmark_map import learn_refinement

    def shift(f):
        d = np.zeros((68, 2))
        d[:, 0] = 3.0 * (f[::8] - 0.5)  # each point's first feature moves it in x
        d[:, 1] = 1.5  # and every point is 1.5 canonical pixels low
        return d

    rng = np.random.default_rng(6)
    feats, targets, mean = _features_of(rng, 200, shift)
    refine, before, after = learn_refinement(feats, targets, mean, ridge=1e-4, neighbours=4)
    assert refine.weights.shape == (68 * 8, 136) and refine.weights.dtype == np.float32
    assert after < 0.5 * before, (before, after)
    # A point reads only its 4 nearest points' features: a covered part of the
    # face cannot move the points far from it.
    for j in (0, 30, 67):
        near = np.argsort(np.linalg.norm(mean - mean[j], axis=1), kind="stable")[:4]
        rows = np.flatnonzero(np.abs(refine.weights[:, 2 * j : 2 * j + 2]).sum(axis=1))
        assert set(rows // 8) <= set(near.tolist()) and j in set(rows // 8), (j, sorted(set(rows // 8)))
    # On faces it has not seen, the correction holds too.
    f2, t2, _ = _features_of(np.random.default_rng(7), 20, shift)
    for f, t in zip(f2, t2):
        d = (f.features - refine.feature_mean) @ refine.weights + refine.bias
        got = f.points + d.reshape(-1, 2)
        want = f.to_canonical(t)
        assert np.abs(got - want).mean() < 0.5 * np.abs(f.points - want).mean()


def test_fit_map_refine_command_and_its_errors(tmp_path):
    rng = np.random.default_rng(8)
    feats, targets, mean = _features_of(rng, 12, lambda f: np.full((68, 2), 1.0))
    ibug = mf.builtin_scheme("ibug68")
    (tmp_path / "feat").mkdir()
    (tmp_path / "pts").mkdir()
    for k, (f, t) in enumerate(zip(feats, targets)):
        mf.write_fit_features(tmp_path / "feat" / f"f{k}.npz", f)
        mf.write_pts(tmp_path / "pts" / f"f{k}.pts", mf.Points(ibug, t))
    ix, w = table_map()
    base = mf.LandmarkMap(ibug, "mediapipe.face_mesh.468", 468, ix, w, 0, None, mean)
    mf.write_landmark_map(tmp_path / "base.npz", base)
    args = ["fit-map", "--refine", str(tmp_path / "feat"), "--points", str(tmp_path / "pts")]
    out, err = io.StringIO(), io.StringIO()
    assert main([*args, "--base", str(tmp_path / "base.npz"), "-o", str(tmp_path / "fit.npz")], out=out, err=err) == 0
    lm = mf.read_landmark_map(tmp_path / "fit.npz")
    assert lm.refine is not None and np.allclose(lm.refine.bias, 1.0, atol=1e-6)
    assert np.array_equal(lm.indices, ix) and np.allclose(lm.mean_points, mean)
    # No --base, a base without mean_points, a missing points file: one line, exit 2.
    mf.write_landmark_map(tmp_path / "plain.npz", mf.LandmarkMap(ibug, "mediapipe.face_mesh.468", 468, ix, w, 0))
    (tmp_path / "pts" / "f3.pts").rename(tmp_path / "f3.pts")
    for extra, says in [
        ([], "--base"),
        (["--base", str(tmp_path / "plain.npz")], "mean_points"),
        (["--base", str(tmp_path / "base.npz")], "f3.pts"),
    ]:
        err = io.StringIO()
        assert main([*args, *extra, "-o", str(tmp_path / "bad.npz")], out=io.StringIO(), err=err) == 2
        msg = err.getvalue()
        assert msg.startswith("modeler: error:") and msg.count("\n") == 1 and says in msg, msg
        assert not (tmp_path / "bad.npz").exists()
