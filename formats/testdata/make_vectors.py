#!/usr/bin/env python3
"""Regenerate every shared test vector in formats/testdata/ (valid/ and invalid/).

Deterministic: a fixed seed, values rounded to short decimals (they print the
same in every language), NPZ members with a fixed time stamp. Run from anywhere:

    .venv/bin/python formats/testdata/make_vectors.py

Valid files are written by mimic_formats' own writers (so they pass its checks);
invalid ones are valid content broken in exactly one way, listed with the field
their error must name in invalid/MANIFEST.json.
"""

from __future__ import annotations

import json
import shutil
import struct
import zlib
from pathlib import Path

import mimic_formats as mf
import numpy as np
from mimic_formats import _check as C

HERE = Path(__file__).resolve().parent
VALID = HERE / "valid"
INVALID = HERE / "invalid"
rng = np.random.default_rng(20020101)  # Cao & Guo, 2002


def r2(a, step=0.25):
    """Round to multiples of ``step``: exact in binary, short in text, exact after the .pts +-1."""
    return np.round(np.asarray(a, dtype=np.float64) / step) * step


def face68() -> np.ndarray:
    """A plausible iBUG-68 face (about 150 px wide) with a little noise."""
    t = np.linspace(np.pi * 0.95, np.pi * 0.05, 17)
    jaw = np.c_[200 - 75 * np.cos(t), 150 + 90 * np.sin(t) * 0.9]
    brow_r = np.c_[np.linspace(140, 185, 5), [118, 110, 107, 108, 112]]
    brow_l = np.c_[np.linspace(215, 260, 5), [112, 108, 107, 110, 118]]
    nose = np.c_[[200] * 4, [125, 140, 155, 170]]
    nostrils = np.c_[np.linspace(185, 215, 5), [178, 181, 183, 181, 178]]

    def eye(cx):
        a = np.array([np.pi, 2 * np.pi / 3, np.pi / 3, 0, -np.pi / 3, -2 * np.pi / 3])
        return np.c_[cx + 15 * np.cos(a), 130 - 6 * np.sin(a)]

    a = np.linspace(np.pi, -np.pi, 12, endpoint=False)
    mouth_out = np.c_[200 - 28 * np.cos(a), 205 - 12 * np.sin(a)]
    a2 = np.linspace(np.pi, -np.pi, 8, endpoint=False)
    mouth_in = np.c_[200 - 18 * np.cos(a2), 205 - 5 * np.sin(a2)]
    pts = np.vstack([jaw, brow_r, brow_l, nose, nostrils, eye(165), eye(235), mouth_out, mouth_in])
    assert pts.shape == (68, 2)
    return r2(pts + rng.normal(0, 0.7, pts.shape))


TINY = mf.scheme_from_dict(
    {
        "format": "mimic.scheme",
        "version": 1,
        "name": "tiny6",
        "description": "Six test points: eye corners, pupils' centroid, mouth corners, a point with no iBUG-68 match",
        "groups": ["eyes", "mouth", "other"],
        "points": [
            {"name": "eye_r_outer", "group": "eyes", "ibug68": [36]},
            {"name": "eye_l_outer", "group": "eyes", "ibug68": [45]},
            {"name": "eyes_centre", "group": "eyes", "ibug68": [36, 39, 42, 45]},
            {"name": "mouth_r_corner", "group": "mouth", "ibug68": [48]},
            {"name": "mouth_l_corner", "group": "mouth", "ibug68": [54]},
            {"name": "ear_tip", "group": "other", "ibug68": None},
        ],
        "lines": [{"points": [0, 2, 1], "closed": False}, {"points": [3, 4, 2], "closed": True}],
        "mirror": [[0, 1], [3, 4]],
    }
)
P38 = mf.builtin_scheme("paper38")
I68 = mf.builtin_scheme("ibug68")


def write_json(path: Path, doc) -> None:
    # allow_nan=True only where a vector is meant to hold a NaN token.
    path.write_text(json.dumps(doc, indent=1, allow_nan=True) + "\n", encoding="utf-8")


# ================================================================== valid


def make_valid() -> dict:
    v = {}
    shape = face68()
    s38 = r2(P38.from_ibug68(shape))

    mf.write_scheme(VALID / "scheme_tiny6.json", TINY)

    pts = s38.copy()
    pts[17] = np.nan  # pupil_r not placed
    v["points"] = mf.Points(P38, pts, mf.ImageRef("face.png", 400, 300))
    mf.write_points(VALID / "points_paper38.json", v["points"])
    tiny_pts = r2(
        np.vstack([shape[36], shape[45], shape[[36, 39, 42, 45]].mean(0), shape[48], shape[54], [300.5, 140.0]])
    )
    mf.write_points(VALID / "points_tiny6_embedded.json", mf.Points(TINY, tiny_pts, None))

    mf.write_pts(VALID / "face68.pts", mf.Points(I68, shape))
    # 38 points, written the way other tools do: CRLF, "version: 1.0", padded header.
    body = "".join(f"{x + 1:.2f} {y + 1:.2f}\r\n" for x, y in s38)
    (VALID / "face38_crlf.pts").write_bytes(f"version: 1.0\r\nn_points:  38\r\n{{\r\n{body}}}\r\n".encode())

    mf.write_ljson(VALID / "face38.ljson", mf.Points(P38, pts))

    # enrollment: V = 2 views of the tiny6 scheme (small, and embeds a custom scheme)
    V, n = 2, TINY.n
    jets = (rng.normal(size=(V, n, 24)) + 1j * rng.normal(size=(V, n, 24))).astype(np.complex64)
    jets = (np.round(jets.real * 64) / 64 + 1j * np.round(jets.imag * 64) / 64).astype(np.complex64)
    enr = mf.Enrollment(
        TINY,
        jets,
        np.stack([tiny_pts, r2(tiny_pts + 3.0)]),
        np.array([[400, 300], [640, 480]]),
        np.array([1.0, 2.0]),
        ["face.png", "franck.webm#frame=120"],
        ["franck", ""],
    )
    mf.write_enrollment(VALID / "enrollment_tiny6.npz", enr)

    samples = [
        mf.Sample("franck#0", {"video": "franck.webm", "frame": 0}, "franck", "accepted", s38),
        mf.Sample(
            "franck#120",
            {"video": "franck.webm", "frame": 120},
            "franck",
            "corrected",
            r2(s38 + rng.normal(0, 2, s38.shape)),
            note="moved the mouth corners",
        ),
        mf.Sample("still", {"image": "/data/still.png"}, "", "rejected", r2(s38 * 1.1 - 20)),
    ]
    mf.write_samples(VALID / "samples_paper38.json", mf.SampleSet(P38, samples))

    # expression model: tiny6 (small file), m = 2, from an honest PCA of made-up samples
    X = np.stack([tiny_pts + rng.normal(0, 3, tiny_pts.shape) for _ in range(8)]).reshape(8, -1)
    X = (X - X.mean(1, keepdims=True)) / 100.0
    mean = X.mean(0)
    U, S, Vt = np.linalg.svd(X - mean, full_matrices=False)
    lam_all = np.round(S**2 / (len(X) - 1), 6)
    lam_all[-1] = 0.0  # rank 7 of 8 centred samples: the last one is exactly 0
    m = 2
    modes = Vt[:m]
    model = mf.ExpressionModel(
        TINY,
        np.round(mean.reshape(6, 2), 6),
        modes.reshape(m, 6, 2),
        lam_all[:m],
        lam_all,
        float(lam_all[:m].sum() / lam_all.sum()),
        np.array([1, 1, 0.5, 1, 1, 0.0]),
        8,
        [f"franck#{10 * i}" for i in range(8)],
    )
    mf.write_expression_model(VALID / "model_tiny6.npz", model)
    lam = [float(x) for x in lam_all[:2]]

    # landmark map: tiny6 from a made-up 10-vertex source, K = 3; weights on a short
    # binary grid (rows sum to exactly 1), one negative weight, one repeated index
    lmap = mf.LandmarkMap(
        TINY,
        "toy.mesh.10",
        10,
        np.array([[0, 1, 2], [3, 4, 5], [0, 3, 9], [6, 7, 7], [7, 8, 6], [9, 2, 5]], dtype=np.int64),
        np.array(
            [
                [0.5, 0.25, 0.25],
                [0.625, 0.25, 0.125],
                [0.25, 0.25, 0.5],
                [1.0, 0.0, 0.0],
                [1.25, -0.5, 0.25],
                [0.375, 0.375, 0.25],
            ]
        ),
        4,
        [f"face{i}" for i in range(4)],
    )
    mf.write_landmark_map(VALID / "landmark_map_tiny6.npz", lmap)
    # The same with an appearance refinement: patch 2, cell 2 (2×2 cells), 2 bins → D = 6·8 = 48.
    d = 48
    lmap.mean_points = np.array([[10.0 * j, 5.0 + j] for j in range(6)])
    lmap.refine = mf.Refinement(
        2,
        2,
        2,
        (np.arange(d) % 5 * 0.25).astype(np.float32),
        ((np.arange(d * 12) % 7 - 3) * 0.125).astype(np.float32).reshape(d, 12),
        np.arange(12) * 0.5,
    )
    mf.write_landmark_map(VALID / "landmark_map_refined_tiny6.npz", lmap)

    # 2D character, m = 2, symmetric imitation derived from its sketches (eq. 11-12)
    base = np.array([[40, 60], [80, 60], [60, 80], [45, 100], [75, 100], [60, 30]], dtype=float)
    sk = {"mean": base}
    for k in (1, 2):
        d = np.zeros_like(base)
        d[3:5, 1] = 6.0 * k
        d[k - 1, 0] = 3.0
        sk[f"+{k}"] = base + d
        sk[f"-{k}"] = base - d
    modes_c, sig_c = [], []
    for k in (1, 2):
        diff = sk[f"+{k}"] - sk[f"-{k}"]
        sig_c.append(np.linalg.norm(diff) / 6)
        modes_c.append(diff / np.linalg.norm(diff))
    c2 = mf.Character(
        "blob",
        2,
        (120.0, 140.0),
        mf.ModelRef("model_tiny6.npz", 2, "tiny6", np.array(lam)),
        ["eye_r", "eye_l", "nose", "mouth_r", "mouth_l", "hair"],
        [mf.Stroke([0, 2, 1], False, 2.0, "#202020", None), mf.Stroke([3, 4, 2], True, 1.5, "#c04040ff", "#ff808080")],
        [mf.Sketch(s, sk[s], "bg_mean.png" if s == "mean" else None) for s in ["mean", "+1", "-1", "-2", "+2"]],
        None,
        mf.Imitation(base, np.array(modes_c), np.array(sig_c)),
    )
    mf.write_character(VALID / "character_2d.json", c2)

    # 3D character, m = 1, a mesh, an asymmetric imitation
    b3 = np.array([[0, 0, 0], [1, 0, 0], [0, 1, 0], [1, 1, 0], [0.5, 0.5, 1]], dtype=float)
    d3 = np.zeros_like(b3)
    d3[4, 2] = 0.5
    dn = np.zeros_like(b3)
    dn[4, 2] = -0.25
    c3 = mf.Character(
        "pyramid",
        3,
        (320.0, 240.0),
        mf.ModelRef("/models/model_tiny6.npz", 1, "tiny6", np.array(lam[:1])),
        ["a", "b", "c", "d", "apex"],
        [mf.Stroke([0, 1, 3, 2], True, 1.0, "#000000", None)],
        [mf.Sketch("-1", b3 + dn), mf.Sketch("mean", b3), mf.Sketch("+1", b3 + d3)],
        np.array([[0, 1, 4], [1, 3, 4], [3, 2, 4], [2, 0, 4], [0, 2, 1], [1, 2, 3]]),
        mf.Imitation(
            b3,
            (d3 / np.linalg.norm(d3))[None],
            np.array([np.linalg.norm(d3) / 3]),
            (-dn / np.linalg.norm(dn))[None],
            np.array([np.linalg.norm(dn) / 3]),
        ),  # from x0 - x-
    )
    mf.write_character(VALID / "character_3d.json", c3)

    # 2D character, m = 2: the optional `edited` flags and `correspondence`; no
    # imitation yet. +1 and -2 carry no flag: +1 differs from the mean (edited),
    # -2 equals it up to float32 rounding (untouched); -1 is flagged edited
    # although equal to the mean, +2 flagged not edited although it differs.
    f32 = base.astype(np.float32).astype(np.float64) + 1e-5
    moved = base.copy()
    moved[2] += [0.5, -0.25]
    c4 = mf.Character(
        "tied",
        2,
        (120.0, 140.0),
        mf.ModelRef("model_tiny6.npz", 2, "tiny6", np.array(lam)),
        ["eye_r", "eye_l", "nose", "mouth_r", "mouth_l", "hair"],
        [mf.Stroke([0, 2, 1], False, 2.0, "#202020", None)],
        [
            mf.Sketch("mean", base),
            mf.Sketch("+1", moved),
            mf.Sketch("-1", base, None, True),
            mf.Sketch("+2", moved, None, False),
            mf.Sketch("-2", f32),
        ],
        None,
        None,
        [("eye_r", "eye_r_outer"), ("eye_l", "eye_l_outer"), ("nose", "eyes_centre"), ("mouth_r", "mouth_r_corner")],
    )
    mf.write_character(VALID / "character_edited.json", c4)

    # track: paper38, m = 3, pose and per-point confidence; frame 2 lost, cells empty
    F = 4
    pts_t = np.stack([r2(s38 + i) for i in range(F)])
    pts_t[2] = np.nan
    e = np.round(rng.normal(0, 0.1, (F, 3)), 4)
    e[2] = np.nan
    pose = np.array(
        [[200.5, 160.25, 150.0, 0.01], [201.5, 161.25, 151.0, 0.02], [np.nan] * 4, [203.5, 163.25, 152.5, -0.015]]
    )
    p = np.round(rng.uniform(0.5, 1.0, (F, 38)), 2)
    p[2] = np.nan
    trk = mf.Track(
        "paper38",
        38,
        3,
        np.array([0, 1, 2, 3]),
        np.array([0.0, 0.04, 0.08, 0.12]),
        np.array([0.93, 0.91, 0.0, 0.88]),
        np.array([True, True, False, True]),
        pts_t,
        e,
        pose,
        p,
        "model.npz",
        "franck.webm",
    )
    mf.write_track(VALID / "track_paper38.csv", trk)
    # tiny6 through a scheme file path, m = 0, optional groups in another order (p before pose)
    F = 3
    tp = np.stack([r2(tiny_pts + 0.5 * i) for i in range(F)])
    cols = ["frame", "timestamp", "confidence", "success"] + [f"{a}_{i}" for i in range(6) for a in "xy"]
    cols += [f"p_{i}" for i in range(6)] + list(mf.track.POSE_COLUMNS)
    lines = ["# format=mimic.track version=1 scheme=scheme_tiny6.json n=6 m=0 source=my%20video.mp4", ",".join(cols)]
    for i in range(F):
        row = [str(10 + i), f"{i / 25:g}", "0.75", "1"]
        row += [C.fmt_float(v) for v in tp[i].ravel()] + ["1"] * 6 + ["300", "140", "2.5", "0"]
        lines.append(",".join(row))
    (VALID / "track_tiny6_reordered.csv").write_text("\n".join(lines) + "\n")

    pts_f32 = s38.astype(np.float32)
    pk = mf.Packet(
        41,
        1.64,
        True,
        True,
        0.93,
        np.array([200.5, 160.25, 150.0, 0.01], np.float32),
        pts_f32,
        np.array([0.1, -0.2, 0.05, 0, 0, 0, 0, 0, 0, 0.3], np.float32),
        np.round(np.linspace(0.2, 1.0, 38) * 255) / 255,
    )
    mf.write_packet(VALID / "packet_38x10.bin", pk)
    v["packet"] = pk

    ref = np.stack([shape, np.full((68, 2), np.nan), shape + 1])
    mf.write_ref68(
        VALID / "small.ref68.csv", mf.Ref68(np.array([0, 1, 2]), np.array([True, False, True]), np.round(ref))
    )
    v.update(shape=shape, s38=s38, enr=enr, samples=samples, model=model, c2=c2, c3=c3, trk=trk, tiny_pts=tiny_pts)
    return v


# ================================================================== invalid


MANIFEST: list = []


def bad(name: str, kind: str, field: str, why: str, data, scheme: str | None = None) -> None:
    """Write one invalid vector and its MANIFEST entry."""
    path = INVALID / name
    if isinstance(data, (dict, list)):
        write_json(path, data)
    elif isinstance(data, str):
        path.write_text(data, encoding="utf-8", newline="")
    else:
        path.write_bytes(data)
    entry = {"file": name, "kind": kind, "field": field, "why": why}
    if scheme:
        entry["scheme"] = scheme
    MANIFEST.append(entry)


def jload(name):
    return json.loads((VALID / name).read_text())


def joined(lines: list[str]) -> str:
    """The text of `lines`, a newline after each."""
    return "\n".join(lines) + "\n"


def with_line(lines: list[str], row: int, line: str) -> str:
    """The text of `lines` with line `row` replaced by `line`."""
    return joined(lines[:row] + [line] + lines[row + 1 :])


def with_cell(lines: list[str], row: int, col: int, value: str) -> str:
    """CSV text: `lines` with cell `col` of line `row` replaced by `value`."""
    cells = lines[row].split(",")
    cells[col] = value
    return with_line(lines, row, ",".join(cells))


def npz_arrays(name) -> dict:
    with np.load(VALID / name) as z:
        return {k: z[k] for k in z.files}


def npz_with(name, **changes) -> bytes:
    arrs = npz_arrays(name)
    for k, val in changes.items():
        if val is None:
            del arrs[k]
        else:
            arrs[k] = val
    return C.npz_bytes(arrs, allow_pickle=True)


def npz_cases(kind: str, valid: str):
    """bad() for vectors of `kind` that are VALID/`valid` with some arrays changed (None: removed)."""

    def case(name: str, field: str, why: str, **changes) -> None:
        bad(name, kind, field, why, npz_with(valid, **changes))

    return case


def packet_with(data: bytes, fix_crc: bool = True, **fields) -> bytes:
    b = bytearray(data)
    offsets = {
        "magic": (0, "4s"),
        "version": (4, "<H"),
        "flags": (6, "<H"),
        "n": (20, "<H"),
        "m": (22, "<H"),
        "point0x": (44, "<f"),
    }
    for k, val in fields.items():
        off, fmt = offsets[k]
        struct.pack_into(fmt, b, off, val)
    if fix_crc:
        struct.pack_into("<I", b, len(b) - 4, zlib.crc32(bytes(b[:-4])))
    return bytes(b)


def make_invalid(v: dict) -> None:
    # ---- scheme
    d = jload("scheme_tiny6.json")
    d["name"] = "Tiny Six"
    bad("scheme_bad_name.json", "scheme", "name", "name has upper case and a space", d)
    d = jload("scheme_tiny6.json")
    d["lines"][0]["points"][1] = 6
    bad("scheme_line_index.json", "scheme", "lines[0].points", "line point index 6 of a 6-point scheme", d)
    d = jload("scheme_tiny6.json")
    d["points"][2]["ibug68"] = [36, 68]
    bad("scheme_ibug68_range.json", "scheme", "points[2].ibug68", "iBUG-68 index 68 is out of 0..67", d)
    d = jload("scheme_tiny6.json")
    d["points"][4]["group"] = "nose"
    bad("scheme_group.json", "scheme", "points[4].group", "group not among groups", d)
    d = jload("scheme_tiny6.json")
    d["format"] = "mimic.points"
    bad("scheme_wrong_format.json", "scheme", "format", "format name of another file kind", d)

    # ---- points
    d = jload("points_paper38.json")
    d["points"] = d["points"][:37]
    bad("points_count.json", "points", "points", "37 points for the 38-point scheme", d)
    d = jload("points_paper38.json")
    d["points"][3] = [101.5, None]
    bad("points_half_null.json", "points", "points[3]", "only one coordinate null", d)
    d = jload("points_paper38.json")
    d["version"] = 2
    bad("points_version.json", "points", "version", "version 2", d)
    d = jload("points_paper38.json")
    d["scheme"] = "paper39"
    bad("points_unknown_scheme.json", "points", "scheme", "no built-in scheme paper39", d)
    text = (VALID / "points_paper38.json").read_text()
    bad("points_truncated.json", "points", "(file)", "file cut in half: not valid JSON", text[: len(text) // 2])
    bad(
        "points_scheme_mismatch.json",
        "points",
        "scheme",
        "paper38 points read where ibug68 is expected",
        jload("points_paper38.json"),
        scheme="ibug68",
    )

    # ---- pts
    lines = (VALID / "face68.pts").read_text().splitlines()
    bad(
        "pts_missing_line.pts",
        "pts",
        "points[67]",
        "n_points 68 but 67 point lines: '}' where point 67 should be",
        joined(lines[:-2] + lines[-1:]),
    )
    bad("pts_bad_number.pts", "pts", "points[5]", "a coordinate that is not a number", with_line(lines, 8, "12.5 abc"))
    bad("pts_nan.pts", "pts", "points[2]", "NaN coordinate", with_line(lines, 5, "nan 17"))
    bad("pts_version.pts", "pts", "version", "version 2", with_line(lines, 0, "version: 2"))

    # ---- ljson
    d = jload("face38.ljson")
    d["version"] = 3
    bad("ljson_version.ljson", "ljson", "version", "menpo version 3", d)
    d = jload("face38.ljson")
    d["landmarks"]["points"][0] = [1.0, 2.0, 3.0]
    bad("ljson_point_dims.ljson", "ljson", "landmarks.points", "a 3D point", d)

    # ---- enrollment
    enr_npz = npz_cases("enrollment", "enrollment_tiny6.npz")
    enr_npz(
        "enrollment_wrong_format.npz",
        "format",
        "format name of the expression model",
        format=C.u0("mimic.expression_model"),
    )
    arrs = npz_arrays("enrollment_tiny6.npz")
    enr_npz(
        "enrollment_jets_dtype.npz",
        "jets",
        "jets complex128 instead of complex64",
        jets=arrs["jets"].astype(np.complex128),
    )
    enr_npz("enrollment_points_shape.npz", "points", "points (2, 5, 2) for 6 points", points=arrs["points"][:, :5])
    j = arrs["jets"].copy()
    j[1, 4] = 0
    enr_npz("enrollment_zero_jet.npz", "jets", "a jet with zero norm", jets=j)
    enr_npz("enrollment_jet_scale.npz", "jet_scale", "jet_scale 0", jet_scale=np.array([1.0, 0.0]))
    enr_npz("enrollment_scheme_name.npz", "scheme", "scheme says paper38, scheme_json is tiny6", scheme=C.u0("paper38"))
    raw = (VALID / "enrollment_tiny6.npz").read_bytes()
    bad("enrollment_truncated.npz", "enrollment", "(file)", "archive cut in half", raw[: len(raw) // 2])
    enr_npz("enrollment_version_float.npz", "version", "version is a float64 array", version=np.array(1.0))

    # ---- samples
    d = jload("samples_paper38.json")
    d["samples"][1]["status"] = "maybe"
    bad("samples_status.json", "samples", "samples[1].status", "unknown status", d)
    d = jload("samples_paper38.json")
    d["samples"][2]["id"] = d["samples"][0]["id"]
    bad("samples_duplicate_id.json", "samples", "samples[2].id", "id used twice", d)
    d = jload("samples_paper38.json")
    d["samples"][0]["points"].pop()
    bad("samples_point_count.json", "samples", "samples[0].points", "37 points", d)
    d = jload("samples_paper38.json")
    d["samples"][1]["points"][12] = [float("nan"), 5.0]
    bad("samples_nan.json", "samples", "samples[1].points[12]", "a NaN token (not JSON, but some writers emit it)", d)
    d = jload("samples_paper38.json")
    d["samples"][0]["source"] = {"video": "a.webm", "frame": -1}
    bad("samples_negative_frame.json", "samples", "samples[0].source.frame", "frame -1", d)
    bad(
        "samples_scheme_mismatch.json",
        "samples",
        "scheme",
        "paper38 samples read where ibug68 is expected",
        jload("samples_paper38.json"),
        scheme="ibug68",
    )

    # ---- expression model
    model_npz = npz_cases("model", "model_tiny6.npz")
    arrs = npz_arrays("model_tiny6.npz")
    model_npz(
        "model_eigenvalues_shape.npz", "eigenvalues", "1 eigenvalue for m = 2", eigenvalues=arrs["eigenvalues"][:1]
    )
    ee = arrs["eigen_expressions"].copy()
    ee[1] = (ee[0] + ee[1]) / np.sqrt(2)
    model_npz("model_not_orthogonal.npz", "eigen_expressions", "modes 0 and 1 are not orthogonal", eigen_expressions=ee)
    ee = arrs["eigen_expressions"].copy()
    ee[0] *= 2
    model_npz("model_not_unit.npz", "eigen_expressions", "mode 0 has norm 2", eigen_expressions=ee)
    ev = arrs["eigenvalues"][::-1].copy()
    ea = arrs["eigenvalues_all"].copy()
    ea[:2] = ev
    model_npz("model_increasing.npz", "eigenvalues", "eigenvalues increase", eigenvalues=ev, eigenvalues_all=ea)
    model_npz("model_variance.npz", "variance_explained", "variance_explained 1.5", variance_explained=np.array(1.5))
    mean = arrs["mean"].copy()
    mean[5, 1] = np.nan
    model_npz("model_nan_mean.npz", "mean", "NaN in the mean", mean=mean)
    model_npz("model_version.npz", "version", "version 2", version=np.array(2, dtype=np.int64))
    model_npz("model_missing_weights.npz", "weights", "no weights array", weights=None)
    model_npz(
        "model_pickled.npz",
        "weights",
        "weights is a pickled object array",
        weights=np.array([{"w": 1}, None], dtype=object),
    )
    bad(
        "model_scheme_mismatch.npz",
        "model",
        "scheme",
        "tiny6 model read where paper38 is expected",
        (VALID / "model_tiny6.npz").read_bytes(),
        scheme="paper38",
    )
    bad("model_not_npz.npz", "model", "(file)", "a JSON file named .npz", (VALID / "samples_paper38.json").read_bytes())

    # ---- landmark map
    map_npz = npz_cases("landmark_map", "landmark_map_tiny6.npz")
    arrs = npz_arrays("landmark_map_tiny6.npz")
    w = arrs["weights"].copy()
    w[2, 2] = 0.4
    map_npz("landmark_map_weights_sum.npz", "weights[2]", "row 2 of weights sums to 0.9", weights=w)
    ix = arrs["indices"].copy()
    ix[4, 1] = 10
    map_npz("landmark_map_index_range.npz", "indices[4][1]", "vertex index 10 of a 10-vertex source", indices=ix)
    map_npz(
        "landmark_map_shape_mismatch.npz", "weights", "weights (6, 2) for indices (6, 3)", weights=np.full((6, 2), 0.5)
    )
    map_refined = npz_cases("landmark_map", "landmark_map_refined_tiny6.npz")
    map_refined(
        "landmark_map_refine_cell.npz", "refine_cell", "a cell of 3 in a patch of side 4", refine_cell=np.array(3)
    )
    map_refined(
        "landmark_map_refine_no_mean.npz", "mean_points", "refine_weights without mean_points", mean_points=None
    )
    map_refined(
        "landmark_map_refine_weights_shape.npz",
        "refine_weights",
        "refine_weights (48, 10) for 6 points",
        refine_weights=np.zeros((48, 10), np.float32),
    )
    map_npz(
        "landmark_map_wrong_format.npz",
        "format",
        "format name of the expression model",
        format=C.u0("mimic.expression_model"),
    )

    # ---- character
    d = jload("character_2d.json")
    d["strokes"][0]["points"][2] = 6
    bad("character_stroke_index.json", "character", "strokes[0].points", "landmark index 6 of 6", d)
    d = jload("character_2d.json")
    d["sketches"].pop()
    bad("character_sketch_count.json", "character", "sketches", "4 sketches for m = 2 (needs 5)", d)
    d = jload("character_2d.json")
    d["sketches"][4]["slot"] = "+1"
    bad("character_duplicate_slot.json", "character", "sketches[4].slot", "slot +1 twice, +2 missing", d)
    d = jload("character_2d.json")
    d["strokes"][1]["color"] = "red"
    bad("character_color.json", "character", "strokes[1].color", "colour is not #rrggbb", d)
    d = jload("character_3d.json")
    d["mesh"] = None
    bad("character_3d_no_mesh.json", "character", "mesh", "dims 3 without a mesh", d)
    d = jload("character_2d.json")
    d["model"]["eigenvalues"] = d["model"]["eigenvalues"][:1]
    bad("character_eigenvalue_count.json", "character", "model.eigenvalues", "1 eigenvalue for m = 2", d)
    d = jload("character_2d.json")
    d["sketches"][0]["landmarks"][1] = [80.0, 60.0, 0.0]
    bad("character_landmark_dims.json", "character", "sketches[0].landmarks", "a 3D landmark in a 2D character", d)
    d = jload("character_2d.json")
    d["canvas"]["width"] = float("inf")
    bad("character_infinite.json", "character", "canvas.width", "an Infinity token", d)
    d = jload("character_2d.json")
    d["imitation"]["sigma"][1] = -1.0
    bad("character_negative_sigma.json", "character", "imitation.sigma", "sigma < 0", d)
    d = jload("character_edited.json")
    d["sketches"][1]["edited"] = "yes"
    bad("character_edited_type.json", "character", "sketches[1].edited", "edited is not a bool", d)
    for i, landmark, name, why in (
        (1, "tail", "unknown", "a tie of a landmark the character does not have"),
        (2, "eye_r", "twice", "landmark eye_r tied twice"),
    ):
        d = jload("character_edited.json")
        d["correspondence"]["pairs"][i][0] = landmark
        bad(f"character_correspondence_{name}.json", "character", f"correspondence.pairs[{i}][0]", why, d)
    d = jload("character_edited.json")
    d["correspondence"]["pairs"][0] = ["eye_r", "eye_r_outer", "x"]
    bad("character_correspondence_pair.json", "character", "correspondence.pairs[0]", "a pair of three names", d)
    d = jload("character_edited.json")
    d["correspondence"] = {"ties": []}
    bad("character_correspondence_no_pairs.json", "character", "correspondence.pairs", "no pairs key", d)

    # ---- track
    text = (VALID / "track_paper38.csv").read_text()
    tl = text.splitlines()
    bad(
        "track_wrong_format.csv",
        "track",
        "format",
        "format=mimic.points in the first line",
        text.replace("format=mimic.track", "format=mimic.points", 1),
    )
    bad("track_version.csv", "track", "version", "version=2", text.replace("version=1", "version=2", 1))
    bad("track_empty_in_success.csv", "track", "x_2", "an empty x_2 in a success = 1 row", with_cell(tl, 3, 4 + 2, ""))
    bad("track_nan.csv", "track", "y_0", "a nan cell", with_cell(tl, 2, 4 + 38, "nan"))
    hdr = tl[1].split(",")
    k = hdr.index("e_3")
    drop = lambda line: ",".join(c for j, c in enumerate(line.split(",")) if j != k)  # noqa: E731
    bad("track_missing_e.csv", "track", "e_3", "m=3 but no e_3 column", joined(tl[:1] + [drop(l) for l in tl[1:]]))
    rows = tl[2:]
    rows[1], rows[2] = rows[2], rows[1]
    bad("track_frame_order.csv", "track", "frame", "frames 0, 2, 1", joined(tl[:2] + rows))
    bad("track_confidence.csv", "track", "confidence", "confidence 1.5", with_cell(tl, 2, 2, "1.5"))
    bad("track_missing_n.csv", "track", "n", "no n= in the first line", text.replace(" n=38", "", 1))

    # ---- packet
    raw = (VALID / "packet_38x10.bin").read_bytes()
    b = bytearray(raw)
    b[100] ^= 0x40
    bad("packet_crc.bin", "packet", "crc", "one payload byte flipped, CRC not updated", bytes(b))
    bad("packet_truncated.bin", "packet", "length", "last 10 bytes missing", raw[:-10])
    bad("packet_magic.bin", "packet", "magic", "magic MIMD", packet_with(raw, magic=b"MIMD"))
    bad("packet_version.bin", "packet", "version", "version 2", packet_with(raw, version=2))
    bad("packet_flags.bin", "packet", "flags", "flag bit 2 set", packet_with(raw, flags=7))
    bad("packet_nan.bin", "packet", "points", "x_0 is NaN", packet_with(raw, point0x=float("nan")))
    empty = struct.pack("<4sHHIdHHf4f", b"MIMC", 1, 0, 0, 0.0, 0, 0, 0.0, 0, 0, 0, 0)
    bad(
        "packet_no_points.bin",
        "packet",
        "n",
        "n = 0 (valid length and CRC)",
        empty + struct.pack("<I", zlib.crc32(empty)),
    )

    # ---- ref68
    text = (VALID / "small.ref68.csv").read_text()
    rl = text.splitlines()
    bad("ref68_header.csv", "ref68", "header", "header stops at y66", with_line(rl, 0, rl[0].rsplit(",", 1)[0]))
    bad("ref68_empty_when_found.csv", "ref68", "x5", "found = 1 with an empty x5", with_cell(rl, 1, 2 + 10, ""))
    bad("ref68_found.csv", "ref68", "found", "found = 2", with_cell(rl, 3, 1, "2"))


def main() -> None:
    for d in (VALID, INVALID):
        shutil.rmtree(d, ignore_errors=True)
        d.mkdir(parents=True)
    v = make_valid()
    make_invalid(v)
    (INVALID / "MANIFEST.json").write_text(json.dumps(MANIFEST, indent=1) + "\n")
    print(f"{len(list(VALID.iterdir()))} valid, {len(MANIFEST)} invalid vectors in {HERE}")


if __name__ == "__main__":
    main()
