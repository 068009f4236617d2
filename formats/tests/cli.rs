//! The `mimic-formats` tool: `check` and `convert`, as the cross-language tests call them.

mod common;

use std::process::Command;

use common::*;

fn tool() -> Command {
    Command::new(env!("CARGO_BIN_EXE_mimic-formats"))
}

fn run(args: &[&std::ffi::OsStr]) -> (i32, String, String) {
    let o = tool().args(args).output().unwrap();
    (
        o.status.code().unwrap_or(-1),
        String::from_utf8_lossy(&o.stdout).into_owned(),
        String::from_utf8_lossy(&o.stderr).into_owned(),
    )
}

#[test]
fn check_summarises_and_rejects() {
    let d = tempfile::tempdir().unwrap();
    let m = d.path().join("model.npz");
    model().write(&m).unwrap();
    let (code, out, _) = run(&["check".as_ref(), m.as_os_str()]);
    assert_eq!(code, 0);
    assert_eq!(
        out.trim(),
        "ok: expression model, scheme paper38, n=38, m=3"
    );
    let bad = d.path().join("bad.npz");
    std::fs::write(&bad, b"PK\x03\x04garbage").unwrap();
    let (code, _, err) = run(&[
        "check".as_ref(),
        bad.as_os_str(),
        "--kind".as_ref(),
        "model".as_ref(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("bad.npz"), "{err}");
}

#[test]
fn check_summarises_a_landmark_map_and_converts_it() {
    let d = tempfile::tempdir().unwrap();
    let f = d.path().join("map.npz");
    landmark_map().write(&f).unwrap();
    let (code, out, err) = run(&[
        "check".as_ref(),
        f.as_os_str(),
        "--scheme".as_ref(),
        "ibug68".as_ref(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert_eq!(out.trim(), "ok: landmark map, scheme ibug68, 68 points from mediapipe.face_mesh.468 (K = 4), 3 training faces");
    let g = d.path().join("again.npz");
    let (code, _, err) = run(&["convert".as_ref(), f.as_os_str(), g.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&[
        "check".as_ref(),
        g.as_os_str(),
        "--kind".as_ref(),
        "landmark_map".as_ref(),
        "--same-as".as_ref(),
        f.as_os_str(),
    ]);
    assert_eq!(code, 0, "{err}");
    let (code, _, err) = run(&[
        "check".as_ref(),
        f.as_os_str(),
        "--kind".as_ref(),
        "model".as_ref(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("field 'format'"), "{err}");
}

#[test]
fn convert_and_same_as() {
    let d = tempfile::tempdir().unwrap();
    let t = d.path().join("t.csv");
    track().write(&t).unwrap();
    let t2 = d.path().join("t2.csv");
    let (code, _, err) = run(&["convert".as_ref(), t.as_os_str(), t2.as_os_str()]);
    assert_eq!(code, 0, "{err}");
    let (code, out, err) = run(&[
        "check".as_ref(),
        t2.as_os_str(),
        "--same-as".as_ref(),
        t.as_os_str(),
    ]);
    assert_eq!(code, 0, "{err}");
    assert!(out.starts_with("ok: track"), "{out}");
    // Points: the output's extension picks the container.
    let full = mimic_formats::Points::new(mimic_formats::Scheme::paper38(), shape(38, 0.0));
    let pj = d.path().join("p.json");
    full.write(&pj).unwrap();
    for ext in ["pts", "ljson", "json"] {
        let q = d.path().join(format!("q.{ext}"));
        let (code, _, err) = run(&["convert".as_ref(), pj.as_os_str(), q.as_os_str()]);
        assert_eq!(code, 0, "{err}");
        let (code, _, err) = run(&[
            "check".as_ref(),
            q.as_os_str(),
            "--same-as".as_ref(),
            pj.as_os_str(),
        ]);
        assert_eq!(code, 0, "{ext}: {err}");
    }
    // Different content: exit 1 and the field named.
    let mut other = track();
    other.rows[1].points[4][1] += 1.0;
    let t3 = d.path().join("t3.csv");
    other.write(&t3).unwrap();
    let (code, _, err) = run(&[
        "check".as_ref(),
        t3.as_os_str(),
        "--same-as".as_ref(),
        t.as_os_str(),
    ]);
    assert_eq!(code, 1);
    assert!(err.contains("rows[1].points[4][1]"), "{err}");
}

#[test]
fn unknown_kind_is_a_usage_error() {
    let (code, _, err) = run(&[
        "check".as_ref(),
        "x.json".as_ref(),
        "--kind".as_ref(),
        "nope".as_ref(),
    ]);
    assert_eq!(code, 2);
    assert!(err.contains("unknown kind"), "{err}");
}
