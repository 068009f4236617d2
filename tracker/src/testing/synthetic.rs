//! Synthetic faces with known landmarks, for tests and benchmarks.
//!
//! The self-contained test suite cannot rely on real footage, so it draws its own:
//! a face rendered from an iBUG-68 shape (skin, brows, eyes with irises, nose,
//! lips, a textured background), and smooth warps of any image driven by a change
//! of shape (thin-plate spline), which move real stills through sequences whose
//! true points are known by construction.

use crate::source::Frame;

/// A frontal iBUG-68 face: outer eye corners at (∓0.5, 0), so the outer-eye-corner
/// distance is 1, y down. The mean of the FGNet talking-face reference track,
/// aligned and made left/right symmetric; a template, not a measurement.
#[rustfmt::skip]
pub const MEAN_FACE_IBUG68: [[f64; 2]; 68] = [
    [-0.8133, 0.1183], [-0.8111, 0.3315], [-0.7993, 0.5452], [-0.7698, 0.7644],
    [-0.7098, 0.9783], [-0.5916, 1.1697], [-0.4263, 1.3313], [-0.2293, 1.4519],
    [0.0000, 1.4935], [0.2293, 1.4519], [0.4263, 1.3313], [0.5916, 1.1697],
    [0.7098, 0.9783], [0.7698, 0.7644], [0.7993, 0.5452], [0.8111, 0.3315],
    [0.8133, 0.1183], [-0.6793, -0.0940], [-0.6031, -0.2383], [-0.4510, -0.3115],
    [-0.2803, -0.3087], [-0.1231, -0.2561], [0.1231, -0.2561], [0.2803, -0.3087],
    [0.4510, -0.3115], [0.6031, -0.2383], [0.6793, -0.0940], [0.0000, -0.0778],
    [0.0000, 0.0633], [0.0000, 0.2014], [0.0000, 0.3501], [-0.1630, 0.4959],
    [-0.0845, 0.5285], [0.0000, 0.5550], [0.0845, 0.5285], [0.1630, 0.4959],
    [-0.5000, 0.0000], [-0.4137, -0.0694], [-0.3053, -0.0710], [-0.2016, -0.0008],
    [-0.3064, 0.0223], [-0.4145, 0.0277], [0.2016, -0.0008], [0.3053, -0.0710],
    [0.4137, -0.0694], [0.5000, 0.0000], [0.4145, 0.0277], [0.3064, 0.0223],
    [-0.3167, 0.8258], [-0.1999, 0.7684], [-0.0868, 0.7406], [0.0000, 0.7638],
    [0.0868, 0.7406], [0.1999, 0.7684], [0.3167, 0.8258], [0.2013, 0.9072],
    [0.0926, 0.9451], [0.0000, 0.9534], [-0.0926, 0.9451], [-0.2013, 0.9072],
    [-0.2671, 0.8246], [-0.0877, 0.8050], [0.0000, 0.8155], [0.0877, 0.8050],
    [0.2671, 0.8246], [0.0887, 0.8514], [0.0000, 0.8634], [-0.0887, 0.8514],
];

/// Pose and expression of a synthetic face.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FacePose {
    /// Centre of the outer eye corners, pixels.
    pub center: [f64; 2],
    /// Outer-eye-corner distance, pixels.
    pub eye_distance: f64,
    /// In-plane rotation, radians, clockwise in the image.
    pub roll: f64,
    /// Mouth opening, in eye distances (0: closed).
    pub mouth_open: f64,
    /// Smile: mouth corners up and out, in eye distances.
    pub smile: f64,
    /// Eyebrow raise, in eye distances.
    pub brow_raise: f64,
    /// Head turn: a crude yaw, as a horizontal squeeze of the far side (-1 … 1).
    pub yaw: f64,
}

impl Default for FacePose {
    fn default() -> Self {
        FacePose {
            center: [128.0, 110.0],
            eye_distance: 90.0,
            roll: 0.0,
            mouth_open: 0.0,
            smile: 0.0,
            brow_raise: 0.0,
            yaw: 0.0,
        }
    }
}

/// The iBUG-68 points of a synthetic face in the given pose, pixels.
pub fn face_shape(pose: &FacePose) -> Vec<[f64; 2]> {
    let mut pts: Vec<[f64; 2]> = MEAN_FACE_IBUG68.to_vec();
    for (i, p) in pts.iter_mut().enumerate() {
        match i {
            17..=26 => p[1] -= pose.brow_raise,
            // Lower lip and jaw follow an opening mouth, the jaw by less.
            55..=59 | 65..=67 => p[1] += pose.mouth_open,
            5..=11 => {
                p[1] += 0.5 * pose.mouth_open * (1.0 - ((i as f64 - 8.0) / 4.0).abs()).max(0.2)
            }
            _ => {}
        }
        if matches!(i, 48 | 54 | 60 | 64) {
            p[0] += p[0].signum() * pose.smile * 0.5;
            p[1] -= pose.smile;
        }
        // Yaw: points move towards the turn, the near side less than the far side.
        let depth = 1.0 - (p[0] / 0.85).powi(2).min(1.0);
        p[0] += pose.yaw * 0.25 * depth.sqrt() * if matches!(i, 27..=35) { 1.6 } else { 1.0 };
        p[0] *= 1.0 - 0.15 * pose.yaw.abs();
    }
    let (s, c) = pose.roll.sin_cos();
    pts.iter()
        .map(|p| {
            let x = p[0] * pose.eye_distance;
            let y = p[1] * pose.eye_distance;
            [
                pose.center[0] + c * x - s * y,
                pose.center[1] + s * x + c * y,
            ]
        })
        .collect()
}

/// Deterministic value noise in [0, 1): smooth at `scale` pixels.
fn value_noise(x: f64, y: f64, scale: f64, seed: u32) -> f64 {
    fn hash(ix: i64, iy: i64, seed: u32) -> f64 {
        let mut h = (ix as u64).wrapping_mul(0x9E37_79B9_7F4A_7C15)
            ^ (iy as u64).wrapping_mul(0xC2B2_AE3D_27D4_EB4F)
            ^ (seed as u64).wrapping_mul(0x1656_67B1_9E37_79F9);
        h ^= h >> 29;
        h = h.wrapping_mul(0xBF58_476D_1CE4_E5B9);
        h ^= h >> 32;
        (h >> 11) as f64 / (1u64 << 53) as f64
    }
    let (fx, fy) = (x / scale, y / scale);
    let (ix, iy) = (fx.floor() as i64, fy.floor() as i64);
    let (tx, ty) = (fx - ix as f64, fy - iy as f64);
    let (sx, sy) = (tx * tx * (3.0 - 2.0 * tx), ty * ty * (3.0 - 2.0 * ty));
    let a = hash(ix, iy, seed) * (1.0 - sx) + hash(ix + 1, iy, seed) * sx;
    let b = hash(ix, iy + 1, seed) * (1.0 - sx) + hash(ix + 1, iy + 1, seed) * sx;
    a * (1.0 - sy) + b * sy
}

fn point_in_polygon(p: [f64; 2], poly: &[[f64; 2]]) -> bool {
    let mut inside = false;
    let mut j = poly.len() - 1;
    for i in 0..poly.len() {
        let (a, b) = (poly[i], poly[j]);
        if (a[1] > p[1]) != (b[1] > p[1])
            && p[0] < (b[0] - a[0]) * (p[1] - a[1]) / (b[1] - a[1]) + a[0]
        {
            inside = !inside;
        }
        j = i;
    }
    inside
}

fn distance_to_polyline(p: [f64; 2], line: &[[f64; 2]]) -> f64 {
    let mut best = f64::INFINITY;
    for w in line.windows(2) {
        let (a, b) = (w[0], w[1]);
        let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
        let len2 = dx * dx + dy * dy;
        let t = if len2 > 0.0 {
            (((p[0] - a[0]) * dx + (p[1] - a[1]) * dy) / len2).clamp(0.0, 1.0)
        } else {
            0.0
        };
        let (qx, qy) = (a[0] + t * dx - p[0], a[1] + t * dy - p[1]);
        best = best.min((qx * qx + qy * qy).sqrt());
    }
    best
}

fn centroid(pts: &[[f64; 2]]) -> [f64; 2] {
    let n = pts.len() as f64;
    [
        pts.iter().map(|p| p[0]).sum::<f64>() / n,
        pts.iter().map(|p| p[1]).sum::<f64>() / n,
    ]
}

/// Renders a synthetic face whose iBUG-68 points are `shape` (pixels) into an RGB
/// frame of the given size. Different seeds give different skin and background
/// texture (different "people"); the landmarks sit exactly where `shape` says.
pub fn render_face(shape: &[[f64; 2]], width: u32, height: u32, seed: u32) -> Frame {
    assert_eq!(shape.len(), 68, "render_face takes an iBUG-68 shape");
    let eye_d = ((shape[45][0] - shape[36][0]).powi(2) + (shape[45][1] - shape[36][1]).powi(2))
        .sqrt()
        .max(1.0);
    // Face outline: the jaw, closed over the forehead by the brows lifted.
    let brow_lift = 0.45 * eye_d;
    let up = {
        let (dx, dy) = (
            (shape[45][0] - shape[36][0]) / eye_d,
            (shape[45][1] - shape[36][1]) / eye_d,
        );
        [dy, -dx]
    };
    let mut outline: Vec<[f64; 2]> = shape[0..17].to_vec();
    for i in (17..27).rev() {
        outline.push([
            shape[i][0] + up[0] * brow_lift,
            shape[i][1] + up[1] * brow_lift,
        ]);
    }
    let eye_r: Vec<[f64; 2]> = shape[36..42].to_vec();
    let eye_l: Vec<[f64; 2]> = shape[42..48].to_vec();
    let (pupil_r, pupil_l) = (centroid(&eye_r), centroid(&eye_l));
    let iris = 0.085 * eye_d;
    let lips_outer: Vec<[f64; 2]> = shape[48..60].to_vec();
    let lips_inner: Vec<[f64; 2]> = shape[60..68].to_vec();
    let brow_r: Vec<[f64; 2]> = shape[17..22].to_vec();
    let brow_l: Vec<[f64; 2]> = shape[22..27].to_vec();
    let bridge: Vec<[f64; 2]> = shape[27..31].to_vec();
    let nostrils: Vec<[f64; 2]> = shape[31..36].to_vec();
    let skin_tone = [
        0.85 + 0.1 * value_noise(1.0, 2.0, 1.0, seed),
        0.66,
        0.55 + 0.1 * value_noise(3.0, 1.0, 1.0, seed),
    ];

    let colour_at = |x: f64, y: f64| -> [f64; 3] {
        let p = [x, y];
        let bg = 0.35
            + 0.35 * value_noise(x, y, 23.0, seed ^ 0xB0B)
            + 0.1 * value_noise(x, y, 5.0, seed ^ 0xF00);
        let mut c = [bg * 0.8, bg * 0.9, bg];
        if point_in_polygon(p, &outline) {
            let t =
                0.9 + 0.1 * value_noise(x, y, 3.0, seed) + 0.05 * value_noise(x, y, 11.0, seed ^ 7);
            c = [skin_tone[0] * t, skin_tone[1] * t, skin_tone[2] * t];
        }
        let dim = |c: &mut [f64; 3], k: f64| c.iter_mut().for_each(|v| *v *= k);
        if distance_to_polyline(p, &brow_r) < 0.045 * eye_d
            || distance_to_polyline(p, &brow_l) < 0.045 * eye_d
        {
            c = [0.25, 0.18, 0.12];
        }
        if distance_to_polyline(p, &bridge) < 0.02 * eye_d {
            dim(&mut c, 0.8);
        }
        if distance_to_polyline(p, &nostrils) < 0.03 * eye_d {
            dim(&mut c, 0.55);
        }
        for (eye, pupil) in [(&eye_r, pupil_r), (&eye_l, pupil_l)] {
            if point_in_polygon(p, eye) {
                let d = ((x - pupil[0]).powi(2) + (y - pupil[1]).powi(2)).sqrt();
                c = if d < iris * 0.45 {
                    [0.05, 0.05, 0.05]
                } else if d < iris {
                    [0.3, 0.22, 0.12]
                } else {
                    [0.95, 0.95, 0.92]
                };
            }
            let mut closed = eye.to_vec();
            closed.push(eye[0]);
            if distance_to_polyline(p, &closed) < 0.015 * eye_d {
                c = [0.15, 0.1, 0.08];
            }
        }
        if point_in_polygon(p, &lips_outer) {
            c = [0.72, 0.28, 0.3];
            if point_in_polygon(p, &lips_inner) {
                c = [0.2, 0.05, 0.06];
            }
        }
        c
    };

    // 2×2 supersampling: edges are anti-aliased, as a camera's would be.
    let mut rgb = vec![0u8; (width * height * 3) as usize];
    for y in 0..height {
        for x in 0..width {
            let mut acc = [0.0; 3];
            for (ox, oy) in [(-0.25, -0.25), (0.25, -0.25), (-0.25, 0.25), (0.25, 0.25)] {
                let c = colour_at(x as f64 + ox, y as f64 + oy);
                for k in 0..3 {
                    acc[k] += c[k] * 0.25;
                }
            }
            let o = ((y * width + x) * 3) as usize;
            for k in 0..3 {
                rgb[o + k] = (acc[k] * 255.0).round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Frame {
        width,
        height,
        rgb,
        index: 0,
        timestamp: 0.0,
    }
}

/// A thin-plate spline from `from` to `to` (both n × 2), with an affine part.
pub struct ThinPlateSpline {
    centres: Vec<[f64; 2]>,
    weights: Vec<[f64; 2]>,
    affine: [[f64; 2]; 3],
}

fn tps_kernel(r2: f64) -> f64 {
    if r2 <= 0.0 {
        0.0
    } else {
        0.5 * r2 * r2.ln()
    }
}

impl ThinPlateSpline {
    /// Fits the spline that maps each `from[i]` exactly onto `to[i]`. None when the
    /// points are degenerate (fewer than 3, or all on a line).
    pub fn fit(from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<ThinPlateSpline> {
        let n = from.len();
        if n < 3 || to.len() != n {
            return None;
        }
        let size = n + 3;
        let mut a = nalgebra::DMatrix::<f64>::zeros(size, size);
        let mut b = nalgebra::DMatrix::<f64>::zeros(size, 2);
        for i in 0..n {
            for j in 0..n {
                let r2 = (from[i][0] - from[j][0]).powi(2) + (from[i][1] - from[j][1]).powi(2);
                a[(i, j)] = tps_kernel(r2);
            }
            for (k, v) in [1.0, from[i][0], from[i][1]].into_iter().enumerate() {
                a[(i, n + k)] = v;
                a[(n + k, i)] = v;
            }
            b[(i, 0)] = to[i][0];
            b[(i, 1)] = to[i][1];
        }
        let sol = a.lu().solve(&b)?;
        if sol.iter().any(|v| !v.is_finite()) {
            return None;
        }
        Some(ThinPlateSpline {
            centres: from.to_vec(),
            weights: (0..n).map(|i| [sol[(i, 0)], sol[(i, 1)]]).collect(),
            affine: [
                [sol[(n, 0)], sol[(n, 1)]],
                [sol[(n + 1, 0)], sol[(n + 1, 1)]],
                [sol[(n + 2, 0)], sol[(n + 2, 1)]],
            ],
        })
    }

    pub fn apply(&self, p: [f64; 2]) -> [f64; 2] {
        let mut out = [
            self.affine[0][0] + self.affine[1][0] * p[0] + self.affine[2][0] * p[1],
            self.affine[0][1] + self.affine[1][1] * p[0] + self.affine[2][1] * p[1],
        ];
        for (c, w) in self.centres.iter().zip(&self.weights) {
            let k = tps_kernel((p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2));
            out[0] += w[0] * k;
            out[1] += w[1] * k;
        }
        out
    }
}

/// Warps `frame` so that the points `from` (where they are in `frame`) move to
/// `to`; the image corners and edge midpoints stay put. Returns None for degenerate
/// point sets. The output has the input's size; what comes from outside the input
/// is the nearest edge pixel.
pub fn warp_by_points(frame: &Frame, from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<Frame> {
    let (w, h) = (frame.width as f64, frame.height as f64);
    let anchors = [
        [0.0, 0.0],
        [w - 1.0, 0.0],
        [0.0, h - 1.0],
        [w - 1.0, h - 1.0],
        [w / 2.0, 0.0],
        [w / 2.0, h - 1.0],
        [0.0, h / 2.0],
        [w - 1.0, h / 2.0],
    ];
    let mut src: Vec<[f64; 2]> = from.to_vec();
    let mut dst: Vec<[f64; 2]> = to.to_vec();
    src.extend_from_slice(&anchors);
    dst.extend_from_slice(&anchors);
    // Inverse mapping: for each output pixel, where it comes from.
    let back = ThinPlateSpline::fit(&dst, &src)?;
    let mut rgb = vec![0u8; frame.rgb.len()];
    let (fw, fh) = (frame.width as usize, frame.height as usize);
    for y in 0..fh {
        for x in 0..fw {
            let s = back.apply([x as f64, y as f64]);
            let sx = s[0].clamp(0.0, w - 1.0);
            let sy = s[1].clamp(0.0, h - 1.0);
            let (x0, y0) = (sx.floor() as usize, sy.floor() as usize);
            let (x1, y1) = ((x0 + 1).min(fw - 1), (y0 + 1).min(fh - 1));
            let (tx, ty) = (sx - x0 as f64, sy - y0 as f64);
            for k in 0..3 {
                let at = |xx: usize, yy: usize| frame.rgb[(yy * fw + xx) * 3 + k] as f64;
                let v = at(x0, y0) * (1.0 - tx) * (1.0 - ty)
                    + at(x1, y0) * tx * (1.0 - ty)
                    + at(x0, y1) * (1.0 - tx) * ty
                    + at(x1, y1) * tx * ty;
                rgb[(y * fw + x) * 3 + k] = v.round().clamp(0.0, 255.0) as u8;
            }
        }
    }
    Some(Frame {
        width: frame.width,
        height: frame.height,
        rgb,
        index: frame.index,
        timestamp: frame.timestamp,
    })
}

/// The `k`th item of a stream that plays `items` forth and back (0, 1, …, n − 1,
/// n − 2, …, 1, 0, 1, …): continuous motion from a few rendered frames, as from a
/// camera. Cycled instead, the jump from the last frame to the first would be a
/// scene cut every `n` frames, which a tracker with frames ahead must cut again.
pub fn forth_and_back<T>(items: &[T], k: usize) -> &T {
    let n = items.len();
    if n < 2 {
        return &items[0];
    }
    let m = k % (2 * n - 2);
    &items[if m < n { m } else { 2 * n - 2 - m }]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn forth_and_back_turns_at_both_ends_without_a_jump() {
        let three: Vec<usize> = (0..9).map(|k| *forth_and_back(&[0, 1, 2], k)).collect();
        assert_eq!(three, [0, 1, 2, 1, 0, 1, 2, 1, 0]);
        assert_eq!(*forth_and_back(&[7], 5), 7);
    }

    #[test]
    fn shape_has_unit_eye_distance_in_template() {
        let d = MEAN_FACE_IBUG68[45][0] - MEAN_FACE_IBUG68[36][0];
        assert!((d - 1.0).abs() < 1e-9);
    }

    #[test]
    fn pose_places_eye_corners() {
        let pose = FacePose {
            center: [100.0, 80.0],
            eye_distance: 60.0,
            roll: 0.3,
            ..Default::default()
        };
        let s = face_shape(&pose);
        let d = ((s[45][0] - s[36][0]).powi(2) + (s[45][1] - s[36][1]).powi(2)).sqrt();
        assert!((d - 60.0).abs() < 1e-6, "eye distance {d}");
        let mid = [(s[36][0] + s[45][0]) / 2.0, (s[36][1] + s[45][1]) / 2.0];
        assert!((mid[0] - 100.0).abs() < 1e-6 && (mid[1] - 80.0).abs() < 1e-6);
        assert!(((s[45][1] - s[36][1]) / (s[45][0] - s[36][0]) - 0.3f64.tan()).abs() < 1e-9);
    }

    #[test]
    fn render_puts_dark_pupils_at_the_eye_centres() {
        let pose = FacePose::default();
        let s = face_shape(&pose);
        let f = render_face(&s, 256, 256, 1);
        let c = centroid(&s[36..42]);
        let at = |p: [f64; 2]| {
            let o = ((p[1].round() as usize) * 256 + p[0].round() as usize) * 3;
            f.rgb[o] as u32 + f.rgb[o + 1] as u32 + f.rgb[o + 2] as u32
        };
        let cheek = [s[2][0] + 15.0, s[2][1]];
        assert!(at(c) < 60, "pupil should be dark, got {}", at(c));
        assert!(at(cheek) > 300, "cheek should be skin, got {}", at(cheek));
    }

    #[test]
    fn tps_interpolates_its_points_and_warp_moves_content() {
        let from = [
            [10.0, 10.0],
            [50.0, 12.0],
            [30.0, 40.0],
            [12.0, 50.0],
            [52.0, 48.0],
        ];
        let to = [
            [12.0, 11.0],
            [49.0, 14.0],
            [33.0, 42.0],
            [10.0, 49.0],
            [55.0, 50.0],
        ];
        let tps = ThinPlateSpline::fit(&from, &to).unwrap();
        for (a, b) in from.iter().zip(&to) {
            let q = tps.apply(*a);
            assert!((q[0] - b[0]).abs() < 1e-6 && (q[1] - b[1]).abs() < 1e-6);
        }
        // A single bright pixel moved by the warp lands where its point went.
        let mut frame = Frame {
            width: 64,
            height: 64,
            rgb: vec![0; 64 * 64 * 3],
            index: 0,
            timestamp: 0.0,
        };
        for k in 0..3 {
            frame.rgb[(30 * 64 + 30) * 3 + k] = 255;
        }
        let warped = warp_by_points(
            &frame,
            &[[30.0, 30.0], [10.0, 10.0], [50.0, 50.0]],
            &[[34.0, 28.0], [10.0, 10.0], [50.0, 50.0]],
        )
        .unwrap();
        let brightest = (0..64 * 64).max_by_key(|i| warped.rgb[i * 3]).unwrap();
        assert_eq!((brightest % 64, brightest / 64), (34, 28));
    }
}
