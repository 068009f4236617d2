//! The command line (errors, defaults) and the drawing of 2D and 3D characters.

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;

use mimic_viewer::assets;
use mimic_viewer::scene::CharacterView;

fn testdata(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../formats/testdata/valid")
        .join(name)
}

/// The viewer binary, with the repository's defaults (whatever the target folder).
fn viewer(args: &[&str]) -> std::process::Output {
    Command::new(env!("CARGO_BIN_EXE_viewer"))
        .args(args)
        .env("MIMIC_ASSETS", common::repo_assets())
        .output()
        .unwrap()
}

#[test]
fn bad_command_lines_exit_non_zero_with_a_message() {
    let dir = tempfile::tempdir().unwrap();
    let (e, m, c, _) = common::write_files(dir.path());
    let bad = dir.path().join("bad.npz");
    std::fs::write(&bad, b"not a zip").unwrap();
    let cases: Vec<(Vec<String>, &str)> = vec![
        (vec![], "nothing to show"),
        (
            vec![
                "x.webm".into(),
                "--listen".into(),
                "udp://127.0.0.1:9".into(),
            ],
            "not both",
        ),
        (
            vec!["--listen".into(), "127.0.0.1:9".into()],
            "udp://HOST:PORT",
        ),
        (
            vec!["--listen".into(), "udp://127.0.0.1:notaport".into()],
            "port",
        ),
        (
            vec![
                "/no/such/video.webm".into(),
                "--enrollment".into(),
                e.display().to_string(),
            ],
            "no such file",
        ),
        (
            vec![
                "/no/such/video.webm".into(),
                "--enrollment".into(),
                bad.display().to_string(),
            ],
            "bad.npz",
        ),
        (
            vec![
                "/tmp".into(),
                "--model".into(),
                "/no/model.npz".into(),
                "--enrollment".into(),
                e.display().to_string(),
            ],
            "/no/model.npz",
        ),
        (
            vec![
                "--listen".into(),
                "udp://127.0.0.1:0".into(),
                "--model".into(),
                m.display().to_string(),
                "--character".into(),
                bad.display().to_string(),
            ],
            "bad.npz",
        ),
        (
            vec![
                "--listen".into(),
                "udp://127.0.0.1:0".into(),
                "--record".into(),
                "out.xyz".into(),
            ],
            "--record",
        ),
        (
            vec![
                "--listen".into(),
                "udp://127.0.0.1:0".into(),
                "--frame-size".into(),
                "12".into(),
            ],
            "WxH",
        ),
        (
            vec![
                "/tmp".into(),
                "--enrollment".into(),
                e.display().to_string(),
                "--save-enrollment".into(),
                "me.npz".into(),
            ],
            "needs neither",
        ),
        (vec!["/tmp".into(), "--no-fit".into()], "--enrollment"),
        (
            vec!["/tmp".into(), "--face".into(), "left".into()],
            "largest",
        ),
        (
            vec!["/tmp".into(), "--scheme".into(), "no_such_scheme".into()],
            "no_such_scheme",
        ),
        (
            vec!["/tmp".into(), "--fit-map".into(), "/no/fit.npz".into()],
            "/no/fit.npz",
        ),
        (
            vec![
                "--listen".into(),
                "udp://127.0.0.1:0".into(),
                "--save-enrollment".into(),
                "me.npz".into(),
            ],
            "local INPUT",
        ),
    ];
    for (args, want) in cases {
        let refs: Vec<&str> = args.iter().map(String::as_str).collect();
        let out = viewer(&refs);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{args:?} should fail");
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: expected '{want}' in: {err}");
    }
    let _ = c;
}

#[test]
fn the_default_character_is_found_or_explained() {
    let dir = tempfile::tempdir().unwrap();
    let empty = tempfile::tempdir().unwrap();
    let (_, _, c, _) = common::write_files(dir.path());
    std::fs::copy(&c, dir.path().join("character.json")).unwrap();
    let dirs = vec![empty.path().to_path_buf(), dir.path().to_path_buf()];
    assert_eq!(
        assets::find_character(&dirs),
        Ok(dir.path().join("character.json").canonicalize().unwrap())
    );
    let (character, notices) = assets::load_character(None, &dirs).unwrap();
    assert!(character.is_some() && notices.is_empty(), "{notices:?}");
    // Nothing anywhere: a message that names the file and how to make it.
    let none = vec![empty.path().to_path_buf()];
    let (character, notices) = assets::load_character(None, &none).unwrap();
    assert!(character.is_none());
    let all = notices.join("\n");
    for want in ["character.json", "modeler prefill", "--character"] {
        assert!(all.contains(want), "missing '{want}' in:\n{all}");
    }
    // A bad default is a notice, not an error.
    std::fs::write(empty.path().join("character.json"), b"junk").unwrap();
    let (_, notices) = assets::load_character(None, &none).unwrap();
    assert!(
        notices.iter().any(|n| n.contains("unusable")),
        "{notices:?}"
    );
    // A bad file named on the command line is an error.
    assert!(assets::load_character(Some(&empty.path().join("character.json")), &none).is_err());
    // The repository's own defaults are found, and are for the default model.
    let (character, notices) = assets::load_character(None, &[common::repo_assets()]).unwrap();
    let (_, c) = character.unwrap_or_else(|| panic!("{notices:?}"));
    let model = mimic_formats::ExpressionModel::read(common::repo_assets().join("model.npz"), None)
        .unwrap();
    assert_eq!(c.model.m, model.m());
}

/// Plain `viewer INPUT` needs nothing but the repository: the tracker is the
/// person-independent front end with the embedded defaults.
#[test]
fn the_defaults_make_a_tracker_for_anyone() {
    let setup = mimic_viewer::load_local(&mimic_viewer::cli::Args::default(), "clip.mp4").unwrap();
    let t = setup
        .tracking
        .unwrap_or_else(|| panic!("{:?}", setup.notices));
    assert!(t.tracker.auto().is_some(), "the fit is on by default");
    assert!(t.tracker.views().is_empty() && t.enrollment.is_none());
    assert_eq!(t.scheme.name, "paper38");
    let m = setup.model.expect("the default model");
    assert_eq!(m.scheme.name, "paper38");
    assert!(
        setup
            .notices
            .iter()
            .any(|n| n.contains("enrolled from the video")),
        "{:?}",
        setup.notices
    );
    // --face center reaches the front end.
    let args = mimic_viewer::cli::Args {
        face: mimic_tracker::face::finder::FacePick::Center,
        ..Default::default()
    };
    let t = mimic_viewer::load_local(&args, "clip.mp4")
        .unwrap()
        .tracking
        .unwrap();
    assert_eq!(
        t.tracker.auto().unwrap().auto.pick,
        mimic_tracker::face::finder::FacePick::Center
    );
    // --scheme ibug68: its own default model.
    let args = mimic_viewer::cli::Args {
        scheme: Some("ibug68".into()),
        ..Default::default()
    };
    let setup = mimic_viewer::load_local(&args, "clip.mp4").unwrap();
    assert_eq!(setup.tracking.unwrap().scheme.name, "ibug68");
    assert_eq!(setup.model.unwrap().scheme.name, "ibug68");
}

#[test]
fn bench_runs_the_whole_path() {
    // Folder input of synthetic frames, as `viewer DIR --bench N`.
    let dir = tempfile::tempdir().unwrap();
    let frames = tempfile::tempdir().unwrap();
    for (k, f) in common::sequence(12).iter().enumerate() {
        image_save(&frames.path().join(format!("f{k:03}.ppm")), f);
    }
    let (e, m, c, _) = common::write_files(dir.path());
    let out = viewer(&[
        frames.path().to_str().unwrap(),
        "--enrollment",
        e.to_str().unwrap(),
        "--model",
        m.to_str().unwrap(),
        "--character",
        c.to_str().unwrap(),
        "--no-fit",
        "--bench",
        "10",
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(
        out.status.success(),
        "{}{}",
        text,
        String::from_utf8_lossy(&out.stderr)
    );
    assert!(
        text.contains("10 frames") && text.contains("frames per second"),
        "{text}"
    );
    assert!(
        text.contains("tracking with the enrolled jets (no fit)"),
        "{text}"
    );
    // No enrollment, no flags: the person-independent front end and the defaults;
    // --save-enrollment says what it wrote, or why it wrote nothing.
    let me = dir.path().join("me.npz");
    let out = viewer(&[
        frames.path().to_str().unwrap(),
        "--bench",
        "6",
        "--save-enrollment",
        me.to_str().unwrap(),
    ]);
    let text = String::from_utf8_lossy(&out.stdout);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{text}{err}");
    assert!(
        text.contains("6 frames") && text.contains("frames per second"),
        "{text}"
    );
    // The synthetic face is found by the detector, fitted and enrolled from.
    assert!(
        text.contains("ran the detector or the fit") && text.contains("enrolled from"),
        "{text}"
    );
    assert!(
        err.contains("enrollment learnt from the video") && err.contains("me.npz"),
        "{err}"
    );
    let e = mimic_formats::Enrollment::read(&me, None).unwrap();
    assert!(!e.views.is_empty());
    // Nothing to learn from (no face): said, nothing written, exit non-zero.
    let empty = tempfile::tempdir().unwrap();
    for k in 0..4 {
        image_save(
            &empty.path().join(format!("f{k:03}.ppm")),
            &common::empty_frame(k),
        );
    }
    let none = dir.path().join("none.npz");
    let out = viewer(&[
        empty.path().to_str().unwrap(),
        "--bench",
        "3",
        "--save-enrollment",
        none.to_str().unwrap(),
    ]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        !out.status.success()
            && err.contains("none.npz")
            && err.contains("no frame was good enough"),
        "{err}"
    );
    assert!(!none.exists());
}

fn image_save(path: &Path, f: &mimic_tracker::source::Frame) {
    let mut b = format!("P6\n{} {}\n255\n", f.width, f.height).into_bytes();
    b.extend_from_slice(&f.rgb);
    std::fs::write(path, b).unwrap();
}

#[test]
fn draws_2d_and_3d_characters() {
    let m = mimic_formats::ExpressionModel::read(testdata("model_tiny6.npz"), None).unwrap();
    let mut m1 = m.clone();
    m1.eigen_expressions.truncate(1);
    m1.eigenvalues.truncate(1);
    for name in ["character_2d.json", "character_3d.json"] {
        let c = mimic_formats::Character::read(testdata(name)).unwrap();
        let model = if c.model.m == m.m() { &m } else { &m1 };
        let v = CharacterView::load(&testdata(name), model).unwrap();
        let c = v.render(320, 240);
        let rgb = c.to_rgb();
        let non_white = rgb
            .chunks_exact(3)
            .filter(|p| p.iter().any(|&x| x < 200))
            .count();
        assert!(non_white > 200, "{name}: {non_white} drawn pixels");
        if name.contains("3d") {
            assert_eq!(v.dims, 3);
            // Flat shading: more than one shade of the mesh colour.
            let mut shades: Vec<u8> = rgb
                .chunks_exact(3)
                .filter(|p| p.iter().any(|&x| x < 240))
                .map(|p| p[0])
                .collect();
            shades.sort();
            shades.dedup();
            assert!(shades.len() > 3, "{name}: shades {shades:?}");
        }
    }
    // A character for another model is refused with a message.
    let e = CharacterView::load(&testdata("character_2d.json"), &m1)
        .err()
        .unwrap();
    assert!(e.contains("m = "), "{e}");
}

#[test]
fn imitation_follows_expression_and_pose() {
    let m = common::model();
    let c = common::character(&m, "alpha", "#202020");
    let mut v = CharacterView::new(c, Path::new("alpha.json"), &m).unwrap();
    let params = mimic_tracker::pipeline::TrackerParams::default();
    let mut tracker = common::tracking(Some(&m)).tracker;
    let f0 = common::face_frame(&common::pose_at(0), 0);
    let r0 = tracker.track_rgb(f0.width as usize, f0.height as usize, &f0.rgb);
    assert!(r0.success);
    v.update(&r0, &params);
    let s0 = v.shape().to_vec();
    // The face moves right by 10 px: so does the character (in its own pixels).
    let moved = mimic_tracker::synthetic::FacePose {
        center: [
            common::pose_at(0).center[0] + 10.0,
            common::pose_at(0).center[1],
        ],
        ..common::pose_at(0)
    };
    let f1 = common::face_frame(&moved, 1);
    let r1 = tracker.track_rgb(f1.width as usize, f1.height as usize, &f1.rgb);
    assert!(r1.success);
    v.update(&r1, &params);
    let s1 = v.shape().to_vec();
    let dx: f64 = s1
        .chunks_exact(2)
        .zip(s0.chunks_exact(2))
        .map(|(a, b)| a[0] - b[0])
        .sum::<f64>()
        / 38.0;
    assert!(dx > 3.0, "character moved right by {dx:.2}");
}
