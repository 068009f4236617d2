//! The tracker's per-frame jet transform alone (its region size and options), one
//! thread: `cargo run --release -p mimic-tracker --example bench_region`.
//!
//! Prints the median time of a transform and of a fused similarity, and a checksum
//! of the jets at fixed points, so that a faster build can be checked to give the
//! very same numbers.

use mimic_tracker::gabor::{GaborParams, JetLanes, JetTransform};
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::TrackerParams;
use std::hint::black_box;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let p = TrackerParams::default();
    let n = p.region_size;
    let mut seed = 12345u64;
    let img = GrayImage::from_fn(n, n, |x, y| {
        seed = seed.wrapping_mul(6364136223846793005).wrapping_add(1);
        let r = ((x as f32 - 80.0).powi(2) + (y as f32 - 80.0).powi(2)).sqrt();
        100.0 + 80.0 * (r * 0.2).sin() + ((seed >> 40) as f32 / 16777216.0) * 30.0
    });
    let gabor = GaborParams::default();
    let mut t = JetTransform::with_options(n, n, &gabor, &p.transform_options());
    let mut field = t.new_field();
    let mut times = vec![];
    for _ in 0..400 {
        let s = Instant::now();
        t.transform_into(black_box(&img), &mut field);
        times.push(s.elapsed().as_secs_f64() * 1e6);
    }
    let mut sum = 0u64;
    for k in 0..200 {
        let (x, y) = (20.0 + (k % 20) as f32 * 6.1, 20.0 + (k / 20) as f32 * 12.3);
        for v in field.jet_at(x, y).0 {
            sum = sum.wrapping_mul(31).wrapping_add(v.re.to_bits() as u64);
            sum = sum.wrapping_mul(31).wrapping_add(v.im.to_bits() as u64);
        }
    }
    let target = [JetLanes::from_jet(&field.jet_at(80.0, 80.0))];
    let mut stimes = vec![];
    for _ in 0..50 {
        let s = Instant::now();
        let mut acc = 0.0;
        for k in 0..1000 {
            acc += field.best_similarity(
                40.0 + (k % 40) as f32 * 0.5,
                60.0 + (k / 40) as f32 * 0.5,
                &target,
            );
        }
        black_box(acc);
        // 1000 calls: seconds × 1e6 is nanoseconds a call.
        stimes.push(s.elapsed().as_secs_f64() * 1e6);
    }
    println!(
        "region {n}x{n}: transform {:.1} us, similarity {:.1} ns, jets checksum {sum:016x}",
        median(times),
        median(stimes)
    );
}
