//! Curate mode: review a track frame by frame, correct points, accept or reject
//! frames into a sample set, re-run the tracker from a corrected frame, and get
//! suggestions of diverse frames to sample.

use std::collections::{BTreeMap, HashMap};
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{channel, Receiver, Sender};
use std::sync::Arc;

use egui::{Color32, Key, Modifiers, PointerButton, Pos2, Rect, Sense, Stroke, Vec2};
use egui_plot::{Line, Plot, PlotPoints, Points, VLine};
use mimic_formats::{Sample, SampleSet, SampleSource, SampleStatus, Scheme, Track, TrackRow};
use mimic_tracker::auto::FaceTracker;
use mimic_tracker::load::{load_tracker, ModelChoice, TrackerFiles};
use mimic_tracker::pipeline::TrackerParams;
use mimic_tracker::source::{self, Frame, InputSpec};
use serde_json::{json, Value};

use crate::common;
use crate::editing::{self, Autosave, Command, Editor, Keys};
use crate::view::{Geom, ZoomPan};

pub const SHORTCUTS: &[(&str, &str)] = &[
    ("j / k", "next / previous frame"),
    ("space", "play / pause"),
    ("l / shift+l", "next / previous low-confidence frame"),
    ("a", "accept the frame (corrected if you moved points)"),
    ("r", "reject the frame"),
    ("x", "take the frame out of the sample set"),
    ("g", "suggest diverse frames to sample"),
    ("drag a point", "correct it"),
    ("t", "re-run the tracker from this frame"),
    ("wheel, + / - / 0", "zoom, fit"),
    ("ctrl+z / ctrl+shift+z", "undo / redo"),
    ("ctrl+s", "save the samples (and the re-run track)"),
    ("F1", "this help"),
];

/// What one undo step restores: the sample set and uncommitted point edits.
#[derive(Debug, Clone, PartialEq)]
pub struct Doc {
    pub samples: Vec<Sample>,
    /// Per frame number, points moved but not yet accepted.
    pub edits: BTreeMap<u64, Vec<[f64; 2]>>,
}

impl Doc {
    /// How many samples the modeler uses.
    pub fn used(&self) -> usize {
        self.samples.iter().filter(|s| s.status.is_used()).count()
    }
}

/// Frames decoded on a worker thread (a video decodes forward; a step back
/// re-opens it, so recent frames are cached).
struct FrameCache {
    tx: Sender<u64>,
    rx: Receiver<Result<Frame, String>>,
    cache: HashMap<u64, Arc<Frame>>,
    order: Vec<u64>,
    pending: Option<u64>,
}

impl FrameCache {
    fn new(video: PathBuf) -> FrameCache {
        let (tx, req_rx) = channel::<u64>();
        let (resp_tx, rx) = channel();
        std::thread::spawn(move || {
            let mut src: Option<Box<dyn source::FrameSource>> = None;
            let mut next = 0u64;
            while let Ok(mut want) = req_rx.recv() {
                // Only the latest request matters.
                while let Ok(w) = req_rx.try_recv() {
                    want = w;
                }
                let result = (|| -> Result<Frame, String> {
                    if src.is_none() || want < next {
                        let spec = InputSpec::parse(&video.display().to_string())
                            .map_err(|e| e.to_string())?;
                        src = Some(source::open(&spec, 25.0).map_err(|e| e.to_string())?);
                        next = 0;
                    }
                    let s = src.as_mut().unwrap();
                    loop {
                        match s.next_frame().map_err(|e| e.to_string())? {
                            Some(f) => {
                                next = f.index + 1;
                                if f.index >= want {
                                    return Ok(f);
                                }
                            }
                            None => {
                                src = None;
                                return Err(format!("{}: has no frame {want}", video.display()));
                            }
                        }
                    }
                })();
                if resp_tx.send(result).is_err() {
                    break;
                }
            }
        });
        FrameCache {
            tx,
            rx,
            cache: HashMap::new(),
            order: Vec::new(),
            pending: None,
        }
    }

    /// The frame if decoded; otherwise asks for it. Errors are returned once.
    fn get(&mut self, index: u64) -> Result<Option<Arc<Frame>>, String> {
        while let Ok(r) = self.rx.try_recv() {
            self.pending = None;
            let f = r?;
            let i = f.index;
            self.cache.insert(i, Arc::new(f));
            self.order.push(i);
            if self.order.len() > 48 {
                let old = self.order.remove(0);
                self.cache.remove(&old);
            }
        }
        if let Some(f) = self.cache.get(&index) {
            return Ok(Some(f.clone()));
        }
        if self.pending != Some(index) {
            self.pending = Some(index);
            let _ = self.tx.send(index);
        }
        Ok(None)
    }

    /// Waits for a frame (tests, and the re-run's first frame).
    pub fn wait(&mut self, index: u64, timeout: std::time::Duration) -> Result<Arc<Frame>, String> {
        let t0 = std::time::Instant::now();
        loop {
            if let Some(f) = self.get(index)? {
                return Ok(f);
            }
            if t0.elapsed() > timeout {
                return Err(format!("frame {index}: decoding timed out"));
            }
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
    }
}

/// A tracker re-run on a worker thread.
pub struct Rerun {
    rx: Receiver<Result<TrackRow, String>>,
    pub cancel: Arc<AtomicBool>,
    pub from_row: usize,
    pub done_rows: usize,
    pub total_rows: usize,
    pub finished: bool,
    /// What was chosen for the user (shown when it starts and when it ends).
    pub notes: String,
}

#[derive(Debug, Clone)]
struct Drag {
    index: usize,
    before: Doc,
}

pub struct CurateMode {
    pub video: PathBuf,
    pub track_path: PathBuf,
    pub samples_path: PathBuf,
    pub enrollment_path: Option<PathBuf>,
    pub model_path: Option<PathBuf>,
    pub scheme: Scheme,
    /// The scheme as `Scheme::from_name_or_path` takes it: a built-in name, or the
    /// scheme file's path resolved beside the track.
    scheme_source: String,
    pub track: Track,
    pub track_dirty: bool,
    /// The samples being curated: their history, autosave and status line.
    pub ed: Editor<Doc>,
    /// Index into `track.rows`.
    pub current: usize,
    pub playing: bool,
    play_clock: f64,
    pub low_threshold: f64,
    pub suggest_count: usize,
    pub suggestions: Vec<usize>,
    pub selected: Option<usize>,
    frames: FrameCache,
    texture: Option<(u64, egui::TextureHandle)>,
    pub frame_size: Option<[u32; 2]>,
    pub view: ZoomPan,
    drag: Option<Drag>,
    pub rerun: Option<Rerun>,
    pub help_open: bool,
    pub last_geom: Option<Geom>,
    pub video_id: String,
}

impl CurateMode {
    pub fn open(
        video: PathBuf,
        track_path: PathBuf,
        samples: Option<PathBuf>,
        enrollment: Option<PathBuf>,
        model: Option<PathBuf>,
    ) -> Result<CurateMode, String> {
        if !video.exists() {
            return Err(format!("{}: no such video or folder", video.display()));
        }
        let track = Track::read(&track_path, None).map_err(|e| e.to_string())?;
        let (scheme, scheme_source) = track_scheme(&track, &track_path)?;
        if track.rows.is_empty() {
            return Err(format!("{}: the track has no frames", track_path.display()));
        }
        let samples_path = samples.unwrap_or_else(|| {
            let stem = common::stem(&track_path);
            track_path.with_file_name(format!("{stem}.samples.json"))
        });
        let set = if samples_path.exists() {
            SampleSet::read(&samples_path, Some(&scheme)).map_err(|e| e.to_string())?
        } else {
            SampleSet {
                scheme: scheme.clone(),
                samples: vec![],
            }
        };
        for p in [&enrollment, &model].into_iter().flatten() {
            if !p.exists() {
                return Err(format!("{}: no such file", p.display()));
            }
        }
        let folder = samples_path
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."))
            .to_path_buf();
        let video_id = common::relative_to(&video, &folder);
        let autosave = Autosave::new(
            &folder,
            "curate",
            &format!(
                "curate:{}:{}",
                video_id,
                common::relative_to(&track_path, &folder)
            ),
        );
        let to_json_scheme = scheme.clone();
        let mut m = CurateMode {
            frames: FrameCache::new(video.clone()),
            video,
            track_path,
            samples_path,
            enrollment_path: enrollment,
            model_path: model,
            scheme,
            scheme_source,
            track,
            track_dirty: false,
            ed: Editor::new(
                Doc {
                    samples: set.samples,
                    edits: BTreeMap::new(),
                },
                autosave,
                move |d| doc_to_json(d, &to_json_scheme),
            ),
            current: 0,
            playing: false,
            play_clock: 0.0,
            low_threshold: 0.5,
            suggest_count: 10,
            suggestions: vec![],
            selected: None,
            texture: None,
            frame_size: None,
            view: ZoomPan::default(),
            drag: None,
            rerun: None,
            help_open: false,
            last_geom: None,
            video_id,
        };
        m.ed.status.info(format!(
            "{} frames; {} samples in {}",
            m.track.rows.len(),
            m.ed.doc.samples.len(),
            m.samples_path.display()
        ));
        m.check_autosave();
        Ok(m)
    }

    /// Offers an autosave of unsaved work on these samples, or says what
    /// became of one that is not.
    fn check_autosave(&mut self) {
        let scheme = &self.scheme;
        self.ed.check_autosave(
            |v| doc_from_json(v, scheme),
            "a curate autosave for this scheme",
        );
    }

    pub fn frame_number(&self) -> u64 {
        self.track.rows[self.current].frame
    }

    pub fn sample_id(&self, frame: u64) -> String {
        format!("{}#{frame}", common::stem(&self.video))
    }

    pub fn sample_at(&self, frame: u64) -> Option<&Sample> {
        let id = self.sample_id(frame);
        self.ed.doc.samples.iter().find(|s| s.id == id)
    }

    fn usable(row: &TrackRow) -> bool {
        row.success
            && row
                .points
                .iter()
                .all(|p| p[0].is_finite() && p[1].is_finite())
    }

    /// The points shown for row `i`: an uncommitted edit, else the sample's, else the track's.
    pub fn shown_points(&self, i: usize) -> Option<Vec<[f64; 2]>> {
        let row = &self.track.rows[i];
        if let Some(e) = self.ed.doc.edits.get(&row.frame) {
            return Some(e.clone());
        }
        if let Some(s) = self.sample_at(row.frame) {
            return Some(s.points.clone());
        }
        Self::usable(row).then(|| row.points.clone())
    }

    /// Applies an edit as one undo step, then autosaves.
    pub fn edit(&mut self, f: impl FnOnce(&mut Doc)) {
        self.ed.edit(f);
    }

    pub fn seek(&mut self, row: usize) {
        self.current = row.min(self.track.rows.len() - 1);
        self.selected = None;
    }

    pub fn step(&mut self, forward: bool) {
        let n = self.track.rows.len();
        let i = if forward {
            (self.current + 1).min(n - 1)
        } else {
            self.current.saturating_sub(1)
        };
        self.seek(i);
    }

    /// Jumps to the next (or previous) frame whose confidence is below the
    /// threshold, or that was lost.
    pub fn next_low(&mut self, forward: bool) -> bool {
        let low = |r: &TrackRow| !r.success || r.confidence < self.low_threshold;
        let n = self.track.rows.len();
        let found = if forward {
            (self.current + 1..n).find(|&i| low(&self.track.rows[i]))
        } else {
            (0..self.current).rev().find(|&i| low(&self.track.rows[i]))
        };
        match found {
            Some(i) => {
                self.seek(i);
                self.ed.status.info(format!(
                    "frame {}: confidence {:.2}",
                    self.frame_number(),
                    self.track.rows[i].confidence
                ));
                true
            }
            None => {
                self.ed.status.info(format!(
                    "no {} frame below confidence {:.2}",
                    if forward { "later" } else { "earlier" },
                    self.low_threshold
                ));
                false
            }
        }
    }

    /// Moves point `k` of the current frame (an uncommitted correction).
    pub fn move_point(&mut self, k: usize, p: [f64; 2]) {
        let Some(mut pts) = self.shown_points(self.current) else {
            return;
        };
        pts[k] = p;
        let f = self.frame_number();
        self.edit(|d| {
            d.edits.insert(f, pts);
        });
    }

    fn put_sample(&mut self, status: SampleStatus) -> Result<(), String> {
        let i = self.current;
        let row = self.track.rows[i].clone();
        let points = self.shown_points(i).ok_or_else(|| {
            format!(
                "frame {}: the face was lost; place its points by dragging first",
                row.frame
            )
        })?;
        let id = self.sample_id(row.frame);
        let status = match status {
            SampleStatus::Rejected => SampleStatus::Rejected,
            _ => {
                let moved = !Self::usable(&row) || points != row.points;
                if moved {
                    SampleStatus::Corrected
                } else {
                    SampleStatus::Accepted
                }
            }
        };
        let person = self
            .ed
            .doc
            .samples
            .first()
            .map(|s| s.person.clone())
            .unwrap_or_default();
        let sample = Sample {
            id: id.clone(),
            source: SampleSource::Video {
                path: self.video_id.clone(),
                frame: row.frame,
            },
            person,
            status,
            points,
            note: None,
        };
        self.edit(|d| {
            d.edits.remove(&row.frame);
            match d.samples.iter_mut().find(|s| s.id == id) {
                Some(s) => *s = sample,
                None => d.samples.push(sample),
            }
        });
        self.ed
            .status
            .info(format!("frame {}: {}", row.frame, status.as_str()));
        Ok(())
    }

    pub fn accept(&mut self) {
        if let Err(e) = self.put_sample(SampleStatus::Accepted) {
            self.ed.status.error(e);
        }
    }

    pub fn reject(&mut self) {
        if let Err(e) = self.put_sample(SampleStatus::Rejected) {
            self.ed.status.error(e);
        }
    }

    pub fn remove_sample(&mut self) {
        let f = self.frame_number();
        let id = self.sample_id(f);
        self.edit(|d| {
            d.samples.retain(|s| s.id != id);
            d.edits.remove(&f);
        });
    }

    /// Aligned shapes of the usable frames (row index, shape), in one frame
    /// (`mimic_tracker::align::align_to_common_mean`).
    pub fn aligned_shapes(&self) -> Vec<(usize, Vec<[f64; 2]>)> {
        let (rows, shapes): (Vec<usize>, Vec<Vec<[f64; 2]>>) = (0..self.track.rows.len())
            .filter_map(|i| {
                let r = &self.track.rows[i];
                (Self::usable(r) && r.confidence >= self.low_threshold)
                    .then(|| (i, self.shown_points(i).unwrap_or_else(|| r.points.clone())))
            })
            .unzip();
        let aligned = mimic_tracker::align::align_to_common_mean(&shapes);
        rows.into_iter()
            .zip(aligned)
            .filter_map(|(i, s)| Some((i, s?)))
            .collect()
    }

    /// Diverse frames to sample (`mimic_tracker::sampling::farthest_point_sampling`
    /// in the aligned shape space): `k` frames, each as far as possible from the
    /// samples already taken and from each other.
    pub fn suggest(&mut self, k: usize) -> Vec<usize> {
        let (rows, shapes): (Vec<usize>, Vec<Vec<[f64; 2]>>) =
            self.aligned_shapes().into_iter().unzip();
        if shapes.is_empty() {
            self.ed
                .status
                .error("no tracked frame above the confidence threshold to suggest from");
            return vec![];
        }
        let taken: Vec<usize> = rows
            .iter()
            .enumerate()
            .filter(|(_, i)| self.sample_at(self.track.rows[**i].frame).is_some())
            .map(|(j, _)| j)
            .collect();
        let out: Vec<usize> = mimic_tracker::sampling::farthest_point_sampling(&shapes, &taken, k)
            .into_iter()
            .map(|j| rows[j])
            .collect();
        self.suggestions = out.clone();
        self.ed.status.info(format!(
            "{} diverse frames suggested: {}",
            out.len(),
            out.iter()
                .map(|&i| self.track.rows[i].frame.to_string())
                .collect::<Vec<_>>()
                .join(", ")
        ));
        out
    }

    /// The expression model of a re-run: `--model`, else the one the track's first
    /// line names (as written, else beside the track), else the default one.
    pub fn rerun_model(&self) -> Result<ModelChoice, String> {
        if let Some(p) = &self.model_path {
            return Ok(ModelChoice::Path(p.clone()));
        }
        if self.track.header.m == 0 {
            return Ok(ModelChoice::None);
        }
        let Some(named) = &self.track.header.model else {
            return Ok(ModelChoice::Default);
        };
        // (The track reader has already decoded the header's percent-encoding.)
        let named = named.clone();
        let folder = self.track_path.parent().unwrap_or(Path::new("."));
        // As written (relative to where the tracker ran, which is often here
        // too), relative to the track, or its file name beside the track (a
        // track moved or copied together with its model).
        let candidates = [
            Some(PathBuf::from(&named)),
            Some(folder.join(&named)),
            Path::new(&named).file_name().map(|f| folder.join(f)),
        ];
        candidates.into_iter().flatten().find(|p| p.is_file()).map(ModelChoice::Path).ok_or_else(|| {
            format!(
                "{}: the track was made with the model '{named}', which is not found (as written, nor beside the track); pass --model M",
                self.track_path.display()
            )
        })
    }

    /// The tracker of a re-run, made by `mimic_tracker::load::load_tracker` from
    /// the `--enrollment` (if any), the model ([`CurateMode::rerun_model`]) and the
    /// track's scheme, with the person-independent fit (which finds the face
    /// without an enrollment). With an enrollment and no fit files, the jets alone.
    /// Returns the tracker, the model's m and notices for the status line.
    pub fn rerun_tracker(
        &self,
    ) -> Result<(FaceTracker, usize, TrackerParams, Vec<String>), String> {
        // e measured as the track measured it (SPEC.md, track: e_origin).
        let params = TrackerParams {
            recentre_model: self.track.header.e_origin.as_deref() != Some("model"),
            ..TrackerParams::default()
        };
        let mut files = TrackerFiles {
            enrollment: self.enrollment_path.clone(),
            model: self.rerun_model()?,
            scheme: Some(self.scheme_source.clone()),
            fit_map: None,
            fit: true,
        };
        let mut notices = vec![];
        let loaded = match load_tracker(&files, params.clone()) {
            Ok(l) => l,
            Err(e) if files.enrollment.is_some() => {
                files.fit = false;
                let l = load_tracker(&files, params.clone())?;
                notices.push(format!(
                    "without the person-independent fit ({e}): the enrollment's jets alone"
                ));
                l
            }
            Err(e) => {
                return Err(format!(
                    "{e} (without --enrollment the re-run needs the person-independent fit)"
                ))
            }
        };
        notices.extend(loaded.notices);
        if loaded.scheme.name != self.scheme.name || loaded.scheme.len() != self.scheme.len() {
            return Err(format!(
                "the tracker works in scheme '{}', the track is in '{}'",
                loaded.scheme.name, self.scheme.name
            ));
        }
        let m = loaded.model.as_ref().map_or(0, |(mm, _)| mm.m());
        if m != self.track.header.m {
            let from = loaded
                .model
                .as_ref()
                .map_or("no model".to_string(), |(_, p)| {
                    format!("the model {}", p.display())
                });
            return Err(format!("the track has {} expression columns and {from} gives {m}; pass the track's --model", self.track.header.m));
        }
        if let Some(origin) = self.track.header.e_origin.as_deref().filter(|_| m > 0) {
            let now = loaded.tracker.e_origin();
            if origin != now {
                let hint = if now == "model" {
                    " (give the track's --enrollment for the same origin)"
                } else {
                    ""
                };
                notices.push(format!(
                    "the track's e are from the '{origin}' origin, the re-run's from '{now}'{hint}"
                ));
            }
        }
        Ok((loaded.tracker, m, params, notices))
    }

    /// Starts the tracker from the current frame's (corrected) points on a
    /// worker thread; rows replace the track's from the next frame on. On a
    /// frame without points the fit looks for the face, from this frame on.
    pub fn start_rerun(&mut self) -> Result<(), String> {
        let points = self.shown_points(self.current);
        let (mut tracker, m, params, notices) = self.rerun_tracker()?;
        match &points {
            Some(p) => tracker.init(p).map_err(|e| e.to_string())?,
            None if tracker.auto().is_some() => {}
            None => return Err("this frame has no points to start from; correct it first".into()),
        }
        let start = self.frame_number();
        // With points, frame `start` is tracked from them (so that the tracker
        // starts there) and keeps its (corrected) row; without, it is re-tracked too.
        let first_kept = if points.is_some() { start + 1 } else { start };
        let (has_pose, has_pc) = (self.track.has_pose, self.track.has_point_confidence);
        let video = self.video.clone();
        let cancel = Arc::new(AtomicBool::new(false));
        let c2 = cancel.clone();
        let (tx, rx) = channel();
        std::thread::spawn(move || {
            let mut run = || -> Result<(), String> {
                let spec =
                    InputSpec::parse(&video.display().to_string()).map_err(|e| e.to_string())?;
                let mut src = source::open(&spec, 25.0).map_err(|e| e.to_string())?;
                while let Some(f) = src.next_frame().map_err(|e| e.to_string())? {
                    if c2.load(Ordering::Relaxed) {
                        break;
                    }
                    if f.index < start {
                        continue;
                    }
                    let r = tracker.track_rgb(f.width as usize, f.height as usize, &f.rgb);
                    if f.index < first_kept {
                        continue;
                    }
                    let row = mimic_tracker::convert::track_row(
                        f.index,
                        f.timestamp,
                        &r,
                        m,
                        &params,
                        has_pose,
                        has_pc,
                    );
                    if tx.send(Ok(row)).is_err() {
                        break;
                    }
                }
                Ok(())
            };
            if let Err(e) = run() {
                let _ = tx.send(Err(e));
            }
        });
        let total = self
            .track
            .rows
            .iter()
            .filter(|r| r.frame >= first_kept)
            .count();
        let notes = if notices.is_empty() {
            String::new()
        } else {
            format!(" ({})", notices.join("; "))
        };
        let how = if points.is_some() {
            "from its points"
        } else {
            "the fit looks for the face"
        };
        self.ed.status.info(format!(
            "re-running the tracker from frame {start}, {how}{notes}"
        ));
        self.rerun = Some(Rerun {
            rx,
            cancel,
            from_row: self.current,
            done_rows: 0,
            total_rows: total,
            finished: false,
            notes,
        });
        Ok(())
    }

    /// Takes the rows the re-run produced so far. Returns true while it runs.
    pub fn poll_rerun(&mut self) -> bool {
        let Some(job) = &mut self.rerun else {
            return false;
        };
        let mut err = None;
        loop {
            match job.rx.try_recv() {
                Ok(Ok(row)) => {
                    if let Some(i) = self.track.rows.iter().position(|r| r.frame == row.frame) {
                        self.track.rows[i] = row;
                        job.done_rows += 1;
                        self.track_dirty = true;
                    }
                }
                Ok(Err(e)) => {
                    err = Some(e);
                    break;
                }
                Err(std::sync::mpsc::TryRecvError::Empty) => break,
                Err(std::sync::mpsc::TryRecvError::Disconnected) => {
                    job.finished = true;
                    break;
                }
            }
        }
        if let Some(e) = err {
            self.ed.status.error(format!("re-run failed: {e}"));
            self.rerun = None;
            return false;
        }
        if job.finished {
            let (n, notes) = (job.done_rows, job.notes.clone());
            self.rerun = None;
            self.ed.status.info(format!(
                "re-run done: {n} frames re-tracked (ctrl+s saves the track too){notes}"
            ));
            return false;
        }
        true
    }

    pub fn save(&mut self) -> Result<Vec<PathBuf>, String> {
        let set = SampleSet {
            scheme: self.scheme.clone(),
            samples: self.ed.doc.samples.clone(),
        };
        set.write(&self.samples_path).map_err(|e| e.to_string())?;
        let mut written = vec![self.samples_path.clone()];
        if self.track_dirty {
            self.track
                .write(&self.track_path)
                .map_err(|e| e.to_string())?;
            self.track_dirty = false;
            written.push(self.track_path.clone());
        }
        self.ed.dirty = false;
        if self.ed.doc.edits.is_empty() {
            self.ed.autosave.clear();
        }
        let used = self.ed.doc.used();
        self.ed.status.info(format!(
            "saved {} ({} samples, {used} used by the modeler){}",
            written
                .iter()
                .map(|p| p.display().to_string())
                .collect::<Vec<_>>()
                .join(", "),
            self.ed.doc.samples.len(),
            if self.ed.doc.edits.is_empty() {
                String::new()
            } else {
                format!(
                    "; {} corrected frames not yet accepted",
                    self.ed.doc.edits.len()
                )
            }
        ));
        Ok(written)
    }

    pub fn restore(&mut self, yes: bool) {
        self.ed.restore(yes);
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        let what = format!("the samples of {}", self.samples_path.display());
        self.ed.restore_ui(ui, &what);
        if self.poll_rerun() {
            ui.ctx().request_repaint();
        }
        self.handle_keys(ui);
        if self.playing {
            let dt = ui.input(|i| i.stable_dt) as f64;
            self.play_clock += dt;
            if self.play_clock >= 1.0 / 25.0 {
                self.play_clock = 0.0;
                if self.current + 1 >= self.track.rows.len() {
                    self.playing = false;
                } else {
                    self.current += 1;
                }
            }
            ui.ctx().request_repaint();
        }
        egui::Panel::top("curate_top").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("curate_status").show(ui, |ui| self.ed.status.ui(ui));
        egui::Panel::bottom("curate_timeline")
            .default_size(170.0)
            .show(ui, |ui| self.timeline(ui));
        egui::Panel::right("curate_side")
            .default_size(240.0)
            .show(ui, |ui| {
                // Scrolls rather than clips in a small window.
                egui::ScrollArea::vertical()
                    .id_salt("curate_side_scroll")
                    .show(ui, |ui| self.side(ui))
            });
        egui::CentralPanel::default().show(ui, |ui| self.canvas(ui));
        common::help_window(ui.ctx(), &mut self.help_open, "curate", SHORTCUTS);
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("Curate");
            ui.monospace(self.frame_label());
            ui.separator();
            if ui
                .button("Prev")
                .on_hover_text("previous frame (k)")
                .clicked()
            {
                self.step(false);
            }
            if ui
                .button(if self.playing { "Pause" } else { "Play" })
                .on_hover_text("space")
                .clicked()
            {
                self.playing = !self.playing;
            }
            if ui.button("Next").on_hover_text("next frame (j)").clicked() {
                self.step(true);
            }
            if ui.button("Next low").on_hover_text("l").clicked() {
                self.next_low(true);
            }
            ui.separator();
            if ui.button("Accept").on_hover_text("a").clicked() {
                self.accept();
            }
            if ui.button("Reject").on_hover_text("r").clicked() {
                self.reject();
            }
            if ui.button("Remove").on_hover_text("x").clicked() {
                self.remove_sample();
            }
            ui.separator();
            self.ed.undo_redo_buttons(ui);
            if ui
                .button(if self.ed.dirty || self.track_dirty {
                    "Save*"
                } else {
                    "Save"
                })
                .on_hover_text("ctrl+s")
                .clicked()
            {
                self.save_reporting();
            }
            if ui.button("Help").on_hover_text("F1").clicked() {
                self.help_open = !self.help_open;
            }
        });
    }

    /// The toolbar's frame label, always as many characters long (padded to
    /// the widest frame, count and confidence of this track), so that in a
    /// monospace font the buttons after it stay put as the numbers change.
    pub fn frame_label(&self) -> String {
        let n = self.track.rows.len();
        let last = self.track.rows.iter().map(|r| r.frame).max().unwrap_or(0);
        let (fw, nw) = (last.to_string().len(), n.to_string().len());
        let text = |frame: u64, at: usize, conf: f64, lost: bool| {
            let conf = format!("{conf:.2}");
            let lost = if lost { ", lost" } else { "" };
            format!("frame {frame:>fw$} ({at:>nw$}/{n}), confidence {conf:>5}{lost}")
        };
        let widest = text(last, n, -0.99, true).chars().count();
        let row = &self.track.rows[self.current];
        let now = text(row.frame, self.current + 1, row.confidence, !row.success);
        format!("{now:<widest$}")
    }

    /// What the colours mean: the points' (the tracker's per-point confidence,
    /// `mimic_tracker::render::confidence_colour`) and the timeline's.
    fn legend(&self, ui: &mut egui::Ui) {
        ui.label("point colour: the tracker's confidence in the point");
        ui.horizontal(|ui| {
            for (c, name) in [(0.0, "0 (unsure)"), (0.5, "0.5"), (1.0, "1 (sure)")] {
                let col = mimic_tracker::render::confidence_colour(c);
                let (r, _) = ui.allocate_exact_size(Vec2::splat(12.0), Sense::hover());
                let centre = r.center();
                ui.painter()
                    .circle_filled(centre, 4.5, Color32::from_rgb(col.r, col.g, col.b));
                ui.painter()
                    .circle_stroke(centre, 4.5, Stroke::new(1.0, Color32::BLACK));
                ui.label(name);
            }
        });
        if self.track.rows[self.current].point_confidence.is_none() {
            ui.weak("(this track has no per-point confidence: all green)");
        }
        ui.weak("timeline: green accepted, red rejected, blue suggested, yellow this frame, orange the low-confidence threshold");
    }

    fn side(&mut self, ui: &mut egui::Ui) {
        let f = self.frame_number();
        match self.sample_at(f) {
            Some(s) => ui.label(format!("this frame: {}", s.status.as_str())),
            None if self.ed.doc.edits.contains_key(&f) => {
                ui.label("this frame: corrected, not yet accepted (a)")
            }
            None => ui.label("this frame: not in the sample set"),
        };
        let used = self.ed.doc.used();
        ui.label(format!(
            "samples: {} ({used} used, {} rejected)",
            self.ed.doc.samples.len(),
            self.ed.doc.samples.len() - used
        ));
        ui.separator();
        ui.add(egui::Slider::new(&mut self.low_threshold, 0.0..=1.0).text("low confidence"));
        ui.horizontal(|ui| {
            ui.add(egui::DragValue::new(&mut self.suggest_count).range(1..=200))
                .on_hover_text("how many frames to suggest");
            if ui
                .button("Suggest diverse frames")
                .on_hover_text("g")
                .clicked()
            {
                let k = self.suggest_count;
                self.suggest(k);
            }
        });
        let mut go = None;
        egui::ScrollArea::vertical()
            .max_height(200.0)
            .show(ui, |ui| {
                for &i in &self.suggestions {
                    let fr = self.track.rows[i].frame;
                    let done = self.sample_at(fr).is_some();
                    if ui
                        .selectable_label(
                            i == self.current,
                            format!("frame {fr}{}", if done { " (sampled)" } else { "" }),
                        )
                        .clicked()
                    {
                        go = Some(i);
                    }
                }
            });
        if let Some(i) = go {
            self.seek(i);
        }
        ui.separator();
        self.legend(ui);
        ui.separator();
        match &self.rerun {
            Some(job) => {
                ui.label(format!(
                    "re-running from frame {}",
                    self.track.rows[job.from_row].frame
                ));
                ui.add(
                    egui::ProgressBar::new(job.done_rows as f32 / job.total_rows.max(1) as f32)
                        .show_percentage(),
                );
                if ui.button("Cancel").clicked() {
                    job.cancel.store(true, Ordering::Relaxed);
                }
            }
            None => {
                let hint = if self.enrollment_path.is_some() {
                    "t: with the --enrollment's jets"
                } else {
                    "t: the fit finds the face, the person is learnt (or give --enrollment E)"
                };
                if ui
                    .button("Re-run tracker from here")
                    // Wrapped, so that at the window's right edge it stays inside.
                    .on_hover_ui(|ui| {
                        ui.set_max_width(220.0);
                        ui.add(egui::Label::new(hint).wrap());
                    })
                    .clicked()
                {
                    if let Err(e) = self.start_rerun() {
                        self.ed.status.error(e);
                    }
                }
            }
        }
    }

    fn timeline(&mut self, ui: &mut egui::Ui) {
        let n = self.track.rows.len();
        let mut cur = self.current;
        ui.spacing_mut().slider_width = ui.available_width() - 80.0;
        if ui
            .add(egui::Slider::new(&mut cur, 0..=n - 1).text("frame"))
            .changed()
        {
            self.seek(cur);
        }
        let conf: Vec<[f64; 2]> = self
            .track
            .rows
            .iter()
            .map(|r| [r.frame as f64, if r.success { r.confidence } else { 0.0 }])
            .collect();
        let mut accepted = vec![];
        let mut rejected = vec![];
        for s in &self.ed.doc.samples {
            if let SampleSource::Video { frame, .. } = s.source {
                if let Some(r) = self.track.rows.iter().find(|r| r.frame == frame) {
                    let p = [frame as f64, r.confidence];
                    if s.status.is_used() {
                        accepted.push(p)
                    } else {
                        rejected.push(p)
                    }
                }
            }
        }
        let suggested: Vec<[f64; 2]> = self
            .suggestions
            .iter()
            .map(|&i| {
                [
                    self.track.rows[i].frame as f64,
                    self.track.rows[i].confidence,
                ]
            })
            .collect();
        let x = self.frame_number() as f64;
        let thr = self.low_threshold;
        let resp = Plot::new("confidence")
            .height(ui.available_height().max(60.0))
            .include_y(0.0)
            .include_y(1.0)
            .allow_drag(false)
            .allow_zoom(false)
            .allow_scroll(false)
            .allow_boxed_zoom(false)
            .legend(egui_plot::Legend::default())
            .show(ui, |p| {
                p.line(Line::new("confidence", PlotPoints::from(conf)));
                p.line(
                    Line::new(
                        "threshold",
                        PlotPoints::from(vec![
                            [0.0, thr],
                            [self.track.rows[n - 1].frame as f64, thr],
                        ]),
                    )
                    .color(Color32::from_rgb(200, 120, 40)),
                );
                p.points(
                    Points::new("accepted", PlotPoints::from(accepted))
                        .radius(4.0)
                        .color(Color32::GREEN),
                );
                p.points(
                    Points::new("rejected", PlotPoints::from(rejected))
                        .radius(4.0)
                        .color(Color32::RED),
                );
                p.points(
                    Points::new("suggested", PlotPoints::from(suggested))
                        .radius(3.0)
                        .color(Color32::LIGHT_BLUE),
                );
                p.vline(VLine::new("current", x).color(Color32::YELLOW));
                if p.response().clicked() || p.response().dragged() {
                    p.pointer_coordinate()
                } else {
                    None
                }
            });
        if let Some(c) = resp.inner {
            let target = c.x.round().max(0.0) as u64;
            let i = self
                .track
                .rows
                .iter()
                .position(|r| r.frame >= target)
                .unwrap_or(n - 1);
            self.seek(i);
        }
    }

    fn canvas(&mut self, ui: &mut egui::Ui) {
        let index = self.frame_number();
        match self.frames.get(index) {
            Ok(Some(f)) => {
                if self.texture.as_ref().map(|t| t.0) != Some(index) {
                    let tex = common::rgb_texture(
                        ui.ctx(),
                        "curate_frame",
                        f.width as usize,
                        f.height as usize,
                        &f.rgb,
                    );
                    self.texture = Some((index, tex));
                    self.frame_size = Some([f.width, f.height]);
                }
            }
            Ok(None) => ui
                .ctx()
                .request_repaint_after(std::time::Duration::from_millis(10)),
            Err(e) => self.ed.status.error(e),
        }
        let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
        let Some(size) = self.frame_size else {
            painter.text(
                response.rect.center(),
                egui::Align2::CENTER_CENTER,
                "decoding…",
                egui::FontId::proportional(16.0),
                Color32::GRAY,
            );
            return;
        };
        let size = [size[0] as f32, size[1] as f32];
        self.view.handle_input(ui, &response, common::keys_free(ui));
        let geom = self.view.geom(response.rect, size);
        self.last_geom = Some(geom);
        let painter = painter.with_clip_rect(response.rect);
        if let Some((_, tex)) = &self.texture {
            painter.image(
                tex.id(),
                geom.image_rect(size),
                Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                Color32::WHITE,
            );
        }
        let pts = self.shown_points(self.current);
        // Dragging a point corrects it.
        if response.drag_started_by(PointerButton::Primary) {
            if let (Some(origin), Some(pts)) = (ui.input(|i| i.pointer.press_origin()), &pts) {
                let hit = pts
                    .iter()
                    .enumerate()
                    .map(|(k, p)| (k, geom.to_screen(*p).distance(origin)))
                    .filter(|(_, d)| *d < 9.0)
                    .min_by(|a, b| a.1.total_cmp(&b.1));
                if let Some((k, _)) = hit {
                    self.selected = Some(k);
                    self.drag = Some(Drag {
                        index: k,
                        before: self.ed.doc.clone(),
                    });
                }
            }
        }
        if response.dragged_by(PointerButton::Primary) {
            if let (Some(d), Some(pos)) = (self.drag.clone(), response.interact_pointer_pos()) {
                if let Some(mut p) = self.shown_points(self.current) {
                    p[d.index] = geom.to_image(pos);
                    self.ed.doc.edits.insert(self.frame_number(), p);
                }
            }
        }
        if response.drag_stopped() {
            if let Some(d) = self.drag.take() {
                if self.ed.commit(d.before) {
                    self.ed.status.info(format!(
                        "moved {} — press a to accept the corrected frame",
                        self.scheme.points[d.index].name
                    ));
                }
            }
        }
        self.draw_points(&painter, geom, response.rect);
    }

    /// The shown points (coloured by confidence) and the scheme's lines, or
    /// a note that the face is lost here.
    fn draw_points(&self, painter: &egui::Painter, geom: Geom, rect: Rect) {
        let pts = self.shown_points(self.current);
        if let Some(pts) = pts {
            let row = &self.track.rows[self.current];
            for line in &self.scheme.lines {
                let mut l: Vec<Pos2> = line
                    .points
                    .iter()
                    .map(|&i| geom.to_screen(pts[i]))
                    .collect();
                if line.closed {
                    l.push(l[0]);
                }
                painter.add(egui::Shape::line(
                    l,
                    Stroke::new(1.0, Color32::from_rgba_unmultiplied(120, 220, 255, 140)),
                ));
            }
            for (k, p) in pts.iter().enumerate() {
                let c = geom.to_screen(*p);
                let pc = row
                    .point_confidence
                    .as_ref()
                    .and_then(|v| v.get(k))
                    .copied()
                    .unwrap_or(1.0);
                let col = mimic_tracker::render::confidence_colour(pc);
                painter.circle_filled(c, 3.5, Color32::from_rgb(col.r, col.g, col.b));
                painter.circle_stroke(c, 3.5, Stroke::new(1.0, Color32::BLACK));
                if Some(k) == self.selected {
                    painter.circle_stroke(c, 7.0, Stroke::new(2.0, Color32::LIGHT_BLUE));
                }
            }
        } else {
            painter.text(
                rect.left_top() + Vec2::new(10.0, 10.0),
                egui::Align2::LEFT_TOP,
                "face lost in this frame",
                egui::FontId::proportional(16.0),
                Color32::from_rgb(230, 80, 60),
            );
        }
    }

    /// Waits until the current frame is decoded (tests).
    pub fn wait_frame(&mut self) -> Result<(), String> {
        let i = self.frame_number();
        let f = self.frames.wait(i, std::time::Duration::from_secs(30))?;
        self.frame_size = Some([f.width, f.height]);
        Ok(())
    }
}

/// The track's scheme: a built-in name, else a file relative to the track;
/// and how to name it to the tracker.
fn track_scheme(track: &Track, track_path: &Path) -> Result<(Scheme, String), String> {
    if let Some(s) = Scheme::builtin(&track.header.scheme) {
        return Ok((s, track.header.scheme.clone()));
    }
    let p = track_path
        .parent()
        .unwrap_or(Path::new("."))
        .join(&track.header.scheme);
    let s = Scheme::read(&p).map_err(|e| {
        format!(
            "{}: scheme '{}': {e}",
            track_path.display(),
            track.header.scheme
        )
    })?;
    Ok((s, p.display().to_string()))
}

/// What a key press does in curate mode (SHORTCUTS).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Action {
    Undo,
    Redo,
    Save,
    Next,
    Prev,
    Play,
    NextLow,
    PrevLow,
    Accept,
    Reject,
    Remove,
    Suggest,
    Rerun,
    Help,
}

impl Action {
    /// The action of a key with exactly these modifiers (shift counts; alt
    /// and ctrl+alt combinations do nothing here).
    pub fn of(key: Key, m: Modifiers) -> Option<Action> {
        if m.alt {
            return None;
        }
        if m.command || m.ctrl {
            return Some(match editing::edit_command::<()>(key, m)? {
                Command::Undo => Action::Undo,
                Command::Redo => Action::Redo,
                _ => Action::Save,
            });
        }
        Some(match (false, m.shift, key) {
            (false, false, Key::J | Key::ArrowRight) => Action::Next,
            (false, false, Key::K | Key::ArrowLeft) => Action::Prev,
            (false, false, Key::Space) => Action::Play,
            (false, true, Key::L) => Action::PrevLow,
            (false, false, Key::L) => Action::NextLow,
            (false, false, Key::A) => Action::Accept,
            (false, false, Key::R) => Action::Reject,
            (false, false, Key::X) => Action::Remove,
            (false, false, Key::G) => Action::Suggest,
            (false, false, Key::T) => Action::Rerun,
            (false, _, Key::F1) => Action::Help,
            _ => return None,
        })
    }

    /// Undo, redo and save work even while a text field has the keyboard.
    fn always(self) -> bool {
        matches!(self, Action::Undo | Action::Redo | Action::Save)
    }
}

pub fn doc_to_json(d: &Doc, scheme: &Scheme) -> Value {
    let set = SampleSet {
        scheme: scheme.clone(),
        samples: d.samples.clone(),
    };
    json!({
        "set": set.to_value(),
        "edits": d.edits.iter().map(|(f, p)| json!({"frame": f, "points": p})).collect::<Vec<_>>(),
    })
}

/// Reads an autosave back, validating the samples with the sample set reader.
pub fn doc_from_json(v: &Value, scheme: &Scheme) -> Option<Doc> {
    let bytes = serde_json::to_vec(v.get("set")?).ok()?;
    let set = SampleSet::from_bytes(&bytes, "autosave", Some(scheme)).ok()?;
    let n = scheme.len();
    let mut edits = BTreeMap::new();
    for e in v.get("edits")?.as_array()? {
        let f = e.get("frame")?.as_u64()?;
        let pts: Vec<[f64; 2]> = serde_json::from_value(e.get("points")?.clone()).ok()?;
        if pts.len() != n || pts.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
            return None;
        }
        edits.insert(f, pts);
    }
    Some(Doc {
        samples: set.samples,
        edits,
    })
}

crate::editing::reads_through!(CurateMode, Doc);

/// Applies every key press of this frame, in order, key repeats included:
/// five presses of j in one frame step five frames, and holding j scrubs at
/// the key-repeat rate. (egui's `consume_key` reports a key once per frame
/// however often it came, which dropped fast presses.)
impl Keys<Doc> for CurateMode {
    type Action = Action;
    /// Undo, redo and save are the core's (they work while a text field has the keyboard).
    fn action(&self, key: Key, m: Modifiers) -> Option<Action> {
        Action::of(key, m).filter(|a| !a.always())
    }
    fn save_reporting(&mut self) {
        let saved = self.save();
        self.ed.report_save(saved);
    }
    fn apply(&mut self, action: Action) {
        match action {
            Action::Undo => {
                self.ed.undo();
            }
            Action::Redo => {
                self.ed.redo();
            }
            Action::Save => self.save_reporting(),
            Action::Next => self.step(true),
            Action::Prev => self.step(false),
            Action::Play => self.playing = !self.playing,
            Action::NextLow => {
                self.next_low(true);
            }
            Action::PrevLow => {
                self.next_low(false);
            }
            Action::Accept => self.accept(),
            Action::Reject => self.reject(),
            Action::Remove => self.remove_sample(),
            Action::Suggest => {
                let k = self.suggest_count;
                self.suggest(k);
            }
            Action::Rerun => {
                if let Err(e) = self.start_rerun() {
                    self.ed.status.error(e);
                }
            }
            Action::Help => self.help_open = !self.help_open,
        }
    }
}
