//! `Tracker` and `TrackResult`: the face tracker from files, one frame at a time.

use std::path::PathBuf;
use std::sync::Mutex;

use numpy::{PyArray1, PyArray2};
use pyo3::exceptions::PyRuntimeError;
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList};
use tracker::auto::{FaceTracker, Mode};
use tracker::convert::{face_pose, region_pose};
use tracker::load::{load_tracker, ModelChoice, TrackerFiles};
use tracker::model::imitation::FacePose;
use tracker::pipeline::{FrameResult, TrackerParams};

use crate::arrays::{floats_from, frame_from, points_from, points_to, Frame};
use crate::errors::{guarded, require_file, value_error};

/// A path argument: `str` or `os.PathLike`.
fn path_of(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<PathBuf> {
    obj.extract::<PathBuf>()
        .map_err(|_| value_error(format!("{what}: expected a path (str or os.PathLike)")))
}

/// The face tracker: `Tracker.from_files(enrollment, model)`, then `track(frame)`
/// per frame of one video (it carries the face from frame to frame).
#[pyclass(module = "mimic_tracker")]
pub struct Tracker {
    // The GIL is released while a frame is tracked; the lock keeps one frame at a time.
    inner: Mutex<FaceTracker>,
    /// The copy of the last call's `next`: its jets were made from this copy, so
    /// the call given the same pixels tracks this copy (see `track`).
    held: Mutex<Option<Frame>>,
    params: TrackerParams,
    scheme: mimic_formats::Scheme,
    model: Option<(mimic_formats::ExpressionModel, PathBuf)>,
    notices: Vec<String>,
}

#[pymethods]
impl Tracker {
    /// Makes a tracker the way `tracker track` does.
    ///
    /// enrollment: the person's enrollment (.npz); None: the face is found and
    /// fitted by the person-independent fit and the person learnt from the video.
    /// model: an expression model (.npz); None: the embedded default of the
    /// scheme; False: no model (no e). scheme: the scheme without an enrollment
    /// (name or file). fit: False for the paper's tracker alone (needs an
    /// enrollment). face: "largest" or "center". mouth: colour for the lips.
    /// threads: each frame's jets and searches on this many threads (the same
    /// results as one; frames ahead, `track(frame, next)`, are the exception).
    /// whole_grid: every point's search places the whole grid, as in the paper
    /// (`tracker track --whole-grid`; by default most points start where the
    /// best-matching ones say the face moved, with fewer jets).
    #[staticmethod]
    #[pyo3(signature = (enrollment=None, model=None, scheme=None, fit=true, fit_map=None, face="largest", mouth=true, threads=1, whole_grid=false))]
    #[allow(clippy::too_many_arguments)] // Python's keyword arguments, one each
    fn from_files(
        enrollment: Option<&Bound<'_, PyAny>>,
        model: Option<&Bound<'_, PyAny>>,
        scheme: Option<String>,
        fit: bool,
        fit_map: Option<&Bound<'_, PyAny>>,
        face: &str,
        mouth: bool,
        threads: usize,
        whole_grid: bool,
    ) -> PyResult<Tracker> {
        if threads == 0 {
            return Err(value_error("threads: expected 1 or more, found 0"));
        }
        let pick: tracker::face::finder::FacePick = face
            .parse()
            .map_err(|e| value_error(format!("face: {e}")))?;
        let enrollment = enrollment.map(|e| path_of(e, "enrollment")).transpose()?;
        let model = match model {
            None => ModelChoice::Default,
            Some(m) if m.is_instance_of::<pyo3::types::PyBool>() => {
                if m.extract::<bool>()? {
                    return Err(value_error("model: expected a path, None (the default model) or False (no model), found True"));
                }
                ModelChoice::None
            }
            Some(m) => ModelChoice::Path(path_of(m, "model")?),
        };
        let fit_map = fit_map.map(|p| path_of(p, "fit_map")).transpose()?;
        if let Some(p) = &enrollment {
            require_file(p, "enrollment")?;
        }
        if let ModelChoice::Path(p) = &model {
            require_file(p, "model")?;
        }
        if let Some(p) = &fit_map {
            require_file(p, "fit_map")?;
        }
        let files = TrackerFiles {
            enrollment,
            model,
            scheme,
            fit_map,
            fit,
        };
        // As `tracker track` without flags: mouth on, the model re-centred on the face.
        let params = TrackerParams {
            mouth,
            anchors: if whole_grid {
                0
            } else {
                TrackerParams::default().anchors
            },
            ..TrackerParams::default()
        };
        let loaded = guarded("loading the tracker", || {
            load_tracker(&files, params.clone()).map_err(value_error)
        })?;
        let mut inner = loaded.tracker;
        if let FaceTracker::Auto(a) = &mut inner {
            a.auto.pick = pick;
        }
        inner
            .set_threads(threads)
            .map_err(|e| value_error(format!("threads: {e}")))?;
        Ok(Tracker {
            inner: Mutex::new(inner),
            held: Mutex::new(None),
            params,
            scheme: loaded.scheme,
            model: loaded.model,
            notices: loaded.notices,
        })
    }

    /// Tracks one frame (HxWx3 uint8 RGB, or HxW uint8 grey) of the video.
    ///
    /// next: the frame the next call will be given, if known (a video being
    /// read); with threads ≥ 2 its jets are then made beside this frame's search
    /// (frames ahead: faster, and not bit for bit the track without; `ahead` of
    /// the next result says whether they were used).
    #[pyo3(signature = (frame, next=None))]
    fn track(
        &self,
        py: Python<'_>,
        frame: &Bound<'_, PyAny>,
        next: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<TrackResult> {
        let frame = frame_from(frame, "frame")?;
        let next = next.map(|n| frame_from(n, "next")).transpose()?;
        let params = self.params.clone();
        let (result, auto) = py.detach(|| {
            guarded("tracking a frame", || {
                let failed = || {
                    PyRuntimeError::new_err("mimic_tracker: the tracker failed on an earlier frame")
                };
                let mut t = self.inner.lock().map_err(|_| failed())?;
                let mut held = self.held.lock().map_err(|_| failed())?;
                // The jets made ahead belong to the copy they were made from: the
                // same pixels are tracked as that copy.
                let frame = match held.take() {
                    Some(h) if h.same_pixels(&frame) => h,
                    _ => frame,
                };
                let r = t.track_view_ahead(frame.view(), next.as_ref().map(Frame::view));
                *held = next;
                Ok(r)
            })
        })?;
        let mode = match auto.as_ref().map(|a| a.mode) {
            Some(Mode::Lost) => "lost",
            Some(Mode::Fitted) => "fitted",
            Some(Mode::Tracked) => "tracked",
            None if result.success => "tracked",
            None => "lost",
        };
        let (verified, corrected) = auto
            .as_ref()
            .map_or((false, false), |a| (a.verified, a.corrected));
        Ok(TrackResult {
            pose: face_pose(&result.pose, &params),
            frame: result,
            params,
            mode,
            verified,
            corrected,
        })
    }

    /// Starts over: the next frame is searched for the face anew.
    fn reset(&self) -> PyResult<()> {
        let mut t = self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("mimic_tracker: the tracker failed on an earlier frame")
        })?;
        t.reset();
        Ok(())
    }

    /// Places the points of the next frame yourself (n×2, the scheme's order).
    fn init(&self, points: &Bound<'_, PyAny>) -> PyResult<()> {
        let pts = points_from(points, "points")?;
        if pts.len() != self.scheme.len() {
            return Err(value_error(format!(
                "points: expected {} points (scheme {}), found {}",
                self.scheme.len(),
                self.scheme.name,
                pts.len()
            )));
        }
        let mut t = self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("mimic_tracker: the tracker failed on an earlier frame")
        })?;
        t.init(&pts)
            .map_err(|e| value_error(format!("points: {e}")))
    }

    /// The scheme's point names, in the order of `TrackResult.points`.
    #[getter]
    fn scheme(&self) -> Vec<String> {
        self.scheme.points.iter().map(|p| p.name.clone()).collect()
    }

    #[getter]
    fn scheme_name(&self) -> String {
        self.scheme.name.clone()
    }

    /// The expression model: {"path", "m", "eigenvalues", "sigmas"}, or None.
    #[getter]
    fn model<'py>(&self, py: Python<'py>) -> PyResult<Option<Bound<'py, PyDict>>> {
        let Some((m, path)) = &self.model else {
            return Ok(None);
        };
        let d = PyDict::new(py);
        d.set_item("path", path.display().to_string())?;
        d.set_item("m", m.m())?;
        d.set_item("eigenvalues", PyArray1::from_slice(py, &m.eigenvalues))?;
        d.set_item("sigmas", PyArray1::from_vec(py, m.sigmas()))?;
        Ok(Some(d))
    }

    /// Where e = 0 lies: "enrolled" (the model re-centred on the given
    /// enrollment) or "model" (the model's mean).
    #[getter]
    fn e_origin(&self) -> PyResult<&'static str> {
        let t = self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("mimic_tracker: the tracker failed on an earlier frame")
        })?;
        Ok(t.e_origin())
    }

    /// Views of the person learnt from the video so far.
    #[getter]
    fn views(&self) -> PyResult<usize> {
        let t = self.inner.lock().map_err(|_| {
            PyRuntimeError::new_err("mimic_tracker: the tracker failed on an earlier frame")
        })?;
        Ok(t.views().len())
    }

    /// What was chosen for you while loading (a default model skipped, …).
    #[getter]
    fn notices<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyList>> {
        PyList::new(py, &self.notices)
    }

    fn __repr__(&self) -> String {
        let model = self
            .model
            .as_ref()
            .map_or("no model".to_string(), |(m, p)| {
                format!("model {} (m = {})", p.display(), m.m())
            });
        format!(
            "<mimic_tracker.Tracker scheme {} ({} points), {model}>",
            self.scheme.name,
            self.scheme.len()
        )
    }
}

/// One frame's result: points, e, pose, confidence, success, mode. Also made by
/// hand, from a track file's row, to drive a character:
/// `TrackResult(e, pose={"x":…, "y":…, "scale":…, "roll":…}, success=True)`.
#[pyclass(module = "mimic_tracker", frozen)]
pub struct TrackResult {
    pub frame: FrameResult,
    /// The parameters its region pose is relative to (for the head's pose).
    pub params: TrackerParams,
    pub pose: FacePose,
    mode: &'static str,
    verified: bool,
    corrected: bool,
}

#[pymethods]
impl TrackResult {
    #[new]
    #[pyo3(signature = (e=None, pose=None, success=true, confidence=1.0, points=None))]
    fn new(
        e: Option<&Bound<'_, PyAny>>,
        pose: Option<&Bound<'_, PyAny>>,
        success: bool,
        confidence: f32,
        points: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<TrackResult> {
        let params = TrackerParams::default();
        let e = e.map(|e| floats_from(e, "e")).transpose()?;
        let points = points
            .map(|p| points_from(p, "points"))
            .transpose()?
            .unwrap_or_default();
        let face = match pose {
            Some(p) => {
                let get = |k: &str| -> PyResult<f64> {
                    p.get_item(k).and_then(|v| v.extract::<f64>()).map_err(|_| {
                        value_error(format!(
                            "pose: expected a number at key '{k}' (keys x, y, scale, roll)"
                        ))
                    })
                };
                FacePose {
                    centre: [get("x")?, get("y")?],
                    scale: get("scale")?,
                    roll: get("roll")?,
                }
            }
            None => tracker::convert::face_pose(&Default::default(), &params),
        };
        // A pose that is not one (scale ≤ 0, NaN) marks the frame lost, as in a track file.
        let (region, success) = match region_pose(&face, &params) {
            Some(r) => (r, success),
            None => (Default::default(), false),
        };
        let n = points.len();
        let frame = FrameResult {
            success,
            confidence,
            points,
            point_confidence: vec![confidence; n],
            e,
            pose: region,
            ..FrameResult::default()
        };
        Ok(TrackResult {
            pose: face,
            frame,
            params,
            mode: if success { "tracked" } else { "lost" },
            verified: false,
            corrected: false,
        })
    }

    /// n×2 float64, image pixels (the last known ones when the face is lost).
    #[getter]
    fn points<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray2<f64>> {
        points_to(py, &self.frame.points)
    }

    /// The expression vector (m,) float64, or None without a model.
    #[getter]
    fn e<'py>(&self, py: Python<'py>) -> Option<Bound<'py, PyArray1<f64>>> {
        self.frame.e.as_ref().map(|e| PyArray1::from_slice(py, e))
    }

    /// The head in the image, as the track file's pose columns: x, y (pixels),
    /// scale (pixels per unit of face radius), roll (radians, clockwise).
    #[getter]
    fn pose<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        let d = PyDict::new(py);
        d.set_item("x", self.pose.centre[0])?;
        d.set_item("y", self.pose.centre[1])?;
        d.set_item("scale", self.pose.scale)?;
        d.set_item("roll", self.pose.roll)?;
        Ok(d)
    }

    /// Overall confidence in [0, 1]; below 0.5 the points may be off.
    #[getter]
    fn confidence(&self) -> f32 {
        self.frame.confidence
    }

    /// Per point, the confidence in [0, 1].
    #[getter]
    fn point_confidence<'py>(&self, py: Python<'py>) -> Bound<'py, PyArray1<f32>> {
        PyArray1::from_slice(py, &self.frame.point_confidence)
    }

    /// A face is tracked in this frame.
    #[getter]
    fn success(&self) -> bool {
        self.frame.success
    }

    /// "lost", "fitted" (the person-independent fit placed the points) or
    /// "tracked" (the person's jets).
    #[getter]
    fn mode(&self) -> &'static str {
        self.mode
    }

    /// The face was (re)found by detection in this frame.
    #[getter]
    fn detected(&self) -> bool {
        self.frame.detected
    }

    /// The fit checked the jets in this frame / had to re-place them.
    #[getter]
    fn verified(&self) -> bool {
        self.verified
    }

    /// The frame's jets were made ahead, beside the last frame's search (`next`).
    #[getter]
    fn ahead(&self) -> bool {
        self.frame.ahead
    }

    #[getter]
    fn corrected(&self) -> bool {
        self.corrected
    }

    /// Jets the points' searches evaluated in this frame.
    #[getter]
    fn jets_searched(&self) -> usize {
        self.frame.evaluations
    }

    fn __repr__(&self) -> String {
        format!(
            "<mimic_tracker.TrackResult {} ({}), confidence {:.2}, {} points, {}>",
            if self.frame.success {
                "success"
            } else {
                "lost"
            },
            self.mode,
            self.frame.confidence,
            self.frame.points.len(),
            self.frame
                .e
                .as_ref()
                .map_or("no e".to_string(), |e| format!("m = {}", e.len()))
        )
    }
}
