//! Timing of the Gabor jet core, single thread:
//! `cargo run --release -p mimic-tracker --example bench_jets`
//!
//! Prints the median over repeated runs of: the transform of one frame (256×256,
//! 360×288, 640×480), one jet lookup at a random sub-pixel point, one eq. 5 similarity
//! of normalised jets, and one warp of a 256×256 region; plus the worst relative error
//! against the direct convolution at a few points, so that speed is never reported
//! without its accuracy.

use mimic_tracker::gabor::{jet_direct, GaborParams, JetTransform};
use mimic_tracker::image::{GrayImage, SimilarityTransform};
use mimic_tracker::jet::{similarity, Jet, NormJet};
use std::hint::black_box;
use std::time::Instant;

/// Small deterministic generator (no dependency in the example).
struct Lcg(u64);
impl Lcg {
    fn next_f32(&mut self) -> f32 {
        self.0 = self
            .0
            .wrapping_mul(6364136223846793005)
            .wrapping_add(1442695040888963407);
        (self.0 >> 40) as f32 / (1u64 << 24) as f32
    }
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.partial_cmp(b).unwrap());
    v[v.len() / 2]
}

/// A frame with both texture and smooth structure.
fn frame(w: usize, h: usize, seed: u64) -> GrayImage {
    let mut rng = Lcg(seed);
    let (cx, cy) = (w as f32 / 2.0, h as f32 / 2.0);
    GrayImage::from_fn(w, h, |x, y| {
        let (dx, dy) = (
            (x as f32 - cx) / (0.3 * w as f32),
            (y as f32 - cy) / (0.4 * h as f32),
        );
        let face = 120.0 / (1.0 + ((dx * dx + dy * dy - 1.0) * 10.0).exp());
        60.0 + face + 40.0 * rng.next_f32()
    })
}

fn main() {
    let params = GaborParams::default();
    println!("Gabor jet core, one thread; medians");
    for &(w, h, reps) in &[
        (256usize, 256usize, 400usize),
        (360, 288, 300),
        (640, 480, 100),
    ] {
        time_frame_size(w, h, reps, &params);
    }
    time_similarity(&params);
    time_warp();
}

/// The transform of a `w × h` frame (median of `reps`), jet lookups at random and
/// at clustered points, and the worst error against the direct convolution.
fn time_frame_size(w: usize, h: usize, reps: usize, params: &GaborParams) {
    let img = frame(w, h, 7);
    let t0 = Instant::now();
    let mut tr = JetTransform::new(w, h, params);
    let plan_ms = t0.elapsed().as_secs_f64() * 1e3;
    let mut field = tr.new_field();
    for _ in 0..10 {
        tr.transform_into(&img, &mut field);
    }
    let mut times = Vec::with_capacity(reps);
    for _ in 0..reps {
        let t = Instant::now();
        tr.transform_into(black_box(&img), &mut field);
        times.push(t.elapsed().as_secs_f64());
    }
    let t_transform = median(times);

    // Lookups at random sub-pixel points, in batches.
    let mut rng = Lcg(3);
    let pts: Vec<(f32, f32)> = (0..4096)
        .map(|_| {
            (
                rng.next_f32() * (w - 1) as f32,
                rng.next_f32() * (h - 1) as f32,
            )
        })
        .collect();
    let t_lookup = time_lookups(&field, &pts);
    // The search's pattern: 38 feature points, ~50 probes each within ±8 px.
    let mut cl = Vec::new();
    for _ in 0..38 {
        let (cx, cy) = (
            20.0 + rng.next_f32() * (w - 41) as f32,
            20.0 + rng.next_f32() * (h - 41) as f32,
        );
        for _ in 0..50 {
            cl.push((
                cx + 16.0 * rng.next_f32() - 8.0,
                cy + 16.0 * rng.next_f32() - 8.0,
            ));
        }
    }
    let t_clustered = time_lookups(&field, &cl);

    let mut worst = 0.0f64;
    for &(x, y) in pts
        .iter()
        .filter(|p| p.0 > 20.0 && p.1 > 20.0 && p.0 < w as f32 - 21.0 && p.1 < h as f32 - 21.0)
        .take(4)
    {
        let (a, b) = (field.jet_at(x, y), jet_direct(&img, x, y, params));
        let num: f64 =
            a.0.iter()
                .zip(&b.0)
                .map(|(p, q)| ((p - q).norm() as f64).powi(2))
                .sum();
        worst = worst.max(num.sqrt() / b.norm() as f64);
    }
    let (nx, ny) = tr.fft_size();
    let grids: Vec<String> = (0..4)
        .map(|nu| format!("{:.2}", tr.grid_spacing(nu).0))
        .collect();
    println!(
        "{w:>4}x{h:<4} transform {:8.1} µs   jet_at {:6.1} ns random, {:6.1} ns clustered   (FFT {nx}x{ny}, grid spacing {} px, plan {:.1} ms, worst rel. error {:.1e})",
        t_transform * 1e6,
        t_lookup * 1e9,
        t_clustered * 1e9,
        grids.join("/"),
        plan_ms,
        worst
    );
}

/// Seconds per jet lookup at `pts` (median of 30 batches).
fn time_lookups(field: &mimic_tracker::gabor::JetField, pts: &[(f32, f32)]) -> f64 {
    let mut batch = Vec::new();
    for _ in 0..30 {
        let t = Instant::now();
        let mut acc = 0.0f32;
        for &(x, y) in pts {
            acc += black_box(field.jet_at(x, y)).0[7].re;
        }
        black_box(acc);
        batch.push(t.elapsed().as_secs_f64() / pts.len() as f64);
    }
    median(batch)
}

/// Eq. 5 on normalised jets and on raw jets.
fn time_similarity(params: &GaborParams) {
    let img = frame(256, 256, 1);
    let mut tr = JetTransform::new(256, 256, params);
    let field = tr.transform(&img);
    let jets: Vec<Jet> = (0..1024)
        .map(|i| field.jet_at((i % 200) as f32 + 20.5, (i / 200) as f32 * 30.0 + 20.0))
        .collect();
    let normed: Vec<NormJet> = jets.iter().map(NormJet::new).collect();
    let mut tn = Vec::new();
    let mut tr_ = Vec::new();
    for _ in 0..30 {
        let t = Instant::now();
        let mut s = 0.0;
        for n in &normed {
            s += black_box(&normed[0]).dot(n);
        }
        black_box(s);
        tn.push(t.elapsed().as_secs_f64() / normed.len() as f64);
        let t = Instant::now();
        let mut s = 0.0;
        for j in &jets {
            s += similarity(black_box(&jets[0]), j);
        }
        black_box(s);
        tr_.push(t.elapsed().as_secs_f64() / jets.len() as f64);
    }
    println!(
        "similarity: normalised dot {:.1} ns, from raw jets {:.1} ns",
        median(tn) * 1e9,
        median(tr_) * 1e9
    );
}

/// One warp of a 256×256 region out of a 640×480 frame.
fn time_warp() {
    let big = frame(640, 480, 2);
    let t = SimilarityTransform::centered((320.0, 240.0), (128.0, 128.0), 1.3, 0.2);
    let mut out = GrayImage::new(256, 256);
    let mut tw = Vec::new();
    for _ in 0..200 {
        let s = Instant::now();
        big.warp_similarity_into(black_box(&t), &mut out);
        tw.push(s.elapsed().as_secs_f64());
    }
    println!(
        "warp_similarity 640x480 → 256x256: {:.1} µs",
        median(tw) * 1e6
    );
}
