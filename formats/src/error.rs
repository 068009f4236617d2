//! The one error type of the crate (SPEC.md, "Conventions that hold for every file":
//! errors name the file, the field and what was expected).

use std::fmt::Display;
use std::path::Path;

/// A file that does not follow SPEC.md, or could not be read or written.
///
/// `path` is the file as the caller named it (or a name given to `from_bytes`),
/// `field` the field path inside it (`samples[3].points[12]`; `(file)` for the file
/// itself: I/O errors, truncated or corrupt containers), `expected` and `found`
/// are short human-readable descriptions.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("{path}: field '{field}': expected {expected}, found {found}")]
pub struct FormatError {
    pub path: String,
    pub field: String,
    pub expected: String,
    pub found: String,
}

/// Field name used for errors about the file as a whole (I/O, container damage).
pub const FILE_FIELD: &str = "(file)";

impl FormatError {
    pub fn new(
        path: impl Display,
        field: impl Display,
        expected: impl Display,
        found: impl Display,
    ) -> Self {
        FormatError {
            path: path.to_string(),
            field: field.to_string(),
            expected: expected.to_string(),
            found: found.to_string(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: &Path, expected: &str, err: &std::io::Error) -> Self {
        FormatError::new(path.display(), FILE_FIELD, expected, err)
    }

    /// The same error, reported against another file name (used when data read
    /// from bytes is attributed to a file, or a scheme error to the file using it).
    pub fn with_path(mut self, path: impl Display) -> Self {
        self.path = path.to_string();
        self
    }

    /// The same error with `prefix.` put before the field path.
    pub fn in_field(mut self, prefix: &str) -> Self {
        if !prefix.is_empty() {
            self.field = if self.field.is_empty() || self.field == FILE_FIELD {
                prefix.to_string()
            } else if self.field.starts_with('[') {
                format!("{prefix}{}", self.field)
            } else {
                format!("{prefix}.{}", self.field)
            };
        }
        self
    }
}

/// Result with [`FormatError`].
pub type Result<T> = std::result::Result<T, FormatError>;

/// Context for building errors about one file: carries its display name.
#[derive(Debug, Clone)]
pub(crate) struct Ctx {
    pub path: String,
}

impl Ctx {
    pub fn new(path: impl Display) -> Self {
        Ctx {
            path: path.to_string(),
        }
    }

    pub fn err(
        &self,
        field: impl Display,
        expected: impl Display,
        found: impl Display,
    ) -> FormatError {
        FormatError::new(&self.path, field, expected, found)
    }
}

/// Reads a whole file, mapping I/O errors to [`FormatError`].
pub(crate) fn read_file(path: &Path) -> Result<Vec<u8>> {
    std::fs::read(path).map_err(|e| FormatError::io(path, "a readable file", &e))
}

/// Reads a file and parses it with `from_bytes`, which gets the name errors give the file.
pub(crate) fn read_with<T>(
    path: &Path,
    from_bytes: impl FnOnce(&[u8], &str) -> Result<T>,
) -> Result<T> {
    from_bytes(&read_file(path)?, &path.display().to_string())
}

/// Joins field path parts: `join("samples[3]", "points")` = `samples[3].points`.
pub(crate) fn join(prefix: &str, key: &str) -> String {
    if prefix.is_empty() {
        key.to_string()
    } else {
        format!("{prefix}.{key}")
    }
}

/// `idx("points", 3)` = `points[3]`.
pub(crate) fn idx(prefix: &str, i: usize) -> String {
    format!("{prefix}[{i}]")
}
