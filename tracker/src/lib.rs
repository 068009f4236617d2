//! The paper's tracker: Gabor jets, saccadic search, model-based adjustment, imitation.
//!
//! The core never opens files or cameras: frames come in as pixel buffers.

pub mod align;
pub mod character_view;
pub mod convert;
pub mod cpu;
pub mod distinctiveness;
pub mod gabor;
pub mod image;
pub mod imitate;
pub mod jet;
pub mod kernels;
pub mod model;
pub mod pipeline;
pub mod render;
pub mod render3d;
pub mod sampling;
pub mod search;
pub mod sink;
pub use pipeline::detect;
pub mod auto;
pub mod face;
pub mod metrics;
pub mod mouth;
pub mod osc;

// The I/O edge: the only modules that open files or devices.
pub mod assets;
pub mod load;
pub mod source;

// Test and benchmark support: faces drawn with known landmarks. Behind a feature so
// that the shipping library and binary carry none of it.
#[cfg(feature = "synthetic")]
pub mod synthetic;
