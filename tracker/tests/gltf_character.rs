//! A glTF head read directly (`mimic_formats::gltf`, `load::load_character`):
//! the imitation made on load matches what `modeler character3d head.glb`
//! wrote for the same file (formats/testdata/gltf, made by make_head.py there).

use std::path::{Path, PathBuf};

use mimic_formats::{Character, ExpressionModel, Slot};
use mimic_tracker::load::{load_character, read_character};

fn testdata(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../formats/testdata/gltf")
        .join(name)
}

fn model() -> ExpressionModel {
    let p = Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz");
    ExpressionModel::read(p, None).unwrap()
}

fn max_diff(a: &[[f64; 3]], b: &[[f64; 3]]) -> f64 {
    assert_eq!(a.len(), b.len());
    a.iter()
        .flatten()
        .zip(b.iter().flatten())
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_imitation_made_on_load_matches_the_modelers() {
    let model = model();
    let rust = read_character(&testdata("head.glb"), &model).unwrap();
    let py = Character::read(testdata("head.json")).unwrap();
    assert_eq!(rust.dims, 3);
    assert_eq!(rust.landmarks, py.landmarks);
    assert_eq!(rust.mesh, py.mesh, "the same welded triangles");
    assert_eq!(rust.model.m, model.m());
    assert_eq!(rust.canvas, [640.0, 480.0]);
    assert!(rust.strokes.is_empty());
    for slot in Slot::all(model.m()) {
        let d = max_diff(
            &rust.sketch(slot).unwrap().landmarks,
            &py.sketch(slot).unwrap().landmarks,
        );
        assert!(d < 1e-6, "sketch {slot}: {d}");
    }
    let (ri, pi) = (rust.imitation.unwrap(), py.imitation.unwrap());
    let mut worst = max_diff(&ri.mean, &pi.mean);
    for (a, b) in ri.modes.iter().zip(&pi.modes) {
        worst = worst.max(max_diff(a, b));
    }
    for (a, b) in ri.sigma.iter().zip(&pi.sigma) {
        worst = worst.max((a - b).abs());
    }
    assert_eq!(ri.modes.len(), pi.modes.len());
    eprintln!("max |Rust - modeler| over mean, modes, sigma: {worst:e}");
    assert!(worst < 1e-6, "{worst}");
}

#[test]
fn a_glb_loads_as_a_character_ready_to_draw() {
    let model = model();
    let c = load_character(&testdata("head.glb"), &model).unwrap();
    assert_eq!((c.dims, c.name.as_str()), (3, "head"));
    // y flipped once: the JSON the modeler wrote loads to the same rest shape.
    let j = load_character(&testdata("head.json"), &model).unwrap();
    let d = c
        .rest_shape()
        .iter()
        .zip(j.rest_shape())
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(d < 1e-6, "{d}");
    let panel = c.render(c.rest_shape(), 64, 48, 4.0);
    assert_eq!((panel.width(), panel.height()), (64, 48));
}

#[test]
fn bad_heads_are_one_line_errors_naming_the_file() {
    let model = model();
    let dir = tempfile::tempdir().unwrap();
    let junk = dir.path().join("junk.glb");
    std::fs::write(&junk, b"glTF not really").unwrap();
    let missing = dir.path().join("missing.glb");
    for p in [&junk, &missing] {
        let e = load_character(p, &model).err().unwrap();
        assert!(
            e.contains(&p.display().to_string()) && !e.contains('\n'),
            "{e}"
        );
    }
    // The default model has m = 10: a model with more modes misses slots.
    let mut more = model.clone();
    more.eigenvalues.push(1e-3);
    more.eigen_expressions
        .push(more.eigen_expressions[0].clone());
    let e = read_character(&testdata("head.glb"), &more).unwrap_err();
    assert!(
        e.contains("head.glb") && e.contains("+11, -11 missing"),
        "{e}"
    );
}
