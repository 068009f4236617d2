//! One tracking pass over a frame: warp, jets, search, mouth, model, confidence,
//! adaptation.

use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::Mutex;
use std::time::Instant;

use super::frame::{FrameResult, FrameView};
use super::reference::region_to_image;
use super::{
    ahead_shift, frame_id, Ahead, Reference, Track, Tracker, TrackerParams, AHEAD_MAX_SHIFT,
};
use crate::align::{align_weighted, Similarity};
use crate::gabor::{GaborParams, JetField, JetLanes};
use crate::jet::displacement;
use crate::jet::{Jet, NormJet};
use crate::search::{saccadic_search_placing, Bounds, RetinotopicGrid, SearchScratch};
use crate::workers::Door;

/// A point's jet below this share of its enrolled jet's magnitude carries no
/// signal: on franck the weakest point of a frame has 2–8% of it, a blank frame
/// 1e-9 (rounding).
const NO_SIGNAL: f32 = 1e-3;

impl Tracker {
    /// One pass over the frame from the last track: the stages in the paper's order.
    pub(super) fn track_pass(&mut self, frame: &FrameView, result: &mut FrameResult) {
        self.pass(frame, result, false, None);
    }

    /// A pass; `use_ahead`: with what was made ahead for this frame (where its pose
    /// is close enough), and making `next`'s beside the search.
    pub(super) fn pass(
        &mut self,
        frame: &FrameView,
        result: &mut FrameResult,
        use_ahead: bool,
        next: Option<&FrameView>,
    ) {
        let Some(track) = self.track.take() else {
            return;
        };
        let t0 = Instant::now();
        let made = self
            .ahead
            .as_mut()
            .filter(|a| {
                use_ahead
                    && a.ready
                    && a.frame_id == frame_id(frame)
                    && ahead_shift(&a.pose, &track.pose, &self.reference.shape) <= AHEAD_MAX_SHIFT
            })
            .map(|a| {
                a.ready = false;
                std::mem::swap(&mut self.field, &mut a.field);
                std::mem::swap(&mut self.region, &mut a.region);
                (a.pose, a.warp_ms, a.jets_ms, a.made_here)
            });
        // Searched where its jets were made.
        let (pose, warp_jets_ms, search_here) = match made {
            Some((pose, warp_ms, jets_ms, here)) => {
                (pose, (warp_ms, jets_ms), here || !self.ahead_turns)
            }
            None => {
                let pose = track.pose;
                frame.warp_into(&region_to_image(&pose), &mut self.region, &self.workers);
                let t1 = Instant::now();
                self.transform.transform_into(&self.region, &mut self.field);
                let ms = |d: std::time::Duration| d.as_secs_f64() * 1e3;
                (pose, (ms(t1 - t0), ms(t1.elapsed())), true)
            }
        };
        self.field_pose = pose;
        let times = PassTimes {
            warp_jets_ms,
            ahead: made.is_some(),
            t2: Instant::now(),
        };
        match next.filter(|_| use_ahead && self.workers.is_parallel()) {
            Some(next) => {
                let mut ahead = match self.ahead.take() {
                    Some(a) => a,
                    None => Box::new(Ahead::new(&self.params, &self.gabor)),
                };
                // The next frame's region and jets on one thread, the rest of
                // this frame (its search on the others) on the thread that made its
                // jets.
                let workers = self.workers.clone();
                let tasks = workers.threads() - 1;
                let cut = track.pose;
                ahead.make_beside(next, cut, &workers, search_here, |door| {
                    self.finish_pass(frame, result, track, pose, (tasks, Some(door)), times)
                });
                self.ahead = Some(ahead);
            }
            None => {
                let tasks = self.workers.threads();
                self.finish_pass(frame, result, track, pose, (tasks, None), times);
            }
        }
    }

    /// The pass after the field: search (in `tasks.0` shares, and one more once
    /// `tasks.1` is set, see [`search_each`]), mouth, model, confidence,
    /// adaptation, the new track.
    fn finish_pass(
        &mut self,
        frame: &FrameView,
        result: &mut FrameResult,
        track: Track,
        pose: Similarity,
        tasks: (usize, Option<&Door>),
        times: PassTimes,
    ) {
        let n = self.reference.len();
        let t2 = times.t2;
        // The helpers stay warm from the search's end, while this thread does the
        // model and the mouth alone, for the next frame (`workers::WARM`).
        let evaluations = self.search_points(&track, pose, tasks);
        let t3 = Instant::now();
        self.point_confidences();
        let inv = pose.inverse();
        for i in 0..n {
            self.image_points[i] = inv.apply(self.searched[i]);
        }
        let tm = Instant::now();
        self.fit_mouth(frame);
        result.times.mouth_ms += tm.elapsed().as_secs_f64() * 1e3;
        let adjusted = self.adjust_points();
        let t4 = Instant::now();
        let final_points = self.final_points(adjusted);

        let (confidence, median_similarity) = self.overall_confidence();
        let mut success = adjusted && confidence >= self.params.lost_below;
        // Found or lost is the jets' to say; how sure, the shape's too.
        let confidence = confidence.min(self.shape_confidence(adjusted));

        for i in 0..n {
            let w = self.model.as_ref().map_or(1.0, |m| m.weights()[i]);
            self.weights[i] = w * self.confidence[i].max(1e-3);
        }
        let new_pose =
            align_weighted(&final_points, &self.reference.shape, &self.weights).unwrap_or(pose);
        // A face smaller than a few pixels or larger than the frame is no face: a
        // shape that locked onto itself can grow without bound while its points
        // still match a big bunch of jets somewhere.
        let (w, h) = frame.size();
        let face_rms = self.params.rms_radius / new_pose.scale();
        if !(face_rms >= 3.0 && face_rms <= w.max(h) as f64)
            || final_points
                .iter()
                .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            success = false;
        }

        if success && self.params.adapt {
            self.adapt_jets(&pose, &final_points);
        }

        result.success = success;
        result.confidence = confidence;
        result.median_similarity = median_similarity;
        result.point_confidence = self.confidence.iter().map(|c| *c as f32).collect();
        result.e = if adjusted && self.model.is_some() {
            Some(self.adjustment.e.clone())
        } else {
            None
        };
        result.pose = new_pose;
        result.points = final_points.clone();
        result.evaluations += evaluations;
        // Made ahead: the helper's time, spent beside the last frame's search.
        let (warp_ms, jets_ms) = times.warp_jets_ms;
        result.ahead = times.ahead;
        result.times.warp_ms += warp_ms;
        result.times.jets_ms += jets_ms;
        result.times.search_ms += (t3 - t2).as_secs_f64() * 1e3;
        result.times.adjust_ms += (t4 - t3).as_secs_f64() * 1e3;
        self.track = Some(Track {
            points: final_points,
            pose: new_pose,
        });
        self.last_pose = Some(new_pose);
    }

    /// Saccadic search of every tracked point from where it was (sec. 2.1), with
    /// the sub-pixel step of the phase estimate; `searched` and `similarity` get
    /// the region positions and the enrolled jets' similarity there. Returns the
    /// jets evaluated. With helpers, the threads search points side by side (each
    /// point's search reads only the field and its own jets).
    fn search_points(
        &mut self,
        track: &Track,
        pose: Similarity,
        (tasks, door): (usize, Option<&Door>),
    ) -> usize {
        let size = self.params.region_size as f32;
        let mut points = PointSearch {
            track,
            pose,
            params: &self.params,
            gabor: &self.gabor,
            reference: &self.reference,
            grid: &self.grid,
            field: &self.field,
            adapted: &self.adapted,
            bunch_lanes: &self.bunch_lanes,
            bounds: Bounds::new([2.0, 2.0], [size - 3.0, size - 3.0]),
            motion: None,
            first: self.grid.len(),
            rim: (self.params.anchored_rim_every.max(1), self.passes),
        };
        self.passes = self.passes.wrapping_add(1);
        let tasks = tasks.clamp(1, self.workers.threads());
        let k = pick_anchors(
            &self.similarity,
            self.params.subset.is_some(),
            self.params.anchors,
            &mut self.order,
        );
        let mut evaluations = 0;
        let work = &self.point_work[..tasks];
        let late = door.zip(self.point_work.get(tasks));
        // The anchors first, then the others from where the anchors' motion takes them.
        for anchors in [true, false] {
            let which = if anchors {
                &self.order[..k]
            } else {
                &self.order[k..]
            };
            if which.is_empty() {
                continue;
            }
            evaluations += search_each(&points, which, &self.workers, work, late);
            let used = work.iter().chain(late.map(|(_, w)| w));
            gather(used, &mut self.searched, &mut self.similarity);
            if anchors {
                points.motion = anchored_motion(
                    which,
                    track,
                    &pose,
                    &self.searched,
                    &self.similarity,
                    &mut self.motion_buf,
                );
                if points.motion.is_some() {
                    points.first = self.grid.rings_within(self.params.anchored_radius, 2);
                }
            }
        }
        evaluations
    }

    /// How plausible the adjusted shape is ([`shape_confidence`]); 1 without a
    /// model, or in sparse tracking, where `e` comes from a few points.
    fn shape_confidence(&self, adjusted: bool) -> f32 {
        match (&self.model, self.params.shape_span, &self.params.subset) {
            (Some(model), Some(span), None) if adjusted => {
                shape_confidence(&self.adjustment.e, model.sigma(), span)
            }
            _ => 1.0,
        }
    }

    /// Per-point confidence from the similarity, relative to this face's level.
    fn point_confidences(&mut self) {
        let n = self.reference.len();
        // Confidence relative to the level this face matches at (see TrackerParams).
        // The first frame after `init`, or after the first detection, sets the level
        // itself: another person's jets match at a lower level than the enrolled
        // frame's, without being lost. A face found again keeps the level it had.
        let level = self.level.unwrap_or_else(|| {
            self.sort_buf.clear();
            self.sort_buf
                .extend(self.similarity.iter().filter(|s| !s.is_nan()));
            self.sort_buf.sort_by(|a, b| a.total_cmp(b));
            self.sort_buf[self.sort_buf.len() / 2]
                .clamp(self.params.level_range[0], self.params.level_range[1])
        });
        let span = self.params.similarity_span;
        for i in 0..n {
            let s = self.similarity[i];
            self.confidence[i] = if s.is_nan() {
                0.0
            } else {
                (((s - (level - span)) / span).clamp(0.0, 1.0)) as f64
            };
        }
    }

    /// The paper's colour-assisted mouth: lip boundaries as two quartics, the
    /// mouth points moved onto them — before the model, so that e sees it.
    fn fit_mouth(&mut self, frame: &FrameView) {
        if let (
            Some(layout),
            FrameView::Rgb {
                width,
                height,
                data,
            },
        ) = (&self.mouth, frame)
        {
            let rgb = crate::mouth::Rgb8::new(*width, *height, data);
            if let Some(fit) = crate::mouth::fit_lips_with(
                &mut self.mouth_ws,
                &rgb,
                &self.image_points,
                layout,
                &self.params.lips,
            ) {
                crate::mouth::adjust_mouth(&mut self.image_points, &fit, layout, fit.quality);
                for i in layout.outer() {
                    self.confidence[i] = self.confidence[i].max(fit.quality);
                }
            }
        }
    }

    /// The model-based adjustment (sec. 2.3; sparse: sec. 3.4) of `image_points`,
    /// weighted by confidence; false when it could not be done.
    fn adjust_points(&mut self) -> bool {
        let n = self.reference.len();
        // A point at confidence 0 still counts a little: never all-zero weights.
        for i in 0..n {
            self.weights[i] = self.confidence[i].max(1e-3);
        }
        match (&self.model, &self.params.subset) {
            (Some(model), Some(subset)) => {
                // Sec. 3.4: e from the tracked points alone (joint least squares),
                // the others filled in.
                let observed: Vec<[f64; 2]> =
                    subset.iter().map(|&i| self.image_points[i]).collect();
                match model.fit_subset(
                    subset,
                    &observed,
                    &crate::model::sparse::SparseParams::default(),
                ) {
                    Ok(a) => {
                        self.adjustment = a;
                        true
                    }
                    Err(_) => false,
                }
            }
            (Some(model), None) => model
                .adjust_with(
                    &mut self.workspace,
                    &self.image_points,
                    &self.weights,
                    &self.params.adjust,
                    &mut self.adjustment,
                )
                .is_ok(),
            (None, _) => self
                .rigid
                .adjust_with(
                    &mut self.rigid_workspace,
                    &self.image_points,
                    &self.weights,
                    &self.params.adjust,
                    &mut self.adjustment,
                )
                .is_ok(),
        }
    }

    /// The points a frame reports: the model's reconstruction, or without a model
    /// the searched points with the rigid fit's rejects replaced.
    fn final_points(&self, adjusted: bool) -> Vec<[f64; 2]> {
        let n = self.reference.len();
        let mut final_points = self.image_points.clone();
        if adjusted {
            if self.model.is_some() {
                final_points.copy_from_slice(&self.adjustment.shape);
            } else {
                // Without an expression model the rigid fit cannot follow expressions,
                // so it only replaces the points it rejected (or that matched poorly).
                for i in 0..n {
                    if self.adjustment.point_weights[i] < 0.05 {
                        final_points[i] = self.adjustment.shape[i];
                    }
                }
            }
        }
        final_points
    }

    /// Blends each confident point's jet where it ended up into its adapting jet.
    fn adapt_jets(&mut self, pose: &crate::align::Similarity, final_points: &[[f64; 2]]) {
        let n = self.reference.len();
        let rate = self.params.adapt_rate;
        for i in 0..n {
            if self.confidence[i] < self.params.adapt_above as f64 {
                continue;
            }
            // The jet where the point ended up (after the model's correction).
            let q = pose.apply(final_points[i]);
            let jet = self.field.jet_at(q[0] as f32, q[1] as f32);
            let norm = jet.norm();
            if !(norm > 0.0) {
                continue;
            }
            let blended = match &self.adapted[i] {
                None => jet,
                Some((old, _)) => {
                    // Blend unit jets, so that contrast changes do not weigh in.
                    let (a, b) = (old.norm().max(1e-12), norm);
                    let mut out = *old;
                    for (o, (x, y)) in out.0.iter_mut().zip(old.0.iter().zip(jet.0.iter())) {
                        *o = x * ((1.0 - rate) / a) + y * (rate / b);
                    }
                    out
                }
            };
            let normed = blended.normalized();
            self.adapted[i] = Some((blended, normed));
        }
    }

    /// Overall confidence: the median point confidence, so that an occluded third
    /// of the face does not by itself say "lost"; and the median similarity.
    fn overall_confidence(&mut self) -> (f32, f32) {
        let n = self.reference.len();
        let tracked = |i: &usize| self.similarity[*i].is_finite();
        self.sort_buf.clear();
        self.sort_buf
            .extend((0..n).filter(tracked).map(|i| self.confidence[i] as f32));
        self.sort_buf.sort_by(|a, b| a.total_cmp(b));
        let confidence = self
            .sort_buf
            .get(self.sort_buf.len() / 2)
            .copied()
            .unwrap_or(0.0);
        self.sort_buf.clear();
        self.sort_buf
            .extend((0..n).filter(tracked).map(|i| self.similarity[i]));
        self.sort_buf.sort_by(|a, b| a.total_cmp(b));
        let median_similarity = self
            .sort_buf
            .get(self.sort_buf.len() / 2)
            .copied()
            .unwrap_or(0.0);
        (confidence, median_similarity)
    }
}

/// An expression's plausibility: 1 while its length in the model's σ (`‖e/σ‖`)
/// is within `span[0]`, 0 beyond `span[1]`, linear between.
pub(super) fn shape_confidence(e: &[f64], sigma: &[f64], [z0, z1]: [f64; 2]) -> f32 {
    let z = e
        .iter()
        .zip(sigma)
        .map(|(e, s)| if *s > 0.0 { (e / s).powi(2) } else { 0.0 })
        .sum::<f64>()
        .sqrt();
    ((z1 - z) / (z1 - z0).max(1e-9)).clamp(0.0, 1.0) as f32
}

/// Every point, in its search order, into `order`: the `anchors` that matched
/// best in the frame before first (their count is returned), then the rest (each
/// point goes through [`PointSearch::point`], which passes over the points a
/// subset leaves out). No anchors in sparse tracking (a few points, nothing for the
/// rest to gain), with too few points, or where the last frame's similarities are
/// not all known.
fn pick_anchors(similarity: &[f32], sparse: bool, anchors: usize, order: &mut Vec<usize>) -> usize {
    order.clear();
    order.extend(0..similarity.len());
    if sparse || anchors < 3 || order.len() < 3 * anchors {
        return 0;
    }
    if order.iter().any(|&i| !similarity[i].is_finite()) {
        return 0;
    }
    // Best first; ties by index, so the order is the same on every thread count.
    order.select_nth_unstable_by(anchors - 1, |&a, &b| {
        similarity[b].total_cmp(&similarity[a]).then(a.cmp(&b))
    });
    order[..anchors].sort_unstable();
    order[anchors..].sort_unstable();
    anchors
}

/// Most an anchor may sit off the fitted motion (RMS, normalised px), and most
/// the motion may turn (rad) or scale, for the other points to start where it
/// takes them: beyond, the anchors disagree (one slid off, or the face changed
/// more than it moved) and every point places the whole grid.
const ANCHOR_RESIDUAL: f64 = 1.5;
const ANCHOR_TURN: f64 = 0.15;
const ANCHOR_SCALE: f64 = 0.1;

/// The face's motion in the region since the last frame, fitted to where the
/// anchors went (weighted by how well they matched), when they agree on it.
fn anchored_motion(
    anchors: &[usize],
    track: &Track,
    pose: &Similarity,
    searched: &[[f64; 2]],
    similarity: &[f32],
    buf: &mut MotionBuf,
) -> Option<Similarity> {
    buf.from.clear();
    buf.to.clear();
    buf.weights.clear();
    for &i in anchors {
        buf.from.push(pose.apply(track.points[i]));
        buf.to.push(searched[i]);
        buf.weights.push((similarity[i] as f64).max(0.0));
    }
    let m = align_weighted(&buf.from, &buf.to, &buf.weights).ok()?;
    let (mut sw, mut sr) = (0.0, 0.0);
    for ((f, t), w) in buf.from.iter().zip(&buf.to).zip(&buf.weights) {
        let q = m.apply(*f);
        sw += w;
        sr += w * ((q[0] - t[0]).powi(2) + (q[1] - t[1]).powi(2));
    }
    let residual = (sr / sw).sqrt();
    let good = residual <= ANCHOR_RESIDUAL
        && m.rotation().abs() <= ANCHOR_TURN
        && (m.scale() - 1.0).abs() <= ANCHOR_SCALE;
    good.then_some(m)
}

/// The anchors' buffers for [`anchored_motion`].
#[derive(Default)]
pub(super) struct MotionBuf {
    from: Vec<[f64; 2]>,
    to: Vec<[f64; 2]>,
    weights: Vec<f64>,
}

/// Searches the points `which` in one share per buffer set of `work`: every thread takes the next few
/// points until none are left (the searches differ in length), keeping what it
/// found in its own buffers; one thread takes them all, in order. With `late`, one
/// more thread joins in its buffers once its flag is set (the helper that made the
/// next frame's jets) and enough points are left to share. Returns the jets
/// evaluated.
fn search_each(
    points: &PointSearch<'_>,
    which: &[usize],
    workers: &crate::workers::Workers,
    work: &[Mutex<PointWork>],
    late: Option<(&Door, &Mutex<PointWork>)>,
) -> usize {
    let tasks = work.len();
    let next = AtomicUsize::new(0);
    let n = which.len();
    // Every buffer is cleared, a late one that is not joined included: gather reads them all.
    for w in work.iter().chain(late.map(|(_, w)| w)) {
        let mut w = w.lock().expect("search buffers");
        w.found.clear();
        w.evaluations = 0;
    }
    // The next few points into `w`, false when none are left.
    let take = |w: &mut PointWork| {
        let first = next.fetch_add(POINTS_PER_TAKE, Ordering::Relaxed);
        for &i in which
            .get(first..(first + POINTS_PER_TAKE).min(n))
            .unwrap_or_default()
        {
            let (p, sim, evals) = points.point(i, w);
            w.found.push((i, p, sim));
            w.evaluations += evals;
        }
        first < n
    };
    workers.each(0..tasks, |k, _| {
        // Thread k alone takes buffers k: the lock is never contended.
        let mut guard = work[k].lock().expect("search buffers");
        let w = &mut *guard;
        let Some((door, late)) = late.filter(|_| k == 0) else {
            while take(w) {}
            return;
        };
        // Whoever comes by takes the rest beside this thread (one at a time: a
        // second finds the buffers taken).
        let share = || {
            if let Ok(mut l) = late.try_lock() {
                while take(&mut l) {}
            }
        };
        door.offering(&share, || while take(w) {});
    });
    work.iter()
        .chain(late.map(|(_, w)| w))
        .map(|w| w.lock().expect("search buffers").evaluations)
        .sum()
}

/// What the tasks' searches found, into the per-point buffers. Only the buffers
/// [`search_each`] was given (it clears them all): the others hold an older frame's.
fn gather<'a>(
    work: impl IntoIterator<Item = &'a Mutex<PointWork>>,
    searched: &mut [[f64; 2]],
    similarity: &mut [f32],
) {
    for w in work {
        let w = w.lock().expect("search buffers");
        for &(i, p, sim) in &w.found {
            (searched[i], similarity[i]) = (p, sim);
        }
    }
}

/// What a pass's first stages took, for its result.
#[derive(Clone, Copy)]
struct PassTimes {
    /// Warp and jets, ms: this thread's, or the helper's where made ahead.
    warp_jets_ms: (f64, f64),
    ahead: bool,
    /// When the search began.
    t2: Instant,
}

/// What the points' searches of a frame read: the field, the bunches, the track.
struct PointSearch<'a> {
    track: &'a Track,
    /// The pose the field's region was cut with.
    pose: Similarity,
    params: &'a TrackerParams,
    gabor: &'a GaborParams,
    reference: &'a Reference,
    grid: &'a RetinotopicGrid,
    field: &'a JetField,
    adapted: &'a [Option<(Jet, NormJet)>],
    bunch_lanes: &'a [Vec<JetLanes>],
    bounds: Bounds,
    /// The face's motion since the last frame, from the anchors: a point starts
    /// where it takes it.
    motion: Option<Similarity>,
    /// Grid offsets of the first placement.
    first: usize,
    /// Every how many frames a point places the whole grid anyway, and this
    /// frame's count: point `i` does where `(i + count) % every == 0`.
    rim: (usize, u64),
}

/// One thread's buffers for the points' searches.
pub(super) struct PointWork {
    scratch: SearchScratch,
    /// One point's search targets: its bunch and, when there is one, its adapting jet.
    targets: Vec<JetLanes>,
    /// The points this thread searched (index, position, similarity) and the
    /// jets it evaluated.
    found: Vec<(usize, [f64; 2], f32)>,
    evaluations: usize,
}

/// Points a thread of the parallel search takes at a time: a point's search is
/// about 10 µs, taking one a few nanoseconds.
const POINTS_PER_TAKE: usize = 2;

impl PointWork {
    pub(super) fn per_thread(threads: usize) -> Vec<Mutex<PointWork>> {
        (0..threads.max(1))
            .map(|_| {
                Mutex::new(PointWork {
                    scratch: SearchScratch::new(),
                    targets: Vec::new(),
                    found: Vec::with_capacity(128),
                    evaluations: 0,
                })
            })
            .collect()
    }
}

impl PointSearch<'_> {
    /// One point's search: where it ends, the enrolled jets' similarity there,
    /// and the jets evaluated.
    fn point(&self, i: usize, work: &mut PointWork) -> ([f64; 2], f32, usize) {
        let PointWork {
            scratch, targets, ..
        } = work;
        let t = self;
        let mut start = t.pose.apply(t.track.points[i]);
        if let Some(m) = &t.motion {
            start = m.apply(start);
        }
        if let Some(subset) = &t.params.subset {
            if !subset.contains(&i) {
                // Not tracked: the model fills it in below.
                return (start, f32::NAN, 0);
            }
        }
        let (reference, field) = (t.reference, t.field);
        let adapted = t.adapted[i].as_ref();
        // The best of the bunch and the adapting jet, in one fused evaluation.
        targets.clear();
        targets.extend_from_slice(&t.bunch_lanes[i]);
        if let Some((_, a)) = adapted {
            targets.push(JetLanes::from_norm(a));
        }
        let targets = &**targets;
        let score = |p: [f32; 2]| -> f32 { field.best_similarity(p[0], p[1], targets) };
        let found = saccadic_search_placing(
            scratch,
            [start[0] as f32, start[1] as f32],
            t.grid,
            &t.params.search,
            t.bounds,
            if (i as u64)
                .wrapping_add(t.rim.1)
                .is_multiple_of(t.rim.0 as u64)
            {
                t.grid.len()
            } else {
                t.first
            },
            score,
        );
        let mut p = [found.position[0] as f64, found.position[1] as f64];
        let mut s = found.score;
        // The jet at `p` and the enrolled jets' similarity there, once the sub-pixel
        // step has taken them (the confidence below needs both).
        let mut at_p = None;
        if t.params.subpixel && s.is_finite() {
            let observed = field.jet_at(p[0] as f32, p[1] as f32);
            let normed = observed.normalized();
            let (sr, v) = reference.similarity(i, &normed);
            let target = match adapted {
                Some((raw, a)) if a.dot(&normed) > sr => raw,
                _ => &reference.raw[i][v],
            };
            let (dx, dy) = displacement(target, &observed, t.gabor);
            let step = (dx as f64).hypot(dy as f64);
            let mut moved = false;
            if step.is_finite() && step <= t.params.max_subpixel_step {
                let q = [p[0] + dx as f64, p[1] + dy as f64];
                // The jet there once: for the score and, if it moves there, below.
                let (lanes, s2) =
                    field.lanes_and_best_similarity(q[0] as f32, q[1] as f32, targets);
                if s2 >= s - 0.01 {
                    p = q;
                    s = s.max(s2);
                    moved = true;
                    let observed = lanes.to_jet();
                    let sim = reference.similarity(i, &observed.normalized()).0;
                    at_p = Some((observed, sim));
                }
            }
            if !moved {
                at_p = Some((observed, sr));
            }
        }
        // Confidence comes from the enrolled jets alone: the adapting jet helps
        // the search find the point, but if it drifted with the point, the
        // enrolled similarity says so (and a re-check can recover the face).
        // A jet with next to no energy there (a plain frame, a flat cover over the
        // face) is rounding noise, whose similarity the search maximised: up to 0.5
        // on a blank frame, enough to pass for a face. It matches nothing.
        let enrolled = if s.is_finite() {
            let (observed, sim) = at_p.unwrap_or_else(|| {
                let observed = field.jet_at(p[0] as f32, p[1] as f32);
                (observed, reference.similarity(i, &observed.normalized()).0)
            });
            if observed.norm() >= NO_SIGNAL * reference.raw[i][0].norm() {
                sim
            } else {
                0.0
            }
        } else {
            0.0
        };
        let similarity = if enrolled.is_finite() { enrolled } else { 0.0 };
        (p, similarity, found.evaluations)
    }
}

#[cfg(test)]
mod tests {
    use super::{anchored_motion, pick_anchors, shape_confidence, MotionBuf, Track};
    use crate::align::Similarity;

    #[test]
    fn the_anchors_are_the_best_matches_first_and_none_without_a_last_frame() {
        let sim: Vec<f32> = (0..30).map(|i| ((i * 7) % 30) as f32 / 30.0).collect();
        let mut order = vec![];
        assert_eq!(pick_anchors(&sim, false, 4, &mut order), 4);
        let mut best: Vec<usize> = (0..30).collect();
        best.sort_by(|&a, &b| sim[b].total_cmp(&sim[a]));
        let mut want = best[..4].to_vec();
        want.sort();
        assert_eq!(&order[..4], &want[..]);
        let mut rest = order[4..].to_vec();
        rest.sort();
        assert_eq!(rest.len(), 26);
        assert!(rest.iter().all(|i| !want.contains(i)));
        // A similarity not known, sparse tracking, too few points, or anchors
        // off: every point the same way, and every point in the order.
        let mut unknown = sim.clone();
        unknown[3] = f32::NAN;
        let all: Vec<usize> = (0..30).collect();
        assert_eq!(pick_anchors(&unknown, false, 4, &mut order), 0);
        assert_eq!(order, all);
        assert_eq!(pick_anchors(&sim, true, 4, &mut order), 0);
        assert_eq!(order, all);
        assert_eq!(pick_anchors(&sim[..11], false, 4, &mut order), 0);
        assert_eq!(pick_anchors(&sim, false, 0, &mut order), 0);
        assert_eq!(order, all);
    }

    #[test]
    fn the_anchors_motion_is_fitted_and_refused_where_they_disagree() {
        let points: Vec<[f64; 2]> = (0..10)
            .map(|i| [60.0 + 9.0 * (i % 4) as f64, 50.0 + 13.0 * (i / 4) as f64])
            .collect();
        let track = Track {
            points: points.clone(),
            pose: Similarity::IDENTITY,
        };
        let moved = Similarity::from_params(1.03, 0.05, 4.0, -3.0);
        let mut searched: Vec<[f64; 2]> = points.iter().map(|&p| moved.apply(p)).collect();
        let sim = vec![0.9f32; 10];
        let anchors = [0, 2, 5, 7, 9];
        let mut buf = MotionBuf::default();
        let id = Similarity::IDENTITY;
        let m = anchored_motion(&anchors, &track, &id, &searched, &sim, &mut buf).unwrap();
        for p in &points {
            let (a, b) = (m.apply(*p), moved.apply(*p));
            assert!((a[0] - b[0]).abs() < 1e-9 && (a[1] - b[1]).abs() < 1e-9);
        }
        // One anchor 6 px off: the others no longer agree on a motion.
        searched[5][0] += 6.0;
        assert!(anchored_motion(&anchors, &track, &id, &searched, &sim, &mut buf).is_none());
        // … unless it matched at nothing, which leaves it no weight.
        let mut weak = sim.clone();
        weak[5] = 0.0;
        assert!(anchored_motion(&anchors, &track, &id, &searched, &weak, &mut buf).is_some());
        // A turn beyond what a frame gives.
        let turned = Similarity::from_params(1.0, 0.3, 0.0, 0.0);
        let far: Vec<[f64; 2]> = points.iter().map(|&p| turned.apply(p)).collect();
        assert!(anchored_motion(&anchors, &track, &id, &far, &sim, &mut buf).is_none());
    }

    #[test]
    fn a_shape_is_sure_within_the_span_unsure_halfway_and_not_beyond() {
        let sigma = [2.0, 1.0, 0.5];
        let span = [3.5, 4.5];
        assert_eq!(shape_confidence(&[0.0; 3], &sigma, span), 1.0);
        // ‖e/σ‖ = 3.5: the edge of sure.
        assert_eq!(shape_confidence(&[7.0, 0.0, 0.0], &sigma, span), 1.0);
        // ‖e/σ‖ = 4 (3² + 2² + √3² = 16): halfway.
        let half = shape_confidence(&[6.0, 2.0, 3.0f64.sqrt() * 0.5], &sigma, span);
        assert!((half - 0.5).abs() < 1e-6, "{half}");
        assert_eq!(shape_confidence(&[0.0, 0.0, 3.0], &sigma, span), 0.0);
        // A mode of σ 0 says nothing.
        assert_eq!(shape_confidence(&[5.0], &[0.0], span), 1.0);
    }
}
