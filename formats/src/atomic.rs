//! Atomic writes (SPEC.md, "Conventions": writers write a temporary file in the
//! target's folder, flush and sync it, then rename it over the target, so that a
//! crash leaves the old file or the new one, never half of one).

use std::io::Write;
use std::path::Path;

use crate::error::{FormatError, Result};

/// The folder a temporary file for `path` goes in: the target's own folder, so
/// that the final rename never crosses file systems.
pub(crate) fn parent_dir(path: &Path) -> &Path {
    match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    }
}

/// Creates a temporary file beside `path`.
pub(crate) fn temp_beside(path: &Path) -> Result<tempfile::NamedTempFile> {
    let dir = parent_dir(path);
    tempfile::Builder::new()
        .prefix(".mimic-tmp-")
        .tempfile_in(dir)
        .map_err(|e| FormatError::io(path, "a writable folder", &e))
}

/// Syncs a finished temporary file and renames it over `path`.
pub(crate) fn persist(tmp: tempfile::NamedTempFile, path: &Path) -> Result<()> {
    // Temporary files are created owner-only; a saved file should have the
    // permissions of the one it replaces, or the usual ones for a new file.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        let mode = std::fs::metadata(path)
            .map(|m| m.permissions().mode() & 0o7777)
            .unwrap_or(0o644);
        let _ = tmp
            .as_file()
            .set_permissions(std::fs::Permissions::from_mode(mode));
    }
    tmp.as_file()
        .sync_all()
        .map_err(|e| FormatError::io(path, "a file that can be synced", &e))?;
    tmp.persist(path)
        .map_err(|e| FormatError::io(path, "a file that can be renamed into place", &e.error))?;
    Ok(())
}

/// Writes `bytes` to `path` atomically. On any error the old `path`, if there
/// was one, is left untouched and the temporary file is removed.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> Result<()> {
    let mut tmp = temp_beside(path)?;
    tmp.write_all(bytes)
        .and_then(|_| tmp.flush())
        .map_err(|e| FormatError::io(path, "a writable file", &e))?;
    persist(tmp, path)
}

/// Builds a file's bytes for `path` and writes them atomically once `read_back`
/// (the format's own reader) accepts them, so that a writer never leaves a file
/// its reader would refuse. Both closures get the name errors give the file.
pub(crate) fn write_checked<T>(
    path: &Path,
    to_bytes: impl FnOnce(&str) -> Result<Vec<u8>>,
    read_back: impl FnOnce(&[u8], &str) -> Result<T>,
) -> Result<()> {
    let name = path.display().to_string();
    let b = to_bytes(&name)?;
    read_back(&b, &name)?;
    write_atomic(path, &b)
}
