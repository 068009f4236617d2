//! The paper's tracker: Gabor jets, saccadic search, model-based adjustment, imitation.
//!
//! The core never opens files or cameras: frames come in as pixel buffers.
//!
//! The folders show the architecture: the method at the top level (jets, search,
//! alignment, the models, the mouth, the pipeline, imitation and drawing), the I/O
//! edge in `io/` (frame sources, sinks, the embedded defaults, loading a tracker
//! or a character from files) and test support in `testing/` (synthetic faces,
//! behind the `synthetic` feature).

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
pub mod workers;
pub use pipeline::detect;
pub mod auto;
pub mod face;
pub mod metrics;
pub mod mouth;
pub mod osc;

// The I/O edge (`io/`): the only modules that open files, devices or sockets.
// Re-exported at the top, where every tool has always reached them.
pub mod io;
pub use io::{assets, load, sink, source};

// Test and benchmark support (`testing/`): faces drawn with known landmarks. Behind
// a feature so that the shipping library and binary carry none of it.
#[cfg(feature = "synthetic")]
pub mod testing;
#[cfg(feature = "synthetic")]
pub use testing::synthetic;
