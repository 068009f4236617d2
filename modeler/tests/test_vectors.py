"""The modeler's per-frame math against the tracker's, to 1e-9.

`formats/testdata/math/per_frame.json` was computed by the tracker (the source
of truth for per-frame math; `tracker/tests/math_vectors.rs` regenerates it).
The modeler needs the same math for model building and reports (the report's
projections, the character's imitation block, previews), so it must give the
same numbers.
"""

import json
from pathlib import Path

import numpy as np
import pytest

from modeler import (
    ExpressionModel,
    align_to_model,
    build_character,
    character_shape,
    clamp,
    fit,
    project,
    reconstruct,
)

VECTORS = Path(__file__).resolve().parents[2] / "formats" / "testdata" / "math" / "per_frame.json"
TOL = 1e-9


@pytest.fixture(scope="module")
def vectors():
    return json.loads(VECTORS.read_text())


@pytest.fixture(scope="module")
def model(vectors):
    m = vectors["model"]
    lam = np.array(m["eigenvalues"])
    return ExpressionModel(
        mean=np.array(m["mean"]),
        eigen_expressions=np.array(m["eigen_expressions"]),
        eigenvalues=lam,
        eigenvalues_all=lam,
        weights=np.array(m["weights"]),
        sample_count=len(lam) + 1,
    )


def close(got, want, what):
    got, want = np.asarray(got, dtype=np.float64), np.asarray(want, dtype=np.float64)
    assert got.shape == want.shape, f"{what}: shape {got.shape}, want {want.shape}"
    err = float(np.max(np.abs(got - want))) if got.size else 0.0
    assert err < TOL, f"{what}: off by {err:.3g}"


def test_the_vectors_clamp_at_least_one_case(vectors):
    cases = vectors["adjustment"]
    assert len(cases) >= 3
    assert any(c["e"] != c["e_clamped"] for c in cases)


def test_alignment_projection_clamp_reconstruction(vectors, model):
    for k, c in enumerate(vectors["adjustment"]):
        aligned, t = align_to_model(c["shape"], model)
        a = c["alignment"]
        close(t, [a["s"], a["theta"], a["tx"], a["ty"]], f"case {k} alignment")
        close(aligned, c["aligned"], f"case {k} aligned")
        e = project(aligned, model)
        close(e, c["e"], f"case {k} e")
        ec = clamp(e, model.eigenvalues)
        close(ec, c["e_clamped"], f"case {k} clamped e")
        close(reconstruct(ec, model), c["reconstruction"], f"case {k} reconstruction")
        e_fit, adjusted = fit(c["shape"], model)
        close(e_fit, c["e_clamped"], f"case {k} fit e")
        close(adjusted, c["adjusted"], f"case {k} inverse-aligned")


@pytest.mark.parametrize("kind", ["symmetric", "asymmetric"])
def test_imitation_model_from_sketches(vectors, kind):
    ch = vectors["character"]
    im = build_character(ch["x0"], ch["x_plus"], ch["x_minus"], asymmetric=kind == "asymmetric")
    want = ch[kind]
    close(im.mean, want["mean"], f"{kind} mean")
    close(im.modes, want["modes"], f"{kind} modes")
    close(im.sigma, want["sigma"], f"{kind} sigma")
    if kind == "asymmetric":
        close(im.modes_negative, want["modes_negative"], "modes_negative")
        close(im.sigma_negative, want["sigma_negative"], "sigma_negative")
    else:
        assert im.modes_negative is None and "modes_negative" not in want


@pytest.mark.parametrize("kind", ["symmetric", "asymmetric"])
def test_character_shape_for_e(vectors, kind):
    ch = vectors["character"]
    im = ch[kind]
    args = [ch["face_eigenvalues"], im["mean"], im["modes"], im["sigma"]]
    if kind == "asymmetric":
        args += [im["modes_negative"], im["sigma_negative"]]
    for k, s in enumerate(ch["shapes"]):
        close(character_shape(s["e"], *args), s[kind], f"{kind} shape {k}")
