//! A person's reference jets (SPEC.md, "enrollment"): NPZ with one entry per
//! view (a "bunch" of frames or people).

use std::path::Path;

use num_complex::Complex32;

use crate::atomic::write_checked;
use crate::error::{read_with, Ctx, Result};
use crate::npz::{self, npy_bytes, Arrays, Out};
use crate::scheme::Scheme;

/// Coefficients per jet: 6 orientations × 4 wave numbers, index `j = μ + 6ν` (eq. 3).
pub const JET_LEN: usize = 24;

/// One Gabor jet.
pub type Jet = [Complex32; JET_LEN];

/// The format name in the `format` array.
pub const FORMAT: &str = "mimic.enrollment";

/// One enrolled view.
#[derive(Debug, Clone, PartialEq)]
pub struct EnrollmentView {
    /// n jets, one per scheme point.
    pub jets: Vec<Jet>,
    /// Where the points were marked, source-image pixels.
    pub points: Vec<[f64; 2]>,
    /// Source image `(width, height)`.
    pub image_size: [u32; 2],
    /// Source-image pixels per pixel of the image the jets were computed on.
    pub jet_scale: f64,
    /// Image path, or `VIDEO#frame=N`.
    pub source: String,
    /// Who the view shows (may be empty).
    pub person: String,
}

/// An enrollment (SPEC.md, "enrollment").
#[derive(Debug, Clone, PartialEq)]
pub struct Enrollment {
    pub scheme: Scheme,
    pub views: Vec<EnrollmentView>,
    /// `k_ν = 2^(-(ν+2)/2) π`.
    pub gabor_k: [f64; 4],
    /// `φ_μ = μ π / 6`.
    pub gabor_phi: [f64; 6],
    /// `σ = 2π`.
    pub gabor_sigma: f64,
}

/// The paper's Gabor parameters (eq. 1–3): `(k, φ, σ)`.
pub fn default_gabor() -> ([f64; 4], [f64; 6], f64) {
    use std::f64::consts::PI;
    let k = [0, 1, 2, 3].map(|nu| 2f64.powf(-(nu as f64 + 2.0) / 2.0) * PI);
    let phi = [0, 1, 2, 3, 4, 5].map(|mu| mu as f64 * PI / 6.0);
    (k, phi, 2.0 * PI)
}

impl Enrollment {
    /// An enrollment with the paper's Gabor parameters.
    pub fn new(scheme: Scheme, views: Vec<EnrollmentView>) -> Enrollment {
        let (gabor_k, gabor_phi, gabor_sigma) = default_gabor();
        Enrollment {
            scheme,
            views,
            gabor_k,
            gabor_phi,
            gabor_sigma,
        }
    }

    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<Enrollment> {
        read_with(path.as_ref(), |b, name| {
            Enrollment::from_bytes(b, name, expected)
        })
    }

    pub fn from_bytes(bytes: &[u8], name: &str, expected: Option<&Scheme>) -> Result<Enrollment> {
        let ctx = Ctx::new(name);
        let z = npz::read_npz(&ctx, bytes)?;
        let ar = Arrays { ctx: &ctx, npz: &z };
        let scheme = npz::read_header_scheme(&ar, FORMAT, expected)?;
        let n = scheme.len();
        let (jets, js) = ar.complex("jets", &[None, Some(n), Some(JET_LEN)])?;
        let v = js[0];
        if v == 0 {
            return Err(ctx.err("jets", "at least one view (V ≥ 1)", "shape (0, …)"));
        }
        let (points, _) = ar.floats("points", &[Some(v), Some(n), Some(2)])?;
        let (sizes, _) = ar.ints("image_size", &[Some(v), Some(2)])?;
        let (scales, _) = ar.floats("jet_scale", &[Some(v)])?;
        let sources = ar.strs("sources", &[Some(v)])?;
        let persons = ar.strs("persons", &[Some(v)])?;
        let (gk, _) = ar.floats("gabor_k", &[Some(4)])?;
        let (gp, _) = ar.floats("gabor_phi", &[Some(6)])?;
        let gabor_sigma = ar.float0("gabor_sigma")?;
        let mut views = Vec::with_capacity(v);
        for vi in 0..v {
            let mut vj = Vec::with_capacity(n);
            for pi in 0..n {
                let base = (vi * n + pi) * JET_LEN;
                let mut jet = [Complex32::new(0.0, 0.0); JET_LEN];
                let mut norm = 0.0f64;
                for (k, c) in jet.iter_mut().enumerate() {
                    let z = jets.get(base + k).copied().unwrap_or_default();
                    *c = Complex32::new(z.re as f32, z.im as f32);
                    norm += z.norm_sqr();
                }
                if norm <= 0.0 || !c_is_finite(&jet) {
                    return Err(ctx.err(
                        format!("jets[{vi}][{pi}]"),
                        "a finite jet with a non-zero norm",
                        "a zero (or non-finite complex64) jet",
                    ));
                }
                vj.push(jet);
            }
            let pts: Vec<[f64; 2]> = (0..n)
                .map(|pi| {
                    let b = (vi * n + pi) * 2;
                    [
                        points.get(b).copied().unwrap_or(0.0),
                        points.get(b + 1).copied().unwrap_or(0.0),
                    ]
                })
                .collect();
            let mut size = [0u32; 2];
            for (k, s) in size.iter_mut().enumerate() {
                let x = sizes.get(vi * 2 + k).copied().unwrap_or(0);
                *s = u32::try_from(x).ok().filter(|&x| x > 0).ok_or_else(|| {
                    ctx.err(format!("image_size[{vi}][{k}]"), "a positive size", x)
                })?;
            }
            let jet_scale = scales.get(vi).copied().unwrap_or(0.0);
            if jet_scale <= 0.0 {
                return Err(ctx.err(format!("jet_scale[{vi}]"), "a number > 0", jet_scale));
            }
            views.push(EnrollmentView {
                jets: vj,
                points: pts,
                image_size: size,
                jet_scale,
                source: sources.get(vi).cloned().unwrap_or_default(),
                person: persons.get(vi).cloned().unwrap_or_default(),
            });
        }
        let mut gabor_k = [0.0; 4];
        gabor_k.copy_from_slice(gk);
        let mut gabor_phi = [0.0; 6];
        gabor_phi.copy_from_slice(gp);
        Ok(Enrollment {
            scheme,
            views,
            gabor_k,
            gabor_phi,
            gabor_sigma,
        })
    }

    /// The NPZ bytes (not validated; [`Enrollment::write`] validates).
    pub fn to_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let v = self.views.len();
        let n = self.scheme.len();
        let mut m = npz::header_members(FORMAT, &self.scheme);
        let mut jets = Vec::with_capacity(v * n * JET_LEN);
        let mut pts = Vec::with_capacity(v * n * 2);
        let mut sizes = Vec::with_capacity(v * 2);
        for view in &self.views {
            for jet in &view.jets {
                jets.extend_from_slice(jet);
            }
            for p in &view.points {
                pts.extend_from_slice(p);
            }
            sizes.extend(view.image_size.iter().map(|&s| s as i64));
        }
        // Views with a wrong count are written with their real count, so that
        // the read-back check names the field.
        let jn = if v > 0 { jets.len() / (v * JET_LEN) } else { n };
        let pn = if v > 0 { pts.len() / (v * 2) } else { n };
        let jets_shape = if jets.len() == v * jn * JET_LEN {
            vec![v, jn, JET_LEN]
        } else {
            vec![jets.len() / JET_LEN, JET_LEN]
        };
        let pts_shape = if pts.len() == v * pn * 2 {
            vec![v, pn, 2]
        } else {
            vec![pts.len() / 2, 2]
        };
        m.push(("jets", npy_bytes(&jets_shape, Out::C64(&jets))));
        m.push(("points", npy_bytes(&pts_shape, Out::F64(&pts))));
        m.push(("image_size", npy_bytes(&[v, 2], Out::I64(&sizes))));
        let scales: Vec<f64> = self.views.iter().map(|x| x.jet_scale).collect();
        m.push(("jet_scale", npy_bytes(&[v], Out::F64(&scales))));
        let sources: Vec<String> = self.views.iter().map(|x| x.source.clone()).collect();
        m.push(("sources", npy_bytes(&[v], Out::Str(&sources))));
        let persons: Vec<String> = self.views.iter().map(|x| x.person.clone()).collect();
        m.push(("persons", npy_bytes(&[v], Out::Str(&persons))));
        m.push(("gabor_k", npy_bytes(&[4], Out::F64(&self.gabor_k))));
        m.push(("gabor_phi", npy_bytes(&[6], Out::F64(&self.gabor_phi))));
        m.push(("gabor_sigma", npy_bytes(&[], Out::F64(&[self.gabor_sigma]))));
        npz::npz_bytes(name, &m)
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |name| self.to_bytes(name),
            |b, name| Enrollment::from_bytes(b, name, None),
        )
    }
}

fn c_is_finite(j: &Jet) -> bool {
    j.iter().all(|c| c.re.is_finite() && c.im.is_finite())
}
