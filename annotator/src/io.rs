//! Loading frames through the tracker's I/O edge (`mimic_tracker::source`).

use std::path::Path;

use mimic_tracker::source::{self, Frame, InputSpec};

/// An image, or frame `n` (0-based) of a video or image folder.
pub fn load_frame(path: &Path, frame: Option<u64>) -> Result<Frame, String> {
    match frame {
        None if is_image(path) => source::read_image_rgb(path).map_err(|e| e.to_string()),
        f => {
            let n = f.unwrap_or(0);
            let spec = InputSpec::parse(&path.display().to_string()).map_err(|e| e.to_string())?;
            let mut src = source::open(&spec, 25.0).map_err(|e| e.to_string())?;
            loop {
                match src.next_frame().map_err(|e| e.to_string())? {
                    Some(fr) if fr.index == n => return Ok(fr),
                    Some(fr) if fr.index > n => {
                        return Err(format!("{}: has no frame {n}", path.display()))
                    }
                    Some(_) => {}
                    None => return Err(format!("{}: has no frame {n}", path.display())),
                }
            }
        }
    }
}

/// True for file names the image reader takes (not videos).
pub fn is_image(path: &Path) -> bool {
    matches!(
        path.extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .as_deref(),
        Some("png" | "jpg" | "jpeg" | "bmp" | "pgm" | "ppm" | "pnm")
    )
}
