//! A zoomable, pannable view of an image (or a character canvas): the mapping
//! between image pixels and the screen, and the input that changes it.

use egui::{Pos2, Rect, Vec2};

/// Image pixel `(x, y)` (0-based pixel centres) ↔ screen points.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geom {
    /// Screen position of image point (0, 0)'s pixel corner (-0.5, -0.5).
    pub origin: Pos2,
    /// Screen points per image pixel.
    pub scale: f32,
    pub rect: Rect,
}

impl Geom {
    pub fn to_screen(&self, p: [f64; 2]) -> Pos2 {
        Pos2::new(
            self.origin.x + (p[0] as f32 + 0.5) * self.scale,
            self.origin.y + (p[1] as f32 + 0.5) * self.scale,
        )
    }

    pub fn to_image(&self, s: Pos2) -> [f64; 2] {
        [
            ((s.x - self.origin.x) / self.scale - 0.5) as f64,
            ((s.y - self.origin.y) / self.scale - 0.5) as f64,
        ]
    }

    /// The screen rectangle the whole image covers.
    pub fn image_rect(&self, size: [f32; 2]) -> Rect {
        Rect::from_min_size(
            self.origin,
            Vec2::new(size[0] * self.scale, size[1] * self.scale),
        )
    }
}

/// Zoom and pan state. `zoom` 1 = fit to the view.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ZoomPan {
    pub zoom: f32,
    /// Offset of the image centre from the view centre, screen points.
    pub pan: Vec2,
}

impl Default for ZoomPan {
    fn default() -> Self {
        ZoomPan {
            zoom: 1.0,
            pan: Vec2::ZERO,
        }
    }
}

impl ZoomPan {
    pub fn fit(&mut self) {
        *self = ZoomPan::default();
    }

    pub fn geom(&self, rect: Rect, size: [f32; 2]) -> Geom {
        let fit = (rect.width() / size[0].max(1.0)).min(rect.height() / size[1].max(1.0));
        let scale = fit * self.zoom;
        let centre = rect.center() + self.pan;
        let origin = centre - Vec2::new(size[0] * scale / 2.0, size[1] * scale / 2.0);
        Geom {
            origin,
            scale,
            rect,
        }
    }

    /// Zooms by `factor` keeping the screen point `about` fixed.
    pub fn zoom_about(&mut self, rect: Rect, factor: f32, about: Pos2) {
        let new_zoom = (self.zoom * factor).clamp(0.2, 40.0);
        let f = new_zoom / self.zoom;
        let centre = rect.center() + self.pan;
        let new_centre = about + (centre - about) * f;
        self.pan = new_centre - rect.center();
        self.zoom = new_zoom;
    }

    /// Mouse wheel zooms about the pointer; middle-drag (or space + drag) pans;
    /// `+`, `-`, `0` zoom in, out and fit. Returns true when something changed.
    pub fn handle_input(&mut self, ui: &egui::Ui, response: &egui::Response, keys: bool) -> bool {
        let rect = response.rect;
        let before = *self;
        if response.hovered() {
            let (scroll, zoom, pos) = ui.input(|i| {
                (
                    i.smooth_scroll_delta.y,
                    i.zoom_delta(),
                    i.pointer.hover_pos(),
                )
            });
            let factor = zoom * (scroll * 0.0025).exp();
            if (factor - 1.0).abs() > 1e-4 {
                if let Some(p) = pos {
                    self.zoom_about(rect, factor, p);
                }
            }
        }
        let space = ui.input(|i| i.key_down(egui::Key::Space));
        if response.dragged_by(egui::PointerButton::Middle)
            || (space && response.dragged_by(egui::PointerButton::Primary))
        {
            self.pan += response.drag_delta();
        }
        if keys {
            // Every press of the frame, key repeats included (`consume_key` would
            // report a held or fast-typed key once a frame).
            for step in take_zoom_keys(ui) {
                match step {
                    Some(factor) => self.zoom_about(rect, factor, rect.center()),
                    None => self.fit(),
                }
            }
        }
        *self != before
    }
}

/// This frame's zoom key presses, in order and consumed: `Some(factor)` for `+`
/// (or `=`) and `-`, `None` for `0` (fit).
fn take_zoom_keys(ui: &egui::Ui) -> Vec<Option<f32>> {
    crate::editing::take_keys(ui, |key, m| {
        if !crate::editing::plain(m) {
            return None;
        }
        match key {
            egui::Key::Plus | egui::Key::Equals => Some(Some(1.25)),
            egui::Key::Minus => Some(Some(0.8)),
            egui::Key::Num0 => Some(None),
            _ => None,
        }
    })
}
