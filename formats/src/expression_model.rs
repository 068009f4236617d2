//! The PCA point distribution model of section 3.1 (SPEC.md, "expression model").

use std::path::Path;

use crate::atomic::write_checked;
use crate::error::{read_with, Ctx, Result};
use crate::npz::{self, npy_bytes, Arrays, Out};
use crate::scheme::Scheme;

pub const FORMAT: &str = "mimic.expression_model";

/// Tolerance of the unit-norm and orthogonality checks of eigen-expressions,
/// and of `variance_explained` against the eigenvalue sums.
pub const TOLERANCE: f64 = 1e-6;

/// An expression model (SPEC.md, "expression model").
#[derive(Debug, Clone, PartialEq)]
pub struct ExpressionModel {
    pub scheme: Scheme,
    /// `v̄`, n points in the model frame.
    pub mean: Vec<[f64; 2]>,
    /// `ṽ_i`, m × n points; unit norm as 2n-vectors, mutually orthogonal.
    pub eigen_expressions: Vec<Vec<[f64; 2]>>,
    /// `λ_i`, decreasing, > 0.
    pub eigenvalues: Vec<f64>,
    /// Every eigenvalue of the sample covariance, decreasing (k ≥ m).
    pub eigenvalues_all: Vec<f64>,
    /// `sum(eigenvalues) / sum(eigenvalues_all)`.
    pub variance_explained: f64,
    /// Alignment weights `W` (eq. 17).
    pub weights: Vec<f64>,
    pub sample_count: u64,
    pub sample_ids: Option<Vec<String>>,
}

impl ExpressionModel {
    /// Number of modes kept.
    pub fn m(&self) -> usize {
        self.eigen_expressions.len()
    }

    /// `σ_i = √λ_i`.
    pub fn sigmas(&self) -> Vec<f64> {
        self.eigenvalues.iter().map(|l| l.sqrt()).collect()
    }

    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<ExpressionModel> {
        read_with(path.as_ref(), |b, name| {
            ExpressionModel::from_bytes(b, name, expected)
        })
    }

    pub fn from_bytes(
        bytes: &[u8],
        name: &str,
        expected: Option<&Scheme>,
    ) -> Result<ExpressionModel> {
        let ctx = Ctx::new(name);
        let z = npz::read_npz(&ctx, bytes)?;
        let ar = Arrays { ctx: &ctx, npz: &z };
        // The arrays are read, and each checked, in this fixed order, so that a
        // file with several faults always gives the same (first) error.
        let scheme = npz::read_header_scheme(&ar, FORMAT, expected)?;
        let n = scheme.len();
        let m_val = ar.int0("m")?;
        let (mean, _) = ar.floats("mean", &[Some(n), Some(2)])?;
        let (ee, es) = ar.floats("eigen_expressions", &[None, Some(n), Some(2)])?;
        let m = es[0];
        if m == 0 {
            return Err(ctx.err("eigen_expressions", "at least one mode", "shape (0, …)"));
        }
        if m_val != m as i64 {
            return Err(ctx.err("m", format!("{m} (eigen_expressions.shape[0])"), m_val));
        }
        let (ev, _) = ar.floats("eigenvalues", &[Some(m)])?;
        let (eva, _) = ar.floats("eigenvalues_all", &[None])?;
        check_eigenvalues(&ctx, ev, eva)?;
        let modes: Vec<&[f64]> = ee.chunks_exact(2 * n).collect();
        check_orthonormal(&ctx, &modes)?;
        let variance_explained = ar.float0("variance_explained")?;
        check_variance_explained(&ctx, variance_explained, ev, eva)?;
        let (w, _) = ar.floats("weights", &[Some(n)])?;
        check_weights(&ctx, w)?;
        let (sample_count, sample_ids) = read_samples(&ar)?;
        let pairs =
            |v: &[f64]| -> Vec<[f64; 2]> { v.chunks_exact(2).map(|c| [c[0], c[1]]).collect() };
        Ok(ExpressionModel {
            scheme,
            mean: pairs(mean),
            eigen_expressions: modes.iter().map(|a| pairs(a)).collect(),
            eigenvalues: ev.to_vec(),
            eigenvalues_all: eva.to_vec(),
            variance_explained,
            weights: w.to_vec(),
            sample_count,
            sample_ids,
        })
    }

    /// The NPZ bytes (not validated; [`ExpressionModel::write`] validates).
    pub fn to_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let n = self.mean.len();
        let m = self.m();
        let mut a = npz::header_members(FORMAT, &self.scheme);
        let flat =
            |v: &[[f64; 2]]| -> Vec<f64> { v.iter().flat_map(|p| p.iter().copied()).collect() };
        a.push(("mean", npy_bytes(&[n, 2], Out::F64(&flat(&self.mean)))));
        let ee: Vec<f64> = self
            .eigen_expressions
            .iter()
            .flat_map(|e| flat(e))
            .collect();
        let en = if m > 0 { ee.len() / (2 * m) } else { n };
        a.push(("eigen_expressions", npy_bytes(&[m, en, 2], Out::F64(&ee))));
        a.push((
            "eigenvalues",
            npy_bytes(&[self.eigenvalues.len()], Out::F64(&self.eigenvalues)),
        ));
        a.push((
            "eigenvalues_all",
            npy_bytes(
                &[self.eigenvalues_all.len()],
                Out::F64(&self.eigenvalues_all),
            ),
        ));
        a.push(("m", npy_bytes(&[], Out::I64(&[m as i64]))));
        a.push((
            "variance_explained",
            npy_bytes(&[], Out::F64(&[self.variance_explained])),
        ));
        a.push((
            "weights",
            npy_bytes(&[self.weights.len()], Out::F64(&self.weights)),
        ));
        a.extend(npz::sample_members(self.sample_count, &self.sample_ids));
        npz::npz_bytes(name, &a)
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |name| self.to_bytes(name),
            |b, name| ExpressionModel::from_bytes(b, name, None),
        )
    }
}

// The checks of `ExpressionModel::from_bytes`, in the order it runs them.

/// `eigenvalues` (the m kept, already of shape (m,)) are > 0 and decreasing;
/// `eigenvalues_all` has at least m, starts with the kept ones (to 1e-9
/// relative) and decreases too.
fn check_eigenvalues(ctx: &Ctx, ev: &[f64], eva: &[f64]) -> Result<()> {
    let m = ev.len();
    if eva.len() < m {
        return Err(ctx.err(
            "eigenvalues_all",
            format!("shape (k,) with k ≥ m = {m}"),
            format!("({},)", eva.len()),
        ));
    }
    for i in 0..m {
        if ev[i] <= 0.0 {
            return Err(ctx.err(format!("eigenvalues[{i}]"), "a value > 0", ev[i]));
        }
        if i > 0 && ev[i] > ev[i - 1] {
            return Err(ctx.err(
                format!("eigenvalues[{i}]"),
                format!("≤ eigenvalues[{}] = {} (decreasing)", i - 1, ev[i - 1]),
                ev[i],
            ));
        }
        if (eva[i] - ev[i]).abs() > 1e-9 * ev[i].abs().max(eva[i].abs()) {
            return Err(ctx.err(
                format!("eigenvalues_all[{i}]"),
                format!("eigenvalues[{i}] = {}", ev[i]),
                eva[i],
            ));
        }
    }
    for i in 1..eva.len() {
        if eva[i] > eva[i - 1] {
            return Err(ctx.err(
                format!("eigenvalues_all[{i}]"),
                format!("≤ eigenvalues_all[{}] = {} (decreasing)", i - 1, eva[i - 1]),
                eva[i],
            ));
        }
    }
    Ok(())
}

/// Each eigen-expression (a 2n-vector) has unit norm and is orthogonal to
/// the ones before it, within [`TOLERANCE`]: projection (e = Ṽᵀ(v − v̄))
/// assumes an orthonormal basis.
fn check_orthonormal(ctx: &Ctx, modes: &[&[f64]]) -> Result<()> {
    for (i, a) in modes.iter().enumerate() {
        let norm = a.iter().map(|x| x * x).sum::<f64>().sqrt();
        if (norm - 1.0).abs() > TOLERANCE {
            return Err(ctx.err(
                format!("eigen_expressions[{i}]"),
                "unit norm",
                format!("norm {norm}"),
            ));
        }
        for (k, b) in modes.iter().enumerate().take(i) {
            let dot: f64 = a.iter().zip(b.iter()).map(|(x, y)| x * y).sum();
            if dot.abs() > TOLERANCE {
                return Err(ctx.err(
                    format!("eigen_expressions[{i}]"),
                    format!("orthogonal to eigen_expressions[{k}]"),
                    format!("dot product {dot}"),
                ));
            }
        }
    }
    Ok(())
}

/// `variance_explained` is in (0, 1] and equals the eigenvalue sums' ratio.
fn check_variance_explained(
    ctx: &Ctx,
    variance_explained: f64,
    ev: &[f64],
    eva: &[f64],
) -> Result<()> {
    let sum_m: f64 = ev.iter().sum();
    let sum_all: f64 = eva.iter().sum();
    let ratio = if sum_all > 0.0 {
        sum_m / sum_all
    } else {
        f64::NAN
    };
    let in_range = variance_explained > 0.0 && variance_explained <= 1.0 + 1e-12;
    let matches = (variance_explained - ratio).abs() <= TOLERANCE; // false for a NaN ratio
    if !(in_range && matches) {
        return Err(ctx.err(
            "variance_explained",
            format!("sum(eigenvalues) / sum(eigenvalues_all) = {ratio}, in (0, 1]"),
            variance_explained,
        ));
    }
    Ok(())
}

/// The alignment weights `W` of eq. 17: ≥ 0, not all 0 (SPEC.md).
fn check_weights(ctx: &Ctx, w: &[f64]) -> Result<()> {
    if let Some(i) = w.iter().position(|&x| x < 0.0) {
        return Err(ctx.err(format!("weights[{i}]"), "a weight ≥ 0", w[i]));
    }
    if w.iter().all(|&x| x == 0.0) {
        return Err(ctx.err("weights", "weights not all 0", "all 0"));
    }
    Ok(())
}

/// `sample_count` (at least 2: one sample has no covariance) and the
/// optional `sample_ids`, one per sample.
fn read_samples(ar: &Arrays) -> Result<(u64, Option<Vec<String>>)> {
    let sc = ar.int0("sample_count")?;
    if sc < 2 {
        return Err(ar.ctx.err("sample_count", "at least 2", sc));
    }
    let sample_ids = if ar.has("sample_ids") {
        Some(ar.strs("sample_ids", &[Some(sc as usize)])?.to_vec())
    } else {
        None
    };
    Ok((sc as u64, sample_ids))
}
