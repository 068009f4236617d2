//! Development harness: the bench's "face hidden for 1 s" case on franck (enrolled
//! on frame 0 from the reference, started from it, the face replaced by a plain
//! colour in frames 100–124), printed frame by frame after the face comes back:
//! found, detected, confidence, median similarity, NME.
//!
//!   cargo run --release -p mimic-tracker --example hidden_diag -- DATA [SPACING]
//!
//! SPACING: the tracker's `jet_spacing`, four numbers joined by ',' (the default
//! if left out).

use std::path::Path;

use mimic_formats::{Ref68, Scheme};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::metrics;
use mimic_tracker::pipeline::{enroll_jets, Reference, Tracker, TrackerParams};
use mimic_tracker::source::{self, InputSpec};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let Some(data) = args.first() else {
        eprintln!("usage: hidden_diag DATA [SPACING]");
        std::process::exit(2);
    };
    let mut params = TrackerParams::default();
    if let Some(s) = args.get(1) {
        let v: Vec<f64> = s.split(',').map(|x| x.parse().expect("a number")).collect();
        params.jet_spacing = v.try_into().expect("four spacings");
    }
    let dir = Path::new(data).join("video");
    let scheme = Scheme::paper38();
    let reference = Ref68::read(dir.join("franck.ref68.csv")).expect("reference");
    let truth: Vec<Vec<[f64; 2]>> = reference
        .frames
        .iter()
        .map(|f| scheme.from_ibug68(&f.points).unwrap_or_default())
        .collect();
    let eyes = metrics::eye_corners(&scheme).expect("eye corners");
    let all: Vec<usize> = (0..scheme.len()).collect();
    let path = dir.join("franck.webm");
    let mut src = source::open(&InputSpec::parse(path.to_str().unwrap()).unwrap(), 25.0).unwrap();
    let mut frames = vec![];
    while frames.len() < 250 {
        match src.next_frame().unwrap() {
            Some(f) => frames.push(f),
            None => break,
        }
    }
    let gabor = GaborParams::default();
    let f0 = &frames[0];
    let g0 = GrayImage::from_rgb8(f0.width as usize, f0.height as usize, &f0.rgb);
    let (jets, _) = enroll_jets(&g0, &truth[0], &params, &gabor).expect("enroll");
    let r = Reference::new(&[(jets, truth[0].clone())], &params).expect("reference");
    let mut t = Tracker::new(r, None, params, gabor).expect("tracker");
    t.set_scheme(&scheme);
    t.init(&truth[0]).expect("init");
    for (k, f) in frames.iter().enumerate() {
        let (w, h) = (f.width as usize, f.height as usize);
        let hidden = (100..125).contains(&k);
        let rgb: Vec<u8> = if hidden {
            f.rgb.chunks(3).flat_map(|_| [40u8, 60, 200]).collect()
        } else {
            f.rgb.clone()
        };
        let r = t.track_rgb(w, h, &rgb);
        if (95..100).contains(&k) || (124..200).contains(&k) {
            let e = if r.success && !hidden {
                metrics::nme(&r.points, &truth[k], &all, eyes)
            } else {
                f64::NAN
            };
            println!(
                "{k:4} found {} detected {} confidence {:.3} median_sim {:.3} nme {e:.4}",
                r.success as u8, r.detected as u8, r.confidence, r.median_similarity
            );
        }
    }
}
