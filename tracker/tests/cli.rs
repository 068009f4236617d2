//! The `tracker` binary as scripts use it: its interface and its errors.

mod common;

use std::path::Path;
use std::process::Output;

use common::{arg, enroll_first_frame, save_rgb, stderr, testdata, tracker};
use mimic_formats::{Points, Scheme, Track};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

/// A folder of synthetic frames of a face moving a little, and the first frame's
/// points as an iBUG-68 .pts.
fn synthetic_clip(dir: &Path, frames: usize) -> std::path::PathBuf {
    common::synthetic_clip(dir, frames, clip_pose)
}

/// Frame `k`'s face in [`synthetic_clip`].
fn clip_pose(k: usize) -> FacePose {
    let t = k as f64 * 0.15;
    FacePose {
        center: [128.0 + 10.0 * t.sin(), 112.0 + 4.0 * t.cos()],
        // Closed enough for a neutral view at rest (inner lips under 0.08
        // of the eye distance apart), talking in between.
        mouth_open: 0.02 * (1.0 + t.sin()),
        ..FacePose::default()
    }
}

/// A synthetic face's still (256×256, `dir/face.png`) and its true iBUG points.
fn synthetic_still(dir: &Path) -> (std::path::PathBuf, Vec<[f64; 2]>) {
    let pose = FacePose {
        center: [128.0, 112.0],
        ..FacePose::default()
    };
    let truth = face_shape(&pose);
    let f = render_face(&truth, 256, 256, 4);
    let img = dir.join("face.png");
    save_rgb(&img, &f.rgb, f.width, f.height);
    (img, truth)
}

/// `tracker track CLIP` followed by `more`.
fn track(clip: &Path, more: &[&str]) -> Output {
    tracker(&[&["track", arg(clip)][..], more].concat())
}

#[test]
fn scheme_prints_the_builtin_as_json() {
    let o = tracker(&["scheme", "paper38"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let v: serde_json::Value = serde_json::from_slice(&o.stdout).expect("JSON on stdout");
    assert_eq!(v["name"], "paper38");
    assert_eq!(v["points"].as_array().map(|a| a.len()), Some(38));
    assert_eq!(v["points"][13]["name"], "eye_r_outer");
    assert_eq!(v["points"][13]["ibug68"][0], 36);
    let o = tracker(&["scheme", "nosuch"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("nosuch"), "{}", stderr(&o));
}

#[test]
fn enroll_then_track_a_folder_writes_track_and_stats() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 12);
    let enr = enroll_first_frame(dir.path(), &clip);
    // Without --init: the tracker finds the face itself.
    let csv = dir.path().join("track.csv");
    let stats = dir.path().join("stats.json");
    let o = track(
        &clip,
        &[
            "--enrollment",
            arg(&enr),
            "-o",
            arg(&csv),
            "--stats",
            arg(&stats),
            "-q",
        ],
    );
    assert!(o.status.success(), "track: {}", stderr(&o));
    let track = Track::read(&csv, Some(&Scheme::paper38())).expect("a valid track");
    assert_eq!(track.rows.len(), 12);
    let found = track.rows.iter().filter(|r| r.success).count();
    assert!(found >= 11, "face found in {found} of 12 frames");
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&stats).unwrap()).unwrap();
    assert_eq!(s["frames"], 12);
    assert!(s["fps"].as_f64().unwrap() > 0.0);
    for stage in ["warp", "jets", "search", "adjust", "detect"] {
        assert!(
            s["stage_ms_per_frame"][stage].is_number(),
            "stage {stage} missing"
        );
    }
}

#[test]
fn fit_places_the_points_of_a_still_and_says_when_there_is_no_face() {
    let dir = tempfile::tempdir().unwrap();
    let (img, truth) = synthetic_still(dir.path());
    let out = dir.path().join("face.pts");
    let o = tracker(&["fit", arg(&img), "--scheme", "ibug68", "-o", arg(&out)]);
    assert!(o.status.success(), "fit: {}", stderr(&o));
    let p = Points::read_any(&out, Some(&Scheme::ibug68()))
        .unwrap()
        .placed()
        .unwrap();
    let eye =
        ((truth[36][0] - truth[45][0]).powi(2) + (truth[36][1] - truth[45][1]).powi(2)).sqrt();
    let err = (17..68)
        .map(|i| ((p[i][0] - truth[i][0]).powi(2) + (p[i][1] - truth[i][1]).powi(2)).sqrt())
        .sum::<f64>()
        / 51.0
        / eye;
    assert!(
        err < 0.06,
        "inner NME of the fit on a synthetic face: {err:.4}"
    );
    // The default scheme, to standard output.
    let o = tracker(&["fit", arg(&img)]);
    assert!(o.status.success(), "{}", stderr(&o));
    assert!(String::from_utf8_lossy(&o.stdout).contains("n_points: 38"));
    // No face: exit 2 and a clear line.
    let blank = render_face(&[[-1000.0, -1000.0]; 68], 256, 256, 4);
    let none = dir.path().join("none.png");
    save_rgb(&none, &blank.rgb, blank.width, blank.height);
    let x = dir.path().join("x.pts");
    let o = tracker(&["fit", arg(&none), "-o", arg(&x)]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("no face found") && stderr(&o).contains("none.png"),
        "{}",
        stderr(&o)
    );
    assert!(!x.exists());
    let o = tracker(&["fit", arg(&img), "--box", "1,2,3"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(stderr(&o).contains("--box"), "{}", stderr(&o));
}

#[test]
fn fit_writes_the_refinements_features_and_needs_the_maps_frame() {
    let dir = tempfile::tempdir().unwrap();
    let (img, _) = synthetic_still(dir.path());
    let feat = dir.path().join("face.npz");
    let pts = dir.path().join("face.pts");
    let o = tracker(&[
        "fit",
        arg(&img),
        "--scheme",
        "ibug68",
        "-o",
        arg(&pts),
        "--features-out",
        arg(&feat),
    ]);
    assert!(o.status.success(), "fit: {}", stderr(&o));
    let ff = mimic_formats::FitFeatures::read(&feat).unwrap();
    assert_eq!((ff.patch, ff.cell, ff.bins), (16, 8, 9));
    assert_eq!(ff.features.len(), 68 * 16 * 9);
    assert!(ff.features.iter().all(|v| (0.0..=1.0).contains(v)));
    // The canonical points are the map's, near the canonical mean's eye distance.
    let eye = (ff.points[36][0] - ff.points[45][0]).hypot(ff.points[36][1] - ff.points[45][1]);
    assert!((eye - 50.0).abs() < 10.0, "canonical eye distance {eye}");
    // A map without the canonical frame cannot give features: one line, exit 2.
    let map_path = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/fit.npz");
    let mut map = mimic_formats::LandmarkMap::read(&map_path, None).unwrap();
    map.mean_points = None;
    map.refine = None;
    let plain = dir.path().join("plain.npz");
    map.write(&plain).unwrap();
    let x = dir.path().join("x.npz");
    let o = tracker(&[
        "fit",
        arg(&img),
        "--fit-map",
        arg(&plain),
        "--features-out",
        arg(&x),
    ]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("mean_points") && stderr(&o).lines().count() == 1,
        "{}",
        stderr(&o)
    );
    assert!(!x.exists());
}

#[test]
fn enroll_auto_learns_the_person_from_a_clip() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 20);
    let enr = dir.path().join("auto.npz");
    let o = tracker(&["enroll", "--auto", arg(&clip), "-o", arg(&enr)]);
    assert!(o.status.success(), "enroll --auto: {}", stderr(&o));
    let e = mimic_formats::Enrollment::read(&enr, Some(&Scheme::paper38())).unwrap();
    assert!(!e.views.is_empty());
    assert!(e
        .views
        .iter()
        .all(|v| v.person == "auto" && v.source.contains("#frame=")));
    // And the enrollment tracks the clip.
    let o = track(&clip, &["--enrollment", arg(&enr), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
}

#[test]
fn a_model_path_with_a_space_reads_back_as_written() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 2);
    let spaced = dir.path().join("my models");
    std::fs::create_dir_all(&spaced).unwrap();
    let model = spaced.join("face model.npz");
    std::fs::copy(common::default_model(), &model).unwrap();
    let csv = dir.path().join("t.csv");
    let o = track(&clip, &["--model", arg(&model), "-o", arg(&csv), "-q"]);
    assert!(o.status.success(), "{}", stderr(&o));
    let t = Track::read(&csv, Some(&Scheme::paper38())).unwrap();
    assert_eq!(t.header.model.as_deref(), Some(arg(&model)));
}

#[test]
fn defaults_left_out_never_break_a_run() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 4);
    // No enrollment at all: the person-independent fit finds the face.
    let csv = dir.path().join("auto.csv");
    let o = track(&clip, &["-o", arg(&csv), "-q"]);
    assert!(
        o.status.success(),
        "track without an enrollment: {}",
        stderr(&o)
    );
    let track_read = Track::read(&csv, Some(&Scheme::paper38())).expect("a valid track");
    assert!(
        track_read.rows.iter().filter(|r| r.success).count() >= 3,
        "the fit found the synthetic face in too few frames"
    );
    // An enrollment in a scheme the default model is not in: the model is skipped
    // with a one-line notice, not an error.
    let tiny = testdata("enrollment_tiny6.npz");
    let o = track(&clip, &["--enrollment", arg(&tiny), "-q"]);
    assert!(
        o.status.success(),
        "tiny6 enrollment with the default model: {}",
        stderr(&o)
    );
    assert!(
        stderr(&o).contains("note:") && stderr(&o).contains("without a model"),
        "{}",
        stderr(&o)
    );
}

/// `--threads` splits each frame's work, and the track file is the same byte for
/// byte, with the fit (no enrollment) and with the jets alone.
#[test]
fn threads_write_the_same_track() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 12);
    let enr = enroll_first_frame(dir.path(), &clip);
    for (name, more) in [
        ("auto", vec![]),
        ("jets", vec!["--enrollment", arg(&enr), "--no-fit"]),
    ] {
        let out = |threads: &str| {
            let csv = dir.path().join(format!("{name}_{threads}.csv"));
            let o = track(
                &clip,
                &[&more[..], &["--threads", threads, "-q", "-o", arg(&csv)]].concat(),
            );
            assert!(
                o.status.success(),
                "{name}, {threads} threads: {}",
                stderr(&o)
            );
            std::fs::read(&csv).unwrap()
        };
        let one = out("1");
        assert!(one.len() > 1000, "{name}: a track of 12 frames");
        assert_eq!(one, out("3"), "{name}: 1 and 3 threads differ");
    }
}

/// `tracker track CLIP --enrollment ENR --no-fit -q MORE…` into `dir/NAME.csv`
/// with its stats JSON: both read back.
fn track_enrolled(
    dir: &Path,
    clip: &Path,
    enr: &Path,
    name: &str,
    more: &[&str],
) -> (serde_json::Value, Track) {
    let csv = dir.join(format!("{name}.csv"));
    let stats = dir.join(format!("{name}.json"));
    let jets = ["--enrollment", arg(enr), "--no-fit", "-q"];
    let o = track(
        clip,
        &[&jets[..], more, &["-o", arg(&csv), "--stats", arg(&stats)]].concat(),
    );
    assert!(o.status.success(), "{name}: {}", stderr(&o));
    let stats = serde_json::from_str(&std::fs::read_to_string(&stats).unwrap()).unwrap();
    (stats, Track::read(&csv, Some(&Scheme::paper38())).unwrap())
}

/// Mean distance between two point sets, px.
fn mean_distance(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
        .sum::<f64>()
        / a.len() as f64
}

/// [`synthetic_clip`]'s true paper38 points of frame `k`.
fn clip_truth(k: usize) -> Vec<[f64; 2]> {
    Scheme::paper38()
        .from_ibug68(&face_shape(&clip_pose(k)))
        .unwrap()
}

/// `--ahead` makes the next frame's jets beside this one's search: used on the
/// frames the decoder had ready, tracking the same face as one thread does.
#[test]
fn frames_ahead_are_made_and_track_the_same_face() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 12);
    let enr = enroll_first_frame(dir.path(), &clip);
    let run = |name: &str, more: &[&str]| {
        let (stats, track) = track_enrolled(dir.path(), &clip, &enr, name, more);
        (stats["frames_made_ahead"].as_u64().unwrap(), track)
    };
    let (none, one) = run("one", &["--threads", "1"]);
    let (made, ahead) = run("ahead", &["--threads", "3", "--ahead"]);
    assert_eq!(none, 0);
    // Frame 0 is found by detection, frame 1 makes frame 2's jets, and so on: a
    // file's next frame is waited for.
    assert!(made >= 9, "{made} of 12 frames made ahead");
    assert_eq!(one.rows.len(), ahead.rows.len());
    // Each track against the true points, and the two against each other: a weak
    // point of either may settle on a neighbouring optimum for a frame (up to ~2 px
    // here), the face they track is the same.
    let (mut err_one, mut err_ahead) = (0.0, 0.0);
    for (k, (a, b)) in one.rows.iter().zip(&ahead.rows).enumerate() {
        assert_eq!(a.success, b.success, "frame {}", a.frame);
        let truth = clip_truth(k);
        err_one += mean_distance(&a.points, &truth);
        err_ahead += mean_distance(&b.points, &truth);
        let apart = mean_distance(&a.points, &b.points);
        let worst = a
            .points
            .iter()
            .zip(&b.points)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        assert!(
            apart < 0.6 && worst < 3.0,
            "frame {}: points {apart:.2} px apart (worst {worst:.2})",
            a.frame
        );
    }
    let n = one.rows.len() as f64;
    let (err_one, err_ahead) = (err_one / n, err_ahead / n);
    eprintln!("frames ahead: mean error {err_ahead:.3} px, one thread {err_one:.3} px");
    assert!(
        err_ahead < err_one + 0.2,
        "frames ahead: mean error {err_ahead:.3} px, one thread {err_one:.3} px"
    );
}

/// `--whole-grid`: the paper's search, every point placing the whole grid:
/// more jets a frame than the default's anchored searches, the same face.
#[test]
fn whole_grid_searches_more_jets_and_tracks_the_same_face() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 40);
    let enr = enroll_first_frame(dir.path(), &clip);
    let run = |name: &str, more: &[&str]| {
        let one = [&["--threads", "1"][..], more].concat();
        let (stats, track) = track_enrolled(dir.path(), &clip, &enr, name, &one);
        (stats["jet_evaluations_per_frame"].as_f64().unwrap(), track)
    };
    let (anchored, a) = run("anchored", &[]);
    let (whole, w) = run("whole", &["--whole-grid"]);
    eprintln!("jets a frame: anchored {anchored:.0}, whole grid {whole:.0}");
    // Frame 0's search until the found face settles is much the same in both.
    assert!(
        anchored < 0.9 * whole,
        "jets a frame: anchored {anchored}, whole grid {whole}"
    );
    for (k, (ra, rw)) in a.rows.iter().zip(&w.rows).enumerate() {
        assert!(ra.success && rw.success, "frame {k}");
        let truth = clip_truth(k);
        for r in [ra, rw] {
            let err = mean_distance(&r.points, &truth);
            assert!(err < 1.5, "frame {k}: mean error {err:.2} px");
        }
    }
}

#[test]
fn bad_input_gives_a_clear_error_and_exit_2() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 2);
    let enr = enroll_first_frame(dir.path(), &clip);
    let e = arg(&enr);

    let check = |args: &[&str], must: &[&str]| {
        let o = tracker(args);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?} should fail with 2: {}",
            stderr(&o)
        );
        let msg = stderr(&o);
        assert!(!msg.contains("panicked"), "{args:?} panicked: {msg}");
        for m in must {
            assert!(
                msg.contains(m),
                "{args:?}: the error should mention '{m}': {msg}"
            );
        }
    };
    // `tracker track` of the clip with the enrollment, then `more`.
    let check_track = |more: &[&str], must: &[&str]| {
        check(
            &[&["track", arg(&clip), "--enrollment", e][..], more].concat(),
            must,
        );
    };
    // A missing file.
    check(
        &["track", "/no/such/video.mp4", "--enrollment", e],
        &["/no/such/video.mp4"],
    );
    check(
        &["track", arg(&clip), "--enrollment", "/no/such/e.npz"],
        &["/no/such/e.npz"],
    );
    // An undecodable video.
    let junk = dir.path().join("junk.mp4");
    std::fs::write(&junk, b"this is not a video").unwrap();
    check(&["track", arg(&junk), "--enrollment", e], &["junk.mp4"]);
    // A missing camera.
    check(&["track", "camera:97", "--enrollment", e], &["camera:97"]);
    // An enrollment and a model of different schemes.
    let model = testdata("model_tiny6.npz");
    check_track(&["--model", arg(&model)], &["model_tiny6.npz", "scheme"]);
    // No threads at all.
    check_track(&["--threads", "0"], &["--threads", "1 or more"]);
    // An input too small for the jets.
    let tiny = dir.path().join("tiny");
    std::fs::create_dir_all(&tiny).unwrap();
    save_rgb(&tiny.join("a.png"), &[128u8; 16 * 16 * 3], 16, 16);
    check(&["track", arg(&tiny), "--enrollment", e], &["too small"]);
    // Points of the wrong scheme for the enrollment.
    check(
        &[
            "enroll",
            arg(&clip.join("0000.png")),
            "--points",
            arg(&testdata("points_tiny6_embedded.json")),
            "-o",
            arg(&dir.path().join("x.npz")),
        ],
        &["points_tiny6_embedded.json"],
    );
    // Sparse tracking without a model.
    check_track(&["--sparse", "--no-model"], &["--model"]);
    // A bad stream address.
    check_track(&["--stream", "tcp://x"], &["udp://"]);
    // Bad OSC addresses: one line naming the flag, the value and the form.
    for (bad, why) in [
        (
            "tcp://127.0.0.1:8338",
            "expected udp://HOST[:PORT] (port 8338 when left out)",
        ),
        ("udp://127.0.0.1:port", "with a port number"),
        ("udp://::1:8338", "in brackets"),
        ("udp://no-such-host.invalid", "cannot resolve the host"),
    ] {
        check_track(&["--osc", bad], &[&format!("--osc {bad}: "), why]);
        let o = track(&clip, &["--enrollment", e, "--osc", bad]);
        assert_eq!(stderr(&o).trim_end().lines().count(), 1, "{}", stderr(&o));
    }
}

#[test]
fn osc_to_nobody_listening_never_stalls_tracking() {
    let dir = tempfile::tempdir().unwrap();
    let clip = synthetic_clip(dir.path(), 6);
    // A port that was just free: nothing listens there, so the kernel answers
    // "port unreachable" and later sends fail.
    let port = std::net::UdpSocket::bind("127.0.0.1:0")
        .unwrap()
        .local_addr()
        .unwrap()
        .port();
    let csv = dir.path().join("t.csv");
    let target = format!("udp://127.0.0.1:{port}");
    let enr = enroll_first_frame(dir.path(), &clip);
    let o = track(
        &clip,
        &[
            "--enrollment",
            arg(&enr),
            "--no-fit",
            "--osc",
            &target,
            "-o",
            arg(&csv),
            "-q",
        ],
    );
    assert!(o.status.success(), "track: {}", stderr(&o));
    let track = Track::read(&csv, Some(&Scheme::paper38())).expect("a valid track");
    assert_eq!(track.rows.len(), 6);
    let msg = stderr(&o);
    let line = msg
        .lines()
        .find(|l| l.contains("OSC bundles sent to 127.0.0.1:"))
        .unwrap_or_else(|| panic!("no OSC line: {msg}"));
    let sent: u64 = line.split_whitespace().next().unwrap().parse().unwrap();
    let dropped: u64 = match line.split_once('(') {
        Some((_, r)) => r.split_whitespace().next().unwrap().parse().unwrap(),
        None => 0,
    };
    assert_eq!(sent + dropped, 6, "{line}");
}
