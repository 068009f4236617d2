//! The colour-assisted mouth (`mimic_tracker::mouth`) on synthetic faces with known
//! lips, on colourless images, under dimmed light, and on annotated real stills.

use std::path::Path;

use mimic_formats::{Points, Scheme};
use mimic_tracker::image::RgbImage;
use mimic_tracker::mouth::{
    adjust_mouth, fit_lips, fit_lips_explained, fit_lips_with, LipFit, LipParams, MouthLayout,
    MouthWorkspace, Rgb8,
};
use mimic_tracker::source::{read_image_rgb, Frame};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};
use rand::{Rng, SeedableRng};

fn lip_params() -> LipParams {
    let mut p = LipParams::default();
    if std::env::var("MOUTH_MEASURE").as_deref() == Ok("red") {
        p.measure = mimic_tracker::mouth::ChromaMeasure::RedExcess;
    }
    p
}

fn rgb(f: &Frame) -> RgbImage {
    RgbImage::from_rgb8(f.width as usize, f.height as usize, &f.rgb)
}

fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

/// Mean distance of the outer-lip points (corners included) to the truth.
fn outer_error(p: &[[f64; 2]], truth: &[[f64; 2]], layout: &MouthLayout) -> f64 {
    let ids: Vec<usize> = layout.outer().collect();
    ids.iter().map(|&i| dist(p[i], truth[i])).sum::<f64>() / ids.len() as f64
}

/// Mean distance of the inner-lip points to the truth.
fn inner_error(p: &[[f64; 2]], truth: &[[f64; 2]], layout: &MouthLayout) -> f64 {
    let ids: Vec<usize> = layout
        .inner_upper
        .iter()
        .chain(&layout.inner_lower)
        .chain(&layout.inner_corners)
        .copied()
        .collect();
    ids.iter().map(|&i| dist(p[i], truth[i])).sum::<f64>() / ids.len().max(1) as f64
}

/// All mouth points shifted by `dy` along the face's vertical (`roll`), plus uniform
/// noise of ±`nv` vertically and ±`nh` horizontally, per point.
fn perturb(
    truth: &[[f64; 2]],
    layout: &MouthLayout,
    roll: f64,
    dy: f64,
    nv: f64,
    nh: f64,
    seed: u64,
) -> Vec<[f64; 2]> {
    let mut rng = rand::rngs::StdRng::seed_from_u64(seed);
    let mut p = truth.to_vec();
    let (s, c) = roll.sin_cos();
    let ids: Vec<usize> = layout
        .outer()
        .chain(layout.inner_upper.iter().copied())
        .chain(layout.inner_lower.iter().copied())
        .chain(layout.inner_corners.iter().copied())
        .collect();
    for i in ids {
        let ex = if nh > 0.0 {
            rng.gen_range(-nh..=nh)
        } else {
            0.0
        };
        let ey = dy
            + if nv > 0.0 {
                rng.gen_range(-nv..=nv)
            } else {
                0.0
            };
        // Face frame (x right, y down) → image.
        p[i][0] += c * ex - s * ey;
        p[i][1] += s * ex + c * ey;
    }
    p
}

fn poses() -> Vec<(FacePose, u32)> {
    let mut out = vec![];
    let mut seed = 1;
    for &(open, smile) in &[
        (0.0, 0.0),
        (0.06, 0.0),
        (0.12, 0.02),
        (0.03, 0.04),
        (0.08, -0.02),
    ] {
        for &roll in &[0.0, 0.2, -0.15] {
            for &eye in &[90.0, 62.0] {
                out.push((
                    FacePose {
                        center: [128.0, 100.0],
                        eye_distance: eye,
                        roll,
                        mouth_open: open,
                        smile,
                        ..Default::default()
                    },
                    seed,
                ));
                seed += 1;
            }
        }
    }
    out
}

struct Case {
    before: f64,
    after: f64,
    inner_before: f64,
    inner_after: f64,
    fit: Option<LipFit>,
}

fn run_case(
    img: &RgbImage,
    truth: &[[f64; 2]],
    start: &[[f64; 2]],
    layout: &MouthLayout,
    params: &LipParams,
) -> Case {
    let fit = match fit_lips_explained(&mut MouthWorkspace::new(), img, start, layout, params) {
        Ok(f) => Some(f),
        Err(why) => {
            println!("  (no fit: {why:?})");
            None
        }
    };
    let mut p = start.to_vec();
    if let Some(f) = &fit {
        adjust_mouth(&mut p, f, layout, 1.0);
    }
    Case {
        before: outer_error(start, truth, layout),
        after: outer_error(&p, truth, layout),
        inner_before: inner_error(start, truth, layout),
        inner_after: inner_error(&p, truth, layout),
        fit,
    }
}

#[test]
fn synthetic_faces_ibug68_outer_lips_snap_to_the_truth() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    let (mut sum_b, mut sum_a, mut n, mut worst) = (0.0, 0.0, 0, 0.0f64);
    let (mut in_b, mut in_a) = (0.0, 0.0);
    let (mut corner_err, mut up_err, mut lo_err) = (0.0, 0.0, 0.0);
    for (pose, seed) in poses() {
        let truth = face_shape(&pose);
        let img = rgb(&render_face(&truth, 256, 256, seed));
        for (k, &dy) in [4.0, -4.0, 2.5].iter().enumerate() {
            let start = perturb(
                &truth,
                &layout,
                pose.roll,
                dy * pose.eye_distance / 90.0,
                1.5,
                0.0,
                seed as u64 * 10 + k as u64,
            );
            let c = run_case(&img, &truth, &start, &layout, &params);
            let fit = c
                .fit
                .as_ref()
                .unwrap_or_else(|| panic!("no fit for {pose:?} dy {dy}"));
            println!(
                "open {:.2} smile {:+.2} roll {:+.2} eye {:3.0} dy {dy:+.1}: outer {:.2} -> {:.2} px, inner {:.2} -> {:.2}, q {:.2} cov {:.2} res {:.2} contrast {:.1}",
                pose.mouth_open, pose.smile, pose.roll, pose.eye_distance, c.before, c.after, c.inner_before, c.inner_after, fit.quality, fit.coverage, fit.residual, fit.contrast
            );
            sum_b += c.before;
            sum_a += c.after;
            in_b += c.inner_before;
            in_a += c.inner_after;
            worst = worst.max(c.after);
            if let Some(f) = &c.fit {
                let mut p = start.clone();
                adjust_mouth(&mut p, f, &layout, 1.0);
                let ce = 0.5 * (dist(p[48], truth[48]) + dist(p[54], truth[54]));
                let ue = (49..54).map(|i| (p[i][1] - truth[i][1]).abs()).sum::<f64>() / 5.0;
                let le = (55..60).map(|i| (p[i][1] - truth[i][1]).abs()).sum::<f64>() / 5.0;
                corner_err += ce;
                up_err += ue;
                lo_err += le;
            }
            n += 1;
        }
    }
    let (b, a) = (sum_b / n as f64, sum_a / n as f64);
    println!("ibug68 synthetic, {n} cases: outer mean error {b:.2} -> {a:.2} px (worst after {worst:.2}); inner {:.2} -> {:.2}", in_b / n as f64, in_a / n as f64);
    println!(
        "  after, by kind: corners {:.2} px, upper |dy| {:.2} px, lower |dy| {:.2} px",
        corner_err / n as f64,
        up_err / n as f64,
        lo_err / n as f64
    );
    assert!(a < 1.0, "mean outer-lip error after the fit {a:.2} px");
    assert!(a * 3.0 < b, "error only reduced from {b:.2} to {a:.2}");
    assert!(worst < 2.0, "worst case after the fit {worst:.2} px");
    assert!(
        in_a < in_b,
        "inner points got worse: {:.2} -> {:.2}",
        in_b / n as f64,
        in_a / n as f64
    );
}

#[test]
fn synthetic_faces_with_horizontal_noise_still_improve_threefold() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    let (mut b, mut a) = (0.0, 0.0);
    for (pose, seed) in poses().into_iter().step_by(3) {
        let truth = face_shape(&pose);
        let img = rgb(&render_face(&truth, 256, 256, seed));
        let start = perturb(
            &truth,
            &layout,
            pose.roll,
            5.0 * pose.eye_distance / 90.0,
            1.5,
            1.0,
            seed as u64,
        );
        let c = run_case(&img, &truth, &start, &layout, &params);
        assert!(c.fit.is_some(), "no fit for {pose:?}");
        b += c.before;
        a += c.after;
    }
    println!("with ±1 px horizontal noise: outer error {b:.2} -> {a:.2} (sums)");
    assert!(a * 3.0 < b, "{b:.2} -> {a:.2}");
}

#[test]
fn synthetic_faces_paper38() {
    let scheme = Scheme::paper38();
    let layout = MouthLayout::from_scheme(&scheme).unwrap();
    let params = lip_params();
    let (mut b, mut a, mut n) = (0.0, 0.0, 0);
    for (pose, seed) in poses().into_iter().step_by(2) {
        let truth68 = face_shape(&pose);
        let img = rgb(&render_face(&truth68, 256, 256, seed));
        let truth = scheme.from_ibug68(&truth68).unwrap();
        let start = perturb(
            &truth,
            &layout,
            pose.roll,
            -4.0 * pose.eye_distance / 90.0,
            1.5,
            0.0,
            seed as u64 + 99,
        );
        let c = run_case(&img, &truth, &start, &layout, &params);
        assert!(c.fit.is_some(), "no fit for {pose:?}");
        b += c.before;
        a += c.after;
        n += 1;
    }
    let (b, a) = (b / n as f64, a / n as f64);
    println!("paper38 synthetic, {n} cases: outer mean error {b:.2} -> {a:.2} px");
    assert!(a < 1.0 && a * 3.0 < b, "{b:.2} -> {a:.2}");
}

#[test]
fn weight_blends_and_zero_weight_changes_nothing() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let pose = FacePose {
        mouth_open: 0.05,
        ..Default::default()
    };
    let truth = face_shape(&pose);
    let img = rgb(&render_face(&truth, 256, 256, 3));
    let start = perturb(&truth, &layout, 0.0, 4.0, 1.0, 0.0, 5);
    let fit = fit_lips(&img, &start, &layout, &lip_params()).expect("fit");
    let mut p0 = start.clone();
    adjust_mouth(&mut p0, &fit, &layout, 0.0);
    assert_eq!(p0, start);
    let mut p1 = start.clone();
    adjust_mouth(&mut p1, &fit, &layout, 1.0);
    let mut ph = start.clone();
    adjust_mouth(&mut ph, &fit, &layout, 0.5);
    for i in layout.outer() {
        let mid = [
            0.5 * (start[i][0] + p1[i][0]),
            0.5 * (start[i][1] + p1[i][1]),
        ];
        assert!(
            dist(mid, ph[i]) < 1e-9,
            "point {i}: half weight is not halfway"
        );
    }
    // Points that are not the mouth's never move.
    for i in 0..48 {
        assert_eq!(p1[i], start[i]);
    }
}

#[test]
fn grey_and_colourless_images_give_no_fit() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    let pose = FacePose {
        mouth_open: 0.06,
        ..Default::default()
    };
    let truth = face_shape(&pose);
    let frame = render_face(&truth, 256, 256, 4);
    // Grey: the same face's luma in all three channels.
    let mut grey = rgb(&frame);
    for p in grey.data.chunks_exact_mut(3) {
        let y = 0.299 * p[0] + 0.587 * p[1] + 0.114 * p[2];
        p.copy_from_slice(&[y, y, y]);
    }
    assert!(
        fit_lips(&grey, &truth, &layout, &params).is_none(),
        "a grey image gave a lip fit"
    );
    // A flat colour.
    let mut flat = RgbImage::new(256, 256);
    for p in flat.data.chunks_exact_mut(3) {
        p.copy_from_slice(&[180.0, 120.0, 100.0]);
    }
    assert!(
        fit_lips(&flat, &truth, &layout, &params).is_none(),
        "a flat image gave a lip fit"
    );
    // Strongly tinted light (only the green channel survives): no red/green contrast.
    let mut green = rgb(&frame);
    for p in green.data.chunks_exact_mut(3) {
        p[0] = 0.0;
        p[2] = 0.0;
    }
    assert!(
        fit_lips(&green, &truth, &layout, &params).is_none(),
        "a green-only image gave a lip fit"
    );
    // Grey noise.
    let mut rng = rand::rngs::StdRng::seed_from_u64(1);
    let mut noise = RgbImage::new(256, 256);
    for p in noise.data.chunks_exact_mut(3) {
        let y: f32 = rng.gen_range(60.0..200.0);
        p.copy_from_slice(&[y, y, y]);
    }
    assert!(
        fit_lips(&noise, &truth, &layout, &params).is_none(),
        "grey noise gave a lip fit"
    );
    // Degenerate points.
    let mut bad = truth.clone();
    bad[54] = bad[48];
    assert!(fit_lips(&rgb(&frame), &bad, &layout, &params).is_none());
    assert!(fit_lips(&rgb(&frame), &truth[..60], &layout, &params).is_none());
}

#[test]
fn half_brightness_still_fits() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    for (k, pose) in [
        FacePose {
            mouth_open: 0.07,
            ..Default::default()
        },
        FacePose {
            smile: 0.03,
            roll: 0.1,
            ..Default::default()
        },
    ]
    .into_iter()
    .enumerate()
    {
        let truth = face_shape(&pose);
        let frame = render_face(&truth, 256, 256, 7 + k as u32);
        // Half brightness, quantised to 8 bits again as a camera would.
        let dim: Vec<u8> = frame
            .rgb
            .iter()
            .map(|&b| (b as f32 * 0.5).round() as u8)
            .collect();
        let full = rgb(&frame);
        let half = RgbImage::from_rgb8(256, 256, &dim);
        let start = perturb(&truth, &layout, pose.roll, 4.0, 1.5, 0.0, 11 + k as u64);
        let a = run_case(&full, &truth, &start, &layout, &params);
        let b = run_case(&half, &truth, &start, &layout, &params);
        let (fa, fb) = (
            a.fit.expect("full brightness fits"),
            b.fit.expect("half brightness fits"),
        );
        println!(
            "brightness 1 / 0.5: error {:.2} / {:.2} px (from {:.2}), quality {:.2} / {:.2}",
            a.after, b.after, a.before, fa.quality, fb.quality
        );
        assert!(
            b.after < 1.0 && b.after < a.after + 0.3,
            "half brightness: {:.2} px vs {:.2}",
            b.after,
            a.after
        );
        // An 8-bit view of the dim frame gives the same fit as its f32 copy.
        let mut ws = MouthWorkspace::new();
        let c = fit_lips_with(
            &mut ws,
            &Rgb8::new(256, 256, &dim),
            &start,
            &layout,
            &params,
        )
        .unwrap();
        assert!((c.upper[0] - fb.upper[0]).abs() < 1e-3 && (c.lower[0] - fb.lower[0]).abs() < 1e-3);
    }
}

const STILLS: &str = "/work/shared/data/stills";

#[test]
fn real_stills_do_not_get_worse_on_average() {
    let dir = Path::new(STILLS);
    if !dir.is_dir() {
        println!("SKIPPED: {STILLS} does not exist (no annotated real stills here)");
        return;
    }
    let scheme = Scheme::ibug68();
    let layout = MouthLayout::from_scheme(&scheme).unwrap();
    let params = lip_params();
    let mut names: Vec<_> = std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.path())
        .filter(|p| p.extension().is_some_and(|e| e == "pts"))
        .collect();
    names.sort();
    let (mut sum_b, mut sum_a, mut n, mut fitted) = (0.0, 0.0, 0, 0);
    for pts in &names {
        let stem = pts.file_stem().unwrap().to_string_lossy().to_string();
        let Some(img_path) = ["jpg", "png", "ppm"]
            .iter()
            .map(|e| pts.with_extension(e))
            .find(|p| p.exists())
        else {
            continue;
        };
        let truth = Points::read_pts(pts, Some(&scheme))
            .unwrap()
            .placed()
            .unwrap();
        let frame = read_image_rgb(&img_path).unwrap();
        let img = rgb(&frame);
        let width = dist(truth[48], truth[54]);
        let roll = (truth[45][1] - truth[36][1]).atan2(truth[45][0] - truth[36][0]);
        for (k, &dy) in [0.0, 0.08, -0.08].iter().enumerate() {
            let start = perturb(
                &truth,
                &layout,
                roll,
                dy * width,
                0.03 * width,
                0.0,
                1000 + k as u64,
            );
            let c = run_case(&img, &truth, &start, &layout, &params);
            let (a, q) = match &c.fit {
                Some(f) => {
                    fitted += 1;
                    // What the tracker would do: blend by the fit's quality.
                    let mut p = start.clone();
                    adjust_mouth(&mut p, f, &layout, f.quality);
                    (
                        outer_error(&p, &truth, &layout),
                        format!(
                            "q {:.2} cov {:.2} res {:.2} contrast {:.1} (full weight: {:.2})",
                            f.quality, f.coverage, f.residual, f.contrast, c.after
                        ),
                    )
                }
                None => (c.before, "no fit".to_string()),
            };
            println!(
                "{stem:22} mouth {width:5.1} px dy {:+.2}: outer {:.2} -> {:.2} px  {q}",
                dy, c.before, a
            );
            sum_b += c.before / width;
            sum_a += a / width;
            n += 1;
        }
    }
    assert!(n > 0, "no stills read");
    let (b, a) = (sum_b / n as f64, sum_a / n as f64);
    println!(
        "real stills: {n} starts, {fitted} fitted; mean outer error / mouth width {b:.4} -> {a:.4}"
    );
    assert!(
        a <= b * 1.02,
        "the colour fit made real mouths worse: {b:.4} -> {a:.4}"
    );
}

#[test]
#[ignore = "timing: cargo test --release -p mimic-tracker --test mouth_fit -- --ignored --nocapture"]
fn timing_per_call() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    // The mouth at the normalised region's size (~40 px wide): eye distance ~62.
    let pose = FacePose {
        center: [96.0, 80.0],
        eye_distance: 62.0,
        mouth_open: 0.05,
        ..Default::default()
    };
    let truth = face_shape(&pose);
    let frame = render_face(&truth, 192, 192, 2);
    let img = rgb(&frame);
    let start = perturb(&truth, &layout, 0.0, 3.0, 1.0, 0.0, 3);
    let mut ws = MouthWorkspace::new();
    let reps = 20000;
    for (name, use_u8) in [("RgbImage", false), ("Rgb8", true)] {
        let t = std::time::Instant::now();
        let mut q = 0.0;
        for _ in 0..reps {
            let f = if use_u8 {
                fit_lips_with(
                    &mut ws,
                    &Rgb8::new(192, 192, &frame.rgb),
                    &start,
                    &layout,
                    &params,
                )
            } else {
                fit_lips_with(&mut ws, &img, &start, &layout, &params)
            };
            let f = f.unwrap();
            let mut p = start.clone();
            adjust_mouth(&mut p, &f, &layout, f.quality);
            q += p[57][1];
        }
        let us = t.elapsed().as_secs_f64() * 1e6 / reps as f64;
        println!(
            "fit_lips_with + adjust_mouth ({name}, mouth {:.0} px): {us:.1} µs per call ({q:.0})",
            dist(truth[48], truth[54])
        );
    }
}

#[test]
#[ignore = "debug: writes likelihood maps to /tmp/mouth_debug"]
fn debug_dump_likelihood() {
    let layout = MouthLayout::from_scheme(&Scheme::ibug68()).unwrap();
    let params = lip_params();
    std::fs::create_dir_all("/tmp/mouth_debug").unwrap();
    let mut cases: Vec<(String, RgbImage, Vec<[f64; 2]>)> = vec![];
    let pose = FacePose {
        center: [128.0, 100.0],
        eye_distance: 90.0,
        mouth_open: 0.06,
        ..Default::default()
    };
    let truth = face_shape(&pose);
    cases.push((
        "syn_open".into(),
        rgb(&render_face(&truth, 256, 256, 3)),
        truth,
    ));
    if let Ok(list) = std::env::var("MOUTH_STILLS") {
        for stem in list.split(',') {
            let pts = Path::new(STILLS).join(format!("{stem}.pts"));
            let img_path = ["jpg", "png", "ppm"]
                .iter()
                .map(|e| pts.with_extension(e))
                .find(|p| p.exists())
                .unwrap();
            let truth = Points::read_pts(&pts, Some(&Scheme::ibug68()))
                .unwrap()
                .placed()
                .unwrap();
            cases.push((
                stem.to_string(),
                rgb(&read_image_rgb(&img_path).unwrap()),
                truth,
            ));
        }
    }
    for (name, img, truth) in cases {
        let mut ws = MouthWorkspace::new();
        let r = fit_lips_explained(&mut ws, &img, &truth, &layout, &params);
        println!("{name}: {r:?}");
        {
            let xs = truth[48..68].iter().map(|p| p[0]);
            let ys = truth[48..68].iter().map(|p| p[1]);
            let (x0, x1) = (
                xs.clone().fold(f64::INFINITY, f64::min),
                xs.fold(f64::NEG_INFINITY, f64::max),
            );
            let (y0, y1) = (
                ys.clone().fold(f64::INFINITY, f64::min),
                ys.fold(f64::NEG_INFINITY, f64::max),
            );
            let m = 0.3 * (x1 - x0);
            let (x0, y0) = ((x0 - m).max(0.0) as u32, (y0 - m).max(0.0) as u32);
            let (x1, y1) = (
                ((x1 + m) as u32).min(img.width as u32 - 1),
                ((y1 + m) as u32).min(img.height as u32 - 1),
            );
            let sc = (300.0 / (x1 - x0) as f64).max(1.0);
            let (w, h) = (
                ((x1 - x0) as f64 * sc) as u32,
                ((y1 - y0) as f64 * sc) as u32,
            );
            let mut out = image::RgbImage::new(w, h);
            for y in 0..h {
                for x in 0..w {
                    let p = img.sample(
                        x0 as f32 + x as f32 / sc as f32,
                        y0 as f32 + y as f32 / sc as f32,
                    );
                    out.put_pixel(x, y, image::Rgb([p[0] as u8, p[1] as u8, p[2] as u8]));
                }
            }
            let mut mark = |q: [f64; 2], c: [u8; 3]| {
                let (cx, cy) = (
                    ((q[0] - x0 as f64) * sc) as i64,
                    ((q[1] - y0 as f64) * sc) as i64,
                );
                for dx in -1..=1 {
                    for dy in -1..=1 {
                        let (x, y) = (cx + dx, cy + dy);
                        if x >= 0 && y >= 0 && (x as u32) < w && (y as u32) < h {
                            out.put_pixel(x as u32, y as u32, image::Rgb(c));
                        }
                    }
                }
            };
            for p in &truth[48..68] {
                mark(*p, [0, 255, 0]);
            }
            if let Ok(f) = &r {
                for q in f.curve(false, 40).into_iter().chain(f.curve(true, 40)) {
                    mark(q, [0, 128, 255]);
                }
            }
            out.save(format!("/tmp/mouth_debug/{name}_crop.png"))
                .unwrap();
        }
        let (lik, rows, cols) = ws.likelihood();
        if rows == 0 {
            continue;
        }
        let s = 6u32;
        let mut out = image::RgbImage::new(cols as u32 * s, rows as u32 * s);
        for j in 0..cols {
            for i in 0..rows {
                let v = ((lik[j * rows + i] + 0.5) / 2.0 * 255.0).clamp(0.0, 255.0) as u8;
                for dx in 0..s {
                    for dy in 0..s {
                        out.put_pixel(j as u32 * s + dx, i as u32 * s + dy, image::Rgb([v, v, v]));
                    }
                }
            }
        }
        out.save(format!("/tmp/mouth_debug/{name}.png")).unwrap();
    }
}
