//! The embedded defaults (`assets/default/`: enrollment, expression model,
//! characters), which `tracker track` and the viewer use when a flag is left out.
//!
//! Looked up, in order: `$MIMIC_ASSETS`, `<the executable's folder>/../../assets/default`
//! (a cargo build inside the repository), `./assets/default`.

use std::path::PathBuf;

/// The default enrollment, expression model and character file names.
pub const ENROLLMENT: &str = "enrollment.npz";
pub const MODEL: &str = "model.npz";
pub const CHARACTER: &str = "character.json";

/// Folders searched for defaults, in order.
pub fn search_dirs() -> Vec<PathBuf> {
    let mut dirs = vec![];
    if let Some(d) = std::env::var_os("MIMIC_ASSETS") {
        dirs.push(PathBuf::from(d));
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(bin) = exe.parent() {
            dirs.push(bin.join("../../assets/default"));
        }
    }
    dirs.push(PathBuf::from("assets/default"));
    dirs
}

/// The first existing default file of this name.
pub fn find(name: &str) -> Option<PathBuf> {
    search_dirs().into_iter().map(|d| d.join(name)).find(|p| p.is_file())
}

/// [`find`], or an error saying where it looked and how to make one.
pub fn require(name: &str, what: &str, how: &str) -> Result<PathBuf, String> {
    find(name).ok_or_else(|| {
        let looked: Vec<String> = search_dirs().iter().map(|d| d.display().to_string()).collect();
        format!("no {what} given and no default {name} found (looked in {}); {how}", looked.join(", "))
    })
}
