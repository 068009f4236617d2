//! What the two panels show, drawn into pixel buffers by `mimic_tracker::render`
//! (one renderer for the screen and for recordings): the frame with its tracked
//! points, and the character in the pose the imitation gives it.

use std::path::Path;

use mimic_formats::{Character, ExpressionModel, Line};
use mimic_tracker::character_view::LoadedCharacter;
use mimic_tracker::pipeline::FrameResult;
use mimic_tracker::render::{draw_points, Canvas, PointStyle, Rgba, Transform2D};

/// Which overlays the frame panel draws.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Overlays {
    /// The tracked points (coloured by confidence; grey rings when lost).
    pub points: bool,
    /// The scheme's lines between the points.
    pub lines: bool,
}

impl Default for Overlays {
    fn default() -> Self {
        Overlays {
            points: true,
            lines: true,
        }
    }
}

/// The frame panel: the video frame (or, in remote mode, a grey field of the
/// sender's frame size) with the tracked points drawn on it.
pub fn frame_canvas(
    rgb: Option<(&[u8], u32, u32)>,
    size: (u32, u32),
    result: Option<&FrameResult>,
    lines: &[Line],
    overlays: Overlays,
) -> Canvas {
    let mut canvas = match rgb.and_then(|(data, w, h)| Canvas::from_rgb(data, w, h).ok()) {
        Some(c) => c,
        None => {
            let mut c = Canvas::new(size.0.max(1), size.1.max(1));
            c.clear(Rgba::rgb(60, 60, 64));
            c
        }
    };
    if let Some(r) = result {
        if overlays.points && !r.points.is_empty() {
            let conf: Vec<f64> = r.point_confidence.iter().map(|&c| c as f64).collect();
            let lines = if overlays.lines && !lines.is_empty() {
                Some(lines)
            } else {
                None
            };
            let style = PointStyle {
                radius: 2.5,
                ..PointStyle::default()
            };
            draw_points(
                &mut canvas,
                &r.points,
                &conf,
                !r.success,
                lines,
                &Transform2D::IDENTITY,
                &style,
            );
        }
    }
    canvas
}

/// A character ready to imitate and draw: the tracker's [`LoadedCharacter`]
/// (checks, the 3D axis convention, imitation and drawing all live there), with
/// the panel's layout.
pub struct CharacterView(LoadedCharacter);

impl std::ops::Deref for CharacterView {
    type Target = LoadedCharacter;
    fn deref(&self) -> &LoadedCharacter {
        &self.0
    }
}

impl std::ops::DerefMut for CharacterView {
    fn deref_mut(&mut self) -> &mut LoadedCharacter {
        &mut self.0
    }
}

impl CharacterView {
    /// Reads and prepares a character for the face model `model` (its m must match).
    pub fn load(path: &Path, model: &ExpressionModel) -> Result<CharacterView, String> {
        mimic_tracker::load::load_character(path, model).map(CharacterView)
    }

    pub fn new(
        character: Character,
        path: &Path,
        model: &ExpressionModel,
    ) -> Result<CharacterView, String> {
        LoadedCharacter::from_character(character, path, model).map(CharacterView)
    }

    /// The imitation panel, `width × height`, white, in the current shape.
    pub fn render(&self, width: u32, height: u32) -> Canvas {
        let (w, h) = (width.max(1), height.max(1));
        self.0.render(self.0.shape(), w, h, panel_margin(w, h))
    }
}

/// The clear border of a `width × height` imitation panel, in pixels: a share of
/// the panel, so that a head moving away from where it started stays in view.
pub fn panel_margin(width: u32, height: u32) -> f64 {
    0.08 * width.min(height) as f64
}

/// A panel as the window's texture takes it (straight, not premultiplied, RGBA).
pub fn color_image(c: &Canvas) -> egui::ColorImage {
    egui::ColorImage::from_rgba_unmultiplied(
        [c.width() as usize, c.height() as usize],
        &c.to_rgba(),
    )
}
