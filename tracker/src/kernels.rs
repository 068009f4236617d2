//! The Gabor kernel family of the jets (paper eqs. 2–3): frequencies, orientations,
//! the kernels and their spectra. What a jet *is*; [`crate::gabor`] computes them
//! fast, [`crate::jet`] compares them.

use num_complex::Complex64;
use std::f64::consts::PI;

/// Number of frequency levels ν.
pub const NUM_FREQS: usize = 4;
/// Number of orientations μ.
pub const NUM_ORIENTS: usize = 6;
/// Number of coefficients in a jet: 4 frequencies × 6 orientations (paper eq. 3).
pub const JET_LEN: usize = NUM_FREQS * NUM_ORIENTS;

/// Parameters of the kernel family, paper eqs. 2–3 (with Wiskott's sign of the exponent:
/// `k_ν = k_max · k_ratio^ν`, `k_max = π/2`, `k_ratio = 1/√2`, i.e. `k_ν = 2^(−(ν+2)/2)·π`),
/// `φ_μ = μ·π/6`, `σ = 2π`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct GaborParams {
    pub k_max: f64,
    pub k_ratio: f64,
    pub sigma: f64,
}

impl Default for GaborParams {
    fn default() -> Self {
        GaborParams {
            k_max: PI / 2.0,
            k_ratio: std::f64::consts::FRAC_1_SQRT_2,
            sigma: 2.0 * PI,
        }
    }
}

impl GaborParams {
    /// `k_ν` (eq. 3), radians per pixel.
    pub fn k(&self, nu: usize) -> f64 {
        self.k_max * self.k_ratio.powi(nu as i32)
    }

    /// `φ_μ = μ·π/6` (eq. 3).
    pub fn phi(&self, mu: usize) -> f64 {
        mu as f64 * PI / NUM_ORIENTS as f64
    }

    /// Wave vector `k_j = k_ν (cos φ_μ, sin φ_μ)`, `j = μ + 6ν` (eq. 3).
    pub fn wave_vector(&self, j: usize) -> (f64, f64) {
        let (nu, mu) = (j / NUM_ORIENTS, j % NUM_ORIENTS);
        let (k, p) = (self.k(nu), self.phi(mu));
        (k * p.cos(), k * p.sin())
    }

    pub fn wave_vectors(&self) -> [(f64, f64); JET_LEN] {
        let mut v = [(0.0, 0.0); JET_LEN];
        for (j, v) in v.iter_mut().enumerate() {
            *v = self.wave_vector(j);
        }
        v
    }

    /// The kernel `ψ_j(x)` of eq. 2 (DC-free Gabor wavelet).
    pub fn kernel(&self, j: usize, x: f64, y: f64) -> Complex64 {
        let (kx, ky) = self.wave_vector(j);
        let k2 = kx * kx + ky * ky;
        let s2 = self.sigma * self.sigma;
        let env = k2 / s2 * (-k2 * (x * x + y * y) / (2.0 * s2)).exp();
        env * (Complex64::from_polar(1.0, kx * x + ky * y) - (-s2 / 2.0).exp())
    }

    /// Continuous Fourier transform of eq. 2, `∫ψ_j(x) e^{−iω·x} d²x =
    /// 2π [exp(−σ²|ω − k_j|²/(2k²)) − exp(−σ²(|ω|² + k²)/(2k²))]`: real, zero at ω = 0.
    pub fn kernel_spectrum(&self, j: usize, wx: f64, wy: f64) -> f64 {
        let (kx, ky) = self.wave_vector(j);
        spectrum_at(kx, ky, self.sigma, wx, wy)
    }
}

fn spectrum_at(kx: f64, ky: f64, sigma: f64, wx: f64, wy: f64) -> f64 {
    let k2 = kx * kx + ky * ky;
    let c = sigma * sigma / (2.0 * k2);
    let d2 = (wx - kx) * (wx - kx) + (wy - ky) * (wy - ky);
    2.0 * PI * ((-c * d2).exp() - (-c * (wx * wx + wy * wy + k2)).exp())
}
