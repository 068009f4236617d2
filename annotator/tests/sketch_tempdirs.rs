//! The sketch window runs the modeler on a copy of the document in a temporary
//! folder; the folder is gone once the run is over, whether it succeeded or
//! failed. A stand-in modeler (`sh`) reports where its input was.

use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use mimic_annotator::sketch::{ModelerCommand, SketchMode};

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default")
}

/// A "modeler" that runs `script` with `$1` the command, `$2` its input file.
fn fake_modeler(script: &str) -> ModelerCommand {
    ModelerCommand {
        program: PathBuf::from("sh"),
        prefix: vec!["-c".into(), script.into(), "fake-modeler".into()],
    }
}

fn boy() -> SketchMode {
    let a = assets();
    SketchMode::open(a.join("boy.json"), a.join("model.npz"), None).unwrap()
}

/// The job's result, once the modeler's thread has sent it.
fn wait(m: &SketchMode) -> Result<(mimic_formats::Character, Vec<String>), String> {
    let job = m.job.as_ref().expect("a job was started");
    let t0 = Instant::now();
    loop {
        if let Some(r) = job.poll() {
            return r;
        }
        assert!(
            t0.elapsed() < Duration::from_secs(30),
            "the job never ended"
        );
        std::thread::sleep(Duration::from_millis(10));
    }
}

/// The folder of the input file named at the end of `text`, checked to be a
/// temporary one of ours.
fn input_folder(text: &str, file: &str) -> PathBuf {
    let at = text
        .find('/')
        .unwrap_or_else(|| panic!("no path in {text:?}"));
    let inp = PathBuf::from(text[at..].trim());
    assert_eq!(inp.file_name().unwrap(), file, "{text:?}");
    let dir = inp.parent().unwrap().to_path_buf();
    assert!(
        dir.file_name()
            .unwrap()
            .to_string_lossy()
            .starts_with("mimic-sketch-"),
        "{}",
        dir.display()
    );
    dir
}

#[test]
fn a_failed_build_leaves_no_temporary_folder() {
    let mut m = boy();
    m.modeler = fake_modeler(r#"test -f "$2" || exit 9; echo "$2" >&2; exit 3"#);
    m.start_build().unwrap();
    let err = wait(&m).unwrap_err();
    assert!(err.contains("exit status: 3"), "{err}");
    let dir = input_folder(&err, "in.json");
    assert!(!dir.exists(), "{} is left behind", dir.display());
}

#[test]
fn a_successful_build_leaves_no_temporary_folder() {
    let mut m = boy();
    // `character IN --model M -o OUT`: the input back as the output.
    m.modeler = fake_modeler(r#"echo "warning: $2" >&2; cp "$2" "$6""#);
    m.start_build().unwrap();
    let (c, warnings) = wait(&m).unwrap();
    assert_eq!(c.sketches.len(), m.character().sketches.len());
    let dir = input_folder(&warnings.join(" "), "in.json");
    assert!(!dir.exists(), "{} is left behind", dir.display());
}

#[test]
fn a_failed_svg_export_leaves_no_temporary_folder() {
    let mut m = boy();
    m.modeler = fake_modeler(r#"test -f "$2" || exit 9; echo "$2" >&2; exit 3"#);
    let out = tempfile::tempdir().unwrap();
    let err = m.export_svg(&out.path().join("svg")).unwrap_err();
    let dir = input_folder(&err, "character.json");
    assert!(!dir.exists(), "{} is left behind", dir.display());
}
