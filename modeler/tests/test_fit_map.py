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
