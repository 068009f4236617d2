//! `mimic_tracker`, the Python module: the tracker, the imitator and the renderer
//! of the `mimic-tracker` crate on numpy arrays, for notebooks and the modeler.
//!
//! A thin wrapper: every number it returns is computed by the tracker crate (the
//! math lives there once). What it adds is the translation between numpy arrays
//! and the crate's buffers, and errors as Python exceptions instead of panics.

use pyo3::prelude::*;

mod arrays;
mod character;
mod errors;
mod support;
mod tracking;

#[pymodule(name = "mimic_tracker")]
fn mimic_tracker_module(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    m.add_class::<tracking::Tracker>()?;
    m.add_class::<tracking::TrackResult>()?;
    m.add_class::<character::Character>()?;
    m.add_function(wrap_pyfunction!(character::render, m)?)?;
    m.add_function(wrap_pyfunction!(character::draw_strokes, m)?)?;
    m.add_function(wrap_pyfunction!(support::synthetic_face, m)?)?;
    m.add_function(wrap_pyfunction!(support::enroll, m)?)?;
    Ok(())
}
