//! The Gabor wavelet transform of a frame (paper §2.1, eqs. 1–3), fast and exact.
//!
//! # Scheme
//! Each kernel's spectrum (eq. 2's Fourier transform) is a Gaussian of width `k/σ`
//! around its wave vector `k_j`, so the response *demodulated* by `exp(−i k_j·x)` is a
//! baseband signal. A [`JetTransform`] therefore does
//! 1. one real forward FFT of the mirror-padded, mean-subtracted frame (two rows per
//!    complex FFT);
//! 2. per kernel, a crop of the spectrum around `k_j` (the coarse grid's whole band,
//!    ±`π/spacing` ≈ 4.8–7 spectral standard deviations, beyond which the kernel is below
//!    1e-5), multiplied by the kernel spectrum, and one small inverse FFT giving the
//!    baseband on a coarse grid: spacing `h_ν ≤ spacing[ν]·σ/k_ν`, with the defaults
//!    2.5 / 3.3 / 3.75 / 5 px for ν = 0…3;
//! 3. the crop is also divided by the Fourier transform of the quintic B-spline
//!    (`sinc⁶`), so that the coarse samples are B-spline *coefficients* whose
//!    reconstruction reproduces the baseband spectrum exactly inside the grid's band; the
//!    only errors are the spline's alias images, attenuated by `(θ/(2π−θ))⁶`. A cubic
//!    spline (16 taps instead of 36, [`Spline::Cubic`]) would need ~2.5× denser grids for
//!    the same accuracy on smooth images, whose baseband spectra lean towards DC; at the
//!    default grids it gives ~1e-3 (noise) / 6e-3 (smooth) relative error, which the
//!    tracker's per-frame search uses (similarities move by ~1e-5).
//!
//! Measured against [`jet_direct`] (tests/jets_accuracy.rs): relative error of the 24-vector
//! ≤ 2e-4 on white noise and on a smooth face drawing at 256×256, 360×288, 640×480; the
//! absolute floor is ~1e-5 of the frame's RMS jet norm (f32 round-off), which is what
//! near-zero jets in flat regions see.
//!
//! A jet at a sub-pixel point ([`JetField::jet_at`]) is 6×6 (cubic: 4×4) B-spline taps on
//! each of the four frequency grids (the six orientations of a frequency share one 64-byte
//! cell, real and imaginary parts in separate 8-lane halves) and one complex rotation
//! `exp(i k_j·x)` per coefficient (polynomial sin/cos). [`JetField::best_similarity`]
//! fuses that with eq. 5 against a few normalised targets, for the search.
//!
//! # Border
//! The frame is extended by symmetric mirroring (`x = −1` reads column 0,
//! `x = W` reads column `W − 1`). The FFT size leaves at least `pad` (default
//! `3.5·σ/k_min` = 40 px) of mirrored border on each side before the periodic
//! wrap-around; beyond that the kernels' envelope is below 2e-3 of its peak, and the
//! mass that reaches further than the pad is below 3e-4 for a point on the border (and
//! falls off like a Gaussian inwards). [`jet_direct`] uses the same infinite mirror
//! extension, so the two agree everywhere in the frame (measured ≤ 2e-4 on the border
//! itself; with `pad: Some(32)`, ~5% faster at 256×256, 6e-3 on the border and 1e-4 from
//! 15 px inwards). Jets are defined for points in `[0, W−1] × [0, H−1]`; outside, the
//! position is clamped.
//!
//! # Normalisation
//! Eq. 1 is discretised as `J_j(x) = Σ_n I(n) ψ_j(x − n)` (unit pixel area), the fast path
//! uses the matching continuous transform `2π·ψ̂_j`.

use crate::image::GrayImage;
use crate::jet::{Jet, NormJet, JET_LEN};
pub use crate::kernels::{GaborParams, NUM_FREQS, NUM_ORIENTS};
use crate::workers::Workers;
use num_complex::{Complex32, Complex64};
use rustfft::{Fft, FftDirection, FftPlanner};
use std::f64::consts::PI;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Arc;

/// A point located on the coarse grids: its clamped position, each level's first
/// tap and the spline weights (see `JetField::locate`).
type Located<const T: usize> = (f32, f32, [(usize, usize); NUM_FREQS], [[f32; 8]; T]);

/// A point located for the vector paths (see `JetField::locate_avx2`): the clamped
/// point, each level's first tap (x then y) and the fractions past it.
#[cfg(target_arch = "x86_64")]
type LocatedLanes = (f32, f32, [i32; 8], std::arch::x86_64::__m256);

/// Symmetric mirror index into `0..n` (period `2n`): `−1 → 0`, `n → n − 1`.
#[inline]
pub fn reflect(i: i64, n: usize) -> usize {
    let n = n as i64;
    let m = i.rem_euclid(2 * n);
    (if m < n { m } else { 2 * n - 1 - m }) as usize
}

/// Reference jet by direct spatial convolution (eq. 1 discretised, eq. 2 kernels), in
/// `f64`, with the same mirrored border as [`JetTransform`]. Kernels are summed to
/// 6 envelope widths (`6σ/k`, tail below 2e-8: at 5 widths the truncated, no longer
/// DC-free kernel already shows 1e-4 of a jet in flat regions). Slow (~10⁵ terms a jet):
/// tests.
pub fn jet_direct(img: &GrayImage, x: f32, y: f32, params: &GaborParams) -> Jet {
    let (w, h) = (img.width, img.height);
    let mean = img.data.iter().map(|&v| v as f64).sum::<f64>() / (w * h) as f64;
    let (x, y) = (x as f64, y as f64);
    let s2 = params.sigma * params.sigma;
    let mut jet = Jet::ZERO;
    for nu in 0..NUM_FREQS {
        let k = params.k(nu);
        let r = (6.0 * params.sigma / k).ceil() as i64;
        let (cx, cy) = (x.round() as i64, y.round() as i64);
        let kv: Vec<(f64, f64)> = (0..NUM_ORIENTS)
            .map(|mu| params.wave_vector(mu + NUM_ORIENTS * nu))
            .collect();
        // exp(i k·(x − n)) factorises into x and y parts; tabulate them per orientation.
        let n_side = (2 * r + 1) as usize;
        let mut ex = vec![Complex64::new(0.0, 0.0); NUM_ORIENTS * n_side];
        let mut ey = vec![Complex64::new(0.0, 0.0); NUM_ORIENTS * n_side];
        for mu in 0..NUM_ORIENTS {
            for t in 0..n_side {
                let dx = x - (cx - r + t as i64) as f64;
                let dy = y - (cy - r + t as i64) as f64;
                ex[mu * n_side + t] = Complex64::from_polar(1.0, kv[mu].0 * dx);
                ey[mu * n_side + t] = Complex64::from_polar(1.0, kv[mu].1 * dy);
            }
        }
        let dc = (-s2 / 2.0).exp();
        let mut acc = [Complex64::new(0.0, 0.0); NUM_ORIENTS];
        for ty in 0..n_side {
            let ny = cy - r + ty as i64;
            let dy = y - ny as f64;
            let row = reflect(ny, h) * w;
            for tx in 0..n_side {
                let nx = cx - r + tx as i64;
                let dx = x - nx as f64;
                let d2 = dx * dx + dy * dy;
                let env = k * k / s2 * (-k * k * d2 / (2.0 * s2)).exp();
                let v = (img.data[row + reflect(nx, w)] as f64 - mean) * env;
                for mu in 0..NUM_ORIENTS {
                    acc[mu] += v * (ex[mu * n_side + tx] * ey[mu * n_side + ty] - dc);
                }
            }
        }
        for mu in 0..NUM_ORIENTS {
            jet.0[mu + NUM_ORIENTS * nu] = Complex32::new(acc[mu].re as f32, acc[mu].im as f32);
        }
    }
    jet
}

/// Accuracy/speed knobs of [`JetTransform`]; the defaults give a relative jet error of a
/// few 1e-4 (see the module documentation).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct TransformOptions {
    /// Minimum mirrored border on each side, pixels (`None`: `3.5·σ/k_min`).
    pub pad: Option<usize>,
    /// Coarse-grid spacing per frequency level in units of the spectral width:
    /// `h_ν ≤ spacing[ν]·σ/k_ν`. Smaller is more exact and slower; the crop spans
    /// `±π/h_ν = ±(π/spacing)·k_ν/σ`. The low frequencies get finer grids because smooth
    /// images put most of a jet's energy there (and their grids are cheap).
    pub spacing: [f64; NUM_FREQS],
    /// Order of the interpolating B-spline: [`Spline::Quintic`] is the exact mode,
    /// [`Spline::Cubic`] the fast one (2.25× fewer taps per jet, ~1e-3–6e-3 error).
    pub spline: Spline,
}

impl Default for TransformOptions {
    fn default() -> Self {
        TransformOptions {
            pad: None,
            spacing: [0.65, 0.6, 0.5, 0.45],
            spline: Spline::Quintic,
        }
    }
}

/// Smallest even integer ≥ n whose prime factors are 2, 3, 5 (fast FFT sizes).
fn fft_size(n: usize) -> usize {
    smooth_size(n, &[2, 3, 5])
}

/// Smallest even integer ≥ n whose prime factors are 2 and 3: a coarse grid's size.
/// rustfft has no AVX butterfly with a factor 5, so those sizes are 2–3× slower a
/// point (measured here: 60 points 1.25 ns a point, 64 0.63; 30: 1.93, 32: 0.56):
/// the larger, finer grid is the faster one.
fn level_size(n: usize) -> usize {
    smooth_size(n, &[2, 3])
}

/// Smallest even integer ≥ n with no prime factors but `primes`.
fn smooth_size(n: usize, primes: &[usize]) -> usize {
    let mut m = n.max(2);
    loop {
        if m.is_multiple_of(2) {
            let mut r = m;
            for &p in primes {
                while r.is_multiple_of(p) {
                    r /= p;
                }
            }
            if r == 1 {
                return m;
            }
        }
        m += 1;
    }
}

/// Order of the B-splines whose coefficients the coarse grids hold.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Spline {
    /// Cubic: 4×4 taps a level. With the default spacings the relative jet error is
    /// ~1e-3 on noise and ~6e-3 on smooth faces (the alias images of the baseband are
    /// attenuated by `(θ/(2π−θ))⁴` only): irrelevant for the similarity the tracker
    /// searches with, and 2.25× fewer taps than quintic.
    Cubic,
    /// Quintic: 6×6 taps a level, the exact mode (≤ 2e-4, see the module documentation).
    Quintic,
}

impl Spline {
    /// Taps per dimension.
    pub fn taps(self) -> usize {
        match self {
            Spline::Cubic => 4,
            Spline::Quintic => 6,
        }
    }

    /// Grid points stored before grid point 0 (the spline's reach to the left).
    fn margin(self) -> usize {
        self.taps() / 2 - 1
    }

    /// Fourier transform of the centred B-spline at `θ` (radians per grid step).
    fn hat(self, theta: f64) -> f64 {
        let u = theta / 2.0;
        if u.abs() < 1e-12 {
            1.0
        } else {
            (u.sin() / u).powi(self.taps() as i32)
        }
    }
}

/// Most taps of any [`Spline`].
const MAX_TAPS: usize = 6;

/// Quintic B-spline `β⁵(d)` on `|d| ≤ 1`.
#[inline(always)]
fn b5_inner(d: f32) -> f32 {
    let d2 = d * d;
    11.0 / 20.0 + d2 * (-0.5 + d2 * (0.25 - d * (1.0 / 12.0)))
}

/// Quintic B-spline `β⁵(d)` on `1 ≤ d ≤ 2`.
#[inline(always)]
fn b5_outer(d: f32) -> f32 {
    let (a, b) = (3.0 - d, 2.0 - d);
    let (a2, b2) = (a * a, b * b);
    (a2 * a2 * a - 6.0 * (b2 * b2 * b)) * (1.0 / 120.0)
}

/// Quintic B-spline weights for fractional offset `t ∈ [0, 1)` (taps −2 … 3).
#[inline(always)]
fn quintic_weights(t: f32) -> [f32; 6] {
    let s = 1.0 - t;
    let s5 = s * s * s * s * s;
    let t5 = t * t * t * t * t;
    [
        s5 * (1.0 / 120.0),
        b5_outer(1.0 + t),
        b5_inner(t),
        b5_inner(s),
        b5_outer(1.0 + s),
        t5 * (1.0 / 120.0),
    ]
}

/// Cubic B-spline weights for fractional offset `t ∈ [0, 1)` (taps −1 … 2).
#[inline(always)]
fn cubic_weights(t: f32) -> [f32; 4] {
    let s = 1.0 - t;
    let t2 = t * t;
    let t3 = t2 * t;
    [
        s * s * s * (1.0 / 6.0),
        (3.0 * t3 - 6.0 * t2 + 4.0) * (1.0 / 6.0),
        (-3.0 * t3 + 3.0 * t2 + 3.0 * t + 1.0) * (1.0 / 6.0),
        t3 * (1.0 / 6.0),
    ]
}

/// `T`-tap weights for eight offsets at once, `w[tap][lane]` (vectorises).
#[inline(always)]
fn spline_weights8<const T: usize>(t: &[f32; 8]) -> [[f32; 8]; T] {
    let mut w = [[0.0f32; 8]; T];
    for l in 0..8 {
        let q: [f32; MAX_TAPS] = if T == 6 {
            quintic_weights(t[l])
        } else {
            let c = cubic_weights(t[l]);
            [c[0], c[1], c[2], c[3], 0.0, 0.0]
        };
        for k in 0..T {
            w[k][l] = q[k];
        }
    }
    w
}

#[cfg(test)]
fn bspline_weights(t: f32) -> [f32; 6] {
    quintic_weights(t)
}

/// One grid point of one frequency level: the six orientations' B-spline coefficients,
/// `[re₀ … re₅, 0, 0, im₀ … im₅, 0, 0]`, one cache line; real and imaginary parts in
/// separate 8-lane halves, so that the carrier rotation and the similarity need no
/// shuffles.
#[derive(Clone, Copy, Debug, Default)]
#[repr(C, align(64))]
struct Cell([f32; 16]);

#[derive(Clone, Debug)]
struct FieldLevel {
    inv_hx: f32,
    inv_hy: f32,
    /// Stored grid columns/rows; column `c` is grid point `c − margin`.
    cols: usize,
    rows: usize,
    cells: Vec<Cell>,
}

/// A jet in the field's lane layout: `v[2ν]` the real parts of frequency ν's six
/// orientations (lanes 6, 7 zero), `v[2ν + 1]` the imaginary parts. What
/// [`JetField::lanes_at`] returns and [`JetField::best_similarity`] compares against
/// (there, normalised: unit length as a 48-vector, like [`NormJet`]).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
#[repr(C, align(32))]
pub struct JetLanes {
    pub v: [[f32; 8]; 2 * NUM_FREQS],
}

impl JetLanes {
    pub fn from_jet(j: &Jet) -> JetLanes {
        let mut out = JetLanes::default();
        for nu in 0..NUM_FREQS {
            for mu in 0..NUM_ORIENTS {
                let c = j.0[mu + NUM_ORIENTS * nu];
                out.v[2 * nu][mu] = c.re;
                out.v[2 * nu + 1][mu] = c.im;
            }
        }
        out
    }

    /// From a normalised jet (stays normalised).
    pub fn from_norm(n: &NormJet) -> JetLanes {
        let mut out = JetLanes::default();
        for nu in 0..NUM_FREQS {
            for mu in 0..NUM_ORIENTS {
                let j = mu + NUM_ORIENTS * nu;
                out.v[2 * nu][mu] = n.v[2 * j];
                out.v[2 * nu + 1][mu] = n.v[2 * j + 1];
            }
        }
        out
    }

    pub fn to_jet(&self) -> Jet {
        let mut out = Jet::ZERO;
        for nu in 0..NUM_FREQS {
            for mu in 0..NUM_ORIENTS {
                out.0[mu + NUM_ORIENTS * nu] =
                    Complex32::new(self.v[2 * nu][mu], self.v[2 * nu + 1][mu]);
            }
        }
        out
    }
}

/// The Gabor transform of one frame: per frequency, a coarse grid of demodulated
/// B-spline coefficients; [`jet_at`](Self::jet_at) evaluates a jet anywhere.
#[derive(Clone, Debug)]
pub struct JetField {
    width: usize,
    height: usize,
    spline: Spline,
    levels: Vec<FieldLevel>,
    /// Carrier of each coefficient in turns per pixel (x, y), in the lane layout
    /// (`8ν + μ`, lanes 6, 7 zero): `J_j = e^{2πi(fx x + fy y)}·B_j`.
    carrier_x: [f64; 8 * NUM_FREQS],
    carrier_y: [f64; 8 * NUM_FREQS],
    /// The carriers on the search's half-pixel lattice (see [`LatticeCarriers`]),
    /// shared with the transform and its other fields.
    lattice: Arc<LatticeCarriers>,
    /// `[1/h_x(ν)…, 1/h_y(ν)…]` and the largest first tap `[cols − T…, rows − T…]`, for
    /// locating a point on all levels in one 8-lane step.
    inv_h: [f32; 8],
    first_max: [i32; 8],
    avx2: bool,
    /// AVX-512F as well: the jet's taps in 512-bit registers (`lanes_avx512`).
    avx512: bool,
}

/// The carriers of a field at the half-pixel lattice the search moves on
/// (`x = i/2`, `y = j/2` inside the frame), separable as `e^{2πi fx x}·e^{2πi fy y}`:
/// per lattice column (and row) and level, 8 cos lanes then 8 sin lanes. Exact
/// (f64 sin/cos rounded once), where the polynomial path is within 6e-8.
#[derive(Debug)]
struct LatticeCarriers {
    /// `16·NUM_FREQS` values a column, `2·width − 1` columns.
    x: Vec<f32>,
    /// The same a row, `2·height − 1` rows.
    y: Vec<f32>,
}

impl LatticeCarriers {
    const STRIDE: usize = 16 * NUM_FREQS;

    fn new(
        carrier_x: &[f64; 8 * NUM_FREQS],
        carrier_y: &[f64; 8 * NUM_FREQS],
        width: usize,
        height: usize,
    ) -> LatticeCarriers {
        let axis = |f: &[f64; 8 * NUM_FREQS], n: usize| {
            let mut t = vec![0.0f32; Self::STRIDE * (2 * n.max(1) - 1)];
            for (i, row) in t.chunks_exact_mut(Self::STRIDE).enumerate() {
                for nu in 0..NUM_FREQS {
                    for l in 0..8 {
                        // The phase in turns, reduced before the angle (as the
                        // polynomial path does) so that it stays exact.
                        let turns = f[8 * nu + l] * i as f64 / 2.0;
                        let a = 2.0 * PI * (turns - turns.round());
                        row[16 * nu + l] = a.cos() as f32;
                        row[16 * nu + 8 + l] = a.sin() as f32;
                    }
                }
            }
            t
        };
        LatticeCarriers {
            x: axis(carrier_x, width),
            y: axis(carrier_y, height),
        }
    }

    /// The column and row of a clamped point on the lattice, else `None`.
    #[inline(always)]
    fn rows(&self, x: f32, y: f32) -> Option<(&[f32], &[f32])> {
        let (i, j) = (x * 2.0, y * 2.0);
        if i != i.trunc() || j != j.trunc() {
            return None;
        }
        let (i, j) = (i as usize * Self::STRIDE, j as usize * Self::STRIDE);
        Some((
            self.x.get(i..i + Self::STRIDE)?,
            self.y.get(j..j + Self::STRIDE)?,
        ))
    }
}

impl JetField {
    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn spline(&self) -> Spline {
        self.spline
    }

    /// The jet (eq. 4) at a sub-pixel point; the point is clamped to the frame.
    #[inline]
    pub fn jet_at(&self, x: f32, y: f32) -> Jet {
        self.lanes_at(x, y).to_jet()
    }

    /// [`jet_at`](Self::jet_at) in the lane layout.
    #[inline]
    pub fn lanes_at(&self, x: f32, y: f32) -> JetLanes {
        #[cfg(target_arch = "x86_64")]
        {
            if self.avx2 {
                // SAFETY: avx2 and fma were detected at run time when the field was built.
                return unsafe { store_lanes(&self.lanes_regs_avx2(x, y)) };
            }
        }
        match self.spline {
            Spline::Cubic => self.lanes_scalar::<4>(x, y),
            Spline::Quintic => self.lanes_scalar::<6>(x, y),
        }
    }

    /// Eq. 5 of the jet at `(x, y)` with the best of `targets` (normalised, see
    /// [`JetLanes`]): `max_k targets_k · J / |J|`, fused (no intermediate jet or
    /// normalised copy), the search's inner loop. 0 for a zero jet, −∞ for no targets.
    #[inline]
    pub fn best_similarity(&self, x: f32, y: f32, targets: &[JetLanes]) -> f32 {
        #[cfg(target_arch = "x86_64")]
        {
            if self.avx2 {
                // SAFETY: as in `lanes_at`.
                return unsafe {
                    match self.spline {
                        Spline::Cubic => self.best_similarity_avx2::<4>(x, y, targets),
                        Spline::Quintic => self.best_similarity_avx2::<6>(x, y, targets),
                    }
                };
            }
        }
        best_similarity_scalar(&self.lanes_at(x, y), targets)
    }

    /// [`lanes_at`](Self::lanes_at) and [`best_similarity`](Self::best_similarity)
    /// at one point, from one evaluation of the jet (both bit for bit as alone).
    #[inline]
    pub fn lanes_and_best_similarity(
        &self,
        x: f32,
        y: f32,
        targets: &[JetLanes],
    ) -> (JetLanes, f32) {
        #[cfg(target_arch = "x86_64")]
        {
            if self.avx2 {
                // SAFETY: as in `lanes_at`.
                return unsafe {
                    let j = self.lanes_regs_avx2(x, y);
                    (store_lanes(&j), best_similarity_of_avx2(&j, targets))
                };
            }
        }
        let j = self.lanes_at(x, y);
        let s = best_similarity_scalar(&j, targets);
        (j, s)
    }

    /// Sub-pixel refinement: Wiskott's displacement estimate
    /// ([`estimate_displacement`](crate::jet::estimate_displacement)) repeated at the moved
    /// point up to `iterations` times (the single step underestimates by the ratio of
    /// the response's local frequency to `k_j`, ~10%; each repetition shrinks the
    /// residual by that factor). Returns the refined `(x, y)` and `S_φ` there.
    pub fn refine_position(
        &self,
        reference: &Jet,
        x: f32,
        y: f32,
        params: &GaborParams,
        iterations: usize,
    ) -> (f32, f32, f32) {
        let (mut px, mut py) = (x, y);
        let mut sim =
            crate::jet::phase_similarity(reference, &self.jet_at(px, py), (0.0, 0.0), params);
        for _ in 0..iterations {
            let d = crate::jet::estimate_displacement(reference, &self.jet_at(px, py), params);
            px += d.dx;
            py += d.dy;
            sim = d.similarity;
            if d.dx.abs() < 1e-3 && d.dy.abs() < 1e-3 {
                break;
            }
        }
        (px, py, sim)
    }

    /// Jets at many points (same as calling [`jet_at`](Self::jet_at) for each).
    pub fn jets_at(&self, points: &[(f32, f32)], out: &mut [Jet]) {
        assert_eq!(points.len(), out.len());
        for (p, o) in points.iter().zip(out.iter_mut()) {
            *o = self.jet_at(p.0, p.1);
        }
    }

    /// `(x, y)` clamped to the frame (NaN to 0).
    #[inline(always)]
    fn clamped(&self, x: f32, y: f32) -> (f32, f32) {
        let clamp = |v: f32, n: usize| {
            if v.is_nan() {
                0.0
            } else {
                v.clamp(0.0, (n - 1) as f32)
            }
        };
        (clamp(x, self.width), clamp(y, self.height))
    }

    /// The point clamped to the frame, each level's first tap `(i0, j0)` and the spline
    /// weights of all levels and both axes (`w[tap][ν]` for x, `w[tap][4 + ν]` for y).
    #[inline(always)]
    fn locate<const T: usize>(&self, x: f32, y: f32) -> Located<T> {
        let (x, y) = self.clamped(x, y);
        let mut tv = [0.0f32; 8];
        let mut idx = [(0usize, 0usize); NUM_FREQS];
        for (nu, lv) in self.levels.iter().enumerate() {
            let u = x * lv.inv_hx;
            let v = y * lv.inv_hy;
            // u, v ≥ 0, so truncation is floor; the margin keeps i0 + T − 1 in range.
            let i0 = (u as usize).min(lv.cols - T);
            let j0 = (v as usize).min(lv.rows - T);
            tv[nu] = u - i0 as f32;
            tv[NUM_FREQS + nu] = v - j0 as f32;
            idx[nu] = (i0, j0);
        }
        (x, y, idx, spline_weights8::<T>(&tv))
    }

    /// Portable form of [`lanes_avx2`](Self::lanes_avx2).
    fn lanes_scalar<const T: usize>(&self, x: f32, y: f32) -> JetLanes {
        let (x, y, idx, w8) = self.locate::<T>(x, y);
        let mut out = JetLanes::default();
        for (nu, lv) in self.levels.iter().enumerate() {
            let (i0, j0) = idx[nu];
            let mut acc = [0.0f32; 16];
            for r in 0..T {
                let start = (j0 + r) * lv.cols + i0;
                let mut racc = [0.0f32; 16];
                for c in 0..T {
                    let cell = &lv.cells[start + c];
                    for l in 0..16 {
                        racc[l] += w8[c][nu] * cell.0[l];
                    }
                }
                for l in 0..16 {
                    acc[l] += w8[r][NUM_FREQS + nu] * racc[l];
                }
            }
            let on_lattice = self.lattice.rows(x, y);
            for l in 0..8 {
                let (cs, sn) = match on_lattice {
                    Some((cx, cy)) => {
                        let (xr, xi) = (cx[16 * nu + l], cx[16 * nu + 8 + l]);
                        let (yr, yi) = (cy[16 * nu + l], cy[16 * nu + 8 + l]);
                        (xr * yr - xi * yi, xr * yi + xi * yr)
                    }
                    None => carrier_cos_sin(
                        self.carrier_x[8 * nu + l],
                        self.carrier_y[8 * nu + l],
                        x,
                        y,
                    ),
                };
                let (re, im) = (acc[l], acc[8 + l]);
                out.v[2 * nu][l] = cs * re - sn * im;
                out.v[2 * nu + 1][l] = cs * im + sn * re;
            }
        }
        out
    }

    /// [`lanes_avx2`](Self::lanes_avx2) with the field's spline.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn lanes_regs_avx2(&self, x: f32, y: f32) -> [std::arch::x86_64::__m256; 2 * NUM_FREQS] {
        match (self.spline, self.avx512) {
            (Spline::Cubic, false) => self.lanes_avx2::<4>(x, y),
            (Spline::Quintic, false) => self.lanes_avx2::<6>(x, y),
            // SAFETY: avx512f was detected at run time when the field was built.
            (Spline::Cubic, true) => self.lanes_avx512::<4>(x, y),
            (Spline::Quintic, true) => self.lanes_avx512::<6>(x, y),
        }
    }

    /// The point clamped to the frame, each level's first tap (`[i0…, j0…]`) and the
    /// fractions past it (the spline weights' arguments): what both forms of the
    /// jet's taps need.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn locate_avx2(&self, x: f32, y: f32) -> LocatedLanes {
        use std::arch::x86_64::*;
        // Clamp, then all levels' grid positions at once (the scalar per-level form, with
        // Rust's saturating float → usize casts, was a third of the instructions).
        let (x, y) = self.clamped(x, y);
        let uv = _mm256_mul_ps(
            _mm256_setr_ps(x, x, x, x, y, y, y, y),
            _mm256_loadu_ps(self.inv_h.as_ptr()),
        );
        // uv ≥ 0, so truncation is floor; the margin keeps the first tap + T − 1 in range.
        let first = _mm256_min_epi32(
            _mm256_cvttps_epi32(uv),
            _mm256_loadu_si256(self.first_max.as_ptr() as *const __m256i),
        );
        let t = _mm256_sub_ps(uv, _mm256_cvtepi32_ps(first));
        let mut idx = [0i32; 8];
        _mm256_storeu_si256(idx.as_mut_ptr() as *mut __m256i, first);
        (x, y, idx, t)
    }

    /// The jet at `(x, y)`, rotated by its carriers: per level, `T×T` taps of two 8-lane
    /// vectors, then the carrier ([`carriers_avx2`](Self::carriers_avx2)).
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn lanes_avx2<const T: usize>(
        &self,
        x: f32,
        y: f32,
    ) -> [std::arch::x86_64::__m256; 2 * NUM_FREQS] {
        use std::arch::x86_64::*;
        debug_assert_eq!(T, self.spline.taps());
        let (x, y, idx, t) = self.locate_avx2(x, y);
        let w8 = spline_weights8_avx2::<T>(t);
        // Bound here, not moved through a tuple: a move of the arrays copied them in
        // 512-bit pieces that the carriers' 256-bit stores could not forward to.
        let (cs, sn) = self.carriers_avx2(x, y);
        let mut out = [_mm256_setzero_ps(); 2 * NUM_FREQS];
        for (nu, lv) in self.levels.iter().enumerate() {
            let (i0, j0) = (idx[nu] as usize, idx[NUM_FREQS + nu] as usize);
            // Holds by `first_max` (x, y clamped into the frame); checked, it is cheap.
            assert!(i0 + T <= lv.cols && j0 + T <= lv.rows);
            let mut a0 = _mm256_setzero_ps();
            let mut a1 = _mm256_setzero_ps();
            for r in 0..T {
                // SAFETY: the assert above keeps all T cells of the row inside `cells`;
                // Cell is 64-byte aligned, so both halves are 32-byte aligned.
                let p = lv.cells.as_ptr().add((j0 + r) * lv.cols + i0) as *const f32;
                let w = _mm256_set1_ps(w8[0][nu]);
                let mut r0 = _mm256_mul_ps(w, _mm256_load_ps(p));
                let mut r1 = _mm256_mul_ps(w, _mm256_load_ps(p.add(8)));
                for c in 1..T {
                    let w = _mm256_set1_ps(w8[c][nu]);
                    r0 = _mm256_fmadd_ps(w, _mm256_load_ps(p.add(16 * c)), r0);
                    r1 = _mm256_fmadd_ps(w, _mm256_load_ps(p.add(16 * c + 8)), r1);
                }
                let w = _mm256_set1_ps(w8[r][NUM_FREQS + nu]);
                a0 = _mm256_fmadd_ps(w, r0, a0);
                a1 = _mm256_fmadd_ps(w, r1, a1);
            }
            (out[2 * nu], out[2 * nu + 1]) = rotate_avx2(cs[nu], sn[nu], a0, a1);
        }
        out
    }

    /// [`lanes_avx2`](Self::lanes_avx2) with a cell's 16 lanes (real and imaginary
    /// halves) in one 512-bit register: half the instructions, and each lane the same
    /// operations in the same order, so the same jets bit for bit.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx512f,avx2,fma")]
    unsafe fn lanes_avx512<const T: usize>(
        &self,
        x: f32,
        y: f32,
    ) -> [std::arch::x86_64::__m256; 2 * NUM_FREQS] {
        use std::arch::x86_64::*;
        debug_assert_eq!(T, self.spline.taps());
        let (x, y, idx, t) = self.locate_avx2(x, y);
        let w8 = spline_weights8_avx2::<T>(t);
        // Bound here, not moved through a tuple: a move of the arrays copied them in
        // 512-bit pieces that the carriers' 256-bit stores could not forward to.
        let (cs, sn) = self.carriers_avx2(x, y);
        let mut out = [_mm256_setzero_ps(); 2 * NUM_FREQS];
        for (nu, lv) in self.levels.iter().enumerate() {
            let (i0, j0) = (idx[nu] as usize, idx[NUM_FREQS + nu] as usize);
            assert!(i0 + T <= lv.cols && j0 + T <= lv.rows);
            let mut a = _mm512_setzero_ps();
            for r in 0..T {
                // SAFETY: as in `lanes_avx2`; a Cell is 64-byte aligned.
                let p = lv.cells.as_ptr().add((j0 + r) * lv.cols + i0) as *const f32;
                let mut rr = _mm512_mul_ps(_mm512_set1_ps(w8[0][nu]), _mm512_load_ps(p));
                for c in 1..T {
                    let w = _mm512_set1_ps(w8[c][nu]);
                    rr = _mm512_fmadd_ps(w, _mm512_load_ps(p.add(16 * c)), rr);
                }
                a = _mm512_fmadd_ps(_mm512_set1_ps(w8[r][NUM_FREQS + nu]), rr, a);
            }
            let a0 = _mm512_castps512_ps256(a);
            let a1 = _mm256_castpd_ps(_mm512_extractf64x4_pd::<1>(_mm512_castps_pd(a)));
            (out[2 * nu], out[2 * nu + 1]) = rotate_avx2(cs[nu], sn[nu], a0, a1);
        }
        out
    }

    /// Every level's carrier `e^{2πi(fx x + fy y)}` at the clamped `(x, y)`, as
    /// (cos, sin) lanes: from the lattice tables where the point is on the half-pixel
    /// lattice (the search's positions: a third of an evaluation's time saved),
    /// else from the phase (f64: `k·x` reaches ~10³ rad across a frame, where f32
    /// would lose 1e-4 rad; reduced to [−½, ½] turn before going back to f32) and
    /// its cos/sin by polynomials.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline]
    unsafe fn carriers_avx2(
        &self,
        x: f32,
        y: f32,
    ) -> (
        [std::arch::x86_64::__m256; NUM_FREQS],
        [std::arch::x86_64::__m256; NUM_FREQS],
    ) {
        use std::arch::x86_64::*;
        let mut cs = [_mm256_setzero_ps(); NUM_FREQS];
        let mut sn = [_mm256_setzero_ps(); NUM_FREQS];
        if let Some((tx, ty)) = self.lattice.rows(x, y) {
            for nu in 0..NUM_FREQS {
                let (px, py) = (tx.as_ptr().add(16 * nu), ty.as_ptr().add(16 * nu));
                let (xr, xi) = (_mm256_loadu_ps(px), _mm256_loadu_ps(px.add(8)));
                let (yr, yi) = (_mm256_loadu_ps(py), _mm256_loadu_ps(py.add(8)));
                cs[nu] = _mm256_fmsub_ps(xr, yr, _mm256_mul_ps(xi, yi));
                sn[nu] = _mm256_fmadd_ps(xr, yi, _mm256_mul_ps(xi, yr));
            }
        } else {
            self.carriers_off_lattice_avx2(x, y, &mut cs, &mut sn);
        }
        (cs, sn)
    }

    /// [`carriers_avx2`](Self::carriers_avx2) off the lattice, into `cs` and `sn`:
    /// out of line, so that the lattice's few instructions inline into the jet.
    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    #[inline(never)]
    unsafe fn carriers_off_lattice_avx2(
        &self,
        x: f32,
        y: f32,
        cs: &mut [std::arch::x86_64::__m256; NUM_FREQS],
        sn: &mut [std::arch::x86_64::__m256; NUM_FREQS],
    ) {
        use std::arch::x86_64::*;
        let xd = _mm256_set1_pd(x as f64);
        let yd = _mm256_set1_pd(y as f64);
        let half_turn = _mm256_set1_pd(0.5);
        let pi = _mm256_set1_pd(PI);
        for nu in 0..NUM_FREQS {
            // Carrier phase of the eight lanes, as half angles in radians.
            let cx = self.carrier_x.as_ptr().add(8 * nu);
            let cy = self.carrier_y.as_ptr().add(8 * nu);
            let t0 = _mm256_fmadd_pd(
                _mm256_loadu_pd(cx),
                xd,
                _mm256_mul_pd(_mm256_loadu_pd(cy), yd),
            );
            let t1 = _mm256_fmadd_pd(
                _mm256_loadu_pd(cx.add(4)),
                xd,
                _mm256_mul_pd(_mm256_loadu_pd(cy.add(4)), yd),
            );
            let h0 = _mm256_mul_pd(
                _mm256_sub_pd(t0, _mm256_floor_pd(_mm256_add_pd(t0, half_turn))),
                pi,
            );
            let h1 = _mm256_mul_pd(
                _mm256_sub_pd(t1, _mm256_floor_pd(_mm256_add_pd(t1, half_turn))),
                pi,
            );
            let a = _mm256_set_m128(_mm256_cvtpd_ps(h1), _mm256_cvtpd_ps(h0));
            (cs[nu], sn[nu]) = cos_sin_double_avx2(a);
        }
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn best_similarity_avx2<const T: usize>(
        &self,
        x: f32,
        y: f32,
        targets: &[JetLanes],
    ) -> f32 {
        let j = if self.avx512 {
            // SAFETY: avx512f was detected at run time when the field was built.
            self.lanes_avx512::<T>(x, y)
        } else {
            self.lanes_avx2::<T>(x, y)
        };
        best_similarity_of_avx2(&j, targets)
    }
}

/// A jet in registers ([`JetField::lanes_avx2`]) as [`JetLanes`].
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn store_lanes(j: &[std::arch::x86_64::__m256; 2 * NUM_FREQS]) -> JetLanes {
    let mut out = JetLanes::default();
    for (o, r) in out.v.iter_mut().zip(j.iter()) {
        std::arch::x86_64::_mm256_storeu_ps(o.as_mut_ptr(), *r);
    }
    out
}

/// A level's taps `re + i·im` turned by its carrier `cs + i·sn`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn rotate_avx2(
    cs: std::arch::x86_64::__m256,
    sn: std::arch::x86_64::__m256,
    re: std::arch::x86_64::__m256,
    im: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    (
        _mm256_fmsub_ps(cs, re, _mm256_mul_ps(sn, im)),
        _mm256_fmadd_ps(cs, im, _mm256_mul_ps(sn, re)),
    )
}

/// [`best_similarity_scalar`] of a jet in registers.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn best_similarity_of_avx2(
    j: &[std::arch::x86_64::__m256; 2 * NUM_FREQS],
    targets: &[JetLanes],
) -> f32 {
    use std::arch::x86_64::*;
    let mut n0 = _mm256_mul_ps(j[0], j[0]);
    let mut n1 = _mm256_mul_ps(j[1], j[1]);
    for k in (2..2 * NUM_FREQS).step_by(2) {
        n0 = _mm256_fmadd_ps(j[k], j[k], n0);
        n1 = _mm256_fmadd_ps(j[k + 1], j[k + 1], n1);
    }
    let n2 = hsum_avx2(_mm256_add_ps(n0, n1));
    let inv = if n2 > 0.0 { 1.0 / n2.sqrt() } else { 0.0 };
    let mut best = f32::NEG_INFINITY;
    for t in targets {
        let tp = t.v.as_ptr() as *const f32;
        // SAFETY: JetLanes is 32-byte aligned, 8 rows of 8 f32.
        let mut d0 = _mm256_mul_ps(_mm256_load_ps(tp), j[0]);
        let mut d1 = _mm256_mul_ps(_mm256_load_ps(tp.add(8)), j[1]);
        for k in (2..2 * NUM_FREQS).step_by(2) {
            d0 = _mm256_fmadd_ps(_mm256_load_ps(tp.add(8 * k)), j[k], d0);
            d1 = _mm256_fmadd_ps(_mm256_load_ps(tp.add(8 * k + 8)), j[k + 1], d1);
        }
        best = best.max(hsum_avx2(_mm256_add_ps(d0, d1)) * inv);
    }
    best
}

/// Eq. 5 of the jet `j` with the best of `targets` (see [`JetField::best_similarity`]).
fn best_similarity_scalar(j: &JetLanes, targets: &[JetLanes]) -> f32 {
    let n2: f32 = j.v.iter().flatten().map(|v| v * v).sum();
    let inv = if n2 > 0.0 { 1.0 / n2.sqrt() } else { 0.0 };
    let mut best = f32::NEG_INFINITY;
    for t in targets {
        let d: f32 =
            t.v.iter()
                .flatten()
                .zip(j.v.iter().flatten())
                .map(|(a, b)| a * b)
                .sum();
        best = best.max(d * inv);
    }
    best
}

/// [`spline_weights8`] on a vector: `w[tap][lane]`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn spline_weights8_avx2<const T: usize>(t: std::arch::x86_64::__m256) -> [[f32; 8]; T] {
    use std::arch::x86_64::*;
    let c = |v: f32| _mm256_set1_ps(v);
    let mut w = [[0.0f32; 8]; T];
    let s = _mm256_sub_ps(c(1.0), t);
    let mut v = [_mm256_setzero_ps(); MAX_TAPS];
    if T == 4 {
        let t2 = _mm256_mul_ps(t, t);
        let t3 = _mm256_mul_ps(t2, t);
        let s3 = _mm256_mul_ps(_mm256_mul_ps(s, s), s);
        v[0] = _mm256_mul_ps(s3, c(1.0 / 6.0));
        // (3t³ − 6t² + 4)/6 = t³/2 − t² + 2/3
        v[1] = _mm256_fmadd_ps(t3, c(0.5), _mm256_sub_ps(c(2.0 / 3.0), t2));
        v[3] = _mm256_mul_ps(t3, c(1.0 / 6.0));
        // (−3t³ + 3t² + 3t + 1)/6 = 1 − the others
        v[2] = _mm256_sub_ps(_mm256_sub_ps(c(1.0), v[0]), _mm256_add_ps(v[1], v[3]));
    } else {
        let inner = |d: __m256| {
            let d2 = _mm256_mul_ps(d, d);
            let p = _mm256_fnmadd_ps(d, c(1.0 / 12.0), c(0.25));
            _mm256_fmadd_ps(d2, _mm256_fmadd_ps(d2, p, c(-0.5)), c(11.0 / 20.0))
        };
        // β⁵ on [1, 2] at 1 + u: ((2 − u)⁵ − 6(1 − u)⁵)/120
        let outer = |u: __m256| {
            let a = _mm256_sub_ps(c(2.0), u);
            let b = _mm256_sub_ps(c(1.0), u);
            let (a2, b2) = (_mm256_mul_ps(a, a), _mm256_mul_ps(b, b));
            let a5 = _mm256_mul_ps(_mm256_mul_ps(a2, a2), a);
            let b5 = _mm256_mul_ps(_mm256_mul_ps(b2, b2), b);
            _mm256_mul_ps(_mm256_fnmadd_ps(b5, c(6.0), a5), c(1.0 / 120.0))
        };
        let s2 = _mm256_mul_ps(s, s);
        let t2 = _mm256_mul_ps(t, t);
        v[0] = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(s2, s2), s), c(1.0 / 120.0));
        v[1] = outer(t);
        v[2] = inner(t);
        v[3] = inner(s);
        v[4] = outer(s);
        v[5] = _mm256_mul_ps(_mm256_mul_ps(_mm256_mul_ps(t2, t2), t), c(1.0 / 120.0));
    }
    for k in 0..T {
        _mm256_storeu_ps(w[k].as_mut_ptr(), v[k]);
    }
    w
}

/// Sum of the eight lanes.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn hsum_avx2(v: std::arch::x86_64::__m256) -> f32 {
    use std::arch::x86_64::*;
    let s = _mm_add_ps(_mm256_castps256_ps128(v), _mm256_extractf128_ps::<1>(v));
    let s = _mm_add_ps(s, _mm_movehl_ps(s, s));
    let s = _mm_add_ss(s, _mm_shuffle_ps::<1>(s, s));
    _mm_cvtss_f32(s)
}

/// cos and sin of the half angles `a` (|a| ≤ π/2, Taylor to a¹¹/a¹², error < 6e-8),
/// doubled by the double-angle formulas: `(cos 2a, sin 2a)`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
#[inline]
unsafe fn cos_sin_double_avx2(
    a: std::arch::x86_64::__m256,
) -> (std::arch::x86_64::__m256, std::arch::x86_64::__m256) {
    use std::arch::x86_64::*;
    let z = _mm256_mul_ps(a, a);
    let c = |v: f32| _mm256_set1_ps(v);
    let mut s = c(-1.0 / 39916800.0);
    s = _mm256_fmadd_ps(s, z, c(1.0 / 362880.0));
    s = _mm256_fmadd_ps(s, z, c(-1.0 / 5040.0));
    s = _mm256_fmadd_ps(s, z, c(1.0 / 120.0));
    s = _mm256_fmadd_ps(s, z, c(-1.0 / 6.0));
    s = _mm256_fmadd_ps(s, z, c(1.0));
    s = _mm256_mul_ps(s, a);
    let mut k = c(1.0 / 479001600.0);
    k = _mm256_fmadd_ps(k, z, c(-1.0 / 3628800.0));
    k = _mm256_fmadd_ps(k, z, c(1.0 / 40320.0));
    k = _mm256_fmadd_ps(k, z, c(-1.0 / 720.0));
    k = _mm256_fmadd_ps(k, z, c(1.0 / 24.0));
    k = _mm256_fmadd_ps(k, z, c(-0.5));
    k = _mm256_fmadd_ps(k, z, c(1.0));
    let cs = _mm256_fmsub_ps(k, k, _mm256_mul_ps(s, s));
    let sn = _mm256_mul_ps(_mm256_add_ps(s, s), k);
    (cs, sn)
}

/// `(cos, sin)` of the carrier phase `2π(fx x + fy y)`: [`cos_sin_double_avx2`] for one lane.
fn carrier_cos_sin(fx: f64, fy: f64, x: f32, y: f32) -> (f32, f32) {
    let t = fx * x as f64 + fy * y as f64;
    let a = ((t - (t + 0.5).floor()) * PI) as f32;
    let z = a * a;
    let s = a
        * (1.0
            + z * (-1.0 / 6.0
                + z * (1.0 / 120.0
                    + z * (-1.0 / 5040.0 + z * (1.0 / 362880.0 + z * (-1.0 / 39916800.0))))));
    let c = 1.0
        + z * (-0.5
            + z * (1.0 / 24.0
                + z * (-1.0 / 720.0
                    + z * (1.0 / 40320.0 + z * (-1.0 / 3628800.0 + z * (1.0 / 479001600.0))))));
    (c * c - s * s, 2.0 * s * c)
}

#[derive(Clone)]
struct LevelPlan {
    bx: usize,
    by: usize,
    hx: f64,
    hy: f64,
    cols: usize,
    rows: usize,
    ifft_x: Arc<dyn Fft<f32>>,
    ifft_y: Arc<dyn Fft<f32>>,
}

#[derive(Clone)]
struct FilterPlan {
    /// The crop is taken around `−k_j` (`k_jx < 0`), whose response is the conjugate of
    /// `k_j`'s for a real frame, so every crop stays in `mx ≥ −ext` of the half spectrum.
    flip: bool,
    cx0: i64,
    cy0: i64,
    /// `2π ψ̂ / (β̂ β̂ · N_x N_y)` on the crop is `ax[a]·ay[b]` (FFT order; `ay` holds
    /// each value twice, for the real and imaginary lanes).
    ax: Vec<f32>,
    ay: Vec<f32>,
}

/// Precomputed plans, kernel spectra and buffers for one frame size; build once, call
/// [`transform_into`](Self::transform_into) per frame (allocation-free).
pub struct JetTransform {
    params: GaborParams,
    spline: Spline,
    width: usize,
    height: usize,
    nx: usize,
    ny: usize,
    /// Negative-frequency columns kept in front of the half spectrum.
    ext: usize,
    /// Non-negative x-frequency columns of the half spectrum that some kernel's
    /// crop reads (`0..used_cols`): the column FFTs of the others are not made.
    used_cols: usize,
    col_map: Vec<u32>,
    row_map: Vec<u32>,
    fft_x: Arc<dyn Fft<f32>>,
    fft_y: Arc<dyn Fft<f32>>,
    levels: Vec<LevelPlan>,
    filters: Vec<FilterPlan>,
    rows_buf: Vec<Complex32>,
    /// Spectrum, column-major: column `mx + ext` holds `Î(mx, 0..ny)`.
    spec: Vec<Complex32>,
    /// Each level's six orientations' grids between the inverse passes.
    level_grids: Vec<Vec<Complex32>>,
    /// One crop and inverse-FFT scratch per thread that runs level jobs at once
    /// (see [`LevelPool`]).
    level_work: Vec<std::sync::Mutex<LevelWork>>,
    /// The threads the FFTs and level jobs are split over (see [`set_workers`](Self::set_workers)).
    workers: Workers,
    /// The forward FFTs' scratch, one per share of their blocks.
    scratch: Vec<Vec<Complex32>>,
    /// The fields' carrier frequencies and their lattice tables (see [`JetField`]).
    carrier_x: [f64; 8 * NUM_FREQS],
    carrier_y: [f64; 8 * NUM_FREQS],
    lattice: Arc<LatticeCarriers>,
    /// AVX2 and FMA present (run-time detection).
    avx2: bool,
}

/// For `len` samples padded to `n`, the sample each padded position mirrors.
fn mirror_map(n: usize, len: usize) -> Vec<u32> {
    (0..n)
        .map(|p| {
            // The pad serves both edges: its first half continues the far edge, its
            // second half (which wraps to negative coordinates) the near one.
            let signed = if p < len || p - len < n - p {
                p as i64
            } else {
                p as i64 - n as i64
            };
            reflect(signed, len) as u32
        })
        .collect()
}

/// Each kernel's crop of the `nx × ny` spectrum and its separable weights, and the
/// spectrum's extension past ω = 0 that the crops need.
fn filter_plans(
    levels: &[LevelPlan],
    nx: usize,
    ny: usize,
    params: &GaborParams,
    opt: &TransformOptions,
    k_top: f64,
) -> (Vec<FilterPlan>, usize) {
    let mut filters = Vec::with_capacity(JET_LEN);
    let mut ext = 0usize;
    for j in 0..JET_LEN {
        let nu = j / NUM_ORIENTS;
        let lv = &levels[nu];
        let (mut kx, mut ky) = params.wave_vector(j);
        let flip = kx < -1e-9;
        if flip {
            kx = -kx;
            ky = -ky;
        }
        let cx0 = (kx * nx as f64 / (2.0 * PI)).round() as i64;
        let cy0 = (ky * ny as f64 / (2.0 * PI)).round() as i64;
        let (hbx, hby) = ((lv.bx / 2) as i64, (lv.by / 2) as i64);
        assert!(
            cx0 + hbx <= (nx / 2) as i64 && (cy0.abs() + hby) <= (ny / 2) as i64,
            "crop beyond Nyquist: spacing too small for k_max = {k_top}"
        );
        ext = ext.max((hbx - cx0).max(0) as usize);
        // ψ̂ = 2π[e^{−c|ω−k|²} − e^{−c(|ω|²+k²)}]. The second (DC-correction) term is
        // below e^{−σ²/2} ≈ 2.7e-9 of the peak everywhere, under f32 resolution, so it
        // is left out here (in f32 its products would only be denormals, which are slow);
        // DC itself is removed exactly by subtracting the mean before the FFT. The rest
        // and the B-spline prefilter 1/(β̂β̂) are separable: w = ax[a]·ay[b].
        let c = params.sigma * params.sigma / (2.0 * (kx * kx + ky * ky));
        let norm = 2.0 * PI / (nx as f64 * ny as f64);
        // One axis's factor over a band of `len` bins starting at bin `c0` of `n`
        // (wrapped at `half`), times `scale`.
        let axis = |len: usize, half: i64, c0: i64, n: usize, k: f64, scale: f64| {
            (0..len as i64).map(move |a| {
                let m = if a < half { a } else { a - len as i64 };
                let w = 2.0 * PI * (c0 + m) as f64 / n as f64;
                let hat = opt.spline.hat(2.0 * PI * m as f64 / len as f64);
                (scale * (-c * (w - k) * (w - k)).exp() / hat) as f32
            })
        };
        let ax: Vec<f32> = axis(lv.bx, hbx, cx0, nx, kx, norm).collect();
        // Duplicated (re, im lanes) so that the crop loop is plain f32 arithmetic.
        let ay: Vec<f32> = axis(lv.by, hby, cy0, ny, ky, 1.0)
            .flat_map(|v| [v, v])
            .collect();
        filters.push(FilterPlan {
            flip,
            cx0,
            cy0,
            ax,
            ay,
        });
    }
    (filters, ext)
}

impl JetTransform {
    /// Plans for `width × height` frames with default [`TransformOptions`].
    pub fn new(width: usize, height: usize, params: &GaborParams) -> JetTransform {
        Self::with_options(width, height, params, &TransformOptions::default())
    }

    pub fn with_options(
        width: usize,
        height: usize,
        params: &GaborParams,
        opt: &TransformOptions,
    ) -> JetTransform {
        assert!(width >= 2 && height >= 2, "JetTransform: frame too small");
        assert!(
            opt.spacing.iter().all(|&s| s > 0.3 && s <= 0.9),
            "TransformOptions::spacing out of range (0.3, 0.9]"
        );
        let k_min = (0..NUM_FREQS)
            .map(|nu| params.k(nu))
            .fold(f64::INFINITY, f64::min);
        let k_top = (0..NUM_FREQS).map(|nu| params.k(nu)).fold(0.0, f64::max);
        let pad = opt
            .pad
            .unwrap_or((3.5 * params.sigma / k_min).ceil() as usize);
        let nx = fft_size(width + 2 * pad);
        let ny = fft_size(height + 2 * pad);

        let col_map = mirror_map(nx, width);
        let row_map = mirror_map(ny, height);

        let mut planner = FftPlanner::<f32>::new();
        let fft_x = planner.plan_fft(nx, FftDirection::Forward);
        let fft_y = planner.plan_fft(ny, FftDirection::Forward);

        let mut levels = Vec::with_capacity(NUM_FREQS);
        for nu in 0..NUM_FREQS {
            let s = params.k(nu) / params.sigma;
            let h_max = opt.spacing[nu] / s;
            let bx = level_size((nx as f64 / h_max).ceil() as usize).min(nx);
            let by = level_size((ny as f64 / h_max).ceil() as usize).min(ny);
            let (hx, hy) = (nx as f64 / bx as f64, ny as f64 / by as f64);
            let cols = ((width - 1) as f64 / hx).floor() as usize + opt.spline.taps();
            let rows = ((height - 1) as f64 / hy).floor() as usize + opt.spline.taps();
            levels.push(LevelPlan {
                bx,
                by,
                hx,
                hy,
                cols,
                rows,
                ifft_x: planner.plan_fft(bx, FftDirection::Inverse),
                ifft_y: planner.plan_fft(by, FftDirection::Inverse),
            });
        }

        let (filters, ext) = filter_plans(&levels, nx, ny, params, opt, k_top);
        // The crops reach up to column cx0 + bx/2 − 1; the negative ones mirror 1..=ext.
        let used_cols = filters
            .iter()
            .zip(0..)
            .map(|(f, j)| (f.cx0 + (levels[j / NUM_ORIENTS].bx / 2) as i64) as usize)
            .max()
            .unwrap_or(0)
            .max(ext + 1)
            .min(nx / 2 + 1);

        let zero = Complex32::new(0.0, 0.0);
        let level_grids = levels
            .iter()
            .map(|l| vec![zero; NUM_ORIENTS * l.rows * l.bx])
            .collect();
        // The fields' carriers: fixed by the plans, so built once here (the lattice
        // tables are 10⁵ sin/cos at 640×480) and shared by every field.
        let mut carrier_x = [0.0; 8 * NUM_FREQS];
        let mut carrier_y = [0.0; 8 * NUM_FREQS];
        for (j, f) in filters.iter().enumerate() {
            let sgn = if f.flip { -1.0 } else { 1.0 };
            let l = 8 * (j / NUM_ORIENTS) + j % NUM_ORIENTS;
            carrier_x[l] = sgn * f.cx0 as f64 / nx as f64;
            carrier_y[l] = sgn * f.cy0 as f64 / ny as f64;
        }
        let lattice = Arc::new(LatticeCarriers::new(&carrier_x, &carrier_y, width, height));
        let mut t = JetTransform {
            params: *params,
            spline: opt.spline,
            width,
            height,
            nx,
            ny,
            ext,
            used_cols,
            col_map,
            row_map,
            fft_x,
            fft_y,
            levels,
            filters,
            rows_buf: vec![zero; ny / 2 * nx],
            spec: vec![zero; (ext + used_cols) * ny],
            level_grids,
            level_work: vec![],
            workers: Workers::default(),
            scratch: vec![],
            carrier_x,
            carrier_y,
            lattice,
            avx2: crate::cpu::has_avx2_fma(),
        };
        // Two at least: a split transform's level jobs are shared by two threads
        // (the frames-ahead helper and the search's thread) without a pool of its own.
        t.work_sets(2);
        t
    }

    /// Buffers for `threads` threads that share the FFTs' blocks and the level jobs.
    fn work_sets(&mut self, threads: usize) {
        let threads = threads.max(2);
        let zero = Complex32::new(0.0, 0.0);
        let fft = self
            .fft_x
            .get_inplace_scratch_len()
            .max(self.fft_y.get_inplace_scratch_len());
        self.scratch.resize_with(threads, || vec![zero; fft]);
        let crop = self.levels.iter().map(|l| l.bx * l.by).max().unwrap_or(0);
        let inverse = self
            .levels
            .iter()
            .map(|l| {
                l.ifft_x
                    .get_inplace_scratch_len()
                    .max(l.ifft_y.get_inplace_scratch_len())
            })
            .max()
            .unwrap_or(0);
        self.level_work.resize_with(threads, || {
            std::sync::Mutex::new(LevelWork {
                crop: vec![zero; crop],
                scratch: vec![zero; inverse],
            })
        });
    }

    pub fn width(&self) -> usize {
        self.width
    }

    pub fn height(&self) -> usize {
        self.height
    }

    pub fn params(&self) -> &GaborParams {
        &self.params
    }

    /// The padded FFT size `(N_x, N_y)`.
    pub fn fft_size(&self) -> (usize, usize) {
        (self.nx, self.ny)
    }

    /// Coarse-grid spacing `(h_x, h_y)` of frequency level ν, pixels.
    pub fn grid_spacing(&self, nu: usize) -> (f64, f64) {
        (self.levels[nu].hx, self.levels[nu].hy)
    }

    /// An empty field of the right shape, to be filled by [`transform_into`](Self::transform_into).
    pub fn new_field(&self) -> JetField {
        JetField {
            width: self.width,
            height: self.height,
            spline: self.spline,
            levels: self
                .levels
                .iter()
                .map(|l| FieldLevel {
                    inv_hx: (1.0 / l.hx) as f32,
                    inv_hy: (1.0 / l.hy) as f32,
                    cols: l.cols,
                    rows: l.rows,
                    cells: vec![Cell::default(); l.cols * l.rows],
                })
                .collect(),
            lattice: Arc::clone(&self.lattice),
            carrier_x: self.carrier_x,
            carrier_y: self.carrier_y,
            inv_h: std::array::from_fn(|l| {
                let lv = &self.levels[l % NUM_FREQS];
                (1.0 / if l < NUM_FREQS { lv.hx } else { lv.hy }) as f32
            }),
            first_max: std::array::from_fn(|l| {
                let lv = &self.levels[l % NUM_FREQS];
                ((if l < NUM_FREQS { lv.cols } else { lv.rows }) - self.spline.taps()) as i32
            }),
            avx2: crate::cpu::has_avx2_fma(),
            avx512: crate::cpu::has_avx512f(),
        }
    }

    /// Transform a frame into a new field (allocates the field; see `transform_into`).
    pub fn transform(&mut self, img: &GrayImage) -> JetField {
        let mut f = self.new_field();
        self.transform_into(img, &mut f);
        f
    }

    /// Transform a frame into `field` (which must come from this transform's
    /// [`new_field`](Self::new_field)). Panics if the frame size differs.
    pub fn transform_into(&mut self, img: &GrayImage, field: &mut JetField) {
        assert!(
            img.width == self.width && img.height == self.height,
            "JetTransform: frame size mismatch"
        );
        assert!(
            field.width == self.width && field.height == self.height,
            "JetField of another size"
        );
        #[cfg(target_arch = "x86_64")]
        {
            if field.avx2 {
                // SAFETY: avx2 and fma were detected at run time (JetField::avx2).
                unsafe { self.transform_avx2(img, field) };
                return;
            }
        }
        self.transform_generic(img, field);
    }

    /// With helpers, [`transform_into`](Self::transform_into) splits the forward
    /// FFT's rows (padded and transformed), then its columns (separated,
    /// transposed, padded and transformed), into one share per thread, and every thread
    /// takes level jobs (a few orientations of one level each, see [`LevelPool`])
    /// until none is left. The same jets bit for bit either way.
    pub fn set_workers(&mut self, workers: Workers) {
        self.work_sets(workers.threads());
        self.workers = workers;
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn transform_avx2(&mut self, img: &GrayImage, field: &mut JetField) {
        self.transform_with(img, field, true);
    }

    /// The transform without AVX2.
    fn transform_generic(&mut self, img: &GrayImage, field: &mut JetField) {
        self.transform_with(img, field, false);
    }

    /// The forward FFT, then every level job on every thread (with AVX2 and FMA
    /// code where `use_avx2`, which the caller has detected).
    #[inline(always)]
    fn transform_with(&mut self, img: &GrayImage, field: &mut JetField, use_avx2: bool) {
        let (forward, parts) = self.split();
        let workers = forward.workers;
        let pool = parts.into_pool(&mut field.levels, use_avx2);
        let spec = forward.run_inline(img);
        pool.spec.set(spec).expect("a pool's spectrum is set once");
        if workers.is_parallel() {
            workers.each(0..workers.threads(), |_, _| {
                pool.help();
            });
        } else {
            pool.help();
        }
        debug_assert!(pool.is_done());
    }

    /// The forward FFT's borrows and the levels' ([`LevelPool`]'s), apart.
    fn split(&mut self) -> (ForwardPart<'_>, LevelParts<'_>) {
        let JetTransform {
            spline,
            width,
            height,
            nx,
            ny,
            ext,
            used_cols,
            ref col_map,
            ref row_map,
            ref fft_x,
            ref fft_y,
            ref levels,
            ref filters,
            ref mut rows_buf,
            ref mut spec,
            ref mut level_grids,
            ref level_work,
            ref workers,
            ref mut scratch,
            avx2,
            ..
        } = *self;
        (
            ForwardPart {
                width,
                height,
                nx,
                ny,
                ext,
                used_cols,
                col_map,
                row_map,
                fft_x: &**fft_x,
                fft_y: &**fft_y,
                rows_buf,
                spec,
                scratch,
                workers,
                avx2,
            },
            LevelParts {
                levels,
                level_grids,
                level_work,
                consts: LevelConsts {
                    filters,
                    ny,
                    ext,
                    margin: spline.margin(),
                    avx2,
                },
            },
        )
    }

    /// [`transform_into`](Self::transform_into) in two parts for threads that share
    /// it: the forward FFT (one thread: [`ForwardPart::run`]), then the level jobs,
    /// which every thread that calls [`LevelPool::help`] claims one at a time. Made
    /// ahead beside a frame's search, the jobs left when the search is done are the
    /// searching thread's. The same jets bit for bit.
    pub fn split_into<'a>(
        &'a mut self,
        field: &'a mut JetField,
    ) -> (ForwardPart<'a>, LevelPool<'a>) {
        assert!(
            field.width == self.width && field.height == self.height,
            "JetField of another size"
        );
        let use_avx2 = field.avx2;
        let (forward, parts) = self.split();
        (forward, parts.into_pool(&mut field.levels, use_avx2))
    }
}

/// Orientations per level job, per level (finest first). A level's cost goes with
/// its grid's area, halving from one level to the next: so the jobs are about
/// alike (the finest level's orientations one by one, the coarsest whole), and the
/// last one a thread takes while another finishes is short.
const ORIENTS_PER_JOB: [usize; NUM_FREQS] = [1, 2, 3, 6];

/// Level jobs of a frame's transform (see [`LevelPool`]).
pub const LEVEL_JOBS: usize = {
    let mut n = 0;
    let mut nu = 0;
    while nu < NUM_FREQS {
        n += NUM_ORIENTS / ORIENTS_PER_JOB[nu];
        nu += 1;
    }
    n
};

/// Job `j`'s level and group of orientations, finest level first.
const JOB_OF: [(usize, usize); LEVEL_JOBS] = {
    let mut out = [(0, 0); LEVEL_JOBS];
    let (mut j, mut nu) = (0, 0);
    while nu < NUM_FREQS {
        let mut g = 0;
        while g < NUM_ORIENTS / ORIENTS_PER_JOB[nu] {
            out[j] = (nu, g);
            j += 1;
            g += 1;
        }
        nu += 1;
    }
    out
};

/// A thread's buffers for level jobs: the crop of the spectrum and the inverse
/// FFTs' scratch (sized for the finest level).
struct LevelWork {
    crop: Vec<Complex32>,
    scratch: Vec<Complex32>,
}

/// What [`JetTransform::split`] lends the levels.
struct LevelParts<'a> {
    levels: &'a [LevelPlan],
    level_grids: &'a mut [Vec<Complex32>],
    level_work: &'a [std::sync::Mutex<LevelWork>],
    consts: LevelConsts<'a>,
}

impl<'a> LevelParts<'a> {
    /// The pool of level jobs that fill `out` (the field's levels).
    fn into_pool(self, out: &'a mut [FieldLevel], use_avx2: bool) -> LevelPool<'a> {
        let (levels, mut grids, mut outs) =
            (self.levels, self.level_grids.iter_mut(), out.iter_mut());
        let slots = std::array::from_fn(|nu| {
            let plan = &levels[nu];
            let grid = grids.next().expect("a level's grids");
            let per = ORIENTS_PER_JOB[nu];
            let mut chunks = grid.chunks_mut(per * plan.rows * plan.bx);
            LevelSlot {
                plan,
                chunks: std::sync::Mutex::new(std::array::from_fn(|_| chunks.next())),
                left: AtomicUsize::new(NUM_ORIENTS / per),
                out: std::sync::Mutex::new(outs.next()),
            }
        });
        LevelPool {
            spec: std::sync::OnceLock::new(),
            consts: self.consts,
            use_avx2,
            work: self.level_work,
            slots,
            next: AtomicUsize::new(0),
        }
    }
}

/// What every level reads but the spectrum: the kernels and the layout.
#[derive(Clone, Copy)]
struct LevelConsts<'a> {
    filters: &'a [FilterPlan],
    ny: usize,
    ext: usize,
    margin: usize,
    avx2: bool,
}

impl<'a> LevelConsts<'a> {
    fn with_spec(self, spec: &'a [Complex32]) -> LevelInputs<'a> {
        LevelInputs {
            spec,
            filters: self.filters,
            ny: self.ny,
            ext: self.ext,
            margin: self.margin,
            avx2: self.avx2,
        }
    }
}

/// The forward FFT of a frame's transform split by [`JetTransform::split_into`].
pub struct ForwardPart<'a> {
    width: usize,
    height: usize,
    nx: usize,
    ny: usize,
    ext: usize,
    used_cols: usize,
    col_map: &'a [u32],
    row_map: &'a [u32],
    fft_x: &'a dyn Fft<f32>,
    fft_y: &'a dyn Fft<f32>,
    rows_buf: &'a mut [Complex32],
    spec: &'a mut [Complex32],
    scratch: &'a mut [Vec<Complex32>],
    workers: &'a Workers,
    avx2: bool,
}

impl<'a> ForwardPart<'a> {
    /// The frame's spectrum, handed to `pool`'s levels.
    pub fn run(self, img: &GrayImage, pool: &LevelPool<'a>) {
        assert!(
            img.width == self.width && img.height == self.height,
            "JetTransform: frame size mismatch"
        );
        #[cfg(target_arch = "x86_64")]
        if self.avx2 && pool.use_avx2 {
            // SAFETY: avx2 and fma were detected at run time (`JetTransform::avx2`).
            let spec = unsafe { self.run_avx2(img) };
            pool.spec.set(spec).expect("a pool's spectrum is set once");
            return;
        }
        let spec = self.run_inline(img);
        pool.spec.set(spec).expect("a pool's spectrum is set once");
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_avx2(self, img: &GrayImage) -> &'a [Complex32] {
        self.run_inline(img)
    }

    /// Mirror-pad, subtract the mean (exact: the kernels are DC-free; it spares f32
    /// precision), real 2-D FFT into `spec`.
    #[inline(always)]
    fn run_inline(self, img: &GrayImage) -> &'a [Complex32] {
        let (nx, ny, w, ext) = (self.nx, self.ny, self.width, self.ext);
        let (col_map, row_map, fft_x, fft_y) = (self.col_map, self.row_map, self.fft_x, self.fft_y);
        let mean = fast_mean(&img.data);
        // The padded rows past the frame's mirror its rows, and so do their spectra:
        // only the pairs that hold a frame row are transformed, the rest copied below.
        let pairs = self.height.div_ceil(2).min(ny / 2);
        // One share of the rows, then of the columns, per thread (each with its own
        // FFT scratch); the same values whatever the shares.
        let shares = self.workers.threads().min(self.scratch.len()).max(1);
        let workers = self.workers;

        // Two real rows per complex FFT: z = row_{2r} + i·row_{2r+1}; a band of
        // them filled and transformed while it is in cache.
        let per = pairs.div_ceil(shares).max(1);
        let bands = self.rows_buf[..pairs * nx].chunks_mut(per * nx);
        workers.each(bands.zip(self.scratch.iter_mut()), |k, (band, scratch)| {
            for (i, dst) in band.chunks_exact_mut(nx).enumerate() {
                let r = k * per + i;
                let s0 = &img.data[row_map[2 * r] as usize * w..][..w];
                let s1 = &img.data[row_map[2 * r + 1] as usize * w..][..w];
                // The first w positions are the row itself (`col_map[p] = p`), the rest the pad.
                let (body, pad) = dst.split_at_mut(w);
                for ((d, &a), &b) in body.iter_mut().zip(s0).zip(s1) {
                    *d = Complex32::new(a - mean, b - mean);
                }
                for (d, &c) in pad.iter_mut().zip(&col_map[w..]) {
                    let c = c as usize;
                    *d = Complex32::new(s0[c] - mean, s1[c] - mean);
                }
            }
            fft_x.process_with_scratch(band, scratch);
        });

        // Per column of the half spectrum: the two rows' spectra separated and
        // transposed into it (blocks of rows keep the strided reads within a few
        // cache lines), the padded rows mirrored, and its FFT.
        let rows_buf = &*self.rows_buf;
        let per = self.used_cols.div_ceil(shares).max(1);
        let columns = self.spec[ext * ny..].chunks_mut(per * ny);
        workers.each(
            columns.zip(self.scratch.iter_mut()),
            |k, (cols, scratch)| {
                const RB: usize = 8;
                for r0 in (0..pairs).step_by(RB) {
                    let r1 = (r0 + RB).min(pairs);
                    for (c, col) in cols.chunks_exact_mut(ny).enumerate() {
                        let mx = k * per + c;
                        let mneg = (nx - mx) % nx;
                        for r in r0..r1 {
                            let z = rows_buf[r * nx + mx];
                            let zc = rows_buf[r * nx + mneg].conj();
                            let a = (z + zc) * 0.5;
                            let d = (z - zc) * 0.5;
                            col[2 * r] = a;
                            col[2 * r + 1] = Complex32::new(d.im, -d.re);
                        }
                    }
                }
                let pad_rows = &row_map[2 * pairs..];
                for col in cols.chunks_exact_mut(ny) {
                    for (p, &src) in (2 * pairs..).zip(pad_rows) {
                        col[p] = col[src as usize];
                    }
                }
                fft_y.process_with_scratch(cols, scratch);
            },
        );

        // Negative x-frequencies by conjugate symmetry: Î(−m, −n) = conj Î(m, n).
        for m in 1..=ext {
            let (lo, hi) = self.spec.split_at_mut(ext * ny);
            let src = &hi[m * ny..(m + 1) * ny];
            let dst = &mut lo[(ext - m) * ny..(ext - m + 1) * ny];
            dst[0] = src[0].conj();
            for n in 1..ny {
                dst[n] = src[ny - n].conj();
            }
        }
        &*self.spec
    }
}

/// One level of a [`LevelPool`]: its plan, its orientations' grids (one chunk per
/// job, lent to the job while it runs) and the field level it fills.
struct LevelSlot<'a> {
    plan: &'a LevelPlan,
    chunks: std::sync::Mutex<[Option<&'a mut [Complex32]>; NUM_ORIENTS]>,
    /// Jobs of this level not yet done: the thread that does the last one
    /// interleaves the level's orientations into the field.
    left: AtomicUsize,
    out: std::sync::Mutex<Option<&'a mut FieldLevel>>,
}

/// What every level reads: the frame's spectrum and the kernels.
struct LevelInputs<'a> {
    spec: &'a [Complex32],
    filters: &'a [FilterPlan],
    ny: usize,
    ext: usize,
    margin: usize,
    avx2: bool,
}

/// A frame's level jobs ([`LEVEL_JOBS`]: a few orientations of one level each,
/// finest level first), split by [`JetTransform::split_into`]: once its
/// [`ForwardPart`] has run, any thread that calls [`help`](Self::help) claims
/// jobs one at a time until none is left; the thread that finishes a level's
/// last job interleaves that level into the field.
pub struct LevelPool<'a> {
    /// The frame's spectrum, once the forward FFT has made it.
    spec: std::sync::OnceLock<&'a [Complex32]>,
    consts: LevelConsts<'a>,
    /// The field's code path (AVX2 and FMA detected when it was made).
    use_avx2: bool,
    /// Buffers, one set per thread that runs jobs at once.
    work: &'a [std::sync::Mutex<LevelWork>],
    slots: [LevelSlot<'a>; NUM_FREQS],
    /// The next job to claim ([`JOB_OF`]).
    next: AtomicUsize,
}

/// A lock whose holder panicked: the panic is that thread's to report, and what
/// it guards is only ever taken whole or put back whole.
fn lock<T>(m: &std::sync::Mutex<T>) -> std::sync::MutexGuard<'_, T> {
    m.lock().unwrap_or_else(|e| e.into_inner())
}

impl LevelPool<'_> {
    /// Runs jobs no thread has claimed yet; returns how many it ran. Returns at
    /// once (0) while the spectrum is not made: a thread never waits here for
    /// another (which may be queued behind it), the forward FFT's thread goes on
    /// to the jobs itself.
    pub fn help(&self) -> usize {
        self.help_up_to(LEVEL_JOBS)
    }

    /// As [`LevelPool::help`], but one job at most: for a thread that looks for
    /// other work between jobs.
    pub fn help_one(&self) -> bool {
        self.help_up_to(1) == 1
    }

    fn help_up_to(&self, most: usize) -> usize {
        let Some(&spec) = self.spec.get() else {
            return 0;
        };
        if self.next.load(Ordering::Relaxed) >= LEVEL_JOBS {
            return 0;
        }
        // A free set of buffers: there are as many as threads that share the
        // jobs, so one is free unless more threads came than the transform was
        // made for, and then the ones that have a set run the jobs.
        let Some(mut work) = self.work.iter().find_map(|m| m.try_lock().ok()) else {
            return 0;
        };
        let shared = self.consts.with_spec(spec);
        let mut ran = 0;
        while ran < most {
            let j = self.next.fetch_add(1, Ordering::Relaxed);
            let Some(&(nu, group)) = JOB_OF.get(j) else {
                break;
            };
            LevelJob {
                shared: &shared,
                slot: &self.slots[nu],
                nu,
                group,
                work: &mut work,
            }
            .dispatch(self.use_avx2);
            ran += 1;
        }
        ran
    }

    /// Every job has run to its end.
    pub fn is_done(&self) -> bool {
        self.slots
            .iter()
            .all(|s| s.left.load(Ordering::Acquire) == 0)
    }
}

/// One level job: a group of one level's orientations, and the level's
/// interleave where it is the level's last.
struct LevelJob<'s, 'a> {
    shared: &'s LevelInputs<'s>,
    slot: &'s LevelSlot<'a>,
    nu: usize,
    group: usize,
    work: &'s mut LevelWork,
}

impl LevelJob<'_, '_> {
    /// Runs the job with AVX2 code where `use_avx2` (detected by the caller).
    fn dispatch(self, use_avx2: bool) {
        #[cfg(target_arch = "x86_64")]
        if use_avx2 {
            // SAFETY: avx2 and fma were detected at run time before `use_avx2` was set.
            return unsafe { self.run_avx2() };
        }
        let _ = use_avx2;
        self.run()
    }

    #[cfg(target_arch = "x86_64")]
    #[target_feature(enable = "avx2,fma")]
    unsafe fn run_avx2(self) {
        self.run()
    }

    #[inline(always)]
    fn run(self) {
        let (slot, nu, g) = (self.slot, self.nu, self.group);
        let per = ORIENTS_PER_JOB[nu];
        let grids = lock(&slot.chunks)[g]
            .take()
            .expect("a level job's grids, claimed once");
        self.shared
            .orientations(nu, slot.plan, g * per, grids, self.work);
        lock(&slot.chunks)[g] = Some(grids);
        if slot.left.fetch_sub(1, Ordering::AcqRel) == 1 {
            let chunks = lock(&slot.chunks);
            let mut out = lock(&slot.out);
            let out = out.as_mut().expect("a level's field, filled once");
            self.shared.interleave(nu, slot.plan, &chunks, out);
        }
    }
}

impl LevelInputs<'_> {
    /// Orientations `first..` of level ν, as many as `grids` holds, into `grids`.
    /// Per orientation: crop × kernel spectrum, inverse FFT along y, the grid rows
    /// that cover the frame transposed (in 4-row tiles, while the crop is still in
    /// cache) and inverse FFT along x.
    #[inline(always)]
    fn orientations(
        &self,
        nu: usize,
        lv: &LevelPlan,
        first: usize,
        grids: &mut [Complex32],
        work: &mut LevelWork,
    ) {
        let (bx, by, ny) = (lv.bx, lv.by, self.ny);
        let (hbx, hby) = (bx / 2, by / 2);
        let rows = lv.rows;
        let nt = rows * bx;
        let margin = self.margin;
        for (k, t) in grids.chunks_exact_mut(nt).enumerate() {
            let mu = first + k;
            let f = &self.filters[mu + NUM_ORIENTS * nu];
            let crop = &mut work.crop[..bx * by];
            let start_pos = f.cy0.rem_euclid(ny as i64) as usize;
            let start_neg = (f.cy0 - hby as i64).rem_euclid(ny as i64) as usize;
            for a in 0..bx {
                let mpx = if a < hbx {
                    a as i64
                } else {
                    a as i64 - bx as i64
                };
                let col = (f.cx0 + mpx + self.ext as i64) as usize;
                let src = &self.spec[col * ny..(col + 1) * ny];
                let dst = &mut crop[a * by..(a + 1) * by];
                let axa = f.ax[a];
                // FFT order: dst[0..hby] are m'y = 0.., dst[hby..] are m'y = −hby..
                copy_cyclic_weighted(&mut dst[..hby], axa, &f.ay[..2 * hby], src, start_pos);
                copy_cyclic_weighted(&mut dst[hby..], axa, &f.ay[2 * hby..], src, start_neg);
            }
            lv.ifft_y.process_with_scratch(crop, &mut work.scratch);
            grid_rows(crop, by, bx, t, rows, margin, self.avx2);
            lv.ifft_x.process_with_scratch(t, &mut work.scratch);
        }
    }

    /// Level ν's six orientations' grids (`chunks`, [`ORIENTS_PER_JOB`] a chunk)
    /// interleaved into the field's cells in one sequential pass.
    #[inline(always)]
    fn interleave(
        &self,
        nu: usize,
        lv: &LevelPlan,
        chunks: &[Option<&mut [Complex32]>; NUM_ORIENTS],
        fl: &mut FieldLevel,
    ) {
        let (bx, rows, margin) = (lv.bx, lv.rows, self.margin);
        let nt = rows * bx;
        let per = ORIENTS_PER_JOB[nu];
        let grid = |mu: usize| -> &[Complex32] {
            let chunk = chunks[mu / per]
                .as_deref()
                .expect("every job of the level done");
            &chunk[(mu % per) * nt..(mu % per + 1) * nt]
        };
        let grids: [&[Complex32]; NUM_ORIENTS] = std::array::from_fn(grid);
        let cols = fl.cols;
        let sgn: [f32; NUM_ORIENTS] = std::array::from_fn(|mu| {
            if self.filters[mu + NUM_ORIENTS * nu].flip {
                -1.0
            } else {
                1.0
            }
        });
        // Stored column c is grid column (c + bx − margin) mod bx: two runs, split at the wrap.
        let head = margin.min(cols);
        for r in 0..rows {
            let cells = &mut fl.cells[r * cols..(r + 1) * cols];
            let trow = |mu: usize, from: usize, len: usize| {
                let start = r * bx + from;
                &grids[mu][start..start + len]
            };
            let (left, right) = cells.split_at_mut(head);
            let tail = right.len();
            interleave_cells(
                left,
                std::array::from_fn(|mu| trow(mu, bx - margin, head)),
                &sgn,
                self.avx2,
            );
            interleave_cells(
                right,
                std::array::from_fn(|mu| trow(mu, 0, tail)),
                &sgn,
                self.avx2,
            );
        }
    }
}

/// Row `r` of `t` (`rows × bx`) = grid row `(r + by − margin) mod by` of `crop`
/// (`bx` columns of `by`, column-major): the transpose between the two passes of the
/// inverse FFT. In 4×4 tiles of complex values on AVX2.
#[inline(always)]
fn grid_rows(
    crop: &[Complex32],
    by: usize,
    bx: usize,
    t: &mut [Complex32],
    rows: usize,
    margin: usize,
    avx2: bool,
) {
    assert!(crop.len() >= bx * by && t.len() >= rows * bx);
    let g = |r: usize| (r + by - margin) % by;
    let mut r0 = 0;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2 {
            while r0 + 4 <= rows {
                if g(r0) + 3 < by {
                    // SAFETY: avx2 detected; rows g(r0) … g(r0) + 3 < by and r0 + 3 < rows,
                    // and the lengths were checked above.
                    unsafe { grid_rows4_avx2(crop, by, bx, &mut t[r0 * bx..], g(r0)) };
                } else {
                    for r in r0..r0 + 4 {
                        for a in 0..bx {
                            t[r * bx + a] = crop[a * by + g(r)];
                        }
                    }
                }
                r0 += 4;
            }
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    for r in r0..rows {
        let gy = g(r);
        for (a, v) in t[r * bx..(r + 1) * bx].iter_mut().enumerate() {
            *v = crop[a * by + gy];
        }
    }
}

/// Four rows `g … g + 3` of the column-major `crop` into the first four rows of `t`.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn grid_rows4_avx2(crop: &[Complex32], by: usize, bx: usize, t: &mut [Complex32], g: usize) {
    use std::arch::x86_64::*;
    let src = crop.as_ptr().add(g) as *const f64;
    let dst = t.as_mut_ptr() as *mut f64;
    let mut a = 0;
    while a + 4 <= bx {
        // A complex value is one f64 lane; column a + k, rows g … g + 3.
        let col = |k: usize| _mm256_loadu_pd(src.add((a + k) * by));
        let (c0, c1, c2, c3) = (col(0), col(1), col(2), col(3));
        let t0 = _mm256_unpacklo_pd(c0, c1);
        let t1 = _mm256_unpackhi_pd(c0, c1);
        let t2 = _mm256_unpacklo_pd(c2, c3);
        let t3 = _mm256_unpackhi_pd(c2, c3);
        _mm256_storeu_pd(dst.add(a), _mm256_permute2f128_pd::<0x20>(t0, t2));
        _mm256_storeu_pd(dst.add(bx + a), _mm256_permute2f128_pd::<0x20>(t1, t3));
        _mm256_storeu_pd(dst.add(2 * bx + a), _mm256_permute2f128_pd::<0x31>(t0, t2));
        _mm256_storeu_pd(dst.add(3 * bx + a), _mm256_permute2f128_pd::<0x31>(t1, t3));
        a += 4;
    }
    for a in a..bx {
        for i in 0..4 {
            *dst.add(i * bx + a) = *src.add(a * by + i);
        }
    }
}

/// `cells[c]` = the six orientations' `trows[μ][c]` in the [`Cell`] layout, the
/// imaginary parts times `sgn[μ]` (the flipped crops' conjugates).
#[inline(always)]
fn interleave_cells(
    cells: &mut [Cell],
    trows: [&[Complex32]; NUM_ORIENTS],
    sgn: &[f32; NUM_ORIENTS],
    avx2: bool,
) {
    let n = cells.len();
    assert!(trows.iter().all(|t| t.len() == n));
    let mut done = 0;
    #[cfg(target_arch = "x86_64")]
    {
        if avx2 {
            // SAFETY: avx2 was detected at run time (`JetTransform::avx2`); the lengths
            // were checked above.
            done = unsafe { interleave_cells_avx2(cells, &trows, sgn) };
        }
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = avx2;
    for c in done..n {
        let mut v = [0.0f32; 16];
        for mu in 0..NUM_ORIENTS {
            let z = trows[mu][c];
            v[mu] = z.re;
            v[8 + mu] = sgn[mu] * z.im;
        }
        cells[c].0 = v;
    }
}

/// [`interleave_cells`] four cells at a time, by an 8×8 transpose of four complex values
/// of each orientation (two zero rows for lanes 6, 7); returns the cells done. The same
/// values as the scalar form (moves and the one sign product).
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
unsafe fn interleave_cells_avx2(
    cells: &mut [Cell],
    trows: &[&[Complex32]; NUM_ORIENTS],
    sgn: &[f32; NUM_ORIENTS],
) -> usize {
    use std::arch::x86_64::*;
    let n = cells.len();
    let sign = _mm256_setr_ps(sgn[0], sgn[1], sgn[2], sgn[3], sgn[4], sgn[5], 1.0, 1.0);
    let zero = _mm256_setzero_ps();
    let mut c = 0;
    while c + 4 <= n {
        // Row μ: re, im of cells c … c + 3.
        let row = |mu: usize| _mm256_loadu_ps(trows[mu].as_ptr().add(c) as *const f32);
        let (r0, r1, r2, r3, r4, r5) = (row(0), row(1), row(2), row(3), row(4), row(5));
        let t0 = _mm256_unpacklo_ps(r0, r1);
        let t1 = _mm256_unpackhi_ps(r0, r1);
        let t2 = _mm256_unpacklo_ps(r2, r3);
        let t3 = _mm256_unpackhi_ps(r2, r3);
        let t4 = _mm256_unpacklo_ps(r4, r5);
        let t5 = _mm256_unpackhi_ps(r4, r5);
        let t6 = _mm256_unpacklo_ps(zero, zero);
        let u0 = _mm256_shuffle_ps::<0x44>(t0, t2);
        let u1 = _mm256_shuffle_ps::<0xEE>(t0, t2);
        let u2 = _mm256_shuffle_ps::<0x44>(t1, t3);
        let u3 = _mm256_shuffle_ps::<0xEE>(t1, t3);
        let u4 = _mm256_shuffle_ps::<0x44>(t4, t6);
        let u5 = _mm256_shuffle_ps::<0xEE>(t4, t6);
        let u6 = _mm256_shuffle_ps::<0x44>(t5, t6);
        let u7 = _mm256_shuffle_ps::<0xEE>(t5, t6);
        // Column k of the transpose: cell k/2's real (k even) or imaginary (k odd) parts.
        let cols = [
            _mm256_permute2f128_ps::<0x20>(u0, u4),
            _mm256_permute2f128_ps::<0x20>(u1, u5),
            _mm256_permute2f128_ps::<0x20>(u2, u6),
            _mm256_permute2f128_ps::<0x20>(u3, u7),
            _mm256_permute2f128_ps::<0x31>(u0, u4),
            _mm256_permute2f128_ps::<0x31>(u1, u5),
            _mm256_permute2f128_ps::<0x31>(u2, u6),
            _mm256_permute2f128_ps::<0x31>(u3, u7),
        ];
        for j in 0..4 {
            // SAFETY: Cell is 64-byte aligned; c + j < n.
            let p = cells.as_mut_ptr().add(c + j) as *mut f32;
            _mm256_store_ps(p, cols[2 * j]);
            _mm256_store_ps(p.add(8), _mm256_mul_ps(sign, cols[2 * j + 1]));
        }
        c += 4;
    }
    c
}

/// `dst[i] = src[(start + i) mod len] · ax·ay[i]` (`ay` duplicated per lane), split at
/// the wrap; on f32 lanes so that the loops vectorise.
#[inline(always)]
fn copy_cyclic_weighted(
    dst: &mut [Complex32],
    ax: f32,
    ay: &[f32],
    src: &[Complex32],
    start: usize,
) {
    let n = dst.len();
    let mut done = 0;
    let mut s0 = start;
    while done < n {
        let m = (n - done).min(src.len() - s0);
        let d = as_floats_mut(&mut dst[done..done + m]);
        let s = as_floats(&src[s0..s0 + m]);
        let ay = &ay[2 * done..2 * (done + m)];
        for i in 0..2 * m {
            d[i] = s[i] * (ax * ay[i]);
        }
        done += m;
        s0 = 0;
    }
}

#[inline(always)]
fn as_floats(v: &[Complex32]) -> &[f32] {
    // SAFETY: Complex32 is #[repr(C)] { re: f32, im: f32 }.
    unsafe { std::slice::from_raw_parts(v.as_ptr() as *const f32, 2 * v.len()) }
}

#[inline(always)]
fn as_floats_mut(v: &mut [Complex32]) -> &mut [f32] {
    // SAFETY: as in `as_floats`; the borrow is exclusive.
    unsafe { std::slice::from_raw_parts_mut(v.as_mut_ptr() as *mut f32, 2 * v.len()) }
}

/// Mean in f32 lanes per row-sized chunk, chunks summed in f64 (vectorises, and stays
/// accurate for large frames).
#[inline(always)]
fn fast_mean(v: &[f32]) -> f32 {
    let mut total = 0.0f64;
    for chunk in v.chunks(1024) {
        let mut acc = [0.0f32; 8];
        let mut it = chunk.chunks_exact(8);
        for c in &mut it {
            for i in 0..8 {
                acc[i] += c[i];
            }
        }
        total += acc.iter().map(|&a| a as f64).sum::<f64>()
            + it.remainder().iter().map(|&a| a as f64).sum::<f64>();
    }
    (total / v.len().max(1) as f64) as f32
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The parallel transform splits the work, not the arithmetic: every jet is
    /// the same bit for bit, inside a pool and without one.
    #[test]
    fn parallel_levels_and_ffts_give_the_same_jets() {
        let img = GrayImage::from_fn(90, 70, |x, y| {
            let (x, y) = (x as f32, y as f32);
            (0.3 * x).sin() * 40.0 + (0.17 * y + 0.05 * x * y).cos() * 30.0 + 100.0
        });
        let mut t = JetTransform::new(90, 70, &GaborParams::default());
        let one = t.transform(&img);
        t.set_workers(Workers::new(2).unwrap());
        let two = t.transform(&img);
        t.set_workers(Workers::new(3).unwrap());
        let three = t.transform(&img);
        // Seven threads, more than the cores here: some come when no job is left.
        t.set_workers(Workers::new(7).unwrap());
        let seven = t.transform(&img);
        for (x, y) in [(0.0, 0.0), (10.5, 20.0), (45.0, 35.5), (89.0, 69.0)] {
            let bits = |f: &JetField| f.jet_at(x, y).0.map(|c| (c.re.to_bits(), c.im.to_bits()));
            assert_eq!(bits(&one), bits(&two), "at ({x}, {y})");
            assert_eq!(bits(&one), bits(&three), "at ({x}, {y})");
            assert_eq!(bits(&one), bits(&seven), "at ({x}, {y})");
        }
    }

    /// A split transform's levels, run by whichever thread claims them, give the
    /// jets of the whole transform bit for bit; a thread that comes before the
    /// spectrum is made runs none (it never waits on the forward FFT's thread).
    #[test]
    fn a_split_transform_shared_by_two_threads_gives_the_same_jets() {
        let img = GrayImage::from_fn(90, 70, |x, y| {
            let (x, y) = (x as f32, y as f32);
            (0.3 * x).sin() * 40.0 + (0.17 * y + 0.05 * x * y).cos() * 30.0 + 100.0
        });
        let mut t = JetTransform::new(90, 70, &GaborParams::default());
        let whole = t.transform(&img);
        let mut field = t.new_field();
        let ran = {
            let (forward, pool) = t.split_into(&mut field);
            assert_eq!(pool.help(), 0, "no spectrum yet: nothing to run");
            assert!(!pool.is_done());
            forward.run(&img, &pool);
            // Two threads claim the level jobs; each runs every job it claims.
            let (a, b) = std::thread::scope(|s| {
                let other = s.spawn(|| pool.help());
                let here = pool.help();
                (here, other.join().unwrap())
            });
            assert!(pool.is_done());
            a + b
        };
        assert_eq!(ran, LEVEL_JOBS, "every job ran once");
        for (x, y) in [(0.0, 0.0), (10.5, 20.0), (45.0, 35.5), (89.0, 69.0)] {
            let bits = |f: &JetField| f.jet_at(x, y).0.map(|c| (c.re.to_bits(), c.im.to_bits()));
            assert_eq!(bits(&whole), bits(&field), "at ({x}, {y})");
        }
    }

    /// Level jobs taken in turn by two threads, one at a time: every level's
    /// orientations are made on both, and its interleave on whichever did its
    /// last job; the jets are the whole transform's bit for bit.
    #[test]
    fn level_jobs_taken_in_turn_by_two_threads_give_the_same_jets() {
        let img = GrayImage::from_fn(90, 70, |x, y| {
            let (x, y) = (x as f32, y as f32);
            (0.21 * x).cos() * 35.0 + (0.13 * y - 0.02 * x * y).sin() * 25.0 + 90.0
        });
        let mut t = JetTransform::new(90, 70, &GaborParams::default());
        let whole = t.transform(&img);
        let mut field = t.new_field();
        let (a, b) = {
            let (forward, pool) = t.split_into(&mut field);
            forward.run(&img, &pool);
            let turn = std::sync::Mutex::new(0usize);
            let ready = std::sync::Condvar::new();
            // Thread `me` runs a job on its turns (even: this one, odd: the other).
            let take_turns = |me: usize| {
                let mut ran = 0;
                loop {
                    let mut k = turn.lock().unwrap();
                    while *k % 2 != me && *k < 2 * LEVEL_JOBS {
                        k = ready.wait(k).unwrap();
                    }
                    if *k >= 2 * LEVEL_JOBS {
                        return ran;
                    }
                    if pool.help_one() {
                        ran += 1;
                        *k += 1;
                    } else {
                        *k = 2 * LEVEL_JOBS;
                    }
                    ready.notify_all();
                }
            };
            let ab = std::thread::scope(|s| {
                let other = s.spawn(|| take_turns(1));
                let here = take_turns(0);
                (here, other.join().unwrap())
            });
            assert!(pool.is_done());
            ab
        };
        assert_eq!(a + b, LEVEL_JOBS, "every job ran once");
        assert_eq!(
            (a, b),
            (LEVEL_JOBS / 2, LEVEL_JOBS / 2),
            "the jobs went in turn"
        );
        for (x, y) in [
            (0.0, 0.0),
            (10.5, 20.0),
            (45.0, 35.5),
            (89.0, 69.0),
            (30.25, 5.5),
        ] {
            let bits = |f: &JetField| f.jet_at(x, y).0.map(|c| (c.re.to_bits(), c.im.to_bits()));
            assert_eq!(bits(&whole), bits(&field), "at ({x}, {y})");
        }
    }

    #[test]
    fn lattice_carriers_match_the_polynomial_carriers() {
        let t = JetTransform::new(72, 60, &GaborParams::default());
        let f = t.new_field();
        let mut worst = 0.0f32;
        for (x, y) in [
            (0.0, 0.0),
            (0.5, 3.0),
            (35.5, 59.0),
            (71.0, 12.5),
            (17.0, 44.5),
        ] {
            let (cx, cy) = f.lattice.rows(x, y).expect("a lattice point");
            for nu in 0..NUM_FREQS {
                for l in 0..8 {
                    let (xr, xi) = (cx[16 * nu + l], cx[16 * nu + 8 + l]);
                    let (yr, yi) = (cy[16 * nu + l], cy[16 * nu + 8 + l]);
                    let (cs, sn) = (xr * yr - xi * yi, xr * yi + xi * yr);
                    let (pc, ps) =
                        carrier_cos_sin(f.carrier_x[8 * nu + l], f.carrier_y[8 * nu + l], x, y);
                    worst = worst.max((cs - pc).abs()).max((sn - ps).abs());
                }
            }
        }
        assert!(
            worst < 3e-7,
            "lattice and polynomial carriers differ by {worst}"
        );
        // Off the lattice, or past the frame: the polynomial path.
        assert!(f.lattice.rows(3.25, 1.0).is_none());
        assert!(f.lattice.rows(1.0, 0.1).is_none());
        assert!(f.lattice.rows(71.5, 1.0).is_none());
        assert!(f.lattice.rows(1.0, 59.5).is_none());
    }

    #[test]
    fn wave_vectors_follow_eq3() {
        let p = GaborParams::default();
        assert!((p.k(0) - PI / 2.0).abs() < 1e-12);
        assert!((p.k(3) - PI * 2f64.powf(-2.5)).abs() < 1e-12);
        let (kx, ky) = p.wave_vector(Jet::index(1, 2));
        assert!(
            (kx - p.k(1) * 0.5).abs() < 1e-12 && (ky - p.k(1) * (3f64).sqrt() / 2.0).abs() < 1e-12
        );
    }

    #[test]
    fn kernel_spectrum_is_fourier_transform_of_kernel() {
        // Numerical FT of eq. 2 at a few frequencies against the closed form.
        let p = GaborParams::default();
        let j = Jet::index(2, 1);
        for &(wx, wy) in &[(0.7, 0.4), (0.5, 0.1), (0.0, 0.0), (0.9, 0.6)] {
            let mut acc = Complex64::new(0.0, 0.0);
            let h = 0.5;
            let r = 60.0;
            let n = (2.0 * r / h) as i64;
            for iy in 0..=n {
                for ix in 0..=n {
                    let (x, y) = (-r + ix as f64 * h, -r + iy as f64 * h);
                    acc += p.kernel(j, x, y) * Complex64::from_polar(h * h, -(wx * x + wy * y));
                }
            }
            let want = p.kernel_spectrum(j, wx, wy);
            assert!(
                (acc.re - want).abs() < 1e-6 && acc.im.abs() < 1e-6,
                "{acc} vs {want}"
            );
        }
        assert_eq!(p.kernel_spectrum(j, 0.0, 0.0), 0.0);
    }

    /// Interpolation weights sum to one, have no first moment about `t` (taps
    /// start `first_tap` before the sample) and mirror under `t → 1 − t`.
    fn assert_partition_of_unity_and_symmetric<const N: usize>(
        weights: fn(f32) -> [f32; N],
        first_tap: f32,
    ) {
        for i in 0..=20 {
            let t = i as f32 / 20.0 * 0.999;
            let w = weights(t);
            assert!((w.iter().sum::<f32>() - 1.0).abs() < 1e-6, "{t}: sum");
            let m: f32 = w
                .iter()
                .enumerate()
                .map(|(g, &w)| w * (g as f32 - first_tap - t))
                .sum();
            assert!(m.abs() < 1e-5, "{t}: {m}");
            let r = weights(1.0 - t);
            for g in 0..N {
                assert!((w[g] - r[N - 1 - g]).abs() < 1e-6, "{t}: tap {g}");
            }
        }
    }

    #[test]
    fn spline_weights_are_a_partition_of_unity_and_symmetric() {
        // Taps at g = −2..3.
        assert_partition_of_unity_and_symmetric(bspline_weights, 2.0);
        assert!((bspline_weights(0.0)[2] - 0.55).abs() < 1e-6);
    }

    #[test]
    fn cubic_weights_are_a_partition_of_unity_and_symmetric() {
        // Taps at g = −1..2.
        assert_partition_of_unity_and_symmetric(cubic_weights, 1.0);
        assert!((cubic_weights(0.0)[1] - 2.0 / 3.0).abs() < 1e-6);
    }

    #[test]
    fn lanes_round_trip_and_fused_similarity_matches_eq5() {
        let mut j = Jet::ZERO;
        for (k, c) in j.0.iter_mut().enumerate() {
            *c = Complex32::new((k as f32 * 0.7).sin(), (k as f32 * 1.3).cos());
        }
        assert_eq!(JetLanes::from_jet(&j).to_jet(), j);
        assert_eq!(
            JetLanes::from_norm(&j.normalized()).to_jet(),
            Jet::from_floats(&j.normalized().v)
        );
        let img = GrayImage::from_fn(64, 48, |x, y| {
            ((x * 7 + y * 13) % 23) as f32 + (x as f32 * 0.3).sin() * 40.0
        });
        for spline in [Spline::Cubic, Spline::Quintic] {
            let opt = TransformOptions {
                spline,
                ..TransformOptions::default()
            };
            let mut t = JetTransform::with_options(64, 48, &GaborParams::default(), &opt);
            let f = t.transform(&img);
            let refs = [
                f.jet_at(20.0, 20.0).normalized(),
                f.jet_at(30.5, 21.2).normalized(),
            ];
            let lanes: Vec<JetLanes> = refs.iter().map(JetLanes::from_norm).collect();
            for &(x, y) in &[(20.0f32, 20.0f32), (30.4, 21.0), (5.2, 40.7)] {
                let o = f.jet_at(x, y).normalized();
                let want = refs[0].dot(&o).max(refs[1].dot(&o));
                let got = f.best_similarity(x, y, &lanes);
                assert!(
                    (got - want).abs() < 1e-5,
                    "{spline:?} {x},{y}: {got} vs {want}"
                );
            }
        }
    }

    /// The 512-bit taps do each lane's arithmetic in the 256-bit taps' order: the
    /// same jets and similarities bit for bit, on and off the half-pixel lattice,
    /// with both splines (so a CPU with AVX-512 tracks as one without).
    #[cfg(target_arch = "x86_64")]
    #[test]
    fn taps_in_512_bit_registers_give_the_jets_of_256_bit_ones() {
        if !crate::cpu::has_avx512f() {
            eprintln!("skipped: this CPU has no AVX-512F, so there is no 512-bit path to compare");
            return;
        }
        let img = GrayImage::from_fn(80, 64, |x, y| {
            ((x * 7 + y * 13) % 23) as f32
                + (x as f32 * 0.3).sin() * 40.0
                + (y as f32 * 0.11).cos() * 25.0
        });
        for spline in [Spline::Cubic, Spline::Quintic] {
            let opt = TransformOptions {
                spline,
                ..TransformOptions::default()
            };
            let mut t = JetTransform::with_options(80, 64, &GaborParams::default(), &opt);
            let wide = t.transform(&img);
            assert!(wide.avx512);
            let mut narrow = wide.clone();
            narrow.avx512 = false;
            let targets: Vec<JetLanes> = [(20.0, 20.0), (41.5, 30.0)]
                .iter()
                .map(|&(x, y)| JetLanes::from_norm(&wide.jet_at(x, y).normalized()))
                .collect();
            for k in 0..200 {
                // Half-pixel lattice points, arbitrary sub-pixel points, and the border.
                let (x, y) = match k % 3 {
                    0 => ((k % 157) as f32 * 0.5, (k * 7 % 127) as f32 * 0.5),
                    1 => ((k as f32 * 0.377) % 79.0, (k as f32 * 0.613) % 63.0),
                    _ => (-2.0 + (k % 5) as f32 * 21.0, 63.0 + (k % 3) as f32),
                };
                let bits = |f: &JetField| f.lanes_at(x, y).v.map(|r| r.map(f32::to_bits));
                assert_eq!(bits(&wide), bits(&narrow), "{spline:?} jet at ({x}, {y})");
                assert_eq!(
                    wide.best_similarity(x, y, &targets).to_bits(),
                    narrow.best_similarity(x, y, &targets).to_bits(),
                    "{spline:?} similarity at ({x}, {y})"
                );
            }
        }
    }

    #[test]
    fn reflect_is_symmetric_mirror() {
        let v: Vec<usize> = (-3..8).map(|i| reflect(i, 4)).collect();
        assert_eq!(v, vec![2, 1, 0, 0, 1, 2, 3, 3, 2, 1, 0]);
    }

    #[test]
    fn fft_sizes_are_smooth_and_even() {
        assert_eq!(fft_size(336), 360);
        assert_eq!(fft_size(7), 8);
        assert_eq!(fft_size(121), 128);
        assert_eq!(level_size(60), 64);
        assert_eq!(level_size(37), 48);
        assert_eq!(level_size(28), 32);
        assert_eq!(level_size(54), 54);
    }
}
