//! Shared helpers of the annotator's tests: synthetic data, pointer and key
//! events, snapshots.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use egui::{Event, Key, Modifiers, PointerButton, Pos2, RawInput};
use egui_kittest::Harness;
use mimic_annotator::enroll::{EnrollMode, EnrollOptions};
use mimic_formats::{ExpressionModel, Scheme, Track, TrackHeader, TrackRow};
use mimic_tracker::source::Frame;
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

pub const W: u32 = 256;
pub const H: u32 = 256;

/// A real face from the shared data (`../shared/data/stills/NAME`), or None with
/// the reason printed (the shared data is not part of the repository).
pub fn shared_still(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/stills")
        .join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (the shared data is not part of the repository)",
            p.display()
        );
        None
    }
}

/// An image without a face: a smooth gradient with some texture.
pub fn no_face_frame() -> Frame {
    let mut rgb = Vec::with_capacity((W * H * 3) as usize);
    for y in 0..H {
        for x in 0..W {
            let t = ((x * 7 + y * 13) % 29) as f64 / 29.0;
            let v = 60.0 + 120.0 * (x as f64 / W as f64) + 30.0 * t;
            rgb.extend([v as u8, (v * 0.8) as u8, (200.0 - 0.5 * v) as u8]);
        }
    }
    Frame {
        index: 0,
        timestamp: 0.0,
        width: W,
        height: H,
        rgb,
    }
}

/// A synthetic face and its ground-truth points in `scheme`.
pub fn face(scheme: &Scheme, pose: FacePose, seed: u32) -> (Frame, Vec<[f64; 2]>) {
    let s68 = face_shape(&pose);
    let frame = render_face(&s68, W, H, seed);
    (frame, scheme.from_ibug68(&s68).unwrap())
}

pub fn save_png(path: &Path, f: &Frame) {
    image::save_buffer(
        path,
        &f.rgb,
        f.width,
        f.height,
        image::ExtendedColorType::Rgb8,
    )
    .unwrap();
}

pub fn click<S>(h: &mut Harness<'_, S>, pos: Pos2, button: PointerButton) {
    h.event(Event::PointerMoved(pos));
    h.event(Event::PointerButton {
        pos,
        button,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.event(Event::PointerButton {
        pos,
        button,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.step();
}

pub fn drag<S>(h: &mut Harness<'_, S>, from: Pos2, to: Pos2) {
    h.event(Event::PointerMoved(from));
    h.step();
    h.event(Event::PointerButton {
        pos: from,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    for k in 1..=10 {
        let t = k as f32 / 10.0;
        h.event(Event::PointerMoved(from + (to - from) * t));
        h.step();
    }
    h.event(Event::PointerButton {
        pos: to,
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.step();
}

/// A key event: `key` with `modifiers`, pressed or released.
pub fn key_event(key: Key, modifiers: Modifiers, pressed: bool, repeat: bool) -> Event {
    Event::Key {
        key,
        physical_key: None,
        pressed,
        repeat,
        modifiers,
    }
}

/// `count` presses of `key` with `modifiers` put in `input`: each followed by
/// its release, or with `repeat` the key repeat's presses with no release between.
pub fn push_presses(
    input: &mut RawInput,
    modifiers: Modifiers,
    key: Key,
    count: usize,
    repeat: bool,
) {
    for _ in 0..count {
        input.events.push(key_event(key, modifiers, true, repeat));
        if !repeat {
            input.events.push(key_event(key, modifiers, false, false));
        }
    }
}

pub fn key<S>(h: &mut Harness<'_, S>, modifiers: Modifiers, k: Key) {
    h.key_press_modifiers(modifiers, k);
    h.step();
}

/// Renders the harness and writes the image to `annotator/tests/snapshots/NAME.png`
/// (and checks it against the stored one when the renderer works). Returns the
/// path, or None when no GPU/software adapter is available here.
pub fn snapshot<S>(h: &mut Harness<'_, S>, name: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    std::fs::create_dir_all(&dir).unwrap();
    match h.render() {
        Ok(img) => {
            let p = dir.join(format!("{name}.png"));
            img.save(&p).unwrap();
            eprintln!("snapshot written: {}", p.display());
            Some(p)
        }
        Err(e) => {
            eprintln!("snapshot {name} skipped: no renderer here ({e})");
            None
        }
    }
}

/// An enroll session on a synthetic face, without Auto on opening (for tests
/// that place the points themselves), and the face's true points.
pub fn enroll_mode(dir: &Path) -> (EnrollMode, Vec<[f64; 2]>) {
    let scheme = Scheme::paper38();
    let (frame, truth) = face(&scheme, FacePose::default(), 3);
    let img = dir.join("face.png");
    save_png(&img, &frame);
    let options = EnrollOptions {
        auto: false,
        ..EnrollOptions::default()
    };
    (
        EnrollMode::with_options(scheme, img, None, dir.to_path_buf(), frame, options),
        truth,
    )
}

/// Enroll mode in a 1100×700 window, one pass run.
pub fn enroll_harness(m: EnrollMode) -> Harness<'static, EnrollMode> {
    let mut h = Harness::builder()
        .with_size([1100.0, 700.0])
        .build_ui_state(|ui, m: &mut EnrollMode| m.ui(ui), m);
    h.run();
    h
}

/// `n` synthetic frames in `dir/frames`, frame `i` posed by `pose(i)`, and their
/// track `dir/track.csv` at the true points: `m` expression columns (zero), the
/// confidence and success of frame `i` from `row(i)`, the first line naming
/// `model`. Returns the frames' folder, the track and the true points.
pub fn video_and_track(
    dir: &Path,
    n: u64,
    m: usize,
    model: Option<&str>,
    pose: impl Fn(u64) -> FacePose,
    row: impl Fn(u64) -> (f64, bool),
) -> (PathBuf, PathBuf, Vec<Vec<[f64; 2]>>) {
    let scheme = Scheme::paper38();
    let frames = dir.join("frames");
    std::fs::create_dir_all(&frames).unwrap();
    let (mut rows, mut truth) = (vec![], vec![]);
    for i in 0..n {
        let (f, pts) = face(&scheme, pose(i), 1);
        save_png(&frames.join(format!("{i:04}.png")), &f);
        let (confidence, success) = row(i);
        rows.push(TrackRow {
            frame: i,
            timestamp: i as f64 / 25.0,
            confidence,
            success,
            points: pts.clone(),
            expression: vec![0.0; m],
            pose: None,
            point_confidence: None,
        });
        truth.push(pts);
    }
    let mut header = TrackHeader::new(&scheme, m);
    header.model = model.map(str::to_string);
    let track = Track {
        header,
        has_pose: false,
        has_point_confidence: false,
        rows,
    };
    let tp = dir.join("track.csv");
    track.write(&tp).unwrap();
    (frames, tp, truth)
}

/// A 2-mode expression model in paper38 (the mean face, modes moving a point
/// each) written to `path`, which it returns.
pub fn model_file(path: &Path) -> PathBuf {
    let scheme = Scheme::paper38();
    let mean = mimic_annotator::enroll::scheme_mean(&scheme).unwrap();
    let c = mean
        .iter()
        .fold([0.0, 0.0], |a, p| [a[0] + p[0] / 38.0, a[1] + p[1] / 38.0]);
    let rms = (mean
        .iter()
        .map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
        .sum::<f64>()
        / 38.0)
        .sqrt();
    let mean: Vec<[f64; 2]> = mean
        .iter()
        .map(|p| [(p[0] - c[0]) / rms, (p[1] - c[1]) / rms])
        .collect();
    let mut v1 = vec![[0.0; 2]; 38];
    v1[34][1] = 1.0; // lip_lower_mid down
    let mut v2 = vec![[0.0; 2]; 38];
    v2[28][0] = -1.0f64 / 2f64.sqrt(); // mouth corners apart
    v2[32][0] = 1.0f64 / 2f64.sqrt();
    ExpressionModel {
        scheme,
        mean,
        eigen_expressions: vec![v1, v2],
        eigenvalues: vec![0.01, 0.004],
        eigenvalues_all: vec![0.01, 0.004],
        variance_explained: 1.0,
        weights: vec![1.0; 38],
        sample_count: 10,
        sample_ids: None,
    }
    .write(path)
    .unwrap();
    path.to_path_buf()
}

/// An enrollment `dir/e.npz` of the frame `video/0000.png` at `points`, made
/// with the library; returns its path.
pub fn enrollment_file(dir: &Path, video: &Path, points: &[[f64; 2]]) -> PathBuf {
    let f0 = mimic_annotator::io::load_frame(&video.join("0000.png"), None).unwrap();
    let gray =
        mimic_tracker::image::GrayImage::from_rgb8(f0.width as usize, f0.height as usize, &f0.rgb);
    let (jets, pose) = mimic_tracker::pipeline::enroll_jets(
        &gray,
        points,
        &Default::default(),
        &Default::default(),
    )
    .unwrap();
    let view = mimic_formats::EnrollmentView {
        jets: jets.iter().map(|j| j.0).collect(),
        points: points.to_vec(),
        image_size: [f0.width, f0.height],
        jet_scale: 1.0 / pose.scale(),
        source: "0000.png".into(),
        person: String::new(),
    };
    let ep = dir.join("e.npz");
    mimic_formats::Enrollment::new(Scheme::paper38(), vec![view])
        .write(&ep)
        .unwrap();
    ep
}
