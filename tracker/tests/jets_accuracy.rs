//! The fast Gabor transform against the direct spatial convolution, and the jet
//! properties the tracker relies on (paper §2.1–2.2).

use mimic_tracker::gabor::{jet_direct, GaborParams, JetTransform, TransformOptions};
use mimic_tracker::image::GrayImage;
use mimic_tracker::jet::{estimate_displacement, similarity, Jet};
use mimic_tracker::pipeline::TrackerParams;

use rand::{Rng, SeedableRng};

/// Relative error bound of the fast jets (see gabor.rs): the measured worst case is
/// a few 1e-4.
const REL_TOL: f64 = 1e-3;

fn rel_err(a: &Jet, b: &Jet) -> f64 {
    let (mut num, mut den) = (0.0f64, 0.0f64);
    for (x, y) in a.0.iter().zip(&b.0) {
        num += ((x - y).norm() as f64).powi(2);
        den += (y.norm() as f64).powi(2);
    }
    (num / den).sqrt()
}

/// Uniform white noise in 0..255: a flat spectrum, the hardest case for the spectral
/// truncation and the interpolation.
fn noise_image(w: usize, h: usize, seed: u64) -> GrayImage {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    GrayImage::from_fn(w, h, |_, _| rng.gen_range(0.0..255.0))
}

/// A smooth face-like drawing: skin ellipse on a gradient background, dark eyes and
/// brows, a nose shadow and a mouth, all soft-edged.
fn face_image(w: usize, h: usize) -> GrayImage {
    let (cx, cy) = (w as f32 * 0.5, h as f32 * 0.5);
    let s = h as f32 / 256.0;
    let blob = |x: f32, y: f32, bx: f32, by: f32, rx: f32, ry: f32| -> f32 {
        let dx = (x - bx) / rx;
        let dy = (y - by) / ry;
        (-(dx * dx + dy * dy)).exp()
    };
    GrayImage::from_fn(w, h, |x, y| {
        let (x, y) = (x as f32, y as f32);
        let mut v = 60.0 + 40.0 * x / w as f32;
        let e = ((x - cx) / (70.0 * s)).powi(2) + ((y - cy) / (95.0 * s)).powi(2);
        v += 120.0 / (1.0 + ((e - 1.0) * 12.0).exp());
        for side in [-1.0f32, 1.0] {
            v -= 90.0 * blob(x, y, cx + side * 28.0 * s, cy - 20.0 * s, 9.0 * s, 5.0 * s);
            v -= 60.0 * blob(x, y, cx + side * 28.0 * s, cy - 36.0 * s, 14.0 * s, 3.0 * s);
        }
        v -= 30.0 * blob(x, y, cx + 4.0 * s, cy + 12.0 * s, 5.0 * s, 12.0 * s);
        v -= 70.0 * blob(x, y, cx, cy + 48.0 * s, 22.0 * s, 4.0 * s);
        v
    })
}

/// Worst relative error over random sub-pixel points at least `margin` px inside.
/// In flat parts of a smooth image the jet is ~0 and its relative error meaningless
/// (both sides are at the 1e-5 level of round-off and kernel truncation), so the
/// denominator is floored at 10% of the frame's RMS jet norm (the absolute error there is
/// ~1e-5 of the RMS, f32 round-off of the FFTs).
fn worst_error(img: &GrayImage, n: usize, margin: f32, seed: u64) -> f64 {
    worst_error_with(img, &TransformOptions::default(), n, margin, seed)
}

fn worst_error_with(
    img: &GrayImage,
    opt: &TransformOptions,
    n: usize,
    margin: f32,
    seed: u64,
) -> f64 {
    let p = GaborParams::default();
    let mut tr = JetTransform::with_options(img.width, img.height, &p, opt);
    let field = tr.transform(img);
    let (mut ss, mut cnt) = (0.0f64, 0usize);
    for y in (0..img.height).step_by(4) {
        for x in (0..img.width).step_by(4) {
            ss += (field.jet_at(x as f32, y as f32).norm() as f64).powi(2);
            cnt += 1;
        }
    }
    let floor = 0.1 * (ss / cnt as f64).sqrt();
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut worst = 0.0f64;
    for _ in 0..n {
        let x = rng.gen_range(margin..img.width as f32 - 1.0 - margin);
        let y = rng.gen_range(margin..img.height as f32 - 1.0 - margin);
        let (a, b) = (field.jet_at(x, y), jet_direct(img, x, y, &p));
        let e = rel_err(&a, &b) * b.norm() as f64 / (b.norm() as f64).max(floor);
        worst = worst.max(e);
    }
    worst
}

#[test]
fn fast_jets_match_direct_convolution_on_noise() {
    for (i, &(w, h)) in [(256usize, 256usize), (360, 288), (640, 480)]
        .iter()
        .enumerate()
    {
        let img = noise_image(w, h, 10 + i as u64);
        let e = worst_error(&img, 16, 20.0, 1 + i as u64);
        eprintln!("noise {w}x{h}: worst relative error {e:.2e}");
        assert!(e < REL_TOL, "noise {w}x{h}: relative error {e:.3e}");
    }
}

#[test]
fn fast_jets_match_direct_convolution_on_face() {
    for (i, &(w, h)) in [(256usize, 256usize), (360, 288), (640, 480)]
        .iter()
        .enumerate()
    {
        let img = face_image(w, h);
        let e = worst_error(&img, 16, 20.0, 7 + i as u64);
        eprintln!("face {w}x{h}: worst relative error {e:.2e}");
        assert!(e < REL_TOL, "face {w}x{h}: relative error {e:.3e}");
    }
}

/// Relative error bound of the tracker's per-frame jets (cubic spline, its spacing and
/// pad on the 160×160 region): looser, since the search only compares similarities
/// (measured 9e-4 on noise, 2.7e-2 on the smooth face drawing at 160×160).
const TRACKER_REL_TOL: f64 = 5e-2;

#[test]
fn tracker_jets_are_close_to_direct_convolution() {
    let tp = TrackerParams::default();
    let opt = tp.transform_options();
    let s = tp.region_size;
    for (name, img) in [("noise", noise_image(s, s, 21)), ("face", face_image(s, s))] {
        // The points stay ≥ 20 px inside the region.
        let e = worst_error_with(&img, &opt, 24, 20.0, 5);
        eprintln!("tracker jets ({opt:?}), {name} {s}x{s}: worst relative error {e:.2e}");
        assert!(e < TRACKER_REL_TOL, "{name}: relative error {e:.3e}");
    }
}

#[test]
fn fast_jets_match_direct_convolution_at_the_border() {
    // The mirrored border is the same in both; only the wrap-around beyond the pad and
    // the border clamp of the spline grid differ.
    let img = noise_image(256, 256, 3);
    let p = GaborParams::default();
    let mut tr = JetTransform::new(256, 256, &p);
    let field = tr.transform(&img);
    let mut worst = 0.0f64;
    for &(x, y) in &[
        (0.0f32, 0.0f32),
        (255.0, 255.0),
        (0.0, 130.4),
        (254.7, 3.2),
        (100.5, 0.0),
        (1.5, 254.5),
    ] {
        worst = worst.max(rel_err(&field.jet_at(x, y), &jet_direct(&img, x, y, &p)));
    }
    eprintln!("border worst relative error {worst:.2e}");
    assert!(worst < REL_TOL, "border error {worst:.3e}");
}

#[test]
fn constant_image_gives_zero_jets() {
    let p = GaborParams::default();
    let mut tr = JetTransform::new(96, 80, &p);
    let flat = GrayImage::from_fn(96, 80, |_, _| 200.0);
    let tex = noise_image(96, 80, 5);
    let f_flat = tr.transform(&flat);
    let f_tex = tr.transform(&tex);
    let scale = f_tex.jet_at(40.0, 40.0).norm();
    for &(x, y) in &[(10.0f32, 10.0f32), (47.3, 39.9), (90.0, 70.0)] {
        assert!(f_flat.jet_at(x, y).norm() < 1e-6 * scale);
        assert!(jet_direct(&flat, x, y, &p).norm() < 1e-6 * scale);
    }
    // The kernels themselves sum to ~0 (DC-free, eq. 2's correction term).
    for j in 0..24 {
        let mut s = num_complex::Complex64::new(0.0, 0.0);
        for y in -60..=60 {
            for x in -60..=60 {
                s += p.kernel(j, x as f64, y as f64);
            }
        }
        assert!(s.norm() < 1e-6, "kernel {j} sums to {s}");
    }
}

#[test]
fn similarity_is_invariant_to_brightness_and_contrast() {
    let p = GaborParams::default();
    let img = face_image(160, 160);
    let bright = GrayImage::from_vec(160, 160, img.data.iter().map(|&v| 0.6 * v + 70.0).collect());
    let mut tr = JetTransform::new(160, 160, &p);
    let (fa, fb) = (tr.transform(&img), tr.transform(&bright));
    for &(x, y) in &[(52.0f32, 60.0f32), (80.5, 104.2), (108.3, 59.7)] {
        let (a, b) = (fa.jet_at(x, y), fb.jet_at(x, y));
        assert!((similarity(&a, &a) - 1.0).abs() < 1e-6);
        let s = similarity(&a, &b);
        assert!((s - 1.0).abs() < 1e-5, "similarity {s}");
        // Moving away lowers it: the test can fail.
        assert!(similarity(&a, &fa.jet_at(x + 6.0, y - 5.0)) < 0.95);
    }
}

/// A procedural texture (soft random blobs) that can be evaluated at any real point,
/// so that sub-pixel shifted copies are exact.
struct Texture {
    blobs: Vec<(f32, f32, f32, f32)>,
}

impl Texture {
    fn new(w: f32, h: f32, seed: u64) -> Texture {
        let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
        let blobs = (0..600)
            .map(|_| {
                (
                    rng.gen_range(-10.0..w + 10.0),
                    rng.gen_range(-10.0..h + 10.0),
                    rng.gen_range(1.5..5.0),
                    rng.gen_range(-80.0..80.0),
                )
            })
            .collect();
        Texture { blobs }
    }

    fn image(&self, w: usize, h: usize, tx: f32, ty: f32) -> GrayImage {
        GrayImage::from_fn(w, h, |x, y| {
            let (x, y) = (x as f32 - tx, y as f32 - ty);
            let mut v = 128.0;
            for &(bx, by, r, a) in &self.blobs {
                let d2 = (x - bx).powi(2) + (y - by).powi(2);
                if d2 < 30.0 * r * r {
                    v += a * (-d2 / (2.0 * r * r)).exp();
                }
            }
            v
        })
    }
}

#[test]
fn displacement_estimation_recovers_subpixel_shifts() {
    let p = GaborParams::default();
    let (w, h) = (128usize, 128usize);
    let tex = Texture::new(w as f32, h as f32, 42);
    let reference = tex.image(w, h, 0.0, 0.0);
    let mut tr = JetTransform::new(w, h, &p);
    let f_ref = tr.transform(&reference);
    for &(tx, ty) in &[(0.3f32, -1.7f32), (-0.8, 0.45), (2.6, 1.9), (-3.5, -2.2)] {
        // The shifted frame shows the reference content at x + t.
        let shifted = tex.image(w, h, tx, ty);
        let f_sh = tr.transform(&shifted);
        let (mut one_step, mut refined) = (Vec::new(), Vec::new());
        for &(x, y) in &[(40.0f32, 50.0f32), (64.0, 64.0), (85.5, 72.3), (50.2, 90.7)] {
            let r = f_ref.jet_at(x, y);
            // Wiskott's single Taylor step: biased low (the response's local frequency is
            // below k_j), by ~10% of the shift.
            let d = estimate_displacement(&r, &f_sh.jet_at(x, y), &p);
            one_step.push(((d.dx - tx).powi(2) + (d.dy - ty).powi(2)).sqrt());
            // Iterated at the moved point, it converges.
            let (rx, ry, s) = f_sh.refine_position(&r, x, y, &p, 3);
            refined.push(((rx - x - tx).powi(2) + (ry - y - ty).powi(2)).sqrt());
            assert!(s > 0.99, "similarity after refinement {s}");
            assert!(similarity(&r, &f_sh.jet_at(rx, ry)) > 0.99);
        }
        eprintln!("shift ({tx}, {ty}): one step {one_step:?}, refined {refined:?}");
        let shift = (tx * tx + ty * ty).sqrt();
        assert!(
            one_step.iter().all(|&e| e < 0.05 + 0.15 * shift),
            "one-step errors {one_step:?}"
        );
        assert!(
            refined.iter().all(|&e| e < 0.1),
            "refined errors {refined:?}"
        );
    }
}

#[test]
fn transform_is_reusable_and_allocation_shape_stable() {
    let p = GaborParams::default();
    let img = noise_image(100, 70, 9);
    let mut tr = JetTransform::new(100, 70, &p);
    let mut field = tr.new_field();
    tr.transform_into(&noise_image(100, 70, 1), &mut field);
    tr.transform_into(&img, &mut field);
    let again = tr.transform(&img);
    assert_eq!(field.jet_at(33.3, 44.4), again.jet_at(33.3, 44.4));
    // Clamped outside the frame.
    assert_eq!(field.jet_at(-5.0, 20.0), field.jet_at(0.0, 20.0));
}
