//! The expression model (paper, sec. 3.1–3.2), tracking with fewer points
//! (sec. 3.4, [`sparse`]) and imitation (sec. 3.3, [`imitation`]).
//!
//! An [`ExpressionModel`] is a point distribution model: a mean shape `v̄` in the
//! model frame (centred, unit RMS radius — see `formats/SPEC.md`), `m` orthonormal
//! eigen-expressions `ṽ_i` (2n-vectors, coordinates interleaved `x_0, y_0, x_1, …`
//! as in eq. 6), eigenvalues `λ_i` and per-point alignment weights `W` (eq. 17).
//! It is built from plain vectors, so the file reader lives elsewhere.
//!
//! [`ExpressionModel::adjust`] is the model-based adjustment of sec. 2.3/3.2,
//! run on every frame: align to the model, project (eq. 8's inverse), clamp
//! (eq. 7), reconstruct (eq. 8), inverse-align (eq. 18).

pub mod imitation;
mod linalg;
pub mod sparse;

use crate::align::{align_weighted, AlignError, Similarity};
use std::fmt;

/// Why a model could not be built or used.
#[derive(Clone, Debug, PartialEq)]
pub enum ModelError {
    /// Fewer than 2 points.
    TooFewPoints(usize),
    /// A vector has the wrong length.
    Shape {
        what: &'static str,
        expected: usize,
        found: usize,
    },
    /// A value is NaN or infinite.
    NotFinite(&'static str),
    /// Eigen-expressions `i`, `j` are not orthonormal: `ṽ_iᵀṽ_j = dot`.
    NotOrthonormal { i: usize, j: usize, dot: f64 },
    /// `λ_i` is not positive.
    BadEigenvalue { i: usize, value: f64 },
    /// A weight is negative, or all are zero.
    BadWeights,
    /// A subset index is out of range or repeated.
    BadSubset(usize),
    /// The observed points do not determine the expression (e.g. a singular
    /// normal matrix without a ridge).
    Underdetermined,
    /// No point has a positive confidence × weight.
    NoConfidence,
    /// The alignment failed (degenerate points).
    Align(AlignError),
}

impl fmt::Display for ModelError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            ModelError::TooFewPoints(n) => write!(f, "expression model: {n} points, need at least 2"),
            ModelError::Shape { what, expected, found } => {
                write!(f, "expression model: {what}: expected length {expected}, found {found}")
            }
            ModelError::NotFinite(what) => write!(f, "expression model: {what} is not finite"),
            ModelError::NotOrthonormal { i, j, dot } => write!(
                f,
                "expression model: eigen-expressions {i} and {j} are not orthonormal (dot product {dot})"
            ),
            ModelError::BadEigenvalue { i, value } => {
                write!(f, "expression model: eigenvalue {i} is {value}, must be > 0")
            }
            ModelError::BadWeights => {
                write!(f, "expression model: weights must be >= 0 and not all 0")
            }
            ModelError::BadSubset(i) => write!(f, "expression model: subset index {i} is out of range or repeated"),
            ModelError::Underdetermined => {
                write!(f, "expression model: the observed points do not determine the expression")
            }
            ModelError::NoConfidence => write!(f, "expression model: no point has a positive confidence"),
            ModelError::Align(e) => write!(f, "expression model: {e}"),
        }
    }
}

impl std::error::Error for ModelError {}

impl From<AlignError> for ModelError {
    fn from(e: AlignError) -> Self {
        ModelError::Align(e)
    }
}

/// Tolerance on `|ṽ_iᵀṽ_j − δ_ij|` accepted by [`ExpressionModel::new`]
/// (files store float64, but a model may have been written from float32 data).
pub const ORTHONORMAL_TOLERANCE: f64 = 1e-6;

/// The PCA expression model of sec. 3.1.
#[derive(Clone, Debug, PartialEq)]
pub struct ExpressionModel {
    mean: Vec<[f64; 2]>,
    /// m × 2n, row-major: one contiguous row per eigen-expression.
    modes: Vec<f64>,
    eigenvalues: Vec<f64>,
    sigma: Vec<f64>,
    weights: Vec<f64>,
    /// Per point, `Σ_i λ_i |ṽ_ij|²`: the variance of its position under the model.
    point_var: Vec<f64>,
    /// The modes again, point-major: `modes_pm[c·m + i] = ṽ_i[c]` (2n × m).
    modes_pm: Vec<f64>,
    /// Per point j, the packed lower triangle of `ṽ_ijᵀṽ_kj` (n × m(m+1)/2).
    gram: Vec<f64>,
}

impl ExpressionModel {
    /// Builds and validates a model: `mean` (n points, model frame), `modes`
    /// (m eigen-expressions, each of length 2n, orthonormal), `eigenvalues`
    /// (m, > 0), `weights` (n, ≥ 0, not all 0). `m = 0` is allowed (alignment only).
    pub fn new(
        mean: Vec<[f64; 2]>,
        modes: Vec<Vec<f64>>,
        eigenvalues: Vec<f64>,
        weights: Vec<f64>,
    ) -> Result<ExpressionModel, ModelError> {
        let n = mean.len();
        let mut flat = Vec::with_capacity(modes.len() * 2 * n);
        for v in &modes {
            if v.len() != 2 * n {
                return Err(ModelError::Shape {
                    what: "eigen-expression",
                    expected: 2 * n,
                    found: v.len(),
                });
            }
            flat.extend_from_slice(v);
        }
        Self::from_flat(mean, flat, eigenvalues, weights)
    }

    /// As [`ExpressionModel::new`] with the modes in one row-major `m × 2n` vector
    /// (the layout of the NPZ `eigen_expressions` array, `(m, n, 2)`).
    pub fn from_flat(
        mean: Vec<[f64; 2]>,
        modes: Vec<f64>,
        eigenvalues: Vec<f64>,
        weights: Vec<f64>,
    ) -> Result<ExpressionModel, ModelError> {
        let n = mean.len();
        if n < 2 {
            return Err(ModelError::TooFewPoints(n));
        }
        let m = eigenvalues.len();
        if modes.len() != m * 2 * n {
            return Err(ModelError::Shape {
                what: "eigen-expressions (m × 2n)",
                expected: m * 2 * n,
                found: modes.len(),
            });
        }
        if weights.len() != n {
            return Err(ModelError::Shape {
                what: "weights",
                expected: n,
                found: weights.len(),
            });
        }
        if mean.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
            return Err(ModelError::NotFinite("mean"));
        }
        if modes.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NotFinite("eigen-expressions"));
        }
        for (i, &l) in eigenvalues.iter().enumerate() {
            if !(l > 0.0) || !l.is_finite() {
                return Err(ModelError::BadEigenvalue { i, value: l });
            }
        }
        if weights.iter().any(|w| !(*w >= 0.0) || !w.is_finite())
            || !weights.iter().any(|w| *w > 0.0)
        {
            return Err(ModelError::BadWeights);
        }
        let d = 2 * n;
        for i in 0..m {
            for j in 0..=i {
                let dot: f64 = (0..d).map(|k| modes[i * d + k] * modes[j * d + k]).sum();
                let want = if i == j { 1.0 } else { 0.0 };
                if (dot - want).abs() > ORTHONORMAL_TOLERANCE {
                    return Err(ModelError::NotOrthonormal { i, j, dot });
                }
            }
        }
        // The mean must be alignable at all (not all points equal).
        align_weighted(&mean, &mean, &weights)?;
        let sigma = eigenvalues.iter().map(|l| l.sqrt()).collect();
        let point_var = (0..n)
            .map(|j| {
                (0..m)
                    .map(|i| {
                        eigenvalues[i]
                            * (modes[i * d + 2 * j].powi(2) + modes[i * d + 2 * j + 1].powi(2))
                    })
                    .sum()
            })
            .collect();
        // Point-major copy of the modes and per-point Gram matrices, for the
        // weighted projection that runs in every adjustment iteration.
        let mut modes_pm = vec![0.0; d * m];
        for i in 0..m {
            for c in 0..d {
                modes_pm[c * m + i] = modes[i * d + c];
            }
        }
        let tri = m * (m + 1) / 2;
        let mut gram = vec![0.0; n * tri];
        for j in 0..n {
            let mut t = 0;
            for i in 0..m {
                for k in 0..=i {
                    gram[j * tri + t] = modes[i * d + 2 * j] * modes[k * d + 2 * j]
                        + modes[i * d + 2 * j + 1] * modes[k * d + 2 * j + 1];
                    t += 1;
                }
            }
        }
        Ok(ExpressionModel {
            mean,
            modes,
            eigenvalues,
            sigma,
            weights,
            point_var,
            modes_pm,
            gram,
        })
    }

    /// The model re-centred on one person's face (beyond the paper): `shape` (e.g.
    /// the enrolled one, any frame) aligned to the mean becomes the mean; the modes
    /// and their variances stay. A model built from other people's faces cannot
    /// express this person's build, so projecting onto it pulls their features
    /// towards the others' every frame (on franck, with a model of other people,
    /// that doubled the tracking failures); the expressions' deformations carry
    /// over. `e = 0` is then `shape`'s expression.
    pub fn recentred(&self, shape: &[[f64; 2]]) -> Result<ExpressionModel, ModelError> {
        if shape.len() != self.n() {
            return Err(ModelError::Shape {
                what: "re-centring shape",
                expected: self.n(),
                found: shape.len(),
            });
        }
        let aligned = align_weighted(shape, &self.mean, &self.weights)?.apply_all(shape);
        Self::from_flat(
            aligned,
            self.modes.clone(),
            self.eigenvalues.clone(),
            self.weights.clone(),
        )
    }

    /// Number of points `n`.
    pub fn n(&self) -> usize {
        self.mean.len()
    }

    /// Number of eigen-expressions `m`.
    pub fn m(&self) -> usize {
        self.eigenvalues.len()
    }

    /// Mean expression `v̄` (model frame).
    pub fn mean(&self) -> &[[f64; 2]] {
        &self.mean
    }

    /// Eigen-expression `ṽ_i` as a 2n-vector `(x_0, y_0, x_1, …)`.
    pub fn mode(&self, i: usize) -> &[f64] {
        let d = 2 * self.n();
        &self.modes[i * d..(i + 1) * d]
    }

    /// All eigen-expressions, row-major `m × 2n`.
    pub fn modes_flat(&self) -> &[f64] {
        &self.modes
    }

    pub fn eigenvalues(&self) -> &[f64] {
        &self.eigenvalues
    }

    /// `σ_i = √λ_i`.
    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// Alignment weights `W` of eq. 17, per point.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// Expression vector of a shape already aligned to the mean:
    /// `e_i = ṽ_iᵀ(v − v̄)` (the orthogonal projection, inverse of eq. 8).
    pub fn project(&self, aligned: &[[f64; 2]]) -> Vec<f64> {
        let mut e = vec![0.0; self.m()];
        self.project_into(aligned, &mut e);
        e
    }

    /// [`ExpressionModel::project`] into `e` (length m). Panics on wrong lengths.
    pub fn project_into(&self, aligned: &[[f64; 2]], e: &mut [f64]) {
        assert_eq!(
            aligned.len(),
            self.n(),
            "project: shape has the wrong number of points"
        );
        assert_eq!(e.len(), self.m(), "project: e has the wrong length");
        let m = self.m();
        e.iter_mut().for_each(|x| *x = 0.0);
        for (j, (p, q)) in aligned.iter().zip(&self.mean).enumerate() {
            let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
            let vx = &self.modes_pm[2 * j * m..(2 * j + 1) * m];
            let vy = &self.modes_pm[(2 * j + 1) * m..(2 * j + 2) * m];
            for ((ei, a), b) in e.iter_mut().zip(vx).zip(vy) {
                *ei += dx * a + dy * b;
            }
        }
    }

    /// Eq. 7 with a configurable limit: `e_i ← clamp(e_i, −k·σ_i, k·σ_i)`
    /// (the paper uses `k = 3`). NaN becomes 0.
    pub fn clamp(&self, e: &mut [f64], limit_sigmas: f64) {
        for (ei, s) in e.iter_mut().zip(&self.sigma) {
            let lim = limit_sigmas * s;
            *ei = if ei.is_nan() {
                0.0
            } else {
                ei.clamp(-lim, lim)
            };
        }
    }

    /// Eq. 8: `v' = v̄ + Σ_i e_i ṽ_i` (model frame).
    pub fn reconstruct(&self, e: &[f64]) -> Vec<[f64; 2]> {
        let mut out = vec![[0.0; 2]; self.n()];
        self.reconstruct_into(e, &mut out);
        out
    }

    /// [`ExpressionModel::reconstruct`] into `out` (n points).
    pub fn reconstruct_into(&self, e: &[f64], out: &mut [[f64; 2]]) {
        assert_eq!(e.len(), self.m(), "reconstruct: e has the wrong length");
        assert_eq!(
            out.len(),
            self.n(),
            "reconstruct: out has the wrong number of points"
        );
        let m = self.m();
        for (j, (o, q)) in out.iter_mut().zip(&self.mean).enumerate() {
            let vx = &self.modes_pm[2 * j * m..(2 * j + 1) * m];
            let vy = &self.modes_pm[(2 * j + 1) * m..(2 * j + 2) * m];
            let (mut x, mut y) = (q[0], q[1]);
            for ((ei, a), b) in e.iter().zip(vx).zip(vy) {
                x += ei * a;
                y += ei * b;
            }
            *o = [x, y];
        }
    }

    /// Weighted least-squares expression of an aligned shape:
    /// `min_e Σ_j ω_j |v_j − v̄_j − Σ_i e_i ṽ_ij|² + τ Σ_i e_i²/λ_i`, i.e.
    /// `(Vᵀ Ω V + τ Λ⁻¹) e = Vᵀ Ω (v − v̄)`.
    ///
    /// Beyond the paper: its projection `ṽ_iᵀ(v − v̄)` is this with all `ω` equal
    /// and `τ = 0` (then `VᵀΩV ∝ I`). With uneven weights the modes are no longer
    /// orthogonal under Ω, and projecting each separately would let an occluded
    /// point leak into every mode. `τ` is a Gaussian prior `e_i ~ N(0, λ_i)` with
    /// noise variance `τ / ω_j` per coordinate; it keeps modes that only the
    /// low-weight points observe near 0 instead of undetermined.
    /// `normal` and `rhs` are scratch (m² and m). Returns false if singular.
    fn project_weighted(
        &self,
        aligned: &[[f64; 2]],
        omega: &[f64],
        prior_var: f64,
        normal: &mut [f64],
        e: &mut [f64],
    ) -> bool {
        let m = self.m();
        let tri = m * (m + 1) / 2;
        // VᵀΩV = Σ_j ω_j G_j with the per-point Gram matrices G_j precomputed
        // (packed lower triangles), accumulated in normal[..tri]: one contiguous
        // multiply-add sweep per point.
        normal[..tri].iter_mut().for_each(|x| *x = 0.0);
        e.iter_mut().for_each(|x| *x = 0.0);
        for (j, (p, q)) in aligned.iter().zip(&self.mean).enumerate() {
            let w = omega[j];
            if w == 0.0 {
                continue;
            }
            let g = &self.gram[j * tri..(j + 1) * tri];
            for (acc, gv) in normal[..tri].iter_mut().zip(g) {
                *acc += w * gv;
            }
            let (dx, dy) = (w * (p[0] - q[0]), w * (p[1] - q[1]));
            let vx = &self.modes_pm[2 * j * m..(2 * j + 1) * m];
            let vy = &self.modes_pm[(2 * j + 1) * m..(2 * j + 2) * m];
            for ((ei, a), b) in e.iter_mut().zip(vx).zip(vy) {
                *ei += dx * a + dy * b;
            }
        }
        // Unpack in place, last entry first: the packed index of (i, k) never
        // exceeds its full index i·m + k, so nothing unread is overwritten.
        for i in (0..m).rev() {
            for k in (0..=i).rev() {
                normal[i * m + k] = normal[i * (i + 1) / 2 + k];
            }
        }
        for i in 0..m {
            normal[i * m + i] += prior_var / self.eigenvalues[i];
        }
        linalg::cholesky_solve(normal, e, m)
    }

    /// The model-based adjustment with default parameters and a fresh workspace
    /// (allocates; a per-frame loop should use [`ExpressionModel::adjust_with`]).
    pub fn adjust(
        &self,
        shape: &[[f64; 2]],
        point_confidence: &[f64],
    ) -> Result<Adjustment, ModelError> {
        let mut ws = AdjustWorkspace::new(self);
        let mut out = Adjustment::default();
        self.adjust_with(
            &mut ws,
            shape,
            point_confidence,
            &AdjustParams::default(),
            &mut out,
        )?;
        Ok(out)
    }

    /// Model-based adjustment (sec. 2.3, 3.2): corrects individually tracked points
    /// `shape` (image coordinates) so that they form a valid expression.
    ///
    /// Each iteration:
    /// 1. weights `ω_j = W_j · c_j · r_j` (model weight, the tracker's confidence
    ///    `c_j` in [0, 1] — e.g. the jet similarity — and a robust weight `r_j`,
    ///    1 at first), so an occluded point pulls less;
    /// 2. `A` = the weighted alignment (eq. 17) of `shape` onto the target
    ///    (the mean `v̄` the first time, as in the paper);
    /// 3. `e` = projection of `A(shape)` (plain when all `ω` are equal, weighted
    ///    least squares otherwise), clamped by eq. 7;
    /// 4. `v' = v̄ + Σ e_i ṽ_i` (eq. 8);
    /// 5. robust weights `r_j` from the residuals `|A(shape_j) − v'_j|`.
    ///
    /// The output shape is `A⁻¹(v')` (eq. 18).
    ///
    /// Beyond the paper (all switchable in [`AdjustParams`]):
    /// * after the first iteration the target of the alignment is the current
    ///   reconstruction `v'` rather than `v̄` (Cootes' active shape model fit):
    ///   aligning a strongly expressive shape to the neutral mean shrinks it and
    ///   biases `e`; the fixed point of the iteration reproduces a shape of the
    ///   model exactly;
    /// * iteratively re-weighted least squares (Tukey or Huber on the residual,
    ///   scale from the median residual) so that points that drifted — up to
    ///   about a third of them, the paper's limit — stop pulling the fit even when
    ///   their confidence does not say so;
    /// * weighted projection with a small Gaussian prior (see `prior_var`).
    ///
    /// Points with a non-finite coordinate, or a non-finite / non-positive
    /// confidence, are treated as missing (weight 0) and are filled in by the model.
    pub fn adjust_with(
        &self,
        ws: &mut AdjustWorkspace,
        shape: &[[f64; 2]],
        point_confidence: &[f64],
        params: &AdjustParams,
        out: &mut Adjustment,
    ) -> Result<(), ModelError> {
        let n = self.n();
        let m = self.m();
        if shape.len() != n {
            return Err(ModelError::Shape {
                what: "shape",
                expected: n,
                found: shape.len(),
            });
        }
        if point_confidence.len() != n {
            return Err(ModelError::Shape {
                what: "point confidence",
                expected: n,
                found: point_confidence.len(),
            });
        }
        ws.resize(n, m);
        out.resize(n, m);
        let wmean = self.start_weights(ws, shape, point_confidence)?;
        ws.target.copy_from_slice(&self.mean);
        if let (Some(gate), true) = (params.prior_gate, params.robust != RobustLoss::None) {
            self.prior_gate(ws, gate, params.min_residual_scale, wmean)?;
        }
        ws.e.iter_mut().for_each(|x| *x = 0.0);
        let mut alignment = Similarity::IDENTITY;
        let mut iterations = 0;
        let max_iter = params.max_iterations.max(1);

        for it in 0..max_iter {
            iterations = it + 1;
            let mut uniform = self.iteration_weights(ws, wmean);
            let a = match align_weighted(&ws.shape, &ws.target, &ws.omega) {
                Ok(a) => a,
                // The robust weights may have left too few points: fall back to
                // the confidences alone rather than failing the frame.
                Err(_) if it > 0 => {
                    ws.robust.iter_mut().for_each(|r| *r = 1.0);
                    ws.proj.copy_from_slice(&ws.base);
                    for j in 0..n {
                        ws.omega[j] = ws.base[j] * self.weights[j] / wmean;
                    }
                    uniform = false;
                    align_weighted(&ws.shape, &ws.target, &ws.omega)?
                }
                Err(e) => return Err(e.into()),
            };
            a.apply_into(&ws.shape, &mut ws.aligned);

            ws.e_prev.copy_from_slice(&ws.e);
            if uniform || m == 0 {
                self.project_into(&ws.aligned, &mut ws.e);
            } else if !self.project_weighted(
                &ws.aligned,
                &ws.proj,
                params.prior_var,
                &mut ws.normal,
                &mut ws.e,
            ) {
                // Singular even with the prior (prior_var = 0 and modes unobserved):
                // the orthogonal projection is the best we can do.
                self.project_into(&ws.aligned, &mut ws.e);
            }
            self.clamp(&mut ws.e, params.sigma_limit);
            self.reconstruct_into(&ws.e, &mut ws.recon);

            // Change since the last iteration, in model units: e, and the
            // alignment's drift `A_new ∘ A_old⁻¹` near the model origin.
            let de =
                ws.e.iter()
                    .zip(&ws.e_prev)
                    .map(|(x, y)| (x - y).abs())
                    .fold(0.0, f64::max);
            let drift = a.compose(&alignment.inverse());
            let da = (drift.a - 1.0).abs() + drift.b.abs() + drift.tx.abs() + drift.ty.abs();
            alignment = a;

            out.residual_scale = robust_reweight(ws, n, params);

            if params.align_to_reconstruction {
                ws.target.copy_from_slice(&ws.recon);
            }
            if it > 0 && de.max(da) < params.tolerance {
                break;
            }
        }

        let inv = alignment.inverse();
        for j in 0..n {
            out.shape[j] = inv.apply(ws.recon[j]);
            out.residuals[j] = if ws.base[j] > 0.0 {
                dist(shape[j], out.shape[j])
            } else {
                f64::INFINITY
            };
            out.point_weights[j] = ws.base[j] * ws.robust[j];
        }
        out.e.copy_from_slice(&ws.e);
        out.alignment = alignment;
        out.iterations = iterations;
        Ok(())
    }
}

impl ExpressionModel {
    /// Starts the weights of [`adjust_with`](Self::adjust_with); returns the mean
    /// model weight.
    ///
    /// `base` = the confidence (0 for a missing point). The alignment weighs a
    /// point by W_j·c_j·r_j (W normalised to mean 1); the projection by c_j·r_j
    /// only: W says how well a point fixes the pose, not how noisy it is, and
    /// the paper projects with equal weights. At full confidence a point has
    /// projection weight 1, so `prior_var` is a noise variance per coordinate.
    fn start_weights(
        &self,
        ws: &mut AdjustWorkspace,
        shape: &[[f64; 2]],
        point_confidence: &[f64],
    ) -> Result<f64, ModelError> {
        let n = self.n();
        let wmean = self.weights.iter().sum::<f64>() / n as f64;
        let mut total = 0.0;
        for j in 0..n {
            let c = point_confidence[j];
            let ok = c.is_finite() && c > 0.0 && shape[j][0].is_finite() && shape[j][1].is_finite();
            ws.base[j] = if ok { c.min(1.0) } else { 0.0 };
            // A missing point still needs finite coordinates for the arithmetic
            // below (it has weight 0 everywhere): use the origin.
            ws.shape[j] = if ok { shape[j] } else { [0.0, 0.0] };
            total += ws.base[j] * self.weights[j];
            ws.robust[j] = 1.0;
        }
        if !(total > 0.0) {
            return Err(ModelError::NoConfidence);
        }
        Ok(wmean)
    }

    /// One iteration's projection (`ws.proj`) and alignment (`ws.omega`) weights;
    /// true when every point weighs the same (the plain projection then suffices).
    fn iteration_weights(&self, ws: &mut AdjustWorkspace, wmean: f64) -> bool {
        let mut first = f64::NAN;
        let mut uniform = true;
        for j in 0..self.n() {
            let w = ws.base[j] * ws.robust[j];
            ws.proj[j] = w;
            ws.omega[j] = w * self.weights[j] / wmean;
            if first.is_nan() {
                first = w;
            } else if (w - first).abs() > 1e-12 * first.abs().max(1e-300) {
                uniform = false;
            }
        }
        uniform
    }

    /// See [`AdjustParams::prior_gate`]: sets `ws.robust` from rigid fits to the mean.
    fn prior_gate(
        &self,
        ws: &mut AdjustWorkspace,
        cutoff: f64,
        floor: f64,
        wmean: f64,
    ) -> Result<(), ModelError> {
        let n = self.n();
        let floor2 = floor * floor;
        for round in 0..3 {
            for j in 0..n {
                ws.omega[j] = ws.base[j] * ws.robust[j] * self.weights[j] / wmean;
            }
            let a = match align_weighted(&ws.shape, &self.mean, &ws.omega) {
                Ok(a) => a,
                Err(_) if round > 0 => break, // gated too hard: keep the last weights
                Err(e) => return Err(e.into()),
            };
            let mut kept = 0;
            for j in 0..n {
                let z =
                    dist(a.apply(ws.shape[j]), self.mean[j]) / (self.point_var[j] + floor2).sqrt();
                ws.robust[j] = RobustLoss::Tukey { c: cutoff }.weight(z);
                if ws.robust[j] > 0.0 && ws.base[j] > 0.0 {
                    kept += 1;
                }
            }
            if kept < 3 {
                // An expression (or a pose) beyond the model: let the fit decide.
                ws.robust.iter_mut().for_each(|r| *r = 1.0);
                break;
            }
        }
        Ok(())
    }
}

/// Not `hypot`: a libm call, a share of the adjustment's time, for overflow safety
/// that coordinates do not need.
#[inline]
fn dist(p: [f64; 2], q: [f64; 2]) -> f64 {
    let (dx, dy) = (p[0] - q[0], p[1] - q[1]);
    (dx * dx + dy * dy).sqrt()
}

/// Robust loss for the re-weighting in [`ExpressionModel::adjust_with`], on the
/// residual divided by the robust scale `s = 1.4826 · median residual`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum RobustLoss {
    /// Plain least squares (the paper): every point keeps its weight.
    None,
    /// Huber: weight `min(1, k / (r/s))`; never rejects a point entirely.
    Huber { k: f64 },
    /// Tukey's biweight: `(1 − (r/(c·s))²)²` inside `c·s`, 0 outside — a point
    /// beyond `c·s` stops pulling altogether.
    Tukey { c: f64 },
}

impl RobustLoss {
    /// Weight of a residual `u = r / s`.
    #[inline]
    pub fn weight(&self, u: f64) -> f64 {
        match *self {
            RobustLoss::None => 1.0,
            RobustLoss::Huber { k } => {
                if u <= k {
                    1.0
                } else {
                    k / u
                }
            }
            RobustLoss::Tukey { c } => {
                if u >= c {
                    0.0
                } else {
                    let t = u / c;
                    (1.0 - t * t).powi(2)
                }
            }
        }
    }
}

/// Parameters of [`ExpressionModel::adjust_with`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct AdjustParams {
    /// Eq. 7's limit, in standard deviations (paper: 3).
    pub sigma_limit: f64,
    /// Robust re-weighting; `RobustLoss::None` for the paper's plain fit.
    pub robust: RobustLoss,
    /// Most iterations (1 with `robust: None` and `align_to_reconstruction: false`
    /// is exactly the paper's single pass).
    pub max_iterations: usize,
    /// Stop when `e` and the alignment change less than this (model units: 3e-4
    /// is 0.013 px at the region's face size, 42 px RMS radius). The fit
    /// converges linearly, about ×0.55 an iteration: 1e-5 ran to the cap of 12 on
    /// nearly every frame; 3e-4 stops after 7–9 on average at the same accuracy
    /// (the people clips, franck, robustness); 1e-3 after 5, where one of the
    /// video section's lost tracks (hamilton, no model) went unreported.
    pub tolerance: f64,
    /// Floor of the robust residual scale, model units (the model frame has unit
    /// RMS radius, so 0.01 ≈ 1% of the face size ≈ 0.5 px on a 50 px face):
    /// keeps nearly exact data from flagging its own rounding as outliers.
    pub min_residual_scale: f64,
    /// Prior noise variance τ of the weighted projection (model units², for a
    /// point of average weight at full confidence); see `project_weighted`. The
    /// default is a regulariser only (its bias on `e_i` is `τ/λ_i` relative).
    pub prior_var: f64,
    /// Align to the current reconstruction after the first pass (see `adjust_with`).
    pub align_to_reconstruction: bool,
    /// Robust start (with a robust loss only): before the first fit, a few rigid
    /// alignments to the mean re-weight each point by its distance from the mean
    /// in units of its own standard deviation under the model
    /// (`√(Σ_i λ_i |ṽ_ij|² + min_residual_scale²)`), Tukey with this cut-off.
    /// A drifted point is far outside what any expression explains, while the
    /// first least-squares fit would spread its error over the modes and hide it.
    pub prior_gate: Option<f64>,
}

impl Default for AdjustParams {
    fn default() -> Self {
        AdjustParams {
            sigma_limit: 3.0,
            robust: RobustLoss::Tukey { c: 3.0 },
            max_iterations: 12,
            tolerance: 3e-4,
            min_residual_scale: 0.01,
            prior_var: 1e-9,
            align_to_reconstruction: true,
            prior_gate: Some(4.0),
        }
    }
}

impl AdjustParams {
    /// The paper's adjustment: one pass, alignment to the mean, no re-weighting.
    pub fn paper() -> AdjustParams {
        AdjustParams {
            robust: RobustLoss::None,
            max_iterations: 1,
            align_to_reconstruction: false,
            ..AdjustParams::default()
        }
    }
}

/// Result of the model-based adjustment.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Adjustment {
    /// Adjusted points, image coordinates (`A⁻¹(v̄ + Σ e_i ṽ_i)`).
    pub shape: Vec<[f64; 2]>,
    /// Expression vector (model-frame units), clamped by eq. 7.
    pub e: Vec<f64>,
    /// The alignment `A` taking the image shape onto the model frame (eq. 16–17);
    /// its inverse (eq. 18) is the head's scale, roll and position.
    pub alignment: Similarity,
    /// Per point, image pixels: distance between the input point and its adjusted
    /// position (∞ for a missing input point) — large means the tracker drifted.
    pub residuals: Vec<f64>,
    /// Per point, confidence × robust weight at the end, in [0, 1]: 0 means the
    /// point was ignored (missing, or rejected as an outlier).
    pub point_weights: Vec<f64>,
    /// Robust residual scale of the last iteration (model units; 0 without re-weighting).
    pub residual_scale: f64,
    /// Iterations run.
    pub iterations: usize,
}

impl Adjustment {
    fn resize(&mut self, n: usize, m: usize) {
        self.shape.resize(n, [0.0; 2]);
        self.e.resize(m, 0.0);
        self.residuals.resize(n, 0.0);
        self.point_weights.resize(n, 0.0);
    }
}

/// Scratch memory for [`ExpressionModel::adjust_with`]; keep one per tracker so
/// that the per-frame adjustment does not allocate.
#[derive(Clone, Debug, Default)]
pub struct AdjustWorkspace {
    shape: Vec<[f64; 2]>,
    base: Vec<f64>,
    robust: Vec<f64>,
    omega: Vec<f64>,
    proj: Vec<f64>,
    target: Vec<[f64; 2]>,
    aligned: Vec<[f64; 2]>,
    recon: Vec<[f64; 2]>,
    resid: Vec<f64>,
    sort: Vec<f64>,
    e: Vec<f64>,
    e_prev: Vec<f64>,
    normal: Vec<f64>,
}

impl AdjustWorkspace {
    pub fn new(model: &ExpressionModel) -> AdjustWorkspace {
        let mut ws = AdjustWorkspace::default();
        ws.resize(model.n(), model.m());
        ws
    }

    fn resize(&mut self, n: usize, m: usize) {
        for v in [
            &mut self.shape,
            &mut self.target,
            &mut self.aligned,
            &mut self.recon,
        ] {
            v.resize(n, [0.0; 2]);
        }
        for v in [
            &mut self.base,
            &mut self.robust,
            &mut self.omega,
            &mut self.proj,
            &mut self.resid,
            &mut self.sort,
        ] {
            v.resize(n, 0.0);
        }
        self.e.resize(m, 0.0);
        self.e_prev.resize(m, 0.0);
        self.normal.resize(m * m, 0.0);
    }
}

/// The residuals `|A(shape_j) − v'_j|` (into `ws.resid`) and, with a robust loss,
/// the robust weights from them (into `ws.robust`); returns the residual scale
/// (0 without a robust loss).
fn robust_reweight(ws: &mut AdjustWorkspace, n: usize, params: &AdjustParams) -> f64 {
    let mut residual_scale = 0.0;
    for j in 0..n {
        let r = dist(ws.aligned[j], ws.recon[j]);
        ws.resid[j] = r;
    }
    if params.robust != RobustLoss::None {
        // Robust scale: 1.4826 × median residual of the points that count.
        let mut k = 0;
        for j in 0..n {
            if ws.base[j] > 0.0 {
                ws.sort[k] = ws.resid[j];
                k += 1;
            }
        }
        let mid = k / 2;
        let med = *ws.sort[..k]
            .select_nth_unstable_by(mid, |x, y| x.total_cmp(y))
            .1;
        residual_scale = (1.4826 * med).max(params.min_residual_scale);
        for j in 0..n {
            ws.robust[j] = params.robust.weight(ws.resid[j] / residual_scale);
        }
    }
    residual_scale
}

#[cfg(test)]
pub(crate) mod tests;
