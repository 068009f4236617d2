//! Enrolling a person from a frame and marked points (as `tracker enroll`), and
//! the tracker's synthetic faces (known points), for notebooks and tests.

use std::path::PathBuf;

use numpy::{PyArray2, PyArray3};
use pyo3::prelude::*;
use tracker::gabor::GaborParams;
use tracker::image::GrayImage;
use tracker::pipeline::{enroll_jets, TrackerParams};
use tracker::synthetic::{face_shape, render_face, FacePose};

use crate::arrays::{frame_from, image_to, points_from, points_to, Frame};
use crate::errors::{guarded, value_error};

/// A frame (HxWx3 uint8) and its points (n×2 float64).
type FaceAndPoints<'py> = (Bound<'py, PyArray3<u8>>, Bound<'py, PyArray2<f64>>);

/// A synthetic face (skin, brows, eyes, nose, lips on a textured background)
/// whose points are known: (frame HxWx3 uint8, points n×2 in `scheme`'s order).
/// `center`: the middle of the outer eye corners; `eye_distance` between them,
/// pixels; `roll` radians clockwise; `mouth_open`, `smile`, `brow_raise` in eye
/// distances; `seed` picks the texture (another "person").
#[pyfunction]
#[pyo3(signature = (width=256, height=256, center=None, eye_distance=90.0, roll=0.0, mouth_open=0.0, smile=0.0, brow_raise=0.0, seed=0, scheme="paper38"))]
#[allow(clippy::too_many_arguments)]
pub fn synthetic_face<'py>(
    py: Python<'py>,
    width: u32,
    height: u32,
    center: Option<(f64, f64)>,
    eye_distance: f64,
    roll: f64,
    mouth_open: f64,
    smile: f64,
    brow_raise: f64,
    seed: u32,
    scheme: &str,
) -> PyResult<FaceAndPoints<'py>> {
    if !(32..=4096).contains(&width) || !(32..=4096).contains(&height) {
        return Err(value_error(format!(
            "width, height: expected 32..4096 pixels, found {width}×{height}"
        )));
    }
    if !(eye_distance > 4.0 && eye_distance.is_finite()) {
        return Err(value_error(format!(
            "eye_distance: expected a number of pixels > 4, found {eye_distance}"
        )));
    }
    let scheme =
        mimic_formats::Scheme::from_name_or_path(scheme).map_err(|e| value_error(e.to_string()))?;
    let c = center.unwrap_or((width as f64 / 2.0, height as f64 * 0.43));
    let pose = FacePose {
        center: [c.0, c.1],
        eye_distance,
        roll,
        mouth_open,
        smile,
        brow_raise,
        yaw: 0.0,
    };
    let shape68 = face_shape(&pose);
    let points = scheme
        .from_ibug68(&shape68)
        .map_err(|e| value_error(e.to_string()))?;
    let frame = guarded("drawing a synthetic face", || {
        Ok(render_face(&shape68, width, height, seed))
    })?;
    Ok((
        image_to(py, frame.rgb, frame.width, frame.height),
        points_to(py, &points),
    ))
}

/// Enrolls a person from one frame and their points (n×2, `scheme`'s order), as
/// `tracker enroll IMAGE --points P -o OUTPUT`; writes the enrollment (.npz,
/// atomically); with `append`, adds the view to an existing one.
#[pyfunction]
#[pyo3(signature = (frame, points, output, scheme="paper38", person="", source="", append=false))]
#[allow(clippy::too_many_arguments)]
pub fn enroll(
    frame: &Bound<'_, PyAny>,
    points: &Bound<'_, PyAny>,
    output: PathBuf,
    scheme: &str,
    person: &str,
    source: &str,
    append: bool,
) -> PyResult<()> {
    let scheme =
        mimic_formats::Scheme::from_name_or_path(scheme).map_err(|e| value_error(e.to_string()))?;
    let frame = frame_from(frame, "frame")?;
    let placed = points_from(points, "points")?;
    if placed.len() != scheme.len() {
        return Err(value_error(format!(
            "points: expected {} points (scheme {}), found {}",
            scheme.len(),
            scheme.name,
            placed.len()
        )));
    }
    let (w, h) = frame.size();
    if let Some((i, p)) = placed.iter().enumerate().find(|(_, p)| {
        !(p[0] >= 0.0 && p[1] >= 0.0 && p[0] <= w as f64 - 1.0 && p[1] <= h as f64 - 1.0)
    }) {
        return Err(value_error(format!(
            "points[{i}] ({}) at ({:.1}, {:.1}): expected inside the {w}×{h} frame",
            scheme.points[i].name, p[0], p[1]
        )));
    }
    let gray = match &frame {
        Frame::Rgb {
            width,
            height,
            data,
        } => GrayImage::from_rgb8(*width, *height, data),
        Frame::Gray(g) => g.clone(),
    };
    let (jets, pose) = guarded("enrolling", || {
        enroll_jets(
            &gray,
            &placed,
            &TrackerParams::default(),
            &GaborParams::default(),
        )
        .map_err(|e| value_error(format!("points: {e}")))
    })?;
    let view = mimic_formats::EnrollmentView {
        jets: jets.iter().map(|j| j.0).collect(),
        points: placed,
        image_size: [w as u32, h as u32],
        jet_scale: 1.0 / pose.scale(),
        source: source.to_string(),
        person: person.to_string(),
    };
    let enrollment = if append && output.exists() {
        let mut e = mimic_formats::Enrollment::read(&output, Some(&scheme))
            .map_err(|e| value_error(e.to_string()))?;
        e.views.push(view);
        e
    } else {
        mimic_formats::Enrollment::new(scheme, vec![view])
    };
    enrollment
        .write(&output)
        .map_err(|e| pyo3::exceptions::PyOSError::new_err(e.to_string()))
}
