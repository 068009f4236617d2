"""The optional character fields ``sketches[i].edited`` and ``correspondence``
on the shared vector both languages read (Rust: formats/tests/character_fields.rs
asserts the same)."""

import json

import mimic_formats as mf
import numpy as np
from mf_testpaths import VALID
from mimic_formats.character import character_from_dict

VECTOR = VALID / "character_edited.json"


def test_edited_flag_wins_and_without_it_a_slot_differing_from_the_mean_is_edited():
    c = mf.read_character(VECTOR)
    assert [(s.slot, s.edited) for s in c.sketches] == [
        ("mean", None),
        ("+1", None),
        ("-1", True),
        ("+2", False),
        ("-2", None),
    ]
    # -2 equals the mean up to float32 rounding: untouched. +3: no such slot.
    assert [c.is_edited(s) for s in ("mean", "+1", "-1", "+2", "-2", "+3")] == [False, True, True, False, False, False]


def test_correspondence_reads_in_file_order():
    c = mf.read_character(VECTOR)
    assert c.correspondence == [
        ("eye_r", "eye_r_outer"),
        ("eye_l", "eye_l_outer"),
        ("nose", "eyes_centre"),
        ("mouth_r", "mouth_r_corner"),
    ]


def test_absent_fields_are_not_written_and_present_ones_round_trip(tmp_path):
    c = mf.read_character(VECTOR)
    p = tmp_path / "c.json"
    mf.write_character(p, c)
    text = p.read_text()
    assert text.count('"edited"') == 2
    back = mf.read_character(p)
    assert back.correspondence == c.correspondence
    assert [s.edited for s in back.sketches] == [s.edited for s in c.sketches]

    for s in c.sketches:
        s.edited = None
    c.correspondence = None
    mf.write_character(p, c)
    text = p.read_text()
    assert "edited" not in text and "correspondence" not in text
    back = mf.read_character(p)
    assert back.correspondence is None and all(s.edited is None for s in back.sketches)


def test_null_fields_read_as_absent_and_an_empty_tie_list_is_kept(tmp_path):
    d = json.loads(VECTOR.read_text())
    d["sketches"][2]["edited"] = None
    d["correspondence"] = None
    c = character_from_dict(d)
    assert c.sketches[2].edited is None and c.correspondence is None
    d["correspondence"] = {"pairs": []}
    assert character_from_dict(d).correspondence == []


def test_a_float32_copy_of_the_mean_is_untouched_and_a_tenth_pixel_is_an_edit():
    c = mf.read_character(VECTOR)
    mean = c.sketch("mean").landmarks
    s = c.sketch("-2")
    s.landmarks = mean.astype(np.float32).astype(np.float64)
    assert not c.is_edited("-2")
    s.landmarks = mean.copy()
    s.landmarks[3, 1] += 0.1
    assert c.is_edited("-2")
