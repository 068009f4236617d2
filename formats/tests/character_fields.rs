//! The optional character fields `sketches[i].edited` and `correspondence`
//! (SPEC.md, "character") on the shared vector both languages read
//! (`testdata/valid/character_edited.json`; Python:
//! `formats/python/tests/test_mf_character_fields.py` asserts the same).

use std::path::Path;

use mimic_formats::character::{Character, Correspondence, Slot};

fn edited_vector() -> Character {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata/valid/character_edited.json");
    Character::read(&p).unwrap_or_else(|e| panic!("{e}"))
}

#[test]
fn edited_flag_wins_and_without_it_a_slot_differing_from_the_mean_is_edited() {
    let c = edited_vector();
    let flags: Vec<(String, Option<bool>)> = c
        .sketches
        .iter()
        .map(|s| (s.slot.to_string(), s.edited))
        .collect();
    assert_eq!(
        flags,
        vec![
            ("mean".into(), None),
            ("+1".into(), None),
            ("-1".into(), Some(true)),
            ("+2".into(), Some(false)),
            ("-2".into(), None),
        ]
    );
    let edited: Vec<bool> = [
        Slot::Mean,
        Slot::Plus(1),
        Slot::Minus(1),
        Slot::Plus(2),
        Slot::Minus(2),
        Slot::Plus(3),
    ]
    .into_iter()
    .map(|s| c.is_edited(s))
    .collect();
    // -2 equals the mean up to float32 rounding: untouched. +3: no such slot.
    assert_eq!(edited, vec![false, true, true, false, false, false]);
}

#[test]
fn correspondence_reads_in_file_order() {
    let c = edited_vector();
    let pairs: Vec<(&str, &str)> = c
        .correspondence
        .as_ref()
        .expect("the vector has a correspondence")
        .pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    assert_eq!(
        pairs,
        vec![
            ("eye_r", "eye_r_outer"),
            ("eye_l", "eye_l_outer"),
            ("nose", "eyes_centre"),
            ("mouth_r", "mouth_r_corner"),
        ]
    );
}

#[test]
fn absent_fields_are_not_written_and_present_ones_round_trip() {
    let mut c = edited_vector();
    let text = String::from_utf8(c.to_bytes()).unwrap();
    assert_eq!(text.matches("\"edited\"").count(), 2, "{text}");
    assert!(text.contains("\"correspondence\""));
    assert_eq!(Character::from_bytes(text.as_bytes(), "x").unwrap(), c);

    for s in &mut c.sketches {
        s.edited = None;
    }
    c.correspondence = None;
    let text = String::from_utf8(c.to_bytes()).unwrap();
    assert!(!text.contains("edited"), "{text}");
    assert!(!text.contains("correspondence"), "{text}");
    assert_eq!(Character::from_bytes(text.as_bytes(), "x").unwrap(), c);
}

#[test]
fn null_fields_read_as_absent_and_an_empty_tie_list_is_kept() {
    let c = edited_vector();
    let mut v = c.to_value();
    v["sketches"][2]["edited"] = serde_json::Value::Null;
    v["correspondence"] = serde_json::Value::Null;
    let back = Character::from_bytes(&serde_json::to_vec(&v).unwrap(), "x").unwrap();
    assert_eq!(back.sketches[2].edited, None);
    assert_eq!(back.correspondence, None);

    v["correspondence"] = serde_json::json!({"pairs": []});
    let back = Character::from_bytes(&serde_json::to_vec(&v).unwrap(), "x").unwrap();
    assert_eq!(back.correspondence, Some(Correspondence::default()));
}
