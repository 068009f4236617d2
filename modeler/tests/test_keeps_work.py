"""`modeler prefill` never destroys work (edited slots kept, in-place runs
backed up, the character's own ties used); `modeler character` refuses a
character that does not move for a mode; `modeler build` warns when the
samples are too few for its modes."""

import json

import mimic_formats as mf
import numpy as np
import pytest
from test_cli import make_character, write_sample_set
from test_new_commands import SCHEME, face_character, run, write_model


@pytest.fixture(scope="module")
def model(tmp_path_factory):
    d = tmp_path_factory.mktemp("model")
    return d / "m.npz", write_model(d / "m.npz")


def _copies(path, model, names=None):
    """A face-like character whose every slot is a copy of the mean (as a
    new character starts), with +1 then moved by hand."""
    x0 = face_character(path, model, names=names, copies=True)
    c = mf.read_character(path)
    hand = x0.copy()
    hand[30] += [4.0, -3.0]
    c.sketch("+1").landmarks = hand
    mf.write_character(path, c)
    return x0, hand


def test_prefill_keeps_an_edited_slot_and_names_it(tmp_path, model):
    mpath, mdl = model
    x0, hand = _copies(tmp_path / "c.json", mdl)
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "o.json")
    assert rc == 0, err
    kept = [line for line in out.splitlines() if "kept" in line]
    assert len(kept) == 1 and "+1" in kept[0] and "--replace-edited" in kept[0], out
    assert f"{2 * mdl.m - 1} sketches pre-filled" in out
    c = mf.read_character(tmp_path / "o.json")
    assert np.array_equal(c.sketch("+1").landmarks, hand)
    assert c.is_edited("+1")
    for slot in mf.slot_names(mdl.m)[2:]:
        s = c.sketch(slot)
        assert s.edited is False, slot
        assert not np.allclose(s.landmarks, x0), f"{slot} was not pre-filled"
    assert c.imitation is not None


def test_replace_edited_refills_it_and_warns(tmp_path, model):
    mpath, mdl = model
    _, hand = _copies(tmp_path / "c.json", mdl)
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "o.json", "--replace-edited")
    assert rc == 0, err
    assert "+1" in err and "replaced" in err and "kept" not in out
    c = mf.read_character(tmp_path / "o.json")
    assert not np.allclose(c.sketch("+1").landmarks, hand)
    assert c.sketch("+1").edited is False


def test_the_flag_decides_over_the_landmarks(tmp_path, model):
    mpath, mdl = model
    x0, hand = _copies(tmp_path / "c.json", mdl)
    c = mf.read_character(tmp_path / "c.json")
    c.sketch("+1").edited = False  # moved, but a tool's result: refill it
    c.sketch("-1").edited = True  # equal to the mean, but the person wants it so
    mf.write_character(tmp_path / "c.json", c)
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "o.json")
    assert rc == 0, err
    o = mf.read_character(tmp_path / "o.json")
    assert not np.allclose(o.sketch("+1").landmarks, hand)
    assert np.array_equal(o.sketch("-1").landmarks, x0) and o.sketch("-1").edited is True
    assert "kept 1 edited sketches (-1:" in out


def test_in_place_run_keeps_numbered_backups(tmp_path, model):
    mpath, mdl = model
    p = tmp_path / "c.json"
    _copies(p, mdl)
    original = p.read_bytes()
    rc, out, err = run("prefill", p, "--model", mpath, "-o", p)
    assert rc == 0, err
    assert (tmp_path / "c.json.bak").read_bytes() == original
    assert "c.json.bak: backup of" in out
    first = p.read_bytes()
    assert first != original and mf.read_character(p).imitation is not None
    rc, out, err = run("prefill", p, "--model", mpath, "-o", tmp_path / "." / "c.json")
    assert rc == 0, err
    assert (tmp_path / "c.json.bak").read_bytes() == original  # never replaced
    assert (tmp_path / "c.json.bak.2").read_bytes() == first
    assert "c.json.bak.2: backup of" in out
    # A run to another file touches no backup.
    rc, out, err = run("prefill", p, "--model", mpath, "-o", tmp_path / "other.json")
    assert rc == 0 and "backup" not in out
    assert sorted(f.name for f in tmp_path.iterdir()) == ["c.json", "c.json.bak", "c.json.bak.2", "other.json"]


def test_a_failed_in_place_run_leaves_the_file_and_no_backup(tmp_path, model):
    mpath, mdl = model
    p = tmp_path / "c.json"
    _copies(p, mdl)
    c = mf.read_character(p)
    c.correspondence = [("p0", "no_such_point"), ("p1", SCHEME.point_names[1]), ("p2", SCHEME.point_names[2])]
    c.landmarks = [f"p{i}" for i in range(SCHEME.n)]
    mf.write_character(p, c)
    before = p.read_bytes()
    rc, out, err = run("prefill", p, "--model", mpath, "-o", p)
    assert rc == 2 and "no_such_point" in err and "c.json" in err
    assert p.read_bytes() == before and not (tmp_path / "c.json.bak").exists()


def _tied(path, model, pairs):
    names = [f"p{i}" for i in range(SCHEME.n)]
    face_character(path, model, names=names)
    c = mf.read_character(path)
    c.correspondence = pairs
    mf.write_character(path, c)


def test_prefill_uses_the_characters_own_ties_and_a_file_wins(tmp_path, model):
    mpath, mdl = model
    pairs = [(f"p{i}", SCHEME.point_names[i]) for i in range(0, SCHEME.n, 2)]
    _tied(tmp_path / "c.json", mdl, pairs)
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "own.json")
    assert rc == 0, err
    assert f"character's own ties: {len(pairs)} pairs" in out
    (tmp_path / "corr.json").write_text(json.dumps({"pairs": [list(p) for p in pairs]}))
    rc, out, err = run(
        "prefill", tmp_path / "c.json", "--model", mpath,
        "--correspondence", tmp_path / "corr.json", "-o", tmp_path / "file.json",
    )  # fmt: skip
    assert rc == 0, err
    assert "corr.json" in out and "own ties" not in out
    own, fil = mf.read_character(tmp_path / "own.json"), mf.read_character(tmp_path / "file.json")
    for slot in mf.slot_names(mdl.m):
        assert np.allclose(own.sketch(slot).landmarks, fil.sketch(slot).landmarks, atol=1e-9)
    # Without ties the same character falls back to the bounding box.
    c = mf.read_character(tmp_path / "c.json")
    c.correspondence = None
    mf.write_character(tmp_path / "c.json", c)
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "bbox.json")
    assert rc == 0 and "bounding box" in out


def test_too_few_own_ties_is_one_clear_error(tmp_path, model):
    mpath, mdl = model
    _tied(tmp_path / "c.json", mdl, [("p0", SCHEME.point_names[0]), ("p5", SCHEME.point_names[5])])
    rc, out, err = run("prefill", tmp_path / "c.json", "--model", mpath, "-o", tmp_path / "o.json")
    assert rc == 2
    line = err.strip().splitlines()
    assert len(line) == 1 and "c.json" in line[0] and "correspondence" in line[0] and "at least 3" in line[0]
    assert "Traceback" not in err and not (tmp_path / "o.json").exists()


# ---------------------------------------------------------------- character


def test_character_that_does_not_move_for_a_mode_fails_unless_allowed(tmp_path):
    write_sample_set(tmp_path / "s.json", count=40)
    assert run("build", tmp_path / "s.json", "--modes", "2", "-o", tmp_path / "m.npz")[0] == 0
    model = mf.read_expression_model(tmp_path / "m.npz")
    make_character(tmp_path / "c.json", "m.npz", 2, model.eigenvalues)
    c = mf.read_character(tmp_path / "c.json")
    for slot in ("+2", "-2"):  # as a new character starts: copies of the mean
        c.sketch(slot).landmarks = c.sketch("mean").landmarks.copy()
    mf.write_character(tmp_path / "c.json", c)
    rc, out, err = run("character", tmp_path / "c.json", "--model", tmp_path / "m.npz", "-o", tmp_path / "o.json")
    assert rc == 2 and not (tmp_path / "o.json").exists()
    lines = err.strip().splitlines()
    assert len(lines) == 1 and "c.json" in lines[0] and "mode 2 " in lines[0] and "--allow-static" in lines[0], err
    rc, out, err = run(
        "character", tmp_path / "c.json", "--model", tmp_path / "m.npz", "-o", tmp_path / "o.json", "--allow-static"
    )
    assert rc == 0, err
    assert "mode 2" in err and "will not move" in err and "mode 1" not in err
    assert mf.read_character(tmp_path / "o.json").imitation.sigma[1] == 0
    # Both modes static: both named.
    c.sketch("+1").landmarks = c.sketch("mean").landmarks.copy()
    c.sketch("-1").landmarks = c.sketch("mean").landmarks.copy()
    mf.write_character(tmp_path / "c.json", c)
    rc, out, err = run("character", tmp_path / "c.json", "--model", tmp_path / "m.npz", "-o", tmp_path / "o2.json")
    assert rc == 2 and "modes 1, 2" in err


# -------------------------------------------------------------------- build


@pytest.mark.parametrize("count, warned", [(15, True), (19, True), (20, False), (40, False)])
def test_build_warns_below_ten_samples_per_mode(tmp_path, count, warned):
    write_sample_set(tmp_path / "s.json", count=count)
    rc, out, err = run("build", tmp_path / "s.json", "--modes", "2", "-o", tmp_path / "m.npz", "-q")
    assert rc == 0, err
    lines = [line for line in err.splitlines() if "warning" in line]
    if warned:
        assert len(lines) == 1 and f"{count} samples for m = 2 modes" in lines[0] and "20" in lines[0], err
    else:
        assert lines == [], err
