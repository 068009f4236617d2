//! The tracker's per-frame reads of the RGB frame alone, one thread: the warp of a
//! 640×480 frame into the 160×160 region (turned by 0.1 rad, the face ~1.6× the
//! region) and the mouth's colour samples (a 57-column grid, four sub-samples each).
//! `cargo run --release -p mimic-tracker --example bench_warp`.
//!
//! Prints the median time of each over many repetitions, and a checksum of the
//! output, so that a faster build can be checked to give the very same numbers.

use mimic_tracker::image::{warp_rgb8_to_gray, ColourSource, GrayImage, Rgb8, SimilarityTransform};
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let (w, h) = (640usize, 480usize);
    let mut seed = 12345u64;
    let rgb: Vec<u8> = (0..3 * w * h)
        .map(|_| {
            seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
            (seed >> 56) as u8
        })
        .collect();
    let (c, s) = (1.6f32 * 0.1f32.cos(), 1.6f32 * 0.1f32.sin());
    let t = SimilarityTransform {
        a: c,
        b: s,
        tx: 200.0,
        ty: 100.0,
    };
    let mut out = GrayImage::new(160, 160);
    let mut warp = vec![];
    for _ in 0..2000 {
        let t0 = Instant::now();
        warp_rgb8_to_gray(black_box(&rgb), w, h, &t, &mut out);
        warp.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    let img = Rgb8::new(w, h, &rgb);
    let mut line = vec![[0.0f32; 3]; 40];
    let mut mouth = vec![];
    for _ in 0..2000 {
        let t0 = Instant::now();
        for j in 0..57 {
            for (du, dv) in [(-0.4f32, -0.4f32), (0.4, -0.4), (-0.4, 0.4), (0.4, 0.4)] {
                let start = [
                    300.0 + j as f32 * 1.6 * c + du,
                    300.0 + j as f32 * 1.6 * s + dv,
                ];
                img.accumulate_line(start, [-1.6 * s, 1.6 * c], 0.25, black_box(&mut line));
            }
        }
        mouth.push(t0.elapsed().as_secs_f64() * 1e6);
    }
    let sum: f64 = out.data.iter().map(|&v| v as f64).sum::<f64>()
        + line.iter().flatten().map(|&v| v as f64).sum::<f64>();
    println!(
        "warp 640x480 -> 160x160: {:.1} us, mouth samples (57x40x4): {:.1} us, checksum {sum:.6}",
        median(warp),
        median(mouth)
    );
}
