//! A frame as the tracker takes it, and what it says about one.

use crate::align::Similarity;
use crate::image::{GrayImage, SimilarityTransform};
use crate::workers::Workers;

/// A frame as the tracker takes it: grey, or 8-bit RGB (which also lets the
/// mouth use colour). Borrowed: the tracker copies nothing of it.
#[derive(Clone, Copy)]
pub enum FrameView<'a> {
    Gray(&'a GrayImage),
    Rgb {
        width: usize,
        height: usize,
        data: &'a [u8],
    },
}

impl<'a> From<&'a crate::source::Frame> for FrameView<'a> {
    /// A decoded frame (8-bit RGB).
    fn from(f: &'a crate::source::Frame) -> FrameView<'a> {
        FrameView::Rgb {
            width: f.width as usize,
            height: f.height as usize,
            data: &f.rgb,
        }
    }
}

impl<'a> FrameView<'a> {
    pub fn size(&self) -> (usize, usize) {
        match self {
            FrameView::Gray(g) => (g.width, g.height),
            FrameView::Rgb { width, height, .. } => (*width, *height),
        }
    }

    /// The region's pixels through `t`; with helpers, an RGB frame's bands of
    /// rows side by side, one per thread (the same pixels).
    pub(super) fn warp_into(
        &self,
        t: &SimilarityTransform,
        out: &mut GrayImage,
        workers: &Workers,
    ) {
        match self {
            FrameView::Gray(g) => g.warp_similarity_into(t, out),
            FrameView::Rgb {
                width,
                height,
                data,
            } if workers.is_parallel() && out.height >= 2 => {
                // One band of rows per thread.
                let ow = out.width;
                let per = out.height.div_ceil(workers.threads().min(out.height));
                workers.each(out.data.chunks_mut(per * ow).enumerate(), |_, (k, rows)| {
                    crate::image::warp_rgb8_rows(data, *width, *height, t, ow, k * per, rows)
                });
            }
            FrameView::Rgb {
                width,
                height,
                data,
            } => crate::image::warp_rgb8_to_gray(data, *width, *height, t, out),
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
        self.named().iter().map(|(_, ms)| ms).sum()
    }

    /// Each stage's name (as reports and the viewer show it) and time, in the
    /// order of a frame's steps.
    pub fn named(&self) -> [(&'static str, f64); 7] {
        [
            ("warp", self.warp_ms),
            ("jets", self.jets_ms),
            ("search", self.search_ms),
            ("adjust", self.adjust_ms),
            ("detect", self.detect_ms),
            ("fit", self.fit_ms),
            ("mouth", self.mouth_ms),
        ]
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
    /// The frame's region and jets were made ahead, beside the last frame's search
    /// ([`Tracker::track_view_ahead`](super::Tracker::track_view_ahead)).
    pub ahead: bool,
}
