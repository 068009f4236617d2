//! The embedded defaults (`assets/default/`: enrollment, expression model,
//! characters), which `tracker track` and the viewer use when a flag is left out.
//!
//! Looked up, in order: `$MIMIC_ASSETS`, `<the executable's folder>/../../assets/default`
//! (a cargo build inside the repository), `./assets/default`, and the repository the
//! crate was built from.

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
    // Where this crate was built from: tests and `cargo run` inside the repository.
    dirs.push(PathBuf::from(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../assets/default"
    )));
    dirs
}

/// The default expression model of a scheme: `model_<scheme>.npz`, else
/// `model.npz` (paper38). The rule every tool follows.
pub fn default_model(scheme: Option<&str>) -> Option<PathBuf> {
    scheme
        .and_then(|n| find(&format!("model_{n}.npz")))
        .or_else(|| find(MODEL))
}

/// The first existing default file of this name.
pub fn find(name: &str) -> Option<PathBuf> {
    search_dirs()
        .into_iter()
        .map(|d| d.join(name))
        .find(|p| p.is_file())
}

/// [`find`], or an error saying where it looked and how to make one.
pub fn require(name: &str, what: &str, how: &str) -> Result<PathBuf, String> {
    find(name).ok_or_else(|| {
        let looked: Vec<String> = search_dirs()
            .iter()
            .map(|d| d.display().to_string())
            .collect();
        format!(
            "no {what} given and no default {name} found (looked in {}); {how}",
            looked.join(", ")
        )
    })
}

/// The person-independent fit's files: the face detectors, the face mesh and the
/// map from the mesh to the iBUG points (see assets/default/MODELS.md).
pub const DETECTOR_SHORT: &str = "face_detection_short_range.onnx";
pub const DETECTOR_FULL: &str = "face_detection_full_range.onnx";
pub const MESH: &str = "face_landmark.onnx";
pub const FIT_MAP: &str = "fit.npz";

/// The default landmark map's path (assets/default/fit.npz).
pub fn default_fit_map() -> Result<PathBuf, String> {
    require(
        FIT_MAP,
        "landmark map",
        "make it with scripts/make_defaults (see the README)",
    )
}

/// The face finder from the embedded defaults (`map`: another landmark map file
/// instead of the default one). The one way every tool makes it.
pub fn face_finder(
    map: Option<&std::path::Path>,
) -> Result<crate::face::finder::FaceFinder, String> {
    let how = "the person-independent fit's files come with the repository (assets/default; see MODELS.md)";
    let read = |name: &str| -> Result<Vec<u8>, String> {
        let p = require(name, name, how)?;
        std::fs::read(&p).map_err(|e| format!("{}: cannot read: {e}", p.display()))
    };
    let short = read(DETECTOR_SHORT)?;
    let full = read(DETECTOR_FULL)?;
    let mesh = read(MESH)?;
    let map_path = match map {
        Some(p) => p.to_path_buf(),
        None => default_fit_map()?,
    };
    let file = mimic_formats::LandmarkMap::read(&map_path, None).map_err(|e| e.to_string())?;
    let map =
        crate::convert::landmark_map(&file).map_err(|e| format!("{}: {e}", map_path.display()))?;
    let refiner =
        crate::convert::refiner(&file).map_err(|e| format!("{}: {e}", map_path.display()))?;
    crate::face::finder::FaceFinder::new(crate::face::finder::FinderFiles {
        detector_short: &short,
        detector_full: Some(&full),
        mesh: &mesh,
        map,
        refiner,
    })
}
