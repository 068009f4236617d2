//! Finding the face with the enrolled jets alone: at the start (no `--init`) and
//! after the face was lost (out of view, covered).
//!
//! The frame is resampled at a range of scales so that a face of each candidate
//! size gets the enrollment's size; at each scale the jets of a few distinctive
//! *probe* points (spread over the face by farthest-point sampling) are compared
//! with the enrolled ones on a coarse lattice of face positions, and the best
//! positions are refined by a local climb. The best score over all scales wins
//! if it is good enough. No separate face detector: the enrollment is the model.

use std::collections::HashMap;

use super::{Reference, TrackerParams};
use crate::align::Similarity;
use crate::gabor::{GaborParams, JetTransform};
use crate::image::{GrayImage, SimilarityTransform};

/// Most pixels of a resampled frame; larger scales are skipped (their faces
/// would be tiny in the input anyway).
const MAX_SCALED_PIXELS: usize = 640 * 512;

pub struct Detector {
    /// Probe point indices into the scheme.
    probes: Vec<usize>,
    /// Per probe, per view: the enrolled jet's amplitudes, unit norm. Detection
    /// compares amplitudes only (Wiskott's magnitude similarity): unlike eq. 5 it
    /// varies slowly with position, so a coarse lattice cannot step over the face.
    amplitudes: Vec<Vec<[f32; 24]>>,
    /// Probe offsets from the reference shape's centroid, normalised pixels.
    offsets: Vec<[f32; 2]>,
    /// Half-extent of the reference shape around its centroid.
    extent: [f32; 2],
    /// Reference RMS radius (normalised pixels).
    rms_radius: f64,
    transforms: HashMap<(usize, usize), JetTransform>,
    scaled: GrayImage,
}

/// Farthest-point sampling: `k` indices of `shape` that spread over it.
fn spread_points(shape: &[[f64; 2]], k: usize) -> Vec<usize> {
    let n = shape.len();
    let c = centroid(shape);
    // Start with the point nearest the centre (the nose, usually), then always the
    // point farthest from all chosen.
    let first = (0..n)
        .min_by(|&a, &b| dist2(shape[a], c).total_cmp(&dist2(shape[b], c)))
        .unwrap_or(0);
    let mut chosen = vec![first];
    let mut d: Vec<f64> = shape.iter().map(|p| dist2(*p, shape[first])).collect();
    while chosen.len() < k.min(n) {
        let next = (0..n).max_by(|&a, &b| d[a].total_cmp(&d[b])).unwrap_or(0);
        if d[next] <= 0.0 {
            break;
        }
        chosen.push(next);
        for i in 0..n {
            d[i] = d[i].min(dist2(shape[i], shape[next]));
        }
    }
    chosen
}

fn unit_amplitudes(j: &crate::jet::Jet) -> [f32; 24] {
    let mut a = j.amplitudes();
    let n = a.iter().map(|v| v * v).sum::<f32>().sqrt();
    if n > 0.0 {
        a.iter_mut().for_each(|v| *v /= n);
    }
    a
}

fn centroid(shape: &[[f64; 2]]) -> [f64; 2] {
    let n = shape.len().max(1) as f64;
    [
        shape.iter().map(|p| p[0]).sum::<f64>() / n,
        shape.iter().map(|p| p[1]).sum::<f64>() / n,
    ]
}

fn dist2(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2)
}

impl Detector {
    pub fn new(reference: &Reference, params: &TrackerParams) -> Detector {
        let probes = spread_points(&reference.shape, 14);
        let c = centroid(&reference.shape);
        let offsets = probes
            .iter()
            .map(|&i| {
                [
                    (reference.shape[i][0] - c[0]) as f32,
                    (reference.shape[i][1] - c[1]) as f32,
                ]
            })
            .collect();
        let ex = reference
            .shape
            .iter()
            .map(|p| (p[0] - c[0]).abs())
            .fold(0.0, f64::max) as f32;
        let ey = reference
            .shape
            .iter()
            .map(|p| (p[1] - c[1]).abs())
            .fold(0.0, f64::max) as f32;
        let amplitudes = probes
            .iter()
            .map(|&i| reference.raw[i].iter().map(unit_amplitudes).collect())
            .collect();
        Detector {
            amplitudes,
            probes,
            offsets,
            extent: [ex, ey],
            rms_radius: params.rms_radius,
            transforms: HashMap::new(),
            scaled: GrayImage::new(1, 1),
        }
    }

    /// Looks for the face. `hint` (the last pose) narrows the scales to those near
    /// the last face size. Returns the image → normalised pose of each face found.
    /// The best `k` faces (at most one per scale), best first, each good enough
    /// (`detect_above`): for the tracker to verify by tracking, since a few probes'
    /// amplitudes can prefer a wrong place, above all with a bunch of many people.
    pub fn candidates(
        &mut self,
        gray: &GrayImage,
        reference: &Reference,
        hint: Option<Similarity>,
        gabor: &GaborParams,
        params: &TrackerParams,
        k: usize,
    ) -> Vec<(Similarity, f32)> {
        let (w, h) = (gray.width as f64, gray.height as f64);
        // Candidate scales (image → normalised): the face's RMS radius in the input
        // from 1/12 to 1/2.5 of the frame's smaller side, 1.25 apart.
        let scales: Vec<f64> = match hint {
            Some(p) => {
                let s = p.scale();
                vec![s / 1.25, s, s * 1.25]
            }
            None => {
                let side = w.min(h);
                let (r_min, r_max) = ((side / 12.0).max(12.0), side / 2.5);
                let mut v = vec![];
                let mut r = r_max;
                while r >= r_min {
                    v.push(self.rms_radius / r);
                    r /= 1.25;
                }
                v
            }
        };
        let mut found: Vec<(f32, Similarity)> = Vec::new();
        for s in scales {
            let (sw, sh) = ((w * s).round() as usize, (h * s).round() as usize);
            if sw < 32 || sh < 32 || sw * sh > MAX_SCALED_PIXELS {
                continue;
            }
            if let Some((score, centre)) = self.detect_at_scale(gray, reference, s, sw, sh, gabor) {
                // Pose: image → scaled is x·s; then move the found centre to the
                // region's centre (where the reference centroid sits).
                let half = params.region_size as f64 / 2.0;
                let pose = Similarity {
                    a: s,
                    b: 0.0,
                    tx: half - centre[0] as f64,
                    ty: half - centre[1] as f64,
                };
                found.push((score, pose));
            }
        }
        found.sort_by(|a, b| b.0.total_cmp(&a.0));
        if std::env::var_os("MIMIC_DEBUG_DETECT").is_some() {
            eprintln!("detect: best {:?}", found.first());
        }
        found
            .into_iter()
            .filter(|b| b.0 >= params.detect_above)
            .take(k)
            .map(|b| (b.1, b.0))
            .collect()
    }

    /// The detection score of a face whose points are at `points` (in the field's
    /// pixels, at the normalised scale): how a tracked face compares with a
    /// detected one.
    pub fn score_points(&self, field: &crate::gabor::JetField, points: &[[f64; 2]]) -> f32 {
        let mut sum = 0.0;
        for (k, &i) in self.probes.iter().enumerate() {
            let Some(p) = points.get(i) else {
                return f32::NEG_INFINITY;
            };
            let a = unit_amplitudes(&field.jet_at(p[0] as f32, p[1] as f32));
            sum += self.amplitudes[k]
                .iter()
                .map(|r| r.iter().zip(&a).map(|(x, y)| x * y).sum::<f32>())
                .fold(f32::NEG_INFINITY, f32::max);
        }
        sum / self.probes.len().max(1) as f32
    }

    /// Best (score, face centre in scaled-frame pixels) at one scale.
    fn detect_at_scale(
        &mut self,
        gray: &GrayImage,
        reference: &Reference,
        s: f64,
        sw: usize,
        sh: usize,
        gabor: &GaborParams,
    ) -> Option<(f32, [f32; 2])> {
        if self.scaled.width != sw || self.scaled.height != sh {
            self.scaled = GrayImage::new(sw, sh);
        }
        let to_image = SimilarityTransform {
            a: (1.0 / s) as f32,
            b: 0.0,
            tx: 0.0,
            ty: 0.0,
        };
        gray.warp_similarity_into(&to_image, &mut self.scaled);
        // Each size's transform holds its FFT plans and kernel spectra (megabytes):
        // keep those of the last few sizes only.
        if !self.transforms.contains_key(&(sw, sh)) && self.transforms.len() >= 4 {
            self.transforms.clear();
        }
        let transform = self
            .transforms
            .entry((sw, sh))
            .or_insert_with(|| JetTransform::new(sw, sh, gabor));
        let field = transform.transform(&self.scaled);
        // Most of the reference shape must fit in the scaled frame.
        let (ex, ey) = (self.extent[0] * 0.7, self.extent[1] * 0.7);
        let (x0, x1, y0, y1) = (ex, sw as f32 - 1.0 - ex, ey, sh as f32 - 1.0 - ey);
        if x0 > x1 || y0 > y1 {
            return None;
        }
        let _ = reference;
        let (amplitudes, offsets) = (&self.amplitudes, &self.offsets);
        let score = |c: [f32; 2]| -> f32 {
            let mut sum = 0.0;
            for (k, bunch) in amplitudes.iter().enumerate() {
                let a = unit_amplitudes(&field.jet_at(c[0] + offsets[k][0], c[1] + offsets[k][1]));
                let best = bunch
                    .iter()
                    .map(|r| r.iter().zip(&a).map(|(x, y)| x * y).sum::<f32>())
                    .fold(f32::NEG_INFINITY, f32::max);
                sum += best;
            }
            sum / amplitudes.len() as f32
        };
        // Coarse lattice: 6 normalised px is an eighth of the face's RMS radius,
        // inside the jets' capture range, so the true position is never missed by
        // more than the climb below can recover.
        let step = 6.0f32;
        let mut top: Vec<(f32, [f32; 2])> = Vec::new();
        let mut y = y0;
        while y <= y1 {
            let mut x = x0;
            while x <= x1 {
                let v = score([x, y]);
                if top.len() < 4 || v > top[top.len() - 1].0 {
                    top.push((v, [x, y]));
                    top.sort_by(|a, b| b.0.total_cmp(&a.0));
                    top.truncate(4);
                }
                x += step;
            }
            y += step;
        }
        // Local climb from the best few, halving the step.
        let mut best: Option<(f32, [f32; 2])> = None;
        for (mut v, mut c) in top {
            let mut h = step / 2.0;
            while h >= 0.75 {
                let mut moved = true;
                while moved {
                    moved = false;
                    for d in [[h, 0.0], [-h, 0.0], [0.0, h], [0.0, -h]] {
                        let q = [(c[0] + d[0]).clamp(x0, x1), (c[1] + d[1]).clamp(y0, y1)];
                        let vq = score(q);
                        if vq > v {
                            v = vq;
                            c = q;
                            moved = true;
                        }
                    }
                }
                h /= 2.0;
            }
            if best.is_none_or(|b| v > b.0) {
                best = Some((v, c));
            }
        }
        // The centre found is where the reference centroid goes.
        best
    }
}
