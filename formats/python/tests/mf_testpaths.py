"""Shared paths for the mimic_formats tests (a plain module: conftest names clash across test folders)."""

import json
from pathlib import Path

REPO = Path(__file__).resolve().parents[3]
TESTDATA = REPO / "formats" / "testdata"
VALID = TESTDATA / "valid"
INVALID = TESTDATA / "invalid"
SHARED_DATA = REPO.parent / "shared" / "data"


def valid_files():
    return sorted(p for p in VALID.iterdir() if p.is_file())


def manifest():
    return json.loads((INVALID / "MANIFEST.json").read_text())
