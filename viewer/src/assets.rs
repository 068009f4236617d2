//! The viewer's own default: the character it imitates with. Everything the
//! tracker is made of (enrollment, expression model, scheme, the fit's networks)
//! is found by `mimic_tracker::load`, the one way every tool makes a tracker.

use std::path::{Path, PathBuf};

use mimic_formats::{Character, ExpressionModel};

/// The default character's file name.
pub const CHARACTER: &str = mimic_tracker::assets::CHARACTER;

/// How to make a character.
pub const HOW_TO_MAKE_CHARACTER: &str =
    "make one with `modeler prefill MEAN.json --model model.npz -o character.json` (or `modeler character`)";

/// Where defaults are looked for, in order (the tracker's own search:
/// `$MIMIC_ASSETS`, `<dir of the exe>/../../assets/default`, `./assets/default`).
pub fn asset_dirs() -> Vec<PathBuf> {
    mimic_tracker::assets::search_dirs()
        .into_iter()
        .filter(|d| !d.as_os_str().is_empty())
        .collect()
}

/// The first `dirs[i]/character.json` that exists, or a message naming where it
/// was looked for and how to make one.
pub fn find_character(dirs: &[PathBuf]) -> Result<PathBuf, String> {
    for d in dirs {
        let p = d.join(CHARACTER);
        if p.is_file() {
            // Shown in the window: without the `..` of the search folders.
            return Ok(p.canonicalize().unwrap_or(p));
        }
    }
    let looked: Vec<String> = dirs
        .iter()
        .map(|d| d.join(CHARACTER).display().to_string())
        .collect();
    Err(format!("no character given (--character) and no default {CHARACTER} (looked in {}); {HOW_TO_MAKE_CHARACTER}", looked.join(", ")))
}

/// A character and the file it came from.
pub type CharacterFile = (PathBuf, Character);

/// The character to start with, and what to tell the user. A file named on the
/// command line that cannot be read is an error (the caller exits non-zero); a
/// missing or bad default is a notice.
pub fn load_character(
    given: Option<&Path>,
    dirs: &[PathBuf],
) -> Result<(Option<CharacterFile>, Vec<String>), String> {
    load_character_for(given, dirs, None)
}

/// [`load_character`] for the face model `model`, which a glTF head given
/// (`--character head.glb`) needs to be read ([`read_character`]).
pub fn load_character_for(
    given: Option<&Path>,
    dirs: &[PathBuf],
    model: Option<&ExpressionModel>,
) -> Result<(Option<CharacterFile>, Vec<String>), String> {
    match given {
        Some(p) => Ok((Some((p.to_path_buf(), read_character(p, model)?)), vec![])),
        None => match find_character(dirs) {
            Ok(p) => match Character::read(&p) {
                Ok(c) => Ok((Some((p, c)), vec![])),
                Err(e) => Ok((
                    None,
                    vec![format!("no character: the default is unusable: {e}")],
                )),
            },
            Err(m) => Ok((None, vec![format!("no character to imitate: {m}")])),
        },
    }
}

/// A character file: a character JSON, or a glTF head (`.glb`, `.gltf`) read
/// for `model` with its imitation made (`mimic_tracker::load::read_character`),
/// which needs the model.
pub fn read_character(path: &Path, model: Option<&ExpressionModel>) -> Result<Character, String> {
    match model {
        Some(m) => mimic_tracker::load::read_character(path, m),
        None if mimic_formats::gltf::is_gltf(path) => Err(format!(
            "{}: a glTF head needs an expression model (--model) to be read",
            path.display()
        )),
        None => Character::read(path).map_err(|e| e.to_string()),
    }
}
