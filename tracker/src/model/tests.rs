//! Tests of the expression model, sparse estimation and imitation on synthetic
//! models with known answers.

use super::imitation::*;
use super::sparse::*;
use super::*;
use crate::align::Similarity;
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

pub(crate) const LAMBDA: [f64; 10] = [
    0.04, 0.025, 0.015, 0.01, 0.006, 0.004, 0.0025, 0.0015, 0.001, 0.0006,
];

/// 38 face-like points: contour, brows, eyes, nose, mouth; centred, unit RMS.
pub(crate) fn face_mean() -> Vec<[f64; 2]> {
    let mut p = Vec::new();
    for i in 0..12 {
        // jaw line, ear to ear
        let t = std::f64::consts::PI * (0.05 + 0.9 * i as f64 / 11.0);
        p.push([-t.cos(), 0.2 + 1.1 * t.sin()]);
    }
    for side in [-1.0, 1.0] {
        for k in 0..3 {
            p.push([
                side * (0.25 + 0.2 * k as f64),
                -0.55 - 0.05 * (1 - (k - 1_i32).abs()) as f64,
            ]); // brow
        }
        for k in 0..4 {
            let t = std::f64::consts::FRAC_PI_2 * k as f64;
            p.push([side * 0.45 + 0.15 * t.cos(), -0.3 + 0.06 * t.sin()]); // eye
        }
    }
    for k in 0..4 {
        p.push([0.0, -0.25 + 0.12 * k as f64]); // nose bridge
    }
    p.push([-0.12, 0.25]);
    p.push([0.12, 0.25]);
    for k in 0..6 {
        let t = std::f64::consts::TAU * k as f64 / 6.0;
        p.push([0.3 * t.cos(), 0.6 + 0.12 * t.sin()]); // mouth
    }
    assert_eq!(p.len(), 38);
    normalise(&mut p);
    p
}

fn normalise(p: &mut [[f64; 2]]) {
    let n = p.len() as f64;
    let cx = p.iter().map(|q| q[0]).sum::<f64>() / n;
    let cy = p.iter().map(|q| q[1]).sum::<f64>() / n;
    let r = (p
        .iter()
        .map(|q| (q[0] - cx).powi(2) + (q[1] - cy).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    for q in p.iter_mut() {
        *q = [(q[0] - cx) / r, (q[1] - cy) / r];
    }
}

/// Gram–Schmidt of `v` against `basis` (orthonormal), then normalised.
fn orthonormalise(mut v: Vec<f64>, basis: &[Vec<f64>]) -> Vec<f64> {
    for _ in 0..2 {
        for b in basis {
            let d: f64 = v.iter().zip(b).map(|(x, y)| x * y).sum();
            v.iter_mut().zip(b).for_each(|(x, y)| *x -= d * y);
        }
    }
    let n = v.iter().map(|x| x * x).sum::<f64>().sqrt();
    v.iter_mut().for_each(|x| *x /= n);
    v
}

/// Random orthonormal modes orthogonal to the similarity directions at the mean
/// (translations, scale, rotation), as tangent-space PCA of aligned shapes gives.
pub(crate) fn random_model(seed: u64, m: usize) -> ExpressionModel {
    let mean = face_mean();
    let n = mean.len();
    let mut rng = StdRng::seed_from_u64(seed);
    let mut basis: Vec<Vec<f64>> = Vec::new();
    let tx: Vec<f64> = (0..2 * n)
        .map(|k| if k % 2 == 0 { 1.0 } else { 0.0 })
        .collect();
    let ty: Vec<f64> = (0..2 * n)
        .map(|k| if k % 2 == 1 { 1.0 } else { 0.0 })
        .collect();
    let sc: Vec<f64> = mean.iter().flat_map(|p| [p[0], p[1]]).collect();
    let ro: Vec<f64> = mean.iter().flat_map(|p| [-p[1], p[0]]).collect();
    for v in [tx, ty, sc, ro] {
        let v = orthonormalise(v, &basis);
        basis.push(v);
    }
    let mut modes = Vec::new();
    for _ in 0..m {
        let v: Vec<f64> = (0..2 * n).map(|_| rng.gen_range(-1.0..1.0)).collect();
        let v = orthonormalise(v, &basis);
        basis.push(v.clone());
        modes.push(v);
    }
    let weights: Vec<f64> = (0..n).map(|j| 0.5 + (j % 3) as f64 * 0.5).collect();
    ExpressionModel::new(mean, modes, LAMBDA[..m].to_vec(), weights).unwrap()
}

pub(crate) fn random_e(rng: &mut impl Rng, model: &ExpressionModel, within: f64) -> Vec<f64> {
    model
        .sigma()
        .iter()
        .map(|s| rng.gen_range(-within..within) * s)
        .collect()
}

fn max_err(a: &[[f64; 2]], b: &[[f64; 2]], idx: impl Iterator<Item = usize>) -> f64 {
    idx.map(|j| (a[j][0] - b[j][0]).hypot(a[j][1] - b[j][1]))
        .fold(0.0, f64::max)
}

/// The adjustment run to its fixed point (the default stops at 3e-4 model units,
/// about 0.01 px, which is all a tracked frame needs): the tests of exactness.
fn adjust_converged(model: &ExpressionModel, shape: &[[f64; 2]], conf: &[f64]) -> Adjustment {
    let params = AdjustParams {
        tolerance: 1e-12,
        max_iterations: 200,
        ..AdjustParams::default()
    };
    let mut out = Adjustment::default();
    model
        .adjust_with(
            &mut AdjustWorkspace::new(model),
            shape,
            conf,
            &params,
            &mut out,
        )
        .unwrap();
    out
}

fn image_pose() -> Similarity {
    // model → image: a 60 px RMS face, rolled 0.2 rad, at (160, 120)
    Similarity::from_params(60.0, 0.2, 160.0, 120.0)
}

#[test]
fn project_reconstruct_roundtrip_and_clamp() {
    let model = random_model(1, 10);
    let mut rng = StdRng::seed_from_u64(11);
    let e = random_e(&mut rng, &model, 3.0);
    let back = model.project(&model.reconstruct(&e));
    for (a, b) in e.iter().zip(&back) {
        assert!((a - b).abs() < 1e-12);
    }
    let mut big: Vec<f64> = model
        .sigma()
        .iter()
        .enumerate()
        .map(|(i, s)| if i % 2 == 0 { 5.0 * s } else { -4.0 * s })
        .collect();
    big[3] = 0.5 * model.sigma()[3];
    big[5] = f64::NAN;
    model.clamp(&mut big, 3.0);
    for (i, (x, s)) in big.iter().zip(model.sigma()).enumerate() {
        match i {
            3 => assert!((x - 0.5 * s).abs() < 1e-15),
            5 => assert_eq!(*x, 0.0),
            _ if i % 2 == 0 => assert!((x - 3.0 * s).abs() < 1e-15),
            _ => assert!((x + 3.0 * s).abs() < 1e-15),
        }
    }
    let mut e2 = vec![model.sigma()[0] * 2.5; 10];
    model.clamp(&mut e2, 2.0);
    assert!((e2[0] - 2.0 * model.sigma()[0]).abs() < 1e-15);
}

#[test]
fn validation_rejects_bad_models() {
    let good = random_model(2, 3);
    let mean = good.mean().to_vec();
    let modes: Vec<Vec<f64>> = (0..3).map(|i| good.mode(i).to_vec()).collect();
    let lam = good.eigenvalues().to_vec();
    let w = good.weights().to_vec();
    assert!(ExpressionModel::new(mean.clone(), modes.clone(), lam.clone(), w.clone()).is_ok());
    let mut m2 = modes.clone();
    m2[1] = modes[0].clone();
    assert!(matches!(
        ExpressionModel::new(mean.clone(), m2, lam.clone(), w.clone()),
        Err(ModelError::NotOrthonormal { .. })
    ));
    let mut m3 = modes.clone();
    m3[2].iter_mut().for_each(|x| *x *= 1.01);
    assert!(matches!(
        ExpressionModel::new(mean.clone(), m3, lam.clone(), w.clone()),
        Err(ModelError::NotOrthonormal { .. })
    ));
    assert!(matches!(
        ExpressionModel::new(mean.clone(), modes.clone(), vec![1.0, 0.0, 1.0], w.clone()),
        Err(ModelError::BadEigenvalue { i: 1, .. })
    ));
    assert!(matches!(
        ExpressionModel::new(mean.clone(), modes.clone(), lam.clone(), vec![0.0; 38]),
        Err(ModelError::BadWeights)
    ));
    assert!(matches!(
        ExpressionModel::new(mean.clone(), modes.clone(), lam[..2].to_vec(), w.clone()),
        Err(ModelError::Shape { .. })
    ));
    assert!(matches!(
        ExpressionModel::new(vec![[1.0, 1.0]; 38], vec![], vec![], w.clone()),
        Err(ModelError::Align(_))
    ));
    assert!(matches!(
        ExpressionModel::new(vec![[0.0, 0.0]], vec![], vec![], vec![1.0]),
        Err(ModelError::TooFewPoints(1))
    ));
}

#[test]
fn adjust_recovers_exact_expression_and_shape() {
    let model = random_model(3, 10);
    let mut rng = StdRng::seed_from_u64(33);
    let (mut worst_e, mut worst_px) = (0.0f64, 0.0f64);
    for _ in 0..5 {
        let e = random_e(&mut rng, &model, 2.9);
        let pose = image_pose();
        let truth = pose.apply_all(&model.reconstruct(&e));
        let conf: Vec<f64> = (0..38).map(|_| rng.gen_range(0.3..1.0)).collect();
        for c in [vec![1.0; 38], conf] {
            // The default tolerance: within a hundredth of a pixel (a 60 px face).
            let quick = model.adjust(&truth, &c).unwrap();
            let quick_px = max_err(&quick.shape, &truth, 0..38);
            assert!(
                quick_px < 0.02 && quick.iterations < 12,
                "default stop: {quick_px} px after {} iterations",
                quick.iterations
            );
            let adj = adjust_converged(&model, &truth, &c);
            for (a, b) in adj.e.iter().zip(&e) {
                assert!((a - b).abs() < 1e-6, "e {:?} vs {:?}", adj.e, e);
                worst_e = worst_e.max((a - b).abs());
            }
            worst_px = worst_px.max(max_err(&adj.shape, &truth, 0..38));
            assert!(max_err(&adj.shape, &truth, 0..38) < 1e-4);
            let inv = adj.alignment.inverse();
            let (ds, dr) = ((inv.scale() - 60.0).abs(), (inv.rotation() - 0.2).abs());
            assert!(
                ds < 1e-4 && dr < 1e-6,
                "scale off {ds}, roll off {dr}, {} iterations",
                adj.iterations
            );
            assert!(adj
                .point_weights
                .iter()
                .zip(&c)
                .all(|(w, c)| (w - c).abs() < 1e-9));
        }
    }
    eprintln!("adjust on exact model shapes: |Δe| ≤ {worst_e:.1e}, shape ≤ {worst_px:.1e} px");
    // The paper's single pass (align to the mean) is only approximately right
    // for a strong expression: the shrinkage bias the iteration removes.
    let e: Vec<f64> = model.sigma().iter().map(|s| 2.9 * s).collect();
    let truth = image_pose().apply_all(&model.reconstruct(&e));
    let mut ws = AdjustWorkspace::new(&model);
    let mut out = Adjustment::default();
    model
        .adjust_with(
            &mut ws,
            &truth,
            &[1.0; 38],
            &AdjustParams::paper(),
            &mut out,
        )
        .unwrap();
    let bias = out
        .e
        .iter()
        .zip(&e)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max);
    assert!(bias > 1e-4, "paper pass bias {bias}");
    // and it is still a good first answer
    assert!(bias < 0.05 * model.sigma()[0] * 3.0);
}

/// The clean shape, the corrupted one, the moved points and the true e.
type Corrupted = (Vec<[f64; 2]>, Vec<[f64; 2]>, Vec<usize>, Vec<f64>);

/// A shape from known e under the test pose, plus noise, with `bad` points moved
/// by 20–40 px in random directions.
fn corrupted(model: &ExpressionModel, seed: u64, bad: usize) -> Corrupted {
    let mut rng = StdRng::seed_from_u64(seed);
    let e = random_e(&mut rng, model, 2.5);
    let truth = image_pose().apply_all(&model.reconstruct(&e));
    let mut obs: Vec<[f64; 2]> = truth
        .iter()
        .map(|p| {
            [
                p[0] + rng.gen_range(-0.5..0.5),
                p[1] + rng.gen_range(-0.5..0.5),
            ]
        })
        .collect();
    let mut idx: Vec<usize> = (0..model.n()).collect();
    for i in 0..bad {
        let j = rng.gen_range(i..idx.len());
        idx.swap(i, j);
    }
    let bad_idx = idx[..bad].to_vec();
    for &j in &bad_idx {
        let (r, t) = (
            rng.gen_range(20.0..40.0),
            rng.gen_range(0.0..std::f64::consts::TAU),
        );
        obs[j][0] += r * f64::cos(t);
        obs[j][1] += r * f64::sin(t);
    }
    (truth, obs, bad_idx, e)
}

#[test]
fn low_confidence_outliers_do_not_spoil_the_good_points() {
    let model = random_model(4, 10);
    let mut ws = AdjustWorkspace::new(&model);
    let mut out = Adjustment::default();
    for seed in 0..8 {
        let (truth, obs, bad, _) = corrupted(&model, 100 + seed, 12); // ~ a third of 38
        let mut conf = vec![0.9; 38];
        for &j in &bad {
            conf[j] = 0.05;
        }
        let good: Vec<usize> = (0..38).filter(|j| !bad.contains(j)).collect();
        model
            .adjust_with(&mut ws, &obs, &conf, &AdjustParams::default(), &mut out)
            .unwrap();
        let err_good = max_err(&out.shape, &truth, good.iter().copied());
        let err_bad = max_err(&out.shape, &truth, bad.iter().copied());
        // noise is ±0.5 px per coordinate; the displaced points were 20–40 px off
        assert!(
            err_good < 1.5,
            "seed {seed}: good points off by {err_good} px"
        );
        assert!(
            err_bad < 3.0,
            "seed {seed}: displaced points still {err_bad} px off"
        );
        // the paper's plain pass with equal confidences does far worse
        let mut plain = Adjustment::default();
        model
            .adjust_with(
                &mut ws,
                &obs,
                &[1.0; 38],
                &AdjustParams::paper(),
                &mut plain,
            )
            .unwrap();
        let plain_good = max_err(&plain.shape, &truth, good.iter().copied());
        assert!(
            plain_good > 2.0 * err_good,
            "seed {seed}: plain {plain_good} vs {err_good}"
        );
    }
}

#[test]
fn irls_rejects_outliers_with_equal_confidence() {
    let model = random_model(5, 10);
    let mut ws = AdjustWorkspace::new(&model);
    let mut out = Adjustment::default();
    let mut worst: f64 = 0.0;
    for seed in 0..8 {
        let (truth, obs, bad, _) = corrupted(&model, 200 + seed, 12);
        model
            .adjust_with(
                &mut ws,
                &obs,
                &[1.0; 38],
                &AdjustParams::default(),
                &mut out,
            )
            .unwrap();
        let err_all = max_err(&out.shape, &truth, 0..38);
        let err_bad = max_err(&out.shape, &truth, bad.iter().copied());
        worst = worst.max(err_all);
        assert!(
            err_bad < 3.0,
            "seed {seed}: corrupted points {err_bad} px from truth"
        );
        assert!(err_all < 3.0, "seed {seed}: {err_all}");
        // the outliers are flagged: zero weight, large residual
        for &j in &bad {
            assert!(
                out.point_weights[j] < 0.05,
                "seed {seed}: point {j} weight {}",
                out.point_weights[j]
            );
            assert!(out.residuals[j] > 15.0);
        }
        // without re-weighting the same input leaves them far off
        let p = AdjustParams {
            robust: RobustLoss::None,
            ..AdjustParams::default()
        };
        let mut ls = Adjustment::default();
        model
            .adjust_with(&mut ws, &obs, &[1.0; 38], &p, &mut ls)
            .unwrap();
        assert!(max_err(&ls.shape, &truth, bad.iter().copied()) > 2.0 * err_bad);
    }
    eprintln!(
        "IRLS, 12 of 38 points 20–40 px off, equal confidence: worst point error {worst:.2} px"
    );
}

#[test]
fn missing_points_are_filled_and_weighted_projection_helps() {
    let model = random_model(6, 10);
    let mut rng = StdRng::seed_from_u64(66);
    let e = random_e(&mut rng, &model, 2.5);
    let truth = image_pose().apply_all(&model.reconstruct(&e));
    let mut obs = truth.clone();
    let mut conf = vec![1.0; 38];
    for j in [3, 10, 20, 30, 35] {
        obs[j] = [f64::NAN, f64::NAN];
        conf[j] = 1.0;
    }
    obs[7] = [obs[7][0] + 25.0, obs[7][1]];
    conf[7] = 0.0;
    let adj = model.adjust(&obs, &conf).unwrap();
    assert!(
        max_err(&adj.shape, &truth, 0..38) < 1e-3,
        "{}",
        max_err(&adj.shape, &truth, 0..38)
    );
    assert!(
        adj.residuals[3].is_infinite()
            && adj.point_weights[3] == 0.0
            && adj.point_weights[7] == 0.0
    );

    // Uneven confidence without re-weighting: the weighted projection beats the
    // plain one (which lets the unreliable point leak into every mode).
    let mut obs2 = truth.clone();
    obs2[12][1] += 15.0;
    let mut conf2 = vec![1.0; 38];
    conf2[12] = 0.01;
    let mut ws = AdjustWorkspace::new(&model);
    let (mut wls, mut plain) = (Adjustment::default(), Adjustment::default());
    let p = AdjustParams {
        robust: RobustLoss::None,
        ..AdjustParams::default()
    };
    model
        .adjust_with(&mut ws, &obs2, &conf2, &p, &mut wls)
        .unwrap();
    let mut proj_plain = model.project(&wls.alignment.apply_all(&obs2));
    model.clamp(&mut proj_plain, 3.0);
    plain.e = proj_plain;
    let err = |x: &[f64]| {
        x.iter()
            .zip(&e)
            .map(|(a, b)| (a - b).powi(2))
            .sum::<f64>()
            .sqrt()
    };
    assert!(
        err(&wls.e) < 0.1 * err(&plain.e),
        "wls {} plain {}",
        err(&wls.e),
        err(&plain.e)
    );

    assert_eq!(
        model.adjust(&obs, &[0.0; 38]),
        Err(ModelError::NoConfidence)
    );
    assert!(matches!(
        model.adjust(&obs[..5], &conf[..5]),
        Err(ModelError::Shape { .. })
    ));
}

// ---- sparse (sec. 3.4) ----

const NINE: [usize; 9] = [0, 4, 8, 10, 16, 23, 25, 31, 34];

#[test]
fn joint_is_exact_and_beats_eq15_on_a_subset() {
    let model = random_model(7, 10);
    let mut rng = StdRng::seed_from_u64(77);
    let (mut e15, mut ej) = (0.0f64, 0.0f64);
    for _ in 0..10 {
        let e = random_e(&mut rng, &model, 2.5);
        let full = model.reconstruct(&e);
        let obs: Vec<[f64; 2]> = NINE.iter().map(|&j| full[j]).collect();
        let a = model.estimate_e_eq15(&NINE, &obs).unwrap();
        let b = model.estimate_e_joint(&NINE, &obs, 0.0).unwrap();
        let norm = |x: &[f64]| {
            x.iter()
                .zip(&e)
                .map(|(p, q)| (p - q).powi(2))
                .sum::<f64>()
                .sqrt()
        };
        e15 = e15.max(norm(&a));
        ej = ej.max(norm(&b));
        // with all points both are the orthogonal projection: exact
        let all: Vec<usize> = (0..38).collect();
        let c = model.estimate_e_eq15(&all, &full).unwrap();
        let d = model.estimate_e_joint(&all, &full, 0.0).unwrap();
        assert!(norm(&c) < 1e-12 && norm(&d) < 1e-12);
    }
    assert!(ej < 1e-8, "joint error {ej}");
    assert!(
        e15 > 1e-2,
        "eq.15 error {e15}: the modes are not orthogonal on 9 points"
    );
    assert!(ej < 1e-3 * e15);
    // 4 points (8 coordinates) cannot determine 10 modes without the prior
    let four = [0, 10, 20, 30];
    let obs: Vec<[f64; 2]> = four.iter().map(|&j| model.mean()[j]).collect();
    assert_eq!(
        model.estimate_e_joint(&four, &obs, 0.0),
        Err(ModelError::Underdetermined)
    );
    assert!(model.estimate_e_joint(&four, &obs, 1e-4).is_ok());
    assert_eq!(
        model.estimate_e_joint(&[0, 0], &obs[..2], 0.0),
        Err(ModelError::BadSubset(0))
    );
}

#[test]
fn eq15_is_exact_when_modes_are_orthogonal_on_the_subset() {
    // Modes built as (a_i on S, b_i off S)/√2 with {a_i} orthonormal on S: then
    // V_S has orthogonal columns and eq. 15 is the exact least-squares answer.
    let mean = face_mean();
    let n = mean.len();
    let mut rng = StdRng::seed_from_u64(8);
    let ins: Vec<bool> = (0..n).map(|j| NINE.contains(&j)).collect();
    let (mut a_basis, mut b_basis, mut modes) = (Vec::new(), Vec::new(), Vec::new());
    for _ in 0..6 {
        let a: Vec<f64> = (0..2 * n)
            .map(|k| {
                if ins[k / 2] {
                    rng.gen_range(-1.0..1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let b: Vec<f64> = (0..2 * n)
            .map(|k| {
                if !ins[k / 2] {
                    rng.gen_range(-1.0..1.0)
                } else {
                    0.0
                }
            })
            .collect();
        let a = orthonormalise(a, &a_basis);
        let b = orthonormalise(b, &b_basis);
        a_basis.push(a.clone());
        b_basis.push(b.clone());
        modes.push(
            a.iter()
                .zip(&b)
                .map(|(x, y)| (x + y) / 2f64.sqrt())
                .collect::<Vec<f64>>(),
        );
    }
    let model = ExpressionModel::new(mean, modes, LAMBDA[..6].to_vec(), vec![1.0; n]).unwrap();
    let e = random_e(&mut rng, &model, 2.5);
    let full = model.reconstruct(&e);
    let obs: Vec<[f64; 2]> = NINE.iter().map(|&j| full[j]).collect();
    let a = model.estimate_e_eq15(&NINE, &obs).unwrap();
    let b = model.estimate_e_joint(&NINE, &obs, 0.0).unwrap();
    for i in 0..6 {
        assert!((a[i] - e[i]).abs() < 1e-12 && (b[i] - e[i]).abs() < 1e-10);
    }
}

#[test]
fn fit_subset_fills_untracked_points() {
    let model = random_model(9, 10);
    let mut rng = StdRng::seed_from_u64(99);
    let e = random_e(&mut rng, &model, 2.0);
    let truth = image_pose().apply_all(&model.reconstruct(&e));
    let obs: Vec<[f64; 2]> = NINE.iter().map(|&j| truth[j]).collect();
    let exact = SparseParams {
        method: SparseMethod::Joint { ridge: 0.0 },
        ..SparseParams::default()
    };
    let fit = model.fit_subset(&NINE, &obs, &exact).unwrap();
    assert!(
        max_err(&fit.shape, &truth, 0..38) < 1e-3,
        "{}",
        max_err(&fit.shape, &truth, 0..38)
    );
    for (a, b) in fit.e.iter().zip(&e) {
        assert!((a - b).abs() < 1e-5);
    }
    // The default (ridge prior) is close; the paper's eq. 15 is noticeably worse.
    let ridge = model
        .fit_subset(&NINE, &obs, &SparseParams::default())
        .unwrap();
    let p15 = SparseParams {
        method: SparseMethod::Eq15,
        ..SparseParams::default()
    };
    let f15 = model.fit_subset(&NINE, &obs, &p15).unwrap();
    let (er, e15) = (
        max_err(&ridge.shape, &truth, 0..38),
        max_err(&f15.shape, &truth, 0..38),
    );
    assert!(er < 0.5 * e15, "ridge {er} px vs eq.15 {e15} px");
    let filled = model.fill_untracked(&fit.e, &fit.alignment);
    assert!(max_err(&filled, &fit.shape, 0..38) < 1e-9);
    assert!(fit.point_weights[1] == 0.0 && fit.point_weights[4] == 1.0);
}

// ---- imitation (sec. 3.3) ----

fn char_mean(l: usize, dims: usize) -> Vec<f64> {
    (0..l)
        .flat_map(|j| {
            let t = std::f64::consts::TAU * j as f64 / l as f64;
            let mut p = vec![
                300.0 + 90.0 * t.cos() + 7.0 * (3.0 * t).sin(),
                200.0 + 120.0 * t.sin(),
            ];
            if dims == 3 {
                p.push(10.0 * (2.0 * t).cos());
            }
            p
        })
        .collect()
}

#[test]
fn sketches_give_back_modes_and_sigma_exactly() {
    let (l, dims, m) = (20, 2, 4);
    let x0 = char_mean(l, dims);
    let mut rng = StdRng::seed_from_u64(10);
    // unit modes orthogonal to the similarity directions at x0's (x, y)
    let c: Vec<[f64; 2]> = x0.chunks(2).map(|p| [p[0] - 300.0, p[1] - 200.0]).collect();
    let cx = c.iter().map(|p| p[0]).sum::<f64>() / l as f64;
    let cy = c.iter().map(|p| p[1]).sum::<f64>() / l as f64;
    let xc: Vec<f64> = c.iter().flat_map(|p| [p[0] - cx, p[1] - cy]).collect();
    let mut basis = Vec::new();
    for v in [
        (0..2 * l)
            .map(|k| (k % 2 == 0) as u8 as f64)
            .collect::<Vec<f64>>(),
        (0..2 * l).map(|k| (k % 2 == 1) as u8 as f64).collect(),
        xc.clone(),
        xc.chunks(2).flat_map(|p| [-p[1], p[0]]).collect(),
    ] {
        let v = orthonormalise(v, &basis);
        basis.push(v);
    }
    let (mut plus, mut minus, mut us, mut sig) = (vec![], vec![], vec![], vec![]);
    for i in 0..m {
        let u = orthonormalise(
            (0..2 * l).map(|_| rng.gen_range(-1.0..1.0)).collect(),
            &basis,
        );
        basis.push(u.clone());
        let s = 4.0 + i as f64;
        // x± = x0 ± 3σu (eq. 9) with u free of pose: the alignment must give them back as drawn.
        let xp: Vec<f64> = x0.iter().zip(&u).map(|(b, u)| b + 3.0 * s * u).collect();
        let xm: Vec<f64> = x0.iter().zip(&u).map(|(b, u)| b - 3.0 * s * u).collect();
        // hand them over drawn at another scale, roll and place
        let t = Similarity::from_params(
            rng.gen_range(0.7..1.4),
            rng.gen_range(-0.4..0.4),
            rng.gen_range(-30.0..30.0),
            9.0,
        );
        let moved = |x: &Vec<f64>| -> Vec<f64> {
            x.chunks(2).flat_map(|p| t.apply([p[0], p[1]])).collect()
        };
        plus.push(moved(&xp));
        minus.push(moved(&xm));
        us.push(u);
        sig.push(s);
    }
    let im = imitation_from_sketches(&x0, &plus, &minus, 2, &SketchOptions::default()).unwrap();
    for i in 0..m {
        assert!(
            (im.sigma()[i] - sig[i]).abs() < 1e-9,
            "sigma {} vs {}",
            im.sigma()[i],
            sig[i]
        );
        let d = im
            .mode(i)
            .iter()
            .zip(&us[i])
            .map(|(a, b)| (a - b).abs())
            .fold(0.0, f64::max);
        assert!(d < 1e-9, "mode {i} off by {d}");
    }
    assert_eq!(im.mean(), x0.as_slice());
    // without alignment the moved sketches give wrong modes: the test can fail
    let raw = imitation_from_sketches(
        &x0,
        &plus,
        &minus,
        2,
        &SketchOptions {
            align: false,
            asymmetric: false,
        },
    )
    .unwrap();
    assert!((raw.sigma()[0] - sig[0]).abs() > 0.1);
}

#[test]
fn character_shape_at_three_sigma_returns_the_sketches() {
    let face = random_model(12, 4);
    let sv = face.sigma().to_vec();
    for dims in [2, 3] {
        let l = 15;
        let x0 = char_mean(l, dims);
        let mut rng = StdRng::seed_from_u64(13 + dims as u64);
        let (mut plus, mut minus) = (vec![], vec![]);
        for _ in 0..4 {
            let d: Vec<f64> = (0..l * dims).map(|_| rng.gen_range(-6.0..6.0)).collect();
            plus.push(x0.iter().zip(&d).map(|(x, d)| x + d).collect::<Vec<f64>>());
            // asymmetric: the minus sketch is not the mirror image
            let d2: Vec<f64> = (0..l * dims).map(|_| rng.gen_range(-6.0..6.0)).collect();
            minus.push(x0.iter().zip(&d2).map(|(x, d)| x + d).collect::<Vec<f64>>());
        }
        // Symmetric, unaligned, consistent (x⁻ mirrors x⁺ about x⁰): exact.
        let mirror: Vec<Vec<f64>> = plus
            .iter()
            .map(|p| x0.iter().zip(p).map(|(a, b)| 2.0 * a - b).collect())
            .collect();
        let sym = imitation_from_sketches(
            &x0,
            &plus,
            &mirror,
            dims,
            &SketchOptions {
                align: false,
                asymmetric: false,
            },
        )
        .unwrap();
        // Asymmetric and aligned: exact against the aligned sketches.
        let asym = imitation_from_sketches(
            &x0,
            &plus,
            &minus,
            dims,
            &SketchOptions {
                align: true,
                asymmetric: true,
            },
        )
        .unwrap();
        for i in 0..4 {
            for (sign, want_sym, want_asym) in
                [(3.0, &plus[i], &plus[i]), (-3.0, &mirror[i], &minus[i])]
            {
                let mut e = vec![0.0; 4];
                e[i] = sign * sv[i];
                let u = sym.character_shape(&e, &sv);
                let err = u
                    .iter()
                    .zip(want_sym)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(err < 1e-9, "dims {dims} mode {i} sign {sign}: {err}");
                let aligned = align_sketch_for_test(want_asym, &x0, dims);
                let ua = asym.character_shape(&e, &sv);
                let err = ua
                    .iter()
                    .zip(&aligned)
                    .map(|(a, b)| (a - b).abs())
                    .fold(0.0, f64::max);
                assert!(
                    err < 1e-9,
                    "asymmetric dims {dims} mode {i} sign {sign}: {err}"
                );
            }
            // halfway is halfway
            let mut e = vec![0.0; 4];
            e[i] = 1.5 * sv[i];
            let u = sym.character_shape(&e, &sv);
            for ((a, x), p) in u.iter().zip(&x0).zip(&plus[i]) {
                assert!((a - (x + 0.5 * (p - x))).abs() < 1e-9);
            }
        }
        assert_eq!(sym.character_shape(&[0.0; 4], &sv), x0);
    }
}

fn align_sketch_for_test(x: &[f64], x0: &[f64], dims: usize) -> Vec<f64> {
    let p: Vec<[f64; 2]> = x.chunks(dims).map(|c| [c[0], c[1]]).collect();
    let q: Vec<[f64; 2]> = x0.chunks(dims).map(|c| [c[0], c[1]]).collect();
    let a = crate::align::align(&q, &p).unwrap().inverse();
    let mut out = x.to_vec();
    for (o, pt) in out.chunks_mut(dims).zip(&p) {
        let r = a.apply(*pt);
        o[0] = r[0];
        o[1] = r[1];
    }
    out
}

#[test]
fn pose_transfer_follows_the_face() {
    let model = random_model(14, 4);
    let e = vec![0.0; 4];
    let reference_img = Similarity::from_params(60.0, 0.0, 160.0, 120.0);
    let current_img = Similarity::from_params(90.0, 0.3, 190.0, 100.0); // 1.5× bigger, rolled, moved
    let adj0 = model
        .adjust(&reference_img.apply_all(&model.reconstruct(&e)), &[1.0; 38])
        .unwrap();
    let adj1 = model
        .adjust(&current_img.apply_all(&model.reconstruct(&e)), &[1.0; 38])
        .unwrap();
    let p0 = FacePose::from_alignment(&adj0.alignment);
    let p1 = FacePose::from_alignment(&adj1.alignment);
    assert!((p0.scale - 60.0).abs() < 1e-9 && (p1.roll - 0.3).abs() < 1e-12);
    assert!((p1.centre[0] - 190.0).abs() < 1e-9 && (p1.centre[1] - 100.0).abs() < 1e-9);

    for dims in [2, 3] {
        let im = Imitation::new(dims, char_mean(12, dims), vec![], vec![]).unwrap();
        let canvas = [300.0, 200.0];
        let tr = PoseTransfer::new(p0, canvas, im.size());
        let k = im.size() / 60.0;
        // at the reference pose nothing moves
        let mut same = im.mean().to_vec();
        tr.apply(&p0, &mut same, dims);
        assert!(same
            .iter()
            .zip(im.mean())
            .all(|(a, b)| (a - b).abs() < 1e-9));
        let mut u = im.mean().to_vec();
        tr.apply(&p1, &mut u, dims);
        for (p, q) in im.mean().chunks(dims).zip(u.chunks(dims)) {
            let (dx, dy) = (p[0] - canvas[0], p[1] - canvas[1]);
            let (c, s) = (0.3f64.cos(), 0.3f64.sin());
            let want = [
                canvas[0] + k * 30.0 + 1.5 * (c * dx - s * dy),
                canvas[1] + k * -20.0 + 1.5 * (s * dx + c * dy),
            ];
            assert!((q[0] - want[0]).abs() < 1e-9 && (q[1] - want[1]).abs() < 1e-9);
            if dims == 3 {
                assert_eq!(q[2], p[2]);
            }
        }
    }
}

/// Timing of the per-frame adjustment (run in release:
/// `cargo test -p mimic-tracker --release -- --ignored timing_adjust --nocapture`).
#[test]
#[ignore]
fn timing_adjust() {
    let model = random_model(20, 10);
    let mut ws = AdjustWorkspace::new(&model);
    let mut out = Adjustment::default();
    type Case = (&'static str, Vec<[f64; 2]>, Vec<f64>);
    let cases: Vec<Case> = vec![
        (
            "clean (0.5 px noise)",
            corrupted(&model, 300, 0).1,
            vec![1.0; 38],
        ),
        (
            "uneven confidence",
            corrupted(&model, 301, 0).1,
            (0..38)
                .map(|j| 0.5 + 0.5 * ((j % 5) as f64 / 4.0))
                .collect(),
        ),
        (
            "12 outliers, equal confidence",
            corrupted(&model, 302, 12).1,
            vec![1.0; 38],
        ),
    ];
    for (name, obs, conf) in &cases {
        // The default against the tolerance it had before (1e-5, which ran to the
        // cap of 12 iterations on nearly every tracked frame) and the paper's pass.
        let before = AdjustParams {
            tolerance: 1e-5,
            ..AdjustParams::default()
        };
        for (which, params) in [
            ("default", AdjustParams::default()),
            ("tolerance 1e-5", before),
            ("paper pass", AdjustParams::paper()),
        ] {
            let reps = 20000;
            let t0 = std::time::Instant::now();
            for _ in 0..reps {
                model
                    .adjust_with(&mut ws, std::hint::black_box(obs), conf, &params, &mut out)
                    .unwrap();
            }
            let us = t0.elapsed().as_secs_f64() * 1e6 / reps as f64;
            eprintln!(
                "adjust n=38 m=10, {name}, {which}: {us:.2} µs/call, {} iterations",
                out.iterations
            );
        }
    }
}

/// A face whose build lies outside the modes (here: eyes set lower than in any
/// training face) is pulled towards the model's faces by the plain adjustment;
/// re-centred on that face, the adjustment keeps its build and still measures its
/// expressions, relative to the enrolled one.
#[test]
fn recentred_model_keeps_the_persons_build() {
    let model = random_model(7, 6);
    let mut build = model.mean().to_vec();
    const EYES: [usize; 8] = [15, 16, 17, 18, 22, 23, 24, 25];
    for &i in &EYES {
        build[i][1] += 0.08; // in model units: 8% of the face's RMS radius
    }
    // The offset has a part no mode spans (else the test shows nothing).
    let off_modes = {
        let own = model.reconstruct(&model.project(&build));
        max_err(&own, &build, EYES.into_iter())
    };
    assert!(
        off_modes > 0.03,
        "the build offset is spanned by the modes ({off_modes})"
    );
    let pose = image_pose();
    let enrolled = pose.apply_all(&build);
    let centred = model.recentred(&enrolled).unwrap();
    assert_eq!(centred.m(), model.m());
    assert_eq!(centred.sigma(), model.sigma());
    // The enrolled face is the new mean: e = 0 and exact.
    let adj = centred.adjust(&enrolled, &[1.0; 38]).unwrap();
    assert!(adj.e.iter().all(|x| x.abs() < 1e-9), "e {:?}", adj.e);
    assert!(max_err(&adj.shape, &enrolled, 0..38) < 1e-6);
    let plain = model.adjust(&enrolled, &[1.0; 38]).unwrap();
    let pulled = max_err(&plain.shape, &enrolled, EYES.into_iter());
    assert!(
        pulled > 1.0,
        "the plain model moved the eyes only {pulled} px"
    );
    // An expression of this person: its e comes back, its shape exactly.
    let mut rng = StdRng::seed_from_u64(71);
    let e = random_e(&mut rng, &centred, 2.5);
    let face = pose.apply_all(&centred.reconstruct(&e));
    let quick = centred.adjust(&face, &[1.0; 38]).unwrap();
    assert!(max_err(&quick.shape, &face, 0..38) < 0.02);
    let adj = adjust_converged(&centred, &face, &[1.0; 38]);
    for (a, b) in adj.e.iter().zip(&e) {
        assert!((a - b).abs() < 1e-6, "e {:?} vs {e:?}", adj.e);
    }
    assert!(max_err(&adj.shape, &face, 0..38) < 1e-4);
    assert!(model.recentred(&enrolled[..10]).is_err());
}
