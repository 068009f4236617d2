//! Latency at a camera's pace: frames 33 ms apart (the helpers asleep between
//! them, caches cooled by whatever else runs), one thread against the frame split
//! over two, one frame of each in turn:
//! `cargo run --release -p mimic-tracker --example paced_latency -- [FRAMES] [GAP_MS]`.
//! Prints the median and 99th percentile of a frame's time from its call to its
//! result for both, and the same back to back, for comparison.

use mimic_formats::Scheme;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, Reference, Tracker, TrackerParams};
use mimic_tracker::synthetic::{face_shape, forth_and_back, render_face, FacePose};
use std::time::{Duration, Instant};

fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

fn main() {
    let arg = |k: usize, d: u64| {
        std::env::args()
            .nth(k)
            .map_or(d, |s| s.parse().expect("a number"))
    };
    let (n, gap) = (arg(1, 200) as usize, Duration::from_millis(arg(2, 33)));
    let (w, h) = (256u32, 256u32);
    let pose = |t: f64| FacePose {
        center: [
            128.0 + 11.0 * (t * 0.9).sin(),
            108.0 + 6.0 * (t * 0.7).sin(),
        ],
        eye_distance: 77.0,
        mouth_open: 0.08 * (0.5 + 0.5 * (t * 1.3).sin()),
        ..Default::default()
    };
    let frames: Vec<_> = (0..30)
        .map(|k| render_face(&face_shape(&pose(k as f64 * 0.2)), w, h, 1))
        .collect();
    let scheme = Scheme::paper38();
    let pts = scheme
        .from_ibug68(&face_shape(&pose(0.0)))
        .expect("paper38 from ibug68");
    let (params, gabor) = (TrackerParams::default(), GaborParams::default());
    let f0 = &frames[0];
    let gray = GrayImage::from_rgb8(f0.width as usize, f0.height as usize, &f0.rgb);
    let (jets, _) = enroll_jets(&gray, &pts, &params, &gabor).expect("enrollment");
    let model = std::env::var_os("MODEL").map(|p| {
        let file = mimic_formats::ExpressionModel::read(std::path::Path::new(&p), None)
            .expect("MODEL: an expression model file");
        mimic_tracker::convert::expression_model(&file).expect("MODEL: a usable model")
    });
    let make = |threads: usize| {
        let reference = Reference::new(&[(jets.clone(), pts.clone())], &params).unwrap();
        let mut t = Tracker::new(reference, model.clone(), params.clone(), gabor).unwrap();
        t.set_scheme(&scheme);
        t.set_threads(threads).unwrap();
        t.init(&pts).unwrap();
        t
    };
    let mut trackers = [make(1), make(2)];
    for (name, pause) in [("paced", gap / 2), ("back to back", Duration::ZERO)] {
        let mut lat: [Vec<f64>; 2] = [vec![], vec![]];
        for k in 0..n {
            for (which, t) in trackers.iter_mut().enumerate() {
                std::thread::sleep(pause);
                let f = forth_and_back(&frames, k);
                let s = Instant::now();
                t.track_rgb(f.width as usize, f.height as usize, &f.rgb);
                lat[which].push(s.elapsed().as_secs_f64() * 1e3);
            }
        }
        let [one, two] = lat;
        println!(
            "{name:>13}: one thread {:.3} / {:.3} ms, split over 2 {:.3} / {:.3} ms (median / p99)",
            percentile(one.clone(), 0.5),
            percentile(one, 0.99),
            percentile(two.clone(), 0.5),
            percentile(two, 0.99)
        );
    }
}
