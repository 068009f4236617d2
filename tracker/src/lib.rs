//! The paper's tracker: Gabor jets, saccadic search, model-based adjustment, imitation.
//!
//! The core never opens files or cameras: frames come in as pixel buffers.

pub mod cpu;
pub mod image;
pub mod kernels;
pub mod gabor;
pub mod jet;
pub mod distinctiveness;
pub mod search;
pub mod align;
pub mod sampling;
pub mod model;
pub mod convert;
pub mod imitate;
pub mod render;
pub mod render3d;
pub mod character_view;
pub mod sink;
pub mod pipeline;
pub use pipeline::detect;
pub mod mouth;
pub mod metrics;
pub mod face;
pub mod auto;

// The I/O edge: the only modules that open files or devices.
pub mod source;
pub mod assets;
pub mod load;

// Test and benchmark support: faces drawn with known landmarks.
pub mod synthetic;
