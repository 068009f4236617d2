//! Sketch mode: author a character's 2m+1 sketches against an expression
//! model. Landmarks are shared by every sketch; each slot moves them. Strokes
//! connect landmarks and are the same in every sketch.

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use egui::{
    Align2, Color32, FontId, Key, Modifiers, PointerButton, Pos2, Rect, Sense, Stroke as EStroke,
    Vec2,
};
use mimic_formats::{Character, ExpressionModel, ModelRef, Sketch, Slot, Stroke};
use mimic_tracker::model::imitation::{imitation_from_sketches, SketchOptions};
use serde_json::{json, Value};

use crate::common::{self, Autosave, Found, History, Status};
use crate::view::{Geom, ZoomPan};

pub const SHORTCUTS: &[(&str, &str)] = &[
    ("j / k", "next / previous slot"),
    (
        "p",
        "tool: place and move landmarks (click empty space adds one to every sketch)",
    ),
    (
        "c",
        "tool: connect landmarks into a stroke (click them in order)",
    ),
    ("f", "tool: freehand stroke (drag; simplified to landmarks)"),
    (
        "Enter",
        "finish the stroke (c: click its first landmark again to close it)",
    ),
    ("Escape", "cancel the stroke"),
    ("drag a landmark", "move it in this slot"),
    ("arrows", "nudge the selected landmark (shift: 10 px)"),
    (
        "Delete",
        "delete the selected landmark (and strokes through it)",
    ),
    ("o", "onion skin of the mean on / off"),
    ("m", "reset this slot to the mean sketch"),
    ("ctrl+z / ctrl+shift+z", "undo / redo"),
    ("ctrl+s", "save character.json"),
    ("F1", "this help"),
];

pub const CHARACTER_FILE: &str = "character.json";
pub const PREFILL_FILE: &str = "prefill.json";

/// What one undo step restores.
#[derive(Debug, Clone, PartialEq)]
pub struct Doc {
    pub landmarks: Vec<String>,
    pub strokes: Vec<Stroke>,
    /// Per slot (in `slots` order), one position per landmark.
    pub shapes: Vec<Vec<[f64; 2]>>,
    pub backgrounds: Vec<Option<String>>,
}

#[derive(Debug, Clone, PartialEq)]
pub enum Tool {
    Landmark,
    Connect(Vec<usize>),
    Freehand(Vec<[f64; 2]>),
}

pub struct SketchMode {
    pub dir: PathBuf,
    pub model_path: PathBuf,
    pub model: ExpressionModel,
    face_model: mimic_tracker::model::ExpressionModel,
    pub slots: Vec<Slot>,
    pub name: String,
    pub canvas: [f64; 2],
    pub doc: Doc,
    pub history: History<Doc>,
    pub current: usize,
    pub tool: Tool,
    pub selected: Option<usize>,
    pub onion: bool,
    /// Preview expression, model-frame units, one per mode.
    pub preview_e: Vec<f64>,
    pub stroke_width: f64,
    pub stroke_color: Color32,
    pub prefill: Option<Vec<Vec<[f64; 2]>>>,
    pub background_input: String,
    textures: HashMap<String, egui::TextureHandle>,
    pub status: Status,
    pub autosave: Autosave,
    pub restore_offer: Option<Doc>,
    pub dirty: bool,
    pub help_open: bool,
    pub view: ZoomPan,
    drag: Option<(usize, Doc)>,
    pub last_geom: Option<Geom>,
}

fn xy(s: &Sketch) -> Vec<[f64; 2]> {
    s.landmarks.iter().map(|p| [p[0], p[1]]).collect()
}

fn doc_from_character(c: &Character, slots: &[Slot]) -> Result<Doc, String> {
    let mut shapes = Vec::new();
    let mut backgrounds = Vec::new();
    for s in slots {
        let sk = c
            .sketch(*s)
            .ok_or_else(|| format!("character '{}' has no sketch for slot {s}", c.name))?;
        shapes.push(xy(sk));
        backgrounds.push(sk.background.clone());
    }
    Ok(Doc {
        landmarks: c.landmarks.clone(),
        strokes: c.strokes.clone(),
        shapes,
        backgrounds,
    })
}

impl SketchMode {
    pub fn open(
        dir: PathBuf,
        model_path: PathBuf,
        name: Option<String>,
    ) -> Result<SketchMode, String> {
        let model = ExpressionModel::read(&model_path, None).map_err(|e| e.to_string())?;
        let face_model = mimic_tracker::convert::expression_model(&model)
            .map_err(|e| format!("{}: {e}", model_path.display()))?;
        let m = model.m();
        let slots = Slot::all(m);
        let check = |c: &Character, path: &Path| -> Result<(), String> {
            if c.dims != 2 {
                return Err(format!(
                    "{}: a 3D character (dims = 3); the annotator draws 2D ones",
                    path.display()
                ));
            }
            if c.model.m != m
                || c.model
                    .eigenvalues
                    .iter()
                    .zip(&model.eigenvalues)
                    .any(|(a, b)| (a - b).abs() > 1e-6 * b.abs().max(1e-12))
            {
                return Err(format!(
                    "{}: drawn against another model (m = {}, eigenvalues differ) than {} (m = {m})",
                    path.display(),
                    c.model.m,
                    model_path.display()
                ));
            }
            Ok(())
        };
        let main = dir.join(CHARACTER_FILE);
        let pre = dir.join(PREFILL_FILE);
        let mut status = Status::default();
        let mut prefill = None;
        if pre.exists() {
            let c = Character::read(&pre).map_err(|e| e.to_string())?;
            check(&c, &pre)?;
            prefill = Some(doc_from_character(&c, &slots)?);
        }
        let (doc, name, canvas) = if main.exists() {
            let c = Character::read(&main).map_err(|e| e.to_string())?;
            check(&c, &main)?;
            status.info(format!("read {}", main.display()));
            (doc_from_character(&c, &slots)?, c.name.clone(), c.canvas)
        } else if let Some(p) = &prefill {
            status.info(format!(
                "started from the pre-filled sketches of {}",
                pre.display()
            ));
            let c = Character::read(&pre).map_err(|e| e.to_string())?;
            (p.clone(), c.name.clone(), c.canvas)
        } else {
            status
                .info("new character: click to place landmarks (p), connect them into strokes (c)");
            let n = name.clone().unwrap_or_else(|| common::stem(&dir));
            (
                Doc {
                    landmarks: vec![],
                    strokes: vec![],
                    shapes: vec![vec![]; slots.len()],
                    backgrounds: vec![None; slots.len()],
                },
                n,
                [512.0, 512.0],
            )
        };
        let autosave = Autosave::new(
            &dir,
            "sketch",
            &format!("sketch:{}", common::relative_to(&dir, &dir)),
        );
        let mut s = SketchMode {
            preview_e: vec![0.0; m],
            dir,
            model_path,
            face_model,
            slots,
            name,
            canvas,
            history: History::default(),
            current: 0,
            tool: Tool::Landmark,
            selected: None,
            onion: true,
            stroke_width: 3.0,
            stroke_color: Color32::from_rgb(30, 30, 30),
            prefill: prefill.map(|d| d.shapes),
            background_input: String::new(),
            textures: HashMap::new(),
            status,
            autosave,
            restore_offer: None,
            dirty: false,
            help_open: false,
            view: ZoomPan::default(),
            drag: None,
            last_geom: None,
            model,
            doc,
        };
        s.name = if s.name.is_empty() {
            common::stem(&s.dir)
        } else {
            s.name.clone()
        };
        match s.autosave.check() {
            Found::Nothing => {}
            Found::Restorable(v) => match doc_from_json(&v, s.slots.len()) {
                Some(d) if d != s.doc => s.restore_offer = Some(d),
                Some(_) => {}
                None => s.status.error(format!(
                    "{}: not a sketch autosave for {} slots; ignored",
                    s.autosave.path.display(),
                    s.slots.len()
                )),
            },
            Found::MovedAside(p) => s.status.info(format!(
                "an autosave of other work was kept as {}",
                p.display()
            )),
            Found::Broken(e) => s.status.error(e),
        }
        Ok(s)
    }

    pub fn edit(&mut self, f: impl FnOnce(&mut Doc)) {
        let before = self.doc.clone();
        f(&mut self.doc);
        if self.doc != before {
            self.history.record(before);
            self.after_edit();
        }
    }

    fn after_edit(&mut self) {
        self.dirty = true;
        if let Err(e) = self.autosave.write(doc_to_json(&self.doc)) {
            self.status.error(format!("autosave failed: {e}"));
        }
    }

    pub fn undo(&mut self) {
        if self.history.undo(&mut self.doc) {
            self.after_edit();
        }
    }

    pub fn redo(&mut self) {
        if self.history.redo(&mut self.doc) {
            self.after_edit();
        }
    }

    /// Adds a landmark at `p` in every sketch; returns its index.
    pub fn add_landmark(&mut self, p: [f64; 2]) -> usize {
        let i = self.doc.landmarks.len();
        let mut k = i;
        while self.doc.landmarks.iter().any(|n| *n == format!("l{k}")) {
            k += 1;
        }
        let name = format!("l{k}");
        self.edit(|d| {
            d.landmarks.push(name);
            for s in &mut d.shapes {
                s.push(p);
            }
        });
        self.selected = Some(i);
        i
    }

    pub fn move_landmark(&mut self, i: usize, p: [f64; 2]) {
        let slot = self.current;
        self.edit(|d| d.shapes[slot][i] = p);
    }

    pub fn delete_landmark(&mut self, i: usize) {
        self.edit(|d| {
            d.landmarks.remove(i);
            for s in &mut d.shapes {
                s.remove(i);
            }
            d.strokes.retain(|s| !s.points.contains(&i));
            for s in &mut d.strokes {
                for p in &mut s.points {
                    if *p > i {
                        *p -= 1;
                    }
                }
            }
        });
        self.selected = None;
    }

    /// Adds a stroke through these landmarks.
    pub fn add_stroke(&mut self, points: Vec<usize>, closed: bool) -> Result<(), String> {
        if points.len() < 2 {
            return Err("a stroke needs at least 2 landmarks".into());
        }
        let color = format!(
            "#{:02x}{:02x}{:02x}",
            self.stroke_color.r(),
            self.stroke_color.g(),
            self.stroke_color.b()
        );
        let st = Stroke {
            points,
            closed,
            width: self.stroke_width,
            color,
            fill: None,
        };
        self.edit(|d| d.strokes.push(st));
        Ok(())
    }

    /// Finishes the stroke being drawn.
    pub fn finish_stroke(&mut self) {
        match std::mem::replace(&mut self.tool, Tool::Landmark) {
            Tool::Connect(mut pts) => {
                let closed = pts.len() > 2 && pts.first() == pts.last();
                if closed {
                    pts.pop();
                }
                match self.add_stroke(pts, closed) {
                    Ok(()) => self.status.info("stroke added"),
                    Err(e) => self.status.error(e),
                }
                self.tool = Tool::Connect(vec![]);
            }
            Tool::Freehand(path) => {
                let simple = simplify(&path, 4.0);
                if simple.len() >= 2 {
                    let first = self.doc.landmarks.len();
                    let before = self.doc.clone();
                    for p in &simple {
                        let k = self.doc.landmarks.len();
                        self.doc.landmarks.push(format!("l{k}"));
                        for s in &mut self.doc.shapes {
                            s.push(*p);
                        }
                    }
                    let color = format!(
                        "#{:02x}{:02x}{:02x}",
                        self.stroke_color.r(),
                        self.stroke_color.g(),
                        self.stroke_color.b()
                    );
                    self.doc.strokes.push(Stroke {
                        points: (first..first + simple.len()).collect(),
                        closed: false,
                        width: self.stroke_width,
                        color,
                        fill: None,
                    });
                    self.history.record(before);
                    self.after_edit();
                    self.status
                        .info(format!("freehand stroke: {} landmarks", simple.len()));
                }
                self.tool = Tool::Freehand(vec![]);
            }
            t => self.tool = t,
        }
    }

    /// Copies the mean sketch into the current slot.
    pub fn reset_to_mean(&mut self) {
        let slot = self.current;
        self.edit(|d| d.shapes[slot] = d.shapes[0].clone());
    }

    /// Copies the pre-filled sketch into the current slot.
    pub fn reset_to_prefill(&mut self) {
        let slot = self.current;
        if let Some(p) = &self.prefill {
            let shape = p[slot].clone();
            if shape.len() == self.doc.landmarks.len() {
                self.edit(|d| d.shapes[slot] = shape);
            } else {
                self.status
                    .error("the pre-filled sketch has other landmarks than this character");
            }
        }
    }

    /// The face model's shape for a slot: mean ± 3σ_k ṽ_k (model frame).
    pub fn reference_shape(&self, slot: Slot) -> Vec<[f64; 2]> {
        let mut e = vec![0.0; self.model.m()];
        let sig = self.face_model.sigma();
        match slot {
            Slot::Mean => {}
            Slot::Plus(k) => e[k - 1] = 3.0 * sig[k - 1],
            Slot::Minus(k) => e[k - 1] = -3.0 * sig[k - 1],
        }
        self.face_model.reconstruct(&e)
    }

    /// The character's shape for the preview expression, through the imitation
    /// model built from the current sketches.
    pub fn preview_shape(&self) -> Result<Vec<[f64; 2]>, String> {
        let flat = |s: &Vec<[f64; 2]>| s.iter().flat_map(|p| [p[0], p[1]]).collect::<Vec<f64>>();
        let x0 = flat(&self.doc.shapes[0]);
        let idx = |slot: Slot| self.slots.iter().position(|s| *s == slot).unwrap();
        let plus: Vec<Vec<f64>> = (1..=self.model.m())
            .map(|k| flat(&self.doc.shapes[idx(Slot::Plus(k))]))
            .collect();
        let minus: Vec<Vec<f64>> = (1..=self.model.m())
            .map(|k| flat(&self.doc.shapes[idx(Slot::Minus(k))]))
            .collect();
        let im = imitation_from_sketches(&x0, &plus, &minus, 2, &SketchOptions::default())
            .map_err(|e| e.to_string())?;
        let u = im.character_shape(&self.preview_e, self.face_model.sigma());
        Ok(u.chunks_exact(2).map(|c| [c[0], c[1]]).collect())
    }

    pub fn character(&self) -> Character {
        let rel = common::relative_to(&self.model_path, &self.dir);
        Character {
            name: self.name.clone(),
            dims: 2,
            canvas: self.canvas,
            model: ModelRef {
                path: rel,
                m: self.model.m(),
                scheme: self.model.scheme.name.clone(),
                eigenvalues: self.model.eigenvalues.clone(),
            },
            landmarks: self.doc.landmarks.clone(),
            strokes: self.doc.strokes.clone(),
            sketches: self
                .slots
                .iter()
                .zip(&self.doc.shapes)
                .zip(&self.doc.backgrounds)
                .map(|((s, sh), bg)| Sketch {
                    slot: *s,
                    landmarks: sh.iter().map(|p| [p[0], p[1], 0.0]).collect(),
                    background: bg.clone(),
                })
                .collect(),
            mesh: None,
            imitation: None,
        }
    }

    pub fn save(&mut self) -> Result<PathBuf, String> {
        if self.doc.landmarks.len() < 2 {
            return Err("a character needs at least 2 landmarks".into());
        }
        let path = self.dir.join(CHARACTER_FILE);
        let c = self.character();
        // Read back what would be written, so that a bad character is named, not written.
        Character::from_bytes(&c.to_bytes(), &path.display().to_string())
            .map_err(|e| e.to_string())?;
        c.write(&path).map_err(|e| e.to_string())?;
        self.dirty = false;
        self.autosave.clear();
        self.status.info(format!(
            "saved {} ({} landmarks, {} strokes, {} sketches); build it with `modeler character`",
            path.display(),
            c.landmarks.len(),
            c.strokes.len(),
            c.sketches.len()
        ));
        Ok(path)
    }

    /// Imports an image as the current slot's background (path relative to the character folder).
    pub fn import_background(&mut self, path: &str) -> Result<(), String> {
        let p = if Path::new(path).is_absolute() {
            PathBuf::from(path)
        } else {
            self.dir.join(path)
        };
        mimic_tracker::source::read_image_rgb(&p).map_err(|e| e.to_string())?;
        let rel = common::relative_to(&p, &self.dir);
        let slot = self.current;
        self.edit(|d| d.backgrounds[slot] = Some(rel));
        Ok(())
    }

    pub fn restore(&mut self, yes: bool) {
        if let Some(d) = self.restore_offer.take() {
            if yes {
                let before = std::mem::replace(&mut self.doc, d);
                self.history.record(before);
                self.dirty = true;
                self.status.info("restored the autosaved edits");
            } else {
                self.autosave.clear();
            }
        }
    }

    fn handle_keys(&mut self, ui: &egui::Ui) {
        let shift = Modifiers::SHIFT;
        for key in common::edit_keys(ui) {
            match key {
                common::EditKey::Redo => self.redo(),
                common::EditKey::Undo => self.undo(),
                common::EditKey::Save => {
                    if let Err(e) = self.save() {
                        self.status.error(format!("not saved: {e}"));
                    }
                }
            }
        }
        if !common::keys_free(ui) {
            return;
        }
        let plain = |k| common::take_key(ui, Modifiers::NONE, k);
        let n = self.slots.len();
        if plain(Key::J) {
            self.current = (self.current + 1) % n;
        }
        if plain(Key::K) {
            self.current = (self.current + n - 1) % n;
        }
        if plain(Key::P) {
            self.tool = Tool::Landmark;
        }
        if plain(Key::C) {
            self.tool = Tool::Connect(vec![]);
        }
        if plain(Key::F) {
            self.tool = Tool::Freehand(vec![]);
        }
        if plain(Key::Enter) {
            self.finish_stroke();
        }
        if plain(Key::Escape) {
            self.tool = match self.tool {
                Tool::Connect(_) => Tool::Connect(vec![]),
                Tool::Freehand(_) => Tool::Freehand(vec![]),
                Tool::Landmark => Tool::Landmark,
            };
            self.selected = None;
        }
        if plain(Key::O) {
            self.onion = !self.onion;
        }
        if plain(Key::M) {
            self.reset_to_mean();
        }
        if plain(Key::F1) {
            self.help_open = !self.help_open;
        }
        if let Some(i) = self.selected {
            if plain(Key::Delete) || plain(Key::Backspace) {
                self.delete_landmark(i);
                return;
            }
            for (key, dx, dy) in [
                (Key::ArrowLeft, -1.0, 0.0),
                (Key::ArrowRight, 1.0, 0.0),
                (Key::ArrowUp, 0.0, -1.0),
                (Key::ArrowDown, 0.0, 1.0),
            ] {
                let step = if common::take_key(ui, shift, key) {
                    10.0
                } else if plain(key) {
                    1.0
                } else {
                    continue;
                };
                let p = self.doc.shapes[self.current][i];
                self.move_landmark(i, [p[0] + step * dx, p[1] + step * dy]);
            }
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        if self.restore_offer.is_some() {
            if let Some(a) =
                common::restore_prompt(ui, &format!("the character in {}", self.dir.display()))
            {
                self.restore(a);
            }
        }
        self.handle_keys(ui);
        egui::Panel::top("sketch_top").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("sketch_status").show(ui, |ui| self.status.ui(ui));
        egui::Panel::left("sketch_slots")
            .default_size(110.0)
            .show(ui, |ui| {
                ui.heading("Slots");
                for (i, s) in self.slots.iter().enumerate() {
                    let label = match s {
                        Slot::Mean => "mean".to_string(),
                        Slot::Plus(k) => format!("+{k}  (+3σ mode {k})"),
                        Slot::Minus(k) => format!("-{k}  (-3σ mode {k})"),
                    };
                    if ui.selectable_label(self.current == i, label).clicked() {
                        self.current = i;
                    }
                }
            });
        egui::Panel::right("sketch_side")
            .default_size(280.0)
            .show(ui, |ui| self.side(ui));
        egui::CentralPanel::default().show(ui, |ui| self.canvas_ui(ui));
        common::help_window(ui.ctx(), &mut self.help_open, "sketch", SHORTCUTS);
    }

    fn toolbar(&mut self, ui: &mut egui::Ui) {
        ui.horizontal_wrapped(|ui| {
            ui.strong("Sketch");
            ui.label(format!(
                "{} — slot {} — {} landmarks, {} strokes",
                self.name,
                self.slots[self.current],
                self.doc.landmarks.len(),
                self.doc.strokes.len()
            ));
            ui.separator();
            if ui
                .selectable_label(self.tool == Tool::Landmark, "Landmarks")
                .on_hover_text("p")
                .clicked()
            {
                self.tool = Tool::Landmark;
            }
            if ui
                .selectable_label(matches!(self.tool, Tool::Connect(_)), "Connect")
                .on_hover_text("c")
                .clicked()
            {
                self.tool = Tool::Connect(vec![]);
            }
            if ui
                .selectable_label(matches!(self.tool, Tool::Freehand(_)), "Freehand")
                .on_hover_text("f")
                .clicked()
            {
                self.tool = Tool::Freehand(vec![]);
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
            ui.color_edit_button_srgba(&mut self.stroke_color)
                .on_hover_text("stroke colour");
            ui.checkbox(&mut self.onion, "Onion skin");
            ui.separator();
            if ui.button("From mean").on_hover_text("m").clicked() {
                self.reset_to_mean();
            }
            if self.prefill.is_some() && ui.button("From pre-fill").clicked() {
                self.reset_to_prefill();
            }
            if ui
                .add_enabled(self.history.can_undo(), egui::Button::new("Undo"))
                .on_hover_text("ctrl+z")
                .clicked()
            {
                self.undo();
            }
            if ui
                .add_enabled(self.history.can_redo(), egui::Button::new("Redo"))
                .on_hover_text("ctrl+shift+z")
                .clicked()
            {
                self.redo();
            }
            if ui
                .button(if self.dirty { "Save*" } else { "Save" })
                .on_hover_text("ctrl+s")
                .clicked()
            {
                if let Err(e) = self.save() {
                    self.status.error(format!("not saved: {e}"));
                }
            }
            if ui.button("Help").on_hover_text("F1").clicked() {
                self.help_open = !self.help_open;
            }
        });
    }

    fn side(&mut self, ui: &mut egui::Ui) {
        let slot = self.slots[self.current];
        ui.heading(format!("Face model: {slot}"));
        let shape = self.reference_shape(slot);
        let scheme = self.model.scheme.clone();
        let (resp, painter) =
            ui.allocate_painter(Vec2::splat(ui.available_width().min(260.0)), Sense::hover());
        painter.rect_filled(resp.rect, 4.0, ui.visuals().extreme_bg_color);
        let fit = fit_to(&shape, resp.rect.shrink(12.0));
        for line in &scheme.lines {
            let mut pts: Vec<Pos2> = line.points.iter().map(|&i| fit(shape[i])).collect();
            if line.closed {
                pts.push(pts[0]);
            }
            painter.add(egui::Shape::line(
                pts,
                EStroke::new(1.5, Color32::LIGHT_GRAY),
            ));
        }
        ui.separator();
        ui.heading("Preview");
        let sig = self.face_model.sigma().to_vec();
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
        let (resp, painter) =
            ui.allocate_painter(Vec2::splat(ui.available_width().min(260.0)), Sense::hover());
        painter.rect_filled(resp.rect, 4.0, Color32::WHITE);
        if self.doc.landmarks.len() >= 2 {
            match self.preview_shape() {
                Ok(u) => {
                    let s = (resp.rect.width() / self.canvas[0] as f32)
                        .min(resp.rect.height() / self.canvas[1] as f32);
                    let to =
                        |p: [f64; 2]| resp.rect.min + Vec2::new(p[0] as f32 * s, p[1] as f32 * s);
                    draw_strokes(&painter, &self.doc.strokes, &u, &to, s, 255);
                }
                Err(e) => {
                    painter.text(
                        resp.rect.center(),
                        Align2::CENTER_CENTER,
                        format!("no preview: {e}"),
                        FontId::proportional(11.0),
                        Color32::DARK_RED,
                    );
                }
            }
        }
        ui.separator();
        ui.label("Background of this slot (image path):");
        ui.horizontal(|ui| {
            ui.add(egui::TextEdit::singleline(&mut self.background_input).desired_width(160.0))
                .on_hover_text("relative to the character folder");
            if ui.button("Import").clicked() {
                let p = self.background_input.clone();
                if let Err(e) = self.import_background(&p) {
                    self.status.error(e);
                }
            }
        });
    }

    fn texture(&mut self, ctx: &egui::Context, rel: &str) -> Option<egui::TextureId> {
        if !self.textures.contains_key(rel) {
            let f = mimic_tracker::source::read_image_rgb(&self.dir.join(rel)).ok()?;
            let t = common::rgb_texture(ctx, rel, f.width as usize, f.height as usize, &f.rgb);
            self.textures.insert(rel.to_string(), t);
        }
        self.textures.get(rel).map(|t| t.id())
    }

    fn canvas_ui(&mut self, ui: &mut egui::Ui) {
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
            let in_stroke = matches!(&self.tool, Tool::Connect(v) if v.contains(&i));
            let col = if in_stroke {
                Color32::from_rgb(240, 140, 20)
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
                            self.selected = Some(i);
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
                    self.doc.shapes[self.current][*i] = img;
                }
            }
        }
        if response.drag_stopped() {
            if let Some((_, before)) = self.drag.take() {
                if before != self.doc {
                    self.history.record(before);
                    self.after_edit();
                }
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
                    Some(i) => self.selected = Some(i),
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
            }
        }
    }
}

fn fit_to(shape: &[[f64; 2]], rect: Rect) -> impl Fn([f64; 2]) -> Pos2 {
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

pub fn doc_to_json(d: &Doc) -> Value {
    json!({
        "landmarks": d.landmarks,
        "strokes": d.strokes.iter().map(|s| json!({"points": s.points, "closed": s.closed, "width": s.width, "color": s.color, "fill": s.fill})).collect::<Vec<_>>(),
        "shapes": d.shapes,
        "backgrounds": d.backgrounds,
    })
}

pub fn doc_from_json(v: &Value, slots: usize) -> Option<Doc> {
    let landmarks: Vec<String> = serde_json::from_value(v.get("landmarks")?.clone()).ok()?;
    let shapes: Vec<Vec<[f64; 2]>> = serde_json::from_value(v.get("shapes")?.clone()).ok()?;
    let backgrounds: Vec<Option<String>> =
        serde_json::from_value(v.get("backgrounds")?.clone()).ok()?;
    if shapes.len() != slots
        || backgrounds.len() != slots
        || shapes.iter().any(|s| s.len() != landmarks.len())
    {
        return None;
    }
    let mut strokes = Vec::new();
    for s in v.get("strokes")?.as_array()? {
        let points: Vec<usize> = serde_json::from_value(s.get("points")?.clone()).ok()?;
        if points.iter().any(|&i| i >= landmarks.len()) {
            return None;
        }
        strokes.push(Stroke {
            points,
            closed: s.get("closed")?.as_bool()?,
            width: s.get("width")?.as_f64()?,
            color: s.get("color")?.as_str()?.to_string(),
            fill: s.get("fill").and_then(Value::as_str).map(String::from),
        });
    }
    Some(Doc {
        landmarks,
        strokes,
        shapes,
        backgrounds,
    })
}
