//! Imitation by tracking fewer points (paper, sec. 3.4): estimate the expression
//! vector `e` from a subset `S` of the feature points, then fill in the others
//! from the model.
//!
//! The paper's estimate (eq. 15) treats each mode on its own,
//! `e_i = Σ_{j∈S} (v_j − v̄_j) ṽ_ij / Σ_{j∈S} ṽ_ij²`, which is exact only while the
//! modes restricted to the subset stay orthogonal — they do on all points, but
//! generally not on 9 of them. [`ExpressionModel::estimate_e_joint`] solves the
//! joint least-squares problem over all modes instead, with a Gaussian prior
//! `e_i ~ N(0, λ_i)` as a ridge so that few points still give a stable answer.

use super::{linalg, Adjustment, ExpressionModel, ModelError};
use crate::align::{align_weighted, Similarity};

/// How [`ExpressionModel::fit_subset`] estimates `e` from the subset.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum SparseMethod {
    /// The paper's per-mode formula, eq. 15.
    Eq15,
    /// Joint least squares with ridge `τ Σ e_i²/λ_i`; `ridge` = τ is the noise
    /// variance of a tracked coordinate in model units² (the model frame has unit
    /// RMS radius: 1e-4 ≈ 1% of the face size, ≈ 0.5 px on a 50 px face).
    Joint { ridge: f64 },
}

/// Parameters of [`ExpressionModel::fit_subset`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SparseParams {
    pub method: SparseMethod,
    /// Eq. 7's limit in standard deviations.
    pub sigma_limit: f64,
    /// Alignment/estimation rounds (the first aligns to the mean, later ones to
    /// the current reconstruction, as in [`ExpressionModel::adjust_with`]); for
    /// `Joint`, also the most Gauss–Newton steps that follow.
    pub max_iterations: usize,
    /// Stop when `e` and the alignment change less than this (model units).
    pub tolerance: f64,
    pub align_to_reconstruction: bool,
}

impl Default for SparseParams {
    fn default() -> Self {
        SparseParams {
            method: SparseMethod::Joint { ridge: 1e-4 },
            sigma_limit: 3.0,
            max_iterations: 10,
            tolerance: 1e-9,
            align_to_reconstruction: true,
        }
    }
}

impl ExpressionModel {
    fn check_subset(&self, subset: &[usize], observed: usize) -> Result<(), ModelError> {
        if subset.len() != observed {
            return Err(ModelError::Shape {
                what: "observed subset points",
                expected: subset.len(),
                found: observed,
            });
        }
        let mut seen = vec![false; self.n()];
        for &j in subset {
            if j >= self.n() || seen[j] {
                return Err(ModelError::BadSubset(j));
            }
            seen[j] = true;
        }
        Ok(())
    }

    /// Eq. 15: `e_i = Σ_{j∈S} (v_j − v̄_j)·ṽ_ij / Σ_{j∈S} |ṽ_ij|²` for the points
    /// `subset` whose coordinates, already aligned to the model frame, are
    /// `observed_aligned` (same order). A mode that does not move the subset at all
    /// gets `e_i = 0`. Not clamped.
    pub fn estimate_e_eq15(
        &self,
        subset: &[usize],
        observed_aligned: &[[f64; 2]],
    ) -> Result<Vec<f64>, ModelError> {
        self.check_subset(subset, observed_aligned.len())?;
        let mut e = vec![0.0; self.m()];
        self.eq15_into(subset, observed_aligned, &mut e);
        Ok(e)
    }

    fn eq15_into(&self, subset: &[usize], obs: &[[f64; 2]], e: &mut [f64]) {
        for (i, ei) in e.iter_mut().enumerate() {
            let v = self.mode(i);
            let (mut num, mut den) = (0.0, 0.0);
            for (&j, p) in subset.iter().zip(obs) {
                let q = self.mean()[j];
                let (vx, vy) = (v[2 * j], v[2 * j + 1]);
                num += (p[0] - q[0]) * vx + (p[1] - q[1]) * vy;
                den += vx * vx + vy * vy;
            }
            *ei = if den > 1e-300 { num / den } else { 0.0 };
        }
    }

    /// Joint least squares over all modes on the subset:
    /// `min_e |v_S − v̄_S − V_S e|² + ridge · Σ_i e_i²/λ_i`, i.e. the k×m system
    /// solved through its m×m normal equations `(V_Sᵀ V_S + ridge·Λ⁻¹) e = V_Sᵀ(v_S − v̄_S)`.
    /// With `ridge = 0` it is exact on noise-free data whenever `V_S` has full
    /// column rank (2k ≥ m and the subset moves with every mode); otherwise
    /// [`ModelError::Underdetermined`]. Not clamped.
    pub fn estimate_e_joint(
        &self,
        subset: &[usize],
        observed_aligned: &[[f64; 2]],
        ridge: f64,
    ) -> Result<Vec<f64>, ModelError> {
        self.check_subset(subset, observed_aligned.len())?;
        if !(ridge >= 0.0) || !ridge.is_finite() {
            return Err(ModelError::NotFinite("ridge"));
        }
        let m = self.m();
        let mut e = vec![0.0; m];
        let mut normal = vec![0.0; m * m];
        if self.joint_into(subset, observed_aligned, ridge, &mut normal, &mut e) {
            Ok(e)
        } else {
            Err(ModelError::Underdetermined)
        }
    }

    fn joint_into(
        &self,
        subset: &[usize],
        obs: &[[f64; 2]],
        ridge: f64,
        normal: &mut [f64],
        e: &mut [f64],
    ) -> bool {
        let m = self.m();
        for i in 0..m {
            let vi = self.mode(i);
            let mut r = 0.0;
            for (&j, p) in subset.iter().zip(obs) {
                let q = self.mean()[j];
                r += (p[0] - q[0]) * vi[2 * j] + (p[1] - q[1]) * vi[2 * j + 1];
            }
            e[i] = r;
            for k in 0..=i {
                let vk = self.mode(k);
                let mut s = 0.0;
                for &j in subset {
                    s += vi[2 * j] * vk[2 * j] + vi[2 * j + 1] * vk[2 * j + 1];
                }
                normal[i * m + k] = s;
            }
            normal[i * m + i] += ridge / self.eigenvalues()[i];
        }
        linalg::cholesky_solve(normal, e, m)
    }

    /// Fills in every point from an expression vector and the alignment that took
    /// the image onto the model frame: `A⁻¹(v̄ + Σ e_i ṽ_i)` (eq. 8, 18).
    pub fn fill_untracked(&self, e: &[f64], alignment: &Similarity) -> Vec<[f64; 2]> {
        let inv = alignment.inverse();
        self.reconstruct(e)
            .into_iter()
            .map(|p| inv.apply(p))
            .collect()
    }

    /// Minimises `Σ_{j∈S} w_j |x_j − T(v̄_j + Σ_i e_i ṽ_ij)|² + ridge·s²·Σ_i e_i²/λ_i`
    /// over the similarity `T` (model → image, scale s) and `e`, by Gauss–Newton
    /// from `t`, `e`, with `e` clamped after each step. Returns `T` and the steps.
    #[allow(clippy::too_many_arguments)]
    fn gauss_newton_subset(
        &self,
        subset: &[usize],
        observed: &[[f64; 2]],
        w: &[f64],
        ridge: f64,
        params: &SparseParams,
        mut t: Similarity,
        e: &mut [f64],
    ) -> Result<(Similarity, usize), ModelError> {
        let m = self.m();
        let p = 4 + m;
        let wmean = w.iter().sum::<f64>() / w.len() as f64;
        let mut normal = vec![0.0; p * p];
        let mut g = vec![0.0; p];
        let mut jx = vec![0.0; p];
        let mut jy = vec![0.0; p];
        let mut steps = 0;
        for _ in 0..params.max_iterations.max(1) {
            steps += 1;
            normal.iter_mut().for_each(|x| *x = 0.0);
            g.iter_mut().for_each(|x| *x = 0.0);
            for ((&j, x), &wj) in subset.iter().zip(observed).zip(w) {
                let wj = wj / wmean;
                if wj == 0.0 {
                    continue;
                }
                let mut y = self.mean()[j];
                for i in 0..m {
                    let v = self.mode(i);
                    y[0] += e[i] * v[2 * j];
                    y[1] += e[i] * v[2 * j + 1];
                }
                let ty = t.apply(y);
                let (rx, ry) = (x[0] - ty[0], x[1] - ty[1]);
                // d T(y) / d(a, b, tx, ty, e_i)
                jx[..4].copy_from_slice(&[y[0], -y[1], 1.0, 0.0]);
                jy[..4].copy_from_slice(&[y[1], y[0], 0.0, 1.0]);
                for i in 0..m {
                    let v = self.mode(i);
                    let (vx, vy) = (v[2 * j], v[2 * j + 1]);
                    jx[4 + i] = t.a * vx - t.b * vy;
                    jy[4 + i] = t.b * vx + t.a * vy;
                }
                for r in 0..p {
                    g[r] += wj * (jx[r] * rx + jy[r] * ry);
                    for c in 0..=r {
                        normal[r * p + c] += wj * (jx[r] * jx[c] + jy[r] * jy[c]);
                    }
                }
            }
            // Gaussian prior on e, in image units (noise variance ridge·s²).
            let s2 = t.a * t.a + t.b * t.b;
            for i in 0..m {
                let k = ridge * s2 / self.eigenvalues()[i];
                normal[(4 + i) * p + 4 + i] += k;
                g[4 + i] -= k * e[i];
            }
            if !linalg::cholesky_solve(&mut normal, &mut g, p) {
                return Err(ModelError::Underdetermined);
            }
            t.a += g[0];
            t.b += g[1];
            t.tx += g[2];
            t.ty += g[3];
            let mut de: f64 = 0.0;
            for i in 0..m {
                e[i] += g[4 + i];
                de = de.max(g[4 + i].abs());
            }
            self.clamp(e, params.sigma_limit);
            // Step size in model units: pose step relative to the scale.
            let s = s2.sqrt();
            let dt = (g[0].abs() + g[1].abs()) / s + (g[2].abs() + g[3].abs()) / s;
            if de.max(dt) < params.tolerance {
                break;
            }
        }
        if !(t.a * t.a + t.b * t.b > 0.0) {
            return Err(ModelError::Underdetermined);
        }
        Ok((t, steps))
    }

    /// Sec. 3.4 end to end: from the image positions `observed` of the points
    /// `subset` (same order), align the subset alone to the model (model weights
    /// on the subset, zero elsewhere), estimate `e` (eq. 15 or joint), clamp
    /// (eq. 7), reconstruct all n points and inverse-align them into the image.
    ///
    /// With [`SparseMethod::Joint`] the pose and `e` are then refined together by
    /// Gauss–Newton on the image-frame error, with the ridge as a prior on `e`.
    ///
    /// In the result, `residuals` and `point_weights` are 0 for untracked points.
    pub fn fit_subset(
        &self,
        subset: &[usize],
        observed: &[[f64; 2]],
        params: &SparseParams,
    ) -> Result<Adjustment, ModelError> {
        self.check_subset(subset, observed.len())?;
        if observed
            .iter()
            .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return Err(ModelError::NotFinite("observed points"));
        }
        let (n, m, k) = (self.n(), self.m(), subset.len());
        let w: Vec<f64> = subset.iter().map(|&j| self.weights()[j]).collect();
        let mut target: Vec<[f64; 2]> = subset.iter().map(|&j| self.mean()[j]).collect();
        let mut aligned = vec![[0.0; 2]; k];
        let mut e = vec![0.0; m];
        let mut e_prev = vec![0.0; m];
        let mut normal = vec![0.0; m * m];
        let mut recon = self.mean().to_vec();
        let mut alignment = Similarity::IDENTITY;
        let mut iterations = 0;
        // Eq. 15 keeps the paper's alternation throughout; the joint estimate only
        // uses it to start Gauss–Newton.
        let rounds = match params.method {
            SparseMethod::Eq15 => params.max_iterations.max(1),
            SparseMethod::Joint { .. } => 2,
        };
        for it in 0..rounds {
            iterations = it + 1;
            let a = align_weighted(observed, &target, &w)?;
            a.apply_into(observed, &mut aligned);
            e_prev.copy_from_slice(&e);
            match params.method {
                SparseMethod::Eq15 => self.eq15_into(subset, &aligned, &mut e),
                SparseMethod::Joint { ridge } => {
                    if !(ridge >= 0.0) || !ridge.is_finite() {
                        return Err(ModelError::NotFinite("ridge"));
                    }
                    if !self.joint_into(subset, &aligned, ridge, &mut normal, &mut e) {
                        return Err(ModelError::Underdetermined);
                    }
                }
            }
            self.clamp(&mut e, params.sigma_limit);
            self.reconstruct_into(&e, &mut recon);
            let de = e
                .iter()
                .zip(&e_prev)
                .map(|(x, y)| (x - y).abs())
                .fold(0.0, f64::max);
            let drift = a.compose(&alignment.inverse());
            let da = (drift.a - 1.0).abs() + drift.b.abs() + drift.tx.abs() + drift.ty.abs();
            alignment = a;
            if params.align_to_reconstruction {
                for (t, &j) in target.iter_mut().zip(subset) {
                    *t = recon[j];
                }
            }
            if it > 0 && de.max(da) < params.tolerance {
                break;
            }
        }
        if let SparseMethod::Joint { ridge } = params.method {
            // The alternation above converges slowly on a subset: restricted to a
            // few points the modes overlap the similarity directions, so pose and
            // expression trade off. Gauss–Newton on pose and expression together
            // (in the image frame, where shrinking the shape is not free) settles
            // it in a few steps.
            let (t, it) = self.gauss_newton_subset(
                subset,
                observed,
                &w,
                ridge,
                params,
                alignment.inverse(),
                &mut e,
            )?;
            alignment = t.inverse();
            iterations += it;
            self.reconstruct_into(&e, &mut recon);
        }
        let inv = alignment.inverse();
        let shape: Vec<[f64; 2]> = recon.iter().map(|p| inv.apply(*p)).collect();
        let mut residuals = vec![0.0; n];
        let mut point_weights = vec![0.0; n];
        for (&j, p) in subset.iter().zip(observed) {
            residuals[j] = (p[0] - shape[j][0]).hypot(p[1] - shape[j][1]);
            point_weights[j] = 1.0;
        }
        Ok(Adjustment {
            shape,
            e,
            alignment,
            residuals,
            point_weights,
            residual_scale: 0.0,
            iterations,
        })
    }
}
