//! Readers and writers for every mimic file format (see `SPEC.md`).
//!
//! One module per format; every reader validates everything SPEC.md says and
//! returns a [`FormatError`] naming the file, the field and what was expected;
//! no reader panics on any input. Every writer checks that what it wrote reads
//! back, and writes atomically ([`atomic`]).

pub mod any;
pub mod atomic;
pub mod character;
pub mod compare;
pub mod enrollment;
pub mod error;
pub mod expression_model;
pub mod fit_features;
pub mod gltf;
mod json;
pub mod landmark_map;
mod npz;
pub mod packet;
pub mod points;
pub mod ref68;
pub mod samples;
pub mod scheme;
pub mod track;

pub use any::{AnyFile, Kind};
pub use character::{Character, Imitation, ModelRef, Sketch, Slot, Stroke};
pub use enrollment::{Enrollment, EnrollmentView, Jet};
pub use error::{FormatError, Result};
pub use expression_model::ExpressionModel;
pub use fit_features::FitFeatures;
pub use landmark_map::{LandmarkMap, Refinement};
pub use packet::Packet;
pub use points::{ImageRef, Points, PointsFormat};
pub use ref68::{Ref68, Ref68Frame};
pub use samples::{Sample, SampleSet, SampleSource, SampleStatus};
pub use scheme::{Line, Scheme, SchemePoint};
pub use track::{Pose, Track, TrackHeader, TrackRow, TrackWriter};

/// The one version of every format in this spec.
pub const VERSION: i64 = 1;
