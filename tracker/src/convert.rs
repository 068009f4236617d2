//! From the files of `mimic_formats` to the tracker's own types, and back.
//!
//! The tracker's math types validate what they need (orthonormal modes, positive
//! eigenvalues); the file types validate what the spec says. This is the one place
//! that maps between them, so the binary and the GUIs do it the same way.

use mimic_formats as formats;

use crate::align::Similarity;
use crate::gabor::GaborParams;
use crate::jet::Jet;
use crate::model::imitation::{FacePose, Imitation};
use crate::model::ExpressionModel;
use crate::pipeline::{Reference, TrackerError, TrackerParams};

/// The in-memory expression model of a model file.
pub fn expression_model(file: &formats::ExpressionModel) -> Result<ExpressionModel, TrackerError> {
    let modes: Vec<Vec<f64>> = file
        .eigen_expressions
        .iter()
        .map(|mode| mode.iter().flat_map(|p| [p[0], p[1]]).collect())
        .collect();
    ExpressionModel::new(
        file.mean.clone(),
        modes,
        file.eigenvalues.clone(),
        file.weights.clone(),
    )
    .map_err(|e| TrackerError(format!("the expression model cannot be used: {e}")))
}

/// The tracker's reference jets of an enrollment file.
pub fn reference(
    file: &formats::Enrollment,
    params: &TrackerParams,
) -> Result<Reference, TrackerError> {
    let views: Vec<(Vec<Jet>, Vec<[f64; 2]>)> = file
        .views
        .iter()
        .map(|v| (v.jets.iter().map(|j| Jet(*j)).collect(), v.points.clone()))
        .collect();
    Reference::new(&views, params)
}

/// The Gabor parameters an enrollment was made with; an error when they are not
/// the family the tracker computes (`k_max·k_ratio^ν`, `μπ/6`).
pub fn gabor_params(file: &formats::Enrollment) -> Result<GaborParams, TrackerError> {
    let ratio = file.gabor_k[1] / file.gabor_k[0];
    let p = GaborParams {
        k_max: file.gabor_k[0],
        k_ratio: ratio,
        sigma: file.gabor_sigma,
    };
    for nu in 0..4 {
        if (p.k(nu) - file.gabor_k[nu]).abs() > 1e-6 * file.gabor_k[nu].abs() {
            return Err(TrackerError(
                "the enrollment's gabor_k are not a geometric series".into(),
            ));
        }
    }
    for mu in 0..6 {
        if (p.phi(mu) - file.gabor_phi[mu]).abs() > 1e-6 {
            return Err(TrackerError(
                "the enrollment's gabor_phi are not μπ/6".into(),
            ));
        }
    }
    Ok(p)
}

/// The character's imitation model, when it has been built (`modeler character`).
pub fn imitation(file: &formats::Character) -> Result<Imitation, TrackerError> {
    let imi = file.imitation.as_ref().ok_or_else(|| {
        TrackerError(format!(
            "character '{}' has no imitation model yet: run `modeler character` on it",
            file.name
        ))
    })?;
    let dims = file.dims as usize;
    let flat =
        |pts: &[[f64; 3]]| -> Vec<f64> { pts.iter().flat_map(|p| p[..dims].to_vec()).collect() };
    let mut model = Imitation::new(
        dims,
        flat(&imi.mean),
        imi.modes.iter().map(|m| flat(m)).collect(),
        imi.sigma.clone(),
    )
    .map_err(|e| TrackerError(format!("character '{}': {e}", file.name)))?;
    if let (Some(modes), Some(sigma)) = (&imi.modes_negative, &imi.sigma_negative) {
        model = model
            .with_negative(modes.iter().map(|m| flat(m)).collect(), sigma.clone())
            .map_err(|e| TrackerError(format!("character '{}': {e}", file.name)))?;
    }
    Ok(model)
}

/// The head's pose in the image from a frame's region pose (image → normalised):
/// centre = the reference shape's centroid in the image, scale = image pixels per
/// unit of RMS face radius, roll clockwise. The same quantities as
/// [`FacePose::from_alignment`] gives for a model alignment (the model frame has
/// unit RMS radius too), so tracks with and without a model agree.
pub fn face_pose(region_pose: &Similarity, params: &TrackerParams) -> FacePose {
    let inv = region_pose.inverse();
    let half = params.region_size as f64 / 2.0;
    FacePose {
        centre: inv.apply([half, half]),
        scale: inv.scale() * params.rms_radius,
        roll: inv.rotation(),
    }
}

/// The track file's pose columns.
pub fn track_pose(pose: &FacePose) -> formats::Pose {
    formats::Pose {
        x: pose.centre[0],
        y: pose.centre[1],
        scale: pose.scale,
        roll: pose.roll,
    }
}

/// One frame's row of a track file (SPEC "track"): a lost frame leaves every value
/// after `success` empty. `with_pose` / `with_point_confidence` say whether the
/// file has those column groups.
pub fn track_row(
    frame: u64,
    timestamp: f64,
    r: &crate::pipeline::FrameResult,
    m: usize,
    params: &TrackerParams,
    with_pose: bool,
    with_point_confidence: bool,
) -> formats::TrackRow {
    if !r.success {
        return formats::TrackRow::lost(frame, timestamp, r.confidence as f64, r.points.len(), m);
    }
    formats::TrackRow {
        frame,
        timestamp,
        confidence: r.confidence as f64,
        success: true,
        points: r.points.clone(),
        expression: r.e.clone().unwrap_or_default(),
        pose: with_pose.then(|| track_pose(&face_pose(&r.pose, params))),
        point_confidence: with_point_confidence
            .then(|| r.point_confidence.iter().map(|c| *c as f64).collect()),
    }
}

/// The image → normalised-region transform whose head pose
/// ([`face_pose`]) is `pose`: that mapping inverted, so a
/// packet's pose fields drive the same `Imitator` as a local frame. None for a
/// pose that is not one (scale ≤ 0, non-finite).
pub fn region_pose(pose: &FacePose, params: &TrackerParams) -> Option<Similarity> {
    let finite = pose.centre.iter().all(|v| v.is_finite())
        && pose.scale.is_finite()
        && pose.roll.is_finite();
    if !finite || pose.scale <= 0.0 || params.rms_radius <= 0.0 {
        return None;
    }
    // face_pose: inv = pose⁻¹; centre = inv(half, half), scale = |inv|·rms_radius, roll = ∠inv.
    let half = params.region_size as f64 / 2.0;
    let mut inv = Similarity::from_params(pose.scale / params.rms_radius, pose.roll, 0.0, 0.0);
    let c = inv.apply([half, half]);
    inv.tx = pose.centre[0] - c[0];
    inv.ty = pose.centre[1] - c[1];
    Some(inv.inverse())
}

/// The tracker's landmark map from a landmark-map file: it must take the Face
/// Mesh's 468 vertices to the 68 iBUG points.
pub fn landmark_map(
    file: &formats::LandmarkMap,
) -> Result<crate::face::map::LandmarkMap, TrackerError> {
    if file.scheme.name != "ibug68" || file.scheme.len() != 68 {
        return Err(TrackerError(format!(
            "the landmark map gives scheme '{}', expected ibug68",
            file.scheme.name
        )));
    }
    if file.source_points != crate::face::mesh::VERTICES {
        return Err(TrackerError(format!(
            "the landmark map takes {} source points ({}), expected the face mesh's {}",
            file.source_points,
            file.source,
            crate::face::mesh::VERTICES
        )));
    }
    crate::face::map::LandmarkMap::new(file.indices.clone(), file.weights.clone())
        .map_err(TrackerError)
}

/// The appearance refinement of a landmark-map file, if it has one.
pub fn refiner(
    file: &formats::LandmarkMap,
) -> Result<Option<crate::face::refine::Refiner>, TrackerError> {
    match (&file.refine, &file.mean_points) {
        (Some(r), Some(mean)) => crate::face::refine::Refiner::new(mean.clone(), r.clone())
            .map(Some)
            .map_err(TrackerError),
        _ => Ok(None),
    }
}

/// The enrollment file of views learnt by the automatic front end.
pub fn enrollment_of_views(
    scheme: &formats::Scheme,
    views: &[crate::auto::View],
    source: &str,
) -> formats::Enrollment {
    let views = views
        .iter()
        .map(|v| formats::EnrollmentView {
            jets: v.jets.iter().map(|j| j.0).collect(),
            points: v.points.clone(),
            image_size: v.image_size,
            jet_scale: v.jet_scale,
            source: format!("{source}#frame={}", v.frame),
            person: "auto".into(),
        })
        .collect();
    formats::Enrollment::new(scheme.clone(), views)
}
