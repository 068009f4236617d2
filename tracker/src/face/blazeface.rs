//! MediaPipe's BlazeFace face detector (short-range 128×128 and full-range
//! 192×192 graphs): letterboxed input, SSD anchors, weighted non-maximum
//! suppression — as MediaPipe's `face_detection_*.pbtxt` graphs configure them.

use super::crop::warp_to_tensor;
use super::net::Net;
use crate::image::SimilarityTransform;
use crate::pipeline::FrameView;

/// A detected face, in frame pixels.
#[derive(Clone, Debug, PartialEq)]
pub struct Detection {
    /// `[x0, y0, x1, y1]`.
    pub bbox: [f64; 4],
    /// Probability that this is a face, 0..1.
    pub score: f32,
    /// Subject's right eye, left eye, nose tip, mouth centre, right ear, left ear.
    pub keypoints: [[f64; 2]; 6],
}

impl Detection {
    pub fn width(&self) -> f64 {
        self.bbox[2] - self.bbox[0]
    }
    pub fn height(&self) -> f64 {
        self.bbox[3] - self.bbox[1]
    }
    pub fn center(&self) -> [f64; 2] {
        [
            (self.bbox[0] + self.bbox[2]) / 2.0,
            (self.bbox[1] + self.bbox[3]) / 2.0,
        ]
    }
    pub fn area(&self) -> f64 {
        self.width().max(0.0) * self.height().max(0.0)
    }
    /// Intersection over union of the two boxes.
    pub fn iou(&self, b: &[f64; 4]) -> f64 {
        iou(&self.bbox, b)
    }
}

pub fn iou(a: &[f64; 4], b: &[f64; 4]) -> f64 {
    let ix = (a[2].min(b[2]) - a[0].max(b[0])).max(0.0);
    let iy = (a[3].min(b[3]) - a[1].max(b[1])).max(0.0);
    let inter = ix * iy;
    let union = (a[2] - a[0]) * (a[3] - a[1]) + (b[2] - b[0]) * (b[3] - b[1]) - inter;
    if union > 0.0 {
        inter / union
    } else {
        0.0
    }
}

/// Which of MediaPipe's two detector graphs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Range {
    /// Faces within ~2 m of the camera (a face of ≥ ~20% of the frame); 128×128.
    Short,
    /// Faces within ~5 m (small faces too); 192×192.
    Full,
}

/// A BlazeFace graph and its anchors.
pub struct BlazeFace {
    net: Net,
    range: Range,
    anchors: Vec<[f32; 2]>,
    /// Score needed to report a face.
    pub min_score: f32,
}

/// MediaPipe's SSD anchors with `fixed_anchor_size`: one centre per cell per
/// anchor, layers of equal stride merged (short range: strides 8, 16, 16, 16 →
/// 16×16×2 + 8×8×6 = 896; full range: stride 4 → 48×48×1 = 2304).
fn anchors(size: usize, strides: &[usize]) -> Vec<[f32; 2]> {
    let mut out = vec![];
    let mut layer = 0;
    while layer < strides.len() {
        let stride = strides[layer];
        let mut per_cell = 0;
        while layer < strides.len() && strides[layer] == stride {
            // aspect ratio 1.0 plus the interpolated-scale anchor of each layer.
            per_cell += 2;
            layer += 1;
        }
        let cells = size.div_ceil(stride);
        for y in 0..cells {
            for x in 0..cells {
                for _ in 0..per_cell {
                    out.push([
                        (x as f32 + 0.5) / cells as f32,
                        (y as f32 + 0.5) / cells as f32,
                    ]);
                }
            }
        }
    }
    out
}

impl BlazeFace {
    pub fn new(onnx: &[u8], range: Range) -> Result<BlazeFace, String> {
        let (size, anchors, min_score) = match range {
            Range::Short => (128, anchors(128, &[8, 16, 16, 16]), 0.5),
            // One layer with the interpolated anchor switched off (interpolated_scale_aspect_ratio 0).
            Range::Full => (
                192,
                anchors(192, &[4]).into_iter().step_by(2).collect(),
                0.6,
            ),
        };
        let net = Net::from_onnx(onnx, 3, size, size)?;
        Ok(BlazeFace {
            net,
            range,
            anchors,
            min_score,
        })
    }

    pub fn range(&self) -> Range {
        self.range
    }

    pub fn input_size(&self) -> usize {
        self.net.width
    }

    /// Faces in the frame, best first (weighted NMS at IoU 0.3).
    pub fn detect(&self, frame: &FrameView) -> Result<Vec<Detection>, String> {
        let (w, h) = frame.size();
        self.detect_in(frame, [0.0, 0.0, w as f64, h as f64])
    }

    /// Faces in a rectangle `[x, y, w, h]` of the frame (letterboxed into the input).
    pub fn detect_in(&self, frame: &FrameView, rect: [f64; 4]) -> Result<Vec<Detection>, String> {
        let (w, h) = (rect[2] as f32, rect[3] as f32);
        let size = self.input_size() as f32;
        // Letterbox: the rectangle fits the square input, centred.
        let s = w.max(h) / size;
        let t = SimilarityTransform {
            a: s,
            b: 0.0,
            tx: rect[0] as f32 + (w - s * size) / 2.0 + 0.5 * s - 0.5,
            ty: rect[1] as f32 + (h - s * size) / 2.0 + 0.5 * s - 0.5,
        };
        let input = warp_to_tensor(frame, &t, self.input_size(), 1.0 / 127.5, -1.0);
        let out = self.net.run(input)?;
        let (reg, cls) = (&out[0], &out[1]);
        if reg.len() != 16 * self.anchors.len() || cls.len() != self.anchors.len() {
            return Err(format!(
                "the detector gave {} boxes for {} anchors",
                cls.len(),
                self.anchors.len()
            ));
        }
        // Input-normalised (0..1) → frame pixels.
        let to_frame = |x: f32, y: f32| -> [f64; 2] {
            let (fx, fy) = t.apply(x * size - 0.5, y * size - 0.5);
            [fx as f64, fy as f64]
        };
        let mut raw = vec![];
        for (k, a) in self.anchors.iter().enumerate() {
            let score = 1.0 / (1.0 + (-cls[k].clamp(-100.0, 100.0)).exp());
            if score < self.min_score {
                continue;
            }
            let r = &reg[16 * k..16 * k + 16];
            let cx = r[0] / size + a[0];
            let cy = r[1] / size + a[1];
            let (bw, bh) = (r[2] / size, r[3] / size);
            let p0 = to_frame(cx - bw / 2.0, cy - bh / 2.0);
            let p1 = to_frame(cx + bw / 2.0, cy + bh / 2.0);
            let mut keypoints = [[0.0; 2]; 6];
            for (j, kp) in keypoints.iter_mut().enumerate() {
                *kp = to_frame(r[4 + 2 * j] / size + a[0], r[5 + 2 * j] / size + a[1]);
            }
            raw.push(Detection {
                bbox: [p0[0], p0[1], p1[0], p1[1]],
                score,
                keypoints,
            });
        }
        Ok(weighted_nms(raw, 0.3))
    }
}

/// MediaPipe's WEIGHTED non-maximum suppression: each kept face is the
/// score-weighted mean of the detections that overlap it.
fn weighted_nms(mut dets: Vec<Detection>, min_iou: f64) -> Vec<Detection> {
    dets.sort_by(|a, b| b.score.total_cmp(&a.score));
    let mut out = vec![];
    while !dets.is_empty() {
        let top = dets[0].clone();
        let (group, rest): (Vec<Detection>, Vec<Detection>) =
            dets.into_iter().partition(|d| d.iou(&top.bbox) > min_iou);
        dets = rest;
        let total: f64 = group.iter().map(|d| d.score as f64).sum();
        let mut merged = top.clone();
        if total > 0.0 {
            merged.bbox = [0.0; 4];
            merged.keypoints = [[0.0; 2]; 6];
            for d in &group {
                let wgt = d.score as f64 / total;
                for i in 0..4 {
                    merged.bbox[i] += wgt * d.bbox[i];
                }
                for j in 0..6 {
                    merged.keypoints[j][0] += wgt * d.keypoints[j][0];
                    merged.keypoints[j][1] += wgt * d.keypoints[j][1];
                }
            }
        }
        out.push(merged);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn anchor_counts_match_the_graphs() {
        assert_eq!(anchors(128, &[8, 16, 16, 16]).len(), 896);
        assert_eq!(anchors(192, &[4]).into_iter().step_by(2).count(), 2304);
    }

    #[test]
    fn weighted_nms_merges_overlaps_and_keeps_apart() {
        let d = |x: f64, s: f32| Detection {
            bbox: [x, 0.0, x + 10.0, 10.0],
            score: s,
            keypoints: [[x, 0.0]; 6],
        };
        let out = weighted_nms(vec![d(0.0, 0.9), d(1.0, 0.9), d(50.0, 0.6)], 0.3);
        assert_eq!(out.len(), 2);
        assert!((out[0].bbox[0] - 0.5).abs() < 1e-9);
        assert_eq!(out[1].bbox[0], 50.0);
    }
}
