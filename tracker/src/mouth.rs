//! Colour-assisted mouth tracking (Cao & Guo, §2.2, last paragraph): "Two quartic
//! curves are fitted respectively to the upper and lower boundaries of the lips, and
//! the mouth points are adjusted according to these curves."
//!
//! Jets alone track the lips poorly: the texture around the mouth changes with every
//! expression. Lips differ from the skin around them mainly in *chroma* (they are
//! redder, with less green), which brightness changes leave alone. So, per frame:
//!
//! 1. The **mouth frame**: origin at the midpoint of the current corners, `u` along
//!    the corner-to-corner line (subject's right corner → left corner), `v`
//!    perpendicular, downwards for an upright face; units are image pixels. A box
//!    around the current lip contour, expanded by margins, is sampled on a grid of
//!    fixed size (`columns` samples between the corners), so the cost does not depend
//!    on the face's size in the image.
//! 2. A **chroma** value per sample (by default the pseudo-hue `R / (R + G)`, see
//!    [`ChromaMeasure`]); it is a ratio of channels, so a change of brightness (a
//!    common factor on R, G, B, in linear or gamma-encoded values) leaves it unchanged.
//! 3. A **lip likelihood** `L = (c − skin) / (lip − skin)`, with `skin` the median
//!    chroma of a ring outside the current lip contour and `lip` an upper quartile
//!    inside it: 0 on this person's skin, 1 on this person's lips, whatever their
//!    complexion and lipstick. Too small a contrast (a grey image, a colourless
//!    light, a badly placed contour) gives no fit.
//! 4. Per column, the **upper boundary** is the first persistent skin → lip crossing
//!    of `L = ½` scanning down from the top of the box, the **lower boundary** the
//!    first one scanning up from the bottom (so teeth or a dark mouth interior in
//!    between do not matter), both located to sub-sample precision by linear
//!    interpolation. The **corners** are where the lip likelihood ends along `u`.
//! 5. One **quartic** `v = Σ_{k≤4} a_k t^k`, `t = u / half_width`, is fitted to each
//!    boundary by least squares with outlier rejection (residual threshold from the
//!    median absolute residual, refit, three rounds).
//!
//! [`adjust_mouth`] then moves the outer-lip points vertically (in the mouth frame)
//! onto the curves, the corners to the curves' ends, and the inner-lip points by the
//! same displacement as the outer boundary at their `u`.

use crate::image::RgbImage;
use mimic_formats::Scheme;

// ---------------------------------------------------------------------- layout

/// Which points of a scheme form the mouth.
///
/// "Right"/"left" are the subject's: the right corner is on the image's left for a
/// frontal face. The mouth frame's `u` axis runs from the right corner to the left one.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct MouthLayout {
    pub right_corner: usize,
    pub left_corner: usize,
    /// Outer upper-lip points, corners excluded.
    pub upper: Vec<usize>,
    /// Outer lower-lip points, corners excluded.
    pub lower: Vec<usize>,
    /// Inner upper-lip points (may be empty).
    pub inner_upper: Vec<usize>,
    /// Inner lower-lip points (may be empty).
    pub inner_lower: Vec<usize>,
    /// Inner corners (iBUG 60 and 64; may be empty).
    pub inner_corners: Vec<usize>,
}

/// At most this many points of any one kind (outer upper, …): fixed-size buffers in
/// [`adjust_mouth`] keep it free of allocation.
const MAX_POINTS_PER_KIND: usize = 30;

impl MouthLayout {
    /// The mouth of a scheme, found by point names: `paper38`'s `mouth_r_corner,
    /// lip_upper_r, lip_upper_mid, lip_upper_l, mouth_l_corner, lip_lower_l,
    /// lip_lower_mid, lip_lower_r, lip_inner_upper, lip_inner_lower`, or `ibug68`'s
    /// `lip_outer_0..11` (iBUG 48–59) and `lip_inner_0..7` (60–67). None when the
    /// scheme has no recognisable mouth (both corners and at least one outer point
    /// above and below are needed).
    pub fn from_scheme(scheme: &Scheme) -> Option<MouthLayout> {
        let idx = |n: &str| scheme.index_of(n);
        let all = |names: &[&str]| -> Vec<usize> { names.iter().filter_map(|n| idx(n)).collect() };
        let layout = if let (Some(r), Some(l)) = (idx("mouth_r_corner"), idx("mouth_l_corner")) {
            MouthLayout {
                right_corner: r,
                left_corner: l,
                upper: all(&["lip_upper_r", "lip_upper_mid", "lip_upper_l"]),
                lower: all(&["lip_lower_l", "lip_lower_mid", "lip_lower_r"]),
                inner_upper: all(&["lip_inner_upper"]),
                inner_lower: all(&["lip_inner_lower"]),
                inner_corners: all(&["lip_inner_r_corner", "lip_inner_l_corner"]),
            }
        } else {
            let outer: Option<Vec<usize>> =
                (0..12).map(|k| idx(&format!("lip_outer_{k}"))).collect();
            let outer = outer?;
            let inner: Option<Vec<usize>> =
                (0..8).map(|k| idx(&format!("lip_inner_{k}"))).collect();
            let (inner_upper, inner_lower, inner_corners) = match inner {
                Some(i) => (i[1..4].to_vec(), i[5..8].to_vec(), vec![i[0], i[4]]),
                None => (vec![], vec![], vec![]),
            };
            MouthLayout {
                right_corner: outer[0],
                left_corner: outer[6],
                upper: outer[1..6].to_vec(),
                lower: outer[7..12].to_vec(),
                inner_upper,
                inner_lower,
                inner_corners,
            }
        };
        layout.is_usable().then_some(layout)
    }

    fn is_usable(&self) -> bool {
        !self.upper.is_empty()
            && !self.lower.is_empty()
            && self.right_corner != self.left_corner
            && self.lists().iter().all(|v| v.len() <= MAX_POINTS_PER_KIND)
    }

    /// The point lists of each kind (all but the corners).
    fn lists(&self) -> [&Vec<usize>; 5] {
        [
            &self.upper,
            &self.lower,
            &self.inner_upper,
            &self.inner_lower,
            &self.inner_corners,
        ]
    }

    /// The largest point index used, plus one.
    pub fn min_points(&self) -> usize {
        self.lists()
            .iter()
            .flat_map(|v| v.iter())
            .chain([&self.right_corner, &self.left_corner])
            .max()
            .map_or(0, |m| m + 1)
    }

    /// Indices of the outer-lip points: corners, upper, lower.
    pub fn outer(&self) -> impl Iterator<Item = usize> + '_ {
        [self.right_corner, self.left_corner]
            .into_iter()
            .chain(self.upper.iter().copied())
            .chain(self.lower.iter().copied())
    }
}

// ---------------------------------------------------------------------- params

/// The per-pixel colour measure the lip likelihood is computed from. Both are ratios
/// of channels, hence unchanged by a brightness factor.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum ChromaMeasure {
    /// `R / (R + G)`: the "pseudo-hue" of the lip-segmentation literature (Hulbert &
    /// Poggio; Eveno et al.). Lips have less green than skin for the same red; blue,
    /// the noisiest channel of a camera and the one most changed by the light's
    /// colour temperature, is ignored.
    PseudoHue,
    /// `(R − G) / (R + G + B)`: red excess over the normalised intensity.
    RedExcess,
}

/// How the lips are found. Lengths are fractions of the corner-to-corner distance
/// (`width`) or of its half (`half_width`), so that they hold at any face size.
#[derive(Clone, Debug, PartialEq)]
pub struct LipParams {
    pub measure: ChromaMeasure,
    /// Grid samples between the two corners (sets the grid step: `width / columns`).
    pub columns: usize,
    /// Box beyond each corner along `u`, in half-widths.
    pub margin_x: f64,
    /// Box above the current upper contour and below the lower one, in widths.
    pub margin_y: f64,
    /// Skin ring: samples at least this far outside the current contour, in widths.
    pub ring_gap: f64,
    /// Lip/skin chroma difference needed, in robust standard deviations of the skin.
    pub min_contrast: f64,
    /// … and in absolute chroma units (0.02 of pseudo-hue is a weak but real tint).
    pub min_chroma_difference: f64,
    /// Likelihood step across an edge (0 skin … 1 lip) for the edge to count as clear.
    pub min_edge: f64,
    /// Residuals below this many grid steps are never outliers.
    pub outlier_steps: f64,
    /// Fraction of the columns between the corners that must give inlier edges.
    pub min_coverage: f64,
    /// Largest spread of the displacements the curves give one lip's points, in widths.
    pub max_shape_change: f64,
    /// RMS edge residual (in widths) that halves the quality.
    pub residual_scale: f64,
}

impl Default for LipParams {
    fn default() -> Self {
        LipParams {
            measure: ChromaMeasure::PseudoHue,
            columns: 40,
            margin_x: 0.2,
            margin_y: 0.25,
            ring_gap: 0.1,
            min_contrast: 3.0,
            min_chroma_difference: 0.02,
            min_edge: 0.5,
            outlier_steps: 1.5,
            min_coverage: 0.45,
            max_shape_change: 0.12,
            residual_scale: 0.02,
        }
    }
}

// ---------------------------------------------------------------------- images

pub use crate::image::{ColourSource, Rgb8};

/// Dark pixels' chroma is mostly noise: this is added to the denominators (grey
/// levels of 0..=255), so black reads as neutral instead of as any hue.
const DARK: f32 = 2.0;

#[inline]
fn chroma(measure: ChromaMeasure, p: [f32; 3]) -> f32 {
    let [r, g, b] = [p[0].max(0.0), p[1].max(0.0), p[2].max(0.0)];
    match measure {
        ChromaMeasure::PseudoHue => (r + 0.5 * DARK) / (r + g + DARK),
        ChromaMeasure::RedExcess => (r - g) / (r + g + b + DARK),
    }
}

// ---------------------------------------------------------------------- result

/// Two quartics fitted to the lips, in a mouth frame.
#[derive(Clone, Debug, PartialEq)]
pub struct LipFit {
    /// Mouth-frame origin (image pixels): the midpoint of the corners the fit started from.
    pub origin: [f64; 2],
    /// Unit vector of the `u` axis in the image (right corner → left corner); `v`
    /// is `(−axis[1], axis[0])`.
    pub axis: [f64; 2],
    /// Half the starting corner-to-corner distance: `t = u / half_width`.
    pub half_width: f64,
    /// Upper boundary: `v = Σ upper[k]·t^k`.
    pub upper: [f64; 5],
    /// Lower boundary: `v = Σ lower[k]·t^k`.
    pub lower: [f64; 5],
    /// `u` range of the upper curve's inlier edges (beyond it the quartic is an
    /// extrapolation and is evaluated at the nearest end).
    pub upper_range: [f64; 2],
    /// … and of the lower curve's.
    pub lower_range: [f64; 2],
    /// `u` of the right and left corners: where the lip likelihood ends.
    pub extent: [f64; 2],
    /// Grid step, image pixels.
    pub step: f64,
    /// In [0, 1]: coverage, discounted by the residual and by a contrast near the
    /// threshold; the tracker's blend weight.
    pub quality: f64,
    /// Fraction of the columns between the corners with an inlier edge (both curves).
    pub coverage: f64,
    /// RMS residual of the inlier edges about the curves, image pixels.
    pub residual: f64,
    /// Lip − skin chroma difference over the skin's robust standard deviation.
    pub contrast: f64,
}

fn poly(a: &[f64; 5], t: f64) -> f64 {
    a[0] + t * (a[1] + t * (a[2] + t * (a[3] + t * a[4])))
}

impl LipFit {
    /// Image point → mouth frame `(u, v)`.
    pub fn to_mouth(&self, p: [f64; 2]) -> [f64; 2] {
        let (dx, dy) = (p[0] - self.origin[0], p[1] - self.origin[1]);
        [
            dx * self.axis[0] + dy * self.axis[1],
            -dx * self.axis[1] + dy * self.axis[0],
        ]
    }

    /// Mouth frame `(u, v)` → image point.
    pub fn to_image(&self, q: [f64; 2]) -> [f64; 2] {
        [
            self.origin[0] + q[0] * self.axis[0] - q[1] * self.axis[1],
            self.origin[1] + q[0] * self.axis[1] + q[1] * self.axis[0],
        ]
    }

    /// The upper boundary's `v` at `u` (mouth frame, pixels), held constant beyond
    /// the range of its edges.
    pub fn upper_at(&self, u: f64) -> f64 {
        poly(
            &self.upper,
            u.clamp(self.upper_range[0], self.upper_range[1]) / self.half_width,
        )
    }

    /// The lower boundary's `v` at `u`, likewise.
    pub fn lower_at(&self, u: f64) -> f64 {
        poly(
            &self.lower,
            u.clamp(self.lower_range[0], self.lower_range[1]) / self.half_width,
        )
    }

    /// The corner where the curves end: `0` right, `1` left; image pixels.
    pub fn corner(&self, side: usize) -> [f64; 2] {
        let u = self.extent[side.min(1)];
        self.to_image([u, 0.5 * (self.upper_at(u) + self.lower_at(u))])
    }

    /// `n ≥ 2` points of the upper (`lower = false`) or lower curve between the
    /// corners, image pixels: for drawing.
    pub fn curve(&self, lower: bool, n: usize) -> Vec<[f64; 2]> {
        let n = n.max(2);
        (0..n)
            .map(|i| {
                let u =
                    self.extent[0] + (self.extent[1] - self.extent[0]) * i as f64 / (n - 1) as f64;
                self.to_image([
                    u,
                    if lower {
                        self.lower_at(u)
                    } else {
                        self.upper_at(u)
                    },
                ])
            })
            .collect()
    }
}

// ---------------------------------------------------------------------- workspace

/// Buffers reused from frame to frame: after the first frames, fitting allocates nothing.
#[derive(Clone, Debug, Default)]
pub struct MouthWorkspace {
    /// Lip likelihood, column-major (`lik[j·rows + i]`).
    lik: Vec<f32>,
    tmp: Vec<f32>,
    inside: Vec<f32>,
    ring: Vec<f32>,
    presence: Vec<f32>,
    up_t: Vec<f64>,
    up_v: Vec<f64>,
    up_in: Vec<bool>,
    lo_t: Vec<f64>,
    lo_v: Vec<f64>,
    lo_in: Vec<bool>,
    resid: Vec<f64>,
    /// One column's colour samples.
    line: Vec<[f32; 3]>,
    rows: usize,
    cols: usize,
}

impl MouthWorkspace {
    pub fn new() -> Self {
        Self::default()
    }

    /// The last fit's lip likelihood (0 skin … 1 lip, column-major: `[j·rows + i]`
    /// is column `j`, row `i`) with its `(rows, cols)`; for inspection and drawing.
    /// Empty when the last fit stopped before computing it.
    pub fn likelihood(&self) -> (&[f32], usize, usize) {
        (&self.lik[..self.rows * self.cols], self.rows, self.cols)
    }
}

/// Sorted `(u, v)` polyline of up to `MAX_POINTS_PER_KIND + 2` points on the stack.
#[derive(Clone, Copy)]
struct Polyline {
    pts: [[f64; 2]; MAX_POINTS_PER_KIND + 2],
    n: usize,
}

impl Polyline {
    fn new() -> Self {
        Polyline {
            pts: [[0.0; 2]; MAX_POINTS_PER_KIND + 2],
            n: 0,
        }
    }

    fn push(&mut self, p: [f64; 2]) {
        if self.n < self.pts.len() {
            self.pts[self.n] = p;
            self.n += 1;
        }
    }

    fn sort(&mut self) {
        self.pts[..self.n].sort_by(|a, b| a[0].total_cmp(&b[0]));
    }

    /// Linear interpolation in `u`, constant beyond the ends.
    fn at(&self, u: f64) -> f64 {
        let p = &self.pts[..self.n];
        if p.is_empty() {
            return 0.0;
        }
        if u <= p[0][0] {
            return p[0][1];
        }
        for w in p.windows(2) {
            if u <= w[1][0] {
                let d = w[1][0] - w[0][0];
                return if d > 1e-12 {
                    w[0][1] + (u - w[0][0]) / d * (w[1][1] - w[0][1])
                } else {
                    w[1][1]
                };
            }
        }
        p[p.len() - 1][1]
    }

    fn min_v(&self) -> f64 {
        self.pts[..self.n]
            .iter()
            .map(|p| p[1])
            .fold(f64::INFINITY, f64::min)
    }

    fn max_v(&self) -> f64 {
        self.pts[..self.n]
            .iter()
            .map(|p| p[1])
            .fold(f64::NEG_INFINITY, f64::max)
    }
}

/// The mouth frame of the current points, and the current outer contour in it.
struct Frame {
    origin: [f64; 2],
    axis: [f64; 2],
    half_width: f64,
    upper: Polyline,
    lower: Polyline,
}

impl Frame {
    fn new(points: &[[f64; 2]], layout: &MouthLayout) -> Option<Frame> {
        if layout.min_points() > points.len() {
            return None;
        }
        let (r, l) = (points[layout.right_corner], points[layout.left_corner]);
        let (dx, dy) = (l[0] - r[0], l[1] - r[1]);
        let width = dx.hypot(dy);
        if !(width.is_finite() && width >= 6.0) {
            return None;
        }
        let mut f = Frame {
            origin: [0.5 * (r[0] + l[0]), 0.5 * (r[1] + l[1])],
            axis: [dx / width, dy / width],
            half_width: 0.5 * width,
            upper: Polyline::new(),
            lower: Polyline::new(),
        };
        for (poly, ids) in [(&mut f.upper, &layout.upper), (&mut f.lower, &layout.lower)] {
            poly.push([-f.half_width, 0.0]);
            poly.push([f.half_width, 0.0]);
            for &i in ids.iter() {
                let p = points[i];
                if !(p[0].is_finite() && p[1].is_finite()) {
                    return None;
                }
                let (dx, dy) = (p[0] - f.origin[0], p[1] - f.origin[1]);
                poly.push([
                    dx * f.axis[0] + dy * f.axis[1],
                    -dx * f.axis[1] + dy * f.axis[0],
                ]);
            }
            poly.sort();
        }
        Some(f)
    }
}

/// The `q`-quantile of `buf` (reordered).
fn quantile(buf: &mut [f32], q: f64) -> f32 {
    let k = ((buf.len() - 1) as f64 * q).round() as usize;
    *buf.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1
}

// ---------------------------------------------------------------------- fitting

/// [`fit_lips_with`] with a fresh workspace (allocates; for one-off use).
pub fn fit_lips(
    rgb: &RgbImage,
    points: &[[f64; 2]],
    layout: &MouthLayout,
    params: &LipParams,
) -> Option<LipFit> {
    fit_lips_with(&mut MouthWorkspace::new(), rgb, points, layout, params)
}

/// Fits the two lip quartics near the current mouth `points` (image pixels, the
/// scheme's order) of `img`. None when the colour evidence is weak: no chroma
/// contrast between lips and skin, too few clear edges, or curves that make no mouth.
pub fn fit_lips_with<S: ColourSource + ?Sized>(
    ws: &mut MouthWorkspace,
    img: &S,
    points: &[[f64; 2]],
    layout: &MouthLayout,
    params: &LipParams,
) -> Option<LipFit> {
    fit_lips_explained(ws, img, points, layout, params).ok()
}

/// Why [`fit_lips_explained`] found no lips.
#[derive(Clone, Debug, PartialEq)]
pub enum LipReject {
    /// Too few points, corners too close together, non-finite points, a tiny image.
    BadPoints,
    /// The current contour is taller than the mouth is wide, or very flat.
    BadBox,
    /// Too few samples inside the contour or in the skin ring.
    FewSamples,
    /// Lip and skin chroma too alike: `difference` (absolute) and `contrast` (in skin
    /// standard deviations).
    LowContrast { difference: f64, contrast: f64 },
    /// No lip colour at the mouth's centre.
    NoCentre,
    /// The lip colour spans too short a stretch between the corners.
    ShortExtent,
    /// One of the curves could not be fitted (too few edges, or on one side only).
    NoCurve { lower: bool },
    /// Too few columns with inlier edges.
    LowCoverage(f64),
    /// The curves cross: upper below lower.
    NotAMouth,
    /// The curves would move the points of one lip by amounts this different (pixels).
    Reshaped(f64),
}

/// [`fit_lips_with`], saying why when there is no fit.
pub fn fit_lips_explained<S: ColourSource + ?Sized>(
    ws: &mut MouthWorkspace,
    img: &S,
    points: &[[f64; 2]],
    layout: &MouthLayout,
    params: &LipParams,
) -> Result<LipFit, LipReject> {
    let (iw, ih) = img.dims();
    if iw < 2 || ih < 2 || params.columns < 8 {
        return Err(LipReject::BadPoints);
    }
    let frame = Frame::new(points, layout).ok_or(LipReject::BadPoints)?;
    let h = frame.half_width;
    let width = 2.0 * h;
    let grid = Grid::around(&frame, params)?;
    let step = grid.step;

    sample_colours(ws, img, &frame, &grid, params);
    let (stats, contrast) = lip_statistics(ws, &frame, &grid, params)?;
    lip_likelihood(ws, &frame, &grid, &stats);
    let extent = lip_extent(ws, &grid, width)?;
    let n_cols = boundary_edges(ws, &grid, extent, h, params)?;
    let curves = fit_lip_curves(ws, n_cols, step, params)?;
    check_makes_a_mouth(&curves, extent, h, step)?;
    let upper_range = inlier_range(&ws.up_t, &ws.up_in, h);
    let lower_range = inlier_range(&ws.lo_t, &ws.lo_in, h);
    check_shape_kept(
        points,
        layout,
        &frame,
        [(&curves.upper, upper_range), (&curves.lower, lower_range)],
        step,
        params.max_shape_change * width,
    )?;

    let LipCurves {
        upper,
        lower,
        coverage,
        residual,
    } = curves;
    let res_factor = 1.0 / (1.0 + (residual / (params.residual_scale * width)).powi(2));
    let contrast_factor = ((contrast - params.min_contrast) / params.min_contrast).clamp(0.0, 1.0);
    let quality = (coverage.min(1.0) * res_factor * contrast_factor).clamp(0.0, 1.0);
    Ok(LipFit {
        origin: frame.origin,
        axis: frame.axis,
        half_width: h,
        upper,
        lower,
        upper_range,
        lower_range,
        extent,
        step,
        quality,
        coverage,
        residual,
        contrast,
    })
}

/// The sampling grid over the mouth's box, in the mouth frame: column `j` at
/// `u = u0 + j·step`, row `i` at `v = v0 + i·step`.
#[derive(Clone, Copy)]
struct Grid {
    u0: f64,
    v0: f64,
    step: f64,
    rows: usize,
    cols: usize,
}

impl Grid {
    /// The box around the current contour, with the margins of `params`.
    fn around(frame: &Frame, params: &LipParams) -> Result<Grid, LipReject> {
        let h = frame.half_width;
        let width = 2.0 * h;
        let step = width / params.columns as f64;
        let v_top = frame.upper.min_v().min(frame.lower.min_v());
        let v_bot = frame.lower.max_v().max(frame.upper.max_v());
        let u0 = -h * (1.0 + params.margin_x);
        let v0 = v_top - params.margin_y * width;
        let cols = ((2.0 * h * (1.0 + params.margin_x)) / step).ceil() as usize + 1;
        let rows = (((v_bot - v_top) + 2.0 * params.margin_y * width) / step).ceil() as usize + 1;
        // A contour taller than the mouth is wide is no mouth to fit.
        if rows > 2 * params.columns + 8 || rows < 8 {
            return Err(LipReject::BadBox);
        }
        Ok(Grid {
            u0,
            v0,
            step,
            rows,
            cols,
        })
    }

    fn u(&self, j: usize) -> f64 {
        self.u0 + j as f64 * self.step
    }

    fn v(&self, i: usize) -> f64 {
        self.v0 + i as f64 * self.step
    }
}

/// Step 1: chroma (into `ws.lik`) and intensity (into `ws.tmp`) samples over the
/// grid, column-major.
fn sample_colours<S: ColourSource + ?Sized>(
    ws: &mut MouthWorkspace,
    img: &S,
    frame: &Frame,
    grid: &Grid,
    params: &LipParams,
) {
    let (rows, cols) = (grid.rows, grid.cols);
    let n = rows * cols;
    // No likelihood to show until step 3 has made one.
    ws.rows = 0;
    ws.cols = 0;
    ws.lik.resize(n, 0.0);
    ws.tmp.resize(n, 0.0);
    let (ax, ay) = (frame.axis[0] as f32, frame.axis[1] as f32);
    let st = grid.step as f32;
    // Above ~1.25 px a step skips pixels: average four sub-samples (a box prefilter).
    let (sub, q) = if grid.step > 1.25 {
        (true, 0.25 * st)
    } else {
        (false, 0.0)
    };
    let (ox, oy) = (frame.origin[0] as f32, frame.origin[1] as f32);
    // Down a column the position moves by one step along v.
    let down = [-st * ay, st * ax];
    let subs: &[(f32, f32)] = if sub {
        &[(-q, -q), (q, -q), (-q, q), (q, q)]
    } else {
        &[(0.0, 0.0)]
    };
    let weight = 1.0 / subs.len() as f32;
    ws.line.resize(rows, [0.0; 3]);
    for j in 0..cols {
        let u = grid.u0 as f32 + j as f32 * st;
        let v = grid.v0 as f32;
        ws.line.iter_mut().for_each(|a| *a = [0.0; 3]);
        for &(du, dv) in subs {
            let (uu, vv) = (u + du, v + dv);
            let top = [ox + uu * ax - vv * ay, oy + uu * ay + vv * ax];
            img.accumulate_line(top, down, weight, &mut ws.line);
        }
        let col = &mut ws.lik[j * rows..(j + 1) * rows];
        let ints = &mut ws.tmp[j * rows..(j + 1) * rows];
        for ((c, y_out), p) in col.iter_mut().zip(ints.iter_mut()).zip(&ws.line) {
            *c = chroma(params.measure, *p);
            *y_out = p[0] + p[1] + p[2];
        }
    }
}

/// The skin and lip chroma of one half of the mouth (above or below the mouth line).
#[derive(Clone, Copy)]
struct HalfStats {
    skin: f32,
    /// 1 / (lip − skin): the likelihood's scale.
    inv_lip_minus_skin: f32,
}

/// Step 2: statistics, separately above and below the mouth line (upper lip and
/// the skin above it, lower lip and the chin): skin from a ring outside the current
/// contour, lips from inside it, dark samples (the mouth's interior) left out.
/// Returns both halves' statistics and the lower of their contrasts.
fn lip_statistics(
    ws: &mut MouthWorkspace,
    frame: &Frame,
    grid: &Grid,
    params: &LipParams,
) -> Result<([HalfStats; 2], f64), LipReject> {
    let (rows, cols) = (grid.rows, grid.cols);
    let h = frame.half_width;
    let width = 2.0 * h;
    let gap = params.ring_gap * width;
    // Every other column and row: the medians need a few hundred samples, not all.
    let in_band = |j: usize| j.is_multiple_of(2) && grid.u(j).abs() <= 0.8 * h;
    ws.ring.clear();
    for j in (0..cols).filter(|&j| in_band(j)) {
        let u = grid.u(j);
        let (vu, vl) = (frame.upper.at(u), frame.lower.at(u));
        for i in (0..rows).step_by(2) {
            let v = grid.v(i);
            if v < vu - gap || v > vl + gap {
                ws.ring.push(ws.tmp[j * rows + i]);
            }
        }
    }
    if ws.ring.len() < 12 {
        return Err(LipReject::FewSamples);
    }
    let dark = 0.4 * quantile(&mut ws.ring, 0.5);
    let mut stats = [HalfStats {
        skin: 0.0,
        inv_lip_minus_skin: 1.0,
    }; 2];
    let mut contrast = f64::INFINITY;
    for (half, st_out) in stats.iter_mut().enumerate() {
        ws.ring.clear();
        ws.inside.clear();
        for j in (0..cols).filter(|&j| in_band(j)) {
            let u = grid.u(j);
            let (vu, vl) = (frame.upper.at(u), frame.lower.at(u));
            let mid = 0.5 * (vu + vl);
            for i in (0..rows).step_by(2) {
                let v = grid.v(i);
                let k = j * rows + i;
                let (skin_here, lip_here) = if half == 0 {
                    (v < vu - gap, v > vu && v < mid)
                } else {
                    (v > vl + gap, v >= mid && v < vl)
                };
                if skin_here {
                    ws.ring.push(ws.lik[k]);
                } else if lip_here && ws.tmp[k] >= dark {
                    ws.inside.push(ws.lik[k]);
                }
            }
        }
        if ws.inside.len() < 6 || ws.ring.len() < 8 {
            return Err(LipReject::FewSamples);
        }
        let skin = quantile(&mut ws.ring, 0.5);
        let lip = quantile(&mut ws.inside, 0.75);
        for c in ws.ring.iter_mut() {
            *c = (*c - skin).abs();
        }
        let spread = (1.4826 * quantile(&mut ws.ring, 0.5)).max(1e-3);
        let diff = (lip - skin) as f64;
        let c = diff / spread as f64;
        if !(diff >= params.min_chroma_difference && c >= params.min_contrast) {
            return Err(LipReject::LowContrast {
                difference: diff,
                contrast: c,
            });
        }
        contrast = contrast.min(c);
        *st_out = HalfStats {
            skin,
            inv_lip_minus_skin: 1.0 / (lip - skin),
        };
    }
    Ok((stats, contrast))
}

/// Step 3: the lip likelihood (each half by its own statistics), smoothed by
/// [1 2 1] along u, then along v; left in `ws.lik`.
fn lip_likelihood(ws: &mut MouthWorkspace, frame: &Frame, grid: &Grid, stats: &[HalfStats; 2]) {
    let (rows, cols) = (grid.rows, grid.cols);
    for j in 0..cols {
        let u = grid.u(j);
        let mid = 0.5 * (frame.upper.at(u) + frame.lower.at(u));
        let split = (((mid - grid.v0) / grid.step).ceil().max(0.0) as usize).min(rows);
        let col = &mut ws.lik[j * rows..(j + 1) * rows];
        for (i, c) in col.iter_mut().enumerate() {
            let s = stats[(i >= split) as usize];
            *c = ((*c - s.skin) * s.inv_lip_minus_skin).clamp(-0.5, 1.5);
        }
    }
    for j in 0..cols {
        let (jl, jr) = (j.saturating_sub(1), (j + 1).min(cols - 1));
        for i in 0..rows {
            ws.tmp[j * rows + i] =
                0.25 * (ws.lik[jl * rows + i] + 2.0 * ws.lik[j * rows + i] + ws.lik[jr * rows + i]);
        }
    }
    for j in 0..cols {
        let src = &ws.tmp[j * rows..(j + 1) * rows];
        let dst = &mut ws.lik[j * rows..(j + 1) * rows];
        for i in 0..rows {
            let (a, b) = (src[i.saturating_sub(1)], src[(i + 1).min(rows - 1)]);
            dst[i] = 0.25 * (a + 2.0 * src[i] + b);
        }
    }
    ws.rows = rows;
    ws.cols = cols;
}

/// Step 4: the corners, where the lips end along u (`[right, left]` in u), from
/// each column's maximum of the likelihood.
fn lip_extent(ws: &mut MouthWorkspace, grid: &Grid, width: f64) -> Result<[f64; 2], LipReject> {
    let (rows, cols) = (grid.rows, grid.cols);
    ws.presence.clear();
    for j in 0..cols {
        let col = &ws.lik[j * rows..(j + 1) * rows];
        ws.presence
            .push(col.iter().copied().fold(f32::NEG_INFINITY, f32::max));
    }
    let jc = ((-grid.u0) / grid.step).round() as usize;
    let jc = (jc.saturating_sub(2)..=(jc + 2).min(cols - 1))
        .find(|&j| ws.presence[j] >= 0.5)
        .ok_or(LipReject::NoCentre)?;
    let extent = [
        lip_end(&ws.presence, jc, -1, grid),
        lip_end(&ws.presence, jc, 1, grid),
    ];
    if extent[1] - extent[0] < 0.4 * width {
        return Err(LipReject::ShortExtent);
    }
    Ok(extent)
}

/// Where the lips end, walking from column `jc` in direction `dir` (±1) while the
/// presence stays at or above ½ (one column's gap allowed); u of the end.
fn lip_end(presence: &[f32], jc: usize, dir: isize, grid: &Grid) -> f64 {
    let (cols, u0, step) = (grid.cols, grid.u0, grid.step);
    let p = presence;
    let mut j = jc as isize;
    loop {
        let n1 = j + dir;
        let n2 = j + 2 * dir;
        let ok = |k: isize| k >= 0 && (k as usize) < cols && p[k as usize] >= 0.5;
        if ok(n1) {
            j = n1;
        } else if ok(n2) {
            j = n2;
        } else {
            break;
        }
    }
    // The thin wedge at a corner is blurred by the sampling and the smoothing:
    // its peak falls below ½ before the wedge ends, so the end is taken where
    // the peak falls through ¼ (at most two columns further).
    const END: f32 = 0.25;
    for _ in 0..2 {
        let k = j + dir;
        if k >= 0 && (k as usize) < cols && p[k as usize] >= END {
            j = k;
        } else {
            break;
        }
    }
    let u_j = u0 + j as f64 * step;
    let nx = j + dir;
    if nx < 0 || nx as usize >= cols {
        return u_j; // the lips reach the box's edge
    }
    let (a, b) = (p[j as usize], p[nx as usize]);
    if a < END || b >= END {
        return u_j;
    }
    u_j + dir as f64 * step * ((a - END) / (a - b).max(1e-6)).clamp(0.0, 1.0) as f64
}

/// Step 5: the upper and lower boundary in each column between the corners, as
/// `(t, v)` edges in `ws.up_*` and `ws.lo_*`. Returns the number of columns looked at.
fn boundary_edges(
    ws: &mut MouthWorkspace,
    grid: &Grid,
    extent: [f64; 2],
    h: f64,
    params: &LipParams,
) -> Result<usize, LipReject> {
    let (rows, cols, v0, step) = (grid.rows, grid.cols, grid.v0, grid.step);
    ws.up_t.clear();
    ws.up_v.clear();
    ws.lo_t.clear();
    ws.lo_v.clear();
    let min_edge = params.min_edge as f32;
    let mut n_cols = 0usize;
    for j in 0..cols {
        let u = grid.u(j);
        if u <= extent[0] || u >= extent[1] {
            continue;
        }
        n_cols += 1;
        let col = &ws.lik[j * rows..(j + 1) * rows];
        let up = first_rise(col, false, min_edge);
        let lo = first_rise(col, true, min_edge).map(|r| (rows - 1) as f64 - r);
        let t = u / h;
        match (up, lo) {
            (Some(a), Some(b)) if b > a + 0.5 => {
                ws.up_t.push(t);
                ws.up_v.push(v0 + a * step);
                ws.lo_t.push(t);
                ws.lo_v.push(v0 + b * step);
            }
            (Some(a), None) => {
                ws.up_t.push(t);
                ws.up_v.push(v0 + a * step);
            }
            (None, Some(b)) => {
                ws.lo_t.push(t);
                ws.lo_v.push(v0 + b * step);
            }
            _ => {}
        }
    }
    if n_cols < 6 {
        return Err(LipReject::ShortExtent);
    }
    Ok(n_cols)
}

/// The two fitted lip boundaries and how well the edges support them.
struct LipCurves {
    upper: [f64; 5],
    lower: [f64; 5],
    /// Inlier edges over two per column looked at.
    coverage: f64,
    /// RMS distance of the inlier edges from their curve (pixels).
    residual: f64,
}

/// Step 6: robust quartics through the edges of step 5 (inliers marked in
/// `ws.up_in`, `ws.lo_in`).
fn fit_lip_curves(
    ws: &mut MouthWorkspace,
    n_cols: usize,
    step: f64,
    params: &LipParams,
) -> Result<LipCurves, LipReject> {
    let floor = params.outlier_steps * step;
    let (upper, up_n, up_ss) =
        robust_quartic(&ws.up_t, &ws.up_v, &mut ws.up_in, &mut ws.resid, floor)
            .ok_or(LipReject::NoCurve { lower: false })?;
    let (lower, lo_n, lo_ss) =
        robust_quartic(&ws.lo_t, &ws.lo_v, &mut ws.lo_in, &mut ws.resid, floor)
            .ok_or(LipReject::NoCurve { lower: true })?;
    let coverage = (up_n + lo_n) as f64 / (2 * n_cols) as f64;
    let residual = ((up_ss + lo_ss) / (up_n + lo_n) as f64).sqrt();
    if coverage < params.min_coverage {
        return Err(LipReject::LowCoverage(coverage));
    }
    Ok(LipCurves {
        upper,
        lower,
        coverage,
        residual,
    })
}

/// The curves must make a mouth: upper above lower between the corners.
fn check_makes_a_mouth(
    curves: &LipCurves,
    extent: [f64; 2],
    h: f64,
    step: f64,
) -> Result<(), LipReject> {
    let (upper, lower) = (&curves.upper, &curves.lower);
    for k in 0..=8 {
        let t = (extent[0] + (extent[1] - extent[0]) * (0.1 + 0.8 * k as f64 / 8.0)) / h;
        if poly(lower, t) < poly(upper, t) - step {
            return Err(LipReject::NotAMouth);
        }
    }
    if poly(lower, 0.0) - poly(upper, 0.0) < step {
        return Err(LipReject::NotAMouth);
    }
    Ok(())
}

/// The u range where a curve has inlier edges: beyond, the quartic is an
/// extrapolation.
fn inlier_range(t: &[f64], inliers: &[bool], h: f64) -> [f64; 2] {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for (x, _) in t.iter().zip(inliers).filter(|(_, &b)| b) {
        lo = lo.min(*x * h);
        hi = hi.max(*x * h);
    }
    [lo, hi]
}

/// The curves may move the contour but not reshape it wildly: the points of each
/// lip must move by similar amounts (a tracker's error is mostly a shift), within
/// `limit` pixels of each other.
fn check_shape_kept(
    points: &[[f64; 2]],
    layout: &MouthLayout,
    frame: &Frame,
    curves: [(&[f64; 5], [f64; 2]); 2],
    step: f64,
    limit: f64,
) -> Result<(), LipReject> {
    let h = frame.half_width;
    for (ids, (a, r)) in [&layout.upper, &layout.lower].into_iter().zip(curves) {
        let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
        for &i in ids.iter() {
            let (dx, dy) = (
                points[i][0] - frame.origin[0],
                points[i][1] - frame.origin[1],
            );
            let (u, v) = (
                dx * frame.axis[0] + dy * frame.axis[1],
                -dx * frame.axis[1] + dy * frame.axis[0],
            );
            if u < r[0] - step || u > r[1] + step {
                continue;
            }
            let d = poly(a, u.clamp(r[0], r[1]) / h) - v;
            lo = lo.min(d);
            hi = hi.max(d);
        }
        if hi - lo > limit {
            return Err(LipReject::Reshaped(hi - lo));
        }
    }
    Ok(())
}

/// Position (in samples, fractional) of the first persistent rise of `col` through ½,
/// scanning from the start (or from the end, `reverse`, the position then counted
/// from the end); None when the column starts inside the lips or has no clear edge.
/// Persistent: the two samples after the crossing stay at or above ½; clear: the
/// likelihood rises by `min_edge` from two samples before to three after (a
/// soft edge over five samples still counts).
fn first_rise(col: &[f32], reverse: bool, min_edge: f32) -> Option<f64> {
    let n = col.len();
    if n < 2 {
        return None;
    }
    let at = |k: usize| col[if reverse { n - 1 - k } else { k }];
    if at(0) >= 0.5 {
        return None;
    }
    for i in 0..n - 1 {
        let (c, next) = (at(i), at(i + 1));
        if c < 0.5 && next >= 0.5 {
            let a2 = at((i + 2).min(n - 1));
            let after = at((i + 3).min(n - 1)).max(a2);
            let before = at(i.saturating_sub(2)).min(c);
            if a2 >= 0.5 && after - before >= min_edge {
                return Some(i as f64 + ((0.5 - c) / (next - c)) as f64);
            }
        }
    }
    None
}

/// Least-squares quartic `v(t)` with outlier rejection; returns the coefficients,
/// the inlier count and the inliers' sum of squared residuals.
fn robust_quartic(
    t: &[f64],
    v: &[f64],
    inl: &mut Vec<bool>,
    resid: &mut Vec<f64>,
    floor: f64,
) -> Option<([f64; 5], usize, f64)> {
    let n = t.len();
    if n < 6 {
        return None;
    }
    // Both sides of the mouth must be seen, or the quartic is an extrapolation.
    if !(t.iter().any(|&x| x < -0.3) && t.iter().any(|&x| x > 0.3)) {
        return None;
    }
    inl.clear();
    inl.resize(n, true);
    let mut a = solve_quartic(t, v, inl)?;
    for _ in 0..3 {
        resid.clear();
        resid.extend(t.iter().zip(v).map(|(&x, &y)| (y - poly(&a, x)).abs()));
        // The robust scale from the median absolute residual of all edges.
        let k = (n - 1) / 2;
        let sigma = 1.4826 * *resid.select_nth_unstable_by(k, |a, b| a.total_cmp(b)).1;
        let thr = (3.0 * sigma).max(floor);
        let mut changed = false;
        for i in 0..n {
            let r = (v[i] - poly(&a, t[i])).abs();
            let ok = r <= thr;
            changed |= ok != inl[i];
            inl[i] = ok;
        }
        let k = inl.iter().filter(|&&b| b).count();
        if k < 6 {
            return None;
        }
        a = solve_quartic(t, v, inl)?;
        if !changed {
            break;
        }
    }
    let (mut k, mut ss) = (0usize, 0.0);
    for i in 0..n {
        if inl[i] {
            k += 1;
            ss += (v[i] - poly(&a, t[i])).powi(2);
        }
    }
    Some((a, k, ss))
}

/// Weighted (0/1) least squares quartic by the normal equations, with the abscissae
/// in [−1.5, 1.5] (well conditioned in f64); a tiny ridge keeps a near-degenerate
/// set solvable.
fn solve_quartic(t: &[f64], v: &[f64], inl: &[bool]) -> Option<[f64; 5]> {
    let mut m = [[0.0f64; 6]; 5];
    let mut pw = [0.0f64; 9];
    let mut rhs = [0.0f64; 5];
    for i in 0..t.len() {
        if !inl[i] {
            continue;
        }
        let mut p = 1.0;
        for k in 0..9 {
            pw[k] += p;
            if k < 5 {
                rhs[k] += p * v[i];
            }
            p *= t[i];
        }
    }
    for r in 0..5 {
        m[r][..5].copy_from_slice(&pw[r..r + 5]);
        m[r][r] += 1e-9 * pw[0];
        m[r][5] = rhs[r];
    }
    // Gaussian elimination with partial pivoting.
    for c in 0..5 {
        let piv = (c..5).max_by(|&a, &b| m[a][c].abs().total_cmp(&m[b][c].abs()))?;
        if m[piv][c].abs() < 1e-12 {
            return None;
        }
        m.swap(c, piv);
        for r in 0..5 {
            if r != c {
                let f = m[r][c] / m[c][c];
                for k in c..6 {
                    m[r][k] -= f * m[c][k];
                }
            }
        }
    }
    let mut a = [0.0; 5];
    for k in 0..5 {
        a[k] = m[k][5] / m[k][k];
        if !a[k].is_finite() {
            return None;
        }
    }
    Some(a)
}

// ---------------------------------------------------------------------- adjusting

/// Moves the mouth points onto a fit, blended by `weight` in [0, 1] (0: unchanged,
/// 1: exactly onto the curves; the tracker passes the fit's quality):
///
/// * each outer upper-lip point vertically (in the mouth frame) onto the upper
///   quartic at its `u`, each lower-lip point onto the lower one; points beyond the
///   curves' ends are left alone;
/// * the corners to the curves' ends: `u` where the lip colour ends, `v` midway
///   between the two curves there;
/// * the inner-lip points by the vertical displacement the outer boundary on their
///   side gets at their `u` (the inner corners by the mean of both). The inner lip
///   line is not seen in colour (it borders teeth, tongue or the other lip, whose
///   chroma varies), but lips keep their thickness: when the outer boundary moves,
///   the inner one moves with it. Their relative position between the curves would
///   instead stretch the lips as the mouth opens.
pub fn adjust_mouth(points: &mut [[f64; 2]], fit: &LipFit, layout: &MouthLayout, weight: f64) {
    let w = if weight.is_finite() {
        weight.clamp(0.0, 1.0)
    } else {
        0.0
    };
    if w == 0.0 || layout.min_points() > points.len() {
        return;
    }
    // Old outer contour, in the fit's frame (before anything moves).
    let (mut old_up, mut old_lo) = (Polyline::new(), Polyline::new());
    let (cr, cl) = (
        fit.to_mouth(points[layout.right_corner]),
        fit.to_mouth(points[layout.left_corner]),
    );
    for (poly, ids) in [(&mut old_up, &layout.upper), (&mut old_lo, &layout.lower)] {
        poly.push(cr);
        poly.push(cl);
        for &i in ids.iter() {
            poly.push(fit.to_mouth(points[i]));
        }
        poly.sort();
    }
    let tol = 2.0 * fit.step;
    let within = |u: f64, r: [f64; 2]| u >= r[0] - tol && u <= r[1] + tol;
    let move_to = |p: &mut [f64; 2], q: [f64; 2]| {
        let t = fit.to_image(q);
        p[0] += w * (t[0] - p[0]);
        p[1] += w * (t[1] - p[1]);
    };
    for &i in &layout.upper {
        let q = fit.to_mouth(points[i]);
        if within(q[0], fit.upper_range) {
            move_to(&mut points[i], [q[0], fit.upper_at(q[0])]);
        }
    }
    for &i in &layout.lower {
        let q = fit.to_mouth(points[i]);
        if within(q[0], fit.lower_range) {
            move_to(&mut points[i], [q[0], fit.lower_at(q[0])]);
        }
    }
    for (side, i) in [(0, layout.right_corner), (1, layout.left_corner)] {
        let u = fit.extent[side];
        move_to(
            &mut points[i],
            [u, 0.5 * (fit.upper_at(u) + fit.lower_at(u))],
        );
    }
    let du = |u: f64| fit.upper_at(u) - old_up.at(u);
    let dl = |u: f64| fit.lower_at(u) - old_lo.at(u);
    let shift = |p: &mut [f64; 2], dv: f64| {
        let q = fit.to_mouth(*p);
        *p = fit.to_image([q[0], q[1] + w * dv]);
    };
    for &i in &layout.inner_upper {
        let u = fit.to_mouth(points[i])[0];
        shift(&mut points[i], du(u));
    }
    for &i in &layout.inner_lower {
        let u = fit.to_mouth(points[i])[0];
        shift(&mut points[i], dl(u));
    }
    for &i in &layout.inner_corners {
        let u = fit.to_mouth(points[i])[0];
        shift(&mut points[i], 0.5 * (du(u) + dl(u)));
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn layouts_of_the_builtin_schemes() {
        let p = MouthLayout::from_scheme(&Scheme::paper38()).expect("paper38 has a mouth");
        let s = Scheme::paper38();
        assert_eq!(p.right_corner, s.index_of("mouth_r_corner").unwrap());
        assert_eq!(p.left_corner, s.index_of("mouth_l_corner").unwrap());
        assert_eq!(
            (
                p.upper.len(),
                p.lower.len(),
                p.inner_upper.len(),
                p.inner_lower.len()
            ),
            (3, 3, 1, 1)
        );
        let i = MouthLayout::from_scheme(&Scheme::ibug68()).expect("ibug68 has a mouth");
        assert_eq!((i.right_corner, i.left_corner), (48, 54));
        assert_eq!(i.upper, vec![49, 50, 51, 52, 53]);
        assert_eq!(i.lower, vec![55, 56, 57, 58, 59]);
        assert_eq!(i.inner_upper, vec![61, 62, 63]);
        assert_eq!(i.inner_lower, vec![65, 66, 67]);
        assert_eq!(i.inner_corners, vec![60, 64]);
        assert_eq!(i.min_points(), 68);
    }

    #[test]
    fn a_scheme_without_mouth_has_no_layout() {
        let mut s = Scheme::paper38();
        s.points.retain(|p| p.group != "mouth");
        assert_eq!(MouthLayout::from_scheme(&s), None);
        let mut s = Scheme::ibug68();
        s.points.truncate(50);
        assert_eq!(MouthLayout::from_scheme(&s), None);
    }

    #[test]
    fn quartic_fit_recovers_a_quartic_and_rejects_outliers() {
        let a = [3.0, -0.5, 2.0, 0.3, -1.2];
        let t: Vec<f64> = (0..30).map(|i| -1.0 + 2.0 * i as f64 / 29.0).collect();
        let mut v: Vec<f64> = t.iter().map(|&x| poly(&a, x)).collect();
        v[4] += 9.0;
        v[17] -= 6.0;
        let (mut inl, mut res) = (vec![], vec![]);
        let (b, n, ss) = robust_quartic(&t, &v, &mut inl, &mut res, 0.1).unwrap();
        assert_eq!(n, 28);
        assert!(!inl[4] && !inl[17]);
        assert!(ss < 1e-12);
        for k in 0..5 {
            assert!((a[k] - b[k]).abs() < 1e-6, "{a:?} vs {b:?}");
        }
        // One side only: no fit.
        let t1: Vec<f64> = (0..10).map(|i| 0.1 * i as f64).collect();
        assert!(robust_quartic(&t1, &t1, &mut inl, &mut res, 0.1).is_none());
    }

    #[test]
    fn first_rise_finds_the_sub_sample_crossing() {
        let col = [0.0f32, 0.0, 0.1, 0.3, 0.7, 1.0, 1.0, 1.0, 0.0];
        let r = first_rise(&col, false, 0.5).unwrap();
        assert!((r - 3.5).abs() < 1e-9, "{r}");
        // From the end: the last sample is already below, the crossing is 8 → 7.
        let r = first_rise(&col, true, 0.5).unwrap();
        assert!((r - 0.5).abs() < 1e-9, "{r}");
        // A one-sample blip is skipped.
        let col = [0.0f32, 0.9, 0.0, 0.0, 1.0, 1.0, 1.0];
        let r = first_rise(&col, false, 0.5).unwrap();
        assert!((r - 3.5).abs() < 1e-9, "{r}");
        // A weak step is no edge.
        assert!(first_rise(&[0.3f32, 0.3, 0.4, 0.55, 0.6, 0.6, 0.6], false, 0.5).is_none());
        // Starting inside: none.
        assert!(first_rise(&[0.9f32, 1.0, 1.0], false, 0.5).is_none());
    }
}
