//! `mimic-bench` (also run as `tracker bench`): speed, accuracy on real video,
//! exact ground truth from warped stills, and robustness — each a number, written
//! as JSON and a Markdown table, with per-frame NME CSVs that `bench/plot.py` turns
//! into PNGs. A harness of its own, outside the shipping `tracker` binary: it knows
//! the shared data's file names and draws synthetic faces.
//!
//! Conventions: NME is the mean point distance divided by the reference's
//! outer-eye-corner distance; a frame the tracker calls lost counts as NME = ∞
//! (a failure). "inner" is the iBUG 49 (68 without the jaw and the two inner
//! mouth corners) for ibug68, and every non-contour point for other schemes.

mod people;

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use std::time::Instant;

use clap::Parser;
use mimic_formats::{ExpressionModel as ModelFile, Points, Ref68, Scheme};
use mimic_tracker::convert;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::metrics::{self, dist, inner_points, nme};
use mimic_tracker::model::ExpressionModel;
use mimic_tracker::pipeline::{enroll_jets, FrameView, Reference, Tracker, TrackerParams};
use mimic_tracker::source::{self, Frame, FrameSource, InputSpec};
use mimic_tracker::synthetic;
use serde_json::{json, Value};

/// A user-facing error: one line, naming what is wrong.
pub type CliResult<T = ()> = Result<T, String>;

#[derive(Parser)]
#[command(
    name = "mimic-bench",
    version,
    about = "Speed, accuracy and robustness benchmark of the tracker"
)]
pub struct BenchArgs {
    /// The shared data folder (videos with reference tracks, annotated stills).
    #[arg(long, default_value = "../shared/data")]
    pub data: PathBuf,
    /// Expression models to use, one per scheme (matched by the model's scheme).
    #[arg(long)]
    pub model: Vec<PathBuf>,
    /// Where to write bench.json, bench.md and the per-frame CSVs.
    #[arg(short, long, default_value = "out/bench")]
    pub output: PathBuf,
    /// Sections to run: speed, video, stills, robustness, people, fit, detect
    /// (default: all).
    #[arg(long, value_delimiter = ',')]
    pub only: Vec<String>,
    /// Frames of each speed measurement (repeated 5 times; the median is kept).
    #[arg(long, default_value_t = 300)]
    pub speed_frames: usize,
    /// Frames of the memory soak (the clip looped); 90000 is an hour at 25 fps.
    #[arg(long, default_value_t = 15000)]
    pub soak_frames: u64,
    /// Videos of the video section (names in DATA/video).
    #[arg(long, value_delimiter = ',', default_value = "franck,hamilton")]
    pub videos: Vec<String>,
    /// Schemes of the video section.
    #[arg(long, value_delimiter = ',', default_value = "paper38,ibug68")]
    pub schemes: Vec<String>,
    /// The people section's tracks on two threads, each frame's jets made beside
    /// the last one's search (`Tracker::track_view_ahead`): its figures against
    /// the one-thread tracks'.
    #[arg(long)]
    pub ahead: bool,
}

fn main() -> ExitCode {
    match run(BenchArgs::parse()) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("mimic-bench: error: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: BenchArgs) -> CliResult {
    std::fs::create_dir_all(&args.output)
        .map_err(|e| format!("{}: cannot create: {e}", args.output.display()))?;
    let mut models = vec![];
    for p in &args.model {
        let file = ModelFile::read(p, None).map_err(|e| e.to_string())?;
        let model =
            convert::expression_model(&file).map_err(|e| format!("{}: {e}", p.display()))?;
        models.push((file.scheme.name.clone(), model, p.display().to_string()));
    }
    let model_for = |scheme: &str| {
        models
            .iter()
            .find(|m| m.0 == scheme)
            .map(|m| (m.1.clone(), m.2.clone()))
    };
    let want = |s: &str| args.only.is_empty() || args.only.iter().any(|o| o == s);
    let mut report = json!({
        "machine": machine(),
        "date_unix": std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH).map(|d| d.as_secs()).unwrap_or(0),
        "models": models.iter().map(|m| json!({"scheme": m.0, "path": m.2, "m": m.1.m()})).collect::<Vec<_>>(),
    });
    let data_ok = args.data.join("video").is_dir();
    if !data_ok && (want("video") || want("stills") || want("robustness")) {
        eprintln!(
            "bench: {} not found: the real-data sections are skipped",
            args.data.display()
        );
    }
    if want("speed") {
        eprintln!("bench: speed");
        report["speed"] = speed(&args, &model_for("paper38"), &model_for("ibug68"))?;
    }
    if want("video") && data_ok {
        let mut out = serde_json::Map::new();
        for video in &args.videos {
            for scheme in &args.schemes {
                for use_model in [false, true] {
                    let model = if use_model { model_for(scheme) } else { None };
                    if use_model && model.is_none() {
                        continue;
                    }
                    eprintln!(
                        "bench: video {video} {scheme}{}",
                        if use_model { " with model" } else { "" }
                    );
                    let key = format!("{video}/{scheme}{}", if use_model { "+model" } else { "" });
                    let r = video_accuracy(&args, video, scheme, model.map(|m| m.0), &key)?;
                    out.insert(key, r);
                }
            }
        }
        report["video"] = Value::Object(out);
    }
    if want("stills") && data_ok {
        eprintln!("bench: stills");
        report["stills"] = stills(&args, model_for("paper38").map(|m| m.0))?;
    }
    if want("robustness") && data_ok {
        eprintln!("bench: robustness");
        report["robustness"] = robustness(&args, model_for("paper38").map(|m| m.0))?;
    }
    // Anyone, out of the box: the person-independent defaults on held-out people.
    let people_ok = args.data.join("people/MANIFEST.json").is_file();
    if !people_ok && (want("people") || want("fit") || want("detect")) {
        eprintln!(
            "bench: {} not found: the cross-person sections are skipped",
            args.data.join("people").display()
        );
    }
    if want("people") && people_ok {
        report["people"] = people::people(&args)?;
    }
    if want("fit") && people_ok {
        eprintln!("bench: fit");
        report["fit"] = people::fit(&args)?;
    }
    if want("detect") && people_ok {
        eprintln!("bench: detect");
        report["detect"] = people::detect(&args)?;
    }
    let json_path = args.output.join("bench.json");
    let text = serde_json::to_string_pretty(&report).map_err(|e| e.to_string())?;
    mimic_formats::atomic::write_atomic(&json_path, text.as_bytes()).map_err(|e| e.to_string())?;
    let md = markdown(&report) + &people::markdown(&report);
    let md_path = args.output.join("bench.md");
    mimic_formats::atomic::write_atomic(&md_path, md.as_bytes()).map_err(|e| e.to_string())?;
    println!("{md}");
    eprintln!(
        "bench: wrote {} and {}",
        json_path.display(),
        md_path.display()
    );
    let plot = Path::new("bench/plot.py");
    let python = Path::new(".venv/bin/python");
    let has_curves = report.get("video").is_some() || report.get("stills").is_some();
    if has_curves && plot.exists() && python.exists() {
        let status = std::process::Command::new(python)
            .arg(plot)
            .arg(&args.output)
            .status();
        if !matches!(status, Ok(s) if s.success()) {
            eprintln!(
                "bench: plotting failed; run {} {} {}",
                python.display(),
                plot.display(),
                args.output.display()
            );
        }
    }
    Ok(())
}

fn machine() -> Value {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_default();
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    json!({"cpu": cpu, "cores": cores, "build": if cfg!(debug_assertions) { "debug" } else { "release" }})
}

// ---------------------------------------------------------------------------
// Helpers

fn gray(f: &Frame) -> GrayImage {
    GrayImage::from_rgb8(f.width as usize, f.height as usize, &f.rgb)
}

pub(crate) fn open_video(path: &Path) -> CliResult<Box<dyn FrameSource>> {
    let spec = InputSpec::parse(&path.display().to_string()).map_err(|e| e.to_string())?;
    source::open(&spec, 25.0).map_err(|e| e.to_string())
}

fn read_frames(path: &Path, limit: usize) -> CliResult<Vec<Frame>> {
    let mut src = open_video(path)?;
    let mut frames = vec![];
    while frames.len() < limit {
        match src.next_frame().map_err(|e| e.to_string())? {
            Some(f) => frames.push(f),
            None => break,
        }
    }
    Ok(frames)
}

/// Outer eye corners of a scheme, for NME.
fn eye_corners(scheme: &Scheme) -> CliResult<(usize, usize)> {
    metrics::eye_corners(scheme)
        .ok_or_else(|| format!("scheme {} names no outer eye corners", scheme.name))
}

/// Mean (failures counted at the threshold), median, AUC up to `limit`, failure rate.
fn summary(nmes: &[f64], limit: f64) -> Value {
    if nmes.is_empty() {
        return json!({"frames": 0});
    }
    let mut sorted: Vec<f64> = nmes.to_vec();
    sorted.sort_by(|a, b| a.total_cmp(b));
    let n = sorted.len() as f64;
    let finite: Vec<f64> = sorted.iter().cloned().filter(|v| v.is_finite()).collect();
    let mean_tracked = finite.iter().sum::<f64>() / finite.len().max(1) as f64;
    let median = sorted[sorted.len() / 2];
    // AUC of the cumulative error curve on [0, limit], normalised to 1.
    let steps = 1000;
    let auc = (0..steps)
        .map(|k| {
            let t = limit * (k as f64 + 0.5) / steps as f64;
            sorted.partition_point(|v| *v <= t) as f64 / n
        })
        .sum::<f64>()
        / steps as f64;
    json!({
        "frames": nmes.len(),
        "mean_nme": if finite.is_empty() { json!(null) } else { json!(mean_tracked) },
        "median_nme": if median.is_finite() { json!(median) } else { json!(null) },
        "auc_0_08": auc,
        "failure_rate": sorted.iter().filter(|v| !(**v <= limit)).count() as f64 / n,
        "lost_frames": nmes.iter().filter(|v| !v.is_finite()).count(),
    })
}

fn make_tracker(
    frame: &Frame,
    points: &[[f64; 2]],
    model: Option<ExpressionModel>,
    params: &TrackerParams,
) -> CliResult<Tracker> {
    let gabor = GaborParams::default();
    let (jets, _) = enroll_jets(&gray(frame), points, params, &gabor).map_err(|e| e.to_string())?;
    let reference =
        Reference::new(&[(jets, points.to_vec())], params).map_err(|e| e.to_string())?;
    let mut t = Tracker::new(reference, model, params.clone(), gabor).map_err(|e| e.to_string())?;
    let scheme = if points.len() == 68 {
        Scheme::ibug68()
    } else {
        Scheme::paper38()
    };
    t.set_scheme(&scheme);
    Ok(t)
}

/// Tracks an RGB frame (the colour-assisted mouth needs colour).
fn track(t: &mut Tracker, f: &Frame) -> mimic_tracker::pipeline::FrameResult {
    t.track_rgb(f.width as usize, f.height as usize, &f.rgb)
}

pub(crate) fn write_csv(path: &Path, header: &str, rows: &[String]) -> CliResult {
    let mut text = String::from(header);
    text.push('\n');
    for r in rows {
        text.push_str(r);
        text.push('\n');
    }
    mimic_formats::atomic::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    v[v.len() / 2]
}

/// The `q` quantile (0..1) by the nearest rank; NaN for an empty list.
fn percentile(v: &[f64], q: f64) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    let mut s = v.to_vec();
    s.sort_by(f64::total_cmp);
    let rank = ((q * s.len() as f64).ceil() as usize).clamp(1, s.len());
    s[rank - 1]
}

/// The median (of a non-empty list; NaN for an empty one).
pub(crate) fn median_of(v: Vec<f64>) -> f64 {
    if v.is_empty() {
        f64::NAN
    } else {
        median(v)
    }
}

// ---------------------------------------------------------------------------
// Speed

/// Tracking-only frames per second over synthetic sequences of a given size
/// (and the franck frames at native size when the data is there).
/// `model`, `model68`: the expression models of paper38 and ibug68, for the cases
/// of each scheme.
fn speed(
    args: &BenchArgs,
    model: &Option<(ExpressionModel, String)>,
    model68: &Option<(ExpressionModel, String)>,
) -> CliResult<Value> {
    let params = TrackerParams::default();
    let scheme = Scheme::paper38();
    let mut out = serde_json::Map::new();
    let mut cases: Vec<(String, Vec<Frame>, Vec<[f64; 2]>)> = vec![];
    for (w, h) in [(256u32, 256u32), (640, 480)] {
        let eye = w.min(h) as f64 * 0.3;
        let pose = |t: f64| synthetic::FacePose {
            center: [
                w as f64 / 2.0 + eye * 0.15 * (t * 0.9).sin(),
                h as f64 * 0.42 + eye * 0.08 * (t * 0.7).sin(),
            ],
            eye_distance: eye * (1.0 + 0.05 * (t * 0.5).sin()),
            roll: 0.1 * (t * 0.6).sin(),
            mouth_open: 0.08 * (0.5 + 0.5 * (t * 1.3).sin()),
            ..Default::default()
        };
        // 30 distinct frames, forth and back: rendering is slow and not what is measured.
        let frames: Vec<Frame> = (0..30)
            .map(|k| synthetic::render_face(&synthetic::face_shape(&pose(k as f64 * 0.2)), w, h, 1))
            .collect();
        let shape = synthetic::face_shape(&pose(0.0));
        let pts = scheme.from_ibug68(&shape).map_err(|e| e.to_string())?;
        cases.push((format!("synthetic {w}x{h}"), frames.clone(), pts));
        // The iBUG scheme: 68 points a frame instead of 38.
        cases.push((format!("synthetic {w}x{h}, 68 points"), frames, shape));
    }
    let franck = args.data.join("video/franck.webm");
    if franck.exists() {
        let reference =
            Ref68::read(args.data.join("video/franck.ref68.csv")).map_err(|e| e.to_string())?;
        let frames = read_frames(&franck, 300)?;
        let pts = scheme
            .from_ibug68(&reference.frames[0].points)
            .map_err(|e| e.to_string())?;
        cases.push(("franck 360x288 (native)".into(), frames, pts));
    }
    for (name, frames, pts) in &cases {
        for with_model in [false, true] {
            let m = if with_model {
                let of_scheme = if pts.len() == 68 { model68 } else { model };
                of_scheme.as_ref().map(|m| m.0.clone())
            } else {
                None
            };
            if with_model && m.is_none() {
                continue;
            }
            let case = SpeedCase {
                frames,
                pts,
                m: &m,
                params: &params,
            };
            let threads = std::thread::available_parallelism()
                .map(|n| n.get())
                .unwrap_or(1);
            // One thread; one stream with the frame's work split over every thread;
            // one stream with the next frame's jets made beside this one's search;
            // one stream per thread. Run by run in turn, so that a shared machine's
            // load, which drifts over seconds, falls on all four alike.
            let (mut one, mut split, mut ahead) =
                (Runs::new(args), Runs::new(args), Runs::new(args));
            let mut streams = vec![];
            for _run in 0..5 {
                timed_run(args, &case, 1, false, &mut one)?;
                timed_run(args, &case, threads, false, &mut split)?;
                timed_run(args, &case, threads, true, &mut ahead)?;
                streams.push(fps_all_threads(args, &case, threads)?);
            }
            let all = median(streams.clone());
            // Each run's all-threads figure over the one-thread run beside it.
            let scaling =
                |runs: &[f64]| median(runs.iter().zip(&one.fps_runs).map(|(a, b)| a / b).collect());
            let (scaling_split, scaling_ahead, scaling_streams) = (
                scaling(&split.fps_runs),
                scaling(&ahead.fps_runs),
                scaling(&streams),
            );
            // Frames ahead against two independent streams in the same round: how
            // near one stream on every thread comes to the most this machine gives
            // at that moment (a shared machine's ceiling drifts from run to run).
            let ahead_over_streams = median(
                ahead
                    .fps_runs
                    .iter()
                    .zip(&streams)
                    .map(|(a, b)| a / b)
                    .collect(),
            );
            one.finish(args);
            split.finish(args);
            ahead.finish(args);
            let (fps_runs, stage, latency_ms) = (one.fps_runs, one.stage, one.latency_ms);
            let key = format!("{name}{}", if with_model { " +model" } else { "" });
            let (lat_median, lat_p99) =
                (percentile(&latency_ms, 0.5), percentile(&latency_ms, 0.99));
            eprintln!(
                "  {key}: {:.0} fps (one thread), {:.0} fps (one stream, {threads} threads), {:.0} fps (one stream, {threads} threads, frames ahead, ×{scaling_ahead:.2} one thread run by run), {all:.0} fps ({threads} streams, ×{scaling_streams:.2}), latency {lat_median:.2} ms median, {lat_p99:.2} ms p99 ({:.2} ms median on {threads} threads), {:.0} jets searched a frame",
                median(fps_runs.clone()),
                median(split.fps_runs.clone()),
                median(ahead.fps_runs.clone()),
                percentile(&split.latency_ms, 0.5),
                one.evaluations_per_frame
            );
            out.insert(
                key,
                json!({
                    "fps_one_thread_median": median(fps_runs.clone()),
                    "fps_one_thread_runs": fps_runs,
                    "fps_all_threads": all,
                    "fps_all_threads_runs": streams,
                    "scaling_one_stream_threads": scaling_split,
                    "scaling_one_stream_ahead": scaling_ahead,
                    "scaling_streams": scaling_streams,
                    "ahead_over_streams": ahead_over_streams,
                    "fps_one_stream_threads_median": median(split.fps_runs.clone()),
                    "fps_one_stream_threads_runs": split.fps_runs,
                    "latency_ms_median_threads": percentile(&split.latency_ms, 0.5),
                    "fps_one_stream_ahead_median": median(ahead.fps_runs.clone()),
                    "fps_one_stream_ahead_runs": ahead.fps_runs,
                    "latency_ms_median_ahead": percentile(&ahead.latency_ms, 0.5),
                    "latency_ms_p99_ahead": percentile(&ahead.latency_ms, 0.99),
                    "ahead_reused_share": ahead.reused_share,
                    "ms_per_frame_stage_ahead": {"warp": ahead.stage[0], "jets": ahead.stage[1], "search": ahead.stage[2], "adjust": ahead.stage[3], "detect": ahead.stage[4]},
                    "ms_per_frame_stage_threads": {"warp": split.stage[0], "jets": split.stage[1], "search": split.stage[2], "adjust": split.stage[3], "detect": split.stage[4]},
                    "threads": threads,
                    "latency_ms_median": lat_median,
                    "jet_evaluations_per_frame": one.evaluations_per_frame,
                    "latency_ms_p99": lat_p99,
                    "ms_per_frame_stage": {"warp": stage[0], "jets": stage[1], "search": stage[2], "adjust": stage[3], "detect": stage[4]},
                }),
            );
        }
    }
    Ok(Value::Object(out))
}

/// Timed runs of one stream on one tracker with `threads` threads.
struct Runs {
    fps_runs: Vec<f64>,
    /// The last run's ms a frame: warp, jets, search, adjust, detect.
    stage: [f64; 5],
    /// A frame in hand to its result, every frame of every run.
    latency_ms: Vec<f64>,
    /// Jets the searches evaluated a frame, over every run.
    evaluations_per_frame: f64,
    /// Frames ahead: the share of frames whose jets made ahead were used.
    reused_share: f64,
}

/// One speed case: its frames, the first frame's points, the model, the parameters.
#[derive(Clone, Copy)]
struct SpeedCase<'a> {
    frames: &'a [Frame],
    pts: &'a [[f64; 2]],
    m: &'a Option<ExpressionModel>,
    params: &'a TrackerParams,
}

impl Runs {
    fn new(args: &BenchArgs) -> Runs {
        Runs {
            fps_runs: vec![],
            stage: [0.0; 5],
            latency_ms: Vec::with_capacity(5 * args.speed_frames),
            evaluations_per_frame: 0.0,
            reused_share: 0.0,
        }
    }

    /// The per-frame means once every run is in (the sums so far are per run's frames).
    fn finish(&mut self, args: &BenchArgs) {
        let frames = (self.fps_runs.len() * args.speed_frames).max(1) as f64;
        self.evaluations_per_frame /= frames;
        self.reused_share /= frames;
    }
}

/// One timed run of one stream on one tracker with `threads` threads, into `runs`;
/// `ahead`: each frame's call is given the next frame ([`Tracker::track_view_ahead`]).
fn timed_run(
    args: &BenchArgs,
    case: &SpeedCase,
    threads: usize,
    ahead: bool,
    runs: &mut Runs,
) -> CliResult {
    let SpeedCase {
        frames,
        pts,
        m,
        params,
    } = *case;
    let mut tracker = make_tracker(&frames[0], pts, m.clone(), params)?;
    tracker.set_threads(threads).map_err(|e| e.to_string())?;
    tracker.init(pts).map_err(|e| e.to_string())?;
    let t = Instant::now();
    let mut times = mimic_tracker::pipeline::StageTimes::default();
    // Frames ahead: a frame is in hand from the call it was given to as the next one.
    let mut handed = Instant::now();
    for k in 0..args.speed_frames {
        let now = Instant::now();
        let arrived = if ahead { handed } else { now };
        handed = now;
        let frame = synthetic::forth_and_back(frames, k);
        let next = ahead.then(|| FrameView::from(synthetic::forth_and_back(frames, k + 1)));
        let r = tracker.track_view_ahead(frame.into(), next);
        runs.latency_ms.push(arrived.elapsed().as_secs_f64() * 1e3);
        runs.reused_share += f64::from(u8::from(r.ahead));
        times.add(&r.times);
        runs.evaluations_per_frame += r.evaluations as f64;
    }
    runs.fps_runs
        .push(args.speed_frames as f64 / t.elapsed().as_secs_f64());
    let n = args.speed_frames as f64;
    runs.stage = [
        times.warp_ms / n,
        times.jets_ms / n,
        times.search_ms / n,
        times.adjust_ms / n,
        times.detect_ms / n,
    ];
    Ok(())
}

/// Frames a second with every thread busy: one tracker per thread, each on its own
/// copy of the stream.
fn fps_all_threads(args: &BenchArgs, case: &SpeedCase, threads: usize) -> CliResult<f64> {
    let SpeedCase {
        frames,
        pts,
        m,
        params,
    } = *case;
    let t = Instant::now();
    std::thread::scope(|s| -> CliResult {
        let mut handles = vec![];
        for _ in 0..threads {
            let m = m.clone();
            handles.push(s.spawn(move || -> CliResult {
                let mut tracker = make_tracker(&frames[0], pts, m, params)?;
                tracker.init(pts).map_err(|e| e.to_string())?;
                for k in 0..args.speed_frames {
                    track(&mut tracker, synthetic::forth_and_back(frames, k));
                }
                Ok(())
            }));
        }
        for h in handles {
            h.join()
                .map_err(|_| "a benchmark thread panicked".to_string())??;
        }
        Ok(())
    })?;
    Ok((threads * args.speed_frames) as f64 / t.elapsed().as_secs_f64())
}

// ---------------------------------------------------------------------------
// Real video against the reference track

fn video_accuracy(
    args: &BenchArgs,
    video: &str,
    scheme_name: &str,
    model: Option<ExpressionModel>,
    key: &str,
) -> CliResult<Value> {
    let dir = args.data.join("video");
    let path = ["webm", "mp4"]
        .iter()
        .map(|e| dir.join(format!("{video}.{e}")))
        .find(|p| p.exists())
        .ok_or_else(|| format!("{video}: no video in {}", dir.display()))?;
    let reference =
        Ref68::read(dir.join(format!("{video}.ref68.csv"))).map_err(|e| e.to_string())?;
    let scheme = Scheme::builtin(scheme_name).ok_or("unknown scheme")?;
    let eyes = eye_corners(&scheme)?;
    let inner = inner_points(&scheme);
    let all: Vec<usize> = (0..scheme.len()).collect();
    let truth: Vec<Option<Vec<[f64; 2]>>> = reference
        .frames
        .iter()
        .map(|f| {
            if f.found {
                scheme.from_ibug68(&f.points).ok()
            } else {
                None
            }
        })
        .collect();
    let first = truth
        .iter()
        .position(|t| t.is_some())
        .ok_or_else(|| format!("{video}: the reference never finds a face"))?;
    let params = TrackerParams::default();
    let mut src = open_video(&path)?;
    let mut tracker: Option<Tracker> = None;
    let (mut nme_all, mut nme_inner, mut rows) = (vec![], vec![], vec![]);
    let mut seconds = 0.0;
    let mut k = 0usize;
    while let Some(frame) = src.next_frame().map_err(|e| e.to_string())? {
        let idx = k;
        k += 1;
        if idx < first {
            continue;
        }
        if idx == first {
            let pts = truth[first].clone().unwrap_or_default();
            let mut t = make_tracker(&frame, &pts, model.clone(), &params)?;
            t.init(&pts).map_err(|e| e.to_string())?;
            tracker = Some(t);
        }
        let Some(t) = tracker.as_mut() else { continue };
        let clock = Instant::now();
        let r = track(t, &frame);
        seconds += clock.elapsed().as_secs_f64();
        if let Some(Some(truth)) = truth.get(idx) {
            let (a, i) = if r.success {
                (
                    nme(&r.points, truth, &all, eyes),
                    nme(&r.points, truth, &inner, eyes),
                )
            } else {
                (f64::INFINITY, f64::INFINITY)
            };
            nme_all.push(a);
            nme_inner.push(i);
            rows.push(format!(
                "{idx},{},{a:.5},{i:.5},{:.4},{:.4},{}",
                r.success as u8, r.confidence, r.median_similarity, r.detected as u8
            ));
        }
    }
    let csv = args
        .output
        .join(format!("nme_{}.csv", key.replace(['/', '+'], "_")));
    write_csv(
        &csv,
        "frame,success,nme_all,nme_inner,confidence,median_similarity,detected",
        &rows,
    )?;
    let evaluated = nme_all.len();
    Ok(json!({
        "all": summary(&nme_all, 0.08),
        "inner": summary(&nme_inner, 0.08),
        "frames_evaluated": evaluated,
        "fps_tracking": (k - first) as f64 / seconds.max(1e-9),
        "csv": csv.display().to_string(),
    }))
}

// ---------------------------------------------------------------------------
// Exact ground truth: stills moved through synthetic sequences

/// A cropped, resized still with its ibug68 points (0-based).
fn load_still(path: &Path, pts: &Path) -> CliResult<(Frame, Vec<[f64; 2]>)> {
    let frame = source::read_image_rgb(path).map_err(|e| e.to_string())?;
    let p = Points::read_pts(pts, Some(&Scheme::ibug68())).map_err(|e| e.to_string())?;
    let points = p
        .placed()
        .ok_or_else(|| format!("{}: unplaced points", pts.display()))?;
    // Crop a square of 2.4 face widths around the face, resized so that the outer
    // eye corners are ~70 px apart: sequences of a few hundred pixels.
    let (xmin, xmax) = points
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
    let (ymin, ymax) = points
        .iter()
        .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[1]), a.1.max(p[1])));
    let c = [(xmin + xmax) / 2.0, (ymin + ymax) / 2.0];
    let size = (xmax - xmin).max(ymax - ymin) * 2.4;
    let eye = dist(points[36], points[45]).max(1.0);
    let scale = 70.0 / eye; // output px per input px
    let out = ((size * scale).round() as usize).clamp(96, 400);
    let g = mimic_tracker::image::RgbImage::from_rgb8(
        frame.width as usize,
        frame.height as usize,
        &frame.rgb,
    );
    let t = mimic_tracker::image::SimilarityTransform::centered(
        (c[0] as f32, c[1] as f32),
        (out as f32 / 2.0, out as f32 / 2.0),
        (1.0 / scale) as f32,
        0.0,
    );
    let warped = g.warp_similarity(&t, out, out);
    let rgb: Vec<u8> = warped
        .data
        .iter()
        .map(|v| v.round().clamp(0.0, 255.0) as u8)
        .collect();
    let inv = mimic_tracker::align::Similarity::from(t).inverse();
    let pts_out = points.iter().map(|&p| inv.apply(p)).collect();
    Ok((
        Frame {
            width: out as u32,
            height: out as u32,
            rgb,
            index: 0,
            timestamp: 0.0,
        },
        pts_out,
    ))
}

fn stills(args: &BenchArgs, model: Option<ExpressionModel>) -> CliResult<Value> {
    let dir = args.data.join("stills");
    let mut names: Vec<PathBuf> = std::fs::read_dir(&dir)
        .map_err(|e| format!("{}: {e}", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "pts"))
        .collect();
    names.sort();
    let scheme = Scheme::paper38();
    let eyes = eye_corners(&scheme)?;
    let all: Vec<usize> = (0..scheme.len()).collect();
    let params = TrackerParams::default();
    let mut per_still = serde_json::Map::new();
    let mut every = vec![];
    let mut rows = vec![];
    for pts_path in names {
        let stem = pts_path
            .file_stem()
            .and_then(|s| s.to_str())
            .unwrap_or("")
            .to_string();
        let Some(img) = ["jpg", "png", "ppm"]
            .iter()
            .map(|e| dir.join(format!("{stem}.{e}")))
            .find(|p| p.exists())
        else {
            continue;
        };
        let (frame0, p68) = load_still(&img, &pts_path)?;
        let p0 = scheme.from_ibug68(&p68).map_err(|e| e.to_string())?;
        let mut tracker = make_tracker(&frame0, &p0, model.clone(), &params)?;
        tracker.init(&p0).map_err(|e| e.to_string())?;
        let (w, h) = (frame0.width as f64, frame0.height as f64);
        let c = [w / 2.0, h / 2.0];
        let mut nmes = vec![];
        let frames = 40;
        for k in 1..=frames {
            let t = k as f64 / frames as f64;
            // Similarity motion, a non-rigid change (mouth opens, brows rise, by
            // moving those points), a lighting ramp to 60% and sensor noise.
            let ang = 0.12 * (t * 6.0).sin();
            let s = 1.0 + 0.08 * (t * 4.0).sin();
            let shift = [
                0.06 * w * (t * 5.0).sin(),
                0.04 * h * (t * 3.0).cos() - 0.04 * h,
            ];
            let open = 0.12 * dist(p68[36], p68[45]) * (t * std::f64::consts::PI).sin();
            let moved: Vec<[f64; 2]> = p68
                .iter()
                .enumerate()
                .map(|(i, p)| {
                    let mut q = *p;
                    if (55..=59).contains(&i) || (65..=67).contains(&i) || (5..=11).contains(&i) {
                        q[1] += open * if (5..=11).contains(&i) { 0.5 } else { 1.0 };
                    }
                    if (17..=26).contains(&i) {
                        q[1] -= 0.3 * open;
                    }
                    let (dx, dy) = (q[0] - c[0], q[1] - c[1]);
                    [
                        c[0] + shift[0] + s * (ang.cos() * dx - ang.sin() * dy),
                        c[1] + shift[1] + s * (ang.sin() * dx + ang.cos() * dy),
                    ]
                })
                .collect();
            let Some(mut frame) = synthetic::warp_by_points(&frame0, &p68, &moved) else {
                continue;
            };
            let light = 1.0 - 0.4 * t;
            let mut noise = (k as u32).wrapping_mul(2654435761);
            for v in frame.rgb.iter_mut() {
                noise ^= noise << 13;
                noise ^= noise >> 17;
                noise ^= noise << 5;
                let n = (noise % 9) as f64 - 4.0;
                *v = (*v as f64 * light + n).round().clamp(0.0, 255.0) as u8;
            }
            let truth = scheme.from_ibug68(&moved).map_err(|e| e.to_string())?;
            let r = track(&mut tracker, &frame);
            let e = if r.success {
                nme(&r.points, &truth, &all, eyes)
            } else {
                f64::INFINITY
            };
            rows.push(format!("{stem},{k},{e:.5}"));
            nmes.push(e);
        }
        eprintln!(
            "  {stem}: mean NME {:.4}",
            nmes.iter().filter(|v| v.is_finite()).sum::<f64>() / nmes.len().max(1) as f64
        );
        per_still.insert(stem, summary(&nmes, 0.08));
        every.extend(nmes);
    }
    write_csv(
        &args.output.join("nme_stills.csv"),
        "still,frame,nme",
        &rows,
    )?;
    Ok(json!({"all": summary(&every, 0.08), "per_still": per_still}))
}

// ---------------------------------------------------------------------------
// Robustness on franck

/// franck's first 400 frames with the reference's points (paper38): the input of
/// every robustness experiment.
struct Franck {
    scheme: Scheme,
    eyes: (usize, usize),
    all: Vec<usize>,
    truth: Vec<Vec<[f64; 2]>>,
    frames: Vec<Frame>,
}

impl Franck {
    fn load(data: &Path) -> CliResult<Franck> {
        let dir = data.join("video");
        let reference = Ref68::read(dir.join("franck.ref68.csv")).map_err(|e| e.to_string())?;
        let scheme = Scheme::paper38();
        let eyes = eye_corners(&scheme)?;
        let all: Vec<usize> = (0..scheme.len()).collect();
        let truth: Vec<Vec<[f64; 2]>> = reference
            .frames
            .iter()
            .map(|f| scheme.from_ibug68(&f.points).unwrap_or_default())
            .collect();
        let frames = read_frames(&dir.join("franck.webm"), 400)?;
        Ok(Franck {
            scheme,
            eyes,
            all,
            truth,
            frames,
        })
    }

    /// NME of a frame's result over `points`; a lost frame is a failure (∞).
    fn error(&self, success: bool, found: &[[f64; 2]], k: usize, points: &[usize]) -> f64 {
        if success {
            nme(found, &self.truth[k], points, self.eyes)
        } else {
            f64::INFINITY
        }
    }
}

type FaceTracker = mimic_tracker::auto::FaceTracker;
type MakeTracker<'a> = Box<dyn Fn() -> CliResult<FaceTracker> + 'a>;

fn robustness(args: &BenchArgs, model: Option<ExpressionModel>) -> CliResult<Value> {
    let franck = Franck::load(&args.data)?;
    let params = TrackerParams::default();
    let fresh = || -> CliResult<Tracker> {
        let mut t = make_tracker(&franck.frames[0], &franck.truth[0], model.clone(), &params)?;
        t.init(&franck.truth[0]).map_err(|e| e.to_string())?;
        Ok(t)
    };
    let mut out = serde_json::Map::new();

    // 1–3 for the paper's tracker enrolled on frame 0 (jets alone, the model given),
    // and for the default front end (no enrollment: it learns franck, then checks
    // the jets with the fit), started from nothing.
    let makers: Vec<(&str, MakeTracker)> = vec![
        ("", Box::new(|| Ok(FaceTracker::Jets(Box::new(fresh()?))))),
        (
            "front_end",
            Box::new(|| {
                let files = mimic_tracker::load::TrackerFiles {
                    fit: true,
                    ..Default::default()
                };
                Ok(mimic_tracker::load::load_tracker(&files, TrackerParams::default())?.tracker)
            }),
        ),
    ];
    for (name, make) in makers {
        let mut part = serde_json::Map::new();
        part.insert("hidden_1s".into(), face_hidden_1s(&franck, &mut make()?));
        part.insert(
            "third_covered_2s".into(),
            third_covered_2s(&franck, &mut make()?),
        );
        part.insert(
            "half_brightness".into(),
            half_brightness(&franck, &mut make()?),
        );
        if name.is_empty() {
            out.extend(part);
        } else {
            out.insert(name.into(), Value::Object(part));
        }
    }
    out.insert(
        "other_person_enrollment".into(),
        other_person_enrollment(args, &franck, &model, &params)?,
    );
    out.insert(
        "soak".into(),
        memory_soak(args.soak_frames, &franck, &mut fresh()?),
    );
    Ok(Value::Object(out))
}

/// 1. The face hidden for one second (25 frames of a plain background) and back.
fn face_hidden_1s(franck: &Franck, t: &mut FaceTracker) -> Value {
    let frames = &franck.frames;
    let (hide_from, hide_to) = (100usize, 125usize);
    let mut lost_while_hidden = 0;
    let mut recovered = None;
    for k in 0..250 {
        if (hide_from..hide_to).contains(&k) {
            let f = &frames[k];
            let blank = Frame {
                rgb: f.rgb.chunks(3).flat_map(|_| [40u8, 60, 200]).collect(),
                ..f.clone()
            };
            lost_while_hidden += (!t
                .track_rgb(blank.width as usize, blank.height as usize, &blank.rgb)
                .success) as usize;
            continue;
        }
        let r = t.track_rgb(
            frames[k].width as usize,
            frames[k].height as usize,
            &frames[k].rgb,
        );
        if k >= hide_to
            && recovered.is_none()
            && r.success
            && nme(&r.points, &franck.truth[k], &franck.all, franck.eyes) < 0.08
        {
            recovered = Some(k - hide_to + 1);
        }
    }
    json!({"frames_hidden": hide_to - hide_from, "reported_lost": lost_while_hidden, "frames_to_recover": recovered})
}

/// 2. A third of the face covered for two seconds: the subject's right side.
fn third_covered_2s(franck: &Franck, t: &mut FaceTracker) -> Value {
    let (from, to) = (100usize, 150usize);
    let (mut covered_err, mut visible_err) = (vec![], vec![]);
    for k in 0..200 {
        let mut f = franck.frames[k].clone();
        let tr = &franck.truth[k];
        let (xmin, xmax) = tr
            .iter()
            .fold((f64::MAX, f64::MIN), |a, p| (a.0.min(p[0]), a.1.max(p[0])));
        let cut = xmin + (xmax - xmin) / 3.0;
        let covered: Vec<usize> = (0..tr.len()).filter(|&i| tr[i][0] <= cut).collect();
        let visible: Vec<usize> = (0..tr.len()).filter(|&i| tr[i][0] > cut).collect();
        if (from..to).contains(&k) {
            let w = f.width as usize;
            for y in 0..f.height as usize {
                for x in 0..(cut.max(0.0) as usize).min(w) {
                    let o = (y * w + x) * 3;
                    f.rgb[o..o + 3].copy_from_slice(&[90, 90, 90]);
                }
            }
        }
        let r = t.track_rgb(f.width as usize, f.height as usize, &f.rgb);
        if (from..to).contains(&k) {
            covered_err.push(franck.error(r.success, &r.points, k, &covered));
            visible_err.push(franck.error(r.success, &r.points, k, &visible));
        }
    }
    json!({"covered_points": summary(&covered_err, 0.08), "visible_points": summary(&visible_err, 0.08)})
}

/// 3. A lighting ramp to half brightness over four seconds.
fn half_brightness(franck: &Franck, t: &mut FaceTracker) -> Value {
    let mut errs = vec![];
    for k in 0..200 {
        let light = 1.0 - 0.5 * (k as f64 / 100.0).min(1.0);
        let mut f = franck.frames[k].clone();
        f.rgb
            .iter_mut()
            .for_each(|v| *v = (*v as f64 * light).round() as u8);
        let r = t.track_rgb(f.width as usize, f.height as usize, &f.rgb);
        if k >= 100 {
            errs.push(franck.error(r.success, &r.points, k, &franck.all));
        }
    }
    summary(&errs, 0.08)
}

/// One enrolled view: the jets at a face's points, and the points.
type View = (Vec<mimic_tracker::jet::Jet>, Vec<[f64; 2]>);

/// 4. One person's enrollment tracking another: every annotated still enrolls
///    in turn, franck is tracked from its reference start.
fn other_person_enrollment(
    args: &BenchArgs,
    franck: &Franck,
    model: &Option<ExpressionModel>,
    params: &TrackerParams,
) -> CliResult<Value> {
    let stills = args.data.join("stills");
    let scheme = &franck.scheme;
    let mut results = serde_json::Map::new();
    let views_of = |stem: &str| -> CliResult<Option<View>> {
        let Some(img) = ["jpg", "png", "ppm"]
            .iter()
            .map(|e| stills.join(format!("{stem}.{e}")))
            .find(|p| p.exists())
        else {
            return Ok(None);
        };
        let (still, p68) = load_still(&img, &stills.join(format!("{stem}.pts")))?;
        let p = scheme.from_ibug68(&p68).map_err(|e| e.to_string())?;
        let (jets, _) = enroll_jets(&gray(&still), &p, params, &GaborParams::default())
            .map_err(|e| e.to_string())?;
        Ok(Some((jets, p)))
    };
    let run_from = |views: &[View], init: bool| -> CliResult<Value> {
        let reference = Reference::new(views, params).map_err(|e| e.to_string())?;
        let mut t = Tracker::new(
            reference,
            model.clone(),
            params.clone(),
            GaborParams::default(),
        )
        .map_err(|e| e.to_string())?;
        t.set_scheme(scheme);
        if init {
            t.init(&franck.truth[0]).map_err(|e| e.to_string())?;
        }
        let mut errs = vec![];
        for k in 0..franck.frames.len() {
            let r = track(&mut t, &franck.frames[k]);
            errs.push(franck.error(r.success, &r.points, k, &franck.all));
        }
        Ok(summary(&errs, 0.08))
    };
    let run = |views: &[View]| run_from(views, true);
    for stem in ["lenna", "takeo", "lfpw_image_0001", "300w_indoor_020"] {
        if let Some(view) = views_of(stem)? {
            results.insert(stem.into(), run(&[view])?);
        }
    }
    // Wiskott's bunch: every annotated still (16 other people) in one enrollment.
    let mut stems: Vec<String> = std::fs::read_dir(&stills)
        .map_err(|e| format!("{}: {e}", stills.display()))?
        .filter_map(|e| e.ok())
        .filter_map(|e| {
            e.file_name()
                .to_str()
                .and_then(|n| n.strip_suffix(".pts"))
                .map(String::from)
        })
        .collect();
    stems.sort();
    let mut bunch = vec![];
    for stem in &stems {
        if let Some(view) = views_of(stem)? {
            bunch.push(view);
        }
    }
    if bunch.len() > 1 {
        results.insert(
            format!("a bunch of all {} stills", bunch.len()),
            run(&bunch)?,
        );
        results.insert(
            format!(
                "a bunch of all {} stills, found by itself (no start)",
                bunch.len()
            ),
            run_from(&bunch, false)?,
        );
    }
    Ok(Value::Object(results))
}

/// 5. Memory over a long run (the clip looped).
fn memory_soak(frames_to_run: u64, franck: &Franck, t: &mut Tracker) -> Value {
    let frames = &franck.frames;
    let rss0 = rss_kib();
    let mut samples = vec![];
    for k in 0..frames_to_run {
        track(t, &frames[(k as usize) % frames.len()]);
        if k % 1000 == 0 {
            samples.push(json!({"frame": k, "rss_kib": rss_kib()}));
        }
    }
    let rss1 = rss_kib();
    json!({"frames": frames_to_run, "rss_kib_start": rss0, "rss_kib_end": rss1, "samples": samples})
}

fn rss_kib() -> u64 {
    std::fs::read_to_string("/proc/self/statm")
        .ok()
        .and_then(|s| {
            s.split_whitespace()
                .nth(1)
                .and_then(|v| v.parse::<u64>().ok())
        })
        .map(|pages| pages * 4)
        .unwrap_or(0)
}

// ---------------------------------------------------------------------------
// Markdown

fn markdown(r: &Value) -> String {
    let mut s = String::from("# tracker bench\n\n");
    s.push_str(&format!(
        "Machine: {} ({} cores), {} build.\n\n",
        r["machine"]["cpu"].as_str().unwrap_or("?"),
        r["machine"]["cores"],
        r["machine"]["build"].as_str().unwrap_or("?")
    ));
    let f = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.4}"))
            .unwrap_or_else(|| "–".into())
    };
    let f0 = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.0}"))
            .unwrap_or_else(|| "–".into())
    };
    let f2 = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.2}"))
            .unwrap_or_else(|| "–".into())
    };
    if let Some(speed) = r["speed"].as_object() {
        s.push_str("## Speed (tracking only, decoding excluded)\n\n| input | fps, 1 thread (median of 5) | fps, one stream on all threads (median of 5) | fps, one stream on all threads, frames ahead (median of 5) | fps, one stream per thread | × one thread: split / ahead / streams | frames ahead ÷ streams | latency ms, median / p99 | latency ms, frames ahead, median / p99 | warp ms | jets ms | search ms | adjust ms |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        for (k, v) in speed {
            let st = &v["ms_per_frame_stage"];
            s.push_str(&format!(
                "| {k} | {} | {} | {} | {} | {} / {} / {} | {} | {} / {} | {} / {} | {} | {} | {} | {} |\n",
                f0(&v["fps_one_thread_median"]),
                f0(&v["fps_one_stream_threads_median"]),
                f0(&v["fps_one_stream_ahead_median"]),
                f0(&v["fps_all_threads"]),
                f2(&v["scaling_one_stream_threads"]),
                f2(&v["scaling_one_stream_ahead"]),
                f2(&v["scaling_streams"]),
                f2(&v["ahead_over_streams"]),
                f2(&v["latency_ms_median"]),
                f2(&v["latency_ms_p99"]),
                f2(&v["latency_ms_median_ahead"]),
                f2(&v["latency_ms_p99_ahead"]),
                f(&st["warp"]),
                f(&st["jets"]),
                f(&st["search"]),
                f(&st["adjust"])
            ));
        }
        s.push('\n');
    }
    if let Some(video) = r["video"].as_object() {
        s.push_str("## Real video against the reference track\n\nEnrolled from the reference's first frame, started from its points, no further help. NME: mean point error / outer-eye-corner distance; lost frames count as failures (mean over tracked frames).\n\n| run | points | mean NME | median | AUC@0.08 | failures (>0.08) | lost |\n|---|---|---|---|---|---|---|\n");
        for (k, v) in video {
            for part in ["all", "inner"] {
                let x = &v[part];
                s.push_str(&format!(
                    "| {k} | {part} | {} | {} | {} | {} | {} |\n",
                    f(&x["mean_nme"]),
                    f(&x["median_nme"]),
                    f(&x["auc_0_08"]),
                    f(&x["failure_rate"]),
                    x["lost_frames"]
                ));
            }
        }
        s.push('\n');
    }
    if r["stills"].is_object() {
        let x = &r["stills"]["all"];
        s.push_str(&format!("## Exact ground truth (annotated stills through synthetic sequences)\n\nmean NME {}, median {}, failures {}, over {} frames.\n\n", f(&x["mean_nme"]), f(&x["median_nme"]), f(&x["failure_rate"]), x["frames"]));
    }
    if let Some(rb) = r["robustness"].as_object() {
        s.push_str("## Robustness (franck, paper38; the paper's tracker enrolled on frame 0 with the model given, and the default front end)\n\n");
        let h = &rb["hidden_1s"];
        s.push_str(&format!("- face hidden for 1 s: reported lost in {}/{} hidden frames; frames until NME < 0.08 again: {}\n", h["reported_lost"], h["frames_hidden"], h["frames_to_recover"]));
        let c = &rb["third_covered_2s"];
        s.push_str(&format!("- a third covered for 2 s: visible points mean NME {}, covered points (placed by the model) {}\n", f(&c["visible_points"]["mean_nme"]), f(&c["covered_points"]["mean_nme"])));
        s.push_str(&format!(
            "- lighting ramp to half brightness: mean NME {} (failures {})\n",
            f(&rb["half_brightness"]["mean_nme"]),
            f(&rb["half_brightness"]["failure_rate"])
        ));
        if let Some(fe) = rb.get("front_end") {
            let h = &fe["hidden_1s"];
            let c = &fe["third_covered_2s"];
            s.push_str(&format!(
                "- the default front end (no enrollment, no start), the same three: hidden 1 s reported lost in {}/{}, back within {} frames; a third covered: visible {}, covered {}; half brightness {} (failures {})\n",
                h["reported_lost"], h["frames_hidden"], h["frames_to_recover"], f(&c["visible_points"]["mean_nme"]), f(&c["covered_points"]["mean_nme"]),
                f(&fe["half_brightness"]["mean_nme"]), f(&fe["half_brightness"]["failure_rate"])
            ));
        }
        if let Some(o) = rb["other_person_enrollment"].as_object() {
            for (k, v) in o {
                s.push_str(&format!(
                    "- enrolled on {k}, tracking franck: mean NME {} (failures {})\n",
                    f(&v["mean_nme"]),
                    f(&v["failure_rate"])
                ));
            }
        }
        let so = &rb["soak"];
        s.push_str(&format!(
            "- memory over {} frames: {} KiB at the start, {} KiB at the end\n",
            so["frames"], so["rss_kib_start"], so["rss_kib_end"]
        ));
    }
    s
}
