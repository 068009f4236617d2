//! mimic's viewer: a face tracked in live video and a drawn character imitating
//! it, side by side (Cao & Guo), locally or from a UDP stream.
//!
//! The GUI holds no math: tracking, imitation and drawing are `mimic_tracker`'s,
//! files are `mimic_formats`'. `app::ViewerApp::ui` is what the window, the
//! egui_kittest tests and `--bench` all run.

pub mod app;
pub mod assets;
pub mod bench;
pub mod cli;
pub mod remote;
pub mod scene;
pub mod worker;

use std::path::Path;

use mimic_formats::{Enrollment, ExpressionModel, Points};
use mimic_tracker::convert;
use mimic_tracker::pipeline::{Tracker, TrackerParams};
use mimic_tracker::source::{self, FrameSource, InputSpec};

use crate::app::{Config, Controls, ViewerApp};
use crate::assets::Setup;
use crate::worker::{SourceFactory, Waker, Worker, WorkerConfig};

/// The tracker for an enrollment (and model): the same construction as `tracker track`.
pub fn build_tracker(
    enrollment: &Enrollment,
    enrollment_path: &Path,
    model: Option<&ExpressionModel>,
    init: Option<&Path>,
) -> Result<Tracker, String> {
    let params = TrackerParams::default();
    let at = enrollment_path.display();
    let reference = convert::reference(enrollment, &params).map_err(|e| format!("{at}: {e}"))?;
    let gabor = convert::gabor_params(enrollment).map_err(|e| format!("{at}: {e}"))?;
    let model = match model {
        Some(m) => Some(convert::expression_model(m).map_err(|e| format!("expression model: {e}"))?),
        None => None,
    };
    let mut tracker = Tracker::new(reference, model, params, gabor).map_err(|e| format!("{at}: {e}"))?;
    tracker.set_scheme(&enrollment.scheme);
    if let Some(init) = init {
        let pts = Points::read_any(init, Some(&enrollment.scheme)).map_err(|e| e.to_string())?;
        let placed = pts.placed().ok_or_else(|| format!("{}: not every point is placed", init.display()))?;
        tracker.init(&placed).map_err(|e| format!("{}: {e}", init.display()))?;
    }
    Ok(tracker)
}

/// Opens the input once now (so that a bad one is a command-line error) and
/// again whenever the worker starts it over.
pub fn source_factory(input: &str, folder_fps: f64) -> Result<(SourceFactory, (u32, u32)), String> {
    let spec = InputSpec::parse(input).map_err(|e| e.to_string())?;
    let first = source::open(&spec, folder_fps).map_err(|e| e.to_string())?;
    let size = first.size();
    if size.0 < 32 || size.1 < 32 {
        return Err(format!("{input}: frames of {}×{} are too small for the jets (at least 32×32)", size.0, size.1));
    }
    let mut first: Option<Box<dyn FrameSource>> = Some(first);
    let factory: SourceFactory = Box::new(move || match first.take() {
        Some(s) => Ok(s),
        None => source::open(&spec, folder_fps).map_err(|e| e.to_string()),
    });
    Ok((factory, size))
}

/// The local viewer for the command line `args`, frames from `input`.
pub fn local_app(args: &cli::Args, input: &str, setup: Setup, waker: Option<Waker>, worker_config: WorkerConfig) -> Result<ViewerApp, String> {
    let (open, size) = source_factory(input, args.fps)?;
    let tracker = match &setup.enrollment {
        Some((p, e)) => Some(build_tracker(e, p, setup.model.as_ref().map(|(_, m)| m), args.init.as_deref())?),
        None => None,
    };
    let can_track = tracker.is_some();
    let lines = setup.enrollment.as_ref().map(|(_, e)| e.scheme.lines.clone()).unwrap_or_default();
    let worker = Worker::spawn(open, tracker, worker_config.clone(), waker);
    let config = Config {
        model: setup.model.map(|(_, m)| m),
        character: setup.character,
        lines,
        notices: setup.notices,
        controls: Controls { paused: worker_config.paused, looping: worker_config.looping, record_side_by_side: args.side_by_side, ..Controls::default() },
        record: args.record.clone(),
        quit_after: args.frames,
        frame_size: size,
    };
    Ok(ViewerApp::local(worker, input, can_track, config))
}

/// The remote viewer: packets arriving at `--listen`.
pub fn remote_app(args: &cli::Args, listen: &str, setup: Setup, waker: Option<Waker>) -> Result<ViewerApp, String> {
    let addr = cli::parse_udp("--listen", listen)?;
    let listener = remote::Listener::bind(&addr, waker)?;
    let lines = setup.model.as_ref().map(|(_, m)| m.scheme.lines.clone()).unwrap_or_default();
    let config = Config {
        model: setup.model.map(|(_, m)| m),
        character: setup.character,
        lines,
        notices: setup.notices,
        controls: Controls { paused: args.paused, record_side_by_side: args.side_by_side, ..Controls::default() },
        record: args.record.clone(),
        quit_after: args.frames,
        frame_size: args.frame_size,
    };
    let shown = listener.local_addr.to_string();
    Ok(ViewerApp::remote(listener, shown, config))
}
