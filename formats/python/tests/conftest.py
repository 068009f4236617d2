"""Shared paths for the mimic_formats tests."""

import json
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[3]
TESTDATA = REPO / "formats" / "testdata"
VALID = TESTDATA / "valid"
INVALID = TESTDATA / "invalid"
SHARED_DATA = REPO.parent / "shared" / "data"


def valid_files():
    return sorted(p for p in VALID.iterdir() if p.is_file())


def manifest():
    return json.loads((INVALID / "MANIFEST.json").read_text())


@pytest.fixture
def tmp(tmp_path):
    return tmp_path
