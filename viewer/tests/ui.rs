//! The window's controls, driven through the very `ViewerApp::ui` the window
//! runs, with egui_kittest; and the main view rendered headless (wgpu).

mod common;

use std::time::{Duration, Instant};

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_viewer::app::{Banner, ViewerApp};
use mimic_viewer::worker::WorkerConfig;

fn harness(app: ViewerApp) -> Harness<'static, ViewerApp> {
    Harness::builder().with_size(egui::vec2(1280.0, 820.0)).build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app)
}

/// Steps the harness until `cond` holds (the worker runs on its own thread).
fn wait_until(h: &mut Harness<'_, ViewerApp>, what: &str, cond: impl Fn(&ViewerApp) -> bool) {
    let start = Instant::now();
    while !cond(h.state()) {
        assert!(start.elapsed() < Duration::from_secs(60), "timed out waiting for: {what}");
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

fn with_character() -> (tempfile::TempDir, ViewerApp) {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, alpha, _) = common::write_files(dir.path());
    let c = mimic_formats::Character::read(&alpha).unwrap();
    let app = common::local_app(common::sequence(120), Some((alpha, c)), WorkerConfig { realtime: false, looping: true, ..Default::default() });
    (dir, app)
}

#[test]
fn pause_step_and_play() {
    let (_dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 3);
    h.get_by_label("Pause").click();
    h.step();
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
    h.get_by_label("Play").click();
    h.step();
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
    h.get_by_label("Points").click();
    h.step();
    assert!(!h.state().controls.overlays.points, "Points off");
    h.get_by_label("Lines").click();
    h.step();
    assert!(!h.state().controls.overlays.lines, "Lines off");
    h.get_by_label("Points").click();
    h.step();
    assert!(h.state().controls.overlays.points, "Points on again");
    assert!(h.state().controls.looping);
    h.get_by_label("Loop").click();
    h.step();
    assert!(!h.state().controls.looping, "Loop off");
    h.get_by_label("Head pose").click();
    h.step();
    assert!(!h.state().controls.follow_pose);
    h.get_by_label("Re-initialise").click();
    h.step();
    assert!(h.state().notices.iter().any(|n| n.text.contains("re-initialised")));
}

#[test]
fn switch_character_at_run_time() {
    let (dir, app) = with_character();
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 2);
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    // From the list of the character's folder.
    h.get_by_label("beta.json").click();
    h.step();
    assert_eq!(h.state().character.as_ref().unwrap().name, "beta", "clicking beta.json loads it");
    // From the text field and Load.
    let alpha = dir.path().join("alpha.json");
    h.state_mut().character_path = alpha.display().to_string();
    h.get_by_label("Load").click();
    h.step();
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    // A bad file: a message, and the current character stays.
    let bad = dir.path().join("bad.json");
    std::fs::write(&bad, b"{ not json").unwrap();
    h.state_mut().character_path = bad.display().to_string();
    h.get_by_label("Load").click();
    h.step();
    assert_eq!(h.state().character.as_ref().unwrap().name, "alpha");
    let last = h.state().notices.last().unwrap().clone();
    assert!(last.error && last.text.contains("bad.json"), "{last:?}");
    let missing = dir.path().join("nope.json");
    h.state_mut().character_path = missing.display().to_string();
    h.get_by_label("Load").click();
    h.step();
    assert!(h.state().notices.last().unwrap().text.contains("nope.json"));
}

#[test]
fn banner_when_the_face_is_lost_and_found_again() {
    let mut frames = common::sequence(20);
    frames.extend((20..32).map(common::empty_frame));
    frames.extend((32..80).map(|k| common::face_frame(&common::pose_at(k as usize), k)));
    let app = common::local_app(frames, None, WorkerConfig { realtime: false, ..Default::default() });
    let mut h = harness(app);
    wait_until(&mut h, "tracking", |a| a.tracked >= 5);
    wait_until(&mut h, "the face lost", |a| a.banner == Banner::Lost);
    assert!(h.get_by_label_contains("FACE LOST").rect().width() > 100.0);
    wait_until(&mut h, "the face found again", |a| a.banner == Banner::FoundAgain);
    assert!(h.query_by_label_contains("Face found again").is_some());
    assert!(h.state().losses >= 1 && h.state().recoveries >= 1);
}

#[test]
fn without_an_enrollment_it_says_so() {
    let w = mimic_viewer::worker::Worker::spawn(common::factory(common::sequence(5), None), None, WorkerConfig::default(), None);
    let config = mimic_viewer::app::Config {
        notices: vec!["cannot track without an enrollment: no enrollment given (--enrollment) and no default enrollment.npz".into()],
        ..Default::default()
    };
    let app = ViewerApp::local(w, "synthetic", false, config);
    let mut h = harness(app);
    wait_until(&mut h, "frames", |a| a.frames >= 3);
    assert_eq!(h.state().banner, Banner::CannotTrack);
    assert!(h.query_by_label_contains("Cannot track: no enrollment").is_some());
    assert!(h.query_by_label_contains("enrollment.npz").is_some());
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
        h.get_by_label("Record").click();
        h.step();
        assert!(h.state().recording().is_some(), "{:?}", h.state().notices);
        let f = h.state().frames;
        wait_until(&mut h, "recorded frames", |a| a.frames >= f + 10);
        h.get_by_label("Stop recording").click();
        h.step();
        h.step(); // the pass after the click draws "Record" again
        assert!(h.state().recording().is_none());
        let len = std::fs::metadata(&path).map(|m| m.len()).unwrap_or(0);
        assert!(len > 1000, "{name}: {len} bytes");
        assert!(h.state().notices.iter().any(|n| n.text.contains("recorded") && n.text.contains(name)));
    }
}

/// The main view rendered headless: points on the face (left), the character
/// (right). Needs a wgpu adapter (lavapipe: `apt-get install mesa-vulkan-drivers`);
/// skips, saying so, without one.
#[test]
fn snapshot_of_the_main_view() {
    let (_dir, app) = with_character();
    let mut h = Harness::builder().with_size(egui::vec2(1280.0, 820.0)).wgpu().build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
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
    assert!(white_on_right > 50_000 && dark_on_right > 300, "character: {white_on_right} white, {dark_on_right} dark");
}
