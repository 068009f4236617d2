//! The panels around the canvas: the toolbar (tools, pre-fill, build, file,
//! SVG),
//! the slot list (scrolls; edited slots marked) and the side panel (the face
//! model to tie landmarks to, the live preview, names, ties, background).
//! Every panel scales its pictures to the window and scrolls the rest.

use egui::{Color32, Pos2, Rect, Sense, Stroke as EStroke, Vec2};
use mimic_formats::Slot;

use super::canvas::fit_to;
use super::{SketchMode, Tool};

/// The label of a slot in the list.
pub fn slot_label(s: Slot, edited: bool) -> String {
    let base = match s {
        Slot::Mean => "mean".to_string(),
        Slot::Plus(k) => format!("+{k}  (+3σ mode {k})"),
        Slot::Minus(k) => format!("-{k}  (-3σ mode {k})"),
    };
    if edited && s != Slot::Mean {
        format!("{base}  (edited)")
    } else {
        base
    }
}

impl SketchMode {
    pub(super) fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("Sketch");
            ui.label(format!(
                "{} — slot {} — {} landmarks, {} strokes, {} ties",
                self.name,
                self.slots[self.current],
                self.doc.landmarks.len(),
                self.doc.strokes.len(),
                self.doc.ties.iter().flatten().count()
            ));
            ui.separator();
            self.tool_buttons(ui);
            ui.separator();
            self.model_buttons(ui);
            ui.separator();
            self.file_buttons(ui);
        });
    }

    fn tool_buttons(&mut self, ui: &mut egui::Ui) {
        let tools = [
            (Tool::Landmark, "Landmarks", "p: place and move landmarks"),
            (
                Tool::Connect(vec![]),
                "Connect",
                "c: connect landmarks into a stroke",
            ),
            (Tool::Freehand(vec![]), "Freehand", "f: draw a stroke"),
            (
                Tool::Tie(None),
                "Tie",
                "t: click a landmark, then its face point on the face model",
            ),
        ];
        for (tool, label, tip) in tools {
            let on = std::mem::discriminant(&self.tool) == std::mem::discriminant(&tool);
            if ui.selectable_label(on, label).on_hover_text(tip).clicked() {
                self.tool = tool;
            }
        }
        if matches!(self.tool, Tool::Connect(_))
            && ui.button("Finish stroke").on_hover_text("Enter").clicked()
        {
            self.finish_stroke();
        }
        ui.add(
            egui::DragValue::new(&mut self.stroke_width)
                .range(0.5..=40.0)
                .prefix("width "),
        )
        .on_hover_text("stroke width");
        // A light frame, so that a dark colour shows on the dark theme.
        egui::Frame::new()
            .fill(Color32::from_gray(235))
            .stroke(EStroke::new(1.0, Color32::from_gray(140)))
            .inner_margin(2.0)
            .corner_radius(3.0)
            .show(ui, |ui| {
                ui.color_edit_button_srgba(&mut self.stroke_color)
                    .on_hover_text("stroke colour");
            });
        ui.checkbox(&mut self.onion, "Onion skin");
    }

    fn model_buttons(&mut self, ui: &mut egui::Ui) {
        let idle = self.job.is_none();
        if ui
            .button("From mean")
            .on_hover_text("m: this slot becomes the mean sketch again")
            .clicked()
        {
            self.reset_to_mean();
        }
        if self.prefill.is_some() && ui.button("From pre-fill").clicked() {
            self.reset_to_prefill();
        }
        let mut start = None;
        if ui
            .add_enabled(idle, egui::Button::new("Pre-fill"))
            .on_hover_text("modeler prefill: the face model's expressions carried onto the mean sketch (through the ties), into every slot you have not edited; undo with ctrl+z")
            .clicked()
        {
            start = Some(self.start_prefill(false));
        }
        if ui
            .add_enabled(idle, egui::Button::new("Pre-fill all"))
            .on_hover_text("as Pre-fill, but also replaces the slots you edited")
            .clicked()
        {
            start = Some(self.start_prefill(true));
        }
        let stale = self.doc.current_imitation().is_none();
        let build = if stale { "Build*" } else { "Build" };
        if ui
            .add_enabled(idle, egui::Button::new(build))
            .on_hover_text("modeler character: the imitation model from the sketches; Save writes it into the character, for the viewer (* : not built for these sketches)")
            .clicked()
        {
            start = Some(self.start_build());
        }
        if let Some(Err(e)) = start {
            self.status.error(e);
        }
        if !idle {
            ui.spinner();
        }
        let (undo, redo) = (self.history.can_undo(), self.history.can_redo());
        if ui
            .add_enabled(undo, egui::Button::new("Undo"))
            .on_hover_text("ctrl+z")
            .clicked()
        {
            self.undo();
        }
        if ui
            .add_enabled(redo, egui::Button::new("Redo"))
            .on_hover_text("ctrl+shift+z")
            .clicked()
        {
            self.redo();
        }
    }

    fn file_buttons(&mut self, ui: &mut egui::Ui) {
        if ui
            .button(if self.dirty { "Save*" } else { "Save" })
            .on_hover_text("ctrl+s")
            .clicked()
        {
            self.save_reporting();
        }
        ui.add(egui::TextEdit::singleline(&mut self.path_input).desired_width(180.0))
            .on_hover_text("the character file (Save as writes here)");
        let typed = std::path::PathBuf::from(self.path_input.trim());
        if ui
            .button("Open")
            .on_hover_text("open the character file named on the left")
            .clicked()
        {
            if let Err(e) = self.open_other(&typed) {
                self.status.error(format!("not opened: {e}"));
            }
        }
        if ui
            .button("Save as")
            .on_hover_text("save to the file named on the left")
            .clicked()
        {
            if let Err(e) = self.save_as(&typed) {
                self.status.error(format!("not saved: {e}"));
            }
        }
        let idle = self.dialog.is_none();
        if ui
            .add_enabled(idle, egui::Button::new("Open…"))
            .on_hover_text("choose a character file in a dialog")
            .clicked()
        {
            self.ask(super::dialog::Ask::Open);
        }
        if ui
            .add_enabled(idle, egui::Button::new("Save as…"))
            .on_hover_text("choose where to save in a dialog")
            .clicked()
        {
            self.ask(super::dialog::Ask::SaveAs);
        }
        ui.separator();
        self.svg_buttons(ui);
        ui.separator();
        if ui.button("Help").on_hover_text("F1").clicked() {
            self.help_open = !self.help_open;
        }
    }

    pub(super) fn slot_list(&mut self, ui: &mut egui::Ui) {
        ui.heading("Slots");
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                for i in 0..self.slots.len() {
                    let label = slot_label(self.slots[i], self.doc.edited[i]);
                    let r = ui.selectable_label(self.current == i, label);
                    let r = if self.doc.edited[i] && i != 0 {
                        r.on_hover_text("edited by hand: Pre-fill leaves it alone")
                    } else {
                        r
                    };
                    if r.clicked() {
                        self.current = i;
                    }
                    if self.current == i {
                        if self.scroll_to_slot {
                            r.scroll_to_me(Some(egui::Align::Center));
                            self.scroll_to_slot = false;
                        }
                        self.layout.current_slot_row = r.rect;
                    }
                }
            });
    }

    pub(super) fn side(&mut self, ui: &mut egui::Ui) {
        // The two pictures share what the window leaves after the headings and
        // a minimum for the controls below them, which scroll.
        let w = ui.available_width();
        let pic = w
            .min(260.0)
            .min(((ui.available_height() - 140.0) / 2.0 - 24.0).max(80.0));
        let slot = self.slots[self.current];
        ui.strong(format!("Face model: {slot}"))
            .on_hover_text("Tie: click a landmark on the canvas, then its point here");
        self.face_panel(ui, pic);
        ui.strong("Preview");
        self.layout.preview = self.preview_panel(ui, pic);
        ui.separator();
        egui::ScrollArea::vertical()
            .auto_shrink([false, false])
            .show(ui, |ui| {
                self.track_controls(ui);
                self.preview_controls(ui);
                ui.separator();
                self.landmark_panel(ui);
                ui.separator();
                self.ties_list(ui);
                ui.separator();
                self.background_panel(ui);
            });
    }

    fn face_panel(&mut self, ui: &mut egui::Ui, size: f32) {
        let shape = self.reference_shape(self.slots[self.current]);
        let scheme = self.model.scheme.clone();
        let (resp, painter) = ui.allocate_painter(Vec2::splat(size), Sense::click());
        self.layout.face = resp.rect;
        painter.rect_filled(resp.rect, 4.0, ui.visuals().extreme_bg_color);
        let fit = fit_to(&shape, resp.rect.shrink(12.0));
        let pts: Vec<Pos2> = shape.iter().map(|p| fit(*p)).collect();
        for line in &scheme.lines {
            let mut l: Vec<Pos2> = line.points.iter().map(|&i| pts[i]).collect();
            if line.closed {
                l.push(l[0]);
            }
            painter.add(egui::Shape::line(l, EStroke::new(1.5, Color32::LIGHT_GRAY)));
        }
        let hover = resp.hover_pos().and_then(|h| nearest(&pts, h, 8.0));
        for (k, p) in pts.iter().enumerate() {
            let tied = self.doc.ties.iter().position(|t| *t == Some(k));
            let col = match (tied, Some(k) == hover) {
                (_, true) => Color32::from_rgb(240, 140, 20),
                (Some(_), _) => Color32::from_rgb(60, 200, 90),
                _ => Color32::from_gray(150),
            };
            painter.circle_filled(*p, if tied.is_some() { 3.5 } else { 2.5 }, col);
        }
        if let Some(k) = hover {
            let tip = match self.doc.ties.iter().position(|t| *t == Some(k)) {
                Some(i) => format!("{} <- {}", scheme.points[k].name, self.doc.landmarks[i]),
                None => scheme.points[k].name.clone(),
            };
            painter.text(
                resp.rect.left_top() + Vec2::new(4.0, 4.0),
                egui::Align2::LEFT_TOP,
                tip,
                egui::FontId::proportional(12.0),
                ui.visuals().strong_text_color(),
            );
        }
        if resp.clicked() {
            let k = resp
                .interact_pointer_pos()
                .and_then(|p| nearest(&pts, p, 8.0));
            match (&self.tool, k) {
                (Tool::Tie(Some(i)), Some(k)) => {
                    let i = *i;
                    self.tie(i, Some(k));
                    self.tool = Tool::Tie(None);
                }
                (_, Some(k)) => self.status.info(format!(
                    "{}: to tie a landmark to it, choose Tie (t), click the landmark, then this point",
                    scheme.points[k].name
                )),
                _ => {}
            }
        }
        self.face_geom = Some((resp.rect, pts));
    }

    fn preview_controls(&mut self, ui: &mut egui::Ui) {
        let sig = self.face_sigma().to_vec();
        for (k, e) in self.preview_e.iter_mut().enumerate() {
            let s = 3.0 * sig[k];
            ui.add(
                egui::Slider::new(e, -s..=s)
                    .text(format!("mode {}", k + 1))
                    .show_value(false),
            );
        }
        if ui.button("Reset preview").clicked() {
            self.preview_e.iter_mut().for_each(|e| *e = 0.0);
        }
    }

    fn landmark_panel(&mut self, ui: &mut egui::Ui) {
        let Some(i) = self.selected.filter(|&i| i < self.doc.landmarks.len()) else {
            ui.weak("Select a landmark to name it or tie it to a face point.");
            return;
        };
        ui.horizontal(|ui| {
            let label = ui.label("Name");
            let r = ui
                .add(egui::TextEdit::singleline(&mut self.name_input).desired_width(120.0))
                .labelled_by(label.id)
                .on_hover_text("the landmark's name (Enter applies it)");
            let enter = ui.input(|inp| inp.key_pressed(egui::Key::Enter));
            if r.lost_focus() || (r.has_focus() && enter) {
                let name = self.name_input.clone();
                if name != self.doc.landmarks[i] {
                    if let Err(e) = self.rename_landmark(i, &name) {
                        self.status.error(e);
                        self.name_input = self.doc.landmarks[i].clone();
                    }
                }
            }
        });
        let names: Vec<String> = self
            .model
            .scheme
            .points
            .iter()
            .map(|p| p.name.clone())
            .collect();
        let current = self.doc.ties[i].map(|k| names[k].clone());
        let mut chosen = None;
        egui::ComboBox::from_label("face point")
            .selected_text(current.clone().unwrap_or_else(|| "(not tied)".into()))
            .height(240.0)
            .show_ui(ui, |ui| {
                for (k, n) in names.iter().enumerate() {
                    if ui.selectable_label(current.as_deref() == Some(n), n).clicked() {
                        chosen = Some(k);
                    }
                }
            })
            .response
            .on_hover_text("the scheme's point names: choosing one names the landmark after it and ties the two");
        if let Some(k) = chosen {
            if !self.doc.landmarks.iter().any(|n| *n == names[k]) {
                let _ = self.rename_landmark(i, &names[k]);
                self.name_input = names[k].clone();
            }
            self.tie(i, Some(k));
        }
        if current.is_some() && ui.button("Untie").clicked() {
            self.tie(i, None);
        }
    }

    fn ties_list(&mut self, ui: &mut egui::Ui) {
        let n = self.doc.ties.iter().flatten().count();
        ui.strong(format!("Ties ({n}; pre-fill uses them from 3 on)"));
        let mut untie = None;
        for (i, t) in self.doc.ties.iter().enumerate() {
            let Some(k) = t else { continue };
            ui.horizontal(|ui| {
                ui.label(format!(
                    "{} -> {}",
                    self.doc.landmarks[i], self.model.scheme.points[*k].name
                ));
                if ui.small_button("x").on_hover_text("untie").clicked() {
                    untie = Some(i);
                }
            });
        }
        if let Some(i) = untie {
            self.tie(i, None);
        }
    }

    fn background_panel(&mut self, ui: &mut egui::Ui) {
        ui.label("Background of this slot (image path):");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.background_input).desired_width(150.0))
                .on_hover_text("relative to the character's folder");
            if ui.button("Import").clicked() {
                let p = self.background_input.clone();
                if let Err(e) = self.import_background(&p) {
                    self.status.error(e);
                }
            }
        });
    }
}

/// The index of the point nearest `at`, within `radius` screen points.
pub fn nearest(pts: &[Pos2], at: Pos2, radius: f32) -> Option<usize> {
    pts.iter()
        .enumerate()
        .map(|(i, p)| (i, p.distance(at)))
        .filter(|(_, d)| *d < radius)
        .min_by(|a, b| a.1.total_cmp(&b.1))
        .map(|(i, _)| i)
}

/// A rectangle fully inside another (for layout checks).
pub fn inside(inner: Rect, outer: Rect) -> bool {
    outer.expand(0.5).contains_rect(inner)
}
