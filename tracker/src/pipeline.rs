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

use std::time::Instant;

use crate::align::{align_weighted, Similarity};
use crate::gabor::{GaborParams, JetField, JetLanes, JetTransform, Spline, TransformOptions};
use crate::image::{GrayImage, SimilarityTransform};
use crate::jet::{estimate_displacement, Jet, NormJet};
use crate::model::{AdjustParams, AdjustWorkspace, Adjustment, ExpressionModel};
use crate::search::{saccadic_search_with, Bounds, GridParams, RetinotopicGrid, SearchParams, SearchScratch};

/// Everything the tracker can be tuned by.
#[derive(Clone, Debug)]
pub struct TrackerParams {
    /// Side of the square face-normalised region, pixels.
    pub region_size: usize,
    /// RMS distance of the reference shape's points from their centroid in the
    /// region, pixels. 50 puts ~62 px between the outer eye corners of a face.
    pub rms_radius: f64,
    /// Mirrored border of the region's jet transform, pixels. The points never
    /// come near the region's edge, so a narrow border costs no accuracy where it
    /// matters and saves FFT work.
    pub jet_pad: usize,
    /// Interpolating spline of the per-frame jets. Cubic: its ~1e-3–6e-3 relative jet
    /// error changes similarities by ~1e-5, nothing the search can see, for 2.25× fewer
    /// taps per jet (enrollment stays exact, quintic).
    pub jet_spline: Spline,
    /// Coarse-grid spacing of the per-frame jets (see [`TransformOptions::spacing`]).
    pub jet_spacing: [f64; 4],
    pub grid: GridParams,
    pub search: SearchParams,
    pub adjust: AdjustParams,
    /// Refine each searched point by Wiskott's phase-based displacement estimate.
    pub subpixel: bool,
    /// Largest sub-pixel correction accepted, normalised pixels.
    pub max_subpixel_step: f64,
    /// A point's confidence is its jet similarity (eq. 5) relative to the level
    /// this face has been matching at lately (a running mean of the median
    /// similarity of good frames): confidence 1 at that level, 0 this far below
    /// it. Relative, because another person's or a turned face's jets match at a
    /// lower level than the enrolled frame's own, without being lost.
    pub similarity_span: f32,
    /// Bounds of that running level.
    pub level_range: [f32; 2],
    /// Weight of a new frame in the running level.
    pub level_rate: f32,
    /// Overall confidence below which the face counts as lost.
    pub lost_below: f32,
    /// Below this overall confidence (but not lost) a detection runs every
    /// `recheck_every` frames, and the face moves there if it matches better —
    /// which recovers from drift and follows scene cuts.
    pub recheck_below: f32,
    pub recheck_every: u64,
    /// How much better (median jet similarity, eq. 5) a re-check's candidate must
    /// match than the face tracked now to replace it.
    pub recheck_margin: f32,
    /// Keep a second, adapting jet per point, updated from confident frames, and
    /// match against the better of it and the enrolled jets (beyond the paper:
    /// follows slow appearance change such as head turns; the enrolled jets stay,
    /// so it cannot drift away from them for good).
    pub adapt: bool,
    /// Sparse tracking (sec. 3.4): search only these points and fill in the
    /// others from the expression model (needs a model). `None`: every point.
    pub subset: Option<Vec<usize>>,
    /// Colour-assisted mouth (sec. 2.2) on RGB frames.
    pub mouth: bool,
    pub lips: crate::mouth::LipParams,
    /// Beyond the paper: re-centre the expression model on the enrolled face
    /// (see [`ExpressionModel::recentred`]), so that a model of other people's faces
    /// does not pull this person's features towards theirs every frame; `e = 0` is
    /// then the enrolled expression. Not in sparse tracking (see [`TrackerParams::recentres`]).
    /// Measured on franck: with a model of other people it cut the failures from 3.2%
    /// to 1.6%; with a model that holds franck's own samples it costs ~10% of NME
    /// (0.0205 → 0.023), which is when `tracker track --keep-model-mean` is the better choice.
    pub recentre_model: bool,
    /// Weight of a new jet in the adapting one.
    pub adapt_rate: f32,
    /// Point confidence needed to update its adapting jet.
    pub adapt_above: f32,
    /// Detection score (mean similarity of the probe points) needed to accept a face.
    pub detect_above: f32,
    /// Detected faces tracked to choose from (the best detection scores, one per
    /// scale): the one whose points then match the enrolled jets best is kept.
    pub detect_candidates: usize,
    /// While lost, a full-range detection runs every this many frames (cheaper
    /// detections near the last size run in between).
    pub full_detect_every: u64,
    /// Median jet similarity (eq. 5) a detected face needs, tracked, to count as
    /// found (a plain frame's edges matched at 0.31 on franck; his face at ≥ 0.6).
    pub detect_min_similarity: f32,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            region_size: 160,
            rms_radius: 42.0,
            jet_pad: 16,
            jet_spline: Spline::Cubic,
            jet_spacing: TransformOptions::default().spacing,
            grid: GridParams { r0: 1.0, ratio: 1.6, r_max: 11.0, points_per_ring: 6 },
            search: SearchParams { max_steps: 8, quantum: 0.5 },
            adjust: AdjustParams::default(),
            subpixel: true,
            max_subpixel_step: 1.5,
            similarity_span: 0.3,
            level_range: [0.55, 0.95],
            level_rate: 0.05,
            lost_below: 0.15,
            recheck_below: 0.3,
            recheck_every: 5,
            recheck_margin: 0.1,
            adapt: true,
            subset: None,
            mouth: true,
            lips: crate::mouth::LipParams::default(),
            recentre_model: true,
            adapt_rate: 0.05,
            adapt_above: 0.6,
            detect_above: 0.72,
            full_detect_every: 10,
            detect_candidates: 3,
            detect_min_similarity: 0.4,
        }
    }
}

impl TrackerParams {
    /// Whether the tracker re-centres the model: `recentre_model`, except in sparse
    /// tracking, where the untracked points come from the mean alone and would carry
    /// the enrolled frame's expression (on franck, sparse NME 0.052 → 0.085).
    pub fn recentres(&self) -> bool {
        self.recentre_model && self.subset.is_none()
    }

    /// The per-frame jet transform's options (enrollment uses the exact defaults).
    pub fn transform_options(&self) -> TransformOptions {
        TransformOptions { pad: Some(self.jet_pad), spline: self.jet_spline, spacing: self.jet_spacing }
    }
}

/// Something the tracker cannot be built from.
#[derive(Clone, Debug, PartialEq)]
pub struct TrackerError(pub String);

impl std::fmt::Display for TrackerError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for TrackerError {}

/// The image → normalised transform that puts `points` at the region's centre with
/// the configured RMS radius, without rotating them: the frame in which an
/// enrollment's jets are computed.
pub fn canonical_pose(points: &[[f64; 2]], params: &TrackerParams) -> Result<Similarity, TrackerError> {
    let n = points.len() as f64;
    if points.is_empty() || points.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
        return Err(TrackerError("the points must be finite and at least one".into()));
    }
    let c = [points.iter().map(|p| p[0]).sum::<f64>() / n, points.iter().map(|p| p[1]).sum::<f64>() / n];
    let rms = (points.iter().map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2)).sum::<f64>() / n).sqrt();
    if rms < 1.0 {
        return Err(TrackerError(format!("the points span {rms:.2} px: too small a face to track")));
    }
    let s = params.rms_radius / rms;
    let half = params.region_size as f64 / 2.0;
    Ok(Similarity { a: s, b: 0.0, tx: half - s * c[0], ty: half - s * c[1] })
}

/// The region → image map that [`GrayImage::warp_similarity_into`] wants, from an
/// image → region pose.
pub fn region_to_image(pose: &Similarity) -> SimilarityTransform {
    let inv = pose.inverse();
    SimilarityTransform { a: inv.a as f32, b: inv.b as f32, tx: inv.tx as f32, ty: inv.ty as f32 }
}

/// Jets of `points` (image pixels) of one image, computed in the canonical region.
/// Returns the jets and the region pose used.
pub fn enroll_jets(
    gray: &GrayImage,
    points: &[[f64; 2]],
    params: &TrackerParams,
    gabor: &GaborParams,
) -> Result<(Vec<Jet>, Similarity), TrackerError> {
    let pose = canonical_pose(points, params)?;
    let mut region = GrayImage::new(params.region_size, params.region_size);
    gray.warp_similarity_into(&region_to_image(&pose), &mut region);
    let options = TransformOptions { pad: Some(params.jet_pad), ..TransformOptions::default() };
    let mut transform = JetTransform::with_options(params.region_size, params.region_size, gabor, &options);
    let field = transform.transform(&region);
    let jets = points
        .iter()
        .map(|p| {
            let q = pose.apply(*p);
            field.jet_at(q[0] as f32, q[1] as f32)
        })
        .collect();
    Ok((jets, pose))
}

/// The enrolled appearance of every point: for each point, one jet per view (a
/// "bunch"), and the reference shape in normalised coordinates.
#[derive(Clone, Debug)]
pub struct Reference {
    /// `bunches[i]`: point i's jets, one per view, normalised for eq. 5.
    pub bunches: Vec<Vec<NormJet>>,
    /// `raw[i]`: the same jets unnormalised (the phase estimate wants amplitudes).
    pub raw: Vec<Vec<Jet>>,
    /// The first view's points in the normalised region.
    pub shape: Vec<[f64; 2]>,
}

impl Reference {
    /// From the views' jets and points (image pixels). The first view defines the
    /// reference shape; every view's jets must come from [`enroll_jets`].
    pub fn new(views: &[(Vec<Jet>, Vec<[f64; 2]>)], params: &TrackerParams) -> Result<Reference, TrackerError> {
        let (first_jets, first_points) = views.first().ok_or_else(|| TrackerError("the enrollment has no views".into()))?;
        let n = first_points.len();
        if n < 3 {
            return Err(TrackerError(format!("the enrollment has {n} points; at least 3 are needed")));
        }
        for (k, (jets, pts)) in views.iter().enumerate() {
            if jets.len() != n || pts.len() != n {
                return Err(TrackerError(format!("enrollment view {k} has {} jets and {} points, expected {n}", jets.len(), pts.len())));
            }
        }
        let pose = canonical_pose(first_points, params)?;
        let shape = pose.apply_all(first_points);
        let mut bunches = vec![Vec::with_capacity(views.len()); n];
        let mut raw = vec![Vec::with_capacity(views.len()); n];
        for (jets, _) in views {
            for i in 0..n {
                if jets[i].norm() > 0.0 && jets[i].norm().is_finite() {
                    bunches[i].push(jets[i].normalized());
                    raw[i].push(jets[i]);
                }
            }
        }
        if let Some(i) = bunches.iter().position(|b| b.is_empty()) {
            return Err(TrackerError(format!("point {i} has no usable (non-zero) jet in any view")));
        }
        let _ = first_jets;
        Ok(Reference { bunches, raw, shape })
    }

    pub fn len(&self) -> usize {
        self.shape.len()
    }

    pub fn is_empty(&self) -> bool {
        self.shape.is_empty()
    }

    /// Best similarity (eq. 5) of point `i`'s bunch with `jet`, and which view gave it.
    #[inline]
    pub fn similarity(&self, i: usize, jet: &NormJet) -> (f32, usize) {
        let mut best = (f32::NEG_INFINITY, 0);
        for (v, r) in self.bunches[i].iter().enumerate() {
            let s = r.dot(jet);
            if s > best.0 {
                best = (s, v);
            }
        }
        best
    }
}

/// A frame as the tracker takes it: grey, or 8-bit RGB (which also lets the
/// mouth use colour). Borrowed: the tracker copies nothing of it.
#[derive(Clone, Copy)]
pub enum FrameView<'a> {
    Gray(&'a GrayImage),
    Rgb { width: usize, height: usize, data: &'a [u8] },
}

impl<'a> FrameView<'a> {
    pub fn size(&self) -> (usize, usize) {
        match self {
            FrameView::Gray(g) => (g.width, g.height),
            FrameView::Rgb { width, height, .. } => (*width, *height),
        }
    }

    fn warp_into(&self, t: &SimilarityTransform, out: &mut GrayImage) {
        match self {
            FrameView::Gray(g) => g.warp_similarity_into(t, out),
            FrameView::Rgb { width, height, data } => crate::image::warp_rgb8_to_gray(data, *width, *height, t, out),
        }
    }
}

/// Time spent per stage of one frame, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub warp_ms: f64,
    pub jets_ms: f64,
    pub search_ms: f64,
    pub adjust_ms: f64,
    pub detect_ms: f64,
    pub mouth_ms: f64,
    /// The person-independent fit (face mesh), where it ran.
    pub fit_ms: f64,
}

impl StageTimes {
    pub fn total_ms(&self) -> f64 {
        self.warp_ms + self.jets_ms + self.search_ms + self.adjust_ms + self.detect_ms + self.mouth_ms + self.fit_ms
    }

    pub fn add(&mut self, o: &StageTimes) {
        self.warp_ms += o.warp_ms;
        self.jets_ms += o.jets_ms;
        self.search_ms += o.search_ms;
        self.adjust_ms += o.adjust_ms;
        self.detect_ms += o.detect_ms;
        self.mouth_ms += o.mouth_ms;
        self.fit_ms += o.fit_ms;
    }
}

/// What the tracker says about one frame.
#[derive(Clone, Debug, Default)]
pub struct FrameResult {
    /// True when a face is tracked in this frame.
    pub success: bool,
    /// Overall confidence in [0, 1].
    pub confidence: f32,
    /// Median jet similarity (eq. 5) of the points.
    pub median_similarity: f32,
    /// Points, image pixels (the last known ones when `success` is false).
    pub points: Vec<[f64; 2]>,
    /// Per-point confidence in [0, 1] (from the jet similarity).
    pub point_confidence: Vec<f32>,
    /// Expression vector, when a model is used.
    pub e: Option<Vec<f64>>,
    /// Image → normalised-region transform of this frame's face (its inverse is
    /// the head's position, scale and roll).
    pub pose: Similarity,
    /// The face was (re)found by detection in this frame.
    pub detected: bool,
    pub times: StageTimes,
    /// Jets evaluated by the searches.
    pub evaluations: usize,
}

/// State carried from one frame to the next.
#[derive(Clone, Debug)]
struct Track {
    points: Vec<[f64; 2]>,
    pose: Similarity,
}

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
    scratch: SearchScratch,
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
    /// One point's search targets: its bunch and, when there is one, its adapting jet.
    targets: Vec<JetLanes>,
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
                return Err(TrackerError(format!("the expression model has {} points and the enrollment {n}", m.n())));
            }
        }
        if let Some(subset) = &params.subset {
            if model.is_none() {
                return Err(TrackerError("tracking a subset of the points needs an expression model to fill in the rest".into()));
            }
            if subset.len() < 3 || subset.iter().any(|&i| i >= n) {
                return Err(TrackerError(format!("the tracked subset must name at least 3 of the {n} points")));
            }
        }
        let model = match model {
            Some(m) if params.recentres() => Some(
                m.recentred(&reference.shape)
                    .map_err(|e| TrackerError(format!("the expression model cannot be re-centred on the enrolled face: {e}")))?,
            ),
            m => m,
        };
        let rigid = ExpressionModel::new(reference.shape.clone(), vec![], vec![], vec![1.0; n])
            .map_err(|e| TrackerError(format!("the enrolled shape cannot serve as a model: {e}")))?;
        let size = params.region_size;
        let options = params.transform_options();
        let transform = JetTransform::with_options(size, size, &gabor, &options);
        let bunch_lanes = reference.bunches.iter().map(|b| b.iter().map(JetLanes::from_norm).collect()).collect();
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
            scratch: SearchScratch::new(),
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
            targets: Vec::new(),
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
        self.mouth = if self.params.mouth { crate::mouth::MouthLayout::from_scheme(scheme) } else { None };
    }

    pub fn model(&self) -> Option<&ExpressionModel> {
        self.model.as_ref()
    }

    /// Starts tracking from known points (image pixels), e.g. `--init`.
    pub fn init(&mut self, points: &[[f64; 2]]) -> Result<(), TrackerError> {
        if points.len() != self.reference.len() {
            return Err(TrackerError(format!("{} initial points given, the enrollment has {}", points.len(), self.reference.len())));
        }
        let pose = align_weighted(points, &self.reference.shape, &vec![1.0; points.len()])
            .map_err(|e| TrackerError(format!("the initial points cannot be aligned: {e}")))?;
        self.track = Some(Track { points: points.to_vec(), pose });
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
            return Err(TrackerError(format!("{} points given, the enrollment has {}", points.len(), self.reference.len())));
        }
        let pose = align_weighted(points, &self.reference.shape, &vec![1.0; points.len()])
            .map_err(|e| TrackerError(format!("the points cannot be aligned: {e}")))?;
        self.track = Some(Track { points: points.to_vec(), pose });
        self.last_pose = Some(pose);
        Ok(())
    }

    /// Forgets the face: the next frame starts with a detection.
    pub fn reset(&mut self) {
        self.track = None;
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
        self.track_view(FrameView::Rgb { width, height, data: rgb })
    }

    /// The whole frame in grey, for detection (the tracking itself never needs it).
    fn whole_gray<'a>(frame: &FrameView<'a>, buffer: &'a mut Option<GrayImage>) -> &'a GrayImage {
        match frame {
            FrameView::Gray(g) => g,
            FrameView::Rgb { width, height, data } => buffer.get_or_insert_with(|| GrayImage::from_rgb8(*width, *height, data)),
        }
    }

    /// Tracks one frame.
    pub fn track_view(&mut self, frame: FrameView) -> FrameResult {
        let mut result = FrameResult::default();
        let mut gray_buffer: Option<GrayImage> = None;
        if self.track.is_none() {
            let t = Instant::now();
            let full = self.last_pose.is_none() || self.frames_lost % self.params.full_detect_every == 0;
            let hint = if full { None } else { self.last_pose };
            let gray = Self::whole_gray(&frame, &mut gray_buffer);
            let found = self.detector.candidates(gray, &self.reference, hint, &self.gabor, &self.params, self.params.detect_candidates);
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
                // confidence of a fresh start is relative to itself, so an empty
                // frame's edges could otherwise pass for a face.
                if r.median_similarity < self.params.detect_min_similarity {
                    r.success = false;
                }
                let margin = self.params.recheck_margin;
                let better = best.as_ref().map_or(true, |(b, _)| {
                    (r.success && !b.success) || (r.success == b.success && r.median_similarity > b.median_similarity + margin)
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
            self.track_pass(&frame, &mut result);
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
            let hint = if self.checks % 4 == 0 { None } else { Some(result.pose) };
            let gray = Self::whole_gray(&frame, &mut gray_buffer);
            let found = self.detector.detect(gray, &self.reference, hint, &self.gabor, &self.params);
            result.times.detect_ms += t.elapsed().as_secs_f64() * 1e3;
            if let Some((pose, score)) = found {
                if score > current + 0.02 {
                    // The detector's few probes can prefer a wrong place (a turned or
                    // laughing face matches its frontal probes poorly everywhere), so
                    // the candidate is tracked and kept only if all its points match
                    // the enrolled jets clearly better than the current face's do.
                    let saved = self.snapshot();
                    let mut again = self.track_from(&frame, pose);
                    if again.success && again.median_similarity > result.median_similarity + self.params.recheck_margin {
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

    /// Starts at a detected pose and tracks this frame from there, searching twice
    /// (the start is only the reference shape).
    fn track_from(&mut self, frame: &FrameView, pose: Similarity) -> FrameResult {
        let mut r = FrameResult::default();
        self.start_at(pose, &mut r);
        self.track_pass(frame, &mut r);
        self.track_pass(frame, &mut r);
        r
    }

    /// The state a tentative [`Tracker::track_from`] changes, to undo it with.
    fn snapshot(&self) -> Snapshot {
        Snapshot { track: self.track.clone(), adapted: self.adapted.clone(), level: self.level, last_pose: self.last_pose }
    }

    fn restore(&mut self, s: Snapshot) {
        (self.track, self.adapted, self.level, self.last_pose) = (s.track, s.adapted, s.level, s.last_pose);
    }

    /// Places the reference shape at a detected pose and forgets what adapted.
    fn start_at(&mut self, pose: Similarity, result: &mut FrameResult) {
        let inv = pose.inverse();
        self.track = Some(Track { points: inv.apply_all(&self.reference.shape), pose });
        self.adapted.iter_mut().for_each(|a| *a = None);
        self.level = None;
        result.detected = true;
    }

    /// The detector's score of the face where it is tracked now (on this frame's field).
    fn current_detection_score(&self) -> f32 {
        match &self.track {
            Some(t) => {
                // The field was computed in the region of the pass's starting pose.
                let region_points: Vec<[f64; 2]> = t.points.iter().map(|p| self.field_pose.apply(*p)).collect();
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

    fn track_pass(&mut self, frame: &FrameView, result: &mut FrameResult) {
        let Some(track) = self.track.as_ref() else { return };
        let pose = track.pose;
        let n = self.reference.len();

        let t0 = Instant::now();
        frame.warp_into(&region_to_image(&pose), &mut self.region);
        let t1 = Instant::now();
        self.transform.transform_into(&self.region, &mut self.field);
        self.field_pose = pose;
        let t2 = Instant::now();

        let size = self.params.region_size as f32;
        let bounds = Bounds::new([2.0, 2.0], [size - 3.0, size - 3.0]);
        let mut evaluations = 0;
        for i in 0..n {
            let start = pose.apply(track.points[i]);
            if let Some(subset) = &self.params.subset {
                if !subset.contains(&i) {
                    // Not tracked: the model fills it in below.
                    self.searched[i] = start;
                    self.similarity[i] = f32::NAN;
                    continue;
                }
            }
            let reference = &self.reference;
            let field = &self.field;
            let adapted = self.adapted[i].as_ref();
            // The best of the bunch and the adapting jet, in one fused evaluation.
            self.targets.clear();
            self.targets.extend_from_slice(&self.bunch_lanes[i]);
            if let Some((_, a)) = adapted {
                self.targets.push(JetLanes::from_norm(a));
            }
            let targets = &self.targets;
            let score = |p: [f32; 2]| -> f32 { field.best_similarity(p[0], p[1], targets) };
            let found = saccadic_search_with(
                &mut self.scratch,
                [start[0] as f32, start[1] as f32],
                &self.grid,
                &self.params.search,
                bounds,
                score,
            );
            evaluations += found.evaluations;
            let mut p = [found.position[0] as f64, found.position[1] as f64];
            let mut s = found.score;
            if self.params.subpixel && s.is_finite() {
                let observed = field.jet_at(p[0] as f32, p[1] as f32);
                let normed = observed.normalized();
                let (sr, v) = reference.similarity(i, &normed);
                let target = match adapted {
                    Some((raw, a)) if a.dot(&normed) > sr => raw,
                    _ => &reference.raw[i][v],
                };
                let d = estimate_displacement(target, &observed, &self.gabor);
                let step = (d.dx as f64).hypot(d.dy as f64);
                if step.is_finite() && step <= self.params.max_subpixel_step {
                    let q = [p[0] + d.dx as f64, p[1] + d.dy as f64];
                    let s2 = score([q[0] as f32, q[1] as f32]);
                    if s2 >= s - 0.01 {
                        p = q;
                        s = s.max(s2);
                    }
                }
            }
            self.searched[i] = p;
            // Confidence comes from the enrolled jets alone: the adapting jet helps
            // the search find the point, but if it drifted with the point, the
            // enrolled similarity says so (and a re-check can recover the face).
            let enrolled = if s.is_finite() {
                reference.similarity(i, &field.jet_at(p[0] as f32, p[1] as f32).normalized()).0
            } else {
                0.0
            };
            self.similarity[i] = if enrolled.is_finite() { enrolled } else { 0.0 };
        }
        let t3 = Instant::now();

        // Confidence relative to the level this face matches at (see TrackerParams).
        // The first frame after a start sets the level itself: another person's
        // jets match at a lower level than the enrolled frame's, without being lost.
        let level = self.level.unwrap_or_else(|| {
            self.sort_buf.clear();
            self.sort_buf.extend(self.similarity.iter().filter(|s| !s.is_nan()));
            self.sort_buf.sort_by(|a, b| a.total_cmp(b));
            self.sort_buf[self.sort_buf.len() / 2].clamp(self.params.level_range[0], self.params.level_range[1])
        });
        let span = self.params.similarity_span;
        for i in 0..n {
            let s = self.similarity[i];
            self.confidence[i] = if s.is_nan() { 0.0 } else { (((s - (level - span)) / span).clamp(0.0, 1.0)) as f64 };
        }
        let inv = pose.inverse();
        for i in 0..n {
            self.image_points[i] = inv.apply(self.searched[i]);
        }
        // The paper's colour-assisted mouth: lip boundaries as two quartics, the
        // mouth points moved onto them — before the model, so that e sees it.
        let tm = Instant::now();
        if let (Some(layout), FrameView::Rgb { width, height, data }) = (&self.mouth, frame) {
            let rgb = crate::mouth::Rgb8::new(*width, *height, data);
            if let Some(fit) = crate::mouth::fit_lips_with(&mut self.mouth_ws, &rgb, &self.image_points, layout, &self.params.lips) {
                crate::mouth::adjust_mouth(&mut self.image_points, &fit, layout, fit.quality);
                for i in layout.outer() {
                    self.confidence[i] = self.confidence[i].max(fit.quality);
                }
            }
        }
        result.times.mouth_ms += tm.elapsed().as_secs_f64() * 1e3;
        // A point at confidence 0 still counts a little: never all-zero weights.
        for i in 0..n {
            self.weights[i] = self.confidence[i].max(1e-3);
        }
        let adjusted = match (&self.model, &self.params.subset) {
            (Some(model), Some(subset)) => {
                // Sec. 3.4: e from the tracked points alone (joint least squares),
                // the others filled in.
                let observed: Vec<[f64; 2]> = subset.iter().map(|&i| self.image_points[i]).collect();
                match model.fit_subset(subset, &observed, &crate::model::sparse::SparseParams::default()) {
                    Ok(a) => {
                        self.adjustment = a;
                        true
                    }
                    Err(_) => false,
                }
            }
            (Some(model), None) => model
                .adjust_with(&mut self.workspace, &self.image_points, &self.weights, &self.params.adjust, &mut self.adjustment)
                .is_ok(),
            (None, _) => self
                .rigid
                .adjust_with(&mut self.rigid_workspace, &self.image_points, &self.weights, &self.params.adjust, &mut self.adjustment)
                .is_ok(),
        };
        let t4 = Instant::now();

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

        // Overall confidence: the median point confidence, so that an occluded third
        // of the face does not by itself say "lost".
        let tracked = |i: &usize| self.similarity[*i].is_finite();
        self.sort_buf.clear();
        self.sort_buf.extend((0..n).filter(tracked).map(|i| self.confidence[i] as f32));
        self.sort_buf.sort_by(|a, b| a.total_cmp(b));
        let confidence = self.sort_buf.get(self.sort_buf.len() / 2).copied().unwrap_or(0.0);
        self.sort_buf.clear();
        self.sort_buf.extend((0..n).filter(tracked).map(|i| self.similarity[i]));
        self.sort_buf.sort_by(|a, b| a.total_cmp(b));
        let median_similarity = self.sort_buf.get(self.sort_buf.len() / 2).copied().unwrap_or(0.0);
        let mut success = adjusted && confidence >= self.params.lost_below;

        for i in 0..n {
            let w = self.model.as_ref().map_or(1.0, |m| m.weights()[i]);
            self.weights[i] = w * self.confidence[i].max(1e-3);
        }
        let new_pose = align_weighted(&final_points, &self.reference.shape, &self.weights).unwrap_or(pose);
        // A face smaller than a few pixels or larger than the frame is no face: a
        // shape that locked onto itself can grow without bound while its points
        // still match a big bunch of jets somewhere.
        let (w, h) = frame.size();
        let face_rms = self.params.rms_radius / new_pose.scale();
        if !(face_rms >= 3.0 && face_rms <= w.max(h) as f64) || final_points.iter().any(|p| !p[0].is_finite() || !p[1].is_finite()) {
            success = false;
        }

        if success && self.params.adapt {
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

        result.success = success;
        result.confidence = confidence;
        result.median_similarity = median_similarity;
        result.point_confidence = self.confidence.iter().map(|c| *c as f32).collect();
        result.e = if adjusted && self.model.is_some() { Some(self.adjustment.e.clone()) } else { None };
        result.pose = new_pose;
        result.points = final_points.clone();
        result.evaluations += evaluations;
        result.times.warp_ms += (t1 - t0).as_secs_f64() * 1e3;
        result.times.jets_ms += (t2 - t1).as_secs_f64() * 1e3;
        result.times.search_ms += (t3 - t2).as_secs_f64() * 1e3;
        result.times.adjust_ms += (t4 - t3).as_secs_f64() * 1e3;
        self.track = Some(Track { points: final_points, pose: new_pose });
        self.last_pose = Some(new_pose);
    }
}
