//! Enroll mode driven through its `ui` by egui_kittest: clicks, drags, keys,
//! undo, pre-fill, save and reload, autosave recovery, bad files.

mod support;

use egui::{Key, Modifiers, PointerButton};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_annotator::enroll::EnrollMode;
use mimic_formats::{Enrollment, Points, Scheme};
use mimic_tracker::synthetic::FacePose;
use support::*;

fn new_mode(dir: &std::path::Path) -> (EnrollMode, Vec<[f64; 2]>) {
    let scheme = Scheme::paper38();
    let (frame, truth) = face(&scheme, FacePose::default(), 3);
    let img = dir.join("face.png");
    save_png(&img, &frame);
    (EnrollMode::new(scheme, img, None, dir.to_path_buf(), frame), truth)
}

fn harness(m: EnrollMode) -> Harness<'static, EnrollMode> {
    let mut h = Harness::builder().with_size([1100.0, 700.0]).build_ui_state(|ui, m: &mut EnrollMode| m.ui(ui), m);
    h.run();
    h
}

fn near(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

#[test]
fn clicks_place_points_in_order_then_drag_undo_redo_nudge_save_reload() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = new_mode(dir.path());
    let mut h = harness(m);
    let geom = h.state().last_geom.unwrap();
    // Left click places the next point; right click (landmarker.io) too, even on
    // top of a placed point (the inner lips coincide when the mouth is closed).
    for (i, p) in truth.iter().enumerate() {
        let button = if i < 20 { PointerButton::Primary } else { PointerButton::Secondary };
        click(&mut h, geom.to_screen(*p), button);
        assert_eq!(h.state().placed_count(), i + 1, "click {i}: {}", h.state().status.text);
    }
    let tol = 1.0 / geom.scale as f64 + 0.01;
    {
        let st = h.state();
        assert_eq!(st.placed_count(), 38, "status: {}", st.status.text);
        for (i, p) in truth.iter().enumerate() {
            assert!(near(st.doc.points[i].unwrap(), *p, tol), "point {i}: {:?} vs {:?}", st.doc.points[i], p);
        }
        assert!(st.next_index().is_none());
        assert!(st.autosave.path.exists(), "autosave after each edit");
    }
    snapshot(&mut h, "enroll_placed");

    // Drag the nose tip 12 screen points to the right.
    let nose = 24;
    let from = geom.to_screen(truth[nose]);
    drag(&mut h, from, from + egui::vec2(12.0, 0.0));
    let moved = h.state().doc.points[nose].unwrap();
    assert!((moved[0] - truth[nose][0] - 12.0 / geom.scale as f64).abs() < tol, "{moved:?}");
    assert_eq!(h.state().selected, Some(nose));

    // Undo, redo.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert!(near(h.state().doc.points[nose].unwrap(), truth[nose], tol));
    key(&mut h, Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    assert!(near(h.state().doc.points[nose].unwrap(), moved, 1e-9));

    // Arrow nudges the selected point by one pixel, shift by ten.
    key(&mut h, Modifiers::NONE, Key::ArrowLeft);
    assert!(near(h.state().doc.points[nose].unwrap(), [moved[0] - 1.0, moved[1]], 1e-9));
    key(&mut h, Modifiers::SHIFT, Key::ArrowUp);
    assert!(near(h.state().doc.points[nose].unwrap(), [moved[0] - 1.0, moved[1] - 10.0], 1e-9));

    // j / k select the next / previous point; n toggles the names.
    key(&mut h, Modifiers::NONE, Key::J);
    assert_eq!(h.state().selected, Some(nose + 1));
    key(&mut h, Modifiers::NONE, Key::K);
    assert_eq!(h.state().selected, Some(nose));
    key(&mut h, Modifiers::NONE, Key::N);
    assert!(h.state().show_names);

    // Save with ctrl+s; points and enrollment are there and read back.
    h.state_mut().write_pts = true;
    key(&mut h, Modifiers::COMMAND, Key::S);
    let st = h.state();
    assert!(!st.status.error, "{}", st.status.text);
    assert!(!st.dirty);
    assert!(!st.autosave.path.exists(), "autosave removed after a save");
    let pts = Points::read(st.points_path(), Some(&Scheme::paper38())).unwrap();
    for (a, b) in pts.points.iter().zip(&st.doc.points) {
        assert!(near(a.unwrap(), b.unwrap(), 1e-9));
    }
    assert_eq!(pts.image.as_ref().unwrap().path, "face.png");
    let pts2 = Points::read_pts(st.pts_path(), Some(&Scheme::paper38())).unwrap();
    assert!(near(pts2.points[3].unwrap(), st.doc.points[3].unwrap(), 1e-6));
    let e = Enrollment::read(st.enrollment_path(), Some(&Scheme::paper38())).unwrap();
    assert_eq!(e.views.len(), 1);
    assert_eq!(e.views[0].jets.len(), 38);
    for (a, b) in e.views[0].points.iter().zip(pts.placed().unwrap()) {
        assert!(near(*a, b, 1e-9));
    }

    // A new session on the same image starts from the saved points.
    let doc = st.doc.clone();
    let (m2, _) = new_mode(dir.path());
    for (a, b) in m2.doc.points.iter().zip(&doc.points) {
        assert!(near(a.unwrap(), b.unwrap(), 1e-9));
    }
    assert!(m2.restore_offer.is_none());
}

#[test]
fn click_on_a_point_selects_it_and_delete_removes_it() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = new_mode(dir.path());
    let mut h = harness(m);
    let geom = h.state().last_geom.unwrap();
    for p in &truth[..3] {
        click(&mut h, geom.to_screen(*p), PointerButton::Primary);
    }
    assert_eq!(h.state().placed_count(), 3);
    click(&mut h, geom.to_screen(truth[1]), PointerButton::Primary);
    assert_eq!(h.state().selected, Some(1));
    assert_eq!(h.state().placed_count(), 3, "a click on a point selects, it does not place");
    key(&mut h, Modifiers::NONE, Key::Delete);
    assert!(h.state().doc.points[1].is_none());
    // The next click places the removed point again.
    assert_eq!(h.state().next_index(), Some(1));
    click(&mut h, geom.to_screen(truth[1]), PointerButton::Primary);
    assert!(h.state().doc.points[1].is_some());
    assert_eq!(h.state().next_index(), Some(3));
    // Saving with points missing writes the points and says why there is no enrollment.
    key(&mut h, Modifiers::COMMAND, Key::S);
    let st = h.state();
    assert!(st.points_path().exists());
    assert!(!st.enrollment_path().exists());
    assert!(st.status.text.contains("no enrollment yet"), "{}", st.status.text);
}

#[test]
fn prefill_from_two_eye_clicks_and_from_a_face_box() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = new_mode(dir.path());
    let mut h = harness(m);
    let geom = h.state().last_geom.unwrap();
    let scheme = Scheme::paper38();
    let (r, l) = mimic_annotator::enroll::eye_centres(&scheme, &truth).unwrap();
    key(&mut h, Modifiers::NONE, Key::E);
    click(&mut h, geom.to_screen(l), PointerButton::Primary);
    click(&mut h, geom.to_screen(r), PointerButton::Primary);
    let st = h.state();
    assert_eq!(st.placed_count(), 38, "{}", st.status.text);
    let err = st.doc.points.iter().zip(&truth).map(|(p, t)| ((p.unwrap()[0] - t[0]).powi(2) + (p.unwrap()[1] - t[1]).powi(2)).sqrt()).fold(0.0, f64::max);
    assert!(err < 2.0, "pre-filled shape off by {err:.2} px");
    // One undo takes the whole pre-fill back.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert_eq!(h.state().placed_count(), 0);

    // Face box: drag from the top-left to the bottom-right of the face.
    key(&mut h, Modifiers::NONE, Key::B);
    let x0 = truth.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let x1 = truth.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let y0 = truth.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let y1 = truth.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    drag(&mut h, geom.to_screen([x0, y0]), geom.to_screen([x1, y1]));
    let st = h.state();
    assert_eq!(st.placed_count(), 38, "{}", st.status.text);
    let err = st.doc.points.iter().zip(&truth).map(|(p, t)| ((p.unwrap()[0] - t[0]).powi(2) + (p.unwrap()[1] - t[1]).powi(2)).sqrt()).fold(0.0, f64::max);
    assert!(err < 3.0, "box pre-fill off by {err:.2} px");
}

#[test]
fn autosave_is_offered_back_after_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let (mut m, truth) = new_mode(dir.path());
    for p in &truth[..5] {
        m.place_next(*p);
    }
    let doc = m.doc.clone();
    drop(m); // a crash: nothing saved
    let (m2, _) = new_mode(dir.path());
    assert_eq!(m2.restore_offer.as_ref(), Some(&doc));
    let mut h = harness(m2);
    // The prompt is shown; restore it through its button.
    h.get_by_label("Restore").click();
    h.run();
    assert_eq!(h.state().doc, doc);
    assert!(h.state().restore_offer.is_none());
    // Undo goes back to the state before the restore.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert_eq!(h.state().placed_count(), 0);
}

#[test]
fn jet_check_flags_a_point_on_a_flat_patch() {
    let dir = tempfile::tempdir().unwrap();
    let (mut m, truth) = new_mode(dir.path());
    for p in &truth {
        m.place_next(*p);
    }
    for (name, p) in [("bg", [40.0, 128.0]), ("forehead", [128.0, 50.0]), ("cheek", [95.0, 150.0]), ("corner", [8.0, 8.0])] {
        let mut pts = m.doc.points.clone();
        pts[0] = Some(p);
        eprintln!("{name}: {:?}", mimic_annotator::enroll::distinctiveness(&mimic_tracker::image::GrayImage::from_rgb8(256, 256, &m.frame.rgb), &pts)[0]);
    }
    let d = m.update_distinctiveness().to_vec();
    eprintln!("distinctiveness: {:?}", d.iter().map(|v| format!("{:.3}", v.unwrap())).collect::<Vec<_>>());
    // The eye corners and mouth corners are distinctive.
    for i in [13, 15, 18, 20, 28, 32] {
        assert!(d[i].unwrap() >= mimic_annotator::enroll::flat_limit(&d), "point {i}: {:?}", d[i]);
    }
    // Move a point onto the flat background, far from the face.
    for (name, p) in [("bg", [40.0, 128.0]), ("forehead", [128.0, 50.0]), ("cheek", [95.0, 150.0]), ("corner", [8.0, 8.0])] {
        m.move_point(0, p);
        eprintln!("{name}: {:?}", m.update_distinctiveness()[0]);
    }
    m.move_point(0, [8.0, 8.0]);
    let flat = m.flat_points();
    assert!(flat.contains(&0), "flat: {flat:?}");
}

#[test]
fn a_bad_points_file_gives_a_message_not_a_panic() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("face.points.json"), b"{\"format\": \"mimic.points\", \"version\": 1, \"scheme\": \"paper38\", \"points\": [[1, 2]]}").unwrap();
    let (m, _) = new_mode(dir.path());
    assert!(m.status.error);
    assert!(m.status.text.contains("face.points.json"), "{}", m.status.text);
    assert_eq!(m.placed_count(), 0);
    // A broken autosave is set aside, not restored.
    std::fs::write(dir.path().join(mimic_annotator::common::AUTOSAVE_NAME), b"{not json").unwrap();
    let (m, _) = new_mode(dir.path());
    assert!(m.restore_offer.is_none());
    assert!(m.status.error && m.status.text.contains("unreadable autosave"), "{}", m.status.text);
}

#[test]
fn help_panel_lists_the_shortcuts() {
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = new_mode(dir.path());
    let mut h = harness(m);
    key(&mut h, Modifiers::NONE, Key::F1);
    h.run();
    assert!(h.state().help_open);
    let _ = h.get_by_label("ctrl+z / ctrl+shift+z");
    snapshot(&mut h, "enroll_help");
}
