"""Cross-language round trip of every shared valid vector (formats/testdata/valid).

For every vector V:

1. Rust reads and rewrites it: ``mimic-formats convert V R``; Python's ``read(R)``
   must equal Python's ``read(V)`` (floats within 1e-6 relative, float32 1e-5).
2. Python rewrites it to P; ``mimic-formats check P --same-as V`` (Rust reads
   both and compares) must exit 0.

The Rust binary is built with ``cargo build -q -p mimic-formats`` when needed
(into ``$CARGO_TARGET_DIR`` when that is set, as cargo does); the test is
skipped only when cargo is absent.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import mimic_formats as mf
import pytest

REPO = Path(__file__).resolve().parents[1]
VALID = REPO / "formats" / "testdata" / "valid"
BINARY = (REPO / os.environ.get("CARGO_TARGET_DIR", "target")) / "debug" / "mimic-formats"  # an absolute dir wins
VECTORS = sorted(p for p in VALID.iterdir() if p.is_file())


@pytest.fixture(scope="module")
def rust_binary() -> Path:
    cargo = shutil.which("cargo") or (
        str(Path.home() / ".cargo/bin/cargo") if (Path.home() / ".cargo/bin/cargo").exists() else None
    )
    if cargo is None:
        pytest.skip("cargo is not installed: the Rust side of the round trip cannot be built")
    # Always ask cargo: it is quick when nothing changed, and a stale binary would test old code.
    r = subprocess.run(
        [cargo, "build", "-q", "-p", "mimic-formats"], cwd=REPO, capture_output=True, text=True, timeout=1800
    )
    assert r.returncode == 0, f"cargo build -p mimic-formats failed:\n{r.stderr[-4000:]}"
    assert BINARY.exists(), f"cargo built, but {BINARY} is missing"
    return BINARY


def _run(binary: Path, *args) -> subprocess.CompletedProcess:
    return subprocess.run([str(binary), *map(str, args)], capture_output=True, text=True, timeout=120)


@pytest.mark.parametrize("vector", VECTORS, ids=lambda p: p.name)
def test_rust_rewrites_python_reads_the_same(rust_binary, vector, tmp_path):
    kind, original = mf.read_any(vector)
    out = tmp_path / vector.name  # same name: same extension, and a track's scheme path still resolves
    if kind == "track" and original.scheme not in mf.BUILTIN_SCHEMES:
        shutil.copy(VALID / original.scheme, tmp_path)
    r = _run(rust_binary, "convert", vector, out)
    assert r.returncode == 0, f"Rust convert {vector.name} failed: {r.stderr.strip()}"
    try:
        kind2, rewritten = mf.read_any(out, kind)
    except mf.FormatError as exc:
        pytest.fail(f"Python cannot read Rust's rewrite of {vector.name}: {exc}")
    diff = mf.first_difference(original, rewritten)
    assert diff is None, f"Rust's rewrite of {vector.name} differs in field '{diff}'"


@pytest.mark.parametrize("vector", VECTORS, ids=lambda p: p.name)
def test_python_rewrites_rust_reads_the_same(rust_binary, vector, tmp_path):
    kind, obj = mf.read_any(vector)
    out = tmp_path / vector.name
    if kind == "track" and obj.scheme not in mf.BUILTIN_SCHEMES:
        shutil.copy(VALID / obj.scheme, tmp_path)
    mf.write_any(out, kind, obj)
    r = _run(rust_binary, "check", out, "--same-as", vector)
    assert r.returncode == 0, f"Rust: Python's rewrite of {vector.name} is not the same: {r.stderr.strip()}"
    assert r.stdout.strip(), "check printed no summary"
