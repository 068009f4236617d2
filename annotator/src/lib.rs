//! The annotator: enroll a person (click feature points), curate training
//! samples from a track, and author a character's 2m+1 sketches.
//!
//! Each mode is a struct with its state and a `ui(&mut self, ui)`; the window
//! (`app::AnnotatorApp`) and the egui_kittest tests drive the same `ui`. The
//! modes hold no face math: jets, tracking, alignment and imitation come from
//! `mimic_tracker`, files from `mimic_formats`.

pub mod app;
pub mod common;
pub mod curate;
pub mod editing;
pub mod enroll;
pub mod io;
pub mod sketch;
pub mod view;
