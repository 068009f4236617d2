"""Tests of the ``modeler`` command line (build, report, character)."""

import io
from pathlib import Path

import mimic_formats as mf
import numpy as np
import pytest

from modeler import apply_similarity
from modeler.cli import main

DATA = Path("/work/shared/data/video")


def run(*argv):
    out, err = io.StringIO(), io.StringIO()
    rc = main([str(a) for a in argv], out=out, err=err)
    return rc, out.getvalue(), err.getvalue()


def synthetic_faces(count=40, seed=0, scheme="paper38"):
    """Faces in pixels: the paper38 mean of the franck-like layout, two
    known modes of variation, and a random pose each."""
    rng = np.random.default_rng(seed)
    sch = mf.builtin_scheme(scheme)
    base = rng.normal(size=(sch.n, 2))
    modes = rng.normal(size=(2, sch.n, 2)) * 0.1
    out = []
    for _ in range(count):
        shape = base + (rng.normal(size=2) @ modes.reshape(2, -1)).reshape(sch.n, 2)
        out.append(
            apply_similarity(shape, (rng.uniform(40, 60), rng.uniform(-0.2, 0.2), *rng.uniform(150, 250, size=2)))
        )
    return sch, np.stack(out)


def write_sample_set(path, statuses=None, **kw):
    sch, pts = synthetic_faces(**kw)
    statuses = statuses or ["accepted"] * len(pts)
    samples = [
        mf.Sample(f"v#{i}", {"video": "v.webm", "frame": i}, "p", st, p) for i, (st, p) in enumerate(zip(statuses, pts))
    ]
    mf.write_samples(path, mf.SampleSet(sch, samples))
    return pts


def test_build_from_sample_set(tmp_path):
    statuses = ["accepted"] * 30 + ["corrected"] * 5 + ["rejected"] * 5
    write_sample_set(tmp_path / "s.json", statuses)
    rc, out, err = run("build", tmp_path / "s.json", "--modes", "2", "-o", tmp_path / "m.npz")
    assert rc == 0, err
    assert "35 samples" in out and "m = 2" in out
    model = mf.read_expression_model(tmp_path / "m.npz")
    assert model.m == 2 and model.sample_count == 35
    assert model.scheme.name == "paper38"
    # The two synthetic modes hold nearly all the variance (not all: they
    # were not made free of pose, and alignment is not linear).
    assert model.variance_explained > 0.95
    assert model.sample_ids[0] == "v#0"
    rc, out, _ = run("build", tmp_path / "s.json", "--accepted-only", "-o", tmp_path / "m2.npz")
    assert rc == 0 and "30 samples" in out


def test_build_from_track_ref68_and_pts(tmp_path):
    sch, pts = synthetic_faces(30, seed=1)
    n = len(pts)
    success = np.ones(n, dtype=bool)
    success[[3, 7]] = False
    tpts = pts.copy()
    tpts[~success] = np.nan
    mf.write_track(
        tmp_path / "t.csv",
        mf.Track("paper38", sch.n, 0, np.arange(n), np.arange(n) * 0.04, np.full(n, 0.9), success, tpts),
    )
    rc, out, err = run("build", tmp_path / "t.csv", "-o", tmp_path / "t.npz")
    assert rc == 0, err
    assert f"{n - 2} samples" in out
    assert mf.read_expression_model(tmp_path / "t.npz").sample_count == n - 2

    _, p68 = synthetic_faces(25, seed=2, scheme="ibug68")
    found = np.ones(25, dtype=bool)
    found[0] = False
    p68[0] = np.nan
    mf.write_ref68(tmp_path / "x.ref68.csv", mf.Ref68(np.arange(25), found, p68))
    folder = tmp_path / "pts"
    folder.mkdir()
    for i in range(6):  # iBUG-68 .pts files convert to the scheme too
        mf.write_pts(folder / f"{i:03d}.pts", mf.Points(mf.builtin_scheme("ibug68"), p68[i + 1]))
    rc, out, err = run("build", tmp_path / "x.ref68.csv", folder, "-o", tmp_path / "r.npz")
    assert rc == 0, err
    assert "30 samples" in out and "x.ref68.csv: 24" in out and "pts: 6" in out
    assert mf.read_expression_model(tmp_path / "r.npz").scheme.name == "paper38"


@pytest.mark.parametrize(
    "case, message",
    [
        ("missing", "no such file"),
        ("few", "too few samples"),
        ("identical", "identical"),
        ("badkind", "not a sample set"),
        ("broken", "s.json"),
        ("rejected", "no usable shapes"),
        ("variance", "--variance"),
        ("scheme", "scheme"),
    ],
)
def test_build_user_errors_exit_2(tmp_path, case, message):
    args = [tmp_path / "s.json"]
    if case == "few":
        write_sample_set(tmp_path / "s.json", count=4)
        args += ["--modes", "5"]
    elif case == "identical":
        sch = mf.builtin_scheme("paper38")
        p = np.random.default_rng(3).normal(size=(38, 2))
        mf.write_samples(
            tmp_path / "s.json",
            mf.SampleSet(
                sch,
                [
                    mf.Sample(f"a#{i}", {"image": "a.png"}, "", "accepted", apply_similarity(p, (1 + i, 0.1 * i, i, 0)))
                    for i in range(5)
                ],
            ),
        )
    elif case == "badkind":
        (tmp_path / "s.txt").write_text("hello")
        args = [tmp_path / "s.txt"]
    elif case == "broken":
        (tmp_path / "s.json").write_text('{"format": "mimic.samples", "version": 1}')
    elif case == "rejected":
        write_sample_set(tmp_path / "s.json", ["rejected"] * 10, count=10)
    elif case == "variance":
        write_sample_set(tmp_path / "s.json")
        args += ["--variance", "1.5"]
    elif case == "scheme":
        write_sample_set(tmp_path / "s.json")
        args += ["--scheme", "ibug68"]
    rc, out, err = run("build", *args, "-o", tmp_path / "m.npz")
    assert rc == 2
    lines = err.strip().splitlines()
    assert lines[-1].startswith("modeler: error:") or "usage" in err
    assert message in err
    assert "Traceback" not in err
    assert not (tmp_path / "m.npz").exists()


def test_argparse_mistake_exits_2():
    # argparse's own errors (missing arguments) also exit 2, with a usage line.
    rc, _, err = run("build")
    assert rc == 2 and "usage" in err


def test_report(tmp_path):
    write_sample_set(tmp_path / "s.json", count=40)
    assert run("build", tmp_path / "s.json", "-o", tmp_path / "m.npz")[0] == 0
    rc, out, err = run(
        "report", tmp_path / "m.npz", "-o", tmp_path / "rep", "--samples", tmp_path / "s.json", "--worst", "3"
    )
    assert rc == 0, err
    for f in ("variance.md", "scree.png", "modes.png", "index.md", "worst_mahalanobis.png", "worst_reconstruction.png"):
        assert (tmp_path / "rep" / f).stat().st_size > 0, f
    index = (tmp_path / "rep" / "index.md").read_text()
    assert "Worst-explained" in index and "v.webm#frame=" in index
    assert "| 1 |" in (tmp_path / "rep" / "variance.md").read_text()
    rc, _, err = run("report", tmp_path / "nothere.npz", "-o", tmp_path / "rep2")
    assert rc == 2 and "nothere.npz" in err


def make_character(path, model_path, m, eigenvalues, count=None, bend=None):
    """A 5-landmark character with consistent, pose-free sketches (mode 1:
    the centre drops, mode 2: it moves sideways, the corners make up for it);
    mode `bend`'s minus sketch goes the wrong way."""
    x0 = np.array([[10.0, 10.0], [30.0, 10.0], [30.0, 30.0], [10.0, 30.0], [20.0, 20.0]])
    sketches = [mf.Sketch("mean", x0)]
    for k in range(1, m + 1):
        step = np.array([0.0, 1.0]) if k % 2 else np.array([1.0, 0.0])
        d = np.array([-step] * 4 + [4 * step]) * (1 + k / 2)
        minus = x0 - d if bend != k else x0 + 0.2 * d
        sketches += [mf.Sketch(f"+{k}", x0 + d), mf.Sketch(f"-{k}", minus)]
    if count is not None:
        sketches = sketches[:count]
    c = mf.Character(
        "toy",
        2,
        (40.0, 40.0),
        mf.ModelRef(str(model_path), m, "paper38", np.asarray(eigenvalues)),
        ["a", "b", "c", "d", "e"],
        [mf.Stroke([0, 1, 2])],
        sketches,
    )
    mf.write_character(path, c)


def test_character(tmp_path):
    write_sample_set(tmp_path / "s.json", count=40)
    assert run("build", tmp_path / "s.json", "--modes", "2", "-o", tmp_path / "m.npz")[0] == 0
    model = mf.read_expression_model(tmp_path / "m.npz")
    make_character(tmp_path / "c.json", "m.npz", 2, model.eigenvalues, bend=2)
    rc, out, err = run("character", tmp_path / "c.json", "--model", tmp_path / "m.npz", "-o", tmp_path / "out.json")
    assert rc == 0, err
    assert "mode 2" in err and "not mirror images" in err and "mode 1:" not in err
    c = mf.read_character(tmp_path / "out.json")
    assert c.imitation is not None and c.imitation.modes.shape == (2, 5, 2)
    assert np.allclose(c.imitate(3 * np.sqrt(model.eigenvalues) * [1, 0]), c.sketch("+1").landmarks)
    rc, out, err = run(
        "character", tmp_path / "c.json", "--model", tmp_path / "m.npz", "-o", tmp_path / "asym.json", "--asymmetric"
    )
    assert rc == 0, err
    c = mf.read_character(tmp_path / "asym.json")
    assert np.allclose(c.imitate(-3 * np.sqrt(model.eigenvalues) * [0, 1]), c.sketch("-2").landmarks)
    # Sketches drawn for another m: one clear error.
    assert run("build", tmp_path / "s.json", "--modes", "3", "-o", tmp_path / "m3.npz")[0] == 0
    rc, _, err = run("character", tmp_path / "c.json", "--model", tmp_path / "m3.npz", "-o", tmp_path / "bad.json")
    assert rc == 2 and "m = 2" in err and "m = 3" in err


@pytest.mark.skipif(not (DATA / "franck.ref68.csv").exists(), reason="shared data (franck.ref68.csv) not present")
def test_build_from_franck(tmp_path):
    rc, out, err = run("build", DATA / "franck.ref68.csv", "-q", "-o", tmp_path / "f.npz")
    assert rc == 0, err
    model = mf.read_expression_model(tmp_path / "f.npz")
    assert model.m >= 3 and model.variance_explained >= 0.97
    assert model.sample_count > 4000


def test_build_counts_progress_on_a_terminal_only(tmp_path):
    write_sample_set(tmp_path / "s.json")

    class Terminal(io.StringIO):
        def isatty(self):
            return True

    args = ["build", str(tmp_path / "s.json"), "--modes", "2"]
    term, pipe = Terminal(), io.StringIO()
    assert main(args + ["-o", str(tmp_path / "a.npz")], out=io.StringIO(), err=term) == 0
    assert main(args + ["-o", str(tmp_path / "b.npz")], out=io.StringIO(), err=pipe) == 0
    assert "aligning and analysing 40 samples" in term.getvalue()
    assert "aligning" not in pipe.getvalue()
    # --quiet: nothing on a terminal either.
    quiet = Terminal()
    assert main(args + ["-q", "-o", str(tmp_path / "c.npz")], out=io.StringIO(), err=quiet) == 0
    assert "aligning" not in quiet.getvalue()
