//! Curate mode: every key press of a frame counts, the toolbar stays put,
//! the colour legend, and a re-run with only `--enrollment` takes the model
//! the track's first line names.

mod support;

use egui::{Key, Modifiers};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_annotator::curate::{Action, CurateMode};
use mimic_tracker::synthetic::FacePose;
use support::*;

/// `n` synthetic frames (the mouth opens a little) and their track, with `m`
/// expression columns and the first line naming `model`; every fifth frame
/// has low confidence, and frame 13 is lost.
fn video(
    dir: &std::path::Path,
    n: u64,
    m: usize,
    model: Option<&str>,
) -> (std::path::PathBuf, std::path::PathBuf, Vec<Vec<[f64; 2]>>) {
    let pose = |i: u64| FacePose {
        mouth_open: (i % 6) as f64 * 0.03,
        ..Default::default()
    };
    let row = |i: u64| (if i % 5 == 4 { 0.3 } else { 0.9 }, i != 13);
    video_and_track(dir, n, m, model, pose, row)
}

fn harness(m: CurateMode) -> Harness<'static, CurateMode> {
    let mut h = Harness::builder()
        .with_size([1280.0, 800.0])
        .build_ui_state(|ui, m: &mut CurateMode| m.ui(ui), m);
    h.run();
    h
}

/// `count` presses (down and up) of `key` queued, then one frame: the burst
/// a fast typist or the key repeat delivers between two frames.
fn burst(h: &mut Harness<'_, CurateMode>, key: Key, count: usize, repeat: bool) {
    // Straight into ONE frame's input: `Harness::event` queues events, and
    // `Harness::step` would then run a frame per queued event.
    push_presses(h.input_mut(), Modifiers::NONE, key, count, repeat);
    h.step();
}

#[test]
fn no_key_press_is_dropped_in_a_burst() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, _) = video(dir.path(), 30, 0, None);
    let mut h = harness(CurateMode::open(video, track, None, None, None).unwrap());
    burst(&mut h, Key::J, 20, false);
    assert_eq!(h.state().current, 20, "20 presses of j in one frame");
    burst(&mut h, Key::K, 7, false);
    assert_eq!(h.state().current, 13);
    // Held: the key repeat's presses (no releases between) scrub as fast.
    burst(&mut h, Key::ArrowRight, 9, true);
    assert_eq!(h.state().current, 22);
    // Presses of different keys in one frame apply in their order: three
    // frames on, accept, one back, reject.
    for k in [Key::J, Key::J, Key::J, Key::A, Key::K, Key::R] {
        h.key_press(k);
    }
    h.step();
    let m = h.state();
    assert_eq!(m.current, 24);
    assert!(m.sample_at(25).is_some_and(|s| s.status.is_used()));
    assert!(m.sample_at(24).is_some_and(|s| !s.status.is_used()));
    // Two undos in one frame undo both.
    for _ in 0..2 {
        h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    }
    h.step();
    assert!(h.state().sample_at(24).is_none() && h.state().sample_at(25).is_none());
}

#[test]
fn keys_map_with_exact_modifiers() {
    let none = Modifiers::NONE;
    assert_eq!(Action::of(Key::L, none), Some(Action::NextLow));
    assert_eq!(Action::of(Key::L, Modifiers::SHIFT), Some(Action::PrevLow));
    assert_eq!(Action::of(Key::J, Modifiers::SHIFT), None);
    assert_eq!(Action::of(Key::Z, Modifiers::COMMAND), Some(Action::Undo));
    assert_eq!(
        Action::of(Key::Z, Modifiers::COMMAND | Modifiers::SHIFT),
        Some(Action::Redo)
    );
    assert_eq!(Action::of(Key::J, Modifiers::COMMAND), None);
    assert_eq!(Action::of(Key::A, Modifiers::ALT), None);
}

#[test]
fn toolbar_buttons_stay_put_as_the_frame_label_widens() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, _) = video(dir.path(), 30, 0, None);
    let mut h = harness(CurateMode::open(video, track, None, None, None).unwrap());
    let at = |h: &Harness<'_, CurateMode>| {
        ["Prev", "Next", "Accept", "Save"].map(|b| h.get_by_label(b).rect().min.x)
    };
    let first = at(&h);
    let len0 = h.state().frame_label().chars().count();
    // Frame 0 -> 13 (two digits, and lost) -> 29 (two digits, low confidence).
    for to in [13, 29] {
        h.state_mut().seek(to);
        h.run();
        assert_eq!(at(&h), first, "frame {to}: the buttons moved");
        assert_eq!(h.state().frame_label().chars().count(), len0);
    }
    assert!(h.state().frame_label().contains("frame 29 (30/30)"));
}

#[test]
fn the_confidence_colours_have_a_legend() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, _) = video(dir.path(), 6, 0, None);
    let h = harness(CurateMode::open(video, track, None, None, None).unwrap());
    h.get_by_label("point colour: the tracker's confidence in the point");
    for name in ["0 (unsure)", "0.5", "1 (sure)"] {
        h.get_by_label(name);
    }
}

#[test]
fn rerun_with_only_an_enrollment_takes_the_model_the_first_line_names() {
    let dir = tempfile::tempdir().unwrap();
    // The tracker ran elsewhere: the first line names the model by a path that
    // resolves neither from here nor from the track's folder, but the model
    // travelled with the track.
    model_file(&dir.path().join("mine.npz"));
    let (video, track, truth) = video(dir.path(), 8, 2, Some("../../models/mine.npz"));
    let ep = enrollment_file(dir.path(), &video, &truth[0]);
    let m = CurateMode::open(video, track, None, Some(ep), None).unwrap();
    assert!(matches!(
        m.rerun_model().unwrap(),
        mimic_tracker::load::ModelChoice::Path(p) if p == dir.path().join("mine.npz")
    ));
    let mut h = harness(m);
    h.state_mut().seek(3);
    h.run();
    h.get_by_label("Re-run tracker from here").click();
    h.step();
    assert!(!h.state().status.error, "{}", h.state().status.text);
    assert!(h.state().rerun.is_some(), "{}", h.state().status.text);
    let t0 = std::time::Instant::now();
    while h.state_mut().poll_rerun() {
        assert!(t0.elapsed().as_secs() < 180, "re-run too slow");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    assert!(!h.state().status.error, "{}", h.state().status.text);
    assert!(h.state().track_dirty);
    assert!(h.state().track.rows[5].expression.len() == 2);
}
