//! Enroll mode driven through its `ui` by egui_kittest: clicks, drags, keys,
//! undo, pre-fill (Auto, eyes, face box), save and reload, autosave recovery,
//! bad files.

mod support;

use egui::{Key, Modifiers, PointerButton};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_annotator::enroll::{EnrollMode, EnrollOptions};
use mimic_formats::{Enrollment, Points, Scheme};
use mimic_tracker::synthetic::FacePose;
use support::*;

/// A session with the defaults (Auto on opening) on an image file.
fn open_image(image: &std::path::Path, out: &std::path::Path) -> EnrollMode {
    let frame = mimic_annotator::io::load_frame(image, None).unwrap();
    EnrollMode::new(
        Scheme::paper38(),
        image.to_path_buf(),
        None,
        out.to_path_buf(),
        frame,
    )
}

/// A session with the defaults on the synthetic image without a face.
fn open_no_face(dir: &std::path::Path) -> EnrollMode {
    let img = dir.join("wall.png");
    save_png(&img, &no_face_frame());
    open_image(&img, dir)
}

fn near(a: [f64; 2], b: [f64; 2], tol: f64) -> bool {
    (a[0] - b[0]).abs() <= tol && (a[1] - b[1]).abs() <= tol
}

#[test]
fn clicks_place_points_in_order_then_drag_undo_redo_nudge_save_reload() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = enroll_mode(dir.path());
    let mut h = enroll_harness(m);
    let geom = h.state().last_geom.unwrap();
    // Left click places the next point; right click (landmarker.io) too, even on
    // top of a placed point (the inner lips coincide when the mouth is closed).
    for (i, p) in truth.iter().enumerate() {
        let button = if i < 20 {
            PointerButton::Primary
        } else {
            PointerButton::Secondary
        };
        click(&mut h, geom.to_screen(*p), button);
        assert_eq!(
            h.state().placed_count(),
            i + 1,
            "click {i}: {}",
            h.state().status.text
        );
    }
    let tol = 1.0 / geom.scale as f64 + 0.01;
    {
        let st = h.state();
        assert_eq!(st.placed_count(), 38, "status: {}", st.status.text);
        for (i, p) in truth.iter().enumerate() {
            assert!(
                near(st.doc.points[i].unwrap(), *p, tol),
                "point {i}: {:?} vs {:?}",
                st.doc.points[i],
                p
            );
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
    assert!(
        (moved[0] - truth[nose][0] - 12.0 / geom.scale as f64).abs() < tol,
        "{moved:?}"
    );
    assert_eq!(h.state().selected, Some(nose));

    // Undo, redo.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert!(near(h.state().doc.points[nose].unwrap(), truth[nose], tol));
    key(&mut h, Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    assert!(near(h.state().doc.points[nose].unwrap(), moved, 1e-9));

    // Arrow nudges the selected point by one pixel, shift by ten.
    key(&mut h, Modifiers::NONE, Key::ArrowLeft);
    assert!(near(
        h.state().doc.points[nose].unwrap(),
        [moved[0] - 1.0, moved[1]],
        1e-9
    ));
    key(&mut h, Modifiers::SHIFT, Key::ArrowUp);
    assert!(near(
        h.state().doc.points[nose].unwrap(),
        [moved[0] - 1.0, moved[1] - 10.0],
        1e-9
    ));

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
    assert!(near(
        pts2.points[3].unwrap(),
        st.doc.points[3].unwrap(),
        1e-6
    ));
    let e = Enrollment::read(st.enrollment_path(), Some(&Scheme::paper38())).unwrap();
    assert_eq!(e.views.len(), 1);
    assert_eq!(e.views[0].jets.len(), 38);
    for (a, b) in e.views[0].points.iter().zip(pts.placed().unwrap()) {
        assert!(near(*a, b, 1e-9));
    }

    // A new session on the same image starts from the saved points.
    let doc = st.doc.clone();
    let (m2, _) = enroll_mode(dir.path());
    for (a, b) in m2.doc.points.iter().zip(&doc.points) {
        assert!(near(a.unwrap(), b.unwrap(), 1e-9));
    }
    assert!(m2.restore_offer.is_none());
}

#[test]
fn click_on_a_point_selects_it_and_delete_removes_it() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = enroll_mode(dir.path());
    let mut h = enroll_harness(m);
    let geom = h.state().last_geom.unwrap();
    for p in &truth[..3] {
        click(&mut h, geom.to_screen(*p), PointerButton::Primary);
    }
    assert_eq!(h.state().placed_count(), 3);
    click(&mut h, geom.to_screen(truth[1]), PointerButton::Primary);
    assert_eq!(h.state().selected, Some(1));
    assert_eq!(
        h.state().placed_count(),
        3,
        "a click on a point selects, it does not place"
    );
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
    assert!(
        st.status.text.contains("no enrollment yet"),
        "{}",
        st.status.text
    );
}

#[test]
fn prefill_from_two_eye_clicks_and_from_a_face_box() {
    let dir = tempfile::tempdir().unwrap();
    let (m, truth) = enroll_mode(dir.path());
    let mut h = enroll_harness(m);
    let geom = h.state().last_geom.unwrap();
    let scheme = Scheme::paper38();
    let (r, l) = mimic_annotator::enroll::eye_centres(&scheme, &truth).unwrap();
    let eye_px = (r[0] - l[0]).hypot(r[1] - l[1]);
    key(&mut h, Modifiers::NONE, Key::E);
    click(&mut h, geom.to_screen(l), PointerButton::Primary);
    click(&mut h, geom.to_screen(r), PointerButton::Primary);
    let st = h.state();
    assert_eq!(st.placed_count(), 38, "{}", st.status.text);
    // The mean shape (the default model's, of real people) lands with its eye
    // centres on the clicks; the rest is near the synthetic face.
    let placed: Vec<[f64; 2]> = st.doc.points.iter().map(|p| p.unwrap()).collect();
    let (pr, pl) = mimic_annotator::enroll::eye_centres(&scheme, &placed).unwrap();
    let tol = 1.0 / geom.scale as f64 + 0.01;
    assert!(
        near(pr, r, tol) && near(pl, l, tol),
        "eye centres {pr:?} {pl:?} vs clicks {r:?} {l:?}"
    );
    let err = placed
        .iter()
        .zip(&truth)
        .map(|(p, t)| (p[0] - t[0]).hypot(p[1] - t[1]))
        .fold(0.0, f64::max);
    assert!(
        err < 0.35 * eye_px,
        "pre-filled shape off by {err:.2} px (eye distance {eye_px:.1} px)"
    );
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
    let err = st
        .doc
        .points
        .iter()
        .zip(&truth)
        .map(|(p, t)| ((p.unwrap()[0] - t[0]).powi(2) + (p.unwrap()[1] - t[1]).powi(2)).sqrt())
        .fold(0.0, f64::max);
    assert!(
        err < 0.35 * eye_px,
        "box pre-fill off by {err:.2} px (eye distance {eye_px:.1} px)"
    );
}

#[test]
fn autosave_is_offered_back_after_a_crash() {
    let dir = tempfile::tempdir().unwrap();
    let (mut m, truth) = enroll_mode(dir.path());
    for p in &truth[..5] {
        m.place_next(*p);
    }
    let doc = m.doc.clone();
    drop(m); // a crash: nothing saved
    let (m2, _) = enroll_mode(dir.path());
    assert_eq!(m2.restore_offer.as_ref(), Some(&doc));
    let mut h = enroll_harness(m2);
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
    let (mut m, truth) = enroll_mode(dir.path());
    for p in &truth {
        m.place_next(*p);
    }
    for (name, p) in [
        ("bg", [40.0, 128.0]),
        ("forehead", [128.0, 50.0]),
        ("cheek", [95.0, 150.0]),
        ("corner", [8.0, 8.0]),
    ] {
        let mut pts = m.doc.points.clone();
        pts[0] = Some(p);
        eprintln!(
            "{name}: {:?}",
            mimic_annotator::enroll::distinctiveness(
                &mimic_tracker::image::GrayImage::from_rgb8(256, 256, &m.frame.rgb),
                &pts
            )[0]
        );
    }
    let d = m.update_distinctiveness().to_vec();
    eprintln!(
        "distinctiveness: {:?}",
        d.iter()
            .map(|v| format!("{:.3}", v.unwrap()))
            .collect::<Vec<_>>()
    );
    // The eye corners and mouth corners are distinctive.
    for i in [13, 15, 18, 20, 28, 32] {
        assert!(
            d[i].unwrap() >= mimic_annotator::enroll::flat_limit(&d),
            "point {i}: {:?}",
            d[i]
        );
    }
    // Move a point onto the flat background, far from the face.
    for (name, p) in [
        ("bg", [40.0, 128.0]),
        ("forehead", [128.0, 50.0]),
        ("cheek", [95.0, 150.0]),
        ("corner", [8.0, 8.0]),
    ] {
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
    let (m, _) = enroll_mode(dir.path());
    assert!(m.status.error);
    assert!(
        m.status.text.contains("face.points.json"),
        "{}",
        m.status.text
    );
    assert_eq!(m.placed_count(), 0);
    // A broken autosave is set aside, not restored.
    std::fs::write(
        dir.path().join(mimic_annotator::editing::AUTOSAVE_NAME),
        b"{not json",
    )
    .unwrap();
    let (m, _) = enroll_mode(dir.path());
    assert!(m.restore_offer.is_none());
    assert!(
        m.status.error && m.status.text.contains("unreadable autosave"),
        "{}",
        m.status.text
    );
}

#[test]
fn help_panel_lists_the_shortcuts() {
    let dir = tempfile::tempdir().unwrap();
    let (m, _) = enroll_mode(dir.path());
    let mut h = enroll_harness(m);
    key(&mut h, Modifiers::NONE, Key::F1);
    h.run();
    assert!(h.state().help_open);
    let _ = h.get_by_label("ctrl+z / ctrl+shift+z");
    snapshot(&mut h, "enroll_help");
}

#[test]
fn default_mean_shape_is_the_default_models_and_upright() {
    let scheme = Scheme::paper38();
    let mean = mimic_annotator::enroll::scheme_mean(&scheme)
        .expect("assets/default/model.npz gives paper38's mean");
    assert_eq!(mean.len(), 38);
    let (r, l) = mimic_annotator::enroll::eye_centres(&scheme, &mean).unwrap();
    let chin = mean[scheme.index_of("chin").unwrap()];
    assert!(
        r[0] < l[0],
        "subject's right eye on the image left: {r:?} {l:?}"
    );
    assert!(
        chin[1] > r[1] && chin[1] > l[1],
        "y down: chin {chin:?} below the eyes"
    );
    // iBUG-68 has its own default model; a scheme without one is converted from it.
    let ibug = mimic_annotator::enroll::scheme_mean(&Scheme::ibug68()).unwrap();
    assert_eq!(ibug.len(), 68);
}

#[test]
fn auto_on_an_image_without_a_face_says_so_and_leaves_the_clicking() {
    let dir = tempfile::tempdir().unwrap();
    let m = open_no_face(dir.path());
    assert_eq!(m.placed_count(), 0);
    assert!(m.status.error, "{}", m.status.text);
    assert!(m.status.text.contains("no face found"), "{}", m.status.text);
    assert!(
        m.status.text.contains("click the 38 points"),
        "{}",
        m.status.text
    );
    assert!(!m.history.can_undo(), "nothing placed, nothing to undo");
    assert!(!m.autosave.path.exists());
    // The Auto button says it again, and changes nothing.
    let mut h = enroll_harness(m);
    h.state_mut().status.info("");
    h.get_by_label("Auto").click();
    h.run();
    assert!(
        h.state().status.text.contains("no face found"),
        "{}",
        h.state().status.text
    );
    assert_eq!(h.state().placed_count(), 0);
    assert!(!h.state().history.can_undo());
    // Clicking works as before.
    let geom = h.state().last_geom.unwrap();
    click(
        &mut h,
        geom.to_screen([100.0, 100.0]),
        PointerButton::Primary,
    );
    assert_eq!(h.state().placed_count(), 1);
}

#[test]
fn auto_without_the_fit_files_says_so() {
    let dir = tempfile::tempdir().unwrap();
    let (frame, _) = face(&Scheme::paper38(), FacePose::default(), 3);
    let img = dir.path().join("face.png");
    save_png(&img, &frame);
    let missing = dir.path().join("no-such-map.npz");
    let options = EnrollOptions {
        auto: true,
        fit_map: Some(missing),
    };
    let mut m = EnrollMode::with_options(
        Scheme::paper38(),
        img,
        None,
        dir.path().to_path_buf(),
        frame,
        options,
    );
    assert_eq!(m.placed_count(), 0);
    assert!(m.status.error, "{}", m.status.text);
    assert!(
        m.status.text.contains("Auto unavailable") && m.status.text.contains("no-such-map.npz"),
        "{}",
        m.status.text
    );
    assert!(!m.auto_prefill());
    assert!(
        m.status.text.contains("no-such-map.npz"),
        "{}",
        m.status.text
    );
}

#[test]
fn auto_never_replaces_autosaved_or_saved_points() {
    let dir = tempfile::tempdir().unwrap();
    // Unsaved clicks, then a crash.
    let mut m = open_no_face(dir.path());
    m.place_next([50.0, 60.0]);
    m.place_next([70.0, 60.0]);
    let doc = m.doc.clone();
    drop(m);
    let m2 = open_no_face(dir.path());
    assert_eq!(m2.restore_offer.as_ref(), Some(&doc));
    assert_eq!(m2.placed_count(), 0);
    assert!(
        !m2.status.text.starts_with("Auto") && !m2.status.text.contains("no face"),
        "Auto waits for the answer: {}",
        m2.status.text
    );
    let mut h = enroll_harness(m2);
    h.get_by_label("Restore").click();
    h.run();
    assert_eq!(h.state().doc, doc);
    // Saved points are read back, and Auto leaves them.
    key(&mut h, Modifiers::COMMAND, Key::S);
    let m3 = open_no_face(dir.path());
    assert_eq!(m3.doc, doc);
    assert!(
        m3.status.text.contains("read the saved points"),
        "{}",
        m3.status.text
    );
    assert!(!m3.history.can_undo());
}

/// Mean distance between two shapes over the outer-eye-corner distance of `b`.
fn nme(scheme: &Scheme, a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let (r, l) = (
        scheme.index_of("eye_r_outer").unwrap(),
        scheme.index_of("eye_l_outer").unwrap(),
    );
    let d = (b[r][0] - b[l][0]).hypot(b[r][1] - b[l][1]);
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .sum::<f64>()
        / a.len() as f64
        / d
}

#[test]
fn auto_prefills_a_real_face_on_opening_undo_redo_and_the_button() {
    let Some(lenna) = shared_still("lenna.png") else {
        return;
    };
    let dir = tempfile::tempdir().unwrap();
    let scheme = Scheme::paper38();
    let truth68 = Points::read_pts(lenna.with_extension("pts"), Some(&Scheme::ibug68()))
        .unwrap()
        .placed()
        .unwrap();
    let truth = scheme.from_ibug68(&truth68).unwrap();
    let m = open_image(&lenna, dir.path());
    assert!(!m.status.error, "{}", m.status.text);
    assert!(m.status.text.starts_with("Auto:"), "{}", m.status.text);
    assert_eq!(m.placed_count(), 38, "{}", m.status.text);
    let auto: Vec<[f64; 2]> = m.doc.points.iter().map(|p| p.unwrap()).collect();
    let e = nme(&scheme, &auto, &truth);
    eprintln!("Auto on lenna: NME {e:.4} (outer eye corners)");
    assert!(e < 0.08, "Auto's points off the annotation: NME {e:.3}");
    assert!(m.dirty, "not saved yet");
    assert!(
        !m.autosave.path.exists(),
        "Auto on opening is not the user's work to autosave"
    );
    let mut h = enroll_harness(m);
    // One undo takes the whole pre-fill back; redo puts it again.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert_eq!(h.state().placed_count(), 0);
    key(&mut h, Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    assert_eq!(h.state().placed_count(), 38);
    // Drag one point that is off; the Auto button (or a) places the fit again,
    // as one more undoable edit.
    let geom = h.state().last_geom.unwrap();
    let nose = scheme.index_of("nose_tip").unwrap();
    let from = geom.to_screen(auto[nose]);
    drag(&mut h, from, from + egui::vec2(15.0, 0.0));
    let moved = h.state().doc.points[nose].unwrap();
    assert!(moved[0] > auto[nose][0] + 5.0, "{moved:?}");
    assert!(
        h.state().autosave.path.exists(),
        "the user's drag is autosaved"
    );
    h.get_by_label("Auto").click();
    h.run();
    assert!(near(h.state().doc.points[nose].unwrap(), auto[nose], 1e-6));
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert!(near(h.state().doc.points[nose].unwrap(), moved, 1e-9));
    // A crash now: the next session offers the drag back instead of a new Auto.
    let doc = h.state().doc.clone();
    drop(h);
    let m2 = open_image(&lenna, dir.path());
    let offer = m2.restore_offer.as_ref().expect("the autosave is offered");
    assert!(
        offer
            .points
            .iter()
            .zip(&doc.points)
            .all(|(a, b)| near(a.unwrap(), b.unwrap(), 1e-9)),
        "{offer:?}"
    );
    assert_eq!(m2.placed_count(), 0, "Auto waits for the answer");
    // Discarding the autosave starts as a fresh image does: with Auto.
    let mut h = enroll_harness(m2);
    h.get_by_label("Discard").click();
    h.run();
    assert_eq!(h.state().placed_count(), 38, "{}", h.state().status.text);
    assert!(!h.state().autosave.path.exists());
}

#[test]
fn outputs_go_to_the_working_folder_by_default_and_where_the_field_says() {
    let dir = tempfile::tempdir().unwrap();
    let data = dir.path().join("data");
    std::fs::create_dir_all(&data).unwrap();
    let scheme = Scheme::paper38();
    let (frame, truth) = face(&scheme, FacePose::default(), 3);
    let img = data.join("face.png");
    save_png(&img, &frame);
    // The default: the working folder, not the image's (a data folder).
    let cwd = std::env::current_dir().unwrap();
    // The mode autosaves into its folder, here the crate's: leave nothing behind.
    let _tidy = RemoveNewAutosaves::of(&cwd);
    let out = mimic_annotator::enroll::default_out_dir(&img);
    assert_eq!(out, cwd);
    let options = EnrollOptions {
        auto: false,
        ..EnrollOptions::default()
    };
    let m = EnrollMode::with_options(scheme, img, None, out, frame, options);
    assert_eq!(m.points_path().parent(), Some(cwd.as_path()));
    assert_eq!(m.enrollment_path().parent(), Some(cwd.as_path()));
    let mut h = enroll_harness(m);
    // The folder is in plain sight in the toolbar, and editable there.
    let shown = cwd.display().to_string();
    // (The field and its text run both carry the value; the field comes first.)
    let field = |h: &Harness<'static, EnrollMode>| {
        let f = h
            .query_all_by_value(&shown)
            .next()
            .expect("the Save into field");
        f.rect()
    };
    let r = field(&h);
    click(&mut h, r.center(), PointerButton::Primary);
    key(&mut h, Modifiers::COMMAND, Key::A);
    let chosen = dir.path().join("mine");
    h.event(egui::Event::Text(chosen.display().to_string()));
    h.step();
    h.run();
    assert_eq!(h.state().out_dir, chosen);
    h.state_mut()
        .edit(|d| d.points = truth.iter().map(|p| Some(*p)).collect());
    h.run();
    h.get_by_label("Save*").click();
    h.run();
    let st = h.state();
    assert!(!st.status.error, "{}", st.status.text);
    for f in ["face.points.json", "face.enrollment.npz"] {
        assert!(chosen.join(f).is_file(), "{f} not in the chosen folder");
        assert!(!data.join(f).exists(), "{f} written beside the image");
        assert!(!cwd.join(f).exists(), "{f} written into the working folder");
    }
}

/// Removes, when dropped, the autosave files that appeared in a folder since it
/// was made (a test that must use the working folder leaves none there, pass or fail).
struct RemoveNewAutosaves {
    dir: std::path::PathBuf,
    before: Vec<std::path::PathBuf>,
}

impl RemoveNewAutosaves {
    fn of(dir: &std::path::Path) -> Self {
        Self {
            dir: dir.to_path_buf(),
            before: Self::autosaves(dir),
        }
    }
    fn autosaves(dir: &std::path::Path) -> Vec<std::path::PathBuf> {
        std::fs::read_dir(dir)
            .map(|r| {
                r.filter_map(|e| e.ok().map(|e| e.path()))
                    .filter(|p| {
                        p.file_name()
                            .and_then(|n| n.to_str())
                            .is_some_and(|n| n.starts_with(".annotator-autosave"))
                    })
                    .collect()
            })
            .unwrap_or_default()
    }
}

impl Drop for RemoveNewAutosaves {
    fn drop(&mut self) {
        for p in Self::autosaves(&self.dir) {
            if !self.before.contains(&p) {
                let _ = std::fs::remove_file(p);
            }
        }
    }
}
