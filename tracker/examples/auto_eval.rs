//! Development harness for the automatic front end: every clip given, no
//! enrollment, no start; per clip NME against the dlib reference (paper38 from the
//! 68 points, outer-eye-corner distance), failures, after-frame-250 mean, and the
//! honesty figures (off frames flagged; trusted frames off).
//! Usage: auto_eval CLIP.mp4... [--max N] [--set k=v]
use mimic_formats::{Ref68, Scheme};
use mimic_tracker::auto::{FaceTracker, Mode};
use mimic_tracker::load::{load_tracker, TrackerFiles};
use mimic_tracker::pipeline::{FrameView, TrackerParams};
use mimic_tracker::source::{open, InputSpec};
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 2 {
        eprintln!("usage: auto_eval CLIP... [--max N] [--set k=v] (the embedded defaults)");
        std::process::exit(2);
    }
    let mut max = u64::MAX;
    let mut clips = vec![];
    let mut sets: Vec<(String, String)> = vec![];
    let mut i = 1;
    while i < a.len() {
        match a[i].as_str() {
            "--max" => {
                max = a[i + 1].parse().unwrap();
                i += 2;
            }
            "--set" => {
                let (k, v) = a[i + 1].split_once('=').unwrap();
                sets.push((k.into(), v.into()));
                i += 2;
            }
            c => {
                clips.push(c.to_string());
                i += 1;
            }
        }
    }
    let scheme = Scheme::builtin("paper38").unwrap();
    let eyes = mimic_tracker::metrics::eye_corners(&scheme).unwrap();
    let all: Vec<usize> = (0..scheme.len()).collect();
    println!("clip frames | mean NME | fail% | mean>=250 | off-flagged% | trusted-off% | lost% | fit-frames% | jets fps | fit ms | views");
    let mut summary = vec![];
    for clip in &clips {
        let ref_path = clip.replace(".mp4", ".ref68.csv").replace(".webm", ".ref68.csv");
        let reference = Ref68::read(&ref_path).unwrap();
        let mut params = TrackerParams::default();
        for (k, v) in &sets {
            if k == "recentre" {
                params.recentre_model = v.parse().unwrap();
            }
        }
        let loaded = load_tracker(
            &TrackerFiles {
                fit: true,
                ..TrackerFiles::default()
            },
            params,
        )
        .unwrap();
        let FaceTracker::Auto(mut tracker) = loaded.tracker else {
            panic!("not the automatic front end")
        };
        for (k, v) in &sets {
            match k.as_str() {
                "verify_every" => tracker.auto.verify_every = v.parse().unwrap(),
                "verify_below" => tracker.auto.verify_below = v.parse().unwrap(),
                "relocate" => tracker.auto.relocate = v.parse().unwrap(),
                "trusted_interval" => tracker.auto.trusted_interval = v.parse().unwrap(),
                "drift" => tracker.auto.drift = v.parse().unwrap(),
                "learn" => tracker.auto.learn = v.parse().unwrap(),
                "max_views" => tracker.auto.max_views = v.parse().unwrap(),
                "recentre" => {}
                "verify_from" => {
                    tracker.auto.verify_from = if v == "jets" {
                        mimic_tracker::auto::VerifyFrom::Jets
                    } else {
                        mimic_tracker::auto::VerifyFrom::LastFit
                    }
                }
                "offset_rate" => tracker.auto.offset_rate = v.parse().unwrap(),
                "view_spacing" => tracker.auto.view_spacing = v.parse().unwrap(),
                _ => panic!("unknown {k}"),
            }
        }
        let mut src = open(&InputSpec::parse(clip).unwrap(), 25.0).unwrap();
        let (mut n, mut sum, mut fails, mut late_sum, mut late_n) = (0u64, 0.0, 0u64, 0.0, 0u64);
        let (mut off, mut off_flagged, mut trusted, mut trusted_off, mut lost, mut fitted) = (0u64, 0u64, 0u64, 0u64, 0u64, 0u64);
        let (mut jets_t, mut jets_n, mut fit_t, mut fit_n) = (0.0, 0u64, 0.0, 0u64);
        let mut csv = String::from("frame,nme,success,confidence,mode,verified,corrected,d\n");
        while let Some(f) = src.next_frame().unwrap() {
            if f.index >= max {
                break;
            }
            let view = FrameView::Rgb {
                width: f.width as usize,
                height: f.height as usize,
                data: &f.rgb,
            };
            let t = Instant::now();
            let r = tracker.track_view(view);
            let dt = t.elapsed().as_secs_f64() * 1e3;
            if r.frame.times.fit_ms > 0.0 {
                fit_t += dt;
                fit_n += 1;
            } else {
                jets_t += dt;
                jets_n += 1;
            }
            fitted += (r.mode == Mode::Fitted) as u64;
            let Some(rf) = reference.frames.get(f.index as usize) else {
                continue;
            };
            if !rf.found {
                continue;
            }
            let truth = scheme.from_ibug68(&rf.points).unwrap();
            let e = if r.frame.success {
                mimic_tracker::metrics::nme(&r.frame.points, &truth, &all, eyes)
            } else {
                f64::INFINITY
            };
            n += 1;
            let failed = e.is_nan() || e > 0.08;
            fails += failed as u64;
            lost += (!r.frame.success) as u64;
            if e.is_finite() {
                sum += e;
            } else {
                sum += 0.0;
            }
            if f.index >= 250 {
                late_n += 1;
                late_sum += if e.is_finite() { e } else { 0.0 };
            }
            let is_trusted = r.frame.success && r.frame.confidence >= 0.5;
            if r.frame.success && e > 0.08 {
                off += 1;
                off_flagged += (!is_trusted) as u64;
            }
            if is_trusted {
                trusted += 1;
                trusted_off += (e > 0.08) as u64;
            }
            csv.push_str(&format!(
                "{},{:.4},{},{:.3},{:?},{},{},{:.4}\n",
                f.index,
                e,
                r.frame.success as u8,
                r.frame.confidence,
                r.mode,
                r.verified as u8,
                r.corrected as u8,
                r.disagreement.unwrap_or(f64::NAN)
            ));
        }
        let found = n - lost;
        let name = std::path::Path::new(clip).file_stem().unwrap().to_string_lossy().to_string();
        let _ = std::fs::write(format!("/tmp/fit/auto_{name}.csv"), csv);
        let mean = sum / found.max(1) as f64;
        let late = if late_n > 0 { late_sum / late_n as f64 } else { f64::NAN };
        println!(
            "{name} {n} | {mean:.4} | {:.1} | {late:.4} | {:.1} | {:.2} | {:.1} | {:.1} | {:.0} | {:.1} | {}",
            100.0 * fails as f64 / n.max(1) as f64,
            100.0 * off_flagged as f64 / off.max(1) as f64,
            100.0 * trusted_off as f64 / trusted.max(1) as f64,
            100.0 * lost as f64 / n.max(1) as f64,
            100.0 * fitted as f64 / (jets_n + fit_n).max(1) as f64,
            1e3 * jets_n as f64 / jets_t.max(1e-9),
            fit_t / fit_n.max(1) as f64,
            tracker.views().len()
        );
        summary.push((mean, fails as f64 / n.max(1) as f64, off, off_flagged, trusted, trusted_off));
    }
    let k = summary.len() as f64;
    let off: u64 = summary.iter().map(|s| s.2).sum();
    let offf: u64 = summary.iter().map(|s| s.3).sum();
    let tr: u64 = summary.iter().map(|s| s.4).sum();
    let tro: u64 = summary.iter().map(|s| s.5).sum();
    println!(
        "MEAN nme {:.4}  fail {:.2}%  worst-fail {:.1}%  off-flagged {:.1}% ({off})  trusted-off {:.2}%",
        summary.iter().map(|s| s.0).sum::<f64>() / k,
        100.0 * summary.iter().map(|s| s.1).sum::<f64>() / k,
        100.0 * summary.iter().map(|s| s.1).fold(0.0, f64::max),
        100.0 * offf as f64 / off.max(1) as f64,
        100.0 * tro as f64 / tr.max(1) as f64
    );
}
