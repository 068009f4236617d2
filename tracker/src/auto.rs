//! Anyone, out of the box: the paper's tracker in front of a person-independent
//! fit, which finds a face it has never seen, enrolls the person from frames it
//! trusts, and keeps the jets honest.
//!
//! ```text
//!   no enrollment yet ──► detect + fit every frame (face mesh → scheme points)
//!          │ a trusted frame (frontal, neutral, sure fit)
//!          ▼
//!   the person's own jets (the paper's tracker) every frame
//!          │ every `verify_every` frames, and whenever the jets are unsure:
//!          ▼ the fit where the jets say the face is
//!   agrees → go on (and maybe learn another view) · disagrees → re-place the jets
//!   no face there → detect; nothing → lost
//! ```
//!
//! The fit is MediaPipe's face detector and Face Mesh run through ONNX
//! ([`crate::face`]); the paper's tracker is what runs on every frame once the
//! person is enrolled. A given enrollment skips the learning, not the verification.

use std::time::Instant;

use mimic_formats::Scheme;

use crate::align::{align_weighted, Similarity};
use crate::face::blazeface::Detection;
use crate::face::finder::{FaceFinder, FaceFit, FacePick};
use crate::face::mesh::Roi;
use crate::gabor::GaborParams;
use crate::image::GrayImage;
use crate::jet::Jet;
use crate::model::ExpressionModel;
use crate::pipeline::{
    canonical_pose, enroll_jets, FrameResult, FrameView, Reference, Tracker, TrackerError,
    TrackerParams,
};

/// Where a verification's fit starts.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum VerifyFrom {
    /// A fresh detection near where the fit last saw the face, as a fit of a
    /// still starts (the map's refinement learnt from such fits); the last
    /// fit's region where the detector finds no face there.
    Detection,
    /// The region of the last fit (independent of the jets).
    LastFit,
    /// The last fit's region moved as the jets moved since.
    Jets,
}

/// How the automatic front end decides.
#[derive(Clone, Debug)]
pub struct AutoParams {
    /// Which face to follow when a frame holds several (kept while it stays).
    pub pick: FacePick,
    /// The fit's face-presence probability below which there is no face.
    pub min_presence: f32,
    /// Verify the jets against the fit at most this many frames apart: right after
    /// a correction every frame, then twice as far apart after each agreement.
    pub verify_every: u64,
    /// Jets unverified for fewer than this many frames since a correction are
    /// on probation: their confidence is capped below 0.5.
    pub trusted_interval: u64,
    /// Jets and fit disagreeing by more than this move the jets onto the fit
    /// (keeping what they adapted).
    pub relocate: f64,
    /// …and at once when the jets' confidence falls below this.
    pub verify_below: f32,
    /// A correction whose disagreement exceeds `relocate` by this much is reported
    /// unsure (confidence 0.5 × presence; 0 at twice as far): jets and fit that far
    /// apart mean one of them is well off, and the fit is not always the right one.
    pub unsure_beyond: f64,
    /// After the jets drifted (a correction by more than `drift`), every answer
    /// stays unsure (confidence < 0.5) until jets and fit have agreed this many
    /// times in a row: jets and fit that keep disagreeing mean the face is hard
    /// for both, and the fit that corrects them, or agrees with them once
    /// between two corrections, is then itself often off.
    pub sure_after_agreements: u32,
    /// Where a verification's fit starts.
    pub verify_from: VerifyFrom,
    /// Face-mesh passes of a verification from a region (each re-crops from the
    /// last); a fit from a detection takes the finder's own.
    pub verify_passes: usize,
    /// Jets and fit disagreeing by more than this (mean point distance over the
    /// eye-corner distance) means the jets drifted: they are re-placed at the fit.
    pub drift: f64,
    /// Weight of a verification in the running offset between where the jets put
    /// each point and where the fit does (face-normalised frame), learnt where the
    /// two agree (within `relocate`); the answer of every jets frame the fit does
    /// not check is corrected by it. 0: off. The enrolled points carry a few
    /// frames' fit error; the fit's mean over many frames carries less. Only the
    /// answer moves: the jets, and every check of them, stay their own, so the
    /// honesty is the jets' own.
    pub offset_rate: f64,
    /// Where the fit verified the jets and agrees with them, the frame's points move
    /// this far from the jets' towards the fit's (0: the jets', 1: the fit's); the
    /// jets go on from their own. On held-out people the fit is the closer of the
    /// two to the reference on such frames (`tracker bench --only people`, the
    /// `jets_nme`/`fit_nme` columns: medians 0.0320/0.0268 on franck, and the fit's
    /// lower on 18 of 21 clips). Not with a given enrollment: clicked points are
    /// usually closer than the fit.
    pub answer_with_fit: f64,
    /// Learn the person's views from frames the fit is sure of.
    pub learn: bool,
    /// The jets come from the person's own enrollment (clicked points, usually
    /// more accurate than the fit): the fit corrects them only where they are
    /// unsure themselves (their confidence < 0.5) or lost.
    pub trust_jets: bool,
    /// At most this many views.
    pub max_views: usize,
    /// Frames between two learnt views.
    pub view_spacing: u64,
    /// What a frame needs to become a view: fit presence, eye-corner distance (px),
    /// head turn and nod (degrees, from the mesh's depth), mouth opening (over the
    /// eye distance).
    pub view_presence: f32,
    pub view_min_eye_px: f64,
    pub view_max_yaw: f64,
    pub view_max_pitch: f64,
    pub view_max_mouth: f64,
    /// After this many frames with a face but no view, the first view may be
    /// turned up to twice the limits (someone who never looks straight on).
    pub relax_after: u64,
}

impl Default for AutoParams {
    fn default() -> Self {
        AutoParams {
            pick: FacePick::Largest,
            min_presence: 0.5,
            verify_every: 10,
            trusted_interval: 4,
            relocate: 0.03,
            verify_below: 0.95,
            // Unsure from 0.04 apart, half the 0.08 at which a frame counts as
            // failed: one of two answers that far apart is likely off by more than
            // the pair's usual spread (0.015 before: flagged 8 of happyenglish's 10
            // off frames and let 1 of hamilton's 28 sure frames be off; 0.01: 9 of
            // 10 and 0 of 28, at 7.6% → 10.0% of the good frames called unsure).
            unsure_beyond: 0.01,
            // 2 (`mimic-bench --only people`, the same tracks): off frames flagged
            // 33 -> 35 of 36, hamilton's sure frames off 2 of 24 -> 0, at 9.5% ->
            // 11.3% of the good frames called unsure; 1 leaves hamilton's 2 (a
            // replay of the bench's tracks).
            sure_after_agreements: 2,
            verify_from: VerifyFrom::Detection,
            verify_passes: 2,
            drift: 0.06,
            // One rate run (0.1; 0.3 did worse before the refinement), `mimic-bench
            // --only people`: franck's late mean 0.0285 -> 0.0247, andrew's
            // 0.0376 -> 0.0350, the 19 people clips' mean 0.0289 -> 0.0288 (late
            // means higher on 9 of 20 clips, by at most 0.0016), honesty unchanged
            // by construction.
            offset_rate: 0.1,
            answer_with_fit: 1.0,
            learn: true,
            trust_jets: false,
            max_views: 5,
            view_spacing: 15,
            view_presence: 0.9,
            view_min_eye_px: 24.0,
            view_max_yaw: 12.0,
            view_max_pitch: 15.0,
            view_max_mouth: 0.08,
            relax_after: 75,
        }
    }
}

/// One learnt view: the person's jets at the fitted points of one frame.
#[derive(Clone, Debug)]
pub struct View {
    pub jets: Vec<Jet>,
    pub points: Vec<[f64; 2]>,
    pub image_size: [u32; 2],
    /// Source pixels per pixel of the image the jets were computed on.
    pub jet_scale: f64,
    pub frame: u64,
}

/// Where a frame's points came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// No face.
    Lost,
    /// The person-independent fit (not enrolled yet, or the jets were re-placed).
    Fitted,
    /// The person's jets.
    Tracked,
}

/// A frame's result with what the front end did.
#[derive(Clone, Debug)]
pub struct AutoResult {
    pub frame: FrameResult,
    pub mode: Mode,
    /// The fit checked the jets in this frame.
    pub verified: bool,
    /// The jets disagreed with the fit and were re-placed.
    pub corrected: bool,
    /// Views enrolled so far.
    pub views: usize,
    /// Where verified: how far the jets were from the fit (mean point distance over
    /// the eye-corner distance).
    pub disagreement: Option<f64>,
    /// Where the jets ran: their own confidence, before the fit's verdict.
    pub jets_confidence: Option<f32>,
    /// Where the fit checked the jets: both answers, before either was taken.
    pub checked: Option<Check>,
}

/// The two answers of a frame where the fit checked the jets (for diagnostics and
/// the benchmark: which of the two was closer).
#[derive(Clone, Debug)]
pub struct Check {
    pub jets: Vec<[f64; 2]>,
    pub fit: Vec<[f64; 2]>,
}

/// Yaw and pitch of a face mesh, degrees: the normal of the plane through the
/// eye corners, forehead and chin, from the mesh's depth.
pub fn mesh_angles(v: &[[f64; 3]]) -> (f64, f64) {
    let sub = |a: [f64; 3], b: [f64; 3]| [a[0] - b[0], a[1] - b[1], a[2] - b[2]];
    let x = sub(v[263], v[33]);
    let y = sub(v[152], v[10]);
    let n = [
        x[1] * y[2] - x[2] * y[1],
        x[2] * y[0] - x[0] * y[2],
        x[0] * y[1] - x[1] * y[0],
    ];
    let nz = n[2].abs().max(1e-12);
    (n[0].atan2(nz).to_degrees(), n[1].atan2(nz).to_degrees())
}

/// The front end: a face finder, optionally the person's tracker, and what it learnt.
pub struct AutoTracker {
    finder: FaceFinder,
    scheme: Scheme,
    params: TrackerParams,
    gabor: GaborParams,
    pub auto: AutoParams,
    model: Option<ExpressionModel>,
    tracker: Option<Tracker>,
    views: Vec<View>,
    /// The last fit and its points in the scheme.
    last_fit: Option<(FaceFit, Vec<[f64; 2]>)>,
    frame_index: u64,
    since_verify: u64,
    /// Frames between verifications now (see `AutoParams::verify_every`).
    interval: u64,
    /// Verifications where jets and fit agreed since the jets last drifted
    /// (see `AutoParams::sure_after_agreements`).
    agreed_since_drift: u32,
    frames_with_face: u64,
    eyes: (usize, usize),
    /// Points to start from on the next frame (`init`).
    pending_init: Option<Vec<[f64; 2]>>,
    /// Per point, the running fit − jets offset in the jets' region frame.
    offsets: Vec<[f64; 2]>,
    /// The jets' threads (`set_threads`), handed to every tracker it makes.
    workers: crate::workers::Workers,
}

impl AutoTracker {
    /// `enrollment`: a person's reference (their own, or one given by the user);
    /// without one, the person is learnt from the video. The scheme must have
    /// iBUG-68 correspondences and outer eye corners.
    pub fn new(
        finder: FaceFinder,
        scheme: Scheme,
        model: Option<ExpressionModel>,
        mut params: TrackerParams,
        gabor: GaborParams,
        enrollment: Option<Reference>,
    ) -> Result<AutoTracker, TrackerError> {
        let eyes = crate::metrics::eye_corners(&scheme).ok_or_else(|| {
            TrackerError(format!(
                "scheme '{}' names no outer eye corners (eye_r_outer, eye_l_outer)",
                scheme.name
            ))
        })?;
        if let Some(i) = scheme.points.iter().position(|p| p.ibug68.is_none()) {
            return Err(TrackerError(format!(
                "scheme '{}': point '{}' has no iBUG-68 correspondence, so the fit cannot place it",
                scheme.name, scheme.points[i].name
            )));
        }
        if let Some(m) = &model {
            if m.n() != scheme.len() {
                return Err(TrackerError(format!(
                    "the expression model has {} points and scheme '{}' {}",
                    m.n(),
                    scheme.name,
                    scheme.len()
                )));
            }
        }
        // The fit finds and re-finds the face: the jets' own detector stays idle.
        params.recheck_below = f32::NEG_INFINITY;
        if enrollment.is_none() {
            // Learnt from the video: the fit's frames come before any enrollment,
            // so e is measured from the model's mean throughout (one origin for the
            // whole track; on held-out people it tracks as well: mean NME 0.0369
            // kept vs 0.0372 re-centred over eight clips).
            params.recentre_model = false;
        }
        let mut auto = AutoTracker {
            finder,
            scheme,
            params,
            gabor,
            auto: AutoParams::default(),
            model,
            tracker: None,
            views: vec![],
            last_fit: None,
            frame_index: 0,
            since_verify: 0,
            interval: 1,
            agreed_since_drift: u32::MAX,
            frames_with_face: 0,
            eyes,
            pending_init: None,
            offsets: vec![],
            workers: Default::default(),
        };
        if let Some(reference) = enrollment {
            // The person's own enrollment (clicked points) can be more accurate than
            // the fit: the fit only corrects jets that are clearly off.
            auto.auto.learn = false;
            auto.auto.relocate = 0.06;
            auto.auto.drift = 0.08;
            auto.auto.trust_jets = true;
            auto.auto.answer_with_fit = 0.0;
            auto.auto.offset_rate = 0.0;
            auto.tracker = Some(auto.make_tracker(reference)?);
        }
        Ok(auto)
    }

    pub fn scheme(&self) -> &Scheme {
        &self.scheme
    }

    /// The views learnt so far (empty with a given enrollment).
    pub fn views(&self) -> &[View] {
        &self.views
    }

    /// The person's tracker, once there is one.
    pub fn tracker(&self) -> Option<&Tracker> {
        self.tracker.as_ref()
    }

    pub fn finder(&self) -> &FaceFinder {
        &self.finder
    }

    /// The expression model the results' `e` are in (re-centred on the person
    /// once enrolled).
    pub fn model(&self) -> Option<&ExpressionModel> {
        match &self.tracker {
            Some(t) => t.model(),
            None => self.model.as_ref(),
        }
    }

    /// Starts from known points on the next frame (`--init`): not enrolled yet,
    /// that frame becomes the first view at these points.
    pub fn init(&mut self, points: &[[f64; 2]]) -> Result<(), TrackerError> {
        if points.len() != self.scheme.len()
            || points
                .iter()
                .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return Err(TrackerError(format!(
                "{} initial points given, scheme '{}' has {}",
                points.len(),
                self.scheme.name,
                self.scheme.len()
            )));
        }
        self.pending_init = Some(points.to_vec());
        Ok(())
    }

    /// Forgets the face (not the person): the next frame starts with a detection.
    pub fn reset(&mut self) {
        self.last_fit = None;
        if let Some(t) = self.tracker.as_mut() {
            t.reset();
        }
    }

    fn make_tracker(&self, reference: Reference) -> Result<Tracker, TrackerError> {
        let mut t = Tracker::new(
            reference,
            self.model.clone(),
            self.params.clone(),
            self.gabor,
        )?;
        t.set_scheme(&self.scheme);
        t.set_workers(self.workers.clone());
        Ok(t)
    }

    /// Tracks with the jets on `threads` threads (see [`Tracker::set_threads`]);
    /// the fit runs on the calling thread.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), TrackerError> {
        self.workers = crate::workers::Workers::new(threads).map_err(TrackerError)?;
        if let Some(t) = self.tracker.as_mut() {
            t.set_workers(self.workers.clone());
        }
        Ok(())
    }

    /// Tracks one frame.
    pub fn track_view(&mut self, frame: FrameView) -> AutoResult {
        self.track_view_ahead(frame, None)
    }

    /// [`track_view`](Self::track_view), the jets making `next`'s (the next call's
    /// frame) beside this one's search where they track this frame
    /// ([`Tracker::track_view_ahead`]).
    pub fn track_view_ahead(&mut self, frame: FrameView, next: Option<FrameView>) -> AutoResult {
        self.frame_index += 1;
        if let Some(points) = self.pending_init.take() {
            if self.tracker.is_none() {
                self.learn_view(&frame, &points);
            }
            if let Some(t) = self.tracker.as_mut() {
                let _ = t.init(&points);
                // Trusted as given: verified only at the usual interval.
                self.interval = self.auto.verify_every;
                self.since_verify = 0;
            }
        }
        let jets_on = self.tracker.as_ref().is_some_and(|t| t.has_face());
        let out = if jets_on {
            self.track_jets(&frame, next)
        } else {
            // The next call's frame may go to the jets: nothing made ahead is for it.
            if let Some(t) = self.tracker.as_mut() {
                t.forget_ahead();
            }
            self.track_fit(&frame)
        };
        if out.mode != Mode::Lost {
            self.frames_with_face += 1;
        }
        out
    }

    /// Not following the face with jets: fit it (from the last fit's region, or a
    /// detection), learn a view if the frame is good, and start the jets.
    fn track_fit(&mut self, frame: &FrameView) -> AutoResult {
        let t = Instant::now();
        let from = self
            .last_fit
            .as_ref()
            .map(|(f, _)| Roi::from_vertices(&f.mesh.vertices));
        let fit = self.fit(frame, from, 1, false);
        let fit_ms = t.elapsed().as_secs_f64() * 1e3;
        let Some((fit, points)) = fit else {
            self.last_fit = None;
            return self.lost(fit_ms);
        };
        self.last_fit = Some((fit.clone(), points.clone()));
        if self.auto.learn {
            self.maybe_learn(frame, &fit, &points);
        }
        let mut r = self.fit_result(&fit, &points);
        r.times.fit_ms = fit_ms;
        if let Some(t) = self.tracker.as_mut() {
            // Enrolled: the jets take over from the next frame on.
            let _ = t.init(&points);
            self.since_verify = 0;
            self.interval = 1;
            self.agreed_since_drift = u32::MAX;
        }
        self.answer(r, Mode::Fitted)
    }

    /// Following the face with the person's jets, checked by the fit now and then.
    fn track_jets(&mut self, frame: &FrameView, next: Option<FrameView>) -> AutoResult {
        let n = self.scheme.len();
        if self.offsets.len() != n {
            self.offsets = vec![[0.0; 2]; n];
        }
        let tracker = self.tracker.as_mut().expect("jets_on");
        let mut r = tracker.track_view_ahead(*frame, next);
        let jets_confidence = Some(r.confidence);
        let raw = r.points.clone();
        self.since_verify += 1;
        let due = self.since_verify >= self.interval;
        if r.success && r.confidence >= self.auto.verify_below && !due {
            // The answer: where the person's points are, the jets' corrected by
            // the running offset to the fit (every decision below is the jets' own).
            if self.auto.offset_rate > 0.0 {
                let inv = r.pose.inverse();
                for (p, o) in r.points.iter_mut().zip(&self.offsets) {
                    let q = r.pose.apply(*p);
                    *p = inv.apply([q[0] + o[0], q[1] + o[1]]);
                }
                // e and the pose of the points answered, as on the fit's frames:
                // otherwise e would step by the offset at every check.
                self.e_and_pose_from_points(&mut r);
            }
            if self.interval < self.auto.trusted_interval {
                // On probation since the last correction: not sure yet.
                r.confidence = r.confidence.min(0.45);
            }
            return AutoResult {
                jets_confidence,
                ..self.answer(r, Mode::Tracked)
            };
        }
        self.since_verify = 0;
        let t = Instant::now();
        // The fit looks where it last saw the face, not where the jets say it is:
        // started from the jets' points, a fit would partly follow jets that
        // drifted and confirm them. (Two passes: the second re-centres on the face.)
        let roi = self.verify_roi(&r.points);
        let detect_first = self.auto.verify_from == VerifyFrom::Detection;
        let fit = self.fit(frame, roi, self.auto.verify_passes, detect_first);
        let fit_ms = t.elapsed().as_secs_f64() * 1e3;
        let tracker = self.tracker.as_mut().expect("jets_on");
        let Some((fit, points)) = fit else {
            if self.auto.trust_jets && r.success && r.confidence >= 0.5 {
                // The person's own jets are sure and the fit sees no face (poor
                // light, a turned head): the jets stand.
                r.times.fit_ms += fit_ms;
                return AutoResult {
                    verified: true,
                    jets_confidence,
                    ..self.answer(r, Mode::Tracked)
                };
            }
            tracker.reset();
            self.last_fit = None;
            let mut lost = self.lost(fit_ms);
            lost.verified = true;
            lost.jets_confidence = jets_confidence;
            lost.frame.times.add(&r.times);
            return lost;
        };
        let d = crate::metrics::nme(&r.points, &points, &(0..n).collect::<Vec<_>>(), self.eyes);
        self.last_fit = Some((fit.clone(), points.clone()));
        if r.success && d <= self.auto.relocate && self.auto.offset_rate > 0.0 {
            self.follow_offsets(&r.pose, &points, &raw);
        }
        let jets_sure = r.success && r.confidence >= 0.5;
        let disagree = d.is_nan() || d > self.auto.relocate;
        let checked = Some(Check {
            jets: r.points.clone(),
            fit: points.clone(),
        });
        if !r.success || (disagree && !(self.auto.trust_jets && jets_sure)) {
            let mut out = self.correct_by_fit(frame, r, &fit, &points, d, fit_ms);
            out.checked = checked;
            return out;
        }
        r.times.fit_ms += fit_ms;
        self.interval = (self.interval * 2).min(self.auto.verify_every);
        if !disagree {
            self.count_check(true, false);
            // The fit agrees: a sure answer, whatever the jets' own level says,
            // unless they are still on probation after a drift.
            r.confidence = r.confidence.max(fit.mesh.presence);
            if self.on_probation() {
                r.confidence = r.confidence.min(0.45);
            }
            self.blend_towards_fit(&mut r, &points);
        }
        if self.auto.learn {
            self.maybe_learn(frame, &fit, &points);
        }
        AutoResult {
            verified: true,
            disagreement: Some(d),
            jets_confidence,
            checked,
            ..self.answer(r, Mode::Tracked)
        }
    }

    /// How sure a correction by the fit (of face presence `presence`, `d` from the
    /// jets) is: less the more the two disagree, and unsure while the jets are on
    /// probation after a drift (`sure_after_agreements`).
    fn correction_confidence(&self, presence: f32, d: f64) -> f32 {
        let excess = (d - self.auto.relocate).max(0.0) / self.auto.unsure_beyond.max(1e-9);
        let c = presence * (1.0 - 0.5 * excess as f32).clamp(0.0, 1.0);
        if self.on_probation() {
            c.min(0.45)
        } else {
            c
        }
    }

    /// Whether the jets are on probation after a drift: jets and fit have not
    /// yet agreed `sure_after_agreements` times in a row since.
    fn on_probation(&self) -> bool {
        self.agreed_since_drift < self.auto.sure_after_agreements
    }

    /// A verification counted towards the end of a probation: an agreement adds
    /// one; a drift, or any correction while on probation, starts it over.
    fn count_check(&mut self, agreed: bool, drifted: bool) {
        if agreed {
            self.agreed_since_drift = self.agreed_since_drift.saturating_add(1);
        } else if drifted || self.on_probation() {
            self.agreed_since_drift = 0;
        }
    }

    /// This frame's points `answer_with_fit` of the way from the jets' to the fit's
    /// (the jets themselves go on from their own), and e and the pose from them.
    fn blend_towards_fit(&self, r: &mut FrameResult, fit_points: &[[f64; 2]]) {
        let a = self.auto.answer_with_fit;
        if a <= 0.0 {
            return;
        }
        for (p, f) in r.points.iter_mut().zip(fit_points) {
            p[0] += a * (f[0] - p[0]);
            p[1] += a * (f[1] - p[1]);
        }
        self.e_and_pose_from_points(r);
    }

    /// Where the fit looks to verify the jets: where it last saw the face, not
    /// where the jets say it is (`verify_from`).
    fn verify_roi(&self, jets_points: &[[f64; 2]]) -> Option<Roi> {
        match self.auto.verify_from {
            VerifyFrom::Detection | VerifyFrom::LastFit => self
                .last_fit
                .as_ref()
                .map(|(f, _)| Roi::from_vertices(&f.mesh.vertices)),
            VerifyFrom::Jets => self
                .last_fit
                .as_ref()
                .and_then(|(f, p)| moved_roi(&f.mesh.roi, p, jets_points)),
        }
    }

    /// The running offset between the jets' features (`raw`) and the fit's points
    /// moves a step towards this frame's, in the face's frame (`pose`).
    fn follow_offsets(&mut self, pose: &Similarity, points: &[[f64; 2]], raw: &[[f64; 2]]) {
        let a = self.auto.offset_rate;
        for ((o, f), j) in self.offsets.iter_mut().zip(points).zip(raw) {
            let (qf, qj) = (pose.apply(*f), pose.apply(*j));
            o[0] += a * ((qf[0] - qj[0]) - o[0]);
            o[1] += a * ((qf[1] - qj[1]) - o[1]);
        }
    }

    /// The fit corrects the jets (`r`, `d` apart from it): this frame's answer.
    fn correct_by_fit(
        &mut self,
        frame: &FrameView,
        r: FrameResult,
        fit: &FaceFit,
        points: &[[f64; 2]],
        d: f64,
        fit_ms: f64,
    ) -> AutoResult {
        let jets_confidence = Some(r.confidence);
        let tracker = self.tracker.as_mut().expect("jets_on");
        // The jets drifted (or lost the face): the fit is this frame's answer,
        // and the jets go on from it (keeping what they adapted), their
        // features placed where the offset says they lie. A large
        // disagreement puts them on probation: verified every frame again.
        let _ = tracker.relocate(points);
        let drifted = !r.success || d.is_nan() || d > self.auto.drift;
        self.interval = if drifted {
            1
        } else {
            (self.interval / 2).max(1)
        };
        let mut f = self.fit_result(fit, points);
        // Jets and fit disagree: how sure the answer is says so.
        f.confidence = self.correction_confidence(fit.mesh.presence, d);
        self.count_check(false, drifted);
        f.times = r.times;
        f.times.fit_ms += fit_ms;
        f.evaluations = r.evaluations;
        if self.auto.learn {
            self.maybe_learn(frame, fit, points);
        }
        AutoResult {
            verified: true,
            corrected: true,
            disagreement: Some(d),
            jets_confidence,
            ..self.answer(f, Mode::Fitted)
        }
    }

    /// The fit in `from` (`passes` mesh passes) or, failing that, from a
    /// detection (two passes): the one near `from` (the face we had, while it
    /// stays), else the pick. `detect_first`: a detection near `from` first, as
    /// a still is fitted (the map's refinement learnt from such fits), and
    /// `from`'s own region only where the detector finds no face there.
    fn fit(
        &self,
        frame: &FrameView,
        from: Option<Roi>,
        passes: usize,
        detect_first: bool,
    ) -> Option<(FaceFit, Vec<[f64; 2]>)> {
        let mut dets = None;
        if let Some(roi) = from.filter(|_| detect_first) {
            let found = self.finder.detect(frame).unwrap_or_default();
            if let Some(fit) =
                detection_near(&found, &roi).and_then(|d| self.fit_detection(frame, d))
            {
                return Some(fit);
            }
            dets = Some(found);
        }
        if let Some(roi) = from {
            if let Ok(mesh) = self.finder.mesh_passes(frame, roi, passes) {
                if mesh.presence >= self.auto.min_presence {
                    let fit = self.finder.fit_from_mesh(frame, mesh, None);
                    return self.in_scheme(fit);
                }
            }
        }
        let dets = match dets {
            Some(d) => d,
            None => self.finder.detect(frame).ok()?,
        };
        let near = from.and_then(|roi| detection_near(&dets, &roi));
        let d = near.or_else(|| FaceFinder::pick(&dets, self.auto.pick, frame.size()))?;
        self.fit_detection(frame, d)
    }

    /// The fit from a detection, where the mesh sees a face there.
    fn fit_detection(&self, frame: &FrameView, d: &Detection) -> Option<(FaceFit, Vec<[f64; 2]>)> {
        let fit = self
            .finder
            .fit_roi(frame, Roi::from_detection(d), Some(d.clone()))
            .ok()?;
        if fit.mesh.presence < self.auto.min_presence {
            return None;
        }
        self.in_scheme(fit)
    }

    fn in_scheme(&self, fit: FaceFit) -> Option<(FaceFit, Vec<[f64; 2]>)> {
        let points = self.scheme.from_ibug68(&fit.points68).ok()?;
        if points
            .iter()
            .any(|p| !p[0].is_finite() || !p[1].is_finite())
        {
            return None;
        }
        Some((fit, points))
    }

    /// A frame's result from the fit alone.
    fn fit_result(&self, fit: &FaceFit, points: &[[f64; 2]]) -> FrameResult {
        let n = points.len();
        let mut r = FrameResult {
            success: true,
            confidence: fit.mesh.presence,
            median_similarity: f32::NAN,
            points: points.to_vec(),
            point_confidence: vec![fit.mesh.presence; n],
            detected: true,
            ..FrameResult::default()
        };
        self.e_and_pose_from_points(&mut r);
        r
    }

    /// A result's e and pose from its points (where the points are not the jets'
    /// own, whose e and pose the tracker made).
    fn e_and_pose_from_points(&self, r: &mut FrameResult) {
        if let Some(model) = self.model() {
            if let Ok(a) = model.adjust(&r.points, &vec![1.0; r.points.len()]) {
                r.e = Some(a.e);
            }
        }
        r.pose = self.pose_of(&r.points);
    }

    /// The image → region pose of a shape (the same frame the jets' poses are in).
    fn pose_of(&self, points: &[[f64; 2]]) -> Similarity {
        let w = vec![1.0; points.len()];
        let reference: std::borrow::Cow<[[f64; 2]]> = match &self.tracker {
            Some(t) => (&t.reference().shape[..]).into(),
            None => {
                // Not enrolled: the model's mean (or the shape itself) placed as an
                // enrollment would be.
                let shape = self
                    .model
                    .as_ref()
                    .map_or_else(|| points.to_vec(), |m| m.mean().to_vec());
                match canonical_pose(&shape, &self.params) {
                    Ok(p) => p.apply_all(&shape).into(),
                    Err(_) => return Similarity::IDENTITY,
                }
            }
        };
        align_weighted(points, &reference, &w).unwrap_or(Similarity::IDENTITY)
    }

    /// A frame's answer, with nothing checked or corrected.
    fn answer(&self, frame: FrameResult, mode: Mode) -> AutoResult {
        AutoResult {
            frame,
            mode,
            verified: false,
            corrected: false,
            views: self.views.len(),
            disagreement: None,
            jets_confidence: None,
            checked: None,
        }
    }

    fn lost(&self, fit_ms: f64) -> AutoResult {
        let n = self.scheme.len();
        let mut r = FrameResult {
            points: self
                .last_fit
                .as_ref()
                .map_or(vec![[f64::NAN; 2]; n], |(_, p)| p.clone()),
            point_confidence: vec![0.0; n],
            ..FrameResult::default()
        };
        r.times.fit_ms = fit_ms;
        self.answer(r, Mode::Lost)
    }

    /// Whether this frame's fit is good enough to enroll the person from.
    pub fn view_ok(&self, fit: &FaceFit) -> bool {
        let a = &self.auto;
        let relax = if self.views.is_empty() && self.frames_with_face >= a.relax_after {
            2.0
        } else {
            1.0
        };
        let eye = fit.eye_distance();
        let (yaw, pitch) = mesh_angles(&fit.mesh.vertices);
        let p = &fit.points68;
        let mouth = (p[62][0] - p[66][0]).hypot(p[62][1] - p[66][1]) / eye.max(1e-9);
        fit.mesh.presence >= a.view_presence
            && eye >= a.view_min_eye_px
            && yaw.abs() <= a.view_max_yaw * relax
            && pitch.abs() <= a.view_max_pitch * relax
            && mouth <= a.view_max_mouth * relax
    }

    fn maybe_learn(&mut self, frame: &FrameView, fit: &FaceFit, points: &[[f64; 2]]) {
        if self.views.len() >= self.auto.max_views {
            return;
        }
        if let Some(last) = self.views.last() {
            if self.frame_index < last.frame + self.auto.view_spacing {
                return;
            }
        }
        if !self.view_ok(fit) {
            return;
        }
        self.learn_view(frame, points);
    }

    /// Enrolls `points` of this frame as a view and (re)builds the person's tracker.
    fn learn_view(&mut self, frame: &FrameView, points: &[[f64; 2]]) {
        let (w, h) = frame.size();
        let gray = match frame {
            FrameView::Gray(g) => (*g).clone(),
            FrameView::Rgb {
                width,
                height,
                data,
            } => GrayImage::from_rgb8(*width, *height, data),
        };
        let Ok((jets, pose)) = enroll_jets(&gray, points, &self.params, &GaborParams::default())
        else {
            return;
        };
        if jets.iter().any(|j| j.norm().is_nan() || j.norm() <= 0.0) {
            return;
        }
        self.views.push(View {
            jets,
            points: points.to_vec(),
            image_size: [w as u32, h as u32],
            jet_scale: 1.0 / pose.scale(),
            frame: self.frame_index,
        });
        let pairs: Vec<(Vec<Jet>, Vec<[f64; 2]>)> = self
            .views
            .iter()
            .map(|v| (v.jets.clone(), v.points.clone()))
            .collect();
        let Ok(reference) = Reference::new(&pairs, &self.params) else {
            self.views.pop();
            return;
        };
        match self.make_tracker(reference) {
            Ok(mut t) => {
                let _ = t.init(points);
                self.tracker = Some(t);
                self.gabor = GaborParams::default();
            }
            Err(_) => {
                self.views.pop();
            }
        }
    }
}

/// Either front end behind one interface: the automatic one (fit, learn,
/// verify), or the paper's tracker alone with its jet-based detector
/// (`tracker track --no-fit`).
pub enum FaceTracker {
    Auto(Box<AutoTracker>),
    Jets(Box<Tracker>),
}

impl FaceTracker {
    /// Tracks one frame; the automatic front end's extra facts, where it ran.
    pub fn track_view(&mut self, frame: FrameView) -> (FrameResult, Option<AutoResult>) {
        self.track_view_ahead(frame, None)
    }

    /// [`track_view`](Self::track_view) given the next call's frame, whose jets are
    /// then made beside this one's search ([`Tracker::track_view_ahead`]).
    pub fn track_view_ahead(
        &mut self,
        frame: FrameView,
        next: Option<FrameView>,
    ) -> (FrameResult, Option<AutoResult>) {
        match self {
            FaceTracker::Auto(a) => {
                let r = a.track_view_ahead(frame, next);
                (r.frame.clone(), Some(r))
            }
            FaceTracker::Jets(t) => (t.track_view_ahead(frame, next), None),
        }
    }

    pub fn track_rgb(&mut self, width: usize, height: usize, rgb: &[u8]) -> FrameResult {
        self.track_view(FrameView::Rgb {
            width,
            height,
            data: rgb,
        })
        .0
    }

    pub fn init(&mut self, points: &[[f64; 2]]) -> Result<(), TrackerError> {
        match self {
            FaceTracker::Auto(a) => a.init(points),
            FaceTracker::Jets(t) => t.init(points),
        }
    }

    pub fn reset(&mut self) {
        match self {
            FaceTracker::Auto(a) => a.reset(),
            FaceTracker::Jets(t) => t.reset(),
        }
    }

    /// Each frame's jets and searches on `threads` threads (1: this thread alone);
    /// the same results either way.
    pub fn set_threads(&mut self, threads: usize) -> Result<(), TrackerError> {
        match self {
            FaceTracker::Auto(a) => a.set_threads(threads),
            FaceTracker::Jets(t) => t.set_threads(threads),
        }
    }

    /// The model the results' `e` are in.
    pub fn model(&self) -> Option<&ExpressionModel> {
        match self {
            FaceTracker::Auto(a) => a.model(),
            FaceTracker::Jets(t) => t.model(),
        }
    }

    /// Where `e = 0` lies (the track file's `e_origin`): `enrolled` when the model
    /// is re-centred on a given enrollment, else `model`.
    pub fn e_origin(&self) -> &'static str {
        let recentred = match self {
            FaceTracker::Auto(a) => {
                a.tracker.as_ref().is_some_and(|t| t.params.recentres()) && !a.auto.learn
            }
            FaceTracker::Jets(t) => t.params.recentres(),
        };
        if recentred {
            "enrolled"
        } else {
            "model"
        }
    }

    /// Whether it learns the person from the video (no enrollment was given).
    pub fn learns(&self) -> bool {
        matches!(self, FaceTracker::Auto(a) if a.auto.learn)
    }

    /// Views learnt from the video (none for the paper's tracker alone).
    pub fn views(&self) -> &[View] {
        match self {
            FaceTracker::Auto(a) => a.views(),
            FaceTracker::Jets(_) => &[],
        }
    }

    pub fn auto(&self) -> Option<&AutoTracker> {
        match self {
            FaceTracker::Auto(a) => Some(a),
            FaceTracker::Jets(_) => None,
        }
    }
}

/// The best detection whose centre lies within the region's half size of its
/// centre: the same face, while it stays.
fn detection_near<'a>(dets: &'a [Detection], roi: &Roi) -> Option<&'a Detection> {
    dets.iter()
        .filter(|d| {
            (d.center()[0] - roi.center[0]).hypot(d.center()[1] - roi.center[1]) < roi.size / 2.0
        })
        .max_by(|a, b| a.score.total_cmp(&b.score))
}

/// `roi` (fitted with `from` points) moved as the points moved to `to`.
fn moved_roi(roi: &Roi, from: &[[f64; 2]], to: &[[f64; 2]]) -> Option<Roi> {
    let w = vec![1.0; from.len()];
    let s = align_weighted(from, to, &w).ok()?;
    let c = s.apply(roi.center);
    let out = Roi {
        center: c,
        size: roi.size * s.scale(),
        angle: roi.angle + s.rotation(),
    };
    (out.size.is_finite() && out.size > 4.0 && c[0].is_finite() && c[1].is_finite()).then_some(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn front_end() -> AutoTracker {
        let finder =
            crate::assets::face_finder(None).expect("the fit's files ship in assets/default");
        AutoTracker::new(
            finder,
            Scheme::ibug68(),
            None,
            TrackerParams::default(),
            GaborParams::default(),
            None,
        )
        .unwrap()
    }

    #[test]
    fn corrections_after_a_drift_stay_unsure_until_jets_and_fit_agree_again() {
        let mut a = front_end();
        let small = a.auto.relocate + 0.2 * a.auto.unsure_beyond;
        let large = a.auto.relocate + 2.0 * a.auto.unsure_beyond;
        // Never drifted: a small correction is sure, a large one is not.
        assert!(a.correction_confidence(1.0, small) >= 0.5);
        assert!(a.correction_confidence(1.0, large) < 0.5);
        // Right after a drift, and after one agreement, even a small one is unsure…
        a.agreed_since_drift = 0;
        assert!(a.correction_confidence(1.0, small) < 0.5);
        a.agreed_since_drift = a.auto.sure_after_agreements - 1;
        assert!(a.correction_confidence(1.0, small) < 0.5);
        // …and sure again once they have agreed `sure_after_agreements` times.
        a.agreed_since_drift = a.auto.sure_after_agreements;
        assert!(a.correction_confidence(1.0, small) >= 0.5);
        // A frame with little face presence is unsure whatever the history.
        assert!(a.correction_confidence(0.3, small) < 0.5);
    }

    #[test]
    fn a_check_takes_the_detection_of_the_face_it_last_saw_not_the_best_one() {
        let det = |x0: f64, score: f32| Detection {
            bbox: [x0, 100.0, x0 + 80.0, 180.0],
            score,
            keypoints: [[0.0; 2]; 6],
        };
        // The face we had (centre 140) and a surer one further off (centre 340).
        let dets = [det(300.0, 0.99), det(100.0, 0.7)];
        let roi = Roi {
            center: [150.0, 135.0],
            size: 120.0,
            angle: 0.0,
        };
        assert_eq!(detection_near(&dets, &roi), Some(&dets[1]));
        // Of two there, the surer; none there: none (the check falls back to the region).
        let two = [det(100.0, 0.7), det(110.0, 0.8)];
        assert_eq!(detection_near(&two, &roi), Some(&two[1]));
        assert_eq!(detection_near(&dets[..1], &roi), None);
    }

    #[test]
    fn a_probation_ends_only_after_agreements_in_a_row() {
        let mut a = front_end();
        assert_eq!(a.auto.sure_after_agreements, 2);
        a.count_check(false, true);
        assert!(a.on_probation());
        // One agreement, then a small correction: it starts over.
        a.count_check(true, false);
        assert!(a.on_probation());
        a.count_check(false, false);
        assert_eq!(a.agreed_since_drift, 0);
        // Two in a row end it…
        a.count_check(true, false);
        a.count_check(true, false);
        assert!(!a.on_probation());
        // …and a small correction afterwards keeps it ended; a drift starts one.
        a.count_check(false, false);
        assert!(!a.on_probation());
        a.count_check(false, true);
        assert!(a.on_probation());
    }
}
