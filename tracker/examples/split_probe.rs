//! Where the host's epochs bite: the tracker's jet transform (its 160×160 region and
//! per-frame options) on one thread, split over two threads, and two independent
//! one-thread transforms at once (one on each thread, through the same pool), in
//! rounds of 50 each:
//! `cargo run --release -p mimic-tracker --example split_probe -- [ROUNDS]`.
//!
//! Prints per round the median times (µs) and the split's and the pair's gain over
//! one thread (the pair's as throughput: two transforms in its time), then how the
//! pair fared in the rounds where the split was no faster than ×1.3. A split shares
//! its data between the cores (the spectrum, the grids, the field); the pair shares
//! none, so a round where the split falls and the pair does not is one where data
//! crossing the cores became slow, not the cores.

use mimic_tracker::gabor::{GaborParams, JetField, JetTransform};
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::TrackerParams;
use mimic_tracker::workers::Workers;
use std::time::Instant;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn main() {
    let rounds: usize = std::env::args()
        .nth(1)
        .map_or(40, |s| s.parse().expect("ROUNDS: a number"));
    let img = GrayImage::from_fn(160, 160, |x, y| {
        ((x * 7 + y * 13) % 23) as f32 + (x as f32 * 0.3).sin() * 40.0
    });
    let opt = TrackerParams::default().transform_options();
    let make = |threads: usize| -> (JetTransform, JetField) {
        let mut t = JetTransform::with_options(160, 160, &GaborParams::default(), &opt);
        if threads > 1 {
            t.set_workers(Workers::new(threads).expect("two threads"));
        }
        let f = t.new_field();
        (t, f)
    };
    let mut one = make(1);
    let mut split = make(2);
    let mut pair = [make(1), make(1)];
    let pool = Workers::new(2).expect("two threads");
    let time = |f: &mut dyn FnMut()| {
        let s = Instant::now();
        f();
        s.elapsed().as_secs_f64() * 1e6
    };
    let mut gains = vec![];
    for _ in 0..rounds {
        let (mut a, mut b, mut c) = (vec![], vec![], vec![]);
        for _ in 0..50 {
            a.push(time(&mut || one.0.transform_into(&img, &mut one.1)));
            b.push(time(&mut || split.0.transform_into(&img, &mut split.1)));
            c.push(time(&mut || {
                pool.each(pair.iter_mut(), |_, p| p.0.transform_into(&img, &mut p.1))
            }));
        }
        let (a, b, c) = (median(a), median(b), median(c));
        println!(
            "one {a:.0}  split {b:.0}  pair {c:.0} µs   split ×{:.2}  pair ×{:.2}",
            a / b,
            2.0 * a / c
        );
        gains.push((a / b, 2.0 * a / c));
    }
    let (bad, good): (Vec<_>, Vec<_>) = gains.iter().partition(|g| g.0 < 1.3);
    let mean = |v: &[&(f64, f64)], k: usize| {
        v.iter()
            .map(|g| if k == 0 { g.0 } else { g.1 })
            .sum::<f64>()
            / v.len().max(1) as f64
    };
    println!(
        "rounds with the split at most ×1.3: {} of {rounds} (split ×{:.2}, pair ×{:.2} there); the others: split ×{:.2}, pair ×{:.2}",
        bad.len(),
        mean(&bad, 0),
        mean(&bad, 1),
        mean(&good, 0),
        mean(&good, 1)
    );
}
