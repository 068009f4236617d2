//! Generation of the imitation (paper, sec. 3.3): a character's own point
//! distribution model `U` (mean `ū`, modes `ũ_i`, deviations `σ_i`) whose modes
//! mean the same as the face model's, driven by the face's expression vector, plus
//! the transfer of the head's scale, roll and position onto the character.

use super::ModelError;
use crate::align::{align, AlignError, Similarity};

/// Tolerance on `|ũ_i| = 1`.
const UNIT_TOLERANCE: f64 = 1e-6;

/// The imitation model of sec. 3.3. Shapes are flat: `l` landmarks × `dims`
/// (2 for a line sketch, 3 for a mesh), `(x_0, y_0[, z_0], x_1, …)`.
#[derive(Clone, Debug, PartialEq)]
pub struct Imitation {
    dims: usize,
    mean: Vec<f64>,
    /// m × (l·dims), row-major.
    modes: Vec<f64>,
    sigma: Vec<f64>,
    /// Asymmetric model: modes and deviations used when `e_i < 0`.
    negative: Option<(Vec<f64>, Vec<f64>)>,
}

fn flatten_modes(modes: Vec<Vec<f64>>, sigma: &[f64], len: usize) -> Result<Vec<f64>, ModelError> {
    if modes.len() != sigma.len() {
        return Err(ModelError::Shape {
            what: "imitation sigma",
            expected: modes.len(),
            found: sigma.len(),
        });
    }
    let mut flat = Vec::with_capacity(modes.len() * len);
    for (i, (u, &s)) in modes.iter().zip(sigma).enumerate() {
        if u.len() != len {
            return Err(ModelError::Shape {
                what: "imitation mode",
                expected: len,
                found: u.len(),
            });
        }
        if u.iter().any(|x| !x.is_finite()) || !s.is_finite() {
            return Err(ModelError::NotFinite("imitation mode or sigma"));
        }
        if s < 0.0 {
            return Err(ModelError::BadEigenvalue { i, value: s });
        }
        let norm2: f64 = u.iter().map(|x| x * x).sum();
        // σ_i = 0 (identical ± sketches) carries a zero mode; otherwise unit norm.
        let ok = (norm2.sqrt() - 1.0).abs() <= UNIT_TOLERANCE || (s == 0.0 && norm2 == 0.0);
        if !ok {
            return Err(ModelError::NotOrthonormal {
                i,
                j: i,
                dot: norm2,
            });
        }
        flat.extend_from_slice(u);
    }
    Ok(flat)
}

impl Imitation {
    /// `mean` = `ū` (l·dims), `modes` = `ũ_i` (m of length l·dims, unit norm, or
    /// zero with `σ_i = 0`), `sigma` = `σ_i ≥ 0`.
    pub fn new(
        dims: usize,
        mean: Vec<f64>,
        modes: Vec<Vec<f64>>,
        sigma: Vec<f64>,
    ) -> Result<Imitation, ModelError> {
        if dims != 2 && dims != 3 {
            return Err(ModelError::Shape {
                what: "imitation dims (2 or 3)",
                expected: 2,
                found: dims,
            });
        }
        if mean.is_empty() || !mean.len().is_multiple_of(dims) {
            return Err(ModelError::Shape {
                what: "imitation mean (l × dims)",
                expected: dims,
                found: mean.len(),
            });
        }
        if mean.iter().any(|x| !x.is_finite()) {
            return Err(ModelError::NotFinite("imitation mean"));
        }
        let modes = flatten_modes(modes, &sigma, mean.len())?;
        Ok(Imitation {
            dims,
            mean,
            modes,
            sigma,
            negative: None,
        })
    }

    /// Adds the asymmetric set (`imitation.modes_negative`, `sigma_negative`),
    /// used for `e_i < 0`.
    pub fn with_negative(
        mut self,
        modes: Vec<Vec<f64>>,
        sigma: Vec<f64>,
    ) -> Result<Imitation, ModelError> {
        if modes.len() != self.m() {
            return Err(ModelError::Shape {
                what: "imitation negative modes",
                expected: self.m(),
                found: modes.len(),
            });
        }
        let flat = flatten_modes(modes, &sigma, self.mean.len())?;
        self.negative = Some((flat, sigma));
        Ok(self)
    }

    pub fn dims(&self) -> usize {
        self.dims
    }

    /// Number of landmarks `l`.
    pub fn l(&self) -> usize {
        self.mean.len() / self.dims
    }

    pub fn m(&self) -> usize {
        self.sigma.len()
    }

    pub fn mean(&self) -> &[f64] {
        &self.mean
    }

    pub fn mode(&self, i: usize) -> &[f64] {
        let d = self.mean.len();
        &self.modes[i * d..(i + 1) * d]
    }

    pub fn sigma(&self) -> &[f64] {
        &self.sigma
    }

    /// Negative-side mode `i`, if the model is asymmetric.
    pub fn negative_mode(&self, i: usize) -> Option<&[f64]> {
        let d = self.mean.len();
        self.negative.as_ref().map(|(m, _)| &m[i * d..(i + 1) * d])
    }

    pub fn sigma_negative(&self) -> Option<&[f64]> {
        self.negative.as_ref().map(|(_, s)| s.as_slice())
    }

    /// Size of the character: RMS distance of the mean's landmarks from their
    /// centroid in the image plane (x, y), character pixels. The face's matching
    /// size is the pose scale (pixels per model unit: the model mean has unit RMS).
    pub fn size(&self) -> f64 {
        rms_radius(&self.mean, self.dims)
    }

    /// The character's shape for a face expression `e`:
    /// `u = ū + Σ_i (e_i / σ^V_i) · σ_i · ũ_i` (sec. 3.3, step 3; `σ^V_i = √λ_i`
    /// of the face model, `face_sigma`), so `e_i = ±3σ^V_i` gives the `±i` sketch.
    /// With an asymmetric model, `e_i < 0` uses the negative mode and deviation.
    /// Modes beyond the shorter of `e`, `face_sigma` and the model's m are ignored,
    /// as are modes with `σ^V_i = 0`.
    pub fn character_shape(&self, e: &[f64], face_sigma: &[f64]) -> Vec<f64> {
        let mut out = vec![0.0; self.mean.len()];
        self.character_shape_into(e, face_sigma, &mut out);
        out
    }

    /// [`Imitation::character_shape`] into `out` (l·dims).
    pub fn character_shape_into(&self, e: &[f64], face_sigma: &[f64], out: &mut [f64]) {
        assert_eq!(
            out.len(),
            self.mean.len(),
            "character_shape_into: wrong output length"
        );
        out.copy_from_slice(&self.mean);
        let d = self.mean.len();
        let m = self.m().min(e.len()).min(face_sigma.len());
        for i in 0..m {
            let sv = face_sigma[i];
            if !(sv > 0.0) || !e[i].is_finite() {
                continue;
            }
            let (modes, sigma) = match &self.negative {
                Some((nm, ns)) if e[i] < 0.0 => (nm.as_slice(), ns.as_slice()),
                _ => (self.modes.as_slice(), self.sigma.as_slice()),
            };
            let c = e[i] / sv * sigma[i];
            if c == 0.0 {
                continue;
            }
            for (o, u) in out.iter_mut().zip(&modes[i * d..(i + 1) * d]) {
                *o += c * u;
            }
        }
    }
}

fn rms_radius(flat: &[f64], dims: usize) -> f64 {
    let l = flat.len() / dims;
    if l == 0 {
        return 0.0;
    }
    let (mut cx, mut cy) = (0.0, 0.0);
    for p in flat.chunks_exact(dims) {
        cx += p[0];
        cy += p[1];
    }
    cx /= l as f64;
    cy /= l as f64;
    let s: f64 = flat
        .chunks_exact(dims)
        .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
        .sum();
    (s / l as f64).sqrt()
}

/// The head's pose in the image, read off the alignment that took the tracked
/// shape onto the model frame: its inverse (eq. 18) maps the model frame into
/// the image. Matches the track file's `pose_x, pose_y, pose_scale, pose_roll`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePose {
    /// Image position of the model origin (the mean's centroid), pixels.
    pub centre: [f64; 2],
    /// Image pixels per model unit (the face's RMS radius, pixels).
    pub scale: f64,
    /// Radians, clockwise in the image (y down).
    pub roll: f64,
}

impl FacePose {
    /// From `Adjustment::alignment` (image → model).
    pub fn from_alignment(alignment: &Similarity) -> FacePose {
        let inv = alignment.inverse();
        FacePose {
            centre: [inv.tx, inv.ty],
            scale: inv.scale(),
            roll: inv.rotation(),
        }
    }
}

/// Transfers the head's motion relative to a reference pose onto the character.
///
/// With the reference pose `(c₀, s₀, θ₀)` (e.g. the enrollment frame, or the first
/// tracked frame), the current pose `(c, s, θ)`, the canvas centre `C` and the
/// gain `k = character size / s₀` (character pixels per face pixel at the
/// reference), every landmark `u` of the character becomes
///
/// `u' = C + k·(c − c₀) + (s/s₀)·R(θ − θ₀)·(u − C)`
///
/// i.e. the character is scaled and rolled about the canvas centre like the face
/// about its own centre, and moved by the face's displacement measured in face
/// sizes. For `dims = 3` this acts on (x, y) — a rotation about the z axis and a
/// scaling in the image plane — and leaves z as it is.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseTransfer {
    pub reference: FacePose,
    pub canvas_centre: [f64; 2],
    pub translation_gain: f64,
}

impl PoseTransfer {
    /// `character_size`: e.g. [`Imitation::size`] (character pixels, RMS radius),
    /// so that the gain is the ratio of character size to face size.
    pub fn new(reference: FacePose, canvas_centre: [f64; 2], character_size: f64) -> PoseTransfer {
        let gain = if reference.scale > 0.0 {
            character_size / reference.scale
        } else {
            0.0
        };
        PoseTransfer {
            reference,
            canvas_centre,
            translation_gain: gain,
        }
    }

    /// The transfer as a similarity of the canvas plane (see the type's formula).
    pub fn similarity(&self, current: &FacePose) -> Similarity {
        let r = &self.reference;
        let s = if r.scale > 0.0 {
            current.scale / r.scale
        } else {
            1.0
        };
        let rot = Similarity::from_params(s, current.roll - r.roll, 0.0, 0.0);
        let c = self.canvas_centre;
        let k = self.translation_gain;
        // u' = C + k(c − c₀) + sR(u − C)  ⇒  t = C + k(c − c₀) − sR·C
        let rc = rot.apply(c);
        Similarity {
            a: rot.a,
            b: rot.b,
            tx: c[0] + k * (current.centre[0] - r.centre[0]) - rc[0],
            ty: c[1] + k * (current.centre[1] - r.centre[1]) - rc[1],
        }
    }

    /// Applies the transfer to a flat character shape (`dims` 2 or 3), in place.
    pub fn apply(&self, current: &FacePose, shape: &mut [f64], dims: usize) {
        assert!(
            dims == 2 || dims == 3,
            "PoseTransfer::apply: dims must be 2 or 3"
        );
        let t = self.similarity(current);
        for p in shape.chunks_exact_mut(dims) {
            let q = t.apply([p[0], p[1]]);
            p[0] = q[0];
            p[1] = q[1];
        }
    }
}

/// Options of [`imitation_from_sketches`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SketchOptions {
    /// Align every sketch to `x⁰` by the similarity transform first (the paper
    /// does; for `dims = 3` on x, y only). Off: use the sketches as drawn.
    pub align: bool,
    /// Also derive the asymmetric set: `ũ_i`, `σ_i` from `x^{i+} − x⁰` for
    /// `e_i ≥ 0` and the negative set from `x⁰ − x^{i−}` (then `e_i = ±3σ^V_i`
    /// reproduce each sketch exactly, even when `x⁰` is not midway).
    pub asymmetric: bool,
}

impl Default for SketchOptions {
    fn default() -> Self {
        SketchOptions {
            align: true,
            asymmetric: false,
        }
    }
}

/// Brings the (x, y) part of the sketch `x` into `x0`'s frame ("after alignment
/// to x⁰", sec. 3.3): the similarity that fits `x0` best onto the sketch (equal
/// weights), undone (eq. 18). Fitting the sketch onto `x0` instead would shrink
/// every sketch that differs from `x0` by an expression (least squares pulls the
/// moved points in by about `|d|²/|x0|²`), so `x0 + 3σũ` drawn at any place, size
/// and roll would not satisfy eq. 9; this way it comes back exactly as drawn.
/// The modeler's `character.align_sketch` does the same (shared test vectors
/// hold the two to the same numbers).
fn align_sketch(x: &[f64], x0: &[f64], dims: usize) -> Result<Vec<f64>, ModelError> {
    let p: Vec<[f64; 2]> = x.chunks_exact(dims).map(|c| [c[0], c[1]]).collect();
    let q: Vec<[f64; 2]> = x0.chunks_exact(dims).map(|c| [c[0], c[1]]).collect();
    let fit = align(&q, &p)?;
    if fit.scale() == 0.0 {
        // The sketch's points coincide: no frame to bring it from.
        return Err(ModelError::Align(AlignError::Degenerate));
    }
    let a = fit.inverse();
    let mut out = x.to_vec();
    for (o, pt) in out.chunks_exact_mut(dims).zip(&p) {
        let r = a.apply(*pt);
        o[0] = r[0];
        o[1] = r[1];
    }
    Ok(out)
}

/// `(ũ, σ)` from a difference `d` spanning `span` standard deviations:
/// `σ = |d| / span`, `ũ = d / (span·σ)` (eq. 11–12 with span 6; 3 for the
/// one-sided sets).
fn mode_from(d: Vec<f64>, span: f64) -> (Vec<f64>, f64) {
    let norm = d.iter().map(|x| x * x).sum::<f64>().sqrt();
    if norm == 0.0 {
        return (d, 0.0);
    }
    let sigma = norm / span;
    (d.into_iter().map(|x| x / norm).collect(), sigma)
}

/// Builds the imitation model from the 2m + 1 sketches of sec. 3.3: `ū = x⁰`,
/// `ũ_i = (x^{i+} − x^{i−}) / (6σ_i)` (eq. 11) and `σ_i = |x^{i+} − x^{i−}| / 6`
/// (eq. 12), the minimiser of the cost of eq. 10, after aligning each sketch to
/// `x⁰`. Shapes are flat (`l·dims`).
pub fn imitation_from_sketches(
    x0: &[f64],
    x_plus: &[Vec<f64>],
    x_minus: &[Vec<f64>],
    dims: usize,
    options: &SketchOptions,
) -> Result<Imitation, ModelError> {
    if x_plus.len() != x_minus.len() {
        return Err(ModelError::Shape {
            what: "minus sketches",
            expected: x_plus.len(),
            found: x_minus.len(),
        });
    }
    if dims != 2 && dims != 3 {
        return Err(ModelError::Shape {
            what: "imitation dims (2 or 3)",
            expected: 2,
            found: dims,
        });
    }
    for x in x_plus.iter().chain(x_minus) {
        if x.len() != x0.len() {
            return Err(ModelError::Shape {
                what: "sketch",
                expected: x0.len(),
                found: x.len(),
            });
        }
        if x.iter().any(|v| !v.is_finite()) {
            return Err(ModelError::NotFinite("sketch"));
        }
    }
    let prep = |x: &Vec<f64>| -> Result<Vec<f64>, ModelError> {
        if options.align {
            align_sketch(x, x0, dims)
        } else {
            Ok(x.clone())
        }
    };
    let (mut modes, mut sigma) = (Vec::new(), Vec::new());
    let (mut nmodes, mut nsigma) = (Vec::new(), Vec::new());
    for (xp, xm) in x_plus.iter().zip(x_minus) {
        let (xp, xm) = (prep(xp)?, prep(xm)?);
        if options.asymmetric {
            let (u, s) = mode_from(xp.iter().zip(x0).map(|(a, b)| a - b).collect(), 3.0);
            let (un, sn) = mode_from(x0.iter().zip(&xm).map(|(a, b)| a - b).collect(), 3.0);
            modes.push(u);
            sigma.push(s);
            nmodes.push(un);
            nsigma.push(sn);
        } else {
            let (u, s) = mode_from(xp.iter().zip(&xm).map(|(a, b)| a - b).collect(), 6.0);
            modes.push(u);
            sigma.push(s);
        }
    }
    let im = Imitation::new(dims, x0.to_vec(), modes, sigma)?;
    if options.asymmetric {
        im.with_negative(nmodes, nsigma)
    } else {
        Ok(im)
    }
}
