//! The per-frame tracker: frames → jets → saccadic search → model adjustment → e.
//!
//! Every frame is first resampled into a *face-normalised region*: a fixed-size
//! image in which the face has the enrollment's size and is upright, cut out
//! around where the face was in the previous frame. Jets are computed there, so
//! (1) faces of any size in the input meet the enrolled jets at their own scale,
//! (2) in-plane head rotation does not rotate the jets' orientations, and (3) the
//! cost per frame does not depend on the input's size.
//!
//! Coordinates: the region's pixels are "normalised" coordinates; `pose` maps
//! image → normalised. The enrolled reference shape sits at the region's centre
//! with an RMS radius of [`TrackerParams::rms_radius`] pixels.

pub mod detect;
mod frame;
mod params;
mod pass;
mod reference;

use std::sync::atomic::AtomicBool;
use std::time::Instant;

use crate::align::{align_weighted, Similarity};
use crate::gabor::{GaborParams, JetField, JetLanes, JetTransform};
use crate::image::GrayImage;
use crate::jet::{Jet, NormJet};
use crate::model::{AdjustWorkspace, Adjustment, ExpressionModel};
use crate::search::RetinotopicGrid;
use crate::workers::{work_until, Door, SetOnDrop, Workers};

pub use frame::{FrameResult, FrameView, StageTimes};
pub use params::{TrackerError, TrackerParams};
pub use reference::{canonical_pose, enroll_jets, region_to_image, Reference};

/// A start has settled when its points moved less than this between two passes
/// (mean, normalised pixels: a tenth of the search grid's finest ring).
const START_SETTLED: f64 = 0.1;

/// Mean distance between two point sets of the same scheme.
fn mean_move(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let n = a.len().min(b.len()).max(1) as f64;
    a.iter()
        .zip(b)
        .map(|(p, q)| crate::metrics::dist(*p, *q))
        .sum::<f64>()
        / n
}

/// State carried from one frame to the next.
#[derive(Clone, Debug)]
struct Track {
    points: Vec<[f64; 2]>,
    pose: Similarity,
}

/// The next frame's region and jets, made while this frame is searched
/// ([`Tracker::track_view_ahead`]): with its own transform, so that both run at once.
struct Ahead {
    transform: JetTransform,
    region: GrayImage,
    field: JetField,
    /// The pose the region was cut with (the track's when it was made).
    pose: Similarity,
    /// `field` holds this call's frame's jets, not yet used.
    ready: bool,
    /// `field` was made in this call, for the next one's frame.
    made: bool,
    /// Its jets were made on the calling thread (else on a helper): the next
    /// call searches them there.
    made_here: bool,
    /// Which frame it was made from (its pixels' address and size): a check
    /// that the next call's frame is that one.
    frame_id: (usize, usize, usize),
    /// What making them took on the helper, ms.
    warp_ms: f64,
    jets_ms: f64,
}

impl Ahead {
    fn new(params: &TrackerParams, gabor: &GaborParams) -> Ahead {
        let size = params.region_size;
        let transform = JetTransform::with_options(size, size, gabor, &params.transform_options());
        Ahead {
            field: transform.new_field(),
            transform,
            region: GrayImage::new(size, size),
            pose: Similarity::IDENTITY,
            ready: false,
            made: false,
            made_here: true,
            frame_id: (0, 0, 0),
            warp_ms: 0.0,
            jets_ms: 0.0,
        }
    }

    /// The region of `frame` cut with `pose` and its jets, beside `beside` on the
    /// other thread: `beside` (the search of the frame whose jets the last call
    /// made) on the calling thread where `search_here`, else on a helper, so that a
    /// frame is searched on the core that made its jets and its field does not
    /// cross between the cores (only the tracker's state does). The level jobs of
    /// the jets that are left when `beside` is done are its thread's (it would
    /// otherwise wait on this one). `beside` gets a door that the jets' thread
    /// enters once it has made the spectrum: from then on it takes a share of
    /// `beside`'s search while one is on offer, before the level jobs (the
    /// search's thread has the model and the mouth to do alone after it; the jobs
    /// can wait for either thread).
    fn make_beside(
        &mut self,
        frame: &FrameView,
        pose: Similarity,
        workers: &Workers,
        search_here: bool,
        beside: impl FnOnce(&Door) + Send,
    ) {
        let (region, transform, field) = (&mut self.region, &mut self.transform, &mut self.field);
        let (forward, pool) = transform.split_into(field);
        let (mut warp_ms, mut jets_ms, mut helped_ms) = (0.0, 0.0, 0.0);
        let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
        let door = Door::default();
        // Set when `beside` is done: till then the jets' thread stays, taking what is
        // offered or spinning, so that neither thread sleeps inside a frame.
        let done = AtomicBool::new(false);
        let (door, done, pool) = (&door, &done, &pool);
        let search = || {
            let _done = SetOnDrop(done);
            beside(door);
            let t = Instant::now();
            if pool.help() > 0 {
                helped_ms = ms(t.elapsed());
            }
        };
        let jets = || {
            let t0 = Instant::now();
            frame.warp_into(&region_to_image(&pose), region, &Workers::default());
            let t1 = Instant::now();
            forward.run(region, pool);
            (warp_ms, jets_ms) = (ms(t1 - t0), ms(t1.elapsed()));
            // From here a share of the search, while offered, comes before the next
            // level job (its thread waits on it, and after it has the model and the
            // mouth to do alone); the job in hand is finished first.
            work_until(done, door, || {
                let t = Instant::now();
                let ran = pool.help_one();
                if ran {
                    jets_ms += ms(t.elapsed());
                }
                ran
            });
            // Where `beside` was done before the spectrum, every job is here.
            let t = Instant::now();
            if pool.help() > 0 {
                jets_ms += ms(t.elapsed());
            }
        };
        if search_here {
            workers.both(search, jets);
        } else {
            workers.both(jets, search);
        }
        self.made_here = !search_here;
        debug_assert!(pool.is_done());
        self.warp_ms = warp_ms;
        // The work, on whichever thread it ran.
        self.jets_ms = jets_ms + helped_ms;
        self.pose = pose;
        self.made = true;
        self.frame_id = frame_id(frame);
    }
}

/// A frame's pixels' address and its size: the same frame from one call to the next.
fn frame_id(frame: &FrameView) -> (usize, usize, usize) {
    let (w, h) = frame.size();
    let at = match frame {
        FrameView::Gray(g) => g.data.as_ptr() as usize,
        FrameView::Rgb { data, .. } => data.as_ptr() as usize,
    };
    (at, w, h)
}

/// How far the reference shape's points (normalised by `track`) lie from where
/// a region cut with `cut` has them: the largest distance, normalised pixels.
fn ahead_shift(cut: &Similarity, track: &Similarity, shape: &[[f64; 2]]) -> f64 {
    let between = cut.compose(&track.inverse());
    shape
        .iter()
        .map(|&x| crate::metrics::dist(between.apply(x), x))
        .fold(0.0, f64::max)
}

/// A region cut with a pose this close to the track's (the largest move of the
/// reference shape's points between the two, normalised pixels) is used as if cut
/// with the track's: a tenth of the face's RMS radius, a few degrees of roll at the
/// face's edge. Farther (a quick turn, a correction, a found face) it is cut again.
const AHEAD_MAX_SHIFT: f64 = 4.0;

/// What trying a candidate face changes (see [`Tracker::snapshot`]).
struct Snapshot {
    track: Option<Track>,
    adapted: Vec<Option<(Jet, NormJet)>>,
    level: Option<f32>,
    last_pose: Option<Similarity>,
}

/// The tracker: an enrollment, optionally an expression model, and the state.
pub struct Tracker {
    pub params: TrackerParams,
    gabor: GaborParams,
    reference: Reference,
    model: Option<ExpressionModel>,
    /// Alignment-only model of the reference shape, used without an expression
    /// model so that drifting points are still pulled back.
    rigid: ExpressionModel,
    grid: RetinotopicGrid,
    transform: JetTransform,
    region: GrayImage,
    field: JetField,
    workspace: AdjustWorkspace,
    rigid_workspace: AdjustWorkspace,
    adjustment: Adjustment,
    track: Option<Track>,
    last_pose: Option<Similarity>,
    frames_lost: u64,
    detector: crate::detect::Detector,
    /// Running level of the median jet similarity (see `TrackerParams`).
    level: Option<f32>,
    frames_since_check: u64,
    checks: u64,
    mouth: Option<crate::mouth::MouthLayout>,
    mouth_ws: crate::mouth::MouthWorkspace,
    /// The pose whose region `field` holds.
    field_pose: Similarity,
    /// Per point, the adapting jet (raw and normalised), when `params.adapt`.
    adapted: Vec<Option<(Jet, NormJet)>>,
    // Per-frame buffers.
    searched: Vec<[f64; 2]>,
    similarity: Vec<f32>,
    confidence: Vec<f64>,
    image_points: Vec<[f64; 2]>,
    weights: Vec<f64>,
    sort_buf: Vec<f32>,
    /// Per point, its bunch in the field's lane layout (for the fused similarity).
    bunch_lanes: Vec<Vec<JetLanes>>,
    /// The points' search buffers: one set per thread, the calling thread's first.
    point_work: Vec<std::sync::Mutex<pass::PointWork>>,
    /// The points in their search order, anchors first, and the anchors' motion fit.
    order: Vec<usize>,
    motion_buf: pass::MotionBuf,
    /// Passes made (which points place the whole grid, `anchored_rim_every`).
    passes: u64,
    /// The threads of [`set_threads`](Self::set_threads).
    workers: Workers,
    /// The next frame's jets, when the caller gives it ([`track_view_ahead`](Self::track_view_ahead)).
    ahead: Option<Box<Ahead>>,
    /// Frames ahead search each frame on the thread that made its jets (else
    /// always on the calling thread): [`set_ahead_turns`](Self::set_ahead_turns).
    ahead_turns: bool,
}

impl Tracker {
    pub fn new(
        reference: Reference,
        model: Option<ExpressionModel>,
        params: TrackerParams,
        gabor: GaborParams,
    ) -> Result<Tracker, TrackerError> {
        let n = reference.len();
        if let Some(m) = &model {
            if m.n() != n {
                return Err(TrackerError(format!(
                    "the expression model has {} points and the enrollment {n}",
                    m.n()
                )));
            }
        }
        if let Some(subset) = &params.subset {
            if model.is_none() {
                return Err(TrackerError(
                    "tracking a subset of the points needs an expression model to fill in the rest"
                        .into(),
                ));
            }
            if subset.len() < 3 || subset.iter().any(|&i| i >= n) {
                return Err(TrackerError(format!(
                    "the tracked subset must name at least 3 of the {n} points"
                )));
            }
        }
        let model = match model {
            Some(m) if params.recentres() => Some(m.recentred(&reference.shape).map_err(|e| {
                TrackerError(format!(
                    "the expression model cannot be re-centred on the enrolled face: {e}"
                ))
            })?),
            m => m,
        };
        let rigid = ExpressionModel::new(reference.shape.clone(), vec![], vec![], vec![1.0; n])
            .map_err(|e| {
                TrackerError(format!("the enrolled shape cannot serve as a model: {e}"))
            })?;
        let size = params.region_size;
        let options = params.transform_options();
        let transform = JetTransform::with_options(size, size, &gabor, &options);
        let bunch_lanes = reference
            .bunches
            .iter()
            .map(|b| b.iter().map(JetLanes::from_norm).collect())
            .collect();
        let field = transform.new_field();
        let workspace = AdjustWorkspace::new(model.as_ref().unwrap_or(&rigid));
        let rigid_workspace = AdjustWorkspace::new(&rigid);
        let detector = crate::detect::Detector::new(&reference, &params);
        Ok(Tracker {
            grid: RetinotopicGrid::new(&params.grid),
            gabor,
            model,
            rigid,
            transform,
            region: GrayImage::new(size, size),
            field,
            workspace,
            rigid_workspace,
            adjustment: Adjustment::default(),
            track: None,
            last_pose: None,
            frames_lost: 0,
            detector,
            level: None,
            frames_since_check: 0,
            checks: 0,
            mouth: None,
            mouth_ws: crate::mouth::MouthWorkspace::default(),
            field_pose: Similarity::IDENTITY,
            adapted: vec![None; n],
            searched: vec![[0.0; 2]; n],
            similarity: vec![0.0; n],
            confidence: vec![0.0; n],
            image_points: vec![[0.0; 2]; n],
            weights: vec![0.0; n],
            sort_buf: Vec::with_capacity(n),
            bunch_lanes,
            point_work: pass::PointWork::per_thread(1),
            order: Vec::with_capacity(n),
            motion_buf: pass::MotionBuf::default(),
            passes: 0,
            workers: Workers::default(),
            ahead: None,
            ahead_turns: true,
            reference,
            params,
        })
    }

    pub fn reference(&self) -> &Reference {
        &self.reference
    }

    /// Lets the mouth use colour (RGB frames only): the scheme says which points
    /// are the lips. A scheme without a recognisable mouth leaves it off.
    pub fn set_scheme(&mut self, scheme: &mimic_formats::Scheme) {
        self.mouth = if self.params.mouth {
            crate::mouth::MouthLayout::from_scheme(scheme)
        } else {
            None
        };
    }

    pub fn model(&self) -> Option<&ExpressionModel> {
        self.model.as_ref()
    }

    /// Starts tracking from known points (image pixels), e.g. `--init`.
    pub fn init(&mut self, points: &[[f64; 2]]) -> Result<(), TrackerError> {
        if points.len() != self.reference.len() {
            return Err(TrackerError(format!(
                "{} initial points given, the enrollment has {}",
                points.len(),
                self.reference.len()
            )));
        }
        let pose = align_weighted(points, &self.reference.shape, &vec![1.0; points.len()])
            .map_err(|e| TrackerError(format!("the initial points cannot be aligned: {e}")))?;
        self.track = Some(Track {
            points: points.to_vec(),
            pose,
        });
        self.last_pose = Some(pose);
        self.adapted.iter_mut().for_each(|a| *a = None);
        self.level = None;
        Ok(())
    }

    /// Moves the face being followed to `points` (image pixels) and keeps what the
    /// tracker learnt of it (adapting jets, matching level), unlike [`Tracker::init`]:
    /// for a correction from an independent fit of the same face.
    pub fn relocate(&mut self, points: &[[f64; 2]]) -> Result<(), TrackerError> {
        if points.len() != self.reference.len() {
            return Err(TrackerError(format!(
                "{} points given, the enrollment has {}",
                points.len(),
                self.reference.len()
            )));
        }
        let pose = align_weighted(points, &self.reference.shape, &vec![1.0; points.len()])
            .map_err(|e| TrackerError(format!("the points cannot be aligned: {e}")))?;
        self.track = Some(Track {
            points: points.to_vec(),
            pose,
        });
        self.last_pose = Some(pose);
        Ok(())
    }

    /// Forgets the face: the next frame starts with a detection.
    pub fn reset(&mut self) {
        self.track = None;
    }

    /// Frames ahead ([`track_view_ahead`](Self::track_view_ahead)): whether each
    /// frame is searched on the thread that made its jets, the threads taking
    /// turns (the default), or always on the calling thread, the field made on a
    /// helper crossing to it. The same tracks either way; for timing the two.
    pub fn set_ahead_turns(&mut self, turns: bool) {
        self.ahead_turns = turns;
    }

    /// Drops what was made ahead: for a caller whose next call's frame is not the
    /// `next` it gave ([`track_view_ahead`](Self::track_view_ahead)), e.g. because
    /// it does not track that frame with this tracker.
    pub fn forget_ahead(&mut self) {
        if let Some(a) = self.ahead.as_mut() {
            a.ready = false;
        }
    }

    /// Whether a face is being followed (false: the next frame starts with a detection).
    pub fn has_face(&self) -> bool {
        self.track.is_some()
    }

    /// The Gabor parameters of the enrollment.
    pub fn gabor(&self) -> &GaborParams {
        &self.gabor
    }

    /// Tracks one grey frame (any size); the mouth gets no colour help.
    pub fn track(&mut self, gray: &GrayImage) -> FrameResult {
        self.track_view(FrameView::Gray(gray))
    }

    /// Tracks one 8-bit RGB frame (rows of `3·width` bytes).
    pub fn track_rgb(&mut self, width: usize, height: usize, rgb: &[u8]) -> FrameResult {
        self.track_view(FrameView::Rgb {
            width,
            height,
            data: rgb,
        })
    }

    /// The whole frame in grey, for detection (the tracking itself never needs it).
    fn whole_gray<'a>(frame: &FrameView<'a>, buffer: &'a mut Option<GrayImage>) -> &'a GrayImage {
        match frame {
            FrameView::Gray(g) => g,
            FrameView::Rgb {
                width,
                height,
                data,
            } => buffer.get_or_insert_with(|| GrayImage::from_rgb8(*width, *height, data)),
        }
    }

    /// Runs each frame's work on `threads` threads (1: the calling thread alone):
    /// the warp, the FFTs, the jets' level jobs and the points' searches are
    /// split (see `workers.rs`).
    /// The same results as one thread, bit for bit. Errs when the pool cannot start.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), TrackerError> {
        self.set_workers(Workers::new(threads).map_err(TrackerError)?);
        Ok(())
    }

    /// As [`set_threads`](Self::set_threads), with helpers shared with others.
    pub fn set_workers(&mut self, workers: Workers) {
        self.point_work = pass::PointWork::per_thread(workers.threads());
        self.transform.set_workers(workers.clone());
        // Frames ahead's own transform, made now rather than on the first frame ahead:
        // its FFT plans and buffers take 1.5 ms, a frame's time several times over.
        if workers.is_parallel() {
            self.ahead
                .get_or_insert_with(|| Box::new(Ahead::new(&self.params, &self.gabor)));
        } else {
            self.ahead = None;
        }
        self.workers = workers;
    }

    /// Tracks one frame.
    pub fn track_view(&mut self, frame: FrameView) -> FrameResult {
        self.track_view_ahead(frame, None)
    }

    /// [`track_view`](Self::track_view) of `frame`, and with helpers
    /// ([`set_threads`](Self::set_threads) ≥ 2), while its points are searched, the
    /// region and jets of `next` — the frame of the next call, which must be
    /// `next` — on another thread (the threads take turns: a frame is searched on
    /// the thread that made its jets, see
    /// [`set_ahead_turns`](Self::set_ahead_turns)). The next frame's region is
    /// then cut with this frame's starting pose, one frame older than without it;
    /// it is used where that pose is within 4 normalised pixels of the track's (a
    /// tenth of the face's RMS radius), else cut again. So frames
    /// overlap on two threads (one frame's jets beside the other's search), which
    /// splitting one frame's stages cannot do as well; the track is not bit for
    /// bit the one of [`track_view`](Self::track_view).
    pub fn track_view_ahead(&mut self, frame: FrameView, next: Option<FrameView>) -> FrameResult {
        let mut result = FrameResult::default();
        let mut gray_buffer: Option<GrayImage> = None;
        if self.track.is_none() {
            let t = Instant::now();
            let full = self.last_pose.is_none()
                || self
                    .frames_lost
                    .is_multiple_of(self.params.full_detect_every);
            let hint = if full { None } else { self.last_pose };
            let gray = Self::whole_gray(&frame, &mut gray_buffer);
            let found = self.detector.candidates(
                gray,
                &self.reference,
                hint,
                &self.gabor,
                &self.params,
                self.params.detect_candidates,
            );
            let detect_ms = t.elapsed().as_secs_f64() * 1e3;
            if found.is_empty() {
                result.times.detect_ms = detect_ms;
                self.frames_lost += 1;
                result.points = self.last_points();
                result.point_confidence = vec![0.0; self.reference.len()];
                result.pose = self.last_pose.unwrap_or_default();
                return result;
            }
            // Each candidate is tracked and the one whose points match the enrolled
            // jets best is kept; the detector's own order stands unless a later
            // candidate matches clearly better (as for a re-check).
            let mut best: Option<(FrameResult, Snapshot)> = None;
            let mut evaluations = 0;
            for (pose, _) in found {
                let mut r = self.track_from(&frame, pose);
                evaluations += r.evaluations;
                // A found face must match the enrolled jets in absolute terms too: the
                // confidence of a first start (no level learnt yet) is relative to
                // itself, so an empty frame's edges could otherwise pass for a face.
                if r.median_similarity < self.params.detect_min_similarity {
                    r.success = false;
                }
                let margin = self.params.recheck_margin;
                let better = best.as_ref().is_none_or(|(b, _)| {
                    (r.success && !b.success)
                        || (r.success == b.success
                            && r.median_similarity > b.median_similarity + margin)
                });
                if better {
                    best = Some((r, self.snapshot()));
                }
            }
            if let Some((r, state)) = best {
                self.restore(state);
                result = r;
            }
            result.evaluations = evaluations;
            result.times.detect_ms = detect_ms;
        } else {
            self.pass(&frame, &mut result, true, next.as_ref());
        }
        // What this call made is for the next call's frame; nothing else is.
        if let Some(a) = self.ahead.as_mut() {
            a.ready = std::mem::take(&mut a.made);
        }
        self.frames_since_check += 1;
        if !result.detected
            && result.confidence < self.params.recheck_below
            && self.frames_since_check >= self.params.recheck_every
        {
            // Unsure: is there a better match elsewhere (drift, a scene cut)?
            self.frames_since_check = 0;
            self.checks += 1;
            let t = Instant::now();
            let current = self.current_detection_score();
            // Mostly near the current size (cheap); every fourth time all sizes.
            let hint = if self.checks.is_multiple_of(4) {
                None
            } else {
                Some(result.pose)
            };
            let gray = Self::whole_gray(&frame, &mut gray_buffer);
            let found = self
                .detector
                .candidates(gray, &self.reference, hint, &self.gabor, &self.params, 1)
                .into_iter()
                .next();
            result.times.detect_ms += t.elapsed().as_secs_f64() * 1e3;
            if let Some((pose, score)) = found {
                if score > current + 0.02 {
                    // The detector's few probes can prefer a wrong place (a turned or
                    // laughing face matches its frontal probes poorly everywhere), so
                    // the candidate is tracked and kept only if all its points match
                    // the enrolled jets clearly better than the current face's do.
                    let saved = self.snapshot();
                    let mut again = self.track_from(&frame, pose);
                    if again.success
                        && again.median_similarity
                            > result.median_similarity + self.params.recheck_margin
                    {
                        again.times.add(&result.times);
                        again.evaluations += result.evaluations;
                        result = again;
                    } else {
                        self.restore(saved);
                        result.evaluations += again.evaluations;
                    }
                }
            }
        }
        if result.success {
            self.frames_lost = 0;
            self.update_level(&result);
        } else {
            self.last_pose = self.track.as_ref().map(|t| t.pose).or(self.last_pose);
            self.track = None;
            self.frames_lost = 1;
        }
        result
    }

    /// Starts at a detected pose and tracks this frame from there, searching again
    /// while the points still move (the start is only the reference shape, placed
    /// at the detector's coarse scale and position).
    fn track_from(&mut self, frame: &FrameView, pose: Similarity) -> FrameResult {
        let mut r = FrameResult::default();
        self.start_at(pose, &mut r);
        self.track_pass(frame, &mut r);
        for _ in 1..self.params.start_passes.max(1) {
            let before = r.points.clone();
            self.track_pass(frame, &mut r);
            if !r.success || mean_move(&before, &r.points) * r.pose.scale() < START_SETTLED {
                break;
            }
        }
        r
    }

    /// The state a tentative [`Tracker::track_from`] changes, to undo it with.
    fn snapshot(&self) -> Snapshot {
        Snapshot {
            track: self.track.clone(),
            adapted: self.adapted.clone(),
            level: self.level,
            last_pose: self.last_pose,
        }
    }

    fn restore(&mut self, s: Snapshot) {
        (self.track, self.adapted, self.level, self.last_pose) =
            (s.track, s.adapted, s.level, s.last_pose);
    }

    /// Places the reference shape at a detected pose and forgets what adapted.
    /// The level this face matched at before it was lost stays: the confidence of
    /// a found-again face is relative to how well it matched while it was followed,
    /// not to itself (a wrong place that matches at 0.6 where the face matched at
    /// 0.85 would otherwise be reported sure).
    fn start_at(&mut self, pose: Similarity, result: &mut FrameResult) {
        let inv = pose.inverse();
        self.track = Some(Track {
            points: inv.apply_all(&self.reference.shape),
            pose,
        });
        self.adapted.iter_mut().for_each(|a| *a = None);
        result.detected = true;
    }

    /// The detector's score of the face where it is tracked now (on this frame's field).
    fn current_detection_score(&self) -> f32 {
        match &self.track {
            Some(t) => {
                // The field was computed in the region of the pass's starting pose.
                let region_points: Vec<[f64; 2]> =
                    t.points.iter().map(|p| self.field_pose.apply(*p)).collect();
                self.detector.score_points(&self.field, &region_points)
            }
            None => f32::NEG_INFINITY,
        }
    }

    fn update_level(&mut self, result: &FrameResult) {
        let (lo, hi) = (self.params.level_range[0], self.params.level_range[1]);
        let m = result.median_similarity.clamp(lo, hi);
        self.level = match self.level {
            None => Some(m),
            Some(l) => Some(l + self.params.level_rate * (m - l)),
        };
    }

    fn last_points(&self) -> Vec<[f64; 2]> {
        match (&self.track, self.last_pose) {
            (Some(t), _) => t.points.clone(),
            (None, Some(p)) => p.inverse().apply_all(&self.reference.shape),
            (None, None) => vec![[f64::NAN; 2]; self.reference.len()],
        }
    }
}
