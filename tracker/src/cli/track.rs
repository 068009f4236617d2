//! `tracker track INPUT --enrollment E [--model M] …`.

use std::path::PathBuf;
use std::sync::mpsc;
use std::time::Instant;

use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use mimic_formats::{Packet, TrackHeader, TrackWriter};
use mimic_tracker::character_view::LoadedCharacter;
use mimic_tracker::convert;
use mimic_tracker::pipeline::{FrameResult, FrameView, StageTimes, TrackerParams};
use mimic_tracker::render::{draw_points, side_by_side, Canvas, PointStyle, Rgba, Transform2D};
use mimic_tracker::sink::{self, OscSender, UdpSender};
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
    /// Threads in all: 1 decodes and tracks on one; N ≥ 2 decode on one and split
    /// each frame's warp, jets and searches over the other N − 1 (the same track
    /// either way). Default 2, and 3 with --ahead.
    #[arg(long)]
    pub threads: Option<usize>,
    /// Frames ahead (needs --threads 3 or more, its default): while a frame is
    /// searched, the next one's region and jets are made beside it. More frames a
    /// second than splitting each frame alone, but the next frame's region is cut
    /// with the pose of one frame before, so the track is not bit for bit the one
    /// without.
    #[arg(long)]
    pub ahead: bool,
    /// Send every frame's result as a UDP packet to udp://HOST:PORT.
    #[arg(long)]
    pub stream: Option<String>,
    /// Send every frame as a FaceOSC-compatible OSC bundle to udp://HOST[:PORT]
    /// (port 8338, FaceOSC's, when left out): FaceOSC's addresses and units, and
    /// /mimic/e, /mimic/confidence, /mimic/character (formats/SPEC.md, "OSC output").
    #[arg(long, value_name = "udp://HOST[:PORT]")]
    pub osc: Option<String>,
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
    /// Every point's search places the whole retinotopic grid, as in the paper: by
    /// default the points that matched best are searched first and the others start
    /// where the face's motion takes them, placing only the grid's inner rings every
    /// other frame (a quarter fewer jets; see TrackerParams::anchors).
    #[arg(long)]
    pub whole_grid: bool,
    /// Stop after this many frames.
    #[arg(long)]
    pub max_frames: Option<u64>,
    /// No progress bar.
    #[arg(long, short)]
    pub quiet: bool,
}

impl TrackArgs {
    /// `--threads`, or its default: 2, and 3 with `--ahead` (one decodes, two track).
    fn threads(&self) -> usize {
        self.threads.unwrap_or(if self.ahead { 3 } else { 2 })
    }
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
    /// Frames whose jets were made ahead (`--ahead`).
    ahead: u64,
}

impl Stats {
    /// One frame's result, tracked in `seconds`.
    fn add(&mut self, result: &FrameResult, seconds: f64) {
        self.frames += 1;
        self.ahead += u64::from(result.ahead);
        if result.times.fit_ms > 0.0 || result.times.detect_ms > 0.0 {
            // Frames that ran the detector or the fit are counted apart.
            self.fit_frames += 1;
            self.fit_seconds += seconds;
        } else {
            self.tracking_seconds += seconds;
        }
        self.times.add(&result.times);
        self.evaluations += result.evaluations as u64;
        self.tracked += result.success as u64;
        self.detections += result.detected as u64;
    }

    /// Frames per second of the jets alone (frames without the detector or the fit).
    fn jet_fps(&self) -> f64 {
        (self.frames - self.fit_frames) as f64 / self.tracking_seconds.max(1e-9)
    }
}

/// What tracking is made of: the tracker and what its results are read with.
struct Setup {
    tracker: mimic_tracker::auto::FaceTracker,
    scheme: mimic_formats::Scheme,
    model_file: Option<mimic_formats::ExpressionModel>,
    model_path: Option<PathBuf>,
    params: TrackerParams,
    character: Option<LoadedCharacter>,
}

pub fn run(args: TrackArgs) -> CliResult {
    let mut setup = load(&args)?;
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
    let fps = source.fps().unwrap_or(25.0);
    let character = setup.character.take();
    let mut out = Outputs::open(&args, &setup, &spec, (w, h, fps), character)?;
    let bar = progress_bar(args.quiet, total);
    let mut stats = Stats::default();
    let wall = Instant::now();
    let max_frames = args.max_frames.unwrap_or(u64::MAX);
    let on_frame = |frame: &Frame, next: Option<&Frame>| -> CliResult<bool> {
        let t = Instant::now();
        let (result, _) = setup
            .tracker
            .track_view_ahead(frame.into(), next.map(FrameView::from));
        stats.add(&result, t.elapsed().as_secs_f64());
        out.frame(frame, &result, &setup.params)?;
        bar.inc(1);
        if stats.frames % 10 == 0 {
            bar.set_message(format!(
                "{:.0} fps tracking, {}",
                stats.jet_fps(),
                if result.success {
                    "tracking"
                } else {
                    "face lost"
                }
            ));
        }
        Ok(stats.frames < max_frames)
    };
    let lookahead = match (args.ahead, &spec) {
        (false, _) => Lookahead::None,
        (true, mimic_tracker::source::InputSpec::Camera(_)) => Lookahead::IfDecoded,
        (true, _) => Lookahead::Wait,
    };
    drive(source, args.threads(), lookahead, on_frame)?;
    stats.wall_seconds = wall.elapsed().as_secs_f64();
    bar.finish_and_clear();

    if stats.frames == 0 {
        return Err(format!("{}: no frames could be read", args.input));
    }
    let notes = out.finish()?;
    report(&args, &stats, &notes)?;
    if let Some(path) = &args.save_enrollment {
        let n = mimic_tracker::load::save_views(&setup.tracker, &setup.scheme, &args.input, path)?;
        eprintln!(
            "enrollment learnt from the video: {n} view(s) in {}",
            path.display()
        );
    }
    Ok(())
}

/// The tracker, its model and the character from the command line's files, and
/// the points of `--subset` / `--sparse`; `--init` applied.
fn load(args: &TrackArgs) -> CliResult<Setup> {
    use mimic_tracker::load::{load_tracker, ModelChoice, TrackerFiles};
    let pick: mimic_tracker::face::finder::FacePick =
        args.face.parse().map_err(|e| format!("--face: {e}"))?;
    if args.save_enrollment.is_some() && (args.enrollment.is_some() || args.no_fit) {
        return Err("--save-enrollment writes what was learnt from the video: it needs neither --enrollment nor --no-fit".into());
    }
    // Addresses first: a typo is said before the models load, not after.
    if let Some(t) = &args.stream {
        sink::parse_udp("--stream", t, None)?;
    }
    if let Some(t) = &args.osc {
        sink::parse_udp("--osc", t, Some(mimic_tracker::osc::DEFAULT_PORT))?;
    }
    let mut params = TrackerParams {
        mouth: !args.no_mouth,
        recentre_model: !args.keep_model_mean,
        anchors: if args.whole_grid {
            0
        } else {
            TrackerParams::default().anchors
        },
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
    params.subset = subset(args, &files)?;
    let loaded = load_tracker(&files, params.clone())?;
    for n in &loaded.notices {
        eprintln!("tracker: note: {n}");
    }
    let scheme = loaded.scheme.clone();
    let model_file = loaded.model.as_ref().map(|(m, _)| m.clone());
    let model_path = loaded.model.as_ref().map(|(_, p)| p.clone());
    let mut tracker = loaded.tracker;
    if args.threads() == 0 {
        return Err("--threads: expected 1 or more".into());
    }
    if args.ahead && args.threads() < 3 {
        eprintln!(
            "notice: --ahead needs --threads 3 or more (one decodes, two track); tracking one frame at a time"
        );
    }
    // One thread of N decodes (see `drive`).
    tracker
        .set_threads(args.threads().saturating_sub(1).max(1))
        .map_err(|e| format!("--threads: {e}"))?;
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
    Ok(Setup {
        tracker,
        scheme,
        model_file,
        model_path,
        params,
        character,
    })
}

/// The scheme's indices of `--subset` (or `--sparse`'s nine), None for all points.
fn subset(
    args: &TrackArgs,
    files: &mimic_tracker::load::TrackerFiles,
) -> CliResult<Option<Vec<usize>>> {
    let names: Vec<String> = if args.sparse {
        SPARSE9.iter().map(|s| s.to_string()).collect()
    } else {
        args.subset.clone()
    };
    if names.is_empty() {
        return Ok(None);
    }
    let scheme = mimic_tracker::load::scheme_for(files)?;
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
    if files.model == mimic_tracker::load::ModelChoice::None {
        return Err("--subset/--sparse track only some points and fill in the rest from the expression model: give --model".into());
    }
    Ok(Some(idx))
}

fn progress_bar(quiet: bool, total: Option<u64>) -> ProgressBar {
    if quiet {
        return ProgressBar::hidden();
    }
    let (bar, template) = match total {
        Some(n) => (
            ProgressBar::new(n),
            "{bar:40} {pos}/{len} frames  {msg}  eta {eta}",
        ),
        None => (ProgressBar::new_spinner(), "{spinner} {pos} frames  {msg}"),
    };
    bar.set_style(
        ProgressStyle::with_template(template).unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar
}

/// Which next frame `drive` hands `on_frame` beside the current one (`--ahead`:
/// the tracker makes its jets beside this frame's search).
#[derive(Clone, Copy, PartialEq)]
enum Lookahead {
    None,
    /// The next frame where it is already decoded (a camera: waiting for it would
    /// add a frame of latency).
    IfDecoded,
    /// The next frame, waited for (a file: it is only decoding).
    Wait,
}

/// Runs `on_frame` on every frame of `source` until it says stop, with the next
/// frame as `lookahead` says. With two or more threads, decoding runs on another
/// one, two frames ahead, so that decoding and tracking overlap.
fn drive(
    source: Box<dyn FrameSource>,
    threads: usize,
    lookahead: Lookahead,
    mut on_frame: impl FnMut(&Frame, Option<&Frame>) -> CliResult<bool>,
) -> CliResult {
    if threads < 2 {
        let mut source = source;
        while let Some(frame) = source.next_frame().map_err(|e| e.to_string())? {
            if !on_frame(&frame, None)? {
                break;
            }
        }
        return Ok(());
    }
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
    let mut pending = None;
    loop {
        let frame = match pending.take() {
            Some(f) => f,
            None => match rx.recv() {
                Ok(f) => f?,
                Err(_) => break,
            },
        };
        let next = match lookahead {
            Lookahead::None => None,
            Lookahead::IfDecoded => rx.try_recv().ok(),
            Lookahead::Wait => rx.recv().ok(),
        };
        let next = match next {
            Some(Ok(f)) => Some(f),
            Some(Err(e)) => {
                // This frame first; the decoder's error after it.
                on_frame(&frame, None)?;
                return Err(e);
            }
            None => None,
        };
        if !on_frame(&frame, next.as_ref())? {
            break;
        }
        pending = next;
    }
    drop(decoder);
    Ok(())
}

/// Where every frame's result goes: the track file, the stream, OSC, the video.
struct Outputs {
    m: usize,
    writer: Option<TrackWriter>,
    stream: Option<UdpSender>,
    osc: Option<OscSender>,
    /// For the video and `/mimic/character`.
    character: Option<LoadedCharacter>,
    video: Option<SideBySide>,
}

impl Outputs {
    /// Opens every output the command line asks for: a bad address or file is
    /// an error before the first frame. `video` is the frames' width, height and rate.
    fn open(
        args: &TrackArgs,
        setup: &Setup,
        spec: &mimic_tracker::source::InputSpec,
        video: (u32, u32, f64),
        character: Option<LoadedCharacter>,
    ) -> CliResult<Outputs> {
        let m = setup.model_file.as_ref().map_or(0, |m| m.m());
        let writer = match &args.output {
            Some(path) => {
                let mut header = TrackHeader::new(&setup.scheme, m);
                header.model = setup.model_path.as_ref().map(|p| p.display().to_string());
                header.source = Some(spec.to_string());
                if m > 0 {
                    header.e_origin = Some(setup.tracker.e_origin().into());
                }
                Some(TrackWriter::create(path, header, true, true).map_err(|e| e.to_string())?)
            }
            None => None,
        };
        let stream = match &args.stream {
            Some(target) => {
                let addr = sink::parse_udp("--stream", target, None)?;
                Some(UdpSender::connect("--stream", target, &addr)?)
            }
            None => None,
        };
        let osc = match &args.osc {
            Some(target) => Some(OscSender::connect("--osc", target, &setup.scheme)?),
            None => None,
        };
        let video = match &args.video_out {
            Some(path) => Some(SideBySide::new(
                path,
                video.0,
                video.1,
                video.2,
                setup.scheme.lines.clone(),
            )?),
            None => None,
        };
        Ok(Outputs {
            m,
            writer,
            stream,
            osc,
            character,
            video,
        })
    }

    fn frame(&mut self, frame: &Frame, result: &FrameResult, params: &TrackerParams) -> CliResult {
        let row = convert::track_row(
            frame.index,
            frame.timestamp,
            result,
            self.m,
            params,
            true,
            true,
        );
        if let Some(w) = self.writer.as_mut() {
            w.write_row(&row).map_err(|e| e.to_string())?;
        }
        let imitated = match &mut self.character {
            Some(c) if self.video.is_some() || self.osc.is_some() => {
                c.update(result, params);
                Some(&*c)
            }
            _ => None,
        };
        if let Some(v) = self.video.as_mut() {
            v.write(frame, result, imitated)?;
        }
        if let Some(o) = self.osc.as_mut() {
            o.send(result, imitated.map(|c| c.shape()));
        }
        if let Some(s) = self.stream.as_mut() {
            if let Ok(bytes) = Packet::from_track_row(&row, frame.index as u32).encode() {
                s.send(&bytes);
            }
        }
        Ok(())
    }

    /// Closes the files; what to tell the user about them and the network.
    fn finish(self) -> CliResult<Vec<String>> {
        let mut notes = vec![];
        if let Some(w) = self.writer {
            w.finish().map_err(|e| e.to_string())?;
        }
        if let Some(v) = self.video {
            let path = v.finish()?;
            notes.push(format!("side-by-side video: {}", path.display()));
        }
        for (what, udp) in [
            ("stream packets", self.stream.as_ref()),
            ("OSC bundles", self.osc.as_ref().map(|o| &o.udp)),
        ] {
            if let Some(u) = udp {
                let dropped = match u.dropped() {
                    0 => String::new(),
                    n => format!(" ({n} could not go: nobody listening?)"),
                };
                notes.push(format!("{} {what} sent to {}{dropped}", u.sent(), u.peer));
            }
        }
        Ok(notes)
    }
}

/// The closing lines on stderr, and `--stats`.
fn report(args: &TrackArgs, stats: &Stats, notes: &[String]) -> CliResult {
    for n in notes {
        eprintln!("{n}");
    }
    let fps = stats.jet_fps();
    if let Some(path) = &args.stats {
        write_stats(path, stats, fps, args)?;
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
    Ok(())
}

/// `--video-out`: the frame with its points | the imitation (or, without a
/// character, the tracked shape on white).
struct SideBySide {
    writer: mimic_tracker::sink::VideoWriter,
    path: PathBuf,
    lines: Vec<mimic_formats::Line>,
    size: (u32, u32),
}

impl SideBySide {
    fn new(
        path: &PathBuf,
        w: u32,
        h: u32,
        fps: f64,
        lines: Vec<mimic_formats::Line>,
    ) -> CliResult<SideBySide> {
        let writer = mimic_tracker::sink::VideoWriter::create(path, 2 * w, h, fps)
            .map_err(|e| e.to_string())?;
        Ok(SideBySide {
            writer,
            path: path.clone(),
            lines,
            size: (w, h),
        })
    }

    /// One frame; `character` already updated with `result`.
    fn write(
        &mut self,
        frame: &Frame,
        result: &FrameResult,
        character: Option<&LoadedCharacter>,
    ) -> CliResult {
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
        let right = match character {
            Some(character) => character.render(character.shape(), w, h, 10.0),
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
        "stage_ms_per_frame": s
            .times
            .named()
            .iter()
            .map(|&(name, ms)| (name.to_string(), serde_json::Value::from(per(ms))))
            .collect::<serde_json::Map<_, _>>(),
        "threads": args.threads(),
        "ahead": args.ahead,
        "frames_made_ahead": s.ahead,
    });
    let text = serde_json::to_string_pretty(&json).map_err(|e| e.to_string())?;
    mimic_formats::atomic::write_atomic(path, text.as_bytes()).map_err(|e| e.to_string())
}
