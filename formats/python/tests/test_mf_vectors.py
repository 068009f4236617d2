"""Every shared vector: valid ones read, invalid ones fail naming file and field."""

from collections import Counter

import mimic_formats as mf
import pytest
from mf_testpaths import INVALID, VALID, manifest, valid_files

KIND_OF_VALID = {
    "scheme_tiny6.json": "scheme",
    "points_paper38.json": "points",
    "points_tiny6_embedded.json": "points",
    "face68.pts": "pts",
    "face38_crlf.pts": "pts",
    "face38.ljson": "ljson",
    "enrollment_tiny6.npz": "enrollment",
    "samples_paper38.json": "samples",
    "model_tiny6.npz": "model",
    "landmark_map_tiny6.npz": "landmark_map",
    "landmark_map_refined_tiny6.npz": "landmark_map",
    "character_2d.json": "character",
    "character_3d.json": "character",
    "character_edited.json": "character",
    "track_paper38.csv": "track",
    "track_tiny6_reordered.csv": "track",
    "packet_38x10.bin": "packet",
    "small.ref68.csv": "ref68",
}


@pytest.mark.parametrize("path", valid_files(), ids=lambda p: p.name)
def test_valid_vector_reads_and_kind_is_inferred(path):
    kind, obj = mf.read_any(path)
    assert kind == KIND_OF_VALID[path.name]
    # The explicit kind reads the same.
    assert mf.first_difference(obj, mf.read_any(path, kind)[1]) is None


def test_every_kind_has_a_valid_vector():
    assert set(KIND_OF_VALID.values()) == set(mf.KINDS)
    assert {p.name for p in valid_files()} == set(KIND_OF_VALID)


@pytest.mark.parametrize("entry", manifest(), ids=lambda e: e["file"])
def test_invalid_vector_names_file_and_field(entry):
    with pytest.raises(mf.FormatError) as info:
        mf.read_any(INVALID / entry["file"], entry["kind"], scheme=entry.get("scheme"))
    msg = str(info.value)
    assert entry["file"] in msg
    assert entry["field"] in msg, msg
    assert entry["field"] in info.value.field, (info.value.field, entry["field"])


def test_manifest_covers_every_kind_twice_and_every_file():
    entries = manifest()
    counts = Counter(e["kind"] for e in entries)
    assert all(counts[k] >= 2 for k in mf.KINDS), counts
    listed = {e["file"] for e in entries}
    on_disk = {p.name for p in INVALID.iterdir()} - {"MANIFEST.json"}
    assert listed == on_disk
    assert len(entries) >= 30
    for e in entries:
        assert set(e) <= {"file", "kind", "field", "why", "scheme"} and e["field"] and e["why"]


def test_vectors_are_small():
    for p in list(VALID.iterdir()) + list(INVALID.iterdir()):
        assert p.stat().st_size < 20_000, p


def test_points_vector_has_a_point_not_placed():
    p = mf.read_points(VALID / "points_paper38.json")
    assert p.placed.sum() == 37 and not p.placed[17]


def test_track_vector_has_a_lost_row_with_empty_cells():
    t = mf.read_track(VALID / "track_paper38.csv")
    assert t.success.tolist() == [True, True, False, True]
    assert t.e is not None and t.pose is not None and t.p is not None
    import numpy as np

    assert np.isnan(t.points[2]).all() and np.isnan(t.e[2]).all()
    assert (VALID / "track_paper38.csv").read_text().splitlines()[4].endswith(",0" + "," * (76 + 3 + 4 + 38))
