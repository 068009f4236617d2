//! The drawing area: the current slot's sketch on its canvas, with the onion
//! skin of the mean, and the pointer's tools (place, move, connect, freehand,
//! tie).

use egui::{Color32, Key, PointerButton, Pos2, Rect, Sense, Stroke as EStroke, Vec2};
use mimic_formats::Stroke;

use super::{SketchMode, Tool};
use crate::common;
use crate::view::Geom;

impl SketchMode {
    pub(super) fn canvas_ui(&mut self, ui: &mut egui::Ui) {
        let (response, painter) = ui.allocate_painter(ui.available_size(), Sense::click_and_drag());
        let size = [self.canvas[0] as f32, self.canvas[1] as f32];
        self.view.handle_input(ui, &response, common::keys_free(ui));
        let geom = self.view.geom(response.rect, size);
        self.last_geom = Some(geom);
        let painter = painter.with_clip_rect(response.rect);
        let page = Rect::from_min_size(
            geom.to_screen([-0.5, -0.5]),
            Vec2::new(size[0] * geom.scale, size[1] * geom.scale),
        );
        painter.rect_filled(page, 0.0, Color32::WHITE);
        if let Some(bg) = self.doc.backgrounds[self.current].clone() {
            if let Some(t) = self.texture(ui.ctx(), &bg) {
                painter.image(
                    t,
                    page,
                    Rect::from_min_max(Pos2::ZERO, Pos2::new(1.0, 1.0)),
                    Color32::from_white_alpha(160),
                );
            }
        }
        let to = |p: [f64; 2]| geom.to_screen(p);
        if self.onion && self.current != 0 {
            draw_strokes(
                &painter,
                &self.doc.strokes,
                &self.doc.shapes[0],
                &to,
                geom.scale,
                60,
            );
        }
        let shape = self.doc.shapes[self.current].clone();
        draw_strokes(&painter, &self.doc.strokes, &shape, &to, geom.scale, 255);
        self.pointer(ui, &response, &geom);
        let shape = &self.doc.shapes[self.current];
        for (i, p) in shape.iter().enumerate() {
            let c = geom.to_screen(*p);
            let in_stroke = matches!(&self.tool, Tool::Connect(v) if v.contains(&i))
                || self.tool == Tool::Tie(Some(i));
            let col = if in_stroke {
                Color32::from_rgb(240, 140, 20)
            } else if self.doc.ties.get(i).copied().flatten().is_some() {
                Color32::from_rgb(30, 160, 70)
            } else {
                Color32::from_rgb(40, 120, 230)
            };
            painter.circle_filled(c, 4.0, col);
            if Some(i) == self.selected {
                painter.circle_stroke(c, 7.0, EStroke::new(2.0, Color32::from_rgb(20, 60, 160)));
            }
        }
        if let Tool::Connect(v) = &self.tool {
            let pts: Vec<Pos2> = v.iter().map(|&i| geom.to_screen(shape[i])).collect();
            if pts.len() >= 2 {
                painter.add(egui::Shape::dashed_line(
                    &pts,
                    EStroke::new(1.5, Color32::from_rgb(240, 140, 20)),
                    6.0,
                    4.0,
                ));
            }
        }
        if let Tool::Freehand(path) = &self.tool {
            let pts: Vec<Pos2> = path.iter().map(|p| geom.to_screen(*p)).collect();
            painter.add(egui::Shape::line(
                pts,
                EStroke::new(2.0, Color32::from_rgb(240, 140, 20)),
            ));
        }
    }

    fn hit(&self, geom: &Geom, pos: Pos2) -> Option<usize> {
        self.doc.shapes[self.current]
            .iter()
            .enumerate()
            .map(|(i, p)| (i, geom.to_screen(*p).distance(pos)))
            .filter(|(_, d)| *d < 9.0)
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .map(|(i, _)| i)
    }

    fn pointer(&mut self, ui: &egui::Ui, response: &egui::Response, geom: &Geom) {
        if ui.input(|i| i.key_down(Key::Space)) {
            return;
        }
        let press = ui.input(|i| i.pointer.press_origin());
        if response.drag_started_by(PointerButton::Primary) {
            if let Some(o) = press {
                match &mut self.tool {
                    Tool::Freehand(path) => {
                        path.clear();
                        path.push(geom.to_image(o));
                    }
                    _ => {
                        if let Some(i) = self.hit(geom, o) {
                            self.select(Some(i));
                            self.drag = Some((i, self.doc.clone()));
                        }
                    }
                }
            }
        }
        if response.dragged_by(PointerButton::Primary) {
            if let Some(pos) = response.interact_pointer_pos() {
                let img = geom.to_image(pos);
                if let Tool::Freehand(path) = &mut self.tool {
                    path.push(img);
                } else if let Some((i, _)) = &self.drag {
                    self.ed.doc.shapes[self.current][*i] = img;
                }
            }
        }
        if response.drag_stopped() {
            if let Some((_, before)) = self.drag.take() {
                if before != self.ed.doc && self.current != 0 {
                    self.ed.doc.edited[self.current] = true;
                }
                self.ed.commit(before);
            }
            if matches!(self.tool, Tool::Freehand(_)) {
                self.finish_stroke();
            }
        }
        let clicked = response.clicked_by(PointerButton::Primary)
            || response.clicked_by(PointerButton::Secondary);
        if let (true, Some(pos)) = (clicked, response.interact_pointer_pos()) {
            let hit = self.hit(geom, pos);
            let img = geom.to_image(pos);
            match &mut self.tool {
                Tool::Landmark => match hit {
                    Some(i) => self.select(Some(i)),
                    None => {
                        self.add_landmark(img);
                    }
                },
                Tool::Connect(v) => {
                    let i = match hit {
                        Some(i) => i,
                        None => {
                            let i = self.add_landmark(img);
                            if let Tool::Connect(v) = &mut self.tool {
                                v.push(i);
                            }
                            return;
                        }
                    };
                    let closes = v.len() > 2 && v[0] == i;
                    v.push(i);
                    if closes {
                        self.finish_stroke();
                    }
                }
                Tool::Freehand(_) => {}
                Tool::Tie(_) => {
                    if let Some(i) = hit {
                        self.tool = Tool::Tie(Some(i));
                        self.select(Some(i));
                        self.ed.status.info(format!(
                            "{}: now click its face point on the mean face (right)",
                            self.ed.doc.landmarks[i]
                        ));
                    }
                }
            }
        }
    }
}

pub(super) fn fit_to(shape: &[[f64; 2]], rect: Rect) -> impl Fn([f64; 2]) -> Pos2 {
    let x0 = shape.iter().map(|p| p[0]).fold(f64::INFINITY, f64::min);
    let x1 = shape.iter().map(|p| p[0]).fold(f64::NEG_INFINITY, f64::max);
    let y0 = shape.iter().map(|p| p[1]).fold(f64::INFINITY, f64::min);
    let y1 = shape.iter().map(|p| p[1]).fold(f64::NEG_INFINITY, f64::max);
    let s =
        (rect.width() as f64 / (x1 - x0).max(1e-9)).min(rect.height() as f64 / (y1 - y0).max(1e-9));
    let (cx, cy) = ((x0 + x1) / 2.0, (y0 + y1) / 2.0);
    let c = rect.center();
    move |p| {
        Pos2::new(
            c.x + ((p[0] - cx) * s) as f32,
            c.y + ((p[1] - cy) * s) as f32,
        )
    }
}

/// Draws strokes as Catmull-Rom curves through their landmarks (the tracker's
/// renderer's control points, `render::catmull_rom_controls`).
pub fn draw_strokes(
    painter: &egui::Painter,
    strokes: &[Stroke],
    shape: &[[f64; 2]],
    to: &dyn Fn([f64; 2]) -> Pos2,
    scale: f32,
    alpha: u8,
) {
    for st in strokes {
        if st.points.iter().any(|&i| i >= shape.len()) {
            continue;
        }
        let c = mimic_tracker::render::Rgba::parse_hex(&st.color).unwrap_or(
            mimic_tracker::render::Rgba {
                r: 0,
                g: 0,
                b: 0,
                a: 255,
            },
        );
        let col = Color32::from_rgba_unmultiplied(
            c.r,
            c.g,
            c.b,
            ((c.a as u32 * alpha as u32) / 255) as u8,
        );
        let stroke = EStroke::new((st.width as f32 * scale).max(1.0), col);
        let pts: Vec<[f64; 2]> = st.points.iter().map(|&i| shape[i]).collect();
        let n = pts.len();
        let segs = if st.closed { n } else { n - 1 };
        for s in 0..segs {
            let get = |k: isize| -> [f64; 2] {
                if st.closed {
                    pts[k.rem_euclid(n as isize) as usize]
                } else {
                    pts[k.clamp(0, n as isize - 1) as usize]
                }
            };
            let (p0, p1, p2, p3) = (
                get(s as isize - 1),
                get(s as isize),
                get(s as isize + 1),
                get(s as isize + 2),
            );
            let (c1, c2) = mimic_tracker::render::catmull_rom_controls(p0, p1, p2, p3);
            painter.add(egui::epaint::CubicBezierShape::from_points_stroke(
                [to(p1), to(c1), to(c2), to(p2)],
                false,
                Color32::TRANSPARENT,
                stroke,
            ));
        }
    }
}

/// Ramer–Douglas–Peucker simplification of a freehand path (tolerance in canvas pixels).
pub fn simplify(path: &[[f64; 2]], tol: f64) -> Vec<[f64; 2]> {
    if path.len() < 3 {
        return path.to_vec();
    }
    let (a, b) = (path[0], path[path.len() - 1]);
    let (dx, dy) = (b[0] - a[0], b[1] - a[1]);
    let len = (dx * dx + dy * dy).sqrt();
    let dist = |p: &[f64; 2]| {
        if len < 1e-9 {
            ((p[0] - a[0]).powi(2) + (p[1] - a[1]).powi(2)).sqrt()
        } else {
            ((p[0] - a[0]) * dy - (p[1] - a[1]) * dx).abs() / len
        }
    };
    let (k, d) = path
        .iter()
        .enumerate()
        .skip(1)
        .take(path.len() - 2)
        .map(|(i, p)| (i, dist(p)))
        .max_by(|x, y| x.1.total_cmp(&y.1))
        .unwrap();
    if d > tol {
        let mut l = simplify(&path[..=k], tol);
        let r = simplify(&path[k..], tol);
        l.pop();
        l.extend(r);
        l
    } else {
        vec![a, b]
    }
}
