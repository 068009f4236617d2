//! Curate and sketch modes driven through their `ui` by egui_kittest.

mod support;

use egui::{Key, Modifiers, PointerButton};
use egui_kittest::Harness;
use mimic_annotator::curate::CurateMode;
use mimic_annotator::sketch::SketchMode;
use mimic_formats::{Character, SampleSet, SampleStatus, Scheme, Track};
use mimic_tracker::synthetic::FacePose;
use support::*;

/// A folder of 12 synthetic frames (the mouth opens, then smiles) and their track.
fn synthetic_video(
    dir: &std::path::Path,
) -> (std::path::PathBuf, std::path::PathBuf, Vec<Vec<[f64; 2]>>) {
    synthetic_video_with(dir, 0, None)
}

/// The same, with `m` expression columns and the first line naming `model`;
/// frames 4 and 9 have low confidence.
fn synthetic_video_with(
    dir: &std::path::Path,
    m: usize,
    model: Option<&str>,
) -> (std::path::PathBuf, std::path::PathBuf, Vec<Vec<[f64; 2]>>) {
    let pose = |i: u64| FacePose {
        mouth_open: if i < 6 { i as f64 * 0.03 } else { 0.0 },
        smile: if i >= 6 { (i - 6) as f64 * 0.02 } else { 0.0 },
        ..Default::default()
    };
    let row = |i: u64| (if i == 4 || i == 9 { 0.3 } else { 0.9 }, true);
    video_and_track(dir, 12, m, model, pose, row)
}

#[test]
fn curate_scrub_accept_correct_reject_undo_suggest_save() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, truth) = synthetic_video(dir.path());
    let mut m = CurateMode::open(video.clone(), track.clone(), None, None, None).unwrap();
    m.wait_frame().unwrap();
    let mut h = Harness::builder()
        .with_size([1200.0, 800.0])
        .build_ui_state(|ui, m: &mut CurateMode| m.ui(ui), m);
    h.run();
    // j steps, l jumps to the next low-confidence frame.
    key(&mut h, Modifiers::NONE, Key::J);
    assert_eq!(h.state().current, 1);
    key(&mut h, Modifiers::NONE, Key::L);
    assert_eq!(h.state().frame_number(), 4);
    // Accept frame 4 as it is.
    key(&mut h, Modifiers::NONE, Key::A);
    assert_eq!(
        h.state().sample_at(4).unwrap().status,
        SampleStatus::Accepted
    );
    // Next low frame: 9. Drag a point, then accept: corrected.
    key(&mut h, Modifiers::NONE, Key::L);
    assert_eq!(h.state().frame_number(), 9);
    h.state_mut().wait_frame().unwrap();
    h.run();
    let geom = h.state().last_geom.unwrap();
    let from = geom.to_screen(truth[9][24]);
    drag(&mut h, from, from + egui::vec2(0.0, 15.0));
    let moved = h.state().shown_points(9).unwrap()[24];
    assert!(moved[1] > truth[9][24][1] + 3.0, "{moved:?}");
    key(&mut h, Modifiers::NONE, Key::A);
    let s = h.state().sample_at(9).unwrap().clone();
    assert_eq!(s.status, SampleStatus::Corrected);
    assert_eq!(s.points[24], moved);
    // Reject frame 10; undo the rejection.
    key(&mut h, Modifiers::NONE, Key::J);
    key(&mut h, Modifiers::NONE, Key::R);
    assert_eq!(
        h.state().sample_at(10).unwrap().status,
        SampleStatus::Rejected
    );
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert!(h.state().sample_at(10).is_none());
    // Diverse frames: not the ones already sampled, and spread over the sequence.
    h.state_mut().low_threshold = 0.2;
    let sug = h.state_mut().suggest(3);
    assert_eq!(sug.len(), 3);
    let frames: Vec<u64> = sug.iter().map(|&i| h.state().track.rows[i].frame).collect();
    assert!(!frames.contains(&4) && !frames.contains(&9), "{frames:?}");
    assert!(
        frames.contains(&5) || frames.contains(&11) || frames.contains(&0),
        "extremes first: {frames:?}"
    );
    h.run();
    snapshot(&mut h, "curate");
    // Save and read back.
    key(&mut h, Modifiers::COMMAND, Key::S);
    assert!(!h.state().status.error, "{}", h.state().status.text);
    let set = SampleSet::read(&h.state().samples_path, Some(&Scheme::paper38())).unwrap();
    assert_eq!(set.samples.len(), 2);
    assert!(set
        .samples
        .iter()
        .any(|s| s.id == "frames#9" && s.status == SampleStatus::Corrected));
    // Reopening reads the samples back; no autosave is left to restore.
    let m2 = CurateMode::open(video, track, None, None, None).unwrap();
    assert_eq!(m2.doc.samples.len(), 2);
    assert!(m2.restore_offer.is_none());
}

#[test]
fn curate_recovers_unsaved_work_and_names_bad_files() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, _) = synthetic_video(dir.path());
    let mut m = CurateMode::open(video.clone(), track.clone(), None, None, None).unwrap();
    m.seek(3);
    m.accept();
    drop(m);
    let mut m2 = CurateMode::open(video.clone(), track.clone(), None, None, None).unwrap();
    assert!(m2.restore_offer.is_some());
    m2.restore(true);
    assert!(m2.sample_at(3).is_some());
    // A broken track gives a message naming the file.
    let bad = dir.path().join("bad.csv");
    std::fs::write(&bad, "frame,confidence\n0,1\n").unwrap();
    let err = CurateMode::open(video.clone(), bad, None, None, None)
        .err()
        .unwrap();
    assert!(err.contains("bad.csv"), "{err}");
}

/// Mean point distance, pixels.
fn mean_error(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .sum::<f64>()
        / a.len() as f64
}

/// Waits for a re-run to end.
fn finish_rerun(m: &mut CurateMode) {
    let t0 = std::time::Instant::now();
    while m.poll_rerun() {
        assert!(t0.elapsed().as_secs() < 180, "re-run too slow");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
}

#[test]
fn curate_rerun_without_an_enrollment_runs_the_fit() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, truth) = synthetic_video(dir.path());
    let mut m = CurateMode::open(video, track, None, None, None).unwrap();
    m.seek(8);
    // No enrollment: the tracker comes from the person-independent fit (the
    // person is learnt from the frame's points), through load_tracker.
    m.start_rerun().unwrap();
    assert!(
        m.status
            .text
            .contains("re-running the tracker from frame 8"),
        "{}",
        m.status.text
    );
    finish_rerun(&mut m);
    assert!(!m.status.error, "{}", m.status.text);
    assert!(
        m.status.text.contains("3 frames re-tracked"),
        "{}",
        m.status.text
    );
    assert!(m.track_dirty);
    for (i, (row, t)) in m.track.rows.iter().zip(&truth).enumerate().skip(9) {
        assert!(row.success, "frame {i} lost");
        let err = mean_error(&row.points, t);
        assert!(err < 4.0, "frame {i}: mean error {err:.2} px");
    }
}

#[test]
fn curate_rerun_uses_the_model_the_track_names() {
    let dir = tempfile::tempdir().unwrap();
    model_file(&dir.path().join("model.npz"));
    let (video, track, truth) = synthetic_video_with(dir.path(), 2, Some("model.npz"));
    let ep = enrollment_file(dir.path(), &video, &truth[0]);
    let mut m =
        CurateMode::open(video.clone(), track.clone(), None, Some(ep.clone()), None).unwrap();
    // The first line's model (beside the track), not "0 expression columns".
    assert!(
        matches!(m.rerun_model().unwrap(), mimic_tracker::load::ModelChoice::Path(p) if p.ends_with("model.npz"))
    );
    m.seek(9);
    m.start_rerun().unwrap();
    finish_rerun(&mut m);
    assert!(!m.status.error, "{}", m.status.text);
    assert_eq!(m.track.rows[11].expression.len(), 2);
    // Without the enrollment the person is learnt and e is from the model's mean:
    // a track whose first line says e is from the enrolled face is told so.
    let mut t = Track::read(&track, None).unwrap();
    t.header.e_origin = Some("enrolled".into());
    t.write(&track).unwrap();
    let mut m = CurateMode::open(video.clone(), track.clone(), None, None, None).unwrap();
    m.seek(10);
    m.start_rerun().unwrap();
    finish_rerun(&mut m);
    assert!(!m.status.error, "{}", m.status.text);
    assert!(
        m.status.text.contains("'enrolled' origin") && m.status.text.contains("--enrollment"),
        "{}",
        m.status.text
    );
    // A model the first line names but that is gone: the message says which, and what to do.
    std::fs::remove_file(dir.path().join("model.npz")).unwrap();
    let e = m.start_rerun().unwrap_err();
    assert!(e.contains("'model.npz'") && e.contains("--model"), "{e}");
    // A model of the wrong size (--model) is refused before anything runs.
    let (video2, track2, _) = synthetic_video_with(&dir.path().join("other"), 3, None);
    let other_model = model_file(&dir.path().join("other/model.npz"));
    let mut m = CurateMode::open(video2, track2, None, Some(ep), Some(other_model)).unwrap();
    let e = m.start_rerun().unwrap_err();
    assert!(
        e.contains("3 expression columns") && e.contains("gives 2"),
        "{e}"
    );
}

#[test]
fn curate_rerun_tracker_from_a_corrected_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (video, track, truth) = synthetic_video(dir.path());
    let ep = enrollment_file(dir.path(), &video, &truth[0]);
    let mut m = CurateMode::open(video, track.clone(), None, Some(ep), None).unwrap();
    m.seek(6);
    m.start_rerun().unwrap();
    finish_rerun(&mut m);
    assert!(!m.status.error, "{}", m.status.text);
    assert!(m.track_dirty);
    // The re-tracked frames are close to the truth.
    for (i, (row, t)) in m.track.rows.iter().zip(&truth).enumerate().skip(7) {
        let err = mean_error(&row.points, t);
        assert!(err < 4.0, "frame {i}: mean error {err:.2} px");
    }
    m.save().unwrap();
    let t = Track::read(&track, None).unwrap();
    assert_eq!(t.rows.len(), 12);
}

#[test]
fn sketch_landmarks_strokes_slots_preview_save_reload() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(&dir.path().join("model.npz"));
    let cdir = dir.path().join("cat");
    std::fs::create_dir_all(&cdir).unwrap();
    let m = SketchMode::open(cdir.clone(), model.clone(), Some("cat".into())).unwrap();
    assert_eq!(m.slots.len(), 5);
    let mut h = Harness::builder()
        .with_size([1200.0, 800.0])
        .build_ui_state(|ui, m: &mut SketchMode| m.ui(ui), m);
    h.run();
    let geom = h.state().last_geom.unwrap();
    // Landmark tool: three clicks place three landmarks in every sketch.
    let pts = [
        [150.0, 250.0],
        [256.0, 300.0],
        [362.0, 250.0],
        [256.0, 150.0],
    ];
    for p in &pts {
        click(&mut h, geom.to_screen(*p), PointerButton::Primary);
    }
    assert_eq!(h.state().doc.landmarks.len(), 4);
    assert!(h.state().doc.shapes.iter().all(|s| s.len() == 4));
    // Connect tool: click 0, 1, 2 and Enter: one open stroke.
    key(&mut h, Modifiers::NONE, Key::C);
    for p in &pts[..3] {
        click(&mut h, geom.to_screen(*p), PointerButton::Primary);
    }
    key(&mut h, Modifiers::NONE, Key::Enter);
    assert_eq!(h.state().doc.strokes.len(), 1, "{}", h.state().status.text);
    assert_eq!(h.state().doc.strokes[0].points, vec![0, 1, 2]);
    // Slot +1: move landmark 1 down (the mouth opens); the mean keeps it.
    key(&mut h, Modifiers::NONE, Key::P);
    key(&mut h, Modifiers::NONE, Key::J);
    assert_eq!(h.state().current, 1);
    let from = geom.to_screen(pts[1]);
    drag(&mut h, from, from + egui::vec2(0.0, 30.0));
    let moved = h.state().doc.shapes[1][1];
    assert!(moved[1] > 300.0 + 10.0, "{moved:?}");
    assert_eq!(h.state().doc.shapes[0][1], pts[1]);
    // Undo / redo of the move.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert_eq!(h.state().doc.shapes[1][1], pts[1]);
    key(&mut h, Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    assert_eq!(h.state().doc.shapes[1][1], moved);
    // Preview at e_1 = +3σ gives the +1 sketch (up to the alignment).
    let s1 = 0.1f64 * 3.0;
    h.state_mut().preview_e = vec![s1, 0.0];
    let u = h.state_mut().preview_shape().unwrap();
    assert!(u[1][1] - u[0][1] > (pts[1][1] - pts[0][1]) + 3.0, "{u:?}");
    h.run();
    snapshot(&mut h, "sketch");
    // Save, reload.
    key(&mut h, Modifiers::COMMAND, Key::S);
    assert!(!h.state().status.error, "{}", h.state().status.text);
    let c = Character::read(cdir.join("character.json")).unwrap();
    assert_eq!(c.sketches.len(), 5);
    assert_eq!(c.model.m, 2);
    let m2 = SketchMode::open(cdir.clone(), model.clone(), None).unwrap();
    assert_eq!(m2.doc, h.state().doc);
    assert!(m2.restore_offer.is_none());
}

#[test]
fn sketch_refuses_a_character_of_another_model() {
    let dir = tempfile::tempdir().unwrap();
    let model = model_file(&dir.path().join("model.npz"));
    let cdir = dir.path().join("c");
    std::fs::create_dir_all(&cdir).unwrap();
    let mut m = SketchMode::open(cdir.clone(), model.clone(), None).unwrap();
    m.add_landmark([1.0, 2.0]);
    m.add_landmark([3.0, 4.0]);
    let mut c = m.character();
    c.model.eigenvalues = vec![0.5, 0.2];
    c.write(cdir.join("character.json")).unwrap();
    let err = SketchMode::open(cdir, model, None).err().unwrap();
    assert!(err.contains("another model"), "{err}");
}
