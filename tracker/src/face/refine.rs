//! The fit's appearance refinement: the mapped points looked at again in the
//! image. The map turns the face mesh into iBUG points by weights shared by
//! every face, so where a person's jaw or brows lie differently from the mesh's
//! idea of them, it cannot know. This looks: gradient histograms (HOG-like)
//! around each mapped point, in a canonical frame (the frame is aligned to the
//! training faces' mean points), and a linear regression learnt from many
//! people (`modeler fit-map --refine`) turns them into the points' correction.
//!
//! The features are computed here only; the modeler learns from the features
//! `tracker fit --features-out` writes, so training and use see the same numbers.

use mimic_formats::Refinement;

use super::crop::warp_to_tensor;
use crate::align::{align, Similarity};
use crate::pipeline::FrameView;

/// The feature layout `tracker fit --features-out` uses for a map that has no
/// refinement yet: a 32-pixel square around each point (the canonical eye
/// distance is 50), 4×4 cells of 8, 9 orientations.
pub const DEFAULT_PATCH: usize = 16;
pub const DEFAULT_CELL: usize = 8;
pub const DEFAULT_BINS: usize = 9;

/// Added under the square roots of the normalisation (no division by zero on a
/// flat patch).
const EPS: f64 = 1e-6;
/// L2-Hys: histogram values are clipped here after the first normalisation.
const CLIP: f64 = 0.2;
/// A patch whose mean gradient magnitude is below this (grey levels 0–255 per
/// pixel) is blank: far under any texture a camera sees, far over rounding.
const BLANK: f32 = 1e-3;

/// What a refinement looks at for one face: its features and the frame.
#[derive(Clone, Debug)]
pub struct Features {
    /// D values: for each point, its cells (row by row), each cell's bins.
    pub values: Vec<f32>,
    /// The mapped points in the canonical frame.
    pub points: Vec<[f64; 2]>,
    /// Canonical → frame pixels.
    pub to_frame: Similarity,
    /// Per point: whether its patch holds any gradient. A patch without any (a
    /// flat cover over the face, a clipped highlight) says nothing of where the
    /// point is, and the correction does not read it.
    pub textured: Vec<bool>,
}

/// Where and how the features are taken: the canonical frame (the training
/// faces' mean points) and the histograms' layout.
#[derive(Clone, Debug)]
pub struct FeatureFrame {
    mean: Vec<[f64; 2]>,
    patch: usize,
    cell: usize,
    bins: usize,
    /// Side of the canonical canvas, pixels (holds every mean point with its patch).
    side: usize,
}

impl FeatureFrame {
    /// `mean`: n points, canonical pixels; the layout as a map's `refine_*`.
    pub fn new(
        mean: Vec<[f64; 2]>,
        patch: usize,
        cell: usize,
        bins: usize,
    ) -> Result<FeatureFrame, String> {
        if patch == 0 || cell == 0 || bins == 0 || !(2 * patch).is_multiple_of(cell) {
            return Err(format!(
                "feature layout patch {patch}, cell {cell}, bins {bins}: the cell must divide 2·patch"
            ));
        }
        let far = mean
            .iter()
            .flatten()
            .fold(0.0f64, |m, &v| m.max(v))
            .max(0.0);
        let side = (far.ceil() as usize + patch + 2).max(2 * patch + 3);
        Ok(FeatureFrame {
            mean,
            patch,
            cell,
            bins,
            side,
        })
    }

    /// The layout of the features: patch half side, cell side, bins.
    pub fn layout(&self) -> (usize, usize, usize) {
        (self.patch, self.cell, self.bins)
    }

    /// Feature values per point.
    fn per_point(&self) -> usize {
        let c = 2 * self.patch / self.cell;
        c * c * self.bins
    }

    /// The features around `points` (frame pixels, the map's n points).
    pub fn features(&self, frame: &FrameView, points: &[[f64; 2]]) -> Option<Features> {
        if points.len() != self.mean.len() {
            return None;
        }
        let to_canon = align(points, &self.mean).ok()?;
        let to_frame = to_canon.inverse();
        let side = self.side;
        let rgb = warp_to_tensor(frame, &to_frame.into(), side, 1.0, 0.0);
        let plane = side * side;
        let grey: Vec<f32> = (0..plane)
            .map(|i| (rgb[i] + rgb[plane + i] + rgb[2 * plane + i]) / 3.0)
            .collect();
        let canon = to_canon.apply_all(points);
        let per = self.per_point();
        let grads = Gradients::of(&grey, side, self.bins);
        let mut values = vec![0.0f32; per * points.len()];
        let textured = canon
            .iter()
            .zip(values.chunks_exact_mut(per))
            .map(|(p, out)| self.histograms(&grads, *p, out))
            .collect();
        Some(Features {
            values,
            points: canon,
            to_frame,
            textured,
        })
    }

    /// One point's cells of orientation histograms, L2-Hys normalised, into
    /// `out`. The patch (side 2·patch) sits at the rounded point, kept one pixel
    /// inside the canvas so that every central difference is inside too.
    /// Whether the patch holds any gradient (else, blank, `out` is all zeros).
    fn histograms(&self, g: &Gradients, p: [f64; 2], out: &mut [f32]) -> bool {
        let (side, half) = (self.side, self.patch as isize);
        let lo = half + 1;
        let hi = side as isize - half - 1;
        let centre = |v: f64| (v.round() as isize).clamp(lo, hi.max(lo));
        let (cx, cy) = (centre(p[0]), centre(p[1]));
        let cells = 2 * self.patch / self.cell;
        let bins = self.bins;
        let mut h = vec![0.0f32; out.len()];
        for dy in 0..2 * self.patch {
            let row = (cy - half) as usize + dy;
            let cell_row = (dy / self.cell) * cells;
            for dx in 0..2 * self.patch {
                let i = row * side + (cx - half) as usize + dx;
                let mag = g.mag[i];
                if mag == 0.0 {
                    continue;
                }
                let b0 = g.bin[i] as usize;
                let b1 = (b0 + 1) % bins;
                let cell = cell_row + dx / self.cell;
                h[cell * bins + b0] += mag * (1.0 - g.frac[i]);
                h[cell * bins + b1] += mag * g.frac[i];
            }
        }
        // Blank up to rounding (a flat cover, warped, differs by ~1e-5 pixel to pixel).
        let total: f32 = h.iter().sum();
        if total < BLANK * (4 * self.patch * self.patch) as f32 {
            out.fill(0.0);
            return false;
        }
        let norm = |h: &[f32]| (h.iter().map(|&v| v as f64 * v as f64).sum::<f64>() + EPS).sqrt();
        let n = norm(&h);
        for v in h.iter_mut() {
            *v = (*v as f64 / n).min(CLIP) as f32;
        }
        let n = norm(&h);
        for (o, v) in out.iter_mut().zip(&h) {
            *o = (*v as f64 / n) as f32;
        }
        true
    }
}

/// The refinement of a landmark map, ready to use: its feature frame and the
/// regression from the features to the points' correction.
#[derive(Clone, Debug)]
pub struct Refiner {
    frame: FeatureFrame,
    feature_mean: Vec<f64>,
    /// D rows of 2n, float32 as the file stores them: half the memory to
    /// stream through per fit.
    weights: Vec<f32>,
    bias: Vec<f64>,
}

impl Refiner {
    /// The refinement in a map's canonical frame (`mean`: n points).
    pub fn new(mean: Vec<[f64; 2]>, r: Refinement) -> Result<Refiner, String> {
        let n = mean.len();
        let frame = FeatureFrame::new(mean, r.patch, r.cell, r.bins)?;
        let d = n * frame.per_point();
        if r.feature_mean.len() != d || r.weights.len() != d * 2 * n || r.bias.len() != 2 * n {
            return Err(format!(
                "the refinement's arrays do not fit {n} points of {} features",
                frame.per_point()
            ));
        }
        Ok(Refiner {
            frame,
            feature_mean: r.feature_mean,
            weights: r.weights.iter().map(|&w| w as f32).collect(),
            bias: r.bias,
        })
    }

    /// Where and how it takes its features.
    pub fn frame(&self) -> &FeatureFrame {
        &self.frame
    }

    /// `points` corrected: canonical points + (features − mean) · weights + bias,
    /// back in frame pixels. `None` where the points cannot be aligned.
    pub fn refine(&self, frame: &FrameView, points: &[[f64; 2]]) -> Option<Vec<[f64; 2]>> {
        let f = self.frame.features(frame, points)?;
        let cols = self.bias.len();
        let per = self.frame.per_point();
        let mut acc = vec![0.0f32; cols];
        for (k, _) in f.textured.iter().enumerate().filter(|(_, t)| **t) {
            let block = k * per..(k + 1) * per;
            for ((&v, &m), row) in f.values[block.clone()]
                .iter()
                .zip(&self.feature_mean[block.clone()])
                .zip(self.weights[block.start * cols..block.end * cols].chunks_exact(cols))
            {
                let d = (v as f64 - m) as f32;
                for (o, &w) in acc.iter_mut().zip(row) {
                    *o += d * w;
                }
            }
        }
        // A blank point keeps the map's place: nothing in the image says where it is.
        Some(
            f.points
                .iter()
                .zip(points)
                .zip(&f.textured)
                .zip(acc.chunks_exact(2).zip(self.bias.chunks_exact(2)))
                .map(|(((p, &mapped), &seen), (a, b))| {
                    if seen {
                        f.to_frame
                            .apply([p[0] + b[0] + a[0] as f64, p[1] + b[1] + a[1] as f64])
                    } else {
                        mapped
                    }
                })
                .collect(),
        )
    }
}

/// Every canvas pixel's gradient as the histograms take it: its magnitude, the
/// lower of its two orientation bins, and the share of the upper one. Computed
/// once per face (the points' patches overlap).
struct Gradients {
    mag: Vec<f32>,
    bin: Vec<u16>,
    frac: Vec<f32>,
}

impl Gradients {
    fn of(grey: &[f32], side: usize, bins: usize) -> Gradients {
        let mut g = Gradients {
            mag: vec![0.0; side * side],
            bin: vec![0; side * side],
            frac: vec![0.0; side * side],
        };
        let per_radian = bins as f32 / std::f32::consts::PI;
        for y in 1..side.saturating_sub(1) {
            for x in 1..side - 1 {
                let i = y * side + x;
                let gx = grey[i + 1] - grey[i - 1];
                let gy = grey[i + side] - grey[i - side];
                let mag = (gx * gx + gy * gy).sqrt();
                if mag == 0.0 {
                    continue;
                }
                let mut theta = gy.atan2(gx);
                if theta < 0.0 {
                    theta += std::f32::consts::PI;
                }
                let b = theta * per_radian - 0.5;
                let b0 = b.floor();
                g.mag[i] = mag;
                g.frac[i] = b - b0;
                g.bin[i] = (b0 as i32).rem_euclid(bins as i32) as u16;
            }
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::image::GrayImage;

    fn refinement(n: usize, weights: f64) -> Refinement {
        let (patch, cell, bins) = (4, 4, 4);
        let d = n * 4 * bins;
        Refinement {
            patch,
            cell,
            bins,
            feature_mean: vec![0.0; d],
            weights: vec![weights; d * 2 * n],
            bias: (0..2 * n)
                .map(|i| if i % 2 == 0 { 1.0 } else { -0.5 })
                .collect(),
        }
    }

    fn square(n: usize) -> Vec<[f64; 2]> {
        (0..n)
            .map(|i| {
                let t = i as f64 / n as f64 * std::f64::consts::TAU;
                [30.0 + 15.0 * t.cos(), 30.0 + 15.0 * t.sin()]
            })
            .collect()
    }

    #[test]
    fn an_edge_fills_the_bin_of_its_gradient() {
        // A vertical edge: the gradient points along x, orientation 0, which
        // the first and last of 4 bins (centres π/8 and 7π/8) share equally.
        let side = 20;
        let grey: Vec<f32> = (0..side * side)
            .map(|i| if i % side < 10 { 0.0 } else { 200.0 })
            .collect();
        let f = FeatureFrame::new(vec![[14.0, 14.0]], 4, 4, 4).unwrap();
        assert_eq!(f.side, side);
        let mut out = vec![0.0f32; f.per_point()];
        assert!(f.histograms(&Gradients::of(&grey, side, 4), [10.0, 10.0], &mut out));
        for cell in out.chunks_exact(4) {
            assert!((cell[0] - cell[3]).abs() < 1e-6, "{cell:?}");
            assert_eq!((cell[1], cell[2]), (0.0, 0.0));
        }
        let sum: f32 = out.iter().map(|v| v * v).sum();
        assert!((sum - 1.0).abs() < 1e-3, "unit length: {sum}");
    }

    #[test]
    fn the_correction_is_in_the_canonical_frame_and_follows_the_face() {
        // Zero weights: the correction is the bias, (1, −0.5) canonical pixels,
        // which a face twice as large sees twice as large in the frame.
        let n = 6;
        let mean = square(n);
        let refiner = Refiner::new(mean.clone(), refinement(n, 0.0)).unwrap();
        let img = GrayImage::from_fn(120, 120, |x, y| ((x * 7 + y * 3) % 50) as f32);
        let frame = FrameView::Gray(&img);
        let big: Vec<[f64; 2]> = mean
            .iter()
            .map(|p| [2.0 * p[0] + 5.0, 2.0 * p[1]])
            .collect();
        let out = refiner.refine(&frame, &big).unwrap();
        for (a, b) in big.iter().zip(&out) {
            assert!((b[0] - a[0] - 2.0).abs() < 1e-9 && (b[1] - a[1] + 1.0).abs() < 1e-9);
        }
        // Features depend on the image: a weight moves the points with them.
        let refiner = Refiner::new(mean, refinement(n, 0.01)).unwrap();
        let f = refiner.frame().features(&frame, &big).unwrap();
        assert!(f.values.iter().any(|&v| v > 0.0));
        let moved = refiner.refine(&frame, &big).unwrap();
        assert!(moved
            .iter()
            .zip(&out)
            .any(|(a, b)| (a[0] - b[0]).abs() > 1e-6));
        assert!(refiner.refine(&frame, &big[..5]).is_none());
    }

    #[test]
    fn a_blank_patch_is_not_read_and_its_point_keeps_the_maps_place() {
        // A flat image (a cover over the whole face): every patch is blank, so
        // the points keep the map's place, weights, mean and bias whatever.
        let n = 6;
        let mean = square(n);
        // (A mean other than 0: blank features read as such would move the points.)
        let mut r = refinement(n, 0.01);
        r.feature_mean.iter_mut().for_each(|m| *m = 0.1);
        let refiner = Refiner::new(mean.clone(), r).unwrap();
        let flat = GrayImage::from_fn(120, 120, |_, _| 90.0);
        let frame = FrameView::Gray(&flat);
        let f = refiner.frame().features(&frame, &mean).unwrap();
        assert!(f.textured.iter().all(|t| !t));
        assert!(f.values.iter().all(|&v| v == 0.0));
        let out = refiner.refine(&frame, &mean).unwrap();
        for (a, b) in mean.iter().zip(&out) {
            assert!((b[0] - a[0]).abs() < 1e-9 && (b[1] - a[1]).abs() < 1e-9);
        }
        // The same weights on a textured image move the points.
        let img = GrayImage::from_fn(120, 120, |x, y| ((x * 7 + y * 3) % 50) as f32);
        let frame = FrameView::Gray(&img);
        assert!(refiner
            .frame()
            .features(&frame, &mean)
            .unwrap()
            .textured
            .iter()
            .all(|t| *t));
        let moved = refiner.refine(&frame, &mean).unwrap();
        assert!(mean
            .iter()
            .zip(&moved)
            .any(|(a, b)| (b[0] - a[0] - 1.0).abs() > 1e-6));
    }
}
