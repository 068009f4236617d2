"""Read -> write -> read gives the same content, for every format."""

import mimic_formats as mf
import numpy as np
import pytest
from mf_testpaths import VALID, valid_files


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: p.name)
def test_vector_round_trip(path, tmp_path):
    kind, obj = mf.read_any(path)
    out = tmp_path / path.name
    mf.write_any(out, kind, obj)
    kind2, obj2 = mf.read_any(out, kind)
    assert mf.first_difference(obj, obj2) is None
    # Writing what was read again gives the same bytes (writers are deterministic).
    out2 = tmp_path / ("again_" + path.name)
    mf.write_any(out2, kind, obj2)
    assert out.read_bytes() == out2.read_bytes()


def test_points_nan_rows_become_nulls(tmp_path):
    pts = np.arange(76, dtype=float).reshape(38, 2)
    pts[[0, 5]] = np.nan
    p = mf.Points(mf.builtin_scheme("paper38"), pts, mf.ImageRef("x.png", 10, 20))
    f = tmp_path / "p.json"
    mf.write_points(f, p)
    assert '"scheme": "paper38"' in f.read_text()
    assert f.read_text().count("null") == 4
    back = mf.read_points(f)
    assert back.placed.tolist() == [i not in (0, 5) for i in range(38)]
    assert mf.first_difference(p, back) is None


def test_points_half_nan_is_refused_on_write(tmp_path):
    pts = np.zeros((38, 2))
    pts[3, 0] = np.nan
    with pytest.raises(mf.FormatError, match=r"points\[3\]"):
        mf.write_points(tmp_path / "p.json", mf.Points(mf.builtin_scheme("paper38"), pts))
    assert not (tmp_path / "p.json").exists()


def test_custom_scheme_is_embedded(tmp_path):
    sch = mf.read_scheme(VALID / "scheme_tiny6.json")
    f = tmp_path / "p.json"
    mf.write_points(f, mf.Points(sch, np.ones((6, 2))))
    back = mf.read_points(f, scheme=sch)
    assert back.scheme == sch


def test_pts_is_one_based_on_disk(tmp_path):
    pts = np.array([[0.0, 0.0], [10.5, 20.25]] + [[1.0, 2.0]] * 66)
    f = tmp_path / "a.pts"
    mf.write_pts(f, mf.Points(mf.builtin_scheme("ibug68"), pts))
    lines = f.read_text().splitlines()
    assert lines[:5] == ["version: 1", "n_points: 68", "{", "1 1", "11.5 21.25"]
    assert lines[-1] == "}"
    assert mf.read_pts(f).points[1].tolist() == [10.5, 20.25]


def test_pts_reads_crlf_and_version_1_0(tmp_path):
    f = tmp_path / "b.pts"
    body = "".join(f"{i + 1} {2 * i + 1}\r\n" for i in range(38))
    f.write_bytes(f"version: 1.0\r\nn_points: 38\r\n{{\r\n{body}}}\r\n".encode())
    p = mf.read_pts(f)
    assert p.scheme.name == "paper38"
    assert p.points[3].tolist() == [3.0, 6.0]


def test_pts_68_converted_to_scheme(tmp_path):
    shape = np.random.default_rng(1).uniform(0, 300, (68, 2))
    f = tmp_path / "c.pts"
    mf.write_pts(f, mf.Points(mf.builtin_scheme("ibug68"), shape))
    p = mf.read_pts(f, scheme="paper38")
    np.testing.assert_allclose(p.points, mf.ibug68_to_scheme(shape, "paper38"), atol=1e-9)


def test_ljson_swaps_y_x(tmp_path):
    pts = np.arange(76, dtype=float).reshape(38, 2)
    pts[2] = np.nan
    f = tmp_path / "a.ljson"
    mf.write_ljson(f, mf.Points(mf.builtin_scheme("paper38"), pts))
    import json

    doc = json.loads(f.read_text())
    assert doc["version"] == 2
    assert doc["landmarks"]["points"][1] == [3.0, 2.0]
    assert doc["landmarks"]["points"][2] == [None, None]
    assert [0, 1] in doc["landmarks"]["connectivity"] and [16, 13] in doc["landmarks"]["connectivity"]
    assert doc["labels"][0] == {"label": "contour", "mask": list(range(7))}
    assert mf.first_difference(mf.read_ljson(f).points, pts) is None
    doc["version"] = 1
    f.write_text(json.dumps(doc))
    assert mf.first_difference(mf.read_ljson(f).points, pts) is None


def test_packet_bytes_layout():
    pk = mf.Packet(
        2**32 - 1,
        3.5,
        False,
        True,
        0.5,
        np.array([1, 2, 3, 4], np.float32),
        np.array([[1, 2], [3, 4]], np.float32),
        np.array([0.25], np.float32),
        np.array([0.0, 1.0]),
    )
    b = mf.encode_packet(pk)
    assert len(b) == mf.packet_size(2, 1) == 48 + 18 + 4
    assert b[:4] == b"MIMC" and b[4:6] == b"\x01\x00" and b[6:8] == b"\x02\x00"
    assert b[44 + 16 + 4 : 44 + 16 + 6] == b"\x00\xff"
    import zlib

    assert int.from_bytes(b[-4:], "little") == zlib.crc32(b[:-4])
    back = mf.decode_packet(b)
    assert back.sequence == 2**32 - 1 and back.pose_valid and not back.success
    assert mf.first_difference(back, mf.decode_packet(mf.encode_packet(back))) is None
    assert mf.packet_size(38, 10) == 430


def test_track_without_optional_groups(tmp_path):
    t = mf.Track(
        "ibug68",
        68,
        0,
        np.array([5, 7]),
        np.array([0.2, 0.28]),
        np.array([1.0, 0.0]),
        np.array([True, False]),
        np.stack([np.ones((68, 2)), np.full((68, 2), np.nan)]),
        model=None,
        source="a video.mp4",
    )
    f = tmp_path / "t.csv"
    mf.write_track(f, t)
    head = f.read_text().splitlines()[0]
    assert head == "# format=mimic.track version=1 scheme=ibug68 n=68 m=0 source=a%20video.mp4"
    back = mf.read_track(f, scheme="ibug68")
    assert back.source == "a video.mp4" and back.e is None and back.pose is None and back.p is None
    assert mf.first_difference(t, back) is None
    # genfromtxt reads it once the comment line is skipped (SPEC.md, "track").
    a = np.genfromtxt(f, delimiter=",", names=True, skip_header=1)
    assert a["frame"].tolist() == [5, 7] and np.isnan(a["x_0"][1])


def test_track_e_origin_round_trips(tmp_path):
    t = mf.Track(
        "paper38",
        38,
        1,
        np.array([0]),
        np.array([0.0]),
        np.array([0.9]),
        np.array([True]),
        np.ones((1, 38, 2)),
        e=np.array([[0.25]]),
        e_origin="enrolled",
    )
    f = tmp_path / "t.csv"
    mf.write_track(f, t)
    assert f.read_text().splitlines()[0].endswith(" m=1 e_origin=enrolled")
    assert mf.read_track(f).e_origin == "enrolled"


def test_track_scheme_expected(tmp_path):
    with pytest.raises(mf.FormatError, match="scheme"):
        mf.read_track(VALID / "track_paper38.csv", scheme="ibug68")
    # A scheme given by path is loaded relative to the track's folder.
    assert mf.read_track(VALID / "track_tiny6_reordered.csv", scheme=VALID / "scheme_tiny6.json").n == 6


def test_character_imitate():
    c = mf.read_character(VALID / "character_2d.json")
    np.testing.assert_allclose(c.imitate([0.0, 0.0]), c.sketch("mean").landmarks)
    # e_1 = 3 sigma^V_1 reproduces the "+1" sketch (eq. 11-12 with a symmetric pair).
    e1 = 3 * np.sqrt(c.model.eigenvalues[0])
    np.testing.assert_allclose(c.imitate([e1, 0.0]), c.sketch("+1").landmarks, atol=1e-9)
    np.testing.assert_allclose(c.imitate([-e1, 0.0]), c.sketch("-1").landmarks, atol=1e-9)
    c3 = mf.read_character(VALID / "character_3d.json")
    e1 = 3 * np.sqrt(c3.model.eigenvalues[0])
    np.testing.assert_allclose(c3.imitate([-e1]), c3.sketch("-1").landmarks, atol=1e-9)
    np.testing.assert_allclose(c3.imitate([e1]), c3.sketch("+1").landmarks, atol=1e-9)


def test_enrollment_and_model_npz_keys_and_dtypes():
    with np.load(VALID / "enrollment_tiny6.npz") as z:
        assert z["format"].dtype.kind == "U" and z["format"].shape == ()
        assert z["version"].dtype == np.int64 and z["jets"].dtype == np.complex64
        assert z["image_size"].dtype == np.int64
    e = mf.read_enrollment(VALID / "enrollment_tiny6.npz")
    np.testing.assert_allclose(e.gabor_k, mf.GABOR_K)
    m = mf.read_expression_model(VALID / "model_tiny6.npz", scheme=e.scheme)
    assert m.m == 2 and m.sample_ids[0] == "franck#0"


def test_landmark_map_npz_keys_dtypes_and_apply():
    with np.load(VALID / "landmark_map_tiny6.npz") as z:
        assert z["format"][()] == "mimic.landmark_map" and z["source"].dtype.kind == "U"
        assert z["indices"].dtype == np.int64 and z["indices"].shape == (6, 3)
        assert z["weights"].dtype == np.float64 and z["source_points"].dtype == np.int64
    lm = mf.read_landmark_map(
        VALID / "landmark_map_tiny6.npz", expected_scheme=mf.read_scheme(VALID / "scheme_tiny6.json")
    )
    assert (lm.n, lm.k, lm.source, lm.source_points, lm.sample_count) == (6, 3, "toy.mesh.10", 10, 4)
    assert lm.sample_ids == ["face0", "face1", "face2", "face3"]
    rng = np.random.default_rng(3)
    v = rng.normal(0, 50, (10, 3))
    p = lm.apply(v)
    assert p.shape == (6, 2)
    np.testing.assert_allclose(p[4], 1.25 * v[7, :2] - 0.5 * v[8, :2] + 0.25 * v[6, :2])
    # Weights summing to one: the map commutes with an affine motion of the face.
    A, t = np.array([[1.2, -0.7], [0.4, 0.9]]), np.array([30.0, -12.0])
    np.testing.assert_allclose(lm.apply(v[:, :2] @ A.T + t), p @ A.T + t, atol=1e-9)
    with pytest.raises(ValueError, match="vertices"):
        lm.apply(v[:9])
    with pytest.raises(ValueError, match="vertices"):
        lm.apply(v[:, :1])


def test_landmark_map_writer_refuses_bad_maps(tmp_path):
    lm = mf.read_landmark_map(VALID / "landmark_map_tiny6.npz")
    f = tmp_path / "m.npz"
    cases = [
        ("indices[3][2]", lambda m: m.indices.__setitem__((3, 2), 10)),
        ("indices[0][0]", lambda m: m.indices.__setitem__((0, 0), -1)),
        ("weights[5]", lambda m: m.weights.__setitem__((5, 0), m.weights[5, 0] + 1e-3)),
        ("weights[1][2]", lambda m: m.weights.__setitem__((1, 2), np.inf)),
        ("weights", lambda m: setattr(m, "weights", m.weights[:, :2])),
        ("indices", lambda m: setattr(m, "indices", m.indices[:5])),
        ("indices", lambda m: setattr(m, "indices", np.zeros((6, 0), np.int64))),
        ("source", lambda m: setattr(m, "source", "")),
        ("source_points", lambda m: setattr(m, "source_points", 0)),
        ("sample_count", lambda m: setattr(m, "sample_count", -1)),
        ("sample_ids", lambda m: setattr(m, "sample_ids", ["a"])),
    ]
    for field, change in cases:
        m = mf.read_landmark_map(VALID / "landmark_map_tiny6.npz")
        change(m)
        with pytest.raises(mf.FormatError) as info:
            mf.write_landmark_map(f, m)
        assert info.value.field == field, (field, str(info.value))
        assert not f.exists()
    with pytest.raises(mf.FormatError, match="scheme"):
        mf.read_landmark_map(VALID / "landmark_map_tiny6.npz", expected_scheme="ibug68")
    # Within 1e-6, repeated indices and a hand-written table (no training faces) are fine.
    lm.weights[5, 0] += 5e-7
    lm.indices[5] = [9, 9, 2]
    lm.sample_count, lm.sample_ids = 0, None
    mf.write_landmark_map(f, lm)
    back = mf.read_landmark_map(f)
    assert mf.first_difference(back, lm) is None and back.sample_ids is None


def test_ref68_round_trip(tmp_path):
    r = mf.read_ref68(VALID / "small.ref68.csv")
    assert r.found.tolist() == [True, False, True] and np.isnan(r.points[1]).all()
    assert r.to_scheme("paper38").shape == (3, 38, 2)


def test_landmark_map_refinement_and_fit_features_round_trip(tmp_path):
    lm = mf.read_landmark_map(VALID / "landmark_map_refined_tiny6.npz")
    r = lm.refine
    assert (r.patch, r.cell, r.bins, r.features_per_point()) == (2, 2, 2, 8)
    assert r.weights.dtype == np.float32 and r.weights.shape == (48, 12) and lm.mean_points.shape == (6, 2)
    f = tmp_path / "m.npz"
    mf.write_landmark_map(f, lm)
    assert mf.first_difference(mf.read_landmark_map(f), lm) is None
    lm.refine.bias = lm.refine.bias[:10]
    with pytest.raises(mf.FormatError) as info:
        mf.write_landmark_map(f, lm)
    assert info.value.field == "refine_bias"
    ff = mf.FitFeatures(
        mf.builtin_scheme("ibug68"),
        2,
        2,
        3,
        np.arange(68 * 12, dtype=np.float32) % 9 * 0.25,
        np.arange(136.0).reshape(68, 2),
        np.array([1.5, -0.25, 10.0, 20.0]),
    )
    g = tmp_path / "face.npz"
    mf.write_fit_features(g, ff)
    back = mf.read_fit_features(g)
    assert mf.first_difference(back, ff) is None
    # to_canonical inverts to_image: x = a u - b v + tx, y = b u + a v + ty.
    u = np.array([[3.0, -4.0]])
    a, b, tx, ty = ff.to_image
    img = np.array([[a * 3 + b * 4 + tx, b * 3 - a * 4 + ty]])
    np.testing.assert_allclose(back.to_canonical(img), u, atol=1e-12)
    ff.cell = 3
    with pytest.raises(mf.FormatError) as info:
        mf.write_fit_features(g, ff)
    assert info.value.field == "cell"
