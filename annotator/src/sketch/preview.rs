//! The live preview: the built character (`LoadedCharacter`, the one the
//! viewer makes from the saved file) at the preview expression, drawn by the
//! tracker's renderer. Before a Build, a draft from the tracker's
//! `imitation_from_sketches`, drawn with the canvas's strokes and marked so.

use egui::{Align2, Color32, FontId, Rect, Sense, Vec2};
use mimic_formats::{Imitation, Slot, Stroke};
use mimic_tracker::character_view::LoadedCharacter;
use mimic_tracker::model::imitation::{imitation_from_sketches, SketchOptions};

use super::{draw_strokes, SketchMode};

/// A track's expressions playing in the preview (`e` of its tracked rows, in
/// the face model's units, at the track's timestamps).
pub struct Playback {
    pub path: String,
    rows: Vec<(f64, Vec<f64>)>,
    start: std::time::Instant,
}

impl Playback {
    /// The expression at `t` seconds from the start (looping).
    pub fn at(&self, t: f64) -> &[f64] {
        let (t0, t1) = (self.rows[0].0, self.rows[self.rows.len() - 1].0);
        let t = t0 + if t1 > t0 { t.rem_euclid(t1 - t0) } else { 0.0 };
        let i = self.rows.partition_point(|r| r.0 <= t).saturating_sub(1);
        &self.rows[i].1
    }
}

/// The loaded character of the current Build and its last picture.
#[derive(Default)]
pub struct PreviewCache {
    key: Option<(Imitation, Vec<Stroke>)>,
    loaded: Option<Result<LoadedCharacter, String>>,
    picture: Option<(Vec<f64>, u32, egui::TextureHandle)>,
}

impl SketchMode {
    /// Plays a track's expressions in the preview (a track of this model: m
    /// expression columns).
    pub fn play_track(&mut self, path: &str) -> Result<usize, String> {
        let t = mimic_formats::Track::read(path.trim(), None).map_err(|e| e.to_string())?;
        if t.header.m != self.model.m() {
            return Err(format!(
                "{}: has {} expression columns, the model {}",
                path.trim(),
                t.header.m,
                self.model.m()
            ));
        }
        let rows: Vec<(f64, Vec<f64>)> = t
            .rows
            .into_iter()
            .filter(|r| r.success)
            .map(|r| (r.timestamp, r.expression))
            .collect();
        if rows.is_empty() {
            return Err(format!("{}: no tracked frame", path.trim()));
        }
        let n = rows.len();
        self.playback = Some(Playback {
            path: path.trim().to_string(),
            rows,
            start: std::time::Instant::now(),
        });
        Ok(n)
    }

    /// Sets the preview's expression from the playing track at `t` seconds.
    pub fn playback_at(&mut self, t: f64) {
        if let Some(p) = &self.playback {
            self.preview_e = p.at(t).to_vec();
        }
    }

    pub(super) fn track_controls(&mut self, ui: &mut egui::Ui) {
        ui.horizontal(|ui| {
            ui.add(
                egui::TextEdit::singleline(&mut self.track_input)
                    .hint_text("track.csv")
                    .desired_width(150.0),
            )
            .on_hover_text("a track (tracker track … -o T.csv) made with this model");
            if self.playback.is_some() {
                if ui.button("Stop").clicked() {
                    self.playback = None;
                }
            } else if ui.button("Play track").clicked() {
                let p = self.track_input.clone();
                match self.play_track(&p) {
                    Ok(n) => self
                        .status
                        .info(format!("playing {n} frames of {} in the preview", p.trim())),
                    Err(e) => self.status.error(e),
                }
            }
        });
        if let Some(p) = &self.playback {
            let t = p.start.elapsed().as_secs_f64();
            self.playback_at(t);
            ui.ctx().request_repaint();
        }
    }

    /// The built character, made as the viewer makes it, while the Build is current.
    pub fn loaded_preview(&mut self) -> Option<Result<&LoadedCharacter, String>> {
        let im = self.doc.current_imitation()?.clone();
        let key = (im, self.doc.strokes.clone());
        if self.preview.key.as_ref() != Some(&key) {
            let c = self.character();
            self.preview.loaded = Some(LoadedCharacter::from_character(c, &self.file, &self.model));
            self.preview.key = Some(key);
            self.preview.picture = None;
        }
        self.preview
            .loaded
            .as_ref()
            .map(|r| r.as_ref().map_err(|e| e.clone()))
    }

    /// The character's shape at the preview expression: the built character's
    /// when the Build is current, else the draft's.
    pub fn preview_shape(&mut self) -> Result<Vec<[f64; 2]>, String> {
        let e = self.preview_e.clone();
        let flat = match self.loaded_preview() {
            Some(l) => l?.shape_for(&e, None),
            None => self.draft_shape()?,
        };
        Ok(flat.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
    }

    fn draft_shape(&self) -> Result<Vec<f64>, String> {
        let flat = |s: &Vec<[f64; 2]>| s.iter().flat_map(|p| [p[0], p[1]]).collect::<Vec<f64>>();
        let x0 = flat(&self.doc.shapes[0]);
        let m = self.model.m();
        let plus: Vec<Vec<f64>> = (1..=m)
            .map(|k| flat(&self.doc.shapes[self.slot_index(Slot::Plus(k))]))
            .collect();
        let minus: Vec<Vec<f64>> = (1..=m)
            .map(|k| flat(&self.doc.shapes[self.slot_index(Slot::Minus(k))]))
            .collect();
        let im = imitation_from_sketches(&x0, &plus, &minus, 2, &SketchOptions::default())
            .map_err(|e| e.to_string())?;
        Ok(im.character_shape(&self.preview_e, self.face_sigma()))
    }

    /// Draws the preview in a `size` square; returns its rectangle.
    pub(super) fn preview_panel(&mut self, ui: &mut egui::Ui, size: f32) -> Rect {
        let (resp, painter) = ui.allocate_painter(Vec2::splat(size), Sense::hover());
        let rect = resp.rect;
        painter.rect_filled(rect, 4.0, Color32::WHITE);
        if self.doc.landmarks.len() < 2 {
            return rect;
        }
        let note = |text: String, col: Color32| {
            painter.text(
                rect.left_bottom() + Vec2::new(4.0, -4.0),
                Align2::LEFT_BOTTOM,
                text,
                FontId::proportional(11.0),
                col,
            );
        };
        let px = (size * ui.ctx().pixels_per_point()).round().max(16.0) as u32;
        let e = self.preview_e.clone();
        match self.loaded_preview() {
            Some(Ok(_)) => {
                let stale =
                    !matches!(&self.preview.picture, Some((pe, pp, _)) if *pe == e && *pp == px);
                if stale {
                    let Some(Ok(l)) = &self.preview.loaded else {
                        return rect;
                    };
                    let canvas = l.render(&l.shape_for(&e, None), px, px, 6.0);
                    let img = egui::ColorImage::from_rgba_unmultiplied(
                        [px as usize, px as usize],
                        &canvas.to_rgba(),
                    );
                    let t =
                        ui.ctx()
                            .load_texture("sketch_preview", img, egui::TextureOptions::LINEAR);
                    self.preview.picture = Some((e, px, t));
                }
                if let Some((_, _, t)) = &self.preview.picture {
                    painter.image(
                        t.id(),
                        rect,
                        Rect::from_min_max(egui::Pos2::ZERO, egui::pos2(1.0, 1.0)),
                        Color32::WHITE,
                    );
                }
                note("built".into(), Color32::from_rgb(30, 120, 50));
            }
            Some(Err(err)) => note(format!("no preview: {err}"), Color32::DARK_RED),
            None => match self.draft_shape() {
                Ok(u) => {
                    let u: Vec<[f64; 2]> = u.chunks_exact(2).map(|c| [c[0], c[1]]).collect();
                    let s = (rect.width() / self.canvas[0] as f32)
                        .min(rect.height() / self.canvas[1] as f32);
                    let to = |p: [f64; 2]| rect.min + Vec2::new(p[0] as f32 * s, p[1] as f32 * s);
                    draw_strokes(&painter, &self.doc.strokes, &u, &to, s, 255);
                    note(
                        "draft: Build for the model the viewer uses".into(),
                        Color32::from_rgb(150, 90, 0),
                    );
                }
                Err(err) => note(format!("no preview: {err}"), Color32::DARK_RED),
            },
        }
        rect
    }
}
