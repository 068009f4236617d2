//! The tracking thread: frames in from a source, results out over a channel, so
//! that the window stays responsive. The UI sends commands (pause, step, loop,
//! re-initialise, save the enrollment) and reads whatever results have arrived
//! each time it draws.

use std::path::PathBuf;
use std::sync::mpsc::{self, Receiver, RecvTimeoutError, Sender, SyncSender, TryRecvError};
use std::sync::Arc;
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use mimic_formats::Scheme;
use mimic_tracker::auto::{AutoResult, FaceTracker, Mode};
use mimic_tracker::pipeline::{FrameResult, FrameView};
use mimic_tracker::sink::OscSender;
use mimic_tracker::source::{Frame, FrameSource};

/// Opens (and, for looping, re-opens) the input.
pub type SourceFactory = Box<dyn FnMut() -> Result<Box<dyn FrameSource>, String> + Send>;
/// Called after every event so that the window wakes up (egui's `request_repaint`).
pub type Waker = Arc<dyn Fn() + Send + Sync>;

#[derive(Clone, Debug, PartialEq)]
pub enum Command {
    SetPaused(bool),
    /// One frame while paused.
    Step,
    SetLoop(bool),
    /// Forget the face (not the person): it is found again from scratch.
    Reinit,
    /// Write the enrollment learnt so far to this file (answered by [`Event::Saved`]).
    SaveEnrollment(PathBuf),
    Stop,
}

/// The tracker the worker runs, and what saving what it learnt needs.
pub struct Tracking {
    pub tracker: FaceTracker,
    /// The scheme its points are in.
    pub scheme: Scheme,
    /// The input, written into a learnt enrollment as its source.
    pub source: String,
    /// The enrollment the user gave, if any (then nothing is learnt).
    pub enrollment: Option<PathBuf>,
    /// `--osc`: every tracked frame as an OSC bundle, sent from this thread so that
    /// a slow window drops none.
    pub osc: Option<OscSender>,
}

impl Tracking {
    /// Writes the views learnt from the video (atomically, through
    /// `mimic_tracker::load::save_views`); the message says what happened.
    pub fn save(&self, path: &std::path::Path) -> Result<String, String> {
        let learns = self.tracker.auto().is_some_and(|a| a.auto.learn);
        if !learns {
            return Err(match &self.enrollment {
                Some(e) => format!("{}: not written: tracking with the given enrollment {}, so nothing is learnt from the video", path.display(), e.display()),
                None => format!("{}: not written: the paper's tracker alone (--no-fit) learns nothing from the video", path.display()),
            });
        }
        let n = mimic_tracker::load::save_views(&self.tracker, &self.scheme, &self.source, path)?;
        Ok(format!(
            "enrollment learnt from the video: {n} view(s) written to {}",
            path.display()
        ))
    }
}

/// What the person-independent front end did in a frame (see `mimic_tracker::auto`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FrontEnd {
    pub mode: Mode,
    /// The fit checked the jets in this frame.
    pub verified: bool,
    /// The jets disagreed with the fit and were re-placed.
    pub corrected: bool,
    /// Views (frames) the person is enrolled from so far.
    pub views: usize,
    /// Where verified: jets against fit, mean point distance over the eye-corner distance.
    pub disagreement: Option<f64>,
}

impl From<&AutoResult> for FrontEnd {
    fn from(a: &AutoResult) -> FrontEnd {
        FrontEnd {
            mode: a.mode,
            verified: a.verified,
            corrected: a.corrected,
            views: a.views,
            disagreement: a.disagreement,
        }
    }
}

/// One processed frame.
pub struct Processed {
    pub frame: Frame,
    /// None without a tracker (it could not be made; see the notices).
    pub result: Option<FrameResult>,
    /// What the automatic front end did; None for the paper's tracker alone.
    pub front: Option<FrontEnd>,
    pub decode_ms: f64,
    pub track_ms: f64,
    /// When the frame was in hand (decoded): the start of its latency.
    pub arrived: Instant,
    /// The source's frame rate, when it says.
    pub source_fps: Option<f64>,
    /// The input was started again (loop, or play after the end): the UI resets the pose.
    pub restarted: bool,
}

pub enum Event {
    Frame(Box<Processed>),
    /// The end of a file (not looping): the worker pauses.
    Ended,
    Error(String),
    /// The answer to [`Command::SaveEnrollment`]: what was written, or why not.
    Saved(Result<String, String>),
}

#[derive(Clone, Debug)]
pub struct WorkerConfig {
    pub paused: bool,
    pub looping: bool,
    /// Pace a file to its frame rate (a camera paces itself).
    pub realtime: bool,
    /// Stop after this many frames (benchmarks); None: never.
    pub max_frames: Option<u64>,
    /// Write the enrollment learnt from the video here when the worker stops
    /// (`--save-enrollment`: the window closed, or the run ended).
    pub save_on_exit: Option<PathBuf>,
}

impl Default for WorkerConfig {
    fn default() -> Self {
        WorkerConfig {
            paused: false,
            looping: false,
            realtime: true,
            max_frames: None,
            save_on_exit: None,
        }
    }
}

/// What the worker thread says when it ends: the result of `save_on_exit`.
type Exit = Option<Result<String, String>>;

pub struct Worker {
    commands: Sender<Command>,
    events: Option<Receiver<Event>>,
    handle: Option<JoinHandle<Exit>>,
}

impl Worker {
    pub fn spawn(
        mut open: SourceFactory,
        tracking: Option<Tracking>,
        config: WorkerConfig,
        waker: Option<Waker>,
    ) -> Worker {
        let (ctx, crx) = mpsc::channel();
        // A short queue: the tracker does not run far ahead of what is shown, yet
        // a window that redraws slower than the video (a software renderer)
        // does not hold the tracking back: every pass takes all that is queued.
        let (etx, erx) = mpsc::sync_channel(8);
        let handle = std::thread::Builder::new()
            .name("mimic-tracking".into())
            .spawn(move || {
                let save_on_exit = config.save_on_exit.clone();
                let save = |t: &Option<Tracking>| -> Exit {
                    let path = save_on_exit.as_ref()?;
                    Some(match t {
                        Some(t) => t.save(path),
                        None => Err(format!(
                            "{}: not written: nothing was tracked",
                            path.display()
                        )),
                    })
                };
                let source = match open() {
                    Ok(s) => s,
                    Err(e) => {
                        let _ = etx.send(Event::Error(e));
                        if let Some(w) = &waker {
                            w();
                        }
                        return save(&tracking);
                    }
                };
                let mut run = Run {
                    open,
                    source,
                    tracking,
                    config,
                    commands: crx,
                    events: etx,
                    waker,
                    frames: 0,
                    restarted: false,
                    ended: false,
                };
                run.main();
                save(&run.tracking)
            })
            .expect("spawning the tracking thread");
        Worker {
            commands: ctx,
            events: Some(erx),
            handle: Some(handle),
        }
    }

    pub fn send(&self, c: Command) {
        let _ = self.commands.send(c);
    }

    /// Every event that has arrived, oldest first.
    pub fn drain(&self) -> Vec<Event> {
        let mut out = Vec::new();
        if let Some(rx) = &self.events {
            while let Ok(e) = rx.try_recv() {
                out.push(e);
            }
        }
        out
    }

    /// Waits up to `timeout` for the next event (benchmarks, tests).
    pub fn recv_timeout(&self, timeout: Duration) -> Option<Event> {
        self.events.as_ref()?.recv_timeout(timeout).ok()
    }

    /// Stops the thread and waits for it; what its `save_on_exit` did, if it
    /// had one (None as well when it was stopped before).
    pub fn stop(&mut self) -> Option<Result<String, String>> {
        let _ = self.commands.send(Command::Stop);
        // Dropping the receiver unblocks a worker waiting to send.
        self.events.take();
        let h = self.handle.take()?;
        h.join()
            .unwrap_or_else(|_| Some(Err("the tracking thread panicked".into())))
    }
}

impl Drop for Worker {
    fn drop(&mut self) {
        if let Some(Err(e) | Ok(e)) = self.stop() {
            eprintln!("viewer: {e}");
        }
    }
}

struct Run {
    open: SourceFactory,
    source: Box<dyn FrameSource>,
    tracking: Option<Tracking>,
    config: WorkerConfig,
    commands: Receiver<Command>,
    events: SyncSender<Event>,
    waker: Option<Waker>,
    frames: u64,
    restarted: bool,
    ended: bool,
}

enum Flow {
    Continue,
    Stop,
}

impl Run {
    fn emit(&self, e: Event) -> Flow {
        let r = self.events.send(e);
        if let Some(w) = &self.waker {
            w();
        }
        if r.is_err() {
            Flow::Stop
        } else {
            Flow::Continue
        }
    }

    fn apply(&mut self, c: Command, step: &mut bool) -> Flow {
        match c {
            Command::SetPaused(p) => self.config.paused = p,
            Command::Step => *step = true,
            Command::SetLoop(l) => self.config.looping = l,
            Command::Reinit => {
                if let Some(t) = self.tracking.as_mut() {
                    t.tracker.reset();
                }
            }
            Command::SaveEnrollment(path) => {
                let r = match &self.tracking {
                    Some(t) => t.save(&path),
                    None => Err(format!(
                        "{}: not written: nothing is tracked",
                        path.display()
                    )),
                };
                return self.emit(Event::Saved(r));
            }
            Command::Stop => return Flow::Stop,
        }
        Flow::Continue
    }

    fn restart(&mut self) -> Result<(), String> {
        self.source = (self.open)()?;
        if let Some(t) = self.tracking.as_mut() {
            // The face is found again; the person learnt so far is kept.
            t.tracker.reset();
        }
        self.restarted = true;
        self.ended = false;
        Ok(())
    }

    fn main(&mut self) {
        let mut next_due = Instant::now();
        loop {
            if let Flow::Stop = self.take_commands() {
                return;
            }
            if self.ended {
                // Play or step after the end starts the input again.
                if let Err(e) = self.restart() {
                    let _ = self.emit(Event::Error(e));
                    return;
                }
            }
            let t0 = Instant::now();
            let frame = match self.source.next_frame() {
                Ok(Some(f)) => f,
                Ok(None) => {
                    if self.config.looping && self.frames > 0 {
                        if let Err(e) = self.restart() {
                            let _ = self.emit(Event::Error(e));
                            return;
                        }
                        continue;
                    }
                    self.ended = true;
                    self.config.paused = true;
                    if let Flow::Stop = self.emit(Event::Ended) {
                        return;
                    }
                    continue;
                }
                Err(e) => {
                    let _ = self.emit(Event::Error(e.to_string()));
                    self.config.paused = true;
                    self.ended = true;
                    continue;
                }
            };
            let decode_ms = t0.elapsed().as_secs_f64() * 1e3;
            let p = self.track(frame, decode_ms);
            let source_fps = p.source_fps;
            if let Flow::Stop = self.emit(Event::Frame(Box::new(p))) {
                return;
            }
            if self.config.max_frames.is_some_and(|m| self.frames >= m) {
                self.config.paused = true;
                continue;
            }
            if let Flow::Stop = self.pace(&mut next_due, source_fps) {
                return;
            }
        }
    }

    /// Applies the waiting commands: blocks while paused (until a step or play),
    /// else just looks.
    fn take_commands(&mut self) -> Flow {
        let mut step = false;
        loop {
            let c = if self.config.paused && !step {
                match self.commands.recv() {
                    Ok(c) => c,
                    Err(_) => return Flow::Stop,
                }
            } else {
                match self.commands.try_recv() {
                    Ok(c) => c,
                    Err(TryRecvError::Empty) => return Flow::Continue,
                    Err(TryRecvError::Disconnected) => return Flow::Stop,
                }
            };
            if let Flow::Stop = self.apply(c, &mut step) {
                return Flow::Stop;
            }
        }
    }

    /// Tracks a decoded frame (when tracking) and sends the result to OSC.
    fn track(&mut self, frame: Frame, decode_ms: f64) -> Processed {
        let arrived = Instant::now();
        let view = FrameView::Rgb {
            width: frame.width as usize,
            height: frame.height as usize,
            data: &frame.rgb,
        };
        let (result, front) = match self.tracking.as_mut() {
            Some(t) => {
                let (r, a) = t.tracker.track_view(view);
                if let Some(o) = t.osc.as_mut() {
                    // The character is imitated on the window's thread: no
                    // /mimic/character from here.
                    o.send(&r, None);
                }
                (Some(r), a.as_ref().map(FrontEnd::from))
            }
            None => (None, None),
        };
        let track_ms = arrived.elapsed().as_secs_f64() * 1e3;
        self.frames += 1;
        Processed {
            frame,
            result,
            front,
            decode_ms,
            track_ms,
            arrived,
            source_fps: self.source.fps(),
            restarted: std::mem::take(&mut self.restarted),
        }
    }

    /// Paces a file to its frame rate, waking for commands while it waits.
    fn pace(&mut self, next_due: &mut Instant, source_fps: Option<f64>) -> Flow {
        let fps = source_fps.filter(|f| f.is_finite() && *f > 0.0);
        let Some(fps) = fps.filter(|_| self.config.realtime && !self.config.paused) else {
            *next_due = Instant::now();
            return Flow::Continue;
        };
        *next_due += Duration::from_secs_f64(1.0 / fps);
        let now = Instant::now();
        if *next_due < now {
            // Behind (slow frame): do not try to catch up in a burst.
            if now - *next_due > Duration::from_millis(100) {
                *next_due = now;
            }
            return Flow::Continue;
        }
        // A step while playing: nothing more to do than play on.
        let mut step = false;
        while let Some(left) = next_due.checked_duration_since(Instant::now()) {
            match self.commands.recv_timeout(left) {
                Ok(c) => {
                    if let Flow::Stop = self.apply(c, &mut step) {
                        return Flow::Stop;
                    }
                    if self.config.paused || step {
                        break;
                    }
                }
                Err(RecvTimeoutError::Timeout) => break,
                Err(RecvTimeoutError::Disconnected) => return Flow::Stop,
            }
        }
        Flow::Continue
    }
}
