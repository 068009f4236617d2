//! MediaPipe's Face Mesh landmark network (468 vertices, 192×192 input): the face
//! region cut from a detection or from the previous frame's mesh, rotated upright
//! by the eyes, as `face_landmark_front_cpu.pbtxt` does.

use super::blazeface::Detection;
use super::crop::warp_to_tensor;
use super::net::Net;
use crate::image::SimilarityTransform;
use crate::pipeline::FrameView;

/// Vertices of the mesh.
pub const VERTICES: usize = 468;
/// The mesh vertices MediaPipe takes for the eye line when it follows a face
/// (subject's right and left outer eye corners).
const EYE_R: usize = 33;
const EYE_L: usize = 263;

/// A square, rotated region of the frame (pixels): what the network sees.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roi {
    pub center: [f64; 2],
    /// Side, frame pixels.
    pub size: f64,
    /// Rotation of the face in the frame (radians; the region is turned back by it).
    pub angle: f64,
}

impl Roi {
    /// MediaPipe's detection → region: the box's long side ×1.5, turned by the eyes.
    pub fn from_detection(d: &Detection) -> Roi {
        let [r, l] = [d.keypoints[0], d.keypoints[1]];
        let angle = (l[1] - r[1]).atan2(l[0] - r[0]);
        Roi {
            center: d.center(),
            size: 1.5 * d.width().max(d.height()),
            angle,
        }
    }

    /// From a box `[x0, y0, x1, y1]` alone (no rotation), e.g. a user's `--box`.
    pub fn from_box(b: &[f64; 4]) -> Roi {
        let (w, h) = (b[2] - b[0], b[3] - b[1]);
        Roi {
            center: [(b[0] + b[2]) / 2.0, (b[1] + b[3]) / 2.0],
            size: 1.5 * w.max(h),
            angle: 0.0,
        }
    }

    /// MediaPipe's landmarks → region for the next frame: the points' box in the
    /// frame turned upright by the outer eye corners, long side ×1.5.
    pub fn from_vertices(v: &[[f64; 3]]) -> Roi {
        let (r, l) = (v[EYE_R], v[EYE_L]);
        let angle = (l[1] - r[1]).atan2(l[0] - r[0]);
        let (c, s) = (angle.cos(), angle.sin());
        // The box in the upright frame, then its centre back in the frame.
        let mut lo = [f64::INFINITY; 2];
        let mut hi = [f64::NEG_INFINITY; 2];
        for p in v {
            let u = c * p[0] + s * p[1];
            let w = -s * p[0] + c * p[1];
            lo = [lo[0].min(u), lo[1].min(w)];
            hi = [hi[0].max(u), hi[1].max(w)];
        }
        let (cu, cw) = ((lo[0] + hi[0]) / 2.0, (lo[1] + hi[1]) / 2.0);
        let center = [c * cu - s * cw, s * cu + c * cw];
        Roi {
            center,
            size: 1.5 * (hi[0] - lo[0]).max(hi[1] - lo[1]),
            angle,
        }
    }

    /// Network-input pixel → frame pixel, for an input of `n`×`n`.
    fn transform(&self, n: usize) -> SimilarityTransform {
        let s = self.size / n as f64;
        let (a, b) = (s * self.angle.cos(), s * self.angle.sin());
        let half = n as f64 / 2.0 - 0.5;
        SimilarityTransform {
            a: a as f32,
            b: b as f32,
            tx: (self.center[0] - a * half + b * half) as f32,
            ty: (self.center[1] - b * half - a * half) as f32,
        }
    }
}

/// One run of the mesh network.
#[derive(Clone, Debug)]
pub struct MeshFit {
    /// The 468 vertices, frame pixels (z in the same units, towards the camera negative).
    pub vertices: Vec<[f64; 3]>,
    /// The network's face-presence probability, 0..1.
    pub presence: f32,
    /// The region it looked at.
    pub roi: Roi,
}

/// The Face Mesh network.
pub struct FaceMesh {
    net: Net,
}

impl FaceMesh {
    pub fn new(onnx: &[u8]) -> Result<FaceMesh, String> {
        Ok(FaceMesh {
            net: Net::from_onnx(onnx, 3, 192, 192)?,
        })
    }

    /// The mesh of the face in `roi`.
    pub fn fit(&self, frame: &FrameView, roi: &Roi) -> Result<MeshFit, String> {
        let n = self.net.width;
        let t = roi.transform(n);
        let input = warp_to_tensor(frame, &t, n, 1.0 / 255.0, 0.0);
        let out = self.net.run(input)?;
        let (pts, flag) = (&out[0], &out[1]);
        if pts.len() != 3 * VERTICES || flag.is_empty() {
            return Err(format!(
                "the mesh network gave {} values, expected {}",
                pts.len(),
                3 * VERTICES
            ));
        }
        let s = t.scale() as f64;
        let vertices = pts
            .chunks_exact(3)
            .map(|p| {
                // Outputs are input pixels with (0, 0) at the corner, not the centre.
                let (x, y) = t.apply(p[0] - 0.5, p[1] - 0.5);
                [x as f64, y as f64, p[2] as f64 * s]
            })
            .collect();
        let presence = 1.0 / (1.0 + (-flag[0]).exp());
        Ok(MeshFit {
            vertices,
            presence,
            roi: *roi,
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roi_transform_maps_the_input_centre_to_the_roi_centre() {
        let roi = Roi {
            center: [100.0, 50.0],
            size: 96.0,
            angle: 0.3,
        };
        let t = roi.transform(192);
        let (x, y) = t.apply(95.5, 95.5);
        assert!((x as f64 - 100.0).abs() < 1e-4 && (y as f64 - 50.0).abs() < 1e-4);
        assert!((t.scale() as f64 - 0.5).abs() < 1e-6);
    }

    #[test]
    fn roi_from_vertices_is_upright_for_a_level_face() {
        let mut v = vec![[0.0, 0.0, 0.0]; VERTICES];
        for (i, p) in v.iter_mut().enumerate() {
            *p = [
                10.0 + (i % 20) as f64 * 4.0,
                20.0 + (i / 20) as f64 * 3.0,
                0.0,
            ];
        }
        v[EYE_R] = [30.0, 40.0, 0.0];
        v[EYE_L] = [70.0, 40.0, 0.0];
        let roi = Roi::from_vertices(&v);
        assert!(roi.angle.abs() < 1e-12);
        assert!((roi.size - 1.5 * 76.0).abs() < 1e-9);
    }
}
