//! The sketch window's whole character loop, driven through its `ui` by
//! egui_kittest: open a file, draw, tie landmarks to face points, pre-fill
//! (untouched slots only, undoable), build, save, load the result as the viewer
//! does, and a layout that fits the window.

mod support;

use std::path::{Path, PathBuf};

use egui::{Key, Modifiers, PointerButton, Pos2};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_annotator::sketch::{panels, SketchMode, Tool};
use mimic_formats::{Character, ExpressionModel, Scheme, Slot};
use support::*;

fn default_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz")
}

/// True when the modeler runs here (it is part of the repository's setup).
fn modeler_runs() -> bool {
    let m = mimic_annotator::sketch::modeler::find_modeler();
    let ok = std::process::Command::new(&m.program)
        .args(&m.prefix)
        .arg("--help")
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!(
            "skipped: the modeler ({}) does not run here; scripts/setup installs it into .venv",
            m.program.display()
        );
    }
    ok
}

/// The face points a face-like character is drawn on (paper38 names), and its
/// strokes over them (indices into this list; closed or not).
const FACE_POINTS: &[&str] = &[
    "brow_r_outer",
    "brow_r_mid",
    "brow_r_inner",
    "brow_l_inner",
    "brow_l_mid",
    "brow_l_outer",
    "eye_r_outer",
    "eye_r_upper",
    "eye_r_inner",
    "eye_r_lower",
    "eye_l_inner",
    "eye_l_upper",
    "eye_l_outer",
    "eye_l_lower",
    "nose_bridge",
    "nose_tip",
    "nose_base",
    "mouth_r_corner",
    "lip_upper_r",
    "lip_upper_mid",
    "lip_upper_l",
    "mouth_l_corner",
    "lip_lower_l",
    "lip_lower_mid",
    "lip_lower_r",
    "contour_r1",
    "contour_r2",
    "contour_r3",
    "chin",
    "contour_l3",
    "contour_l2",
    "contour_l1",
];
const STROKES: &[(&[usize], bool)] = &[
    (&[0, 1, 2], false),
    (&[3, 4, 5], false),
    (&[6, 7, 8, 9], true),
    (&[10, 11, 12, 13], true),
    (&[14, 15, 16], false),
    (&[17, 18, 19, 20, 21, 22, 23, 24], true),
    (&[25, 26, 27, 28, 29, 30, 31], false),
];

/// Where a face-like character puts its landmarks on a 512 × 512 canvas: the
/// model's mean face (model frame) scaled into [96, 416]².
fn face_like_positions(model: &ExpressionModel) -> Vec<[f64; 2]> {
    let pts: Vec<[f64; 2]> = FACE_POINTS
        .iter()
        .map(|n| model.mean[model.scheme.index_of(n).unwrap()])
        .collect();
    let (mut lo, mut hi) = ([f64::MAX; 2], [f64::MIN; 2]);
    for p in &pts {
        for k in 0..2 {
            lo[k] = lo[k].min(p[k]);
            hi[k] = hi[k].max(p[k]);
        }
    }
    let s = 320.0 / (hi[0] - lo[0]).max(hi[1] - lo[1]);
    pts.iter()
        .map(|p| [96.0 + (p[0] - lo[0]) * s, 96.0 + (p[1] - lo[1]) * s])
        .collect()
}

fn harness(m: SketchMode, size: [f32; 2]) -> Harness<'static, SketchMode> {
    let mut h = Harness::builder()
        .with_size(size)
        .build_ui_state(|ui, m: &mut SketchMode| m.ui(ui), m);
    h.run();
    h
}

fn wait_modeler(h: &mut Harness<'_, SketchMode>) {
    for _ in 0..3000 {
        h.step();
        if h.state().job.is_none() {
            h.run();
            return;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    panic!("the modeler did not finish in 60 s");
}

/// Draws the face-like character by clicking: landmarks, then strokes.
fn draw_face_like(h: &mut Harness<'_, SketchMode>, pos: &[[f64; 2]]) {
    let geom = h.state().last_geom.unwrap();
    key(h, Modifiers::NONE, Key::P);
    for p in pos {
        click(h, geom.to_screen(*p), PointerButton::Primary);
    }
    assert_eq!(
        h.state().doc.landmarks.len(),
        pos.len(),
        "{}",
        h.state().status.text
    );
    key(h, Modifiers::NONE, Key::C);
    for (pts, closed) in STROKES {
        for &i in *pts {
            click(h, geom.to_screen(pos[i]), PointerButton::Primary);
        }
        if *closed {
            click(h, geom.to_screen(pos[pts[0]]), PointerButton::Primary);
        } else {
            key(h, Modifiers::NONE, Key::Enter);
        }
    }
    assert_eq!(
        h.state().doc.strokes.len(),
        STROKES.len(),
        "{}",
        h.state().status.text
    );
    for (s, (pts, closed)) in h.state().doc.strokes.iter().zip(STROKES) {
        assert_eq!(s.points, pts.to_vec());
        assert_eq!(s.closed, *closed);
    }
}

/// Ties landmark `i` (at canvas point `at`) to face point `face` by clicking
/// the landmark, then the face point on the side panel's face.
fn tie_by_clicks(h: &mut Harness<'_, SketchMode>, at: [f64; 2], face: &str) {
    key(h, Modifiers::NONE, Key::T);
    let geom = h.state().last_geom.unwrap();
    click(h, geom.to_screen(at), PointerButton::Primary);
    assert!(
        matches!(h.state().tool, Tool::Tie(Some(_))),
        "{}",
        h.state().status.text
    );
    let k = h.state().model.scheme.index_of(face).unwrap();
    let p = h.state().face_geom.as_ref().unwrap().1[k];
    click(h, p, PointerButton::Primary);
}

fn segments_cross(a: [f64; 2], b: [f64; 2], c: [f64; 2], d: [f64; 2]) -> bool {
    let orient = |p: [f64; 2], q: [f64; 2], r: [f64; 2]| {
        (q[0] - p[0]) * (r[1] - p[1]) - (q[1] - p[1]) * (r[0] - p[0])
    };
    let (o1, o2) = (orient(a, b, c), orient(a, b, d));
    let (o3, o4) = (orient(c, d, a), orient(c, d, b));
    o1 * o2 < 0.0 && o3 * o4 < 0.0
}

/// The pairs of non-adjacent segments of a stroke's polyline that cross.
fn self_intersections(shape: &[[f64; 2]], points: &[usize], closed: bool) -> usize {
    let mut pts: Vec<[f64; 2]> = points.iter().map(|&i| shape[i]).collect();
    if closed {
        pts.push(pts[0]);
    }
    let n = pts.len() - 1;
    let mut count = 0;
    for i in 0..n {
        for j in i + 2..n {
            if closed && i == 0 && j == n - 1 {
                continue;
            }
            if segments_cross(pts[i], pts[i + 1], pts[j], pts[j + 1]) {
                count += 1;
            }
        }
    }
    count
}

fn pearson(a: &[f64], b: &[f64]) -> f64 {
    let n = a.len() as f64;
    let (ma, mb) = (a.iter().sum::<f64>() / n, b.iter().sum::<f64>() / n);
    let (mut sab, mut saa, mut sbb) = (0.0, 0.0, 0.0);
    for (x, y) in a.iter().zip(b) {
        sab += (x - ma) * (y - mb);
        saa += (x - ma).powi(2);
        sbb += (y - mb).powi(2);
    }
    sab / (saa * sbb).sqrt()
}

#[test]
fn sketch_opens_the_file_it_is_given_and_a_folder_still() {
    let dir = tempfile::tempdir().unwrap();
    let model = default_model();
    // A folder: its character.json.
    let mut m =
        SketchMode::open(dir.path().join("cat"), model.clone(), Some("cat".into())).unwrap();
    assert_eq!(m.file, dir.path().join("cat/character.json"));
    m.add_landmark([10.0, 20.0]);
    m.add_landmark([30.0, 40.0]);
    m.save().unwrap();
    assert!(dir.path().join("cat/character.json").is_file());
    // A file of any name, new: Save writes that file (not a folder of that name).
    let file = dir.path().join("boy.json");
    let mut m = SketchMode::open(file.clone(), model.clone(), None).unwrap();
    assert_eq!(
        (m.file.clone(), m.name.clone()),
        (file.clone(), "boy".to_string())
    );
    m.add_landmark([1.0, 2.0]);
    m.add_landmark([3.0, 4.0]);
    m.add_landmark([5.0, 9.0]);
    let doc = m.doc.clone();
    m.save().unwrap();
    assert!(
        !m.status.error || m.status.text.contains("without an imitation"),
        "{}",
        m.status.text
    );
    assert!(file.is_file());
    // …and opens it again, as it was.
    let h = harness(
        SketchMode::open(file.clone(), model.clone(), None).unwrap(),
        [1280.0, 800.0],
    );
    assert_eq!(h.state().doc, doc);
    assert_eq!(h.state().file, file);
    assert!(
        h.state().status.text.contains("boy.json"),
        "{}",
        h.state().status.text
    );
    // Save as another file through the path field's button.
    let other = dir.path().join("sub/boy2.json");
    let mut h = h;
    h.state_mut().path_input = other.display().to_string();
    h.run();
    h.get_by_label("Save as").click();
    h.run();
    assert!(other.is_file(), "{}", h.state().status.text);
    assert_eq!(Character::read(&other).unwrap().landmarks.len(), 3);
    assert_eq!(h.state().file, other);
}

#[test]
fn long_errors_wrap_inside_the_window() {
    let dir = tempfile::tempdir().unwrap();
    let m = SketchMode::open(dir.path().join("c.json"), default_model(), None).unwrap();
    let mut h = harness(m, [1024.0, 700.0]);
    let long = "expected a writable folder, found Not a directory ".repeat(8);
    h.state_mut().status.error(long);
    h.run();
    let node = h.get_by_label_contains("expected a writable folder");
    let r = node.rect();
    assert!(
        r.right() <= 1024.5 && r.left() >= -0.5,
        "the message runs out of the window: {r:?}"
    );
    assert!(r.height() > 20.0, "not wrapped: {r:?}");
}

/// Authors a face-like character from scratch in the window (landmarks and
/// strokes by clicks, five ties by clicks, an edited slot, pre-fill, build,
/// save), then loads the file as the viewer does and drives it.
#[test]
fn sketch_authors_a_character_from_scratch_prefills_builds_saves() {
    if !modeler_runs() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model_path = default_model();
    let model = ExpressionModel::read(&model_path, None).unwrap();
    let file = dir.path().join("face.json");
    let m = SketchMode::open(file.clone(), model_path.clone(), Some("face".into())).unwrap();
    let mut h = harness(m, [1280.0, 800.0]);
    let pos = face_like_positions(&model);
    draw_face_like(&mut h, &pos);
    // Five ties, clicked: landmark on the canvas, then its point on the face.
    let ties = [
        "eye_r_outer",
        "eye_l_outer",
        "mouth_r_corner",
        "mouth_l_corner",
        "chin",
    ];
    for t in ties {
        let i = FACE_POINTS.iter().position(|n| n == &t).unwrap();
        tie_by_clicks(&mut h, pos[i], t);
    }
    let pairs = h.state().doc.tie_pairs(&model.scheme);
    assert_eq!(pairs.len(), 5, "{pairs:?}");
    for (i, t) in ties.iter().enumerate() {
        let l = FACE_POINTS.iter().position(|n| n == t).unwrap();
        assert_eq!(pairs[i], (format!("l{l}"), t.to_string()));
    }
    // Slot +2 edited by hand: the chin dragged down.
    key(&mut h, Modifiers::NONE, Key::P);
    let plus2 = h.state().slot_index(Slot::Plus(2));
    h.state_mut().set_slot(plus2);
    h.run();
    let geom = h.state().last_geom.unwrap();
    let chin = FACE_POINTS.iter().position(|n| *n == "chin").unwrap();
    let from = geom.to_screen(pos[chin]);
    drag(&mut h, from, from + egui::vec2(0.0, 25.0));
    assert!(h.state().doc.edited[plus2]);
    let edited_shape = h.state().doc.shapes[plus2].clone();
    let before = h.state().doc.clone();
    // Pre-fill: every slot but the edited one.
    h.get_by_label("Pre-fill").click();
    wait_modeler(&mut h);
    let st = h.state();
    assert!(st.status.text.contains("pre-filled"), "{}", st.status.text);
    assert_eq!(
        st.doc.shapes[plus2], edited_shape,
        "the edited slot was touched"
    );
    assert!(st.doc.edited[plus2]);
    for k in 1..st.slots.len() {
        if k != plus2 {
            assert!(!st.doc.edited[k]);
            assert_ne!(
                st.doc.shapes[k], st.doc.shapes[0],
                "slot {} not pre-filled",
                st.slots[k]
            );
        }
    }
    // Undo takes the pre-fill back whole; redo brings it again.
    key(&mut h, Modifiers::COMMAND, Key::Z);
    assert_eq!(h.state().doc, before);
    key(&mut h, Modifiers::COMMAND | Modifiers::SHIFT, Key::Z);
    assert_eq!(h.state().doc.shapes[plus2], edited_shape);
    assert!(
        h.state().doc.current_imitation().is_none(),
        "kept slot: the pre-fill's model is not current"
    );
    // Build, then Save: the imitation model is in the file.
    h.get_by_label("Build*").click();
    wait_modeler(&mut h);
    assert!(
        h.state().doc.current_imitation().is_some(),
        "{}",
        h.state().status.text
    );
    key(&mut h, Modifiers::COMMAND, Key::S);
    assert!(!h.state().status.error, "{}", h.state().status.text);
    let c = Character::read(&file).unwrap();
    assert!(c.imitation.is_some(), "no imitation after Save");
    assert_eq!(c.correspondence.as_ref().unwrap().pairs.len(), 5);
    assert_eq!(c.sketch(Slot::Plus(2)).unwrap().edited, Some(true));
    assert_eq!(c.sketch(Slot::Plus(1)).unwrap().edited, Some(false));
    // The live preview, driven by a track: e_3 from -3σ to +3σ over 2 s.
    let track = dir.path().join("t.csv");
    let sig3 = h.state().face_sigma()[2];
    let rows = (0..=20)
        .map(|i| {
            let mut e = vec![0.0; model.m()];
            e[2] = sig3 * (-3.0 + 0.3 * i as f64);
            let mut r = mimic_formats::TrackRow::lost(i, i as f64 * 0.1, 1.0, 38, model.m());
            r.success = true;
            r.points = model.mean.clone();
            r.expression = e;
            r
        })
        .collect();
    let t = mimic_formats::Track {
        header: mimic_formats::TrackHeader::new(&model.scheme, model.m()),
        has_pose: false,
        has_point_confidence: false,
        rows,
    };
    t.write(&track).unwrap();
    h.state_mut().track_input = track.display().to_string();
    h.run();
    h.get_by_label("Play track").click();
    // (It repaints while it plays: step, not run.)
    h.step();
    h.step();
    assert!(h.state().playback.is_some(), "{}", h.state().status.text);
    h.state_mut().playback_at(0.0);
    let low = h.state_mut().preview_shape().unwrap();
    h.state_mut().playback_at(1.95);
    let high = h.state_mut().preview_shape().unwrap();
    assert!(
        (h.state().preview_e[2] - 2.7 * sig3).abs() < 1e-9,
        "{:?}",
        h.state().preview_e
    );
    let moved: f64 = low
        .iter()
        .zip(&high)
        .map(|(a, b)| (a[0] - b[0]).hypot(a[1] - b[1]))
        .sum::<f64>()
        / low.len() as f64;
    assert!(
        moved > 1.0,
        "the preview does not move with the track ({moved:.3} px)"
    );
    h.get_by_label("Stop").click();
    h.step();
    h.run();
    assert!(h.state().playback.is_none());
    snapshot(&mut h, "sketch_authored");
    if let Some(keep) = std::env::var_os("MIMIC_SKETCH_KEEP") {
        // For screenshots under Xvfb: the authored character, model path absolute.
        let mut c = Character::read(&file).unwrap();
        c.model.path = std::fs::canonicalize(&model_path)
            .unwrap()
            .display()
            .to_string();
        c.write(Path::new(&keep)).unwrap();
    }
    drive_and_correlate(&file, &model);
}

/// Loads the saved file as the viewer does and reports the correlation, per
/// mode k = 1…3, between e_k and the character's motion along its mode k.
fn drive_and_correlate(file: &Path, model: &ExpressionModel) {
    let loaded = mimic_tracker::load::load_character(file, model).unwrap();
    let c = Character::read(file).unwrap();
    let im = c.imitation.unwrap();
    let rest = loaded.rest_shape().to_vec();
    let face = mimic_tracker::convert::expression_model(model).unwrap();
    let sig = face.sigma().to_vec();
    // Synthetic expressions: every mode at once, uniform in ±3σ.
    let mut seed = 12345u64;
    let mut rnd = || {
        seed = seed
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (seed >> 11) as f64 / (1u64 << 53) as f64 * 2.0 - 1.0
    };
    let es: Vec<Vec<f64>> = (0..400)
        .map(|_| sig.iter().map(|s| 3.0 * s * rnd()).collect())
        .collect();
    report_correlation("synthetic e", &loaded, &im, &rest, &es);
    // A real face: franck's reference landmarks, aligned and projected by the tracker library.
    let refp =
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/video/franck.ref68.csv");
    if !refp.is_file() {
        eprintln!(
            "skipped the franck part: {} is absent (shared data)",
            refp.display()
        );
        return;
    }
    let r = mimic_formats::Ref68::read(&refp).unwrap();
    let scheme = Scheme::paper38();
    let mut es = vec![];
    for f in r.frames.iter().filter(|f| f.found).take(2000) {
        let s = scheme.from_ibug68(&f.points).unwrap();
        let a = mimic_tracker::align::align_weighted(&s, face.mean(), face.weights()).unwrap();
        es.push(face.project(&a.apply_all(&s)));
    }
    report_correlation("franck", &loaded, &im, &rest, &es);
}

/// Solves `g x = b` (Gaussian elimination with partial pivoting).
fn solve(mut g: Vec<Vec<f64>>, mut b: Vec<f64>) -> Vec<f64> {
    let n = b.len();
    for c in 0..n {
        let p = (c..n)
            .max_by(|&i, &j| g[i][c].abs().total_cmp(&g[j][c].abs()))
            .unwrap();
        g.swap(c, p);
        b.swap(c, p);
        for r in c + 1..n {
            let f = g[r][c] / g[c][c];
            for k in c..n {
                g[r][k] -= f * g[c][k];
            }
            b[r] -= f * b[c];
        }
    }
    let mut x = vec![0.0; n];
    for r in (0..n).rev() {
        let s: f64 = (r + 1..n).map(|k| g[r][k] * x[k]).sum();
        x[r] = (b[r] - s) / g[r][r];
    }
    x
}

/// Per mode k = 1…3, over the expressions `es`: the Pearson correlation of
/// e_k with the character's landmark motion (from its rest shape) projected
/// on its mode k (`raw`; the character's modes are not orthogonal, so the
/// other modes leak in), and with mode k's coefficient when the motion is
/// decomposed on all m character modes by least squares (`own`).
fn report_correlation(
    what: &str,
    loaded: &mimic_tracker::character_view::LoadedCharacter,
    im: &mimic_formats::Imitation,
    rest: &[f64],
    es: &[Vec<f64>],
) {
    let m = im.modes.len();
    let dirs: Vec<Vec<f64>> = im
        .modes
        .iter()
        .map(|md| md.iter().flat_map(|p| [p[0], p[1]]).collect())
        .collect();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let mut gram: Vec<Vec<f64>> = (0..m)
        .map(|i| (0..m).map(|j| dot(&dirs[i], &dirs[j])).collect())
        .collect();
    for (i, row) in gram.iter_mut().enumerate() {
        row[i] += 1e-12;
    }
    let (mut raw, mut own) = (vec![vec![]; 3], vec![vec![]; 3]);
    for e in es {
        let u = loaded.shape_for(e, None);
        let d: Vec<f64> = u.iter().zip(rest).map(|(a, b)| a - b).collect();
        let p: Vec<f64> = dirs.iter().map(|v| dot(&d, v)).collect();
        let c = solve(gram.clone(), p.clone());
        for k in 0..3 {
            raw[k].push(p[k]);
            own[k].push(c[k]);
        }
    }
    for k in 0..3 {
        let ek: Vec<f64> = es.iter().map(|e| e[k]).collect();
        let (r_raw, r_own) = (pearson(&ek, &raw[k]), pearson(&ek, &own[k]));
        eprintln!(
            "correlation ({what}, {} expressions), mode {}: raw r = {r_raw:.3}, own r = {r_own:.3} (character sigma = {:.3})",
            es.len(),
            k + 1,
            im.sigma[k]
        );
        assert!(
            im.sigma[k] > 0.0,
            "{what}: mode {}: the character does not move",
            k + 1
        );
        assert!(
            r_raw > 0.0,
            "{what}: mode {}: the motion goes against e (r = {r_raw:.3})",
            k + 1
        );
        assert!(
            r_own > 0.6,
            "{what}: mode {}: the motion does not follow e (r = {r_own:.3})",
            k + 1
        );
    }
}

/// With every landmark of a face-like character tied to its face point,
/// pre-fill keeps each stroke free of self-intersections in every slot of the
/// default model.
#[test]
fn prefill_with_ties_keeps_strokes_free_of_self_intersections() {
    if !modeler_runs() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    let model_path = default_model();
    let model = ExpressionModel::read(&model_path, None).unwrap();
    let mut m = SketchMode::open(dir.path().join("f.json"), model_path, None).unwrap();
    let pos = face_like_positions(&model);
    for p in &pos {
        m.add_landmark(*p);
    }
    for (pts, closed) in STROKES {
        m.add_stroke(pts.to_vec(), *closed).unwrap();
    }
    for (i, n) in FACE_POINTS.iter().enumerate() {
        m.tie(i, model.scheme.index_of(n));
    }
    let mut h = harness(m, [1280.0, 800.0]);
    h.get_by_label("Pre-fill").click();
    wait_modeler(&mut h);
    let st = h.state();
    assert!(
        st.status.text.contains("from 32 ties") || st.status.text.contains("pre-filled"),
        "{}",
        st.status.text
    );
    let mut bad = vec![];
    for (k, shape) in st.doc.shapes.iter().enumerate() {
        assert!(
            k == 0 || shape != &st.doc.shapes[0],
            "slot {} not pre-filled",
            st.slots[k]
        );
        for (si, s) in st.doc.strokes.iter().enumerate() {
            let n = self_intersections(shape, &s.points, s.closed);
            if n > 0 {
                bad.push(format!("slot {} stroke {si}: {n}", st.slots[k]));
            }
        }
    }
    assert!(bad.is_empty(), "self-intersections: {bad:?}");
    // The test can fail: a stroke that does cross itself is found.
    let z = [[0.0, 0.0], [10.0, 10.0], [10.0, 0.0], [0.0, 10.0]];
    assert_eq!(self_intersections(&z, &[0, 1, 2, 3], false), 1);
}

/// Panels inside the window at 1024×700 and 1280×800 with a pre-filled
/// character; the slot list reaches its last slot; edited slots are marked.
#[test]
fn sketch_layout_fits_1024x700_and_1280x800() {
    let dir = tempfile::tempdir().unwrap();
    let model_path = default_model();
    let model = ExpressionModel::read(&model_path, None).unwrap();
    for (w, hgt) in [(1024.0, 700.0), (1280.0, 800.0)] {
        let mut m = SketchMode::open(
            dir.path().join(format!("f{w}.json")),
            model_path.clone(),
            None,
        )
        .unwrap();
        for p in face_like_positions(&model) {
            m.add_landmark(p);
        }
        for (pts, closed) in STROKES {
            m.add_stroke(pts.to_vec(), *closed).unwrap();
        }
        let last = m.slots.len() - 1;
        m.set_slot(3);
        m.move_landmark(0, [80.0, 80.0]);
        let mut h = harness(m, [w, hgt]);
        let win = egui::Rect::from_min_size(Pos2::ZERO, egui::vec2(w, hgt));
        let l = h.state().layout;
        for (name, r) in [
            ("slots", l.slots),
            ("side", l.side),
            ("canvas", l.canvas),
            ("face", l.face),
            ("preview", l.preview),
        ] {
            assert!(
                panels::inside(r, win),
                "{w}x{hgt}: the {name} panel {r:?} is not inside the window"
            );
            assert!(
                r.width() > 60.0 && r.height() > 60.0,
                "{w}x{hgt}: the {name} panel is too small: {r:?}"
            );
        }
        assert!(panels::inside(l.face, l.side) && panels::inside(l.preview, l.side));
        // j to the last slot (-10): it is scrolled into view and highlighted.
        for _ in 0..last - 3 {
            key(&mut h, Modifiers::NONE, Key::J);
        }
        h.run();
        assert_eq!(h.state().current, last);
        let l = h.state().layout;
        assert!(
            panels::inside(l.current_slot_row, l.slots),
            "{w}x{hgt}: slot -10's row {:?} is outside the list {:?}",
            l.current_slot_row,
            l.slots
        );
        // The edited slot is marked, the others not.
        let _ = h.get_by_label(&panels::slot_label(Slot::Plus(2), true));
        assert!(h
            .query_by_label(&panels::slot_label(Slot::Plus(1), true))
            .is_none());
        h.state_mut().set_slot(0);
        h.run();
        snapshot(&mut h, &format!("sketch_{w}x{hgt}"));
    }
}

/// Open and Save as: the typed path's buttons, and the native dialogs, which
/// come back empty where none can be shown (a bare X server, a test) and say so.
#[test]
fn open_and_save_as_by_path_and_by_dialog() {
    let dir = tempfile::tempdir().unwrap();
    let model = default_model();
    let other = dir.path().join("other.json");
    let mut m = SketchMode::open(other.clone(), model.clone(), None).unwrap();
    m.add_landmark([1.0, 2.0]);
    m.add_landmark([3.0, 4.0]);
    m.save().unwrap();
    let mut h = harness(
        SketchMode::open(dir.path().join("first.json"), model, None).unwrap(),
        [1024.0, 700.0],
    );
    h.state_mut().add_landmark([5.0, 5.0]);
    h.state_mut().path_input = other.display().to_string();
    h.run();
    // Unsaved edits: Open refuses (they stay autosaved).
    h.get_by_label("Open").click();
    h.run();
    assert!(
        h.state().status.error && h.state().status.text.contains("unsaved"),
        "{}",
        h.state().status.text
    );
    assert_eq!(h.state().file, dir.path().join("first.json"));
    h.state_mut().undo();
    h.state_mut().dirty = false;
    h.get_by_label("Open").click();
    h.run();
    assert_eq!(h.state().file, other, "{}", h.state().status.text);
    assert_eq!(h.state().doc.landmarks.len(), 2);
    // The dialog: nothing to show it with here, so it comes back empty.
    h.get_by_label("Save as…").click();
    h.run();
    for _ in 0..500 {
        if h.state().dialog.is_none() {
            break;
        }
        std::thread::sleep(std::time::Duration::from_millis(20));
        h.step();
    }
    if h.state().dialog.is_some() {
        eprintln!("skipped the dialog part: a file dialog is open on this desktop");
        return;
    }
    h.run();
    assert!(
        h.state().status.text.contains("no file chosen"),
        "{}",
        h.state().status.text
    );
    assert_eq!(h.state().file, other);
}
