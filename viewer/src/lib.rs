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

use mimic_formats::{ExpressionModel, Line, Scheme};
use mimic_tracker::auto::FaceTracker;
use mimic_tracker::load::{load_tracker, scheme_for, ModelChoice};
use mimic_tracker::pipeline::TrackerParams;
use mimic_tracker::source::{self, FrameSource, InputSpec};

use crate::app::{Config, Controls, ViewerApp};
use crate::worker::{SourceFactory, Tracking, Waker, Worker, WorkerConfig};

/// What local tracking starts with.
pub struct LocalSetup {
    /// None: the tracker could not be made from the defaults (the notices say why).
    pub tracking: Option<Tracking>,
    /// The expression model file (e and the character's imitation are in its modes).
    pub model: Option<ExpressionModel>,
    pub lines: Vec<Line>,
    /// What was chosen for the user, and what is missing.
    pub notices: Vec<String>,
}

/// The tracker for the command line, through `mimic_tracker::load::load_tracker`
/// (the same construction as `tracker track`). Files or choices named on the
/// command line that do not work are an error; defaults that do not are a notice
/// (the window then shows the frames untracked).
pub fn load_local(args: &cli::Args, input: &str) -> Result<LocalSetup, String> {
    let files = args.tracker_files();
    let params = TrackerParams::default();
    let mut notices = Vec::new();
    let loaded = match load_tracker(&files, params) {
        Ok(l) => l,
        Err(e) if args.names_tracker_files() => return Err(e),
        Err(e) => {
            notices.push(format!("cannot track: {e}"));
            let lines = scheme_for(&files).map(|s| s.lines).unwrap_or_default();
            return Ok(LocalSetup {
                tracking: None,
                model: None,
                lines,
                notices,
            });
        }
    };
    notices.extend(loaded.notices);
    let mut tracker = loaded.tracker;
    if let FaceTracker::Auto(a) = &mut tracker {
        a.auto.pick = args.face;
    }
    tracker
        .set_threads(args.threads.into())
        .map_err(|e| format!("--threads: {e}"))?;
    if let Some(init) = &args.init {
        mimic_tracker::load::init_from_file(&mut tracker, init, &loaded.scheme)?;
    }
    if files.enrollment.is_none() {
        notices.push("no enrollment: the face is found and fitted by the person-independent fit, and the person is enrolled from the video itself".into());
    }
    let lines = loaded.scheme.lines.clone();
    let osc = match &args.osc {
        Some(target) => Some(mimic_tracker::sink::OscSender::connect(
            "--osc",
            target,
            &loaded.scheme,
        )?),
        None => None,
    };
    let tracking = Tracking {
        tracker,
        scheme: loaded.scheme,
        source: input.to_string(),
        enrollment: files.enrollment.clone(),
        osc,
    };
    Ok(LocalSetup {
        tracking: Some(tracking),
        model: loaded.model.map(|(m, _)| m),
        lines,
        notices,
    })
}

/// Remote mode tracks nothing here: only the expression model, for the
/// character (`--model`, else the embedded default of `--scheme`, else model.npz).
pub fn remote_model(args: &cli::Args) -> Result<(Option<ExpressionModel>, Vec<String>), String> {
    let path = match args.tracker_files().model {
        ModelChoice::Path(p) => {
            return Ok((
                Some(ExpressionModel::read(&p, None).map_err(|e| e.to_string())?),
                vec![],
            ))
        }
        ModelChoice::None => None,
        ModelChoice::Default => {
            let scheme = match &args.scheme {
                Some(s) => Some(
                    Scheme::from_name_or_path(s)
                        .map_err(|e| e.to_string())?
                        .name,
                ),
                None => None,
            };
            mimic_tracker::assets::default_model(scheme.as_deref())
        }
    };
    match path {
        Some(p) => match ExpressionModel::read(&p, None) {
            Ok(m) => Ok((Some(m), vec![])),
            Err(e) => Ok((None, vec![format!("no expression model: the default is unusable: {e}")])),
        },
        None => Ok((None, vec!["no expression model, so no imitation: give --model (make one with `modeler build SAMPLES… -o model.npz`)".into()])),
    }
}

/// Opens the input once now (so that a bad one is a command-line error) and
/// again whenever the worker starts it over.
pub fn source_factory(input: &str, folder_fps: f64) -> Result<(SourceFactory, (u32, u32)), String> {
    let spec = InputSpec::parse(input).map_err(|e| e.to_string())?;
    let first = source::open(&spec, folder_fps).map_err(|e| e.to_string())?;
    let size = first.size();
    if size.0 < 32 || size.1 < 32 {
        return Err(format!(
            "{input}: frames of {}×{} are too small for the jets (at least 32×32)",
            size.0, size.1
        ));
    }
    let mut first: Option<Box<dyn FrameSource>> = Some(first);
    let factory: SourceFactory = Box::new(move || match first.take() {
        Some(s) => Ok(s),
        None => source::open(&spec, folder_fps).map_err(|e| e.to_string()),
    });
    Ok((factory, size))
}

/// The local viewer for the command line `args`, frames from `input`.
pub fn local_app(
    args: &cli::Args,
    input: &str,
    waker: Option<Waker>,
    worker_config: WorkerConfig,
) -> Result<ViewerApp, String> {
    // The tracker first: a bad file named on the command line is the first thing said.
    let setup = load_local(args, input)?;
    let (open, size) = source_factory(input, args.fps)?;
    let (character, more) = match &setup.model {
        Some(m) => {
            assets::load_character_for(args.character.as_deref(), &assets::asset_dirs(), Some(m))?
        }
        None if args.character.is_some() => {
            assets::load_character(args.character.as_deref(), &assets::asset_dirs())?
        }
        None => (None, vec![]),
    };
    let can_track = setup.tracking.is_some();
    let worker = Worker::spawn(open, setup.tracking, worker_config.clone(), waker);
    let config = Config {
        model: setup.model,
        character,
        lines: setup.lines,
        notices: setup.notices.into_iter().chain(more).collect(),
        controls: Controls {
            paused: worker_config.paused,
            looping: worker_config.looping,
            record_side_by_side: args.side_by_side,
            save_path: args.save_enrollment.as_ref().map_or_else(
                || Controls::default().save_path,
                |p| p.display().to_string(),
            ),
            ..Controls::default()
        },
        record: args.record.clone(),
        quit_after: args.frames,
        frame_size: size,
        enrollment: args.enrollment.clone(),
    };
    Ok(ViewerApp::local(worker, input, can_track, config))
}

/// The remote viewer: packets arriving at `--listen`.
pub fn remote_app(
    args: &cli::Args,
    listen: &str,
    waker: Option<Waker>,
) -> Result<ViewerApp, String> {
    let addr = mimic_tracker::sink::parse_udp("--listen", listen, None)?;
    let (model, mut notices) = remote_model(args)?;
    let (character, more) = assets::load_character_for(
        args.character.as_deref(),
        &assets::asset_dirs(),
        model.as_ref(),
    )?;
    notices.extend(more);
    let listener = remote::Listener::bind(&addr, waker)?;
    let lines = model
        .as_ref()
        .map(|m| m.scheme.lines.clone())
        .unwrap_or_default();
    let config = Config {
        model,
        character,
        lines,
        notices,
        controls: Controls {
            paused: args.paused,
            record_side_by_side: args.side_by_side,
            ..Controls::default()
        },
        record: args.record.clone(),
        quit_after: args.frames,
        frame_size: args.frame_size,
        ..Config::default()
    };
    let shown = listener.local_addr.to_string();
    Ok(ViewerApp::remote(listener, shown, config))
}
