"""The glTF head fixture of the Rust reader's cross-check (formats/testdata/gltf):
head.json must be what today's `modeler character3d head.glb` writes, so that
tracker/tests/gltf_character.rs, which holds the Rust-made imitation of head.glb
to it (1e-6), compares against the modeler as it is. Regenerate both with
`.venv/bin/python formats/testdata/gltf/make_head.py`.
"""

from pathlib import Path

import mimic_formats as mf
import numpy as np

from modeler.cli import main

REPO = Path(__file__).resolve().parents[1]
GLTF = REPO / "formats" / "testdata" / "gltf"


def test_the_committed_json_is_what_the_modeler_makes_of_the_glb(tmp_path, capsys):
    out = tmp_path / "head.json"
    rc = main(
        [
            "character3d",
            str(GLTF / "head.glb"),
            "--model",
            str(REPO / "assets" / "default" / "model.npz"),
            "-o",
            str(out),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    new, old = mf.read_character(out), mf.read_character(GLTF / "head.json")
    assert np.array_equal(np.asarray(new.mesh), np.asarray(old.mesh))
    for a, b in zip(new.sketches, old.sketches):
        assert a.slot == b.slot
        np.testing.assert_allclose(a.landmarks, b.landmarks, atol=1e-12)
    np.testing.assert_allclose(new.imitation.mean, old.imitation.mean, atol=1e-12)
    np.testing.assert_allclose(new.imitation.modes, old.imitation.modes, atol=1e-12)
    np.testing.assert_allclose(new.imitation.sigma, old.imitation.sigma, atol=1e-12)
