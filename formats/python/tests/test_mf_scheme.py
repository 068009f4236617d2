"""Schemes: built-ins, validation, iBUG-68 conversion by centroids."""

import json

import mimic_formats as mf
import numpy as np
import pytest
from mf_testpaths import VALID


def test_builtins():
    p38, i68 = mf.builtin_scheme("paper38"), mf.builtin_scheme("ibug68")
    assert p38.n == 38 and i68.n == 68
    assert p38.is_builtin and i68.is_builtin
    assert all(p.ibug68 == (i,) for i, p in enumerate(i68.points))
    with pytest.raises(mf.FormatError):
        mf.builtin_scheme("paper39")
    assert mf.load_scheme(mf.SCHEMES_DIR / "paper38.json") == p38


def test_paper38_by_hand():
    """A hand-made iBUG-68 shape: point k at (k, 100 + 2k); check several paper38 points."""
    k = np.arange(68, dtype=float)
    shape = np.c_[k, 100 + 2 * k]
    p = mf.ibug68_to_scheme(shape, "paper38")
    assert p.shape == (38, 2)
    assert p[0].tolist() == [0.0, 100.0]  # contour_r1 = iBUG 0
    assert p[3].tolist() == [8.0, 116.0]  # chin = iBUG 8
    assert p[14].tolist() == [37.5, 175.0]  # eye_r_upper = centroid of 37, 38
    assert p[16].tolist() == [40.5, 181.0]  # eye_r_lower = centroid of 40, 41
    assert p[17].tolist() == [38.5, 177.0]  # pupil_r = centroid of 36..41
    assert p[22].tolist() == [44.5, 189.0]  # pupil_l = centroid of 42..47
    assert p[37].tolist() == [66.0, 232.0]  # lip_inner_lower = iBUG 66
    # The spec's list of single correspondences, in order.
    singles = [0, 3, 5, 8, 11, 13, 16, 17, 19, 21, 22, 24, 26]
    assert p[:13, 0].tolist() == [float(i) for i in singles]


def test_conversion_needs_a_correspondence():
    tiny = mf.read_scheme(VALID / "scheme_tiny6.json")
    with pytest.raises(mf.FormatError, match=r"points\[5\]\.ibug68.*ear_tip"):
        mf.ibug68_to_scheme(np.zeros((68, 2)), tiny)
    with pytest.raises(mf.FormatError, match=r"\(68, 2\)"):
        mf.ibug68_to_scheme(np.zeros((38, 2)), "paper38")


def _tiny():
    return json.loads((VALID / "scheme_tiny6.json").read_text())


@pytest.mark.parametrize(
    "change, field",
    [
        (lambda d: d["points"].__setitem__(1, dict(d["points"][0])), "points[1].name"),
        (lambda d: d["lines"].append({"points": [0], "closed": False}), "lines[2].points"),
        (lambda d: d["mirror"].append([2, 2]), "mirror[2]"),
        (lambda d: d["mirror"].append([0, 5]), "mirror[2]"),
        (lambda d: d["points"][0].__setitem__("ibug68", []), "points[0].ibug68"),
        (lambda d: d["points"][0].__setitem__("ibug68", [True]), "points[0].ibug68[0]"),
        (lambda d: d.__setitem__("version", 1.0), "version"),
        (lambda d: d.pop("mirror"), "mirror"),
        (lambda d: d.__setitem__("points", []), "points"),
    ],
)
def test_scheme_validation(change, field):
    d = _tiny()
    change(d)
    with pytest.raises(mf.FormatError) as info:
        mf.scheme_from_dict(d, "s.json")
    assert info.value.field == field


def test_expected_scheme_mismatch_names_scheme(tmp_path):
    with pytest.raises(mf.FormatError) as info:
        mf.read_points(VALID / "points_paper38.json", scheme="ibug68")
    assert info.value.field == "scheme"
    tiny = mf.read_scheme(VALID / "scheme_tiny6.json")
    with pytest.raises(mf.FormatError, match="scheme"):
        mf.read_enrollment(VALID / "enrollment_tiny6.npz", scheme="paper38")
    assert mf.read_enrollment(VALID / "enrollment_tiny6.npz", scheme=tiny).views == 2
