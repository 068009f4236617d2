//! `Character` and `render`: a character file imitating tracked frames, drawn by
//! the tracker's renderer (the same drawing as `tracker track --video-out`).

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray2, PyArray3};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use tracker::character_view::LoadedCharacter;
use tracker::render::{render_character, CharacterStrokes};

use crate::arrays::{floats_from, image_to, shape_to};
use crate::errors::{guarded, require_file, value_error};
use crate::tracking::TrackResult;

/// The imitator only needs the face model's m and σ; without a model file they
/// come from the λ the character file records (SPEC "character", `model`), in a
/// model that has nothing else.
fn model_of_eigenvalues(eigenvalues: Vec<f64>, scheme: &str) -> mimic_formats::ExpressionModel {
    let scheme = mimic_formats::Scheme::from_name_or_path(scheme)
        .unwrap_or_else(|_| mimic_formats::Scheme::ibug68());
    let m = eigenvalues.len();
    mimic_formats::ExpressionModel {
        mean: vec![],
        eigen_expressions: vec![vec![]; m],
        eigenvalues_all: eigenvalues.clone(),
        eigenvalues,
        variance_explained: 1.0,
        weights: vec![],
        sample_count: 0,
        sample_ids: None,
        scheme,
    }
}

/// Width and height of a panel: `size`, else the character's canvas.
fn panel_size(size: Option<(u32, u32)>, canvas: [f64; 2]) -> PyResult<(u32, u32)> {
    let (w, h) = size.unwrap_or((
        canvas[0].round().max(1.0) as u32,
        canvas[1].round().max(1.0) as u32,
    ));
    if w == 0 || h == 0 || w > 16384 || h > 16384 {
        return Err(value_error(format!(
            "size: expected (width, height) in 1..16384 pixels, found ({w}, {h})"
        )));
    }
    Ok((w, h))
}

/// A character (2D strokes or a 3D mesh) with its imitator: it follows the
/// results it is given (`render(character, result)`), the first tracked one
/// being the reference pose.
#[pyclass(module = "mimic_tracker")]
pub struct Character {
    inner: Mutex<LoadedCharacter>,
}

impl Character {
    fn lock(&self) -> PyResult<std::sync::MutexGuard<'_, LoadedCharacter>> {
        self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("mimic_tracker: the character failed on an earlier frame")
        })
    }
}

#[pymethods]
impl Character {
    /// Reads a character file (.json, with its imitation model). model: the face's
    /// expression model (.npz) it imitates; eigenvalues: instead, the model's λ;
    /// neither: the λ the character file records.
    #[staticmethod]
    #[pyo3(signature = (path, model=None, eigenvalues=None))]
    fn from_file(
        path: PathBuf,
        model: Option<PathBuf>,
        eigenvalues: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Character> {
        require_file(&path, "character")?;
        let file = mimic_formats::Character::read(&path).map_err(|e| value_error(e.to_string()))?;
        let model = match (model, eigenvalues) {
            (Some(_), Some(_)) => return Err(value_error("give model or eigenvalues, not both")),
            (Some(p), None) => {
                require_file(&p, "model")?;
                mimic_formats::ExpressionModel::read(&p, None)
                    .map_err(|e| value_error(e.to_string()))?
            }
            (None, Some(ev)) => {
                model_of_eigenvalues(floats_from(ev, "eigenvalues")?, &file.model.scheme)
            }
            (None, None) => {
                model_of_eigenvalues(file.model.eigenvalues.clone(), &file.model.scheme)
            }
        };
        if let Some((i, l)) = model
            .eigenvalues
            .iter()
            .enumerate()
            .find(|(_, l)| !(**l > 0.0 && l.is_finite()))
        {
            return Err(value_error(format!(
                "eigenvalues[{i}]: expected a number > 0, found {l}"
            )));
        }
        let loaded = guarded("loading the character", || {
            LoadedCharacter::from_character(file, &path, &model).map_err(value_error)
        })?;
        Ok(Character {
            inner: Mutex::new(loaded),
        })
    }

    /// Takes one tracked frame (a lost one keeps the last shape) and returns the
    /// character's shape, l×dims float64 (y down).
    fn update<'py>(
        &self,
        py: Python<'py>,
        result: &TrackResult,
    ) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let mut c = self.lock()?;
        let dims = c.dims;
        let shape = guarded("imitating a frame", || {
            Ok(c.update(&result.frame, &result.params).to_vec())
        })?;
        Ok(shape_to(py, &shape, dims))
    }

    /// The current shape (the rest shape before any tracked frame), l×dims.
    #[getter]
    fn shape<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.lock()?;
        Ok(shape_to(py, c.shape(), c.dims))
    }

    /// The character at rest (e = 0, no pose change), l×dims.
    #[getter]
    fn rest_shape<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyArray2<f64>>> {
        let c = self.lock()?;
        Ok(shape_to(py, c.rest_shape(), c.dims))
    }

    /// The next tracked frame becomes the reference pose again.
    fn reset_pose(&self) -> PyResult<()> {
        self.lock()?.reset_pose();
        Ok(())
    }

    /// Carry the head's roll, scale and position into the character.
    #[getter]
    fn get_follow_pose(&self) -> PyResult<bool> {
        Ok(self.lock()?.follow_pose())
    }

    #[setter]
    fn set_follow_pose(&self, on: bool) -> PyResult<()> {
        self.lock()?.set_follow_pose(on);
        Ok(())
    }

    /// Draws `shape` (l×dims, e.g. from `update`) on a white panel of `size`
    /// (default: the canvas), fitted with `margin` pixels: HxWx3 uint8.
    /// `file_axes`: the shape is in the character file's axes (a mesh's y up, as
    /// the file's sketches are), not the tracker's (y down, as `update` gives).
    #[pyo3(signature = (shape, size=None, margin=10.0, file_axes=false))]
    fn render_shape<'py>(
        &self,
        py: Python<'py>,
        shape: &Bound<'py, PyAny>,
        size: Option<(u32, u32)>,
        margin: f64,
        file_axes: bool,
    ) -> PyResult<Bound<'py, PyArray3<u8>>> {
        let mut flat = floats_from(shape, "shape")?;
        let c = self.lock()?;
        if file_axes {
            c.from_file_axes(&mut flat);
        }
        let (w, h) = panel_size(size, c.canvas)?;
        let rgb = guarded("drawing a character", || {
            Ok(c.render(&flat, w, h, margin).to_rgb())
        })?;
        Ok(image_to(py, rgb, w, h))
    }

    #[getter]
    fn name(&self) -> PyResult<String> {
        Ok(self.lock()?.name.clone())
    }

    /// 2 (line sketch) or 3 (mesh).
    #[getter]
    fn dims(&self) -> PyResult<usize> {
        Ok(self.lock()?.dims)
    }

    /// The file's canvas (width, height): character pixels (2D) or the viewport (3D).
    #[getter]
    fn canvas(&self) -> PyResult<(f64, f64)> {
        let c = self.lock()?.canvas;
        Ok((c[0], c[1]))
    }

    fn __repr__(&self) -> PyResult<String> {
        let c = self.lock()?;
        Ok(format!(
            "<mimic_tracker.Character '{}' ({}D) from {}>",
            c.name,
            c.dims,
            c.path.display()
        ))
    }
}

/// The character imitating `result` (it takes the frame: call once per frame, in
/// order), drawn on a white panel of `size` (width, height; default: the
/// character's canvas) with `margin` pixels clear: HxWx3 uint8. The same panel
/// as `tracker track --character … --video-out` makes for a frame of that size.
#[pyfunction]
#[pyo3(signature = (character, result, size=None, margin=10.0))]
pub fn render<'py>(
    py: Python<'py>,
    character: &Character,
    result: &TrackResult,
    size: Option<(u32, u32)>,
    margin: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let mut c = character.lock()?;
    let (w, h) = panel_size(size, c.canvas)?;
    let rgb = guarded("drawing a character", || {
        c.update(&result.frame, &result.params);
        Ok(c.render(c.shape(), w, h, margin).to_rgb())
    })?;
    Ok(image_to(py, rgb, w, h))
}

/// A stroke from Python: an object or a dict with points, closed, width, color, fill.
fn stroke_of(obj: &Bound<'_, PyAny>, i: usize) -> PyResult<mimic_formats::Stroke> {
    let field = |name: &str| -> PyResult<Option<Bound<'_, PyAny>>> {
        if let Ok(d) = obj.cast::<pyo3::types::PyDict>() {
            return d.get_item(name);
        }
        Ok(obj.getattr(name).ok())
    };
    let bad = |name: &str, what: &str| value_error(format!("strokes[{i}].{name}: expected {what}"));
    let points: Vec<usize> = field("points")?
        .ok_or_else(|| bad("points", "landmark indices"))?
        .extract()
        .map_err(|_| bad("points", "landmark indices (integers ≥ 0)"))?;
    let closed = match field("closed")? {
        Some(v) if !v.is_none() => v.extract().map_err(|_| bad("closed", "true or false"))?,
        _ => false,
    };
    let width = match field("width")? {
        Some(v) if !v.is_none() => v.extract().map_err(|_| bad("width", "a number"))?,
        _ => 2.0,
    };
    let color = match field("color")? {
        Some(v) if !v.is_none() => v
            .extract()
            .map_err(|_| bad("color", "#rrggbb or #rrggbbaa"))?,
        _ => "#000000".to_string(),
    };
    let fill = match field("fill")? {
        Some(v) if !v.is_none() => Some(
            v.extract()
                .map_err(|_| bad("fill", "#rrggbb, #rrggbbaa or None"))?,
        ),
        _ => None,
    };
    Ok(mimic_formats::Stroke {
        points,
        closed,
        width,
        color,
        fill,
    })
}

/// Draws a 2D character's strokes through `shape` (l×2 landmarks, character
/// pixels) on a white panel of `size` (default: `canvas`), the canvas fitted
/// with `margin`: HxWx3 uint8. For sketches that have no imitation model yet
/// (a slot sheet); `strokes`: objects or dicts with points, closed, width,
/// color, fill (mimic_formats.Stroke).
#[pyfunction]
#[pyo3(signature = (strokes, shape, canvas, size=None, margin=0.0))]
pub fn draw_strokes<'py>(
    py: Python<'py>,
    strokes: &Bound<'py, PyAny>,
    shape: &Bound<'py, PyAny>,
    canvas: (f64, f64),
    size: Option<(u32, u32)>,
    margin: f64,
) -> PyResult<Bound<'py, PyArray3<u8>>> {
    let list: Vec<Bound<'py, PyAny>> = strokes.try_iter()?.collect::<PyResult<_>>()?;
    let strokes = list
        .iter()
        .enumerate()
        .map(|(i, s)| stroke_of(s, i))
        .collect::<PyResult<Vec<_>>>()?;
    let canvas = [canvas.0, canvas.1];
    if !(canvas[0] > 0.0 && canvas[1] > 0.0 && canvas[0].is_finite() && canvas[1].is_finite()) {
        return Err(value_error(format!(
            "canvas: expected (width, height) > 0, found ({}, {})",
            canvas[0], canvas[1]
        )));
    }
    let strokes =
        CharacterStrokes::from_strokes(&strokes, canvas).map_err(|e| value_error(e.to_string()))?;
    let flat = floats_from(shape, "shape")?;
    if flat.len() % 2 != 0 || flat.len() / 2 < strokes.min_landmarks() {
        return Err(value_error(format!(
            "shape: expected at least {} landmarks (x, y), found {} numbers",
            strokes.min_landmarks(),
            flat.len()
        )));
    }
    let (w, h) = panel_size(size, canvas)?;
    let rgb = guarded("drawing strokes", || {
        Ok(render_character(&strokes, &flat, 2, w, h, margin).to_rgb())
    })?;
    Ok(image_to(py, rgb, w, h))
}
