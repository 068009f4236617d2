//! What the tracker is tuned by, and what it cannot be built from.

use crate::gabor::{Spline, TransformOptions};
use crate::model::AdjustParams;
use crate::search::{GridParams, SearchParams};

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
    /// Coarse-grid spacing of the per-frame jets (see [`TransformOptions::spacing`]),
    /// a fifth coarser than the exact transform's: the levels' inverse FFTs are the
    /// largest part of the jets stage, which this takes from 0.39 to 0.21 ms a frame
    /// at 256×256 (jet error on noise 9e-4 → 4e-3; enrollment stays exact). Kept
    /// since a found face is searched until it settles (`start_passes`): before
    /// that, coarser settings moved the enrolled tracker's recovery after a hidden
    /// second from 5 to 48–100 frames in three of five settings tried.
    pub jet_spacing: [f64; 4],
    pub grid: GridParams,
    pub search: SearchParams,
    /// Beyond the paper: this many points (those that matched best in the frame
    /// before) are searched first with the whole grid, the face's motion since then
    /// is fitted to where they went (a similarity), and every other point starts
    /// where that motion takes it, its first placement only the grid's rings within
    /// `anchored_radius`. The saccades after it are the paper's. 0: every point's
    /// search places the whole grid, as in the paper (so does sparse tracking, whose
    /// few points leave nothing to gain).
    pub anchors: usize,
    /// Rings of an anchored point's first placement, normalised pixels.
    pub anchored_radius: f32,
    /// Every this many frames a point places the whole grid all the same (each
    /// point in its turn, a share of them a frame): the rim is what lets a point
    /// that slid a little jump back, and without it, the enrolled tracker alone
    /// drifted more on long clips. 1: always the whole grid.
    pub anchored_rim_every: usize,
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
    /// With an expression model, the reported confidence is also at most the
    /// shape's: 1 while the adjusted expression's length in the model's σ
    /// (`‖e/σ‖`) is within the first value, 0 beyond the second (0.5 halfway).
    /// Jets that slid off the face together still match each other's
    /// neighbourhood but pull the shape into an implausible expression. On franck
    /// (the paper's tracker alone, enrolled on frame 0, the whole clip,
    /// `examples/video_diag`): off frames (NME > 0.08) have a median length of 5.8
    /// (10th percentile 4.4), good frames 2.1 (99th percentile 4.2). `None`: off.
    pub shape_span: Option<[f64; 2]>,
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
    /// (see [`ExpressionModel::recentred`](crate::model::ExpressionModel::recentred)), so that a model of other people's faces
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
    /// found. On franck (`tracker bench --only robustness`, the face hidden for a
    /// second): his face matches at ≥ 0.6 (0.84 once found); a plain frame at 0.31,
    /// and now 0 (jets without energy match nothing); a wrong place the detector
    /// took when his face came back at 0.51, which 0.4 let in and held for good:
    /// 0.55 rejects it and he is found again after 5 frames (after 1 since a found
    /// face is searched until it settles, `start_passes`, and its confidence stays
    /// relative to the level it matched at before the loss).
    pub detect_min_similarity: f32,
    /// Most tracking passes over the frame a detected face starts with: the
    /// detector places the reference shape at its coarse scale (1.25 apart) and
    /// position, and the passes go on while the points still move (mean move
    /// under 0.1 normalised px ends them). On franck (`tracker bench --only
    /// robustness`, the face hidden for a second) the two passes this was fixed at
    /// left the found face 0.14 off in its first frame, back within 0.08 after 5
    /// frames; searching until settled puts it at 0.024 in the frame it is found.
    pub start_passes: usize,
}

impl Default for TrackerParams {
    fn default() -> Self {
        TrackerParams {
            region_size: 160,
            rms_radius: 42.0,
            jet_pad: 16,
            jet_spline: Spline::Cubic,
            jet_spacing: [0.8, 0.75, 0.65, 0.6],
            grid: GridParams {
                r0: 1.0,
                ratio: 1.6,
                r_max: 11.0,
                points_per_ring: 6,
            },
            search: SearchParams {
                max_steps: 8,
                quantum: 0.5,
                follow_up: 2.0,
            },
            anchors: 8,
            anchored_radius: 2.6,
            anchored_rim_every: 2,
            adjust: AdjustParams::default(),
            subpixel: true,
            max_subpixel_step: 1.5,
            similarity_span: 0.3,
            level_range: [0.55, 0.95],
            level_rate: 0.05,
            lost_below: 0.15,
            shape_span: Some([3.5, 4.5]),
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
            detect_min_similarity: 0.55,
            start_passes: 6,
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
        TransformOptions {
            pad: Some(self.jet_pad),
            spline: self.jet_spline,
            spacing: self.jet_spacing,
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
