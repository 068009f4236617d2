//! The shared per-frame math vectors, `formats/testdata/math/per_frame.json`.
//!
//! The tracker is the source of truth for per-frame math; the modeler keeps its own
//! copy for model building and reports (`modeler/pca.py`, `modeler/character.py`),
//! and `modeler/tests/test_vectors.py` holds it to these numbers (1e-9). This test
//! recomputes every output from the file's inputs, so a change of the Rust math
//! shows up here before it silently parts the two languages.
//!
//! Regenerate (after a deliberate change of the math), then commit the file:
//! `MIMIC_REGEN_VECTORS=1 cargo test -p mimic-tracker --test math_vectors`

use std::io::Write;
use std::path::PathBuf;

use mimic_tracker::align::{align_weighted, Similarity};
use mimic_tracker::model::imitation::{imitation_from_sketches, Imitation, SketchOptions};
use mimic_tracker::model::{AdjustParams, AdjustWorkspace, Adjustment, ExpressionModel};
use serde_json::{json, Value};

/// Drift allowed between the committed outputs and a recomputation by the same
/// code (only the compiler's floating-point contractions may differ).
const DRIFT: f64 = 1e-12;

fn vectors_path() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../formats/testdata/math/per_frame.json")
}

/// The character's sketches: `x0`, the plus and the minus ones (flat, l·2).
type Sketches = (Vec<f64>, Vec<Vec<f64>>, Vec<Vec<f64>>);
/// `(s, θ, tx, ty)` of eq. 16.
type Pose = (f64, f64, f64, f64);
/// Everything the outputs are computed from: the model, the shapes to adjust,
/// the sketches and the expressions to imitate.
type Inputs = (ExpressionModel, Vec<Vec<[f64; 2]>>, Sketches, Vec<Vec<f64>>);

// ------------------------------------------------------------------ inputs

/// Deterministic values in [−1, 1] without a random number generator, so that
/// the inputs do not depend on a crate's algorithm.
fn wobble(k: usize) -> f64 {
    ((k as f64 + 1.0) * 12.9898).sin() * ((k as f64 + 1.0) * 4.1414).cos()
}

fn orthonormalise(mut v: Vec<f64>, basis: &[Vec<f64>]) -> Vec<f64> {
    for b in basis {
        let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
        v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
    }
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.into_iter().map(|x| x / n).collect()
}

/// A 7-point face in the model frame (centred, unit RMS radius) and m = 3 modes
/// free of pose (orthogonal to translation, scale and rotation at the mean).
fn make_model() -> ExpressionModel {
    let raw = [
        [-0.9, -0.5],
        [0.9, -0.5],
        [-0.4, -0.45],
        [0.45, -0.4],
        [0.0, 0.1],
        [-0.5, 0.7],
        [0.55, 0.65],
    ];
    let n = raw.len() as f64;
    let (cx, cy) = (
        raw.iter().map(|p| p[0]).sum::<f64>() / n,
        raw.iter().map(|p| p[1]).sum::<f64>() / n,
    );
    let rms = (raw
        .iter()
        .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    let mean: Vec<[f64; 2]> = raw
        .iter()
        .map(|p| [(p[0] - cx) / rms, (p[1] - cy) / rms])
        .collect();
    let flat: Vec<f64> = mean.iter().flat_map(|p| [p[0], p[1]]).collect();
    let mut basis = vec![];
    for v in [
        (0..flat.len())
            .map(|k| (k % 2 == 0) as u8 as f64)
            .collect::<Vec<f64>>(),
        (0..flat.len()).map(|k| (k % 2 == 1) as u8 as f64).collect(),
        flat.clone(),
        mean.iter().flat_map(|p| [-p[1], p[0]]).collect(),
    ] {
        let v = orthonormalise(v, &basis);
        basis.push(v);
    }
    let mut modes = vec![];
    for i in 0..3 {
        let u = orthonormalise(
            (0..flat.len()).map(|k| wobble(100 * i + k)).collect(),
            &basis,
        );
        basis.push(u.clone());
        modes.push(u);
    }
    let weights = vec![1.0, 1.0, 2.0, 2.0, 0.5, 1.5, 1.5];
    ExpressionModel::new(mean, modes, vec![0.04, 0.0144, 0.0025], weights).unwrap()
}

/// Shapes in image pixels: a model shape, an over-exaggerated one (clamped), one
/// with noise outside the model, and one with a point far off.
fn make_shapes(model: &ExpressionModel) -> Vec<Vec<[f64; 2]>> {
    let s = model.sigma().to_vec();
    // (e, pose (s, θ, tx, ty), noise)
    let cases: [([f64; 3], Pose, f64); 4] = [
        (
            [0.5 * s[0], -s[1], 0.25 * s[2]],
            (80.0, 0.2, 320.0, 240.0),
            0.0,
        ),
        (
            [5.0 * s[0], -4.0 * s[1], 1.0 * s[2]],
            (120.0, -0.35, 200.0, 180.0),
            0.0,
        ),
        (
            [-1.5 * s[0], 2.0 * s[1], -3.5 * s[2]],
            (64.0, 0.05, 150.5, 99.25),
            0.03,
        ),
        ([0.0, 0.0, 0.0], (95.0, 2.8, 410.0, 300.0), 0.01),
    ];
    cases
        .iter()
        .enumerate()
        .map(|(c, (e, (sc, th, tx, ty), noise))| {
            let mut v = model.reconstruct(e);
            for (j, p) in v.iter_mut().enumerate() {
                p[0] += noise * wobble(1000 + 10 * c + 2 * j);
                p[1] += noise * wobble(1001 + 10 * c + 2 * j);
            }
            if c == 3 {
                v[4][1] += 0.6; // one point tracked far off
            }
            Similarity::from_params(*sc, *th, *tx, *ty).apply_all(&v)
        })
        .collect()
}

/// A 5-landmark 2D character, m = 3: each sketch drawn at its own place, size and
/// roll, and the minus sketches not the mirror images of the plus ones.
fn make_sketches() -> Sketches {
    let x0 = vec![
        100.0, 120.0, 200.0, 118.0, 150.0, 160.0, 115.0, 210.0, 185.0, 212.0,
    ];
    let sketch = |k: usize, scale: f64, theta: f64, tx: f64, ty: f64| -> Vec<f64> {
        let t = Similarity::from_params(scale, theta, tx, ty);
        x0.chunks(2)
            .enumerate()
            .flat_map(|(j, p)| {
                t.apply([
                    p[0] + 12.0 * wobble(k + 2 * j),
                    p[1] + 12.0 * wobble(k + 2 * j + 1),
                ])
            })
            .collect()
    };
    let plus = vec![
        sketch(200, 1.1, 0.1, -20.0, 5.0),
        sketch(300, 0.9, -0.2, 15.0, 30.0),
        sketch(400, 1.0, 0.0, 0.0, 0.0),
    ];
    let minus = vec![
        sketch(500, 1.3, 0.05, 40.0, -10.0),
        sketch(600, 1.0, 0.3, -5.0, 0.0),
        sketch(700, 0.8, -0.1, 60.0, 60.0),
    ];
    (x0, plus, minus)
}

// ------------------------------------------------------------------ outputs

fn pts(v: &[[f64; 2]]) -> Value {
    json!(v.iter().map(|p| vec![p[0], p[1]]).collect::<Vec<_>>())
}

fn flat_pts(v: &[f64]) -> Value {
    json!(v.chunks(2).map(|p| vec![p[0], p[1]]).collect::<Vec<_>>())
}

/// The paper's per-frame steps (sec. 3.2, 3.3 steps 1–2), one primitive each.
fn adjustment_case(model: &ExpressionModel, shape: &[[f64; 2]]) -> Value {
    let a = align_weighted(shape, model.mean(), model.weights()).unwrap();
    let aligned = a.apply_all(shape);
    let e = model.project(&aligned);
    let mut clamped = e.clone();
    model.clamp(&mut clamped, 3.0);
    let recon = model.reconstruct(&clamped);
    let adjusted = a.inverse().apply_all(&recon);
    let (s, theta, tx, ty) = a.params();
    json!({
        "shape": pts(shape),
        "alignment": {"s": s, "theta": theta, "tx": tx, "ty": ty},
        "aligned": pts(&aligned),
        "e": e,
        "e_clamped": clamped,
        "reconstruction": pts(&recon),
        "adjusted": pts(&adjusted),
    })
}

fn imitation_json(im: &Imitation) -> Value {
    let m = im.m();
    let mut v = json!({
        "mean": flat_pts(im.mean()),
        "modes": (0..m).map(|i| flat_pts(im.mode(i))).collect::<Vec<_>>(),
        "sigma": im.sigma(),
    });
    if let Some(sn) = im.sigma_negative() {
        v["modes_negative"] = json!((0..m)
            .map(|i| flat_pts(im.negative_mode(i).unwrap()))
            .collect::<Vec<_>>());
        v["sigma_negative"] = json!(sn);
    }
    v
}

fn imitations(x0: &[f64], plus: &[Vec<f64>], minus: &[Vec<f64>]) -> (Imitation, Imitation) {
    let sym = imitation_from_sketches(
        x0,
        plus,
        minus,
        2,
        &SketchOptions {
            align: true,
            asymmetric: false,
        },
    )
    .unwrap();
    let asym = imitation_from_sketches(
        x0,
        plus,
        minus,
        2,
        &SketchOptions {
            align: true,
            asymmetric: true,
        },
    )
    .unwrap();
    (sym, asym)
}

fn character_json(
    model: &ExpressionModel,
    x0: &[f64],
    plus: &[Vec<f64>],
    minus: &[Vec<f64>],
    es: &[Vec<f64>],
) -> Value {
    let (sym, asym) = imitations(x0, plus, minus);
    let shapes: Vec<Value> = es
        .iter()
        .map(|e| {
            json!({
                "e": e,
                "symmetric": flat_pts(&sym.character_shape(e, model.sigma())),
                "asymmetric": flat_pts(&asym.character_shape(e, model.sigma())),
            })
        })
        .collect();
    json!({
        "face_eigenvalues": model.eigenvalues(),
        "x0": flat_pts(x0),
        "x_plus": plus.iter().map(|x| flat_pts(x)).collect::<Vec<_>>(),
        "x_minus": minus.iter().map(|x| flat_pts(x)).collect::<Vec<_>>(),
        "symmetric": imitation_json(&sym),
        "asymmetric": imitation_json(&asym),
        "shapes": shapes,
    })
}

fn model_json(model: &ExpressionModel) -> Value {
    json!({
        "mean": pts(model.mean()),
        "eigen_expressions": (0..model.m()).map(|i| flat_pts(model.mode(i))).collect::<Vec<_>>(),
        "eigenvalues": model.eigenvalues(),
        "weights": model.weights(),
    })
}

/// Every output, from the inputs alone.
fn compute(
    model: &ExpressionModel,
    shapes: &[Vec<[f64; 2]>],
    sketches: &Sketches,
    es: &[Vec<f64>],
) -> Value {
    json!({
        "about": "Per-frame math of the tracker (the source of truth) for a 7-point expression model (m = 3) and a 5-landmark character (m = 3). Generated by tracker/tests/math_vectors.rs; do not edit.",
        "regenerate": "MIMIC_REGEN_VECTORS=1 cargo test -p mimic-tracker --test math_vectors",
        "model": model_json(model),
        "adjustment": shapes.iter().map(|s| adjustment_case(model, s)).collect::<Vec<_>>(),
        "character": character_json(model, &sketches.0, &sketches.1, &sketches.2, es),
    })
}

fn expressions(model: &ExpressionModel) -> Vec<Vec<f64>> {
    let s = model.sigma();
    vec![
        vec![0.0, 0.0, 0.0],
        vec![3.0 * s[0], 0.0, 0.0],
        vec![0.0, -3.0 * s[1], 0.0],
        vec![1.2 * s[0], -0.7 * s[1], 2.9 * s[2]],
        vec![-2.0 * s[0], 2.5 * s[1], -s[2]],
    ]
}

// ------------------------------------------------------------------ reading back

fn get<'a>(v: &'a Value, key: &str) -> &'a Value {
    v.get(key)
        .unwrap_or_else(|| panic!("{}: no field {key}", vectors_path().display()))
}

fn nums(v: &Value) -> Vec<f64> {
    match v {
        Value::Number(x) => vec![x.as_f64().unwrap()],
        Value::Array(a) => a.iter().flat_map(nums).collect(),
        other => panic!(
            "{}: expected numbers, found {other}",
            vectors_path().display()
        ),
    }
}

fn points(v: &Value) -> Vec<[f64; 2]> {
    nums(v).chunks(2).map(|p| [p[0], p[1]]).collect()
}

fn list(v: &Value) -> &Vec<Value> {
    v.as_array()
        .unwrap_or_else(|| panic!("{}: expected a list, found {v}", vectors_path().display()))
}

/// The inputs as the file holds them (not as `make_*` would make them today).
fn read_inputs(v: &Value) -> Inputs {
    let m = get(v, "model");
    let modes: Vec<Vec<f64>> = list(get(m, "eigen_expressions")).iter().map(nums).collect();
    let model = ExpressionModel::new(
        points(get(m, "mean")),
        modes,
        nums(get(m, "eigenvalues")),
        nums(get(m, "weights")),
    )
    .unwrap();
    let shapes = list(get(v, "adjustment"))
        .iter()
        .map(|c| points(get(c, "shape")))
        .collect();
    let c = get(v, "character");
    let sketches = (
        nums(get(c, "x0")),
        list(get(c, "x_plus")).iter().map(nums).collect(),
        list(get(c, "x_minus")).iter().map(nums).collect(),
    );
    let es = list(get(c, "shapes"))
        .iter()
        .map(|s| nums(get(s, "e")))
        .collect();
    (model, shapes, sketches, es)
}

/// Largest difference between two JSON trees of the same layout; panics (naming
/// the path) where the layout differs.
fn max_diff(a: &Value, b: &Value, path: &str) -> f64 {
    match (a, b) {
        (Value::Number(x), Value::Number(y)) => (x.as_f64().unwrap() - y.as_f64().unwrap()).abs(),
        (Value::Array(x), Value::Array(y)) => {
            assert_eq!(x.len(), y.len(), "{path}: lengths differ");
            x.iter()
                .zip(y)
                .enumerate()
                .map(|(i, (p, q))| max_diff(p, q, &format!("{path}[{i}]")))
                .fold(0.0, f64::max)
        }
        (Value::Object(x), Value::Object(y)) => {
            let mut kx: Vec<&String> = x.keys().collect();
            let mut ky: Vec<&String> = y.keys().collect();
            kx.sort();
            ky.sort();
            assert_eq!(kx, ky, "{path}: fields differ");
            x.iter()
                .map(|(k, p)| max_diff(p, &y[k], &format!("{path}.{k}")))
                .fold(0.0, f64::max)
        }
        _ => {
            assert_eq!(a, b, "{path}: values differ");
            0.0
        }
    }
}

fn write_atomically(path: &std::path::Path, text: &str) {
    let dir = path.parent().unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let mut tmp = tempfile::NamedTempFile::new_in(dir).unwrap();
    tmp.write_all(text.as_bytes()).unwrap();
    tmp.persist(path).unwrap();
}

/// The committed vectors, regenerated first (once, before any test reads them)
/// when `MIMIC_REGEN_VECTORS=1`.
fn stored() -> Value {
    static REGEN: std::sync::Once = std::sync::Once::new();
    let path = vectors_path();
    REGEN.call_once(|| {
        if std::env::var("MIMIC_REGEN_VECTORS").as_deref() == Ok("1") {
            let model = make_model();
            let out = compute(
                &model,
                &make_shapes(&model),
                &make_sketches(),
                &expressions(&model),
            );
            write_atomically(&path, &(serde_json::to_string_pretty(&out).unwrap() + "\n"));
            eprintln!("wrote {}", path.display());
        }
    });
    let text = std::fs::read_to_string(&path).unwrap_or_else(|e| panic!("{}: {e}", path.display()));
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", path.display()))
}

#[test]
fn per_frame_vectors_match_the_tracker() {
    let path = vectors_path();
    let stored = stored();
    let (model, shapes, sketches, es) = read_inputs(&stored);
    let again = compute(&model, &shapes, &sketches, &es);
    let d = max_diff(&stored, &again, "");
    assert!(
        d < DRIFT,
        "{}: the tracker's math drifted by {d} (regenerate only if the change is meant)",
        path.display()
    );
}

/// The vectors are worth holding Python to only if they exercise what they claim:
/// a clamp that bites, and the paper's single-pass adjustment giving the same shape.
#[test]
fn vectors_exercise_the_clamp_and_equal_the_paper_adjustment() {
    let stored = stored();
    let (model, shapes, _, _) = read_inputs(&stored);
    let cases = list(get(&stored, "adjustment"));
    let clamped = cases
        .iter()
        .filter(|c| nums(get(c, "e")) != nums(get(c, "e_clamped")))
        .count();
    assert!(clamped >= 1, "no case is clamped by eq. 7");
    let mut ws = AdjustWorkspace::new(&model);
    let mut out = Adjustment::default();
    for (c, shape) in cases.iter().zip(&shapes) {
        model
            .adjust_with(
                &mut ws,
                shape,
                &vec![1.0; model.n()],
                &AdjustParams::paper(),
                &mut out,
            )
            .unwrap();
        let want = points(get(c, "adjusted"));
        let d = out
            .shape
            .iter()
            .zip(&want)
            .map(|(p, q)| (p[0] - q[0]).abs().max((p[1] - q[1]).abs()))
            .fold(0.0, f64::max);
        assert!(
            d < 1e-9,
            "paper adjustment differs from the primitives by {d}"
        );
        let de = out
            .e
            .iter()
            .zip(nums(get(c, "e_clamped")))
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(de < 1e-9, "paper adjustment's e differs by {de}");
    }
    // The asymmetric character passes through every drawn sketch (aligned) at ±3σ.
    let ch = get(&stored, "character");
    let asym = get(ch, "asymmetric");
    let shapes = list(get(ch, "shapes"));
    let at_plus = nums(get(&shapes[1], "asymmetric"));
    let mode0: Vec<f64> = nums(&list(get(asym, "modes"))[0]);
    let sigma0 = nums(get(asym, "sigma"))[0];
    let mean = nums(get(asym, "mean"));
    for ((u, x), m) in at_plus.iter().zip(&mean).zip(&mode0) {
        assert!((u - (x + 3.0 * sigma0 * m)).abs() < 1e-9);
    }
}
