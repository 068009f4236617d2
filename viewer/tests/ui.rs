//! The window's controls, driven through the very `ViewerApp::ui` the window
//! runs, with egui_kittest; and the main view rendered headless (wgpu).

mod common;

use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_tracker::auto::Mode as FrontMode;
use mimic_viewer::app::{Banner, Notice, ViewerApp};
use mimic_viewer::worker::WorkerConfig;

fn harness(app: ViewerApp) -> Harness<'static, ViewerApp> {
    Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app)
}

/// Steps the harness until `cond` holds (the worker runs on its own thread).
fn wait_until(h: &mut Harness<'_, ViewerApp>, what: &str, cond: impl Fn(&ViewerApp) -> bool) {
    let start = Instant::now();
    while !cond(h.state()) {
        assert!(
            start.elapsed() < Duration::from_secs(60),
            "timed out waiting for: {what}"
        );
        std::thread::sleep(Duration::from_millis(5));
        h.step();
    }
}

/// Steps for a while so that whatever was in flight has arrived.
fn settle(h: &mut Harness<'_, ViewerApp>) {
    for _ in 0..30 {
        std::thread::sleep(Duration::from_millis(10));
        h.step();
    }
}

/// Clicks the control labelled `label`, then runs a frame.
fn click(h: &mut Harness<'_, ViewerApp>, label: &str) {
    h.get_by_label(label).click();
    h.step();
}

/// Whether one of the app's notices says `text`.
fn noticed(app: &ViewerApp, text: &str) -> bool {
    app.notices.iter().any(|n| n.text.contains(text))
}

/// "Save enrollment…" to `path`: the notice that answers it.
fn save_enrollment(h: &mut Harness<'_, ViewerApp>, path: &std::path::Path) -> Notice {
    h.state_mut().controls.save_path = path.display().to_string();
    h.get_by_label("Save enrollment…").click();
    let before = h.state().notices.len();
    wait_until(h, "the answer", |a| a.notices.len() > before);
    h.state().notices.last().unwrap().clone()
}

fn with_character() -> (tempfile::TempDir, ViewerApp) {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, alpha, _) = common::write_files(dir.path());
    let c = mimic_formats::Character::read(&alpha).unwrap();
    let app = common::local_app(
        common::sequence(120),
        Some((alpha, c)),
        WorkerConfig {
            realtime: false,
            looping: true,
            ..Default::default()
        },
    );
    (dir, app)
}

#[test]
fn pause_step_and_play() {
    let (_dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 3);
    click(&mut h, "Pause");
    assert!(h.state().controls.paused, "Pause pauses");
    settle(&mut h);
    let f = h.state().frames;
    settle(&mut h);
    assert_eq!(h.state().frames, f, "no frames while paused");
    h.get_by_label("Step").click();
    wait_until(&mut h, "one step", |a| a.frames == f + 1);
    settle(&mut h);
    assert_eq!(h.state().frames, f + 1, "Step takes exactly one frame");
    // The keyboard too: → steps.
    h.key_press(egui::Key::ArrowRight);
    wait_until(&mut h, "a step by key", |a| a.frames == f + 2);
    click(&mut h, "Play");
    assert!(!h.state().controls.paused);
    wait_until(&mut h, "playing on", |a| a.frames > f + 10);
    assert!(h.state().tracked > 0, "the synthetic face is tracked");
}

#[test]
fn overlay_toggles_and_loop() {
    let (_dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 2);
    assert!(h.state().controls.overlays.points && h.state().controls.overlays.lines);
    click(&mut h, "Points");
    assert!(!h.state().controls.overlays.points, "Points off");
    click(&mut h, "Lines");
    assert!(!h.state().controls.overlays.lines, "Lines off");
    click(&mut h, "Points");
    assert!(h.state().controls.overlays.points, "Points on again");
    assert!(h.state().controls.looping);
    click(&mut h, "Loop");
    assert!(!h.state().controls.looping, "Loop off");
    click(&mut h, "Head pose");
    assert!(!h.state().controls.follow_pose);
    click(&mut h, "Re-initialise");
    assert!(noticed(h.state(), "re-initialised"));
}

#[test]
fn switch_character_at_run_time() {
    let (dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 2);
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    // From the list of the character's folder.
    click(&mut h, "beta.json");
    assert_eq!(
        h.state().character.as_ref().unwrap().name,
        "beta",
        "clicking beta.json loads it"
    );
    // From the text field and Load.
    let alpha = dir.path().join("alpha.json");
    h.state_mut().character_path = alpha.display().to_string();
    click(&mut h, "Load");
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    // A bad file: a message, and the current character stays.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, b"{ not json").unwrap();
    h.state_mut().character_path = bad.display().to_string();
    click(&mut h, "Load");
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    let last = h.state().notices.last().unwrap().clone();
    assert!(last.error && last.text.contains("bad.json"), "{last:?}");
    let missing = dir.path().join("nope.json");
    h.state_mut().character_path = missing.display().to_string();
    click(&mut h, "Load");
    assert!(h.state().notices.last().unwrap().text.contains("nope.json"));
}

#[test]
fn banner_when_the_face_is_lost_and_found_again() {
    let mut frames = common::sequence(20);
    frames.extend((20..32).map(common::empty_frame));
    frames.extend((32..80).map(|k| common::face_frame(&common::pose_at(k as usize), k)));
    let app = common::local_app(
        frames,
        None,
        WorkerConfig {
            realtime: false,
            ..Default::default()
        },
    );
    let mut h = harness(app);
    wait_until(&mut h, "tracking", |a| a.tracked >= 5);
    wait_until(&mut h, "the face lost", |a| a.banner == Banner::Lost);
    assert!(h.get_by_label_contains("FACE LOST").rect().width() > 100.0);
    wait_until(&mut h, "the face found again", |a| {
        a.banner == Banner::FoundAgain
    });
    assert!(h.query_by_label_contains("Face found again").is_some());
    assert!(h.state().losses >= 1 && h.state().recoveries >= 1);
}

#[test]
fn without_a_tracker_it_says_so() {
    let w = mimic_viewer::worker::Worker::spawn(
        common::factory(common::sequence(5), None),
        None,
        WorkerConfig::default(),
        None,
    );
    let config = mimic_viewer::app::Config {
        notices: vec!["cannot track: no face_detection_short_range.onnx given and no default face_detection_short_range.onnx found".into()],
        ..Default::default()
    };
    let app = ViewerApp::local(w, "synthetic", false, config);
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 3);
    assert_eq!(h.state().banner, Banner::CannotTrack);
    assert!(h.query_by_label_contains("Cannot track").is_some());
    assert!(h
        .query_by_label_contains("face_detection_short_range.onnx")
        .is_some());
    assert_eq!(
        h.state().front_end_status().mode,
        "not tracking (see the messages)"
    );
    // Nothing to save, and it says so.
    click(&mut h, "Save enrollment…");
    let last = h.state().notices.last().unwrap().clone();
    assert!(
        last.error && last.text.contains("nothing is tracked"),
        "{last:?}"
    );
}

/// Plain `viewer INPUT`: no enrollment, the person-independent front end. The
/// neural detector finds the synthetic face; the Face panel shows, frame by
/// frame, what the front end did: fitted and enrolled, then the person's jets,
/// verified by the fit now and then; searching once the face is gone. The
/// banner follows success and confidence. "Save enrollment…" writes what was learnt.
#[test]
fn the_face_panel_shows_the_front_end() {
    let dir = tempfile::tempdir().unwrap();
    let mut frames = common::sequence(24);
    frames.extend((24..30).map(common::empty_frame));
    let n = frames.len() as u64;
    let app = common::auto_app(
        frames,
        WorkerConfig {
            realtime: false,
            paused: true,
            ..Default::default()
        },
    );
    let mut h = harness(app);
    assert!(h.state().can_track(), "{:?}", h.state().notices);
    assert!(h.query_by_label("Face").is_some(), "the Face panel");
    let mut seen = Vec::new();
    for k in 0..n {
        h.get_by_label("Step").click();
        wait_until(&mut h, "one step", |a| a.frames == k + 1);
        let a = h.state();
        let s = a.front_end_status();
        let f = a.shown.front.expect("the front end reports each frame");
        let r = a.shown.result.as_ref().unwrap();
        // What is shown is what the tracker said about this frame.
        let mode = match f.mode {
            FrontMode::Lost => "searching for a face",
            FrontMode::Fitted if f.views == 0 => "fitting (not enrolled yet)",
            FrontMode::Fitted if f.corrected => "fitted",
            FrontMode::Fitted => "fitting",
            FrontMode::Tracked => "tracking with your jets",
        };
        assert!(s.mode.starts_with(mode), "frame {k}: {s:?} for {f:?}");
        let enrolled = match f.views {
            0 => "not enrolled yet".to_string(),
            1 => "enrolled from 1 frame".to_string(),
            v => format!("enrolled from {v} frames"),
        };
        assert_eq!(s.enrollment, enrolled, "frame {k}");
        let frame = match (f.mode, f.verified, f.corrected) {
            (FrontMode::Lost, _, _) => "no face found",
            (_, _, true) => "corrected by the fit",
            (_, true, false) => "verified by the fit",
            (FrontMode::Fitted, false, false) => "placed by the fit",
            (FrontMode::Tracked, false, false) => "jets alone",
        };
        assert!(
            s.frame.starts_with(frame) || f.mode == FrontMode::Lost,
            "frame {k}: {s:?} for {f:?}"
        );
        for label in [&s.mode, &s.enrollment, &s.frame, &s.confidence] {
            assert!(
                h.query_by_label(label).is_some(),
                "frame {k}: '{label}' shown"
            );
        }
        // The banner follows success and confidence.
        let banner = if !r.success {
            Banner::Lost
        } else if r.confidence < mimic_viewer::app::UNSURE_BELOW {
            Banner::Unsure
        } else {
            a.banner
        };
        assert_eq!(a.banner, banner, "frame {k}: confidence {}", r.confidence);
        assert_eq!(
            s.confidence.ends_with("(unsure)"),
            r.success && r.confidence < 0.5,
            "frame {k}: {s:?}"
        );
        assert_eq!(r.success, f.mode != FrontMode::Lost);
        // Frames that ran the fit are counted apart from the jets'.
        assert_eq!(a.fit_frames + a.jet_frames, a.frames);
        if f.mode == FrontMode::Fitted || f.verified || f.mode == FrontMode::Lost {
            assert!(
                r.times.fit_ms > 0.0,
                "frame {k}: the fit ran, and its time is shown"
            );
        }
        seen.push(f);
    }
    let faces = &seen[..24];
    assert_eq!(
        faces[0].mode,
        FrontMode::Fitted,
        "the first face is placed by the fit"
    );
    assert!(
        faces.iter().all(|f| f.mode != FrontMode::Lost),
        "the synthetic face is found in every frame: {faces:?}"
    );
    assert!(
        faces
            .iter()
            .any(|f| f.mode == FrontMode::Tracked && !f.verified),
        "the person's jets alone"
    );
    assert!(
        faces
            .iter()
            .any(|f| f.mode == FrontMode::Tracked && f.verified),
        "the jets verified by the fit"
    );
    assert!(faces[23].views >= 1, "enrolled from the video");
    let a = h.state();
    assert!(
        a.fit_frames >= 2 && a.jet_frames >= 5,
        "fit {} jets {}",
        a.fit_frames,
        a.jet_frames
    );
    assert!(a.jet_fps().is_some());
    // The frames without a face: searching, the person kept.
    assert_eq!(seen.last().unwrap().mode, FrontMode::Lost);
    assert_eq!(seen.last().unwrap().views, faces[23].views);
    assert_eq!(a.front_end_status().mode, "searching for a face");
    assert_eq!(a.banner, Banner::Lost);
    assert!(h.query_by_label_contains("FACE LOST").is_some());
    // Save enrollment…: the views learnt, written atomically.
    let path = dir.path().join("me.npz");
    let last = save_enrollment(&mut h, &path);
    assert!(
        !last.error && last.text.contains("me.npz") && last.text.contains("view(s)"),
        "{last:?}"
    );
    let e = mimic_formats::Enrollment::read(&path, None).unwrap();
    assert_eq!(e.views.len(), faces[23].views);
    assert_eq!(e.scheme.name, "paper38");
    // Re-initialise forgets the face, not the person.
    click(&mut h, "Re-initialise");
    assert!(noticed(h.state(), "enrollment is kept"));
}

/// "Save enrollment…": with nothing learnt it says so and writes nothing; with
/// the paper's tracker and a given enrollment there is nothing to learn.
#[test]
fn save_enrollment_says_what_it_wrote() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("me.npz");
    // Frames without a face: nothing can be learnt.
    let frames: Vec<_> = (0..6).map(common::empty_frame).collect();
    let app = common::auto_app(
        frames,
        WorkerConfig {
            realtime: false,
            ..Default::default()
        },
    );
    let mut h = harness(app);
    wait_until(&mut h, "the end", |a| a.ended);
    let last = save_enrollment(&mut h, &path);
    assert!(
        last.error
            && last.text.contains("me.npz")
            && last.text.contains("no frame was good enough"),
        "{last:?}"
    );
    assert!(!path.exists());
    // The paper's tracker with a given enrollment learns nothing.
    let (_d, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 2);
    let last = save_enrollment(&mut h, &path);
    assert!(
        last.error && last.text.contains("given enrollment"),
        "{last:?}"
    );
    assert!(!path.exists());
}

#[test]
fn records_the_imitation_and_the_side_by_side() {
    let (dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 2);
    for (name, sbs) in [("imitation.mp4", false), ("both.mp4", true)] {
        let path = dir.path().join(name);
        h.state_mut().controls.record_path = path.display().to_string();
        h.state_mut().controls.record_side_by_side = sbs;
        click(&mut h, "Record");
        assert!(h.state().recording().is_some(), "{:?}", h.state().notices);
        let f = h.state().frames;
        wait_until(&mut h, "recorded frames", |a| a.frames >= f + 10);
        click(&mut h, "Stop recording");
        h.step(); // the pass after the click draws "Record" again
        assert!(h.state().recording().is_none());
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "{name}: {len} bytes");
        assert!(h
            .state()
            .notices
            .iter()
            .any(|n| n.text.contains("recorded") && n.text.contains(name)));
    }
}

/// The main view rendered headless: points on the face (left), the character
/// (right). Needs a wgpu adapter (lavapipe: `apt-get install mesa-vulkan-drivers`);
/// skips, saying so, without one.
#[test]
fn snapshot_of_the_main_view() {
    let (_dir, app) = with_character();
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .wgpu()
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    wait_until(&mut h, "frames", |a| a.tracked >= 15);
    h.get_by_label("Pause").click();
    settle(&mut h);
    let img = match h.render() {
        Ok(img) => img,
        Err(e) => {
            eprintln!("SKIPPED: no wgpu adapter to render with ({e}); install mesa-vulkan-drivers");
            return;
        }
    };
    let out = std::path::Path::new(env!("CARGO_TARGET_TMPDIR")).join("viewer_main_view.png");
    img.save(&out).unwrap();
    eprintln!("snapshot: {}", out.display());
    // Left view: green (confident) point markers; right view: dark strokes on white.
    let (w, h_) = img.dimensions();
    let mut green = 0;
    let mut dark_on_right = 0;
    let mut white_on_right = 0;
    for y in 40..h_ - 200 {
        for x in 0..w - 300 {
            let p = img.get_pixel(x, y).0;
            if x < (w - 300) / 2 && p[1] > 180 && p[0] < 80 && p[2] < 100 {
                green += 1;
            }
            if x > (w - 300) / 2 + 10 {
                if p[0] < 60 && p[1] < 60 && p[2] < 60 {
                    dark_on_right += 1;
                }
                if p[0] > 245 && p[1] > 245 && p[2] > 245 {
                    white_on_right += 1;
                }
            }
        }
    }
    assert!(green > 50, "green point markers on the face: {green}");
    assert!(
        white_on_right > 50_000 && dark_on_right > 300,
        "character: {white_on_right} white, {dark_on_right} dark"
    );
}

#[test]
fn timing_shows_the_latency_from_frame_to_window() {
    let (_dir, app) = with_character();
    let mut h = harness(app);
    assert!(
        h.state().latency_ms().is_none(),
        "no latency before a frame"
    );
    wait_until(&mut h, "frames", |a| a.frames >= 5);
    let (median, p99) = h.state().latency_ms().expect("latency after frames");
    // At least the tracking itself, and the tail no shorter than the middle.
    assert!(median > 0.0 && p99 >= median, "{median} {p99}");
    assert!(median < 60_000.0, "{median} ms");
    h.get_by_label("latency, median");
    h.get_by_label("latency, p99");
}
