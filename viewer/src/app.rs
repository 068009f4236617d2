//! The viewer's state (`ViewerApp`) and its panels. `ViewerApp::ui` is the one
//! function the window, the egui_kittest tests and `--bench` all run.

use std::collections::VecDeque;
use std::path::{Path, PathBuf};
use std::time::Instant;

use egui::{Color32, RichText, TextureHandle, TextureOptions};
use mimic_formats::{Character, ExpressionModel, Line};
use mimic_tracker::auto::Mode as FrontMode;
use mimic_tracker::pipeline::{FrameResult, StageTimes, TrackerParams};
use mimic_tracker::render::{side_by_side, Canvas};
use mimic_tracker::sink::VideoWriter;
use mimic_tracker::source::Frame;

use crate::remote::{packet_result, Listener, RemoteStats};
use crate::scene::{color_image, frame_canvas, CharacterView, Overlays};
use crate::worker::{Command, Event, FrontEnd, Worker};

/// Frames of expression history in the scrolling plot.
pub const HISTORY: usize = 200;
/// Frames the "found again" banner stays up.
pub const FOUND_BANNER_FRAMES: u64 = 40;
/// Below this confidence a tracked face is shown as unsure.
pub const UNSURE_BELOW: f32 = 0.5;
/// Where "Save enrollment…" writes when no path is given.
pub const DEFAULT_SAVE_PATH: &str = "enrollment_learnt.npz";

/// Where frames come from.
pub enum Mode {
    /// Tracking here: a worker thread decodes and tracks `input`.
    Local {
        worker: Worker,
        input: String,
        can_track: bool,
    },
    /// Drawing from the stream packets arriving at `address`.
    Remote {
        listener: Listener,
        address: String,
        raw_size: (u32, u32),
        stats: RemoteStats,
    },
}

/// The state of the controls (what the buttons and check boxes show).
#[derive(Clone, Debug, PartialEq)]
pub struct Controls {
    pub paused: bool,
    pub looping: bool,
    pub overlays: Overlays,
    pub follow_pose: bool,
    pub record_path: String,
    pub record_side_by_side: bool,
    /// Where "Save enrollment…" writes (`--save-enrollment`, else enrollment_learnt.npz).
    pub save_path: String,
}

/// What a control asks for; applied by [`ViewerApp::apply`].
#[derive(Clone, Debug, PartialEq)]
pub enum Action {
    SetPaused(bool),
    Step,
    SetLoop(bool),
    Reinit,
    FollowPose(bool),
    StartRecording,
    StopRecording,
    LoadCharacter(PathBuf),
    /// Write the enrollment learnt from the video (to `Controls::save_path`).
    SaveEnrollment,
    Redraw,
    /// Show or hide the shortcuts (F1).
    ToggleHelp,
}

/// The window's keys, for the F1 help (as the annotator's).
pub const SHORTCUTS: &[(&str, &str)] = &[
    ("space", "pause / play"),
    ("right arrow", "step one frame (local video)"),
    ("F1", "this help"),
];

/// A message shown in the window (and printed on stderr).
#[derive(Clone, Debug, PartialEq)]
pub struct Notice {
    pub text: String,
    pub error: bool,
}

/// The banner over the views.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Banner {
    None,
    /// No face in the last frame (after one had been tracked, or none yet).
    Lost,
    /// A face, but the tracker is not sure of it (confidence below [`UNSURE_BELOW`]).
    Unsure,
    /// The face is tracked again after a loss (shown for a few frames).
    FoundAgain,
    /// No tracker could be made (see the notices): frames are shown, nothing is tracked.
    CannotTrack,
    /// Remote mode before the first packet.
    Waiting,
}

/// The "Face" panel's lines: what the front end does, in words.
#[derive(Clone, Debug, PartialEq)]
pub struct FrontStatus {
    /// searching for a face / fitting (not enrolled yet) / tracking with your jets / …
    pub mode: String,
    /// given: PATH / not enrolled yet / enrolled from N frames
    pub enrollment: String,
    /// verified by the fit / corrected by the fit / jets alone / placed by the fit / …
    pub frame: String,
    /// The confidence, "(unsure)" below 0.5.
    pub confidence: String,
}

/// The last frame shown, and what it took.
#[derive(Default)]
pub struct Shown {
    pub frame: Option<Frame>,
    pub result: Option<FrameResult>,
    /// What the person-independent front end did in this frame.
    pub front: Option<FrontEnd>,
    pub decode_ms: f64,
    pub track_ms: f64,
    pub times: StageTimes,
    pub source_fps: Option<f64>,
}

struct Recorder {
    writer: VideoWriter,
    path: PathBuf,
    side_by_side: bool,
    size: (u32, u32),
}

/// How many frames the latency figures are taken over.
const LATENCY_WINDOW: usize = 300;

/// Everything the viewer needs that does not come from the frames.
pub struct Config {
    pub model: Option<ExpressionModel>,
    pub character: Option<(PathBuf, Character)>,
    pub lines: Vec<Line>,
    pub notices: Vec<String>,
    pub controls: Controls,
    pub record: Option<PathBuf>,
    /// Close after this many frames (`--frames`), printing the frame rate.
    pub quit_after: Option<u64>,
    /// Panel size before the first frame (and in remote mode).
    pub frame_size: (u32, u32),
    /// The enrollment the user gave (`--enrollment`), if any.
    pub enrollment: Option<PathBuf>,
}

impl Default for Config {
    fn default() -> Self {
        Config {
            model: None,
            character: None,
            lines: Vec::new(),
            notices: Vec::new(),
            controls: Controls::default(),
            record: None,
            quit_after: None,
            frame_size: (360, 288),
            enrollment: None,
        }
    }
}

impl Default for Controls {
    fn default() -> Self {
        Controls {
            paused: false,
            looping: false,
            overlays: Overlays::default(),
            follow_pose: true,
            record_path: "imitation.mp4".into(),
            record_side_by_side: false,
            save_path: DEFAULT_SAVE_PATH.into(),
        }
    }
}

pub struct ViewerApp {
    pub mode: Mode,
    pub controls: Controls,
    pub params: TrackerParams,
    pub model: Option<ExpressionModel>,
    pub lines: Vec<Line>,
    pub character: Option<CharacterView>,
    /// The character text field.
    pub character_path: String,
    /// The character files (`mimic.character`) next to the current character.
    pub character_list: Vec<PathBuf>,
    /// The F1 help is open.
    pub help_open: bool,
    pub notices: Vec<Notice>,
    pub shown: Shown,
    /// Frames taken in (local: processed; remote: packets used).
    pub frames: u64,
    /// Tracked frames.
    pub tracked: u64,
    pub banner: Banner,
    /// How often the face was lost, and found again.
    pub losses: u64,
    pub recoveries: u64,
    /// Frames that ran the detector or the fit, and their tracking time (ms).
    pub fit_frames: u64,
    pub fit_ms: f64,
    /// Frames tracked by the jets alone, and their tracking time (ms).
    pub jet_frames: u64,
    pub jet_ms: f64,
    /// The enrollment given on the command line.
    pub enrollment: Option<PathBuf>,
    pub ended: bool,
    /// e/σ per frame, newest last.
    pub history: VecDeque<Vec<f64>>,
    pub render_ms: f64,
    arrivals: VecDeque<Instant>,
    started: Option<Instant>,
    found_at: Option<u64>,
    was_tracking: bool,
    recorder: Option<Recorder>,
    frame_size: (u32, u32),
    frame_tex: Option<TextureHandle>,
    char_tex: Option<TextureHandle>,
    dirty: bool,
    quit_after: Option<u64>,
    quit_sent: bool,
    /// Passes of `ui` (egui frames drawn).
    pub passes: u64,
    pass_times: VecDeque<Instant>,
    /// The last frames' latency, in hand to the window, ms (median and p99 shown).
    latencies_ms: VecDeque<f64>,
}

impl ViewerApp {
    fn with_mode(mode: Mode, config: Config) -> ViewerApp {
        let mut app = ViewerApp {
            mode,
            controls: config.controls,
            params: TrackerParams::default(),
            model: config.model,
            lines: config.lines,
            character: None,
            character_path: String::new(),
            character_list: Vec::new(),
            help_open: false,
            notices: Vec::new(),
            shown: Shown::default(),
            frames: 0,
            tracked: 0,
            banner: Banner::None,
            losses: 0,
            recoveries: 0,
            fit_frames: 0,
            fit_ms: 0.0,
            jet_frames: 0,
            jet_ms: 0.0,
            enrollment: config.enrollment,
            ended: false,
            history: VecDeque::new(),
            render_ms: 0.0,
            arrivals: VecDeque::new(),
            started: None,
            found_at: None,
            was_tracking: false,
            recorder: None,
            frame_size: config.frame_size,
            frame_tex: None,
            char_tex: None,
            dirty: true,
            quit_after: config.quit_after,
            quit_sent: false,
            passes: 0,
            pass_times: VecDeque::new(),
            latencies_ms: VecDeque::new(),
        };
        for n in config.notices {
            app.notify(n, false);
        }
        if let Some((path, c)) = config.character {
            app.character_path = path.display().to_string();
            app.set_character(c, &path);
        }
        app.refresh_character_list();
        if let Some(p) = config.record {
            app.controls.record_path = p.display().to_string();
            app.apply(Action::StartRecording);
        }
        app.update_banner();
        app
    }

    /// Tracking here, frames from `worker`.
    pub fn local(
        worker: Worker,
        input: impl Into<String>,
        can_track: bool,
        config: Config,
    ) -> ViewerApp {
        ViewerApp::with_mode(
            Mode::Local {
                worker,
                input: input.into(),
                can_track,
            },
            config,
        )
    }

    /// Remote mode: packets from `listener`; `raw_size` is the sender's frame size.
    pub fn remote(listener: Listener, address: impl Into<String>, config: Config) -> ViewerApp {
        let raw_size = config.frame_size;
        ViewerApp::with_mode(
            Mode::Remote {
                listener,
                address: address.into(),
                raw_size,
                stats: RemoteStats::default(),
            },
            config,
        )
    }

    pub fn notify(&mut self, text: impl Into<String>, error: bool) {
        let text = text.into();
        eprintln!("viewer: {text}");
        self.notices.push(Notice { text, error });
        if self.notices.len() > 8 {
            self.notices.remove(0);
        }
    }

    fn set_character(&mut self, c: Character, path: &Path) -> bool {
        let Some(model) = &self.model else {
            self.notify(
                format!(
                    "{}: a character needs an expression model (--model) to imitate",
                    path.display()
                ),
                true,
            );
            return false;
        };
        match CharacterView::new(c, path, model) {
            Ok(mut v) => {
                v.set_follow_pose(self.controls.follow_pose);
                // Bring the new character straight into the current expression.
                if let Some(r) = &self.shown.result {
                    v.update(r, &self.params);
                }
                self.character = Some(v);
                self.dirty = true;
                true
            }
            Err(e) => {
                self.notify(e, true);
                false
            }
        }
    }

    /// Loads a character at run time; on failure the current one stays.
    pub fn load_character(&mut self, path: &Path) -> bool {
        match crate::assets::read_character(path, self.model.as_ref()) {
            Ok(c) => {
                let ok = self.set_character(c, path);
                if ok {
                    self.character_path = path.display().to_string();
                    self.refresh_character_list();
                    let name = self
                        .character
                        .as_ref()
                        .map(|c| c.name.clone())
                        .unwrap_or_default();
                    self.notify(
                        format!("character '{name}' loaded from {}", path.display()),
                        false,
                    );
                }
                ok
            }
            Err(e) => {
                self.notify(e, true);
                false
            }
        }
    }

    fn refresh_character_list(&mut self) {
        let dir = self
            .character
            .as_ref()
            .and_then(|c| c.path.parent().map(Path::to_path_buf));
        self.character_list = match dir {
            Some(d) => {
                let d = if d.as_os_str().is_empty() {
                    PathBuf::from(".")
                } else {
                    d
                };
                // Only characters: a folder of them also holds sample sets,
                // points and correspondences, which the viewer cannot load;
                // glTF heads (.glb, .gltf) are characters too.
                let mut v: Vec<PathBuf> = std::fs::read_dir(&d)
                    .map(|rd| {
                        rd.filter_map(|e| e.ok().map(|e| e.path()))
                            .filter(|p| {
                                mimic_formats::gltf::is_gltf(p)
                                    || (p.extension().is_some_and(|x| x == "json")
                                        && matches!(
                                            mimic_formats::Kind::infer(p),
                                            Ok(mimic_formats::Kind::Character)
                                        ))
                            })
                            .collect()
                    })
                    .unwrap_or_default();
                v.sort();
                v.truncate(40);
                v
            }
            None => Vec::new(),
        };
    }

    pub fn is_remote(&self) -> bool {
        matches!(self.mode, Mode::Remote { .. })
    }

    /// Local, with a tracker.
    pub fn can_track(&self) -> bool {
        matches!(
            self.mode,
            Mode::Local {
                can_track: true,
                ..
            }
        )
    }

    /// Stops tracking (writing `--save-enrollment`, saying so) and finishes a
    /// recording: when the window closes or the run ends. Returns what saving
    /// the enrollment did, if it was asked for. Called again, it does nothing.
    pub fn shutdown(&mut self) -> Option<Result<String, String>> {
        self.stop_recording();
        let done = match &mut self.mode {
            Mode::Local { worker, .. } => worker.stop(),
            Mode::Remote { .. } => None,
        };
        match &done {
            Some(Ok(m)) => self.notify(m.clone(), false),
            Some(Err(m)) => self.notify(m.clone(), true),
            None => {}
        }
        done
    }

    /// Applies what a control asked for.
    pub fn apply(&mut self, a: Action) {
        match a {
            Action::SetPaused(p) => {
                self.controls.paused = p;
                if let Mode::Local { worker, .. } = &self.mode {
                    worker.send(Command::SetPaused(p));
                }
                if !p {
                    self.ended = false;
                }
            }
            Action::Step => {
                if !self.controls.paused {
                    self.apply(Action::SetPaused(true));
                }
                if let Mode::Local { worker, .. } = &self.mode {
                    worker.send(Command::Step);
                }
                self.ended = false;
            }
            Action::SetLoop(l) => {
                self.controls.looping = l;
                if let Mode::Local { worker, .. } = &self.mode {
                    worker.send(Command::SetLoop(l));
                }
            }
            Action::Reinit => {
                if let Mode::Local { worker, .. } = &self.mode {
                    worker.send(Command::Reinit);
                }
                if let Some(c) = self.character.as_mut() {
                    c.reset_pose();
                }
                self.was_tracking = false;
                self.found_at = None;
                self.notify(
                    "re-initialised: the face is searched for again (the person's enrollment is kept), and the next tracked pose is the character's rest pose",
                    false,
                );
            }
            Action::FollowPose(on) => {
                self.controls.follow_pose = on;
                if let Some(c) = self.character.as_mut() {
                    c.set_follow_pose(on);
                    c.reset_pose();
                }
            }
            Action::StartRecording => self.start_recording(),
            Action::StopRecording => self.stop_recording(),
            Action::LoadCharacter(p) => {
                self.load_character(&p);
            }
            Action::SaveEnrollment => {
                let given = self.controls.save_path.trim();
                let path = PathBuf::from(if given.is_empty() {
                    DEFAULT_SAVE_PATH
                } else {
                    given
                });
                match &self.mode {
                    Mode::Local {
                        worker,
                        can_track: true,
                        ..
                    } => worker.send(Command::SaveEnrollment(path)),
                    Mode::Local { .. } => self.notify(
                        format!("{}: not written: nothing is tracked", path.display()),
                        true,
                    ),
                    Mode::Remote { .. } => self.notify(
                        "remote mode tracks nothing here, so there is no enrollment to save",
                        true,
                    ),
                }
            }
            Action::Redraw => self.dirty = true,
            Action::ToggleHelp => self.help_open = !self.help_open,
        }
    }

    pub fn recording(&self) -> Option<&Path> {
        self.recorder.as_ref().map(|r| r.path.as_path())
    }

    fn start_recording(&mut self) {
        if self.recorder.is_some() {
            return;
        }
        let path = PathBuf::from(self.controls.record_path.trim());
        let (w, h) = self.panel_size();
        let sbs = self.controls.record_side_by_side;
        let fps = self
            .shown
            .source_fps
            .filter(|f| f.is_finite() && *f > 0.0)
            .unwrap_or(25.0);
        let width = if sbs { 2 * w } else { w };
        match VideoWriter::create(&path, width, h, fps) {
            Ok(writer) => {
                self.notify(
                    format!(
                        "recording {} to {}",
                        if sbs {
                            "the side-by-side view"
                        } else {
                            "the imitation"
                        },
                        path.display()
                    ),
                    false,
                );
                self.recorder = Some(Recorder {
                    writer,
                    path,
                    side_by_side: sbs,
                    size: (w, h),
                });
            }
            Err(e) => self.notify(format!("cannot record: {e}"), true),
        }
    }

    fn stop_recording(&mut self) {
        if let Some(r) = self.recorder.take() {
            let path = r.path.clone();
            match r.writer.finish() {
                Ok(n) => self.notify(format!("recorded {n} frames to {}", path.display()), false),
                Err(e) => self.notify(format!("recording to {} failed: {e}", path.display()), true),
            }
        }
    }

    /// The size both panels are drawn at: the frame's.
    pub fn panel_size(&self) -> (u32, u32) {
        match &self.shown.frame {
            Some(f) => (f.width, f.height),
            None => self.frame_size,
        }
    }

    fn frame_canvas(&self) -> Canvas {
        let rgb = self
            .shown
            .frame
            .as_ref()
            .map(|f| (f.rgb.as_slice(), f.width, f.height));
        frame_canvas(
            rgb,
            self.panel_size(),
            self.shown.result.as_ref(),
            &self.lines,
            self.controls.overlays,
        )
    }

    /// The character panel's picture as the window uploads it, in the current
    /// shape (None: no character).
    pub fn character_image(&self) -> Option<egui::ColorImage> {
        let (w, h) = self.panel_size();
        self.character
            .as_ref()
            .map(|c| color_image(&c.render(w, h)))
    }

    /// One frame's result: imitation, banner, history, recording.
    fn take(&mut self, frame: Option<Frame>, result: Option<FrameResult>) {
        self.frames += 1;
        let now = Instant::now();
        self.started.get_or_insert(now);
        self.arrivals.push_back(now);
        while self.arrivals.len() > 2 && now.duration_since(self.arrivals[0]).as_secs_f64() > 1.0 {
            self.arrivals.pop_front();
        }
        if let Some(r) = &result {
            if let Some(c) = self.character.as_mut() {
                c.update(r, &self.params);
            }
            if r.success {
                self.tracked += 1;
                if !self.was_tracking && self.frames > 1 && self.banner == Banner::Lost {
                    self.recoveries += 1;
                    self.found_at = Some(self.frames);
                }
                self.was_tracking = true;
            } else if self.was_tracking {
                self.losses += 1;
                self.was_tracking = false;
                self.found_at = None;
            }
            if let (true, Some(e)) = (r.success, &r.e) {
                let sig = self.model.as_ref().map(|m| m.sigmas()).unwrap_or_default();
                let norm: Vec<f64> = e
                    .iter()
                    .enumerate()
                    .map(|(i, v)| v / sig.get(i).copied().filter(|s| *s > 0.0).unwrap_or(1.0))
                    .collect();
                self.history.push_back(norm);
                while self.history.len() > HISTORY {
                    self.history.pop_front();
                }
            }
        }
        if frame.is_some() || self.shown.frame.is_none() {
            self.shown.frame = frame;
        }
        self.shown.result = result;
        self.update_banner();
        if self.recorder.is_some() {
            self.record_frame();
        }
        self.dirty = true;
    }

    fn record_frame(&mut self) {
        let Some(r) = &self.recorder else { return };
        let (w, h) = r.size;
        let right = match &self.character {
            Some(c) => c.render(w, h),
            None => {
                let mut c = Canvas::new(w, h);
                c.clear(mimic_tracker::render::Rgba::WHITE);
                c
            }
        };
        let img = if r.side_by_side {
            let left = self.frame_canvas();
            if (left.width(), left.height()) != (w, h) {
                // The frame size changed (another input): keep the recording's size.
                let mut fit = Canvas::new(w, h);
                let t = mimic_tracker::render::Transform2D::fit(
                    [left.width() as f64, left.height() as f64],
                    [0.0, 0.0, w as f64, h as f64],
                    0.0,
                );
                mimic_tracker::render::draw_canvas(&mut fit, &left, &t);
                side_by_side(&fit, &right)
            } else {
                side_by_side(&left, &right)
            }
        } else {
            right
        };
        let res = self
            .recorder
            .as_mut()
            .map(|r| r.writer.write_rgb(&img.to_rgb()));
        if let Some(Err(e)) = res {
            self.notify(format!("recording stopped: {e}"), true);
            self.recorder = None;
        }
    }

    fn update_banner(&mut self) {
        self.banner = match &self.mode {
            Mode::Local {
                can_track: false, ..
            } => Banner::CannotTrack,
            Mode::Remote { .. } if self.frames == 0 => Banner::Waiting,
            _ => match &self.shown.result {
                Some(r) if !r.success => Banner::Lost,
                Some(r) if r.confidence.is_nan() || r.confidence < UNSURE_BELOW => Banner::Unsure,
                Some(_)
                    if self
                        .found_at
                        .is_some_and(|f| self.frames < f + FOUND_BANNER_FRAMES) =>
                {
                    Banner::FoundAgain
                }
                _ => Banner::None,
            },
        };
    }

    /// Takes in everything that has arrived since the last call.
    pub fn poll(&mut self) {
        match &mut self.mode {
            Mode::Local { worker, .. } => {
                let events = worker.drain();
                for e in events {
                    match e {
                        Event::Frame(p) => {
                            let p = *p;
                            if p.restarted {
                                if let Some(c) = self.character.as_mut() {
                                    c.reset_pose();
                                }
                                self.was_tracking = false;
                            }
                            self.shown.decode_ms = p.decode_ms;
                            self.shown.track_ms = p.track_ms;
                            self.latencies_ms
                                .push_back(p.arrived.elapsed().as_secs_f64() * 1e3);
                            if self.latencies_ms.len() > LATENCY_WINDOW {
                                self.latencies_ms.pop_front();
                            }
                            self.shown.source_fps = p.source_fps;
                            self.shown.times =
                                p.result.as_ref().map(|r| r.times).unwrap_or_default();
                            self.shown.front = p.front;
                            if p.result.is_some() {
                                // Frames that ran the detector or the fit are counted apart from the jets'.
                                let t = &self.shown.times;
                                if t.fit_ms > 0.0 || t.detect_ms > 0.0 {
                                    self.fit_frames += 1;
                                    self.fit_ms += p.track_ms;
                                } else {
                                    self.jet_frames += 1;
                                    self.jet_ms += p.track_ms;
                                }
                            }
                            self.take(Some(p.frame), p.result);
                        }
                        Event::Ended => {
                            self.ended = true;
                            self.controls.paused = true;
                            self.dirty = true;
                        }
                        Event::Error(e) => {
                            self.controls.paused = true;
                            self.notify(e, true);
                        }
                        Event::Saved(Ok(m)) => self.notify(m, false),
                        Event::Saved(Err(m)) => self.notify(m, true),
                    }
                }
            }
            Mode::Remote {
                listener, stats, ..
            } => {
                let (packets, now) = listener.drain_with_stats();
                *stats = now;
                let params = self.params.clone();
                for p in packets {
                    if self.controls.paused {
                        continue;
                    }
                    let r = packet_result(&p, &params);
                    self.take(None, Some(r));
                }
            }
        }
    }

    /// Frames per second taken in over the last second.
    pub fn fps(&self) -> f64 {
        if self.arrivals.len() < 2 {
            return 0.0;
        }
        let span = self.arrivals[self.arrivals.len() - 1]
            .duration_since(self.arrivals[0])
            .as_secs_f64();
        if span > 0.0 {
            (self.arrivals.len() - 1) as f64 / span
        } else {
            0.0
        }
    }

    /// Frames per second since the first frame.
    pub fn mean_fps(&self) -> f64 {
        match (self.started, self.arrivals.back()) {
            (Some(s), Some(l)) if self.frames > 1 => {
                (self.frames - 1) as f64 / l.duration_since(s).as_secs_f64().max(1e-9)
            }
            _ => 0.0,
        }
    }

    fn upload(&mut self, ctx: &egui::Context) {
        if !self.dirty {
            return;
        }
        self.dirty = false;
        let t = Instant::now();
        let put = |slot: &mut Option<TextureHandle>, name: &str, img: egui::ColorImage| match slot {
            Some(tex) => tex.set(img, TextureOptions::LINEAR),
            None => *slot = Some(ctx.load_texture(name, img, TextureOptions::LINEAR)),
        };
        let left = color_image(&self.frame_canvas());
        put(&mut self.frame_tex, "frame", left);
        match self.character_image() {
            Some(img) => put(&mut self.char_tex, "character", img),
            None => self.char_tex = None,
        }
        self.render_ms = t.elapsed().as_secs_f64() * 1e3;
    }

    /// The whole window.
    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.passes += 1;
        let now = Instant::now();
        self.pass_times.push_back(now);
        while self.pass_times.len() > 2
            && now.duration_since(self.pass_times[0]).as_secs_f64() > 1.0
        {
            self.pass_times.pop_front();
        }
        self.poll();
        self.upload(ui.ctx());
        self.shortcuts(ui);
        egui::Panel::top("controls").show(ui, |ui| {
            let (remote, recording) = (self.is_remote(), self.recorder.is_some());
            let actions = controls_ui(ui, &mut self.controls, remote, recording);
            for a in actions {
                self.apply(a);
            }
        });
        egui::Panel::right("side")
            .default_size(300.0)
            .show(ui, |ui| {
                egui::ScrollArea::vertical().show(ui, |ui| {
                    if let Some(a) = self.character_ui(ui) {
                        self.apply(a);
                    }
                    ui.separator();
                    if let Some(a) = self.front_end_ui(ui) {
                        self.apply(a);
                    }
                    ui.separator();
                    self.stats_ui(ui);
                    ui.separator();
                    self.notices_ui(ui);
                });
            });
        egui::Panel::bottom("expression")
            .exact_size(190.0)
            .show(ui, |ui| self.expression_ui(ui));
        egui::CentralPanel::default().show(ui, |ui| {
            self.banner_ui(ui);
            self.views_ui(ui);
        });
        help_window(ui.ctx(), &mut self.help_open);
        if let Some(n) = self.quit_after {
            if self.frames >= n && !self.quit_sent {
                self.quit_sent = true;
                println!(
                    "viewer: {} frames shown, {:.1} frames per second (window, since the first frame), {} egui passes",
                    self.frames,
                    self.mean_fps(),
                    self.passes
                );
                ui.ctx().send_viewport_cmd(egui::ViewportCommand::Close);
            }
        }
    }

    fn shortcuts(&mut self, ui: &mut egui::Ui) {
        // F1 works even while a text field has the keyboard.
        if ui.input_mut(|i| i.consume_key(egui::Modifiers::NONE, egui::Key::F1)) {
            self.apply(Action::ToggleHelp);
        }
        if ui.ctx().egui_wants_keyboard_input() {
            return;
        }
        let (space, right) = ui.input(|i| {
            (
                i.key_pressed(egui::Key::Space),
                i.key_pressed(egui::Key::ArrowRight),
            )
        });
        if space {
            self.apply(Action::SetPaused(!self.controls.paused));
        }
        if right {
            self.apply(Action::Step);
        }
    }

    fn banner_ui(&self, ui: &mut egui::Ui) {
        let (text, colour) = match self.banner {
            Banner::None => return,
            Banner::Lost => (
                if self.is_remote() {
                    "FACE LOST — the sender has no face"
                } else if self.tracked == 0 {
                    "NO FACE — searching for one"
                } else {
                    "FACE LOST — searching for it"
                }
                .to_string(),
                Color32::from_rgb(200, 40, 40),
            ),
            Banner::Unsure => (
                format!(
                    "Unsure of the face (confidence {:.2}){}",
                    self.shown.result.as_ref().map_or(0.0, |r| r.confidence),
                    if self.is_remote() { " — as the sender says" } else { "" }
                ),
                Color32::from_rgb(200, 140, 20),
            ),
            Banner::FoundAgain => ("Face found again".to_string(), Color32::from_rgb(30, 150, 60)),
            Banner::CannotTrack => (
                "Cannot track: frames are shown, but nothing is tracked or imitated (see the messages on the right).".to_string(),
                Color32::from_rgb(190, 110, 0),
            ),
            Banner::Waiting => match &self.mode {
                Mode::Remote { address, .. } => (format!("Waiting for packets on udp://{address} …"), Color32::from_rgb(60, 90, 160)),
                _ => return,
            },
        };
        egui::Frame::new()
            .fill(colour)
            .inner_margin(6.0)
            .corner_radius(4.0)
            .show(ui, |ui| {
                ui.set_width(ui.available_width());
                ui.label(
                    RichText::new(text)
                        .color(Color32::WHITE)
                        .strong()
                        .size(18.0),
                );
            });
    }

    fn views_ui(&mut self, ui: &mut egui::Ui) {
        let (w, h) = self.panel_size();
        let avail = ui.available_size();
        let gap = 8.0;
        let scale = ((avail.x - gap) / (2.0 * w as f32))
            .min((avail.y - 24.0) / h as f32)
            .max(0.05);
        let size = egui::vec2(w as f32 * scale, h as f32 * scale);
        ui.horizontal_top(|ui| {
            ui.spacing_mut().item_spacing.x = gap;
            ui.vertical(|ui| {
                ui.label(if self.is_remote() {
                    "received points (no video is sent)"
                } else {
                    "frame and tracked points"
                });
                if let Some(t) = &self.frame_tex {
                    ui.add(egui::Image::from_texture((t.id(), size)));
                }
            });
            ui.vertical(|ui| {
                let name = self.character.as_ref().map(|c| {
                    format!(
                        "{} (imitation{})",
                        c.name,
                        if c.dims == 3 { ", 3D mesh" } else { "" }
                    )
                });
                ui.label(name.unwrap_or_else(|| "no character".into()));
                match &self.char_tex {
                    Some(t) => {
                        ui.add(egui::Image::from_texture((t.id(), size)));
                    }
                    None => {
                        let (rect, _) = ui.allocate_exact_size(size, egui::Sense::hover());
                        ui.painter().rect_filled(rect, 0.0, Color32::from_gray(40));
                        ui.painter().text(
                            rect.center(),
                            egui::Align2::CENTER_CENTER,
                            "no character: load one on the right",
                            egui::FontId::proportional(14.0),
                            Color32::LIGHT_GRAY,
                        );
                    }
                }
            });
        });
    }

    fn character_ui(&mut self, ui: &mut egui::Ui) -> Option<Action> {
        let mut action = None;
        ui.heading("Character");
        match &self.character {
            Some(c) => ui.label(format!("{} — {}D, {}", c.name, c.dims, c.path.display())),
            None => ui.label("none loaded"),
        };
        ui.horizontal(|ui| {
            let label = ui.label("file");
            ui.add(
                egui::TextEdit::singleline(&mut self.character_path)
                    .hint_text("path/to/character.json")
                    .desired_width(190.0),
            )
            .labelled_by(label.id);
            if ui.button("Load").clicked() {
                action = Some(Action::LoadCharacter(PathBuf::from(
                    self.character_path.trim(),
                )));
            }
        });
        if !self.character_list.is_empty() {
            ui.label("in the same folder:");
            let current = self.character.as_ref().map(|c| c.path.clone());
            for p in &self.character_list {
                let name = p
                    .file_name()
                    .map(|n| n.to_string_lossy().into_owned())
                    .unwrap_or_default();
                let selected = current.as_deref() == Some(p.as_path());
                if ui.selectable_label(selected, name).clicked() && !selected {
                    action = Some(Action::LoadCharacter(p.clone()));
                }
            }
        }
        action
    }

    /// Frames per second of the frames the jets tracked alone (tracking time only).
    /// Median and 99th percentile of the last frames' latency (from the frame in
    /// hand, decoded, to the window taking its result), ms.
    pub fn latency_ms(&self) -> Option<(f64, f64)> {
        if self.latencies_ms.is_empty() {
            return None;
        }
        let mut v: Vec<f64> = self.latencies_ms.iter().copied().collect();
        v.sort_by(f64::total_cmp);
        let at = |q: f64| v[((q * v.len() as f64).ceil() as usize).clamp(1, v.len()) - 1];
        Some((at(0.5), at(0.99)))
    }

    pub fn jet_fps(&self) -> Option<f64> {
        (self.jet_frames > 0).then(|| self.jet_frames as f64 / (self.jet_ms / 1e3).max(1e-9))
    }

    /// What the tracker is doing, in words (the "Face" panel).
    pub fn front_end_status(&self) -> FrontStatus {
        let r = self.shown.result.as_ref();
        let confidence = match r {
            Some(r) if r.success => format!(
                "{:.2}{}",
                r.confidence,
                if r.confidence >= UNSURE_BELOW {
                    ""
                } else {
                    " (unsure)"
                }
            ),
            Some(_) => "no face".into(),
            None => "—".into(),
        };
        if self.is_remote() {
            let mode = match r {
                None => "waiting for packets",
                Some(r) if r.success => "the sender tracks a face",
                Some(_) => "the sender has no face",
            };
            return FrontStatus {
                mode: mode.into(),
                enrollment: "the sender's".into(),
                frame: "—".into(),
                confidence,
            };
        }
        if !self.can_track() {
            return FrontStatus {
                mode: "not tracking (see the messages)".into(),
                enrollment: "—".into(),
                frame: "—".into(),
                confidence,
            };
        }
        let enrolled = |views: usize| match (&self.enrollment, views) {
            (Some(p), _) => format!("given: {}", p.display()),
            (None, 0) => "not enrolled yet".to_string(),
            (None, 1) => "enrolled from 1 frame".to_string(),
            (None, n) => format!("enrolled from {n} frames"),
        };
        let own = if self.enrollment.is_some() {
            "tracking with the enrolled jets"
        } else {
            "tracking with your jets"
        };
        match (self.shown.front, r) {
            (_, None) => FrontStatus {
                mode: "starting".into(),
                enrollment: enrolled(0),
                frame: "—".into(),
                confidence,
            },
            (Some(f), Some(_)) => {
                let mode = match f.mode {
                    FrontMode::Lost => "searching for a face".to_string(),
                    FrontMode::Fitted if f.views == 0 && self.enrollment.is_none() => {
                        "fitting (not enrolled yet)".to_string()
                    }
                    FrontMode::Fitted if f.corrected => {
                        "fitted (the jets were re-placed on the fit)".to_string()
                    }
                    FrontMode::Fitted => "fitting (the jets take over next frame)".to_string(),
                    FrontMode::Tracked => own.to_string(),
                };
                let d = f
                    .disagreement
                    .map(|d| format!(", off by {:.1}% of the eye distance", 100.0 * d))
                    .unwrap_or_default();
                let frame = match (f.mode, f.verified, f.corrected) {
                    (FrontMode::Lost, true, _) => {
                        "verified: the fit found no face where the jets were".to_string()
                    }
                    (FrontMode::Lost, false, _) => "no face found".to_string(),
                    (_, _, true) => format!("corrected by the fit{d}"),
                    (_, true, false) => format!("verified by the fit{d}"),
                    (FrontMode::Fitted, false, false) => "placed by the fit".to_string(),
                    (FrontMode::Tracked, false, false) => {
                        "jets alone (not checked this frame)".to_string()
                    }
                };
                FrontStatus {
                    mode,
                    enrollment: enrolled(f.views),
                    frame,
                    confidence,
                }
            }
            (None, Some(r)) => FrontStatus {
                mode: if r.success {
                    format!("{own} (no fit)")
                } else {
                    "searching with the enrolled jets (no fit)".into()
                },
                enrollment: enrolled(0),
                frame: if r.detected {
                    "found by the jets' detector".into()
                } else {
                    "jets alone (nothing checks them)".into()
                },
                confidence,
            },
        }
    }

    /// A line for `--bench`: the front end's mode and what it learnt.
    pub fn front_end_summary(&self) -> String {
        let s = self.front_end_status();
        format!(
            "{}; {}; {} frames ran the detector or the fit, {} the jets alone{}",
            s.mode,
            s.enrollment,
            self.fit_frames,
            self.jet_frames,
            self.jet_fps()
                .map(|f| format!(" ({f:.0} fps)"))
                .unwrap_or_default()
        )
    }

    fn front_end_ui(&mut self, ui: &mut egui::Ui) -> Option<Action> {
        ui.heading("Face");
        let s = self.front_end_status();
        egui::Grid::new("front_end").num_columns(2).show(ui, |ui| {
            for (k, v) in [
                ("mode", &s.mode),
                ("enrollment", &s.enrollment),
                ("this frame", &s.frame),
                ("confidence", &s.confidence),
            ] {
                ui.label(k);
                ui.label(v.as_str());
                ui.end_row();
            }
        });
        if !matches!(self.mode, Mode::Local { .. }) {
            return None;
        }
        let mut action = None;
        ui.horizontal(|ui| {
            let b = ui.button("Save enrollment…").on_hover_text(format!(
                "write the enrollment learnt from the video (the person's own jets) to this file; empty: {DEFAULT_SAVE_PATH} in the current folder"
            ));
            if b.clicked() {
                action = Some(Action::SaveEnrollment);
            }
            let to = ui.label("path");
            ui.add(egui::TextEdit::singleline(&mut self.controls.save_path).hint_text(DEFAULT_SAVE_PATH).desired_width(150.0)).labelled_by(to.id);
        });
        action
    }

    fn stats_ui(&self, ui: &mut egui::Ui) {
        ui.heading("Timing");
        egui::Grid::new("timing").num_columns(2).show(ui, |ui| {
            row(ui, "frames per second", format!("{:.1}", self.fps()));
            let redraws = match (self.pass_times.front(), self.pass_times.back()) {
                (Some(a), Some(b)) if self.pass_times.len() > 1 => {
                    (self.pass_times.len() - 1) as f64
                        / b.duration_since(*a).as_secs_f64().max(1e-9)
                }
                _ => 0.0,
            };
            row(ui, "window redraws per second", format!("{redraws:.1}"));
            if let Some(f) = self.shown.source_fps {
                row(ui, "video frame rate", format!("{f:.1}"));
            }
            row(
                ui,
                "frames",
                format!("{} ({} tracked)", self.frames, self.tracked),
            );
            if let Mode::Local { .. } = self.mode {
                row(
                    ui,
                    "jets alone",
                    match self.jet_fps() {
                        Some(f) => format!("{f:.0} fps ({} frames)", self.jet_frames),
                        None => "no frame yet".into(),
                    },
                );
                row(
                    ui,
                    "fit or detection",
                    match self.fit_frames {
                        0 => "no frame yet".into(),
                        1 => format!("1 frame, {:.1} ms", self.fit_ms),
                        n => format!("{n} frames, {:.1} ms each", self.fit_ms / n as f64),
                    },
                );
                // Two short rows: a long, changing value would widen the panel
                // and move what is beside it under the pointer.
                let (median, p99) = match self.latency_ms() {
                    Some((m, p)) => (format!("{m:.1} ms"), format!("{p:.1} ms")),
                    None => ("–".into(), "–".into()),
                };
                row(ui, "latency, median", median);
                row(ui, "latency, p99", p99);
                row(ui, "decode", format!("{:.1} ms", self.shown.decode_ms));
                row(ui, "tracking", format!("{:.1} ms", self.shown.track_ms));
                for (stage, ms) in self.shown.times.named() {
                    row(ui, &format!("  {stage}"), format!("{ms:.1} ms"));
                }
            }
            row(ui, "imitate + draw", format!("{:.1} ms", self.render_ms));
            row(
                ui,
                "losses / recoveries",
                format!("{} / {}", self.losses, self.recoveries),
            );
        });
        if let Mode::Remote {
            stats,
            raw_size,
            address,
            ..
        } = &self.mode
        {
            ui.separator();
            ui.heading("Stream");
            ui.label(format!("listening on udp://{address}"));
            let raw = raw_size.0 as u64 * raw_size.1 as u64 * 3;
            if stats.last_bytes > 0 {
                ui.label(format!(
                    "{} bytes per frame, against {} bytes of a raw {}×{} RGB frame ({:.2}%, {:.0}× less)",
                    stats.last_bytes,
                    raw,
                    raw_size.0,
                    raw_size.1,
                    100.0 * stats.last_bytes as f64 / raw as f64,
                    raw as f64 / stats.last_bytes as f64
                ));
            }
            egui::Grid::new("stream").num_columns(2).show(ui, |ui| {
                rows(
                    ui,
                    [
                        ("received", stats.received),
                        ("used", stats.accepted),
                        ("malformed (dropped)", stats.malformed),
                        ("out of order / repeated (dropped)", stats.stale),
                        ("lost (gaps)", stats.lost),
                        ("sender restarts", stats.restarts),
                    ]
                    .map(|(k, v)| (k, v.to_string())),
                );
            });
            if let Some(e) = &stats.last_error {
                ui.label(
                    RichText::new(format!("last bad packet: {e}"))
                        .color(Color32::from_rgb(200, 120, 40)),
                );
            }
        }
    }

    fn notices_ui(&self, ui: &mut egui::Ui) {
        if let Some(r) = self.recording() {
            ui.label(
                RichText::new(format!("REC: recording to {}", r.display()))
                    .color(Color32::from_rgb(220, 40, 40)),
            );
        }
        if self.ended {
            ui.label("end of the input: Play or Step starts it again");
        }
        for n in self.notices.iter().rev() {
            let colour = if n.error {
                Color32::from_rgb(230, 90, 70)
            } else {
                ui.visuals().text_color()
            };
            ui.label(RichText::new(&n.text).color(colour));
        }
    }

    fn expression_ui(&self, ui: &mut egui::Ui) {
        use egui_plot::{Bar, BarChart, Legend, Line, PlotPoints};
        let m = self.history.back().map_or(0, |e| e.len());
        if m == 0 {
            ui.label(
                "expression vector: none yet (it needs an expression model and a tracked face)",
            );
            return;
        }
        let height = ui.available_height().max(80.0);
        ui.columns(2, |cols| {
            cols[0].label("expression e / σ, last frames");
            e_plot("e_history", height - 20.0)
                .legend(Legend::default())
                .show(&mut cols[0], |plot| {
                    let n = self.history.len();
                    for i in 0..m.min(6) {
                        let pts: PlotPoints = self
                            .history
                            .iter()
                            .enumerate()
                            .map(|(k, e)| [k as f64 - n as f64, e.get(i).copied().unwrap_or(0.0)])
                            .collect();
                        plot.line(Line::new(format!("e{}", i + 1), pts));
                    }
                });
            cols[1].label("expression now (e_i / σ_i, clamped to ±3)");
            let now = self.history.back().cloned().unwrap_or_default();
            let bars: Vec<Bar> = now
                .iter()
                .enumerate()
                .map(|(i, v)| Bar::new((i + 1) as f64, *v).width(0.7))
                .collect();
            e_plot("e_now", height - 20.0).show(&mut cols[1], |plot| {
                plot.bar_chart(BarChart::new("e", bars).color(Color32::from_rgb(80, 140, 220)))
            });
        });
    }
}

impl Drop for ViewerApp {
    fn drop(&mut self) {
        let _ = self.shutdown();
    }
}

/// The top bar. Edits of plain settings (overlays, recording path) go straight
/// into `c`; what the worker or the character must hear about is returned.
/// The shortcuts, in a window like the annotator's F1 help.
fn help_window(ctx: &egui::Context, open: &mut bool) {
    egui::Window::new("Help: viewer")
        .open(open)
        .resizable(false)
        .show(ctx, |ui| {
            egui::Grid::new("viewer_shortcuts")
                .striped(true)
                .show(ui, |ui| {
                    for (k, what) in SHORTCUTS {
                        ui.monospace(*k);
                        ui.label(*what);
                        ui.end_row();
                    }
                });
        });
}

pub fn controls_ui(
    ui: &mut egui::Ui,
    c: &mut Controls,
    remote: bool,
    recording: bool,
) -> Vec<Action> {
    let mut out = Vec::new();
    ui.horizontal_wrapped(|ui| {
        if ui.button(if c.paused { "Play" } else { "Pause" }).clicked() {
            out.push(Action::SetPaused(!c.paused));
        }
        if !remote {
            if ui.button("Step").clicked() {
                out.push(Action::Step);
            }
            let mut l = c.looping;
            if ui.checkbox(&mut l, "Loop").changed() {
                out.push(Action::SetLoop(l));
            }
        }
        if ui.button("Re-initialise").clicked() {
            out.push(Action::Reinit);
        }
        ui.separator();
        let a = ui.checkbox(&mut c.overlays.points, "Points").changed();
        let b = ui.checkbox(&mut c.overlays.lines, "Lines").changed();
        if a || b {
            out.push(Action::Redraw);
        }
        let mut f = c.follow_pose;
        if ui
            .checkbox(&mut f, "Head pose")
            .on_hover_text("carry the head's position, scale and roll into the character")
            .changed()
        {
            out.push(Action::FollowPose(f));
        }
        ui.separator();
        if recording {
            if ui.button("Stop recording").clicked() {
                out.push(Action::StopRecording);
            }
        } else if ui.button("Record").clicked() {
            out.push(Action::StartRecording);
        }
        let to = ui.label("to");
        ui.add_enabled(
            !recording,
            egui::TextEdit::singleline(&mut c.record_path).desired_width(160.0),
        )
        .labelled_by(to.id);
        ui.add_enabled(
            !recording,
            egui::Checkbox::new(&mut c.record_side_by_side, "side by side"),
        );
        ui.separator();
        if ui.button("Help").on_hover_text("F1").clicked() {
            out.push(Action::ToggleHelp);
        }
    });
    out
}

/// A fixed plot of expression coefficients in units of σ (the clamp is ±3).
fn e_plot(id: &str, height: f32) -> egui_plot::Plot<'_> {
    egui_plot::Plot::new(id)
        .height(height)
        .include_y(-3.0)
        .include_y(3.0)
        .allow_drag(false)
        .allow_zoom(false)
        .allow_scroll(false)
}

/// One row of a two-column grid: a name and its value.
fn row(ui: &mut egui::Ui, name: &str, value: String) {
    ui.label(name);
    ui.label(value);
    ui.end_row();
}

fn rows<'a>(ui: &mut egui::Ui, rows: impl IntoIterator<Item = (&'a str, String)>) {
    for (name, value) in rows {
        row(ui, name, value);
    }
}
