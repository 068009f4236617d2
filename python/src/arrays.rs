//! numpy arrays in and out: frames (HxWx3 RGB or HxW grey, uint8), point lists
//! (n×2 float64) and images back to Python.

use numpy::ndarray::Array3;
use numpy::{IntoPyArray, PyArray2, PyArray3, PyArrayMethods};
use pyo3::prelude::*;
use tracker::image::GrayImage;
use tracker::pipeline::FrameView;

use crate::errors::value_error;

/// A frame copied out of numpy (so that the tracker can run without the GIL).
pub enum Frame {
    Rgb {
        width: usize,
        height: usize,
        data: Vec<u8>,
    },
    Gray(GrayImage),
}

impl Frame {
    /// The same size and the same pixels.
    pub fn same_pixels(&self, other: &Frame) -> bool {
        match (self, other) {
            (
                Frame::Rgb {
                    width,
                    height,
                    data,
                },
                Frame::Rgb {
                    width: w,
                    height: h,
                    data: d,
                },
            ) => (width, height) == (w, h) && data == d,
            (Frame::Gray(a), Frame::Gray(b)) => {
                (a.width, a.height) == (b.width, b.height) && a.data == b.data
            }
            _ => false,
        }
    }

    pub fn view(&self) -> FrameView<'_> {
        match self {
            Frame::Rgb {
                width,
                height,
                data,
            } => FrameView::Rgb {
                width: *width,
                height: *height,
                data,
            },
            Frame::Gray(g) => FrameView::Gray(g),
        }
    }

    pub fn size(&self) -> (usize, usize) {
        self.view().size()
    }
}

/// What `obj` is, for messages: "float64 array of shape (4, 4)", or its type.
fn describe(obj: &Bound<'_, PyAny>) -> String {
    let attr = |name: &str| {
        obj.getattr(name)
            .and_then(|v| v.str().map(|s| s.to_string()))
            .ok()
    };
    match (attr("dtype"), attr("shape")) {
        (Some(d), Some(s)) => format!("a {d} array of shape {s}"),
        _ => format!(
            "a {}",
            obj.get_type()
                .name()
                .map(|n| n.to_string())
                .unwrap_or_else(|_| "value".into())
        ),
    }
}

/// A frame from an HxWx3 uint8 array (RGB) or an HxW uint8 array (grey); any
/// strides (a cropped or BGR-reversed view is copied in order).
pub fn frame_from(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Frame> {
    let expected = || {
        value_error(format!(
            "{what}: expected an HxWx3 uint8 array (RGB) or an HxW uint8 array (grey), found {}",
            describe(obj)
        ))
    };
    let frame = if let Ok(a) = obj.cast::<PyArray3<u8>>() {
        let r = a.readonly();
        let v = r.as_array();
        let (h, w, c) = v.dim();
        if c != 3 {
            return Err(expected());
        }
        let data = match r.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => v.iter().copied().collect(),
        };
        Frame::Rgb {
            width: w,
            height: h,
            data,
        }
    } else if let Ok(a) = obj.cast::<numpy::PyArray2<u8>>() {
        let r = a.readonly();
        let v = r.as_array();
        let (h, w) = v.dim();
        let data: Vec<u8> = match r.as_slice() {
            Ok(s) => s.to_vec(),
            Err(_) => v.iter().copied().collect(),
        };
        Frame::Gray(GrayImage::from_luma8(w, h, w, &data))
    } else {
        return Err(expected());
    };
    let (w, h) = frame.size();
    if w < 32 || h < 32 {
        return Err(value_error(format!(
            "{what}: frames of {w}×{h} are too small for the jets (at least 32×32)"
        )));
    }
    Ok(frame)
}

/// n×2 points from anything numpy reads as such (an array, a list of pairs).
pub fn points_from(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<[f64; 2]>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let bad = || {
        value_error(format!(
            "{what}: expected n×2 numbers (x, y pixels), found {}",
            describe(obj)
        ))
    };
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|_| bad())?;
    let a = arr.cast::<PyArray2<f64>>().map_err(|_| bad())?;
    let r = a.readonly();
    let v = r.as_array();
    if v.ncols() != 2 {
        return Err(bad());
    }
    Ok(v.rows().into_iter().map(|row| [row[0], row[1]]).collect())
}

/// A flat vector of numbers (e.g. e, a shape) from anything numpy reads.
pub fn floats_from(obj: &Bound<'_, PyAny>, what: &str) -> PyResult<Vec<f64>> {
    let py = obj.py();
    let np = py.import("numpy")?;
    let bad = || value_error(format!("{what}: expected numbers, found {}", describe(obj)));
    let arr = np
        .call_method1("asarray", (obj, "float64"))
        .map_err(|_| bad())?;
    let flat = arr.call_method0("ravel").map_err(|_| bad())?;
    let a = flat.cast::<numpy::PyArray1<f64>>().map_err(|_| bad())?;
    Ok(a.readonly().as_array().to_vec())
}

/// n×2 float64 array of points.
pub fn points_to<'py>(py: Python<'py>, points: &[[f64; 2]]) -> Bound<'py, PyArray2<f64>> {
    let flat: Vec<f64> = points.as_flattened().to_vec();
    let a =
        numpy::ndarray::Array2::from_shape_vec((points.len(), 2), flat).expect("n×2 from n pairs");
    a.into_pyarray(py)
}

/// `l × dims` float64 array of a flat shape.
pub fn shape_to<'py>(py: Python<'py>, shape: &[f64], dims: usize) -> Bound<'py, PyArray2<f64>> {
    let rows = shape.len() / dims.max(1);
    let a = numpy::ndarray::Array2::from_shape_vec((rows, dims), shape[..rows * dims].to_vec())
        .expect("rows × dims");
    a.into_pyarray(py)
}

/// HxWx3 uint8 array of an RGB buffer.
pub fn image_to(py: Python<'_>, rgb: Vec<u8>, width: u32, height: u32) -> Bound<'_, PyArray3<u8>> {
    Array3::from_shape_vec((height as usize, width as usize, 3), rgb)
        .expect("the canvas's RGB buffer")
        .into_pyarray(py)
}
