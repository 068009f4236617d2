//! Imitation per frame (sec. 3.3): the tracked expression e, rebuilt in the
//! character's model, with the head's pose carried over.
//!
//! Steps 1–2 of the paper (align, decompose) happen in the tracker's model-based
//! adjustment, which yields e and the alignment; this turns them into the
//! character's landmarks: step 3 (reconstruct under the character's model) and
//! step 4 (inverse-align), the latter as a pose *transfer* relative to the first
//! tracked frame, so that the character stays on its canvas.

use crate::convert::face_pose;
use crate::model::imitation::{FacePose, Imitation, PoseTransfer};
use crate::pipeline::{FrameResult, TrackerParams};

pub struct Imitator {
    imitation: Imitation,
    face_sigma: Vec<f64>,
    canvas: [f64; 2],
    transfer: Option<PoseTransfer>,
    /// Carry the head's roll, scale and position into the character.
    pub follow_pose: bool,
    shape: Vec<f64>,
    has_shape: bool,
}

impl Imitator {
    /// `face_sigma`: σ^V_i = √λ_i of the face's expression model; `canvas`: the
    /// character's drawing area (its centre is the centre of pose transfer).
    pub fn new(imitation: Imitation, face_sigma: Vec<f64>, canvas: [f64; 2]) -> Imitator {
        let shape = imitation.mean().to_vec();
        Imitator {
            imitation,
            face_sigma,
            canvas,
            transfer: None,
            follow_pose: true,
            shape,
            has_shape: false,
        }
    }

    pub fn dims(&self) -> usize {
        self.imitation.dims()
    }

    /// The character at rest (e = 0, no pose change).
    pub fn rest_shape(&self) -> &[f64] {
        self.imitation.mean()
    }

    /// Forgets the reference pose: the next tracked frame becomes it.
    pub fn reset_pose(&mut self) {
        self.transfer = None;
    }

    /// Updates the character from one tracked frame; a lost frame keeps the last
    /// shape. Returns the shape (l·dims, character pixels).
    pub fn update(&mut self, result: &FrameResult, params: &TrackerParams) -> &[f64] {
        if let (true, Some(e)) = (result.success, result.e.as_ref()) {
            self.imitation
                .character_shape_into(e, &self.face_sigma, &mut self.shape);
            let pose: FacePose = face_pose(&result.pose, params);
            if self.follow_pose {
                let canvas_centre = [self.canvas[0] / 2.0, self.canvas[1] / 2.0];
                let size = self.imitation.size();
                let transfer = *self
                    .transfer
                    .get_or_insert_with(|| PoseTransfer::new(pose, canvas_centre, size));
                transfer.apply(&pose, &mut self.shape, self.imitation.dims());
            }
            self.has_shape = true;
        }
        &self.shape
    }

    /// The character for expression `e` with the head moved from `reference` to
    /// `current` (none: the rest pose), without touching the imitator's state:
    /// for callers that keep the reference pose themselves (l·dims, character pixels).
    pub fn shape_for(&self, e: &[f64], pose: Option<(&FacePose, &FacePose)>) -> Vec<f64> {
        let mut shape = self.imitation.character_shape(e, &self.face_sigma);
        if let Some((reference, current)) = pose {
            let canvas_centre = [self.canvas[0] / 2.0, self.canvas[1] / 2.0];
            PoseTransfer::new(*reference, canvas_centre, self.imitation.size()).apply(
                current,
                &mut shape,
                self.imitation.dims(),
            );
        }
        shape
    }

    /// The last shape, and whether any frame has set it yet.
    pub fn shape(&self) -> (&[f64], bool) {
        (&self.shape, self.has_shape)
    }
}
