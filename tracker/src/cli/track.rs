//! `tracker track INPUT --enrollment E [--model M] …`.

use std::net::UdpSocket;
use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mimic_formats::{Packet, TrackHeader, TrackWriter};
use mimic_tracker::character_view::LoadedCharacter;
use mimic_tracker::convert;
use mimic_tracker::pipeline::{FrameResult, StageTimes, TrackerParams};
use mimic_tracker::render::{draw_points, side_by_side, Canvas, PointStyle, Rgba, Transform2D};
use mimic_tracker::source::{Frame, FrameSource};

use super::CliResult;

#[derive(Args)]
pub struct TrackArgs {
    /// A video file (anything FFmpeg reads), a folder of images, or camera:N.
    pub input: String,
    /// The person's enrollment (.npz, from `tracker enroll`). Without one, the
    /// face is found and fitted by the person-independent fit, and the person is
    /// enrolled from the video itself (see --save-enrollment).
    #[arg(long)]
    pub enrollment: Option<PathBuf>,
    /// Write the enrollment learnt from the video (when no --enrollment is given).
    #[arg(long)]
    pub save_enrollment: Option<PathBuf>,
    /// Landmark scheme without an enrollment: built-in name or scheme file
    /// (default: the model's, else paper38).
    #[arg(long)]
    pub scheme: Option<String>,
    /// Which face to follow when there are several: largest or center (it is
    /// kept while it stays).
    #[arg(long, default_value = "largest")]
    pub face: String,
    /// Another landmark map for the fit (default: assets/default/fit.npz).
    #[arg(long)]
    pub fit_map: Option<PathBuf>,
    /// The paper's tracker alone: no person-independent fit (needs --enrollment;
    /// the face is found by the enrolled jets, and nothing checks them).
    #[arg(long)]
    pub no_fit: bool,
    /// Expression model (.npz, from `modeler build`): model-based adjustment and e;
    /// default: the embedded one (assets/default/model.npz) when its scheme fits.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Track without an expression model (no adjustment, no e).
    #[arg(long, conflicts_with = "model")]
    pub no_model: bool,
    /// Character (.json) to imitate; needs --model.
    #[arg(long)]
    pub character: Option<PathBuf>,
    /// Points of the first frame; without it the face is found automatically.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Track CSV to write.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Statistics JSON to write: frames, tracking-only fps, time per stage.
    #[arg(long)]
    pub stats: Option<PathBuf>,
    /// Threads: 1 decodes and tracks on one thread; 2 or more decode on another.
    #[arg(long, default_value_t = 2)]
    pub threads: usize,
    /// Send every frame's result as a UDP packet to udp://HOST:PORT.
    #[arg(long)]
    pub stream: Option<String>,
    /// Write a side-by-side video (frame with points | imitation).
    #[arg(long)]
    pub video_out: Option<PathBuf>,
    /// Track only these points (comma-separated names of the scheme) and fill in
    /// the rest from the model (sec. 3.4); needs --model.
    #[arg(long, value_delimiter = ',')]
    pub subset: Vec<String>,
    /// Track the paper's nine points only (paper38: brows, pupils, nose tip,
    /// mouth corners, lower lip, chin); needs --model.
    #[arg(long, conflicts_with = "subset")]
    pub sparse: bool,
    /// Keep the expression model's own mean (the paper's adjustment): by default the
    /// model is re-centred on the enrolled face, so e = 0 is the enrolled expression
    /// and a model of other people does not pull this face towards theirs.
    #[arg(long)]
    pub keep_model_mean: bool,
    /// Do not use colour for the mouth (the jets alone place it).
    #[arg(long)]
    pub no_mouth: bool,
    /// Stop after this many frames.
    #[arg(long)]
    pub max_frames: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

/// The nine points of `--sparse` (paper sec. 4: "nine points, which contain most
/// information of facial expression and head pose").
const SPARSE9: [&str; 9] = [
    "brow_r_mid",
    "brow_l_mid",
    "pupil_r",
    "pupil_l",
    "nose_tip",
    "mouth_r_corner",
    "mouth_l_corner",
    "lip_lower_mid",
    "chin",
];

/// What `--stats` writes.
#[derive(Default)]
struct Stats {
    frames: u64,
    tracked: u64,
    detections: u64,
    times: StageTimes,
    tracking_seconds: f64,
    /// Frames that ran the detector or the fit, and their time.
    fit_frames: u64,
    fit_seconds: f64,
    wall_seconds: f64,
    evaluations: u64,
}

fn parse_udp(target: &str) -> CliResult<String> {
    let addr = target
        .strip_prefix("udp://")
        .ok_or_else(|| format!("--stream {target}: expected udp://HOST:PORT"))?;
    if addr
        .rsplit_once(':')
        .and_then(|(_, p)| p.parse::<u16>().ok())
        .is_none()
    {
        return Err(format!(
            "--stream {target}: expected udp://HOST:PORT with a port number"
        ));
    }
    Ok(addr.to_string())
}

pub fn run(args: TrackArgs) -> CliResult {
    use mimic_tracker::load::{load_tracker, ModelChoice, TrackerFiles};
    let pick: mimic_tracker::face::finder::FacePick =
        args.face.parse().map_err(|e| format!("--face: {e}"))?;
    if args.save_enrollment.is_some() && (args.enrollment.is_some() || args.no_fit) {
        return Err("--save-enrollment writes what was learnt from the video: it needs neither --enrollment nor --no-fit".into());
    }
    let mut params = TrackerParams {
        mouth: !args.no_mouth,
        recentre_model: !args.keep_model_mean,
        ..TrackerParams::default()
    };
    let files = TrackerFiles {
        enrollment: args.enrollment.clone(),
        model: match (&args.model, args.no_model) {
            (_, true) => ModelChoice::None,
            (Some(p), false) => ModelChoice::Path(p.clone()),
            (None, false) => ModelChoice::Default,
        },
        scheme: args.scheme.clone(),
        fit_map: args.fit_map.clone(),
        fit: !args.no_fit,
    };
    let names: Vec<String> = if args.sparse {
        SPARSE9.iter().map(|s| s.to_string()).collect()
    } else {
        args.subset.clone()
    };
    if !names.is_empty() {
        let scheme = mimic_tracker::load::scheme_for(&files)?;
        let mut idx = vec![];
        for name in &names {
            let i = scheme.index_of(name).ok_or_else(|| {
                format!(
                    "--subset: scheme '{}' has no point '{name}' (its points: {})",
                    scheme.name,
                    scheme
                        .points
                        .iter()
                        .map(|p| p.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                )
            })?;
            idx.push(i);
        }
        if files.model == ModelChoice::None {
            return Err("--subset/--sparse track only some points and fill in the rest from the expression model: give --model".into());
        }
        params.subset = Some(idx);
    }
    let loaded = load_tracker(&files, params.clone())?;
    for n in &loaded.notices {
        eprintln!("tracker: note: {n}");
    }
    let scheme = loaded.scheme.clone();
    let model_file = loaded.model.as_ref().map(|(m, _)| m.clone());
    let model_path = loaded.model.as_ref().map(|(_, p)| p.clone());
    let mut tracker = loaded.tracker;
    if let mimic_tracker::auto::FaceTracker::Auto(a) = &mut tracker {
        a.auto.pick = pick;
    }
    let character = match &args.character {
        Some(c) => {
            let Some(m) = &model_file else {
                return Err(format!(
                    "{}: a character needs an expression model (--model)",
                    c.display()
                ));
            };
            Some(mimic_tracker::load::load_character(c, m)?)
        }
        None => None,
    };
    if let Some(v) = &args.video_out {
        mimic_tracker::sink::encoder_for(v).map_err(|e| e.to_string())?;
    }

    if let Some(init) = &args.init {
        mimic_tracker::load::init_from_file(&mut tracker, init, &scheme)?;
    }

    let (spec, source) = super::open_input(&args.input)?;
    let (w, h) = source.size();
    if w < 32 || h < 32 {
        return Err(format!(
            "{}: frames of {w}×{h} are too small for the jets (at least 32×32)",
            args.input
        ));
    }
    let total = source
        .frame_count()
        .map(|n| args.max_frames.map_or(n, |m| m.min(n)));
    let m = model_file.as_ref().map_or(0, |m| m.m());
    let mut writer = match &args.output {
        Some(path) => {
            let mut header = TrackHeader::new(&scheme, m);
            header.model = model_path.as_ref().map(|p| p.display().to_string());
            header.source = Some(spec.to_string());
            if m > 0 {
                header.e_origin = Some(tracker.e_origin().into());
            }
            Some(TrackWriter::create(path, header, true, true).map_err(|e| e.to_string())?)
        }
        None => None,
    };
    let socket = match &args.stream {
        Some(target) => {
            let addr = parse_udp(target)?;
            let socket = UdpSocket::bind("0.0.0.0:0")
                .map_err(|e| format!("--stream: cannot open a UDP socket: {e}"))?;
            socket
                .connect(&addr)
                .map_err(|e| format!("--stream {target}: {e}"))?;
            Some(socket)
        }
        None => None,
    };

    let bar = if args.quiet {
        ProgressBar::hidden()
    } else if let Some(n) = total {
        let b = ProgressBar::new(n);
        b.set_style(
            ProgressStyle::with_template("{bar:40} {pos}/{len} frames  {msg}  eta {eta}")
                .unwrap_or_else(|_| ProgressStyle::default_bar()),
        );
        b
    } else {
        let b = ProgressBar::new_spinner();
        b.set_style(
            ProgressStyle::with_template("{spinner} {pos} frames  {msg}")
                .unwrap_or_else(|_| ProgressStyle::default_spinner()),
        );
        b
    };

    let mut video = match &args.video_out {
        Some(path) => Some(SideBySide::new(
            path,
            w,
            h,
            source.fps().unwrap_or(25.0),
            character,
            scheme.lines.clone(),
        )?),
        None => None,
    };
    let mut stats = Stats::default();
    let wall = Instant::now();
    let max_frames = args.max_frames.unwrap_or(u64::MAX);
    let mut on_frame = |frame: &Frame| -> CliResult<bool> {
        let t = Instant::now();
        let result = tracker.track_rgb(frame.width as usize, frame.height as usize, &frame.rgb);
        let dt = t.elapsed().as_secs_f64();
        stats.frames += 1;
        if result.times.fit_ms > 0.0 || result.times.detect_ms > 0.0 {
            // Frames that ran the detector or the fit are counted apart.
            stats.fit_frames += 1;
            stats.fit_seconds += dt;
        } else {
            stats.tracking_seconds += dt;
        }
        stats.times.add(&result.times);
        stats.evaluations += result.evaluations as u64;
        stats.tracked += result.success as u64;
        stats.detections += result.detected as u64;
        let row = convert::track_row(
            frame.index,
            frame.timestamp,
            &result,
            m,
            &params,
            true,
            true,
        );
        if let Some(w) = writer.as_mut() {
            w.write_row(&row).map_err(|e| e.to_string())?;
        }
        if let Some(v) = video.as_mut() {
            v.write(frame, &result, &params)?;
        }
        if let Some(s) = &socket {
            let packet = Packet::from_track_row(&row, frame.index as u32);
            if let Ok(bytes) = packet.encode() {
                // A receiver that is not there yet is not an error: UDP is fire and forget.
                let _ = s.send(&bytes);
            }
        }
        bar.inc(1);
        if stats.frames % 10 == 0 {
            bar.set_message(format!(
                "{:.0} fps tracking, {}",
                (stats.frames - stats.fit_frames) as f64 / stats.tracking_seconds.max(1e-9),
                if result.success {
                    "tracking"
                } else {
                    "face lost"
                }
            ));
        }
        Ok(stats.frames < max_frames)
    };

    if args.threads >= 2 {
        // Decode on another thread, two frames ahead, so that decoding and tracking overlap.
        let (tx, rx) = mpsc::sync_channel::<Result<Frame, String>>(2);
        let mut source = source;
        let decoder = std::thread::spawn(move || loop {
            match source.next_frame() {
                Ok(Some(f)) => {
                    if tx.send(Ok(f)).is_err() {
                        break;
                    }
                }
                Ok(None) => break,
                Err(e) => {
                    let _ = tx.send(Err(e.to_string()));
                    break;
                }
            }
        });
        for frame in rx.iter() {
            if !on_frame(&frame?)? {
                break;
            }
        }
        drop(decoder);
    } else {
        let mut source: Box<dyn FrameSource> = source;
        while let Some(frame) = source.next_frame().map_err(|e| e.to_string())? {
            if !on_frame(&frame)? {
                break;
            }
        }
    }
    stats.wall_seconds = wall.elapsed().as_secs_f64();
    bar.finish_and_clear();

    if stats.frames == 0 {
        return Err(format!("{}: no frames could be read", args.input));
    }
    if let Some(w) = writer {
        w.finish().map_err(|e| e.to_string())?;
    }
    if let Some(v) = video {
        let path = v.finish()?;
        eprintln!("side-by-side video: {}", path.display());
    }
    let jet_frames = stats.frames - stats.fit_frames;
    let fps = jet_frames as f64 / stats.tracking_seconds.max(1e-9);
    if let Some(path) = &args.stats {
        write_stats(path, &stats, fps, &args)?;
    }
    let fit_note = if stats.fit_frames > 0 {
        format!(
            "; {} frames ran the detector or the fit, {:.1} ms each",
            stats.fit_frames,
            1e3 * stats.fit_seconds / stats.fit_frames as f64
        )
    } else {
        String::new()
    };
    eprintln!(
        "tracked {} frames: face found in {} ({:.1}%), {:.0} frames per second by the jets ({:.2} ms a frame){fit_note}{}",
        stats.frames,
        stats.tracked,
        100.0 * stats.tracked as f64 / stats.frames as f64,
        fps,
        1e3 / fps.max(1e-9),
        args.output.as_ref().map(|p| format!("; track: {}", p.display())).unwrap_or_default()
    );
    if let Some(path) = &args.save_enrollment {
        let n = mimic_tracker::load::save_views(&tracker, &scheme, &args.input, path)?;
        eprintln!(
            "enrollment learnt from the video: {n} view(s) in {}",
            path.display()
        );
    }
    Ok(())
}

/// `--video-out`: the frame with its points | the imitation (or, without a
/// character, the tracked shape on white).
struct SideBySide {
    writer: mimic_tracker::sink::VideoWriter,
    path: PathBuf,
    character: Option<LoadedCharacter>,
    lines: Vec<mimic_formats::Line>,
    size: (u32, u32),
}

impl SideBySide {
    fn new(
        path: &PathBuf,
        w: u32,
        h: u32,
        fps: f64,
        character: Option<LoadedCharacter>,
        lines: Vec<mimic_formats::Line>,
    ) -> CliResult<SideBySide> {
        let writer = mimic_tracker::sink::VideoWriter::create(path, 2 * w, h, fps)
            .map_err(|e| e.to_string())?;
        Ok(SideBySide {
            writer,
            path: path.clone(),
            character,
            lines,
            size: (w, h),
        })
    }

    fn write(&mut self, frame: &Frame, result: &FrameResult, params: &TrackerParams) -> CliResult {
        let (w, h) = self.size;
        let mut left =
            Canvas::from_rgb(&frame.rgb, frame.width, frame.height).map_err(|e| e.to_string())?;
        let conf: Vec<f64> = result.point_confidence.iter().map(|c| *c as f64).collect();
        draw_points(
            &mut left,
            &result.points,
            &conf,
            !result.success,
            Some(&self.lines),
            &Transform2D::IDENTITY,
            &PointStyle::default(),
        );
        let right = match &mut self.character {
            Some(character) => {
                character.update(result, params);
                character.render(character.shape(), w, h, 10.0)
            }
            None => {
                let mut c = Canvas::new(w, h);
                c.clear(Rgba::WHITE);
                draw_points(
                    &mut c,
                    &result.points,
                    &conf,
                    !result.success,
                    Some(&self.lines),
                    &Transform2D::IDENTITY,
                    &PointStyle::default(),
                );
                c
            }
        };
        let both = side_by_side(&left, &right);
        self.writer
            .write_rgb(&both.to_rgb())
            .map_err(|e| e.to_string())
    }

    fn finish(self) -> CliResult<PathBuf> {
        self.writer.finish().map_err(|e| e.to_string())?;
        Ok(self.path)
    }
}

fn write_stats(path: &std::path::Path, s: &Stats, fps: f64, args: &TrackArgs) -> CliResult {
    let per = |ms: f64| ms / s.frames as f64;
    let json = serde_json::json!({
        "input": args.input,
        "frames": s.frames,
        "frames_tracked": s.tracked,
        "detections": s.detections,
        "fps": fps,
        "ms_per_frame": 1e3 / fps,
        "wall_seconds": s.wall_seconds,
        "frames_with_fit_or_detection": s.fit_frames,
        "ms_per_fit_or_detection_frame": if s.fit_frames > 0 { 1e3 * s.fit_seconds / s.fit_frames as f64 } else { 0.0 },
        "jet_evaluations_per_frame": s.evaluations as f64 / s.frames as f64,
        "stage_ms_per_frame": {
            "warp": per(s.times.warp_ms),
            "jets": per(s.times.jets_ms),
            "search": per(s.times.search_ms),
            "adjust": per(s.times.adjust_ms),
            "detect": per(s.times.detect_ms),
            "fit": per(s.times.fit_ms),
            "mouth": per(s.times.mouth_ms),
        },
        "threads": args.threads,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    mimic_formats::atomic::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}
