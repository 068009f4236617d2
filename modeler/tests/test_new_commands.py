"""Tests of prefill, character3d, render and classify (and their errors)."""

import io
import json

import mimic_formats as mf
import numpy as np
import pytest

from modeler import apply_similarity, cross_validate, remove_pose, tps_eval, tps_fit
from modeler.character import align_sketch
from modeler.cli import main


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    rc = main([str(a) for a in argv], out=out, err=err)
    return rc, out.getvalue(), err.getvalue()


SCHEME = mf.builtin_scheme("paper38")


def write_model(path, m=3, count=60, seed=0):
    """Build a model from synthetic posed faces with m strong modes."""
    rng = np.random.default_rng(seed)
    base = rng.normal(size=(SCHEME.n, 2))
    modes = rng.normal(size=(m, SCHEME.n, 2)) * 0.03 * np.arange(m, 0, -1)[:, None, None]
    samples = []
    for i in range(count):
        shape = base + np.tensordot(rng.normal(size=m), modes, axes=1)
        shape = apply_similarity(shape, (rng.uniform(40, 60), rng.uniform(-0.2, 0.2), *rng.uniform(150, 250, size=2)))
        samples.append(mf.Sample(f"v#{i}", {"video": "v.webm", "frame": i}, "p", "accepted", shape))
    mf.write_samples(path.with_suffix(".json"), mf.SampleSet(SCHEME, samples))
    rc, _, err = run("build", path.with_suffix(".json"), "--modes", m, "-o", path)
    assert rc == 0, err
    return mf.read_expression_model(path)


def face_character(path, model, scale=100.0, names=None, extra=0, copies=False):
    """A character whose landmarks are the face mean (scaled, moved)."""
    x0 = apply_similarity(model.mean, (scale, 0.0, 200.0, 200.0))
    names = list(names or SCHEME.point_names)
    if extra:
        rng = np.random.default_rng(5)
        x0 = np.vstack([x0, 200 + rng.uniform(-80, 80, size=(extra, 2))])
        names += [f"extra{i}" for i in range(extra)]
    strokes = [
        mf.Stroke(list(line.points), line.closed, 2.0, "#203040", "#e0c0a0" if line.closed else None)
        for line in SCHEME.lines
    ]
    m = model.m if copies else 0
    ev = model.eigenvalues if copies else np.zeros(0)
    slots = mf.slot_names(m)
    c = mf.Character(
        "face",
        2,
        (400.0, 400.0),
        mf.ModelRef("m.npz", m, "paper38", ev),
        names,
        strokes,
        [mf.Sketch(s, x0) for s in slots],
    )
    mf.write_character(path, c)
    return x0


@pytest.fixture(scope="module")
def model_dir(tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    model = write_model(d / "m.npz")
    return d, model


# ------------------------------------------------------------------ TPS


def test_tps_interpolates_and_is_affine_exact():
    rng = np.random.default_rng(0)
    src = rng.normal(size=(12, 2))
    dst = src + 0.1 * rng.normal(size=(12, 2))
    f = tps_fit(src, dst)
    assert np.allclose(tps_eval(f, src), dst, atol=1e-9)
    a = np.array([[1.2, 0.3], [-0.1, 0.9]])
    g = tps_fit(src, src @ a.T + [3, 4])
    q = rng.normal(size=(5, 2)) * 3
    assert np.allclose(tps_eval(g, q), q @ a.T + [3, 4], atol=1e-8)


# ---------------------------------------------------------------- prefill


def test_prefill_identity_correspondence_reproduces_face_modes(tmp_path, model_dir):
    d, model = model_dir
    x0 = face_character(tmp_path / "mean.json", model, scale=100.0)
    rc, out, err = run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "c.json")
    assert rc == 0, err
    assert "correspondence by name: 38 landmarks" in out
    c = mf.read_character(tmp_path / "c.json")
    assert len(c.sketches) == 2 * model.m + 1
    for k in range(model.m):
        move = 100.0 * 3 * model.sigma[k] * model.eigen_expressions[k]
        for sgn in (1, -1):
            got = c.sketch(f"{'+' if sgn > 0 else '-'}{k + 1}").landmarks
            want = x0 + sgn * move
            # Up to the similarity fit: the same shape once aligned to x0 ...
            err_al = np.abs(align_sketch(got, x0) - align_sketch(want, x0)).max()
            assert err_al < 0.02 * np.abs(move).max(), (k, sgn, err_al)
            # ... and exactly the pose-free part of the face's displacement.
            assert np.allclose(got, x0 + sgn * remove_pose(x0, move), atol=1e-6)


def test_prefill_output_is_valid_and_imitation_hits_sketches(tmp_path, model_dir):
    d, model = model_dir
    # Start as the annotator does: every slot a copy of the mean; extra
    # landmarks that no face point names are carried by the warp.
    face_character(tmp_path / "mean.json", model, extra=5, copies=True)
    rc, out, err = run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "c.json")
    assert rc == 0, err
    c = mf.read_character(tmp_path / "c.json")  # valid per mimic_formats
    assert c.imitation is not None and c.model.m == model.m
    assert np.allclose(c.model.eigenvalues, model.eigenvalues)
    for k in range(model.m):
        e = np.zeros(model.m)
        e[k] = 3 * model.sigma[k]
        assert np.allclose(c.imitate(e), c.sketch(f"+{k + 1}").landmarks, atol=1e-9)
        assert np.allclose(c.imitate(-e), c.sketch(f"-{k + 1}").landmarks, atol=1e-9)
        # The extra landmarks move too (smoothly), but not wildly.
        disp = c.sketch(f"+{k + 1}").landmarks - c.sketch("mean").landmarks
        assert 0 < np.abs(disp[-5:]).max() < 3 * np.abs(disp[:38]).max()


def test_prefill_correspondence_file_and_bbox_fallback(tmp_path, model_dir):
    d, model = model_dir
    names = [f"p{i}" for i in range(SCHEME.n)]
    x0 = face_character(tmp_path / "mean.json", model, names=names)
    rc, out, err = run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "bbox.json")
    assert rc == 0, err
    assert "bounding box" in out
    pairs = [[f"p{i}", SCHEME.point_names[i]] for i in range(0, SCHEME.n, 2)]
    (tmp_path / "corr.json").write_text(json.dumps({"pairs": pairs}))
    rc, out, err = run(
        "prefill",
        tmp_path / "mean.json",
        "--model",
        d / "m.npz",
        "--correspondence",
        tmp_path / "corr.json",
        "-o",
        tmp_path / "c.json",
    )
    assert rc == 0, err
    assert f"{len(pairs)} pairs" in out
    c = mf.read_character(tmp_path / "c.json")
    # The paired landmarks follow the face exactly, up to in-plane pose (the
    # pose part is removed over all landmarks, the unpaired ones included).
    idx = np.arange(0, SCHEME.n, 2)
    move = 100.0 * 3 * model.sigma[0] * model.eigen_expressions[0]
    got = c.sketch("+1").landmarks[idx] - x0[idx]
    assert np.abs(remove_pose(x0[idx], got - move[idx])).max() < 1e-6 * np.abs(move).max()
    assert np.abs(got).max() > 0.3 * np.abs(move).max()


# --------------------------------------------------------------------- 3D


def box_mesh():
    import trimesh

    return trimesh.creation.box(extents=(2.0, 3.0, 1.0))


def test_character3d_from_targets(tmp_path, model_dir):
    import trimesh

    d, model = model_dir
    box = box_mesh()
    v = np.asarray(box.vertices)
    box.export(tmp_path / "mean.ply")
    (tmp_path / "t").mkdir()
    rng = np.random.default_rng(3)
    amp = [0.9, 0.5, 0.2]
    dirs = []
    for k in range(model.m):
        u = rng.normal(size=v.shape)
        u /= np.linalg.norm(u)
        dirs.append(u)
        for sgn, name in ((1, "plus"), (-1, "minus")):
            trimesh.Trimesh(v + sgn * amp[k] * u, box.faces, process=False).export(
                tmp_path / "t" / f"{name}{k + 1}.{'obj' if k % 2 else 'ply'}"
            )
    rc, out, err = run(
        "character3d",
        tmp_path / "mean.ply",
        "--targets",
        tmp_path / "t",
        "--model",
        d / "m.npz",
        "-o",
        tmp_path / "c.json",
        "--canvas",
        "120x90",
    )
    assert rc == 0, err
    c = mf.read_character(tmp_path / "c.json")
    assert c.dims == 3 and c.canvas == (120.0, 90.0)
    assert np.array_equal(c.mesh, box.faces)
    # |x+ - x-| / 6 = 2 a / 6
    assert np.allclose(c.imitation.sigma, np.array(amp) / 3)
    for k in range(model.m):
        assert np.allclose(c.imitation.modes[k], dirs[k], atol=1e-6)
    e = np.zeros(model.m)
    e[1] = 3 * model.sigma[1]
    assert np.allclose(c.imitate(e), c.sketch("+2").landmarks, atol=1e-6)


def test_character3d_prefilled_keeps_z(tmp_path, model_dir):
    import trimesh

    d, model = model_dir
    s = trimesh.creation.icosphere(2)
    s.export(tmp_path / "head.obj")
    rc, out, err = run("character3d", tmp_path / "head.obj", "--model", d / "m.npz", "-o", tmp_path / "c.json")
    assert rc == 0, err
    assert "bounding box" in out
    c = mf.read_character(tmp_path / "c.json")
    z = c.sketch("mean").landmarks[:, 2]
    for k in range(1, model.m + 1):
        assert np.allclose(c.sketch(f"+{k}").landmarks[:, 2], z)
    assert np.all(c.imitation.sigma > 0)


def test_character3d_large_mesh(tmp_path, model_dir):
    import trimesh

    d, model = model_dir
    big = trimesh.creation.icosphere(5)  # 10242 vertices
    big.export(tmp_path / "big.ply")
    rc, out, err = run("character3d", tmp_path / "big.ply", "--model", d / "m.npz", "-o", tmp_path / "c.json")
    assert rc == 0, err
    assert "decimated" in err
    assert len(mf.read_character(tmp_path / "c.json").landmarks) <= 5000
    (tmp_path / "t").mkdir()
    rc, _, err = run(
        "character3d",
        tmp_path / "big.ply",
        "--targets",
        tmp_path / "t",
        "--model",
        d / "m.npz",
        "-o",
        tmp_path / "c2.json",
    )
    assert rc == 2 and "10242 vertices" in err


# ----------------------------------------------------------------- render


def write_track(path, model, rows=6, lost=(3,), pose=True):
    rng = np.random.default_rng(1)
    e = rng.normal(size=(rows, model.m)) * model.sigma * 1.5
    success = np.ones(rows, dtype=bool)
    success[list(lost)] = False
    e[~success] = np.nan
    pts = np.where(success[:, None, None], 100.0, np.nan) * np.ones((rows, SCHEME.n, 2))
    p = None
    if pose:
        p = np.column_stack(
            [np.full(rows, 150.0), np.full(rows, 150.0), np.linspace(50, 60, rows), np.linspace(0, 0.3, rows)]
        )
        p[~success] = np.nan
    mf.write_track(
        path,
        mf.Track(
            "paper38",
            SCHEME.n,
            model.m,
            np.arange(rows),
            np.arange(rows) / 10.0,
            np.full(rows, 0.9),
            success,
            pts,
            e,
            p,
        ),
    )


def not_blank(img):
    return int(np.sum(np.any(img != img[0, 0], axis=-1)))


def test_render_2d_sheet_frames_and_mp4(tmp_path, model_dir):
    import cv2

    d, model = model_dir
    face_character(tmp_path / "mean.json", model)
    assert run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "c.json")[0] == 0
    rc, out, err = run("render", tmp_path / "c.json", "-o", tmp_path / "sheet.png")
    assert rc == 0, err
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    # m rows of (label strip + 320-pixel panel), 4-pixel rules between them.
    assert sheet.shape == (model.m * 342 + (model.m - 1) * 4, 3 * 320 + 8, 3)
    assert not_blank(sheet) > 1000
    write_track(tmp_path / "t.csv", model)
    rc, out, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "frames")
    assert rc == 0, err
    files = sorted((tmp_path / "frames").glob("*.png"))
    assert len(files) == 6
    imgs = [cv2.imread(str(f)) for f in files]
    assert all(im.shape == (400, 400, 3) and not_blank(im) > 500 for im in imgs)
    assert not np.array_equal(imgs[0], imgs[1])  # e moves the character
    assert not np.array_equal(imgs[2], imgs[3])  # the lost row is greyed
    rc, out, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "v.mp4")
    assert rc == 0, err
    cap = cv2.VideoCapture(str(tmp_path / "v.mp4"))
    assert int(cap.get(cv2.CAP_PROP_FRAME_COUNT)) == 6
    cap.release()


def test_render_counts_frames_on_a_terminal_only(tmp_path, model_dir):
    d, model = model_dir
    face_character(tmp_path / "mean.json", model)
    assert run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "c.json")[0] == 0
    write_track(tmp_path / "t.csv", model, rows=30)

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    args = ["render", str(tmp_path / "c.json"), "--track", str(tmp_path / "t.csv")]
    term, pipe = Terminal(), io.StringIO()
    assert main(args + ["-o", str(tmp_path / "a")], out=io.StringIO(), err=term) == 0
    assert main(args + ["-o", str(tmp_path / "b")], out=io.StringIO(), err=pipe) == 0
    assert "rendering" in term.getvalue() and "30/30" in term.getvalue()
    assert "rendering" not in pipe.getvalue()


def test_render_3d(tmp_path, model_dir):
    import cv2

    d, model = model_dir
    box_mesh().export(tmp_path / "mean.obj")
    assert (
        run(
            "character3d",
            tmp_path / "mean.obj",
            "--model",
            d / "m.npz",
            "--canvas",
            "160x120",
            "-o",
            tmp_path / "c.json",
        )[0]
        == 0
    )
    rc, out, err = run("render", tmp_path / "c.json", "-o", tmp_path / "sheet.png")
    assert rc == 0, err
    sheet = cv2.imread(str(tmp_path / "sheet.png"))
    assert sheet.shape[1] == 3 * 320 + 8 and not_blank(sheet) > 1000
    write_track(tmp_path / "t.csv", model, rows=3, lost=(1,))
    rc, out, err = run("render", tmp_path / "c.json", "--track", tmp_path / "t.csv", "-o", tmp_path / "frames")
    assert rc == 0, err
    imgs = [cv2.imread(str(f)) for f in sorted((tmp_path / "frames").glob("*.png"))]
    assert len(imgs) == 3
    assert all(im.shape == (120, 160, 3) and not_blank(im) > 200 for im in imgs)


# --------------------------------------------------------------- classify


def labelled_track(path, labels_path, m=3, per_class=40, separable=True, seed=0):
    rng = np.random.default_rng(seed)
    classes = ["neutral", "smile", "surprise"]
    centres = {"neutral": [0, 0, 0], "smile": [3, 0, 0], "surprise": [0, 3, 1]}
    e, labels = [], {}
    for i in range(per_class * len(classes)):
        c = classes[i % 3]
        e.append(np.array(centres[c][:m]) + rng.normal(size=m) * 0.5)
        labels[str(i)] = c if separable else classes[rng.integers(3)]
    e = np.array(e)
    if not separable:
        e = rng.normal(size=e.shape)
    n = len(e)
    mf.write_track(
        path,
        mf.Track(
            "paper38",
            SCHEME.n,
            m,
            np.arange(n),
            np.arange(n) / 25.0,
            np.full(n, 0.9),
            np.ones(n, dtype=bool),
            np.zeros((n, SCHEME.n, 2)),
            e,
        ),
    )
    labels_path.write_text(json.dumps(labels))


def test_classify_separable_and_random(tmp_path):
    labelled_track(tmp_path / "t.csv", tmp_path / "l.json")
    rc, out, err = run("classify", tmp_path / "t.csv", "--labels", tmp_path / "l.json", "-o", tmp_path / "clf.json")
    assert rc == 0, err
    doc = json.loads((tmp_path / "clf.json").read_text())
    assert doc["format"] == "mimic.classifier" and doc["classes"] == ["neutral", "smile", "surprise"]
    assert doc["cv"]["accuracy"] > 0.9 and abs(doc["cv"]["chance"] - 1 / 3) < 1e-9
    assert "chance" in out
    labelled_track(tmp_path / "r.csv", tmp_path / "r.json", separable=False, seed=4)
    rc, out, err = run("classify", tmp_path / "r.csv", "--labels", tmp_path / "r.json", "-o", tmp_path / "r_clf.json")
    assert rc == 0, err
    cv = json.loads((tmp_path / "r_clf.json").read_text())["cv"]
    assert cv["accuracy"] < cv["chance"] + 0.15


def test_classify_sample_set_with_model(tmp_path, model_dir):
    d, model = model_dir
    # Samples of the model's own set, labelled by the sign of their e_1.
    sset = mf.read_samples(d / "m.json")
    from modeler import align_to_model, project

    labels = {}
    for s in sset.samples:
        e = project(align_to_model(s.points, model)[0], model)
        if abs(e[0]) > 0.5 * model.sigma[0]:
            labels[s.id] = "up" if e[0] > 0 else "down"
    (tmp_path / "l.json").write_text(json.dumps(labels))
    rc, out, err = run("classify", d / "m.json", "--labels", tmp_path / "l.json", "--model", d / "m.npz", "--folds", 3)
    assert rc == 0, err
    acc = float(out.split("accuracy ")[1].split("%")[0])
    assert acc > 85


def test_cross_validate_needs_two_per_class():
    with pytest.raises(ValueError, match="fewer than 2"):
        cross_validate([[0.0], [1.0], [2.0]], ["a", "a", "b"], [1.0])


# ------------------------------------------------------------- bad inputs


def bad_cases(tmp, d):
    (tmp / "bad.json").write_text("{not json")
    (tmp / "corr.json").write_text(json.dumps({"pairs": [["nope", "chin"]] * 3}))
    (tmp / "t").mkdir(exist_ok=True)
    (tmp / "one.json").write_text(json.dumps({"0": "a", "1": "a"}))
    m = str(d / "m.npz")
    return [
        (["prefill", tmp / "nothere.json", "--model", m, "-o", tmp / "o.json"], "nothere.json"),
        (["prefill", tmp / "bad.json", "--model", m, "-o", tmp / "o.json"], "bad.json"),
        (
            ["prefill", tmp / "mean.json", "--model", m, "--correspondence", tmp / "corr.json", "-o", tmp / "o.json"],
            "no landmark 'nope'",
        ),
        (
            ["prefill", tmp / "mean.json", "--model", m, "--correspondence", tmp / "bad.json", "-o", tmp / "o.json"],
            "not a JSON file",
        ),
        (["prefill", tmp / "mean.json", "--model", m, "-o", tmp / "no" / "o.json"], "does not exist"),
        (
            ["character3d", tmp / "mesh.obj", "--targets", tmp / "t", "--model", m, "-o", tmp / "o.json"],
            "missing plus1",
        ),
        (["character3d", tmp / "mesh.obj", "--model", m, "--canvas", "big", "-o", tmp / "o.json"], "--canvas"),
        (["character3d", tmp / "bad.json", "--model", m, "-o", tmp / "o.json"], "not a mesh file"),
        (["render", tmp / "c.json", "-o", tmp / "sheet.jpg"], ".png"),
        (["render", tmp / "c.json", "--track", tmp / "t2.csv", "-o", tmp / "f"], "m = 2"),
        (["render", tmp / "mean.json", "--track", tmp / "t3.csv", "-o", tmp / "f"], "no imitation"),
        (["classify", tmp / "t3.csv", "--labels", tmp / "one.json"], "at least 2 classes"),
        (["classify", tmp / "t3.csv", "--labels", tmp / "corr.json"], "expected a string"),
        (["classify", d / "m.json", "--labels", tmp / "one.json"], "give --model"),
        (["classify", tmp / "t3.csv", "--labels", tmp / "nothere.json"], "nothere.json"),
    ]


def test_new_commands_bad_input_one_line_exit_2(tmp_path, model_dir):
    d, model = model_dir
    face_character(tmp_path / "mean.json", model, copies=True)
    assert run("prefill", tmp_path / "mean.json", "--model", d / "m.npz", "-o", tmp_path / "c.json")[0] == 0
    box_mesh().export(tmp_path / "mesh.obj")
    m2 = mf.ExpressionModel(
        model.scheme,
        model.mean,
        model.eigen_expressions[:2],
        model.eigenvalues[:2],
        model.eigenvalues_all,
        float(model.eigenvalues[:2].sum() / model.eigenvalues_all.sum()),
        model.weights,
        model.sample_count,
    )
    write_track(tmp_path / "t2.csv", m2)
    write_track(tmp_path / "t3.csv", model)
    for argv, message in bad_cases(tmp_path, d):
        rc, out, err = run(*argv)
        assert rc == 2, (argv, out, err)
        lines = err.strip().splitlines()
        assert len(lines) == 1 and lines[0].startswith("modeler: error: "), (argv, err)
        assert message in err, (argv, err)
        assert "Traceback" not in err
