//! How the crate's errors reach Python: one-line messages (they already name the
//! file and the field) as `ValueError`, a missing file as `FileNotFoundError`, and
//! a panic, should one happen, as a `RuntimeError` rather than pyo3's
//! `PanicException` (which escapes `except Exception`).

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::path::Path;

use pyo3::exceptions::{PyFileNotFoundError, PyRuntimeError, PyValueError};
use pyo3::PyErr;

pub fn value_error(message: impl Into<String>) -> PyErr {
    PyValueError::new_err(message.into())
}

/// `FileNotFoundError` for a path the user gave that is not there (`what`: the
/// argument, e.g. "enrollment"), before the crate's reader says it less directly.
pub fn require_file(path: &Path, what: &str) -> Result<(), PyErr> {
    if path.is_file() {
        Ok(())
    } else if path.exists() {
        Err(value_error(format!(
            "{}: {what}: expected a file, found a folder",
            path.display()
        )))
    } else {
        Err(PyFileNotFoundError::new_err(format!(
            "{}: {what}: no such file",
            path.display()
        )))
    }
}

/// Runs `f`, turning a panic into a `RuntimeError` naming `what` was being done.
pub fn guarded<T>(what: &str, f: impl FnOnce() -> Result<T, PyErr>) -> Result<T, PyErr> {
    match catch_unwind(AssertUnwindSafe(f)) {
        Ok(r) => r,
        Err(payload) => {
            let detail = payload
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| payload.downcast_ref::<&str>().copied())
                .unwrap_or("no message");
            Err(PyRuntimeError::new_err(format!(
                "mimic_tracker: internal error while {what}: {detail}"
            )))
        }
    }
}
