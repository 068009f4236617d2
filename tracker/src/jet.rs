//! Jets and their comparison (paper §2.2; Wiskott et al. 1997, "Face recognition by
//! elastic bunch graph matching", for the amplitude and phase-sensitive similarities).

pub use crate::kernels::JET_LEN;
use crate::kernels::{GaborParams, NUM_ORIENTS};
use num_complex::Complex32;

/// A jet (paper eq. 4): the 24 complex Gabor coefficients at one point, index
/// `j = μ + 6ν` (ν = frequency, 0 = highest; μ = orientation).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C)]
pub struct Jet(pub [Complex32; JET_LEN]);

impl Default for Jet {
    fn default() -> Self {
        Jet::ZERO
    }
}

impl Jet {
    pub const ZERO: Jet = Jet([Complex32 { re: 0.0, im: 0.0 }; JET_LEN]);

    #[inline]
    pub fn index(nu: usize, mu: usize) -> usize {
        mu + NUM_ORIENTS * nu
    }

    #[inline]
    pub fn get(&self, nu: usize, mu: usize) -> Complex32 {
        self.0[Self::index(nu, mu)]
    }

    /// The jet as a real 48-vector `[re₀, im₀, re₁, im₁, …]`, the space in which eq. 5
    /// is a cosine.
    #[inline]
    pub fn as_floats(&self) -> &[f32; 2 * JET_LEN] {
        // SAFETY: Complex32 is #[repr(C)] { re: f32, im: f32 }, so [Complex32; 24] has the
        // layout of [f32; 48].
        unsafe { &*(self.0.as_ptr() as *const [f32; 2 * JET_LEN]) }
    }

    pub fn from_floats(v: &[f32; 2 * JET_LEN]) -> Jet {
        let mut j = Jet::ZERO;
        for (c, p) in j.0.iter_mut().zip(v.chunks_exact(2)) {
            *c = Complex32::new(p[0], p[1]);
        }
        j
    }

    /// Euclidean norm of the 48-vector, `sqrt(Σ|J_j|²)`.
    pub fn norm(&self) -> f32 {
        // Eight partial sums, as `NormJet::dot`: one running sum was a chain of 48
        // dependent additions, a per-point cost of the search's sub-pixel step.
        let v = self.as_floats();
        let mut acc = [0.0f32; 8];
        for k in 0..2 * JET_LEN / 8 {
            for i in 0..8 {
                acc[i] += v[8 * k + i] * v[8 * k + i];
            }
        }
        ((acc[0] + acc[4]) + (acc[1] + acc[5]) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))).sqrt()
    }

    pub fn amplitudes(&self) -> [f32; JET_LEN] {
        let mut a = [0.0; JET_LEN];
        for (a, c) in a.iter_mut().zip(&self.0) {
            *a = c.norm();
        }
        a
    }

    pub fn phases(&self) -> [f32; JET_LEN] {
        let mut p = [0.0; JET_LEN];
        for (p, c) in p.iter_mut().zip(&self.0) {
            *p = c.im.atan2(c.re);
        }
        p
    }

    /// Unit-length form, so that eq. 5 becomes one dot product.
    pub fn normalized(&self) -> NormJet {
        NormJet::new(self)
    }
}

/// A jet scaled to unit norm as a real 48-vector: `a.dot(&b)` is eq. 5's `S(J, J')`.
/// A zero jet stays zero (and so has similarity 0 with everything).
#[derive(Clone, Copy, Debug, PartialEq)]
#[repr(C, align(32))]
pub struct NormJet {
    pub v: [f32; 2 * JET_LEN],
}

impl NormJet {
    pub fn new(j: &Jet) -> NormJet {
        let n = j.norm();
        let s = if n > 0.0 { 1.0 / n } else { 0.0 };
        let mut v = *j.as_floats();
        v.iter_mut().for_each(|x| *x *= s);
        NormJet { v }
    }

    /// Eq. 5 between two normalised jets.
    #[inline]
    pub fn dot(&self, other: &NormJet) -> f32 {
        // Eight partial sums over fixed-size arrays: the compiler unrolls and vectorises
        // without needing licence to reassociate.
        let mut acc = [0.0f32; 8];
        for k in 0..2 * JET_LEN / 8 {
            for i in 0..8 {
                acc[i] += self.v[8 * k + i] * other.v[8 * k + i];
            }
        }
        (acc[0] + acc[4]) + (acc[1] + acc[5]) + ((acc[2] + acc[6]) + (acc[3] + acc[7]))
    }

    /// Eq. 5 against an unnormalised jet.
    pub fn similarity(&self, j: &Jet) -> f32 {
        self.dot(&NormJet::new(j))
    }
}

/// Paper eq. 5: `S(J, J') = Σ (R R' + I I') / sqrt(Σ|J|² Σ|J'|²)`, the cosine of the
/// two jets as real 48-vectors. Invariant to `I → aI + b` (a > 0) because the kernels are
/// DC-free and the expression is scale-free. 0 when either jet is zero.
pub fn similarity(a: &Jet, b: &Jet) -> f32 {
    let (fa, fb) = (a.as_floats(), b.as_floats());
    let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for i in 0..2 * JET_LEN {
        let (x, y) = (fa[i] as f64, fb[i] as f64);
        ab += x * y;
        aa += x * x;
        bb += y * y;
    }
    let d = (aa * bb).sqrt();
    if d > 0.0 {
        (ab / d) as f32
    } else {
        0.0
    }
}

/// Wiskott's amplitude similarity `S_a(J, J') = Σ a_j a'_j / sqrt(Σ a_j² Σ a'_j²)`: ignores
/// phase, so it varies smoothly with position (useful far from the optimum).
pub fn magnitude_similarity(a: &Jet, b: &Jet) -> f32 {
    let (mut ab, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for (x, y) in a.0.iter().zip(&b.0) {
        let (p, q) = (x.norm() as f64, y.norm() as f64);
        ab += p * q;
        aa += p * p;
        bb += q * q;
    }
    let d = (aa * bb).sqrt();
    if d > 0.0 {
        (ab / d) as f32
    } else {
        0.0
    }
}

/// The best match of `j` in a bunch of reference jets (several views of one point):
/// `(index, max_i S(bunch_i, j))` by eq. 5, or `None` for an empty bunch.
pub fn best_of(bunch: &[Jet], j: &Jet) -> Option<(usize, f32)> {
    let nj = NormJet::new(j);
    best_of_normed(&bunch.iter().map(NormJet::new).collect::<Vec<_>>(), &nj)
}

/// [`best_of`] on normalised jets (no allocation, one dot product per view).
pub fn best_of_normed(bunch: &[NormJet], j: &NormJet) -> Option<(usize, f32)> {
    let mut best: Option<(usize, f32)> = None;
    for (i, b) in bunch.iter().enumerate() {
        let s = b.dot(j);
        if best.is_none_or(|(_, bs)| s > bs) {
            best = Some((i, s));
        }
    }
    best
}

/// Wrap an angle to (−π, π].
#[inline]
fn wrap(a: f64) -> f64 {
    use std::f64::consts::PI;
    // The nearest whole turn by the 1.5·2⁵² trick (f64::round is a libm call on
    // baseline x86-64, and a cast does not vectorise); exact for |q| < 2⁵¹, and the
    // phases here are a few turns at most. Branch-free, so that the loops over a
    // jet's coefficients vectorise.
    const SHIFTER: f64 = 6_755_399_441_055_744.0;
    let q = a * (0.5 / PI);
    let n = (q + SHIFTER) - SHIFTER;
    let r = a - (2.0 * PI) * n;
    let r = if r <= -PI { r + 2.0 * PI } else { r };
    if r > PI {
        r - 2.0 * PI
    } else {
        r
    }
}

/// Wiskott's phase-sensitive similarity
/// `S_φ(J, J', d) = Σ a_j a'_j cos(φ_j − φ'_j − d·k_j) / sqrt(Σa_j² Σa'_j²)`.
/// With `J` = reference and `J'` = observed, `d` is the displacement from the observed
/// point to the reference feature (see [`estimate_displacement`]).
pub fn phase_similarity(
    reference: &Jet,
    observed: &Jet,
    d: (f32, f32),
    params: &GaborParams,
) -> f32 {
    let kv = wave_vectors(params);
    let (mut num, mut aa, mut bb) = (0.0f64, 0.0f64, 0.0f64);
    for j in 0..JET_LEN {
        let (p, q) = (reference.0[j], observed.0[j]);
        let (pr, pi, qr, qi) = (p.re as f64, p.im as f64, q.re as f64, q.im as f64);
        // a a' cos(φ − φ' − d·k) = Re(p q̄ e^{−i d·k}): no atan2 per coefficient.
        let (zr, zi) = (pr * qr + pi * qi, pi * qr - pr * qi);
        let (s, c) = (d.0 as f64 * kv[j].0 + d.1 as f64 * kv[j].1).sin_cos();
        num += zr * c + zi * s;
        aa += pr * pr + pi * pi;
        bb += qr * qr + qi * qi;
    }
    let den = (aa * bb).sqrt();
    if den > 0.0 {
        (num / den) as f32
    } else {
        0.0
    }
}

/// [`GaborParams::wave_vectors`], cached for the default parameters: computing them
/// (72 transcendental calls) cost more than the displacement estimate itself.
fn wave_vectors(params: &GaborParams) -> [(f64, f64); JET_LEN] {
    static DEFAULT: std::sync::OnceLock<(GaborParams, [(f64, f64); JET_LEN])> =
        std::sync::OnceLock::new();
    let (p, kv) = DEFAULT.get_or_init(|| {
        let p = GaborParams::default();
        (p, p.wave_vectors())
    });
    if p == params {
        *kv
    } else {
        params.wave_vectors()
    }
}

/// Result of [`estimate_displacement`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Displacement {
    /// Pixels to add to the observed point to reach the reference feature.
    pub dx: f32,
    pub dy: f32,
    /// `S_φ` at the estimated displacement.
    pub similarity: f32,
}

/// Wiskott's displacement estimation: the `d` maximising the second-order Taylor
/// expansion of `S_φ(J, J', d)`, `d = Γ⁻¹ Φ` with `Φ_x = Σ a a' k_jx (φ_j − φ'_j)`,
/// `Γ_xy = Σ a a' k_jx k_jy`, phase differences wrapped to (−π, π].
///
/// Coarse to fine: the lowest frequency alone first (its phases wrap only beyond
/// ~π/k₃ ≈ 5.7 px), then each higher frequency added with the phases corrected by the
/// running estimate, so the range is the low frequency's and the precision the high
/// ones'. `reference` is the enrolled jet, `observed` the jet at the current position
/// `x`; the feature is estimated at `x + (dx, dy)`.
pub fn estimate_displacement(
    reference: &Jet,
    observed: &Jet,
    params: &GaborParams,
) -> Displacement {
    let (dx, dy) = displacement(reference, observed, params);
    Displacement {
        dx,
        dy,
        similarity: phase_similarity(reference, observed, (dx, dy), params),
    }
}

/// [`estimate_displacement`]'s `(dx, dy)` alone, without the similarity there
/// (which costs a sine and cosine per coefficient): for the tracker's sub-pixel
/// step, which scores the moved point itself.
pub fn displacement(reference: &Jet, observed: &Jet, params: &GaborParams) -> (f32, f32) {
    let kv = wave_vectors(params);
    let mut w = [0.0f64; JET_LEN];
    let mut dphi = [0.0f64; JET_LEN];
    for j in 0..JET_LEN {
        let (p, q) = (reference.0[j], observed.0[j]);
        // a a' and φ − φ' (mod 2π; only wrapped differences are used) from p q̄: one
        // arctangent instead of two.
        let (zr, zi) = (p.re * q.re + p.im * q.im, p.im * q.re - p.re * q.im);
        let (zr, zi) = (zr as f64, zi as f64);
        w[j] = (zr * zr + zi * zi).sqrt();
        dphi[j] = atan2_poly(zi as f32, zr as f32) as f64;
    }
    let (mut dx, mut dy) = (0.0f64, 0.0f64);
    // Frequency levels from the lowest (ν = 3) up; the last level is solved twice, the
    // second pass removing the residual of the Taylor approximation. Level ν's
    // coefficients are `6ν..6ν + 6` (`Jet::index`), so levels ν.. are one run.
    let schedule = [3usize, 2, 1, 0, 0];
    for &lowest_nu in &schedule {
        let (mut gxx, mut gxy, mut gyy, mut px, mut py) = (0.0, 0.0, 0.0, 0.0, 0.0);
        for j in Jet::index(lowest_nu, 0)..JET_LEN {
            let (kx, ky) = kv[j];
            let r = wrap(dphi[j] - (dx * kx + dy * ky));
            gxx += w[j] * kx * kx;
            gxy += w[j] * kx * ky;
            gyy += w[j] * ky * ky;
            px += w[j] * kx * r;
            py += w[j] * ky * r;
        }
        let det = gxx * gyy - gxy * gxy;
        if det.abs() <= 1e-12 * (gxx * gyy).abs().max(f64::MIN_POSITIVE) {
            continue;
        }
        dx += (gyy * px - gxy * py) / det;
        dy += (gxx * py - gxy * px) / det;
    }
    (dx as f32, dy as f32)
}

/// `atan2(y, x)` to within 1e-7 rad (Abramowitz & Stegun 4.4.49 on the octant, error
/// ≤ 2e-8, plus f32 rounding), without libm's call: the sub-pixel step takes 24 a
/// point, and libm's were half its time. `(0, 0)` gives 0.
#[inline]
fn atan2_poly(y: f32, x: f32) -> f32 {
    use std::f32::consts::{FRAC_PI_2, PI};
    let (ax, ay) = (x.abs(), y.abs());
    let (lo, hi) = (ax.min(ay), ax.max(ay));
    let t = if hi > 0.0 { lo / hi } else { 0.0 };
    let s = t * t;
    // Plain products, not `mul_add`: without the FMA target feature that is a libm call.
    const A: [f32; 9] = [
        0.002_866_225_7,
        -0.016_165_737,
        0.042_909_614,
        -0.075_289_64,
        0.106_562_64,
        -0.142_089,
        0.199_935_51,
        -0.333_331_45,
        1.0,
    ];
    let poly = A[1..].iter().fold(A[0], |acc, &c| acc * s + c);
    let mut r = t * poly;
    if ay > ax {
        r = FRAC_PI_2 - r;
    }
    if x < 0.0 {
        r = PI - r;
    }
    if y < 0.0 {
        -r
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_lands_in_the_half_open_circle_a_whole_turn_away() {
        use std::f64::consts::PI;
        for k in -4000..=4000 {
            let a = k as f64 * 0.0123 + if k % 7 == 0 { PI } else { 0.0 };
            let r = wrap(a);
            assert!(r > -PI && r <= PI, "wrap({a}) = {r}");
            let turns = (a - r) / (2.0 * PI);
            assert!((turns - turns.round()).abs() < 1e-9, "wrap({a}) = {r}");
        }
        assert_eq!(wrap(PI), PI);
        assert_eq!(wrap(-PI), PI);
        assert!(wrap(f64::NAN).is_nan());
    }

    #[test]
    fn the_norm_is_the_length_of_the_48_vector() {
        let j = some_jet(3);
        let exact: f64 = j
            .as_floats()
            .iter()
            .map(|&v| (v as f64).powi(2))
            .sum::<f64>()
            .sqrt();
        assert!(
            (j.norm() as f64 - exact).abs() <= 1e-6 * exact,
            "{} vs {exact}",
            j.norm()
        );
    }

    fn some_jet(seed: u32) -> Jet {
        let mut j = Jet::ZERO;
        let mut s = seed.wrapping_mul(2654435761).wrapping_add(12345);
        for c in j.0.iter_mut() {
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            let a = (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
            s = s.wrapping_mul(1664525).wrapping_add(1013904223);
            let b = (s >> 8) as f32 / (1u32 << 24) as f32 - 0.5;
            *c = Complex32::new(a, b);
        }
        j
    }

    #[test]
    fn the_polynomial_arctangent_is_libms_to_a_tenth_of_a_microradian() {
        let mut worst = 0.0f64;
        for i in 0..4000 {
            let a = i as f64 * std::f64::consts::TAU / 4000.0 - std::f64::consts::PI;
            for r in [1e-6f64, 0.3, 1.0, 7.0, 1e5] {
                let (y, x) = ((r * a.sin()) as f32, (r * a.cos()) as f32);
                let d = atan2_poly(y, x) as f64 - (y as f64).atan2(x as f64);
                worst = worst.max(d.abs());
            }
        }
        assert!(worst < 4e-7, "worst error {worst}");
        assert_eq!(atan2_poly(0.0, 0.0), 0.0);
        assert!((atan2_poly(0.0, -1.0) - std::f32::consts::PI).abs() < 1e-6);
        assert!((atan2_poly(-1.0, 0.0) + std::f32::consts::FRAC_PI_2).abs() < 1e-6);
    }

    #[test]
    fn self_similarity_is_one_and_scale_free() {
        let a = some_jet(1);
        assert!((similarity(&a, &a) - 1.0).abs() < 1e-6);
        assert!((magnitude_similarity(&a, &a) - 1.0).abs() < 1e-6);
        let mut b = a;
        b.0.iter_mut().for_each(|c| *c *= 3.5);
        assert!((similarity(&a, &b) - 1.0).abs() < 1e-6);
        let n = a.normalized();
        assert!((n.dot(&n) - 1.0).abs() < 1e-5);
        let c = some_jet(2);
        assert!((n.dot(&c.normalized()) - similarity(&a, &c)).abs() < 1e-5);
        assert!(similarity(&a, &c) < 0.9);
        assert_eq!(similarity(&a, &Jet::ZERO), 0.0);
    }

    #[test]
    fn best_of_picks_the_closest_view() {
        let views = [some_jet(3), some_jet(4), some_jet(5)];
        let mut probe = views[1];
        probe.0[0] += Complex32::new(0.01, 0.0);
        let (i, s) = best_of(&views, &probe).unwrap();
        assert_eq!(i, 1);
        assert!(s > 0.99);
        assert!(best_of(&[], &probe).is_none());
    }

    #[test]
    fn displacement_of_pure_phase_ramp_is_recovered() {
        // A jet whose phases advance by k_j·t is the jet of the same pattern shifted by t.
        let p = GaborParams::default();
        let kv = p.wave_vectors();
        let r = some_jet(7);
        for &(tx, ty) in &[(0.3f64, -1.7f64), (2.5, 1.0), (-4.0, 3.0)] {
            let mut o = r;
            for j in 0..JET_LEN {
                let ph = kv[j].0 * tx + kv[j].1 * ty;
                o.0[j] *= Complex32::new(ph.cos() as f32, ph.sin() as f32);
            }
            // o is the jet at x where the reference feature sits at x − t ⇒ d = −t.
            let d = estimate_displacement(&r, &o, &p);
            assert!(
                (d.dx as f64 + tx).abs() < 1e-3 && (d.dy as f64 + ty).abs() < 1e-3,
                "{d:?} vs {tx},{ty}"
            );
            assert!((d.similarity - 1.0).abs() < 1e-4);
        }
    }
}
