//! The editing core's keys (`mimic_annotator::editing::take_commands`) in the
//! enroll and sketch modes: every key press of a frame applies, in order, key
//! repeats included (egui's `consume_key` reported a key once per frame, which
//! dropped fast presses of undo, redo and the navigation keys). Each burst is
//! one frame's input.

mod support;

use std::path::Path;

use egui::{Event, Key, Modifiers};
use egui_kittest::Harness;
use mimic_annotator::enroll::EnrollMode;
use mimic_annotator::sketch::SketchMode;
use support::*;

/// `count` presses (down and up; with `repeat`, the key repeat's presses with
/// no release between) of `key` with `modifiers` held, all in ONE frame: put
/// straight into the frame's input (`Harness::event` would queue them, and
/// `Harness::step` runs a frame per queued event).
fn burst<S>(h: &mut Harness<'_, S>, modifiers: Modifiers, key: Key, count: usize, repeat: bool) {
    let input = h.input_mut();
    input.events.push(Event::ModifiersChanged(modifiers));
    push_presses(input, modifiers, key, count, repeat);
    h.step();
    // Released with the next frame.
    h.input_mut()
        .events
        .push(Event::ModifiersChanged(Modifiers::NONE));
}

/// Enroll mode with the first 25 points of the synthetic face placed.
fn enroll_placed(dir: &Path) -> Harness<'static, EnrollMode> {
    let (mut m, truth) = enroll_mode(dir);
    for p in truth.iter().take(25) {
        m.place_next(*p);
    }
    enroll_harness(m)
}

/// Ctrl+shift (cmd+shift): with z, redo.
const REDO: Modifiers = Modifiers::COMMAND.plus(Modifiers::SHIFT);

/// The autosaved points (the autosave follows every undo and redo).
fn autosaved_points(m: &EnrollMode) -> usize {
    let v: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&m.autosave.path).unwrap()).unwrap();
    v["state"]["points"]
        .as_array()
        .unwrap()
        .iter()
        .filter(|p| !p[0].is_null())
        .count()
}

#[test]
fn enroll_applies_every_undo_redo_and_navigation_press_of_a_frame() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = enroll_placed(dir.path());
    assert_eq!(h.state().placed_count(), 25);
    burst(&mut h, Modifiers::COMMAND, Key::Z, 20, false);
    assert_eq!(h.state().placed_count(), 5, "20 undos in one frame");
    assert_eq!(autosaved_points(h.state()), 5);
    burst(&mut h, REDO, Key::Z, 20, false);
    assert_eq!(h.state().placed_count(), 25, "20 redos in one frame");
    assert_eq!(autosaved_points(h.state()), 25);
    // Held ctrl+z: the key repeat's presses undo as fast.
    burst(&mut h, Modifiers::COMMAND, Key::Z, 20, true);
    assert_eq!(h.state().placed_count(), 5);
    burst(&mut h, Modifiers::COMMAND, Key::Y, 20, false);
    assert_eq!(h.state().placed_count(), 25, "ctrl+y redoes too");
    // Navigation: from no selection, j selects point 0, then 19 more.
    h.state_mut().selected = None;
    h.step();
    burst(&mut h, Modifiers::NONE, Key::J, 20, false);
    assert_eq!(h.state().selected, Some(19), "20 presses of j in one frame");
    burst(&mut h, Modifiers::NONE, Key::K, 7, false);
    assert_eq!(h.state().selected, Some(12));
    // Held arrows nudge the selected point once per press (shift: 10 px).
    let p = h.state().doc.points[12].unwrap();
    burst(&mut h, Modifiers::NONE, Key::ArrowRight, 20, true);
    burst(&mut h, Modifiers::SHIFT, Key::ArrowDown, 3, false);
    let q = h.state().doc.points[12].unwrap();
    assert!((q[0] - (p[0] + 20.0)).abs() < 1e-9, "{p:?} -> {q:?}");
    assert!((q[1] - (p[1] + 30.0)).abs() < 1e-9, "{p:?} -> {q:?}");
    // Presses of different keys in one frame apply in their order: the 23
    // nudges undone, then one select step on.
    let input = h.input_mut();
    for (key, modifiers) in
        std::iter::repeat_n((Key::Z, Modifiers::COMMAND), 23).chain([(Key::J, Modifiers::NONE)])
    {
        input.events.push(key_event(key, modifiers, true, false));
    }
    h.step();
    assert_eq!(h.state().doc.points[12], Some(p));
    assert_eq!(h.state().selected, Some(13));
    assert_eq!(h.state().placed_count(), 25);
}

/// A new character in `dir` with `landmarks` in a row, nothing selected.
fn sketch_harness(dir: &Path, landmarks: usize) -> Harness<'static, SketchMode> {
    let model = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz");
    let mut m = SketchMode::open(dir.join("c.json"), model, None).unwrap();
    for i in 0..landmarks {
        m.add_landmark([10.0 + 5.0 * i as f64, 20.0]);
    }
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .build_ui_state(|ui, m: &mut SketchMode| m.ui(ui), m);
    h.run();
    h.state_mut().select(None);
    h.step();
    h
}

#[test]
fn sketch_applies_every_undo_and_slot_step_of_a_frame() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = sketch_harness(dir.path(), 22);
    let n = h.state().slots.len();
    burst(&mut h, Modifiers::NONE, Key::J, 20, false);
    assert_eq!(h.state().current, 20 % n, "20 presses of j in one frame");
    burst(&mut h, Modifiers::NONE, Key::K, 20, true);
    assert_eq!(h.state().current, 0, "20 held k back");
    burst(&mut h, Modifiers::COMMAND, Key::Z, 20, false);
    assert_eq!(h.state().doc.landmarks.len(), 2, "20 undos in one frame");
    burst(&mut h, REDO, Key::Z, 20, false);
    assert_eq!(h.state().doc.landmarks.len(), 22, "20 redos in one frame");
    assert!(h.state().dirty && h.state().autosave.path.exists());
}

#[test]
fn zoom_keys_apply_every_press_of_a_frame() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = enroll_placed(dir.path());
    let z0 = h.state().view.zoom;
    burst(&mut h, Modifiers::NONE, Key::Plus, 3, false);
    let z = h.state().view.zoom;
    assert!(
        (z / z0 - 1.25f32.powi(3)).abs() < 1e-3,
        "3 presses of + in one frame: zoom {z0} -> {z}"
    );
    burst(&mut h, Modifiers::NONE, Key::Minus, 2, true);
    let z2 = h.state().view.zoom;
    assert!((z2 / z - 0.64).abs() < 1e-3, "2 repeats of -: {z} -> {z2}");
    burst(&mut h, Modifiers::NONE, Key::Num0, 1, false);
    assert_eq!(h.state().view.zoom, 1.0, "0 fits");
}

#[test]
fn sketch_zoom_and_slot_keys_interleaved_in_one_frame_all_apply() {
    let dir = tempfile::tempdir().unwrap();
    let mut h = sketch_harness(dir.path(), 2);
    let n = h.state().slots.len();
    let (z0, c0) = (h.state().view.zoom, h.state().current);
    // + j + j ... : the mode's keys and the view's, five each, in one frame.
    let input = h.input_mut();
    for _ in 0..5 {
        for key in [Key::Plus, Key::J] {
            input
                .events
                .push(key_event(key, Modifiers::NONE, true, true));
        }
    }
    h.step();
    let z = h.state().view.zoom;
    assert!(
        (z / z0 - 1.25f32.powi(5)).abs() < 1e-3,
        "5 presses of + in one frame: zoom {z0} -> {z}"
    );
    assert_eq!(h.state().current, (c0 + 5) % n, "5 presses of j");
}
