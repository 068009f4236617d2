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
use crate::gabor::{GaborParams, JetField, JetTransform};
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
    pub grid: GridParams,
    pub search: SearchParams,
    pub adjust: AdjustParams,
    /// Refine each searched point by Wiskott's phase-based displacement estimate.
    pub subpixel: bool,
    /// Largest sub-pixel correction accepted, normalised pixels.
    pub max_subpixel_step: f64,
    /// Jet similarity (eq. 5) that maps to point confidence 0 …
    pub similarity_floor: f32,
    /// … and the one that maps to confidence 1.
    pub similarity_good: f32,
    /// Overall confidence below which the face counts as lost.
    pub lost_below: f32,
    /// Detection score (mean similarity of the probe points) needed to accept a face.
    pub detect_above: f32,
    /// While lost, a full-range detection runs every this many frames (cheaper
    /// detections near the last size run in between).
    pub full_detect_every: u64,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            region_size: 192,
            rms_radius: 50.0,
            grid: GridParams { r0: 1.0, ratio: 1.5, r_max: 12.0, points_per_ring: 8 },
            search: SearchParams { max_steps: 8, quantum: 0.5 },
            adjust: AdjustParams::default(),
            subpixel: true,
            max_subpixel_step: 1.5,
            similarity_floor: 0.55,
            similarity_good: 0.9,
            lost_below: 0.12,
            detect_above: 0.72,
            full_detect_every: 10,
        }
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
    let mut transform = JetTransform::new(params.region_size, params.region_size, gabor);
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

/// Time spent per stage of one frame, milliseconds.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct StageTimes {
    pub warp_ms: f64,
    pub jets_ms: f64,
    pub search_ms: f64,
    pub adjust_ms: f64,
    pub detect_ms: f64,
}

impl StageTimes {
    pub fn total_ms(&self) -> f64 {
        self.warp_ms + self.jets_ms + self.search_ms + self.adjust_ms + self.detect_ms
    }

    pub fn add(&mut self, o: &StageTimes) {
        self.warp_ms += o.warp_ms;
        self.jets_ms += o.jets_ms;
        self.search_ms += o.search_ms;
        self.adjust_ms += o.adjust_ms;
        self.detect_ms += o.detect_ms;
    }
}

/// What the tracker says about one frame.
#[derive(Clone, Debug, Default)]
pub struct FrameResult {
    /// True when a face is tracked in this frame.
    pub success: bool,
    /// Overall confidence in [0, 1].
    pub confidence: f32,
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
    // Per-frame buffers.
    searched: Vec<[f64; 2]>,
    confidence: Vec<f64>,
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
        let rigid = ExpressionModel::new(reference.shape.clone(), vec![], vec![], vec![1.0; n])
            .map_err(|e| TrackerError(format!("the enrolled shape cannot serve as a model: {e}")))?;
        let size = params.region_size;
        let transform = JetTransform::new(size, size, &gabor);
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
            searched: vec![[0.0; 2]; n],
            confidence: vec![0.0; n],
            reference,
            params,
        })
    }

    pub fn reference(&self) -> &Reference {
        &self.reference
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
        Ok(())
    }

    /// Forgets the face: the next frame starts with a detection.
    pub fn reset(&mut self) {
        self.track = None;
    }

    /// Tracks one frame (grey, any size).
    pub fn track(&mut self, gray: &GrayImage) -> FrameResult {
        let mut result = FrameResult::default();
        if self.track.is_none() {
            let t = Instant::now();
            let full = self.last_pose.is_none() || self.frames_lost % self.params.full_detect_every == 0;
            let hint = if full { None } else { self.last_pose };
            let found = self.detector.detect(gray, &self.reference, hint, &self.gabor, &self.params);
            result.times.detect_ms = t.elapsed().as_secs_f64() * 1e3;
            match found {
                Some(pose) => {
                    let inv = pose.inverse();
                    self.track = Some(Track { points: inv.apply_all(&self.reference.shape), pose });
                    result.detected = true;
                }
                None => {
                    self.frames_lost += 1;
                    result.points = self.last_points();
                    result.point_confidence = vec![0.0; self.reference.len()];
                    result.pose = self.last_pose.unwrap_or_default();
                    return result;
                }
            }
        }
        // A freshly detected face is searched twice: its start is only the mean shape.
        let passes = if result.detected { 2 } else { 1 };
        for _ in 0..passes {
            self.track_pass(gray, &mut result);
        }
        if result.success {
            self.frames_lost = 0;
        } else {
            self.last_pose = self.track.as_ref().map(|t| t.pose).or(self.last_pose);
            self.track = None;
            self.frames_lost = 1;
        }
        result
    }

    fn last_points(&self) -> Vec<[f64; 2]> {
        match (&self.track, self.last_pose) {
            (Some(t), _) => t.points.clone(),
            (None, Some(p)) => p.inverse().apply_all(&self.reference.shape),
            (None, None) => vec![[f64::NAN; 2]; self.reference.len()],
        }
    }

    fn track_pass(&mut self, gray: &GrayImage, result: &mut FrameResult) {
        let Some(track) = self.track.as_ref() else { return };
        let pose = track.pose;
        let n = self.reference.len();

        let t0 = Instant::now();
        gray.warp_similarity_into(&region_to_image(&pose), &mut self.region);
        let t1 = Instant::now();
        self.transform.transform_into(&self.region, &mut self.field);
        let t2 = Instant::now();

        let size = self.params.region_size as f32;
        let bounds = Bounds::new([2.0, 2.0], [size - 3.0, size - 3.0]);
        let mut sims = vec![0.0f32; n];
        let mut evaluations = 0;
        for i in 0..n {
            let start = pose.apply(track.points[i]);
            let reference = &self.reference;
            let field = &self.field;
            let found = saccadic_search_with(
                &mut self.scratch,
                [start[0] as f32, start[1] as f32],
                &self.grid,
                &self.params.search,
                bounds,
                |p| reference.similarity(i, &field.jet_at(p[0], p[1]).normalized()).0,
            );
            evaluations += found.evaluations;
            let mut p = [found.position[0] as f64, found.position[1] as f64];
            let mut s = found.score;
            if self.params.subpixel && s.is_finite() {
                let observed = field.jet_at(p[0] as f32, p[1] as f32);
                let (_, v) = reference.similarity(i, &observed.normalized());
                let d = estimate_displacement(&reference.raw[i][v], &observed, &self.gabor);
                let step = (d.dx as f64).hypot(d.dy as f64);
                if step.is_finite() && step <= self.params.max_subpixel_step {
                    let q = [p[0] + d.dx as f64, p[1] + d.dy as f64];
                    let s2 = reference.similarity(i, &field.jet_at(q[0] as f32, q[1] as f32).normalized()).0;
                    if s2 >= s - 0.01 {
                        p = q;
                        s = s.max(s2);
                    }
                }
            }
            self.searched[i] = p;
            sims[i] = if s.is_finite() { s } else { 0.0 };
        }
        let t3 = Instant::now();

        let (lo, hi) = (self.params.similarity_floor, self.params.similarity_good);
        for i in 0..n {
            self.confidence[i] = (((sims[i] - lo) / (hi - lo)).clamp(0.0, 1.0)) as f64;
        }
        // The searched points, back in the image.
        let inv = pose.inverse();
        let image_points: Vec<[f64; 2]> = self.searched.iter().map(|p| inv.apply(*p)).collect();
        let floor = 1e-3; // a point at confidence 0 still counts a little: no all-zero weights
        let conf_w: Vec<f64> = self.confidence.iter().map(|c| c.max(floor)).collect();
        let adjusted = match &self.model {
            Some(model) => model
                .adjust_with(&mut self.workspace, &image_points, &conf_w, &self.params.adjust, &mut self.adjustment)
                .is_ok(),
            None => self
                .rigid
                .adjust_with(&mut self.rigid_workspace, &image_points, &conf_w, &self.params.adjust, &mut self.adjustment)
                .is_ok(),
        };
        let t4 = Instant::now();

        let final_points: Vec<[f64; 2]> = if !adjusted {
            image_points.clone()
        } else if self.model.is_some() {
            self.adjustment.shape.clone()
        } else {
            // Without an expression model the rigid fit cannot follow expressions, so
            // it only replaces the points it rejected (or that matched poorly).
            (0..n)
                .map(|i| if self.adjustment.point_weights[i] < 0.05 { self.adjustment.shape[i] } else { image_points[i] })
                .collect()
        };

        // Overall confidence: the median point confidence, so that an occluded third
        // of the face does not by itself say "lost".
        let mut sorted: Vec<f32> = self.confidence.iter().map(|c| *c as f32).collect();
        sorted.sort_by(|a, b| a.total_cmp(b));
        let confidence = sorted[n / 2];
        let success = adjusted && confidence >= self.params.lost_below;

        let weights: Vec<f64> = match &self.model {
            Some(m) => m.weights().iter().zip(&conf_w).map(|(w, c)| w * c).collect(),
            None => conf_w.clone(),
        };
        let new_pose = align_weighted(&final_points, &self.reference.shape, &weights).unwrap_or(pose);

        result.success = success;
        result.confidence = confidence;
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
