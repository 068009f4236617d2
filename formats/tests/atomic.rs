//! Atomic writes (SPEC.md, "Atomic writes"): a failed write leaves an existing
//! target untouched, and leaves no temporary file behind.

mod common;

use common::*;
use mimic_formats::*;

#[test]
fn write_into_missing_folder_fails_cleanly() {
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("no/such/folder/m.npz");
    let e = model().write(&target).unwrap_err();
    assert!(e.path.contains("m.npz"), "{e}");
    assert!(!target.exists());
}

#[test]
fn invalid_content_leaves_the_old_file() {
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("m.npz");
    model().write(&target).unwrap();
    let before = std::fs::read(&target).unwrap();
    let mut bad = model();
    bad.weights[0] = f64::NAN;
    assert!(bad.write(&target).is_err());
    assert_eq!(std::fs::read(&target).unwrap(), before);
    let s = d.path().join("s.json");
    samples().write(&s).unwrap();
    let before = std::fs::read(&s).unwrap();
    let mut bad = samples();
    bad.samples[0].points.clear();
    assert!(bad.write(&s).is_err());
    assert_eq!(std::fs::read(&s).unwrap(), before);
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names.len(), 2, "no temporaries left: {names:?}");
}

#[test]
fn failed_rename_leaves_the_old_target() {
    // A target that is a non-empty folder cannot be replaced by a rename: the
    // write fails after the temporary file was written, and nothing changes.
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("t.csv");
    std::fs::create_dir(&target).unwrap();
    std::fs::write(target.join("keep"), b"x").unwrap();
    assert!(track().write(&target).is_err());
    assert_eq!(std::fs::read(target.join("keep")).unwrap(), b"x");
    let names: Vec<_> = std::fs::read_dir(d.path())
        .unwrap()
        .flatten()
        .map(|e| e.file_name())
        .collect();
    assert_eq!(names.len(), 1, "no temporaries left: {names:?}");
}

#[test]
fn successful_write_replaces_the_target() {
    let d = tempfile::tempdir().unwrap();
    let target = d.path().join("p.json");
    std::fs::write(&target, b"old").unwrap();
    points().write(&target).unwrap();
    assert_eq!(Points::read(&target, None).unwrap(), points());
}
