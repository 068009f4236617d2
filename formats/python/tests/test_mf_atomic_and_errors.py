"""Atomic writes, the error type, and writers refusing invalid objects."""

import os
import pickle

import mimic_formats as mf
import numpy as np
import pytest
from mimic_formats.atomic import atomic_open


def test_failed_write_leaves_existing_file_untouched(tmp_path):
    f = tmp_path / "keep.json"
    f.write_text("old content")
    with pytest.raises(RuntimeError):
        with atomic_open(f, "w") as out:
            out.write("half of the new")
            raise RuntimeError("crash in the middle")
    assert f.read_text() == "old content"
    assert os.listdir(tmp_path) == ["keep.json"]  # no temporary left behind


def test_invalid_object_is_not_written_over_a_good_file(tmp_path):
    f = tmp_path / "p.json"
    good = mf.Points(mf.builtin_scheme("paper38"), np.zeros((38, 2)))
    mf.write_points(f, good)
    before = f.read_bytes()
    with pytest.raises(mf.FormatError):
        mf.write_points(f, mf.Points(mf.builtin_scheme("paper38"), np.zeros((37, 2))))
    assert f.read_bytes() == before
    with pytest.raises(mf.FormatError, match="eigen_expressions"):
        m = mf.ExpressionModel(
            mf.builtin_scheme("paper38"),
            np.zeros((38, 2)),
            np.ones((1, 38, 2)),
            np.array([1.0]),
            np.array([1.0]),
            1.0,
            np.ones(38),
            3,
        )
        mf.write_expression_model(tmp_path / "m.npz", m)
    assert not (tmp_path / "m.npz").exists()


def test_atomic_write_keeps_mode_of_replaced_file(tmp_path):
    f = tmp_path / "a.bin"
    f.write_bytes(b"x")
    os.chmod(f, 0o640)
    mf.atomic_write_bytes(f, b"y")
    assert f.read_bytes() == b"y" and (os.stat(f).st_mode & 0o777) == 0o640


def test_format_error_shape():
    e = mf.FormatError("model.npz", "eigenvalues", "shape (10,)", "(9,)")
    assert str(e) == "model.npz: field 'eigenvalues': expected shape (10,), found (9,)"
    assert isinstance(e, ValueError)
    assert (e.path, e.field, e.expected, e.found) == ("model.npz", "eigenvalues", "shape (10,)", "(9,)")
    e2 = pickle.loads(pickle.dumps(e))
    assert str(e2) == str(e)


def test_missing_file_is_a_format_error(tmp_path):
    with pytest.raises(mf.FormatError, match=r"\(file\)"):
        mf.read_samples(tmp_path / "nope.json")
