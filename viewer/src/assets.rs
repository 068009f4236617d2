//! The project's default files (`assets/default/`) and loading what the command
//! line names, with messages that say what is missing and how to make it.

use std::path::{Path, PathBuf};

use mimic_formats::{Character, Enrollment, ExpressionModel};

/// The three default files and how to make each.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Asset {
    Enrollment,
    Model,
    Character,
}

impl Asset {
    pub fn file_name(self) -> &'static str {
        match self {
            Asset::Enrollment => "enrollment.npz",
            Asset::Model => "model.npz",
            Asset::Character => "character.json",
        }
    }

    pub fn flag(self) -> &'static str {
        match self {
            Asset::Enrollment => "--enrollment",
            Asset::Model => "--model",
            Asset::Character => "--character",
        }
    }

    /// How to make the file.
    pub fn how_to_make(self) -> &'static str {
        match self {
            Asset::Enrollment => {
                "make one with `tracker enroll VIDEO --frame 0 --points FACE.pts -o enrollment.npz` (points clicked on a frontal frame, e.g. in the annotator)"
            }
            Asset::Model => "make one with `modeler build SAMPLES… --scheme paper38 -o model.npz`",
            Asset::Character => "make one with `modeler prefill MEAN.json --model model.npz -o character.json` (or `modeler character`)",
        }
    }
}

/// Where default assets are looked for, in order: `$MIMIC_ASSETS`,
/// `<dir of the exe>/../../assets/default`, `./assets/default`.
pub fn asset_dirs() -> Vec<PathBuf> {
    let mut dirs = Vec::new();
    if let Some(d) = std::env::var_os("MIMIC_ASSETS") {
        if !d.is_empty() {
            dirs.push(PathBuf::from(d));
        }
    }
    if let Ok(exe) = std::env::current_exe() {
        if let Some(dir) = exe.parent() {
            dirs.push(dir.join("../../assets/default"));
        }
    }
    dirs.push(PathBuf::from("assets/default"));
    dirs
}

/// The first `dirs[i]/file` that exists, or a message naming where it was looked for.
pub fn find_in(dirs: &[PathBuf], asset: Asset) -> Result<PathBuf, String> {
    for d in dirs {
        let p = d.join(asset.file_name());
        if p.is_file() {
            return Ok(p);
        }
    }
    let looked: Vec<String> = dirs.iter().map(|d| d.join(asset.file_name()).display().to_string()).collect();
    Err(format!(
        "no {} given ({}) and no default {} (looked in {}); {}",
        asset.file_name().split('.').next().unwrap_or(""),
        asset.flag(),
        asset.file_name(),
        looked.join(", "),
        asset.how_to_make()
    ))
}

/// A path from the command line, or the default one.
#[derive(Clone, Debug, PartialEq)]
pub enum Choice {
    /// Named on the command line: failing to read it is an error of the command line.
    Given(PathBuf),
    /// Found among the defaults.
    Default(PathBuf),
    /// Neither: the message says what is missing and how to make it.
    Missing(String),
}

pub fn choose(given: Option<&Path>, dirs: &[PathBuf], asset: Asset) -> Choice {
    match given {
        Some(p) => Choice::Given(p.to_path_buf()),
        None => match find_in(dirs, asset) {
            Ok(p) => Choice::Default(p),
            Err(m) => Choice::Missing(m),
        },
    }
}

/// What the viewer has loaded at start, and what it has to tell the user.
#[derive(Default)]
pub struct Setup {
    pub enrollment: Option<(PathBuf, Enrollment)>,
    pub model: Option<(PathBuf, ExpressionModel)>,
    pub character: Option<(PathBuf, Character)>,
    /// Shown in the window (and printed on stderr): missing defaults, unusable files.
    pub notices: Vec<String>,
}

/// Loads the files. Files named on the command line that cannot be read are an
/// error (the caller exits non-zero); missing or bad defaults become notices.
pub fn load(
    enrollment: Option<&Path>,
    model: Option<&Path>,
    character: Option<&Path>,
    dirs: &[PathBuf],
    need_enrollment: bool,
) -> Result<Setup, String> {
    let mut setup = Setup::default();
    if need_enrollment {
        match choose(enrollment, dirs, Asset::Enrollment) {
            Choice::Given(p) => setup.enrollment = Some((p.clone(), Enrollment::read(&p, None).map_err(|e| e.to_string())?)),
            Choice::Default(p) => match Enrollment::read(&p, None) {
                Ok(e) => setup.enrollment = Some((p, e)),
                Err(e) => setup.notices.push(format!("cannot track: the default enrollment is unusable: {e}")),
            },
            Choice::Missing(m) => setup.notices.push(format!("cannot track without an enrollment: {m}")),
        }
    }
    match choose(model, dirs, Asset::Model) {
        Choice::Given(p) => setup.model = Some((p.clone(), ExpressionModel::read(&p, None).map_err(|e| e.to_string())?)),
        Choice::Default(p) => match ExpressionModel::read(&p, None) {
            Ok(m) => setup.model = Some((p, m)),
            Err(e) => setup.notices.push(format!("no expression model: the default is unusable: {e}")),
        },
        Choice::Missing(m) => setup.notices.push(format!("no expression model, so no expression vector and no imitation: {m}")),
    }
    match choose(character, dirs, Asset::Character) {
        Choice::Given(p) => setup.character = Some((p.clone(), Character::read(&p).map_err(|e| e.to_string())?)),
        Choice::Default(p) => match Character::read(&p) {
            Ok(c) => setup.character = Some((p, c)),
            Err(e) => setup.notices.push(format!("no character: the default is unusable: {e}")),
        },
        Choice::Missing(m) => setup.notices.push(format!("no character to imitate: {m}")),
    }
    // A model in another scheme than the enrollment cannot be used with it.
    if let (Some((ep, e)), Some((mp, m))) = (&setup.enrollment, &setup.model) {
        if m.scheme.name != e.scheme.name || m.scheme.len() != e.scheme.len() {
            let msg = format!(
                "{}: the model is in scheme '{}' ({} points) but the enrollment {} is in '{}' ({} points)",
                mp.display(),
                m.scheme.name,
                m.scheme.len(),
                ep.display(),
                e.scheme.name,
                e.scheme.len()
            );
            if model.is_some() {
                return Err(msg);
            }
            setup.notices.push(format!("the default model is not used: {msg}"));
            setup.model = None;
        }
    }
    Ok(setup)
}
