//! The one way in: a ready tracker from files (enrollment, expression model,
//! scheme, the fit's networks), with the embedded defaults for what is left out,
//! and a ready character ([`load_character`]). Every binary and GUI makes its
//! tracker and its characters here, so they agree on the defaults and conventions.
//!
//! Part of the I/O edge (it reads files); the tracking core stays file-free.

use std::path::{Path, PathBuf};

use mimic_formats::{Character, Enrollment, ExpressionModel as ModelFile, Scheme};

use crate::assets;
use crate::auto::{AutoTracker, FaceTracker};
use crate::character_view::LoadedCharacter;
use crate::convert;
use crate::gabor::GaborParams;
use crate::pipeline::{Tracker, TrackerParams};

/// Which expression model.
#[derive(Clone, Debug, Default, PartialEq)]
pub enum ModelChoice {
    /// The embedded default, if its scheme fits (else none, with a notice).
    #[default]
    Default,
    Path(PathBuf),
    None,
}

/// What to build a tracker from.
#[derive(Clone, Debug, Default)]
pub struct TrackerFiles {
    /// The person's enrollment; none: learnt from the video (needs the fit).
    pub enrollment: Option<PathBuf>,
    pub model: ModelChoice,
    /// Scheme when there is no enrollment (default: the model's, else paper38).
    pub scheme: Option<String>,
    /// Another landmark map than the default one.
    pub fit_map: Option<PathBuf>,
    /// Use the person-independent fit (detection, learning, verification);
    /// false: the paper's tracker alone (needs an enrollment).
    pub fit: bool,
}

/// A ready tracker and what it was made of.
pub struct Loaded {
    pub tracker: FaceTracker,
    pub scheme: Scheme,
    /// The model file (before any re-centring) and its path.
    pub model: Option<(ModelFile, PathBuf)>,
    /// One line each: what was chosen for the user (a default skipped, …).
    pub notices: Vec<String>,
}

/// The scheme a tracker from these files works in: the enrollment's, else the
/// one asked for, else the model's, else paper38.
pub fn scheme_for(files: &TrackerFiles) -> Result<Scheme, String> {
    if let Some(p) = &files.enrollment {
        return Ok(Enrollment::read(p, None).map_err(|e| e.to_string())?.scheme);
    }
    if let Some(s) = &files.scheme {
        return Scheme::from_name_or_path(s).map_err(|e| e.to_string());
    }
    let model = match &files.model {
        ModelChoice::Path(p) => Some(p.clone()),
        ModelChoice::Default => assets::find(assets::MODEL),
        ModelChoice::None => None,
    };
    match model {
        Some(p) => Ok(ModelFile::read(&p, None).map_err(|e| e.to_string())?.scheme),
        None => Scheme::builtin("paper38")
            .ok_or_else(|| "the built-in scheme paper38 is missing".to_string()),
    }
}

/// Builds the tracker. Errors are one line naming the file and what is wrong.
pub fn load_tracker(files: &TrackerFiles, params: TrackerParams) -> Result<Loaded, String> {
    let mut notices = vec![];
    let enrollment = read_enrollment(files)?;
    let explicit_scheme = match &files.scheme {
        Some(s) => Some(Scheme::from_name_or_path(s).map_err(|e| e.to_string())?),
        None => None,
    };
    if let (Some((e, p)), Some(s)) = (&enrollment, &explicit_scheme) {
        if e.scheme.name != s.name || e.scheme.len() != s.len() {
            return Err(format!(
                "{}: the enrollment is in scheme '{}', not the --scheme '{}'",
                p.display(),
                e.scheme.name,
                s.name
            ));
        }
    }
    let model = read_model(files, &enrollment, &explicit_scheme)?;
    // The scheme: the enrollment's, else the one asked for, else the model's, else paper38.
    let scheme = match (&enrollment, &explicit_scheme, &model) {
        (Some((e, _)), _, _) => e.scheme.clone(),
        (None, Some(s), _) => s.clone(),
        (None, None, Some((m, _))) => m.scheme.clone(),
        (None, None, None) => {
            Scheme::builtin("paper38").ok_or("the built-in scheme paper38 is missing")?
        }
    };
    let model = model_in_scheme(model, &scheme, files, &mut notices)?;
    let tracker_model = match &model {
        Some((m, p)) => {
            Some(convert::expression_model(m).map_err(|e| format!("{}: {e}", p.display()))?)
        }
        None => None,
    };
    let reference = match &enrollment {
        Some((e, p)) => Some((
            convert::reference(e, &params).map_err(|err| format!("{}: {err}", p.display()))?,
            convert::gabor_params(e).map_err(|err| format!("{}: {err}", p.display()))?,
        )),
        None => None,
    };
    let tracker = build_tracker(
        files,
        &scheme,
        tracker_model,
        reference,
        params,
        &mut notices,
    )?;
    Ok(Loaded {
        tracker,
        scheme,
        model,
        notices,
    })
}

fn read_enrollment(files: &TrackerFiles) -> Result<Option<(Enrollment, PathBuf)>, String> {
    Ok(match &files.enrollment {
        Some(p) => Some((
            Enrollment::read(p, None).map_err(|e| e.to_string())?,
            p.clone(),
        )),
        None => None,
    })
}

/// The model file asked for; for the default, the one of the enrollment's (else
/// the asked-for) scheme when there is one.
fn read_model(
    files: &TrackerFiles,
    enrollment: &Option<(Enrollment, PathBuf)>,
    explicit_scheme: &Option<Scheme>,
) -> Result<Option<(ModelFile, PathBuf)>, String> {
    Ok(match &files.model {
        ModelChoice::None => None,
        ModelChoice::Path(p) => Some((
            ModelFile::read(p, None).map_err(|e| e.to_string())?,
            p.clone(),
        )),
        ModelChoice::Default => {
            // The default model of the scheme asked for (model_<scheme>.npz), else model.npz.
            let wanted = enrollment
                .as_ref()
                .map(|(e, _)| e.scheme.name.clone())
                .or(explicit_scheme.as_ref().map(|s| s.name.clone()));
            let path = assets::default_model(wanted.as_deref());
            match path {
                Some(p) => Some((ModelFile::read(&p, None).map_err(|e| e.to_string())?, p)),
                None => None,
            }
        }
    })
}

/// The model, if it is in the tracker's scheme. A default in another scheme is
/// dropped with a notice; a model the user named is an error.
fn model_in_scheme(
    model: Option<(ModelFile, PathBuf)>,
    scheme: &Scheme,
    files: &TrackerFiles,
    notices: &mut Vec<String>,
) -> Result<Option<(ModelFile, PathBuf)>, String> {
    Ok(match model {
        Some((m, p)) if m.scheme.name != scheme.name || m.scheme.len() != scheme.len() => {
            let msg = format!(
                "{}: the model is in scheme '{}' ({} points) but the tracker's is '{}' ({} points)",
                p.display(),
                m.scheme.name,
                m.scheme.len(),
                scheme.name,
                scheme.len()
            );
            if files.model == ModelChoice::Default {
                notices.push(format!(
                    "{msg}: tracking without a model (give --model for one in '{}')",
                    scheme.name
                ));
                None
            } else {
                return Err(msg);
            }
        }
        m => m,
    })
}

/// The automatic front end when the fit is asked for and can place the scheme's
/// points (or there is no enrollment to do without it), else the paper's tracker.
fn build_tracker(
    files: &TrackerFiles,
    scheme: &Scheme,
    tracker_model: Option<crate::model::ExpressionModel>,
    reference: Option<(crate::pipeline::Reference, GaborParams)>,
    params: TrackerParams,
    notices: &mut Vec<String>,
) -> Result<FaceTracker, String> {
    let fittable = scheme.points.iter().all(|p| p.ibug68.is_some())
        && crate::metrics::eye_corners(scheme).is_some();
    let fit = files.fit && (fittable || reference.is_none());
    if files.fit && !fit {
        notices.push(format!(
            "scheme '{}' has points without iBUG-68 correspondences: the person-independent fit cannot place them, so the enrolled jets alone find and follow the face",
            scheme.name
        ));
    }
    Ok(if fit {
        let finder = assets::face_finder(files.fit_map.as_deref())?;
        let (reference, gabor) = match reference {
            Some((r, g)) => (Some(r), g),
            None => (None, GaborParams::default()),
        };
        let auto = AutoTracker::new(
            finder,
            scheme.clone(),
            tracker_model,
            params,
            gabor,
            reference,
        )
        .map_err(|e| e.to_string())?;
        FaceTracker::Auto(Box::new(auto))
    } else {
        let Some((reference, gabor)) = reference else {
            return Err(
                "the paper's tracker alone (--no-fit) needs the person's --enrollment".into(),
            );
        };
        let mut t =
            Tracker::new(reference, tracker_model, params, gabor).map_err(|e| e.to_string())?;
        t.set_scheme(scheme);
        FaceTracker::Jets(Box::new(t))
    })
}

/// Starts `tracker` from the points of a file (`--init`: `.pts`, `.ljson` or a
/// points JSON in `scheme`); every point must be placed.
pub fn init_from_file(
    tracker: &mut FaceTracker,
    path: &Path,
    scheme: &Scheme,
) -> Result<(), String> {
    let pts = mimic_formats::Points::read_any(path, Some(scheme)).map_err(|e| e.to_string())?;
    let placed = pts
        .placed()
        .ok_or_else(|| format!("{}: not every point is placed", path.display()))?;
    tracker
        .init(&placed)
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes the views a tracker learnt as an enrollment (`--save-enrollment`).
/// Errors when there are none.
pub fn save_views(
    tracker: &FaceTracker,
    scheme: &Scheme,
    source: &str,
    path: &Path,
) -> Result<usize, String> {
    if !tracker.learns() {
        return Err(format!(
            "{}: not written: the tracker learns nothing from the video when an enrollment is given (or with --no-fit)",
            path.display()
        ));
    }
    let views = tracker.views();
    if views.is_empty() {
        return Err(format!(
            "{}: not written: no frame was good enough to enroll from (a frontal, neutral face the fit is sure of)",
            path.display()
        ));
    }
    let e = convert::enrollment_of_views(scheme, views, source);
    e.write(path).map_err(|e| e.to_string())?;
    Ok(views.len())
}

/// The one way in for characters: reads a character file and makes it ready to
/// imitate the face of `model` and to draw (2D or 3D, the 3D axis convention
/// applied). Errors are one line naming the file, the field and what was expected
/// (see [`LoadedCharacter::from_character`]).
/// A `.glb`/`.gltf` head (SPEC.md, "glTF characters") is read through
/// [`mimic_formats::gltf`] and its imitation made here ([`read_character`]).
pub fn load_character(path: &Path, model: &ModelFile) -> Result<LoadedCharacter, String> {
    let character = read_character(path, model)?;
    LoadedCharacter::from_character(character, path, model)
}

/// The character file as it is on disk (3D vertices y-up): a character JSON as
/// written, or a glTF head (`.glb`, `.gltf`) read through [`mimic_formats::gltf`]
/// for `model` (its m picks the morph targets) with its imitation model made from
/// the sketches (eq. 11–12, unaligned: a mesh's sketches share one frame), as
/// `modeler character3d HEAD.glb` makes it. Errors are one line naming the file.
pub fn read_character(path: &Path, model: &ModelFile) -> Result<Character, String> {
    if !mimic_formats::gltf::is_gltf(path) {
        return Character::read(path).map_err(|e| e.to_string());
    }
    let reference = mimic_formats::ModelRef {
        path: crate::assets::MODEL.to_string(),
        m: model.m(),
        scheme: model.scheme.name.clone(),
        eigenvalues: model.eigenvalues.clone(),
    };
    let mut character =
        mimic_formats::gltf::read_character(path, reference).map_err(|e| e.to_string())?;
    character.imitation = Some(imitation_of_sketches(&character).map_err(|e| {
        format!(
            "{}: the imitation model from its morph targets: {e}",
            path.display()
        )
    })?);
    Ok(character)
}

/// The symmetric imitation model (eq. 11–12) of a 3D character's sketches, in
/// the file's frame (y-up).
fn imitation_of_sketches(
    c: &Character,
) -> Result<mimic_formats::Imitation, crate::model::ModelError> {
    use crate::model::imitation::{imitation_from_sketches, SketchOptions};
    use mimic_formats::Slot;
    let flat = |slot: Slot| -> Vec<f64> {
        c.sketch(slot)
            .map(|s| s.landmarks.iter().flatten().copied().collect())
            .unwrap_or_default()
    };
    let m = c.model.m;
    let plus: Vec<Vec<f64>> = (1..=m).map(|k| flat(Slot::Plus(k))).collect();
    let minus: Vec<Vec<f64>> = (1..=m).map(|k| flat(Slot::Minus(k))).collect();
    let options = SketchOptions {
        align: false,
        asymmetric: false,
    };
    let im = imitation_from_sketches(&flat(Slot::Mean), &plus, &minus, 3, &options)?;
    let points =
        |v: &[f64]| -> Vec<[f64; 3]> { v.chunks_exact(3).map(|p| [p[0], p[1], p[2]]).collect() };
    Ok(mimic_formats::Imitation {
        mean: points(im.mean()),
        modes: (0..im.m()).map(|i| points(im.mode(i))).collect(),
        sigma: im.sigma().to_vec(),
        modes_negative: None,
        sigma_negative: None,
    })
}
