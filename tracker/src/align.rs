//! Similarity alignment of feature-point vectors (paper, Appendix, eq. 16–18).
//!
//! A [`Similarity`] is kept in the linear form `a = s·cosθ`, `b = s·sinθ` of
//! Cootes et al. (1995): eq. 16 is then linear in `(a, b, tx, ty)`, which makes the
//! weighted least-squares fit of eq. 17 closed-form and cheap (one pass over the
//! points, no allocation) — it runs several times per frame inside the model-based
//! adjustment.

use std::fmt;

/// Why an alignment could not be computed. Returned instead of NaN parameters.
#[derive(Clone, Debug, PartialEq)]
pub enum AlignError {
    /// `from`, `to` and `weights` differ in length.
    LengthMismatch {
        from: usize,
        to: usize,
        weights: usize,
    },
    /// No points, or every weight is zero.
    NoWeight,
    /// A weight is negative or not finite, or a coordinate is not finite.
    NotFinite,
    /// The weighted `from` points all coincide, so rotation and scale are undetermined.
    Degenerate,
}

impl fmt::Display for AlignError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            AlignError::LengthMismatch { from, to, weights } => write!(
                f,
                "alignment: lengths differ (from {from}, to {to}, weights {weights})"
            ),
            AlignError::NoWeight => write!(f, "alignment: no point has a positive weight"),
            AlignError::NotFinite => {
                write!(
                    f,
                    "alignment: a coordinate or weight is not finite, or a weight is negative"
                )
            }
            AlignError::Degenerate => {
                write!(
                    f,
                    "alignment: the weighted points coincide; rotation and scale are undetermined"
                )
            }
        }
    }
}

impl std::error::Error for AlignError {}

/// The alignment transform `A(s, θ, tx, ty)` of eq. 16:
/// `x' = a·x − b·y + tx`, `y' = b·x + a·y + ty` with `a = s·cosθ`, `b = s·sinθ`.
///
/// With image coordinates (y down) a positive `θ` turns clockwise on screen.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Similarity {
    pub a: f64,
    pub b: f64,
    pub tx: f64,
    pub ty: f64,
}

impl Default for Similarity {
    fn default() -> Self {
        Similarity::IDENTITY
    }
}

impl Similarity {
    pub const IDENTITY: Similarity = Similarity {
        a: 1.0,
        b: 0.0,
        tx: 0.0,
        ty: 0.0,
    };

    /// From the paper's parameters `(s, θ, tx, ty)` of eq. 16.
    pub fn from_params(s: f64, theta: f64, tx: f64, ty: f64) -> Similarity {
        Similarity {
            a: s * theta.cos(),
            b: s * theta.sin(),
            tx,
            ty,
        }
    }

    /// Scale `s = √(a² + b²)`.
    pub fn scale(&self) -> f64 {
        self.a.hypot(self.b)
    }

    /// Rotation `θ = atan2(b, a)`, in (−π, π].
    pub fn rotation(&self) -> f64 {
        self.b.atan2(self.a)
    }

    /// `(s, θ, tx, ty)`.
    pub fn params(&self) -> (f64, f64, f64, f64) {
        (self.scale(), self.rotation(), self.tx, self.ty)
    }

    /// Eq. 16 applied to one point.
    #[inline]
    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        [
            self.a * p[0] - self.b * p[1] + self.tx,
            self.b * p[0] + self.a * p[1] + self.ty,
        ]
    }

    /// Eq. 16 applied to every point of `from`, written into `out` (same length).
    pub fn apply_into(&self, from: &[[f64; 2]], out: &mut [[f64; 2]]) {
        assert_eq!(from.len(), out.len(), "apply_into: lengths differ");
        for (o, p) in out.iter_mut().zip(from) {
            *o = self.apply(*p);
        }
    }

    /// Eq. 16 applied to a whole shape.
    pub fn apply_all(&self, from: &[[f64; 2]]) -> Vec<[f64; 2]> {
        from.iter().map(|p| self.apply(*p)).collect()
    }

    /// The inverse alignment of eq. 18:
    /// `A⁻¹(s, θ, tx, ty) = A(1/s, −θ, −(tx·cosθ + ty·sinθ)/s, (tx·sinθ − ty·cosθ)/s)`.
    ///
    /// Written in the `(a, b)` form: `cosθ/s = a/s²`, `sinθ/s = b/s²`, so no
    /// trigonometry is needed. Panics if the scale is zero (such a transform never
    /// comes out of [`align_weighted`]).
    pub fn inverse(&self) -> Similarity {
        let s2 = self.a * self.a + self.b * self.b;
        assert!(s2 > 0.0, "Similarity::inverse: zero scale");
        let (c, s) = (self.a / s2, self.b / s2); // cosθ/s, sinθ/s
        Similarity {
            a: c,
            b: -s,
            tx: -(self.tx * c + self.ty * s),
            ty: self.tx * s - self.ty * c,
        }
    }

    /// `self ∘ other`: apply `other` first, then `self`.
    pub fn compose(&self, other: &Similarity) -> Similarity {
        // Complex-number view: z ↦ (a + ib)·z + t, so the linear parts multiply.
        Similarity {
            a: self.a * other.a - self.b * other.b,
            b: self.a * other.b + self.b * other.a,
            tx: self.a * other.tx - self.b * other.ty + self.tx,
            ty: self.b * other.tx + self.a * other.ty + self.ty,
        }
    }
}

/// The similarity `A` that minimises eq. 17,
/// `E = Σ_i w_i |to_i − A(from_i)|²`, i.e. aligns `from` onto `to`
/// (closed form of Cootes et al. 1995, Appendix, with weighted centroids).
///
/// With weighted centroids `c_f`, `c_t` and centred points `p_i = from_i − c_f`,
/// `q_i = to_i − c_t`:
/// `a = Σ w (p·q) / Σ w|p|²`, `b = Σ w (p × q) / Σ w|p|²`, `t = c_t − [a −b; b a]·c_f`.
///
/// Errors (never NaN): lengths differ, no positive weight, a non-finite value or
/// negative weight, or the weighted `from` points coincide.
pub fn align_weighted(
    from: &[[f64; 2]],
    to: &[[f64; 2]],
    weights: &[f64],
) -> Result<Similarity, AlignError> {
    if from.len() != to.len() || from.len() != weights.len() {
        return Err(AlignError::LengthMismatch {
            from: from.len(),
            to: to.len(),
            weights: weights.len(),
        });
    }
    // First pass: total weight and weighted centroids.
    let (mut sw, mut fx, mut fy, mut gx, mut gy) = (0.0, 0.0, 0.0, 0.0, 0.0);
    for ((f, t), &w) in from.iter().zip(to).zip(weights) {
        if !(w >= 0.0) || !w.is_finite() {
            return Err(AlignError::NotFinite);
        }
        if w == 0.0 {
            continue; // a zero-weight point may even be NaN (e.g. lost): it has no effect
        }
        if !(f[0].is_finite() && f[1].is_finite() && t[0].is_finite() && t[1].is_finite()) {
            return Err(AlignError::NotFinite);
        }
        sw += w;
        fx += w * f[0];
        fy += w * f[1];
        gx += w * t[0];
        gy += w * t[1];
    }
    if !(sw > 0.0) {
        return Err(AlignError::NoWeight);
    }
    let (fx, fy, gx, gy) = (fx / sw, fy / sw, gx / sw, gy / sw);
    // Second pass on centred points: centring first keeps the sums well conditioned
    // when the shape sits far from the origin (image coordinates).
    let (mut sxx, mut sdot, mut scross, mut smag) = (0.0, 0.0, 0.0, 0.0);
    for ((f, t), &w) in from.iter().zip(to).zip(weights) {
        if w == 0.0 {
            continue;
        }
        let (px, py) = (f[0] - fx, f[1] - fy);
        let (qx, qy) = (t[0] - gx, t[1] - gy);
        sxx += w * (px * px + py * py);
        sdot += w * (px * qx + py * qy);
        scross += w * (px * qy - py * qx);
        smag += w * (f[0] * f[0] + f[1] * f[1]);
    }
    // Degenerate when the spread is zero or lost in rounding relative to where the
    // points sit (identical points far from the origin leave ~1e-16 relative noise).
    if !(sxx > 1e-24 * smag) || sxx == 0.0 {
        return Err(AlignError::Degenerate);
    }
    let a = sdot / sxx;
    let b = scross / sxx;
    Ok(Similarity {
        a,
        b,
        tx: gx - (a * fx - b * fy),
        ty: gy - (b * fx + a * fy),
    })
}

/// [`align_weighted`] with equal weights.
pub fn align(from: &[[f64; 2]], to: &[[f64; 2]]) -> Result<Similarity, AlignError> {
    // Small shapes only (sketches, tests): the weights vector is the only allocation.
    let w = vec![1.0; from.len()];
    align_weighted(from, to, &w)
}

/// The point-wise mean of shapes of equal length; None when there are none.
pub fn mean_shape(shapes: &[Vec<[f64; 2]>]) -> Option<Vec<[f64; 2]>> {
    let first = shapes.first()?;
    let n = shapes.len() as f64;
    let mut mean = vec![[0.0; 2]; first.len()];
    for s in shapes {
        assert_eq!(s.len(), mean.len(), "mean_shape: shapes differ in length");
        for (m, p) in mean.iter_mut().zip(s) {
            m[0] += p[0] / n;
            m[1] += p[1] / n;
        }
    }
    Some(mean)
}

/// Shapes brought into one frame for comparing them with each other (e.g. to
/// pick diverse samples): each aligned with equal weights onto the first, the
/// mean of those taken, and each aligned onto that mean, so that the frame does
/// not depend on the first shape's expression. Not the modeler's generalised
/// Procrustes analysis (two passes, no normalisation): good enough to rank
/// distances, not to build a model from. `None` where a shape cannot be aligned
/// (its points coincide).
pub fn align_to_common_mean(shapes: &[Vec<[f64; 2]>]) -> Vec<Option<Vec<[f64; 2]>>> {
    let Some(first) = shapes.first() else {
        return vec![];
    };
    let onto = |target: &[[f64; 2]]| -> Vec<Option<Vec<[f64; 2]>>> {
        shapes
            .iter()
            .map(|s| align(s, target).ok().map(|t| t.apply_all(s)))
            .collect()
    };
    let pass1: Vec<Vec<[f64; 2]>> = onto(first).into_iter().flatten().collect();
    match mean_shape(&pass1) {
        Some(mean) => onto(&mean),
        None => vec![None; shapes.len()],
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{Rng, SeedableRng};

    fn face(rng: &mut impl Rng, n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [
                    120.0 + 40.0 * t.cos() + rng.gen_range(-5.0..5.0),
                    90.0 + 55.0 * t.sin() + rng.gen_range(-5.0..5.0),
                ]
            })
            .collect()
    }

    fn max_dist(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max)
    }

    #[test]
    fn recovers_known_similarity_exactly() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(1);
        let from = face(&mut rng, 38);
        let truth = Similarity::from_params(1.7, 0.4, -31.0, 12.5);
        let to = truth.apply_all(&from);
        let w: Vec<f64> = (0..38).map(|_| rng.gen_range(0.1..2.0)).collect();
        let got = align_weighted(&from, &to, &w).unwrap();
        let (s, th, tx, ty) = got.params();
        assert!((s - 1.7).abs() < 1e-12, "s {s}");
        assert!((th - 0.4).abs() < 1e-12, "theta {th}");
        assert!((tx + 31.0).abs() < 1e-9 && (ty - 12.5).abs() < 1e-9);
    }

    #[test]
    fn recovers_similarity_approximately_with_noise() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(2);
        let from = face(&mut rng, 38);
        let truth = Similarity::from_params(0.8, -0.3, 15.0, -7.0);
        let to: Vec<[f64; 2]> = truth
            .apply_all(&from)
            .into_iter()
            .map(|p| {
                [
                    p[0] + rng.gen_range(-1.0..1.0),
                    p[1] + rng.gen_range(-1.0..1.0),
                ]
            })
            .collect();
        let got = align(&from, &to).unwrap();
        assert!((got.scale() - 0.8).abs() < 0.02, "{got:?}");
        assert!((got.rotation() + 0.3).abs() < 0.02, "{got:?}");
        // The fitted transform lands every point within the noise of its target.
        assert!(max_dist(&got.apply_all(&from), &to) < 2.0);
    }

    #[test]
    fn zero_weight_point_has_no_effect() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(3);
        let from = face(&mut rng, 20);
        let truth = Similarity::from_params(1.2, 0.1, 3.0, 4.0);
        let mut to = truth.apply_all(&from);
        let mut w = vec![1.0; 20];
        to[7] = [1e4, -3e4];
        w[7] = 0.0;
        let got = align_weighted(&from, &to, &w).unwrap();
        assert!((got.a - truth.a).abs() < 1e-12 && (got.b - truth.b).abs() < 1e-12);
        assert!((got.tx - truth.tx).abs() < 1e-9 && (got.ty - truth.ty).abs() < 1e-9);
        // and with weight 1 the same move does spoil it: the test can fail
        w[7] = 1.0;
        let spoiled = align_weighted(&from, &to, &w).unwrap();
        assert!((spoiled.a - truth.a).abs() > 1e-3);
        // a zero-weight NaN point (a lost point) is ignored as well
        to[7] = [f64::NAN, f64::NAN];
        w[7] = 0.0;
        assert!(align_weighted(&from, &to, &w).is_ok());
    }

    #[test]
    fn inverse_apply_is_identity_and_compose() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(4);
        let pts = face(&mut rng, 10);
        for _ in 0..50 {
            let t = Similarity::from_params(
                rng.gen_range(0.1..5.0),
                rng.gen_range(-3.1..3.1),
                rng.gen_range(-300.0..300.0),
                rng.gen_range(-300.0..300.0),
            );
            let back = t.inverse().apply_all(&t.apply_all(&pts));
            assert!(max_dist(&back, &pts) < 1e-9);
            let id = t.compose(&t.inverse());
            assert!((id.a - 1.0).abs() < 1e-12 && id.b.abs() < 1e-12);
            assert!(id.tx.abs() < 1e-9 && id.ty.abs() < 1e-9);
            let u = Similarity::from_params(0.7, 1.0, 5.0, -2.0);
            let two = t.compose(&u).apply_all(&pts);
            let seq = t.apply_all(&u.apply_all(&pts));
            assert!(max_dist(&two, &seq) < 1e-9);
        }
    }

    #[test]
    fn eq18_matches_matrix_inverse() {
        let (s, th, tx, ty) = (1.9_f64, 0.77_f64, 41.0_f64, -13.0_f64);
        let t = Similarity::from_params(s, th, tx, ty);
        let m = nalgebra::Matrix3::new(t.a, -t.b, t.tx, t.b, t.a, t.ty, 0.0, 0.0, 1.0);
        let mi = m.try_inverse().unwrap();
        let inv = t.inverse();
        // the literal eq. 18 parameters
        let lit = Similarity::from_params(
            1.0 / s,
            -th,
            -(tx * th.cos() + ty * th.sin()) / s,
            (tx * th.sin() - ty * th.cos()) / s,
        );
        for cand in [inv, lit] {
            assert!((cand.a - mi[(0, 0)]).abs() < 1e-12);
            assert!((-cand.b - mi[(0, 1)]).abs() < 1e-12);
            assert!((cand.b - mi[(1, 0)]).abs() < 1e-12);
            assert!((cand.tx - mi[(0, 2)]).abs() < 1e-10);
            assert!((cand.ty - mi[(1, 2)]).abs() < 1e-10);
        }
    }

    #[test]
    fn degenerate_inputs_are_errors() {
        let p = vec![[3.0, 4.0]; 5];
        let q = vec![[1.0, 2.0]; 5];
        assert_eq!(align(&p, &q), Err(AlignError::Degenerate));
        let far = vec![[1e6 + 0.1, -1e6]; 5];
        assert_eq!(align(&far, &q), Err(AlignError::Degenerate));
        let pts = vec![[0.0, 0.0], [1.0, 0.0], [0.0, 1.0]];
        assert_eq!(
            align_weighted(&pts, &pts, &[0.0; 3]),
            Err(AlignError::NoWeight)
        );
        assert_eq!(align_weighted(&[], &[], &[]), Err(AlignError::NoWeight));
        assert_eq!(
            align_weighted(&pts, &pts, &[1.0, -1.0, 1.0]),
            Err(AlignError::NotFinite)
        );
        assert!(matches!(
            align_weighted(&pts, &pts[..2], &[1.0; 3]),
            Err(AlignError::LengthMismatch { .. })
        ));
        // only one point carries weight: degenerate too
        assert_eq!(
            align_weighted(&pts, &pts, &[1.0, 0.0, 0.0]),
            Err(AlignError::Degenerate)
        );
    }

    #[test]
    fn common_mean_frame_removes_pose_and_skips_degenerate_shapes() {
        let mut rng = rand::rngs::StdRng::seed_from_u64(5);
        let base = face(&mut rng, 12);
        // the same two expressions, each drawn under several poses
        let mut other = base.clone();
        other[3][1] += 9.0;
        let poses = [
            (1.0, 0.0, 0.0, 0.0),
            (2.5, 0.7, 40.0, -10.0),
            (0.4, -1.2, -5.0, 300.0),
        ];
        let mut shapes = vec![];
        for (k, &(s, th, tx, ty)) in poses.iter().enumerate() {
            let t = Similarity::from_params(s, th, tx, ty);
            shapes.push(t.apply_all(if k % 2 == 0 { &base } else { &other }));
            shapes.push(t.apply_all(if k % 2 == 0 { &other } else { &base }));
        }
        shapes.push(vec![[7.0, 7.0]; 12]); // all points in one place
        let out = align_to_common_mean(&shapes);
        assert_eq!(out.len(), shapes.len());
        assert!(out[6].is_none());
        let got: Vec<&Vec<[f64; 2]>> = out[..6].iter().map(|s| s.as_ref().unwrap()).collect();
        // same expression, any pose: the same aligned shape
        for (a, b) in [(0, 3), (0, 4), (1, 2), (1, 5)] {
            assert!(max_dist(got[a], got[b]) < 1e-9, "{a} vs {b}");
        }
        // different expressions stay apart
        assert!(max_dist(got[0], got[1]) > 1.0);
        assert_eq!(mean_shape(&[]), None);
        assert!(align_to_common_mean(&[]).is_empty());
    }
}
