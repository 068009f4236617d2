//! Development harness: tracks a shared-data video under several parameter sets
//! (frames decoded once, configurations run two at a time) and prints the NME
//! summary of each against the reference track, with a per-frame CSV for each.
//!
//!   cargo run --release -p mimic-tracker --example video_diag -- \
//!       DATA/video/franck MODEL.npz|- SCHEME OUT_DIR 'name:key=value,...' ...
//!
//! Keys: mouth, adapt, recheck_below, recheck_every, lost_below, detect_above,
//! region, rms, span, level_lo, level_hi, views (frames joined by '+', enrolled
//! as a bunch from the reference), stills (names in DATA/stills joined by '+',
//! enrolled instead: other people), shift (start offset, px), and more: see `parse_config`.

use std::path::Path;
use std::sync::Arc;

use mimic_formats::{ExpressionModel as ModelFile, Ref68, Scheme};
use mimic_tracker::convert;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::metrics;
use mimic_tracker::pipeline::{enroll_jets, FrameView, Reference, Tracker, TrackerParams};
use mimic_tracker::source::{self, Frame, InputSpec};

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.len() < 5 {
        eprintln!("usage: video_diag DATA/video/NAME MODEL.npz|- SCHEME OUT_DIR 'name:key=value,...' ... (see the file's header)");
        std::process::exit(2);
    }
    let (video, model, scheme, out) = (&args[0], &args[1], &args[2], &args[3]);
    let scheme = Scheme::builtin(scheme).expect("scheme");
    let reference = Ref68::read(format!("{video}.ref68.csv")).expect("reference");
    let path = ["webm", "mp4"]
        .iter()
        .map(|e| format!("{video}.{e}"))
        .find(|p| Path::new(p).exists())
        .expect("video");
    let mut src = source::open(&InputSpec::parse(&path).unwrap(), 25.0).unwrap();
    let mut frames: Vec<Frame> = vec![];
    while let Some(f) = src.next_frame().unwrap() {
        frames.push(f);
    }
    let frames = Arc::new(frames);
    // DATA/video/NAME → DATA/stills, for enrollments of other people (`stills=`).
    let stills_dir = Path::new(video)
        .parent()
        .and_then(Path::parent)
        .unwrap_or(Path::new("."))
        .join("stills");
    let truth: Arc<Vec<Option<Vec<[f64; 2]>>>> = Arc::new(
        reference
            .frames
            .iter()
            .map(|f| {
                f.found
                    .then(|| scheme.from_ibug68(&f.points).ok())
                    .flatten()
            })
            .collect(),
    );
    let model = if model == "-" {
        None
    } else {
        Some(convert::expression_model(&ModelFile::read(model, None).unwrap()).unwrap())
    };
    std::fs::create_dir_all(out).unwrap();
    let configs: Vec<String> = args[4..].to_vec();
    let mut results = vec![String::new(); configs.len()];
    for chunk in configs.chunks(2).enumerate() {
        let handles: Vec<_> = chunk
            .1
            .iter()
            .cloned()
            .map(|c| {
                let (frames, truth, model, scheme, out) = (
                    frames.clone(),
                    truth.clone(),
                    model.clone(),
                    scheme.clone(),
                    out.clone(),
                );
                let stills_dir = stills_dir.clone();
                std::thread::spawn(move || {
                    run(&c, &frames, &truth, model, &scheme, &out, &stills_dir)
                })
            })
            .collect();
        for (k, h) in handles.into_iter().enumerate() {
            results[chunk.0 * 2 + k] = h.join().unwrap();
            eprintln!("{}", results[chunk.0 * 2 + k]);
        }
    }
    for r in results {
        println!("{r}");
    }
}

/// One configuration of the harness: the tracker's parameters and how it starts.
struct DiagConfig {
    params: TrackerParams,
    /// Frames whose reference points enroll the person.
    views: Vec<usize>,
    use_model: bool,
    /// Pixels added to both coordinates of the starting points.
    shift: f64,
    /// Annotated stills (other people) to enroll instead of the views.
    stills: Vec<String>,
    /// Two threads, each frame's jets made beside the last one's search
    /// (`Tracker::track_view_ahead`).
    ahead: bool,
}

/// `key=value,…` of a configuration (`NAME:key=value,…`) over the defaults.
fn parse_config(kv: &str) -> DiagConfig {
    let mut p = TrackerParams::default();
    let mut views = vec![0usize];
    let mut use_model = true;
    let mut shift = 0.0;
    let mut stills: Vec<String> = vec![];
    let mut ahead = false;
    for item in kv.split(',').filter(|s| !s.is_empty()) {
        let (k, v) = item.split_once('=').expect("key=value");
        let f = || v.parse::<f64>().expect("number");
        match k {
            "mouth" => p.mouth = v == "1",
            "ahead" => ahead = v == "1",
            "adapt" => p.adapt = v == "1",
            "model" => use_model = v == "1",
            "recheck_below" => p.recheck_below = f() as f32,
            "recheck_margin" => p.recheck_margin = f() as f32,
            "sigma" => p.adjust.sigma_limit = f(),
            "prior_var" => p.adjust.prior_var = f(),
            "tukey" => p.adjust.robust = mimic_tracker::model::RobustLoss::Tukey { c: f() },
            "gate" => p.adjust.prior_gate = if f() > 0.0 { Some(f()) } else { None },
            "shift" => shift = f(),
            "stills" => stills = v.split('+').map(String::from).collect(),
            "recentre" => p.recentre_model = v == "1",
            "candidates" => p.detect_candidates = f() as usize,
            "recheck_every" => p.recheck_every = f() as u64,
            "lost_below" => p.lost_below = f() as f32,
            "detect_above" => p.detect_above = f() as f32,
            "region" => p.region_size = f() as usize,
            "rms" => p.rms_radius = f(),
            "span" => p.similarity_span = f() as f32,
            "level_lo" => p.level_range[0] = f() as f32,
            "level_hi" => p.level_range[1] = f() as f32,
            "adapt_rate" => p.adapt_rate = f() as f32,
            "adapt_above" => p.adapt_above = f() as f32,
            "steps" => p.search.max_steps = f() as usize,
            "r_max" => p.grid.r_max = f() as f32,
            "views" => views = v.split('+').map(|x| x.parse().unwrap()).collect(),
            _ => panic!("unknown key {k}"),
        }
    }
    DiagConfig {
        params: p,
        views,
        use_model,
        shift,
        stills,
        ahead,
    }
}

/// The enrolled views: the video's frames `views` at their reference points, or
/// the annotated `stills` when there are any.
fn enroll(
    views: &[usize],
    stills: &[String],
    frames: &[Frame],
    truth: &[Option<Vec<[f64; 2]>>],
    scheme: &Scheme,
    stills_dir: &Path,
    p: &TrackerParams,
) -> Vec<(Vec<mimic_tracker::jet::Jet>, Vec<[f64; 2]>)> {
    let gabor = GaborParams::default();
    let gray = |f: &Frame| GrayImage::from_rgb8(f.width as usize, f.height as usize, &f.rgb);
    let enrolled: Vec<_> = views
        .iter()
        .map(|&v| {
            let pts = truth[v].clone().expect("view has a reference");
            (
                enroll_jets(&gray(&frames[v]), &pts, p, &gabor).unwrap().0,
                pts,
            )
        })
        .collect();
    let mut enrolled = enrolled;
    if !stills.is_empty() {
        // Other people's faces, from the annotated stills (ibug68 .pts).
        let dir = stills_dir;
        enrolled = stills
            .iter()
            .map(|stem| {
                let img = ["jpg", "png", "ppm"]
                    .iter()
                    .map(|e| dir.join(format!("{stem}.{e}")))
                    .find(|p| p.exists())
                    .expect("still");
                let frame = source::read_image_rgb(&img).unwrap();
                let p68 = mimic_formats::Points::read_pts(
                    dir.join(format!("{stem}.pts")),
                    Some(&Scheme::ibug68()),
                )
                .unwrap()
                .placed()
                .unwrap();
                let pts = scheme.from_ibug68(&p68).unwrap();
                (enroll_jets(&gray(&frame), &pts, p, &gabor).unwrap().0, pts)
            })
            .collect();
    }
    enrolled
}

fn run(
    config: &str,
    frames: &[Frame],
    truth: &[Option<Vec<[f64; 2]>>],
    model: Option<mimic_tracker::model::ExpressionModel>,
    scheme: &Scheme,
    out: &str,
    stills_dir: &Path,
) -> String {
    let (name, kv) = config.split_once(':').unwrap_or((config, ""));
    let DiagConfig {
        params: p,
        views,
        use_model,
        shift,
        stills,
        ahead,
    } = parse_config(kv);
    let gabor = GaborParams::default();
    let gray = |f: &Frame| GrayImage::from_rgb8(f.width as usize, f.height as usize, &f.rgb);
    let enrolled = enroll(&views, &stills, frames, truth, scheme, stills_dir, &p);
    let reference = Reference::new(&enrolled, &p).unwrap();
    let mut t = Tracker::new(reference, if use_model { model } else { None }, p, gabor).unwrap();
    t.set_scheme(scheme);
    let start: Vec<[f64; 2]> = truth[0]
        .as_ref()
        .unwrap()
        .iter()
        .map(|q| [q[0] + shift, q[1] + shift])
        .collect();
    t.init(&start).unwrap();
    if ahead {
        t.set_threads(2).unwrap();
    }
    let eyes = metrics::eye_corners(scheme).expect("the scheme names its outer eye corners");
    let inner = metrics::inner_points(scheme);
    let mut rows = String::from("frame,success,nme_inner,confidence,median_similarity,detected,oracle_tracked,oracle_truth,eyes_tracked,eyes_truth,e_max_sigma,e_norm_sigma\n");
    let params = t.params.clone();
    let mut transform = mimic_tracker::gabor::JetTransform::with_options(
        params.region_size,
        params.region_size,
        &gabor,
        &params.transform_options(),
    );
    let mut region = GrayImage::new(params.region_size, params.region_size);
    let mut nmes = vec![];
    let mut points = String::new();
    let clock = std::time::Instant::now();
    for (k, f) in frames.iter().enumerate() {
        let r = if ahead {
            t.track_view_ahead(f.into(), frames.get(k + 1).map(FrameView::from))
        } else {
            t.track_view(f.into())
        };
        points.push_str(&format!("{k}"));
        for q in &r.points {
            points.push_str(&format!(",{:.2},{:.2}", q[0], q[1]));
        }
        points.push('\n');
        let Some(Some(gt)) = truth.get(k) else {
            continue;
        };
        let e = if r.success {
            metrics::nme(&r.points, gt, &inner, eyes)
        } else {
            f64::INFINITY
        };
        nmes.push(e);
        // Oracle: enrolled similarity at the tracked and at the true points, in the
        // region of this frame's pose.
        let gray_frame = gray(f);
        gray_frame.warp_similarity_into(
            &mimic_tracker::pipeline::region_to_image(&r.pose),
            &mut region,
        );
        let field = transform.transform(&region);
        let sims = |pts: &[[f64; 2]], idx: &mut dyn Iterator<Item = usize>| -> f32 {
            let mut v: Vec<f32> = idx
                .map(|i| {
                    let q = r.pose.apply(pts[i]);
                    t.reference()
                        .similarity(i, &field.jet_at(q[0] as f32, q[1] as f32).normalized())
                        .0
                })
                .collect();
            v.sort_by(|a, b| a.total_cmp(b));
            v.iter().sum::<f32>() / v.len() as f32
        };
        let (ot, og) = (
            sims(&r.points, &mut inner.iter().copied()),
            sims(gt, &mut inner.iter().copied()),
        );
        let (et, eg) = if gt.len() == 68 {
            (sims(&r.points, &mut (36..48)), sims(gt, &mut (36..48)))
        } else {
            (0.0, 0.0)
        };
        // The expression in units of the model's σ: the largest |e_i|/σ_i and the
        // vector's length (a shape cue beside the jets' similarity).
        let (e_max, e_norm) = match (&r.e, t.model()) {
            (Some(ev), Some(m)) => {
                let z: Vec<f64> = ev.iter().zip(m.sigma()).map(|(a, s)| a / s).collect();
                (
                    z.iter().fold(0.0f64, |a, b| a.max(b.abs())),
                    z.iter().map(|v| v * v).sum::<f64>().sqrt(),
                )
            }
            _ => (f64::NAN, f64::NAN),
        };
        rows.push_str(&format!(
            "{k},{},{e:.5},{:.4},{:.4},{},{ot:.4},{og:.4},{et:.4},{eg:.4},{e_max:.3},{e_norm:.3}\n",
            r.success as u8, r.confidence, r.median_similarity, r.detected as u8
        ));
    }
    let secs = clock.elapsed().as_secs_f64();
    std::fs::write(format!("{out}/{name}.csv"), rows).unwrap();
    std::fs::write(format!("{out}/{name}.points.csv"), points).unwrap();
    let n = nmes.len() as f64;
    let finite: Vec<f64> = nmes.iter().copied().filter(|v| v.is_finite()).collect();
    let mean = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
    let fail = nmes.iter().filter(|v| !(**v <= 0.08)).count() as f64 / n;
    let lost = nmes.iter().filter(|v| !v.is_finite()).count();
    format!(
        "{name:>14}: inner mean {mean:.4} failures {:.2}% lost {lost} ({:.0} fps)",
        fail * 100.0,
        frames.len() as f64 / secs
    )
}
