//! Sketch mode: author a character's 2m+1 sketches against an expression
//! model. Landmarks are shared by every sketch; each slot moves them. Strokes
//! connect landmarks and are the same in every sketch. Pre-fill and Build run
//! the modeler ([`modeler`]); the preview draws the built character through
//! `mimic_tracker::character_view`.
//!
//! Modules by concern: [`doc`] (the document, its autosave and file forms),
//! [`edit`] (edits, all undoable), [`modeler`] (pre-fill and build),
//! [`panels`] (toolbar, slot list, side panel), [`canvas`] (the drawing area),
//! [`preview`] (the built character, drawn by the tracker's renderer).

pub mod canvas;
pub mod dialog;
pub mod doc;
pub mod edit;
pub mod modeler;
pub mod panels;
pub mod preview;
pub mod svg;

use std::collections::HashMap;
use std::path::{Path, PathBuf};

use egui::{Color32, Key, Modifiers, Rect};
use mimic_formats::{Character, ExpressionModel, Slot};

pub use canvas::{draw_strokes, simplify};
pub use doc::{doc_from_json, doc_to_json, Built, Doc};
pub use modeler::{JobKind, ModelerCommand};

use crate::common::{self, Status};
use crate::editing::{self, Autosave, Editor, Keys};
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
        "t",
        "tool: tie a landmark to a face point (click the landmark, then the point on the face)",
    ),
    (
        "Enter",
        "finish the stroke (c: click its first landmark again to close it)",
    ),
    ("Escape", "cancel the stroke or tie"),
    (
        "drag a landmark",
        "move it in this slot (the slot becomes edited)",
    ),
    ("arrows", "nudge the selected landmark (shift: 10 px)"),
    (
        "Delete",
        "delete the selected landmark (and strokes through it)",
    ),
    ("o", "onion skin of the mean on / off"),
    ("m", "reset this slot to the mean sketch"),
    ("ctrl+z / ctrl+shift+z", "undo / redo"),
    ("ctrl+s", "save the character file"),
    ("F1", "this help"),
];

pub const CHARACTER_FILE: &str = "character.json";
pub const PREFILL_FILE: &str = "prefill.json";

#[derive(Debug, Clone, PartialEq)]
pub enum Tool {
    Landmark,
    Connect(Vec<usize>),
    Freehand(Vec<[f64; 2]>),
    /// Tie a landmark (chosen first) to a face point.
    Tie(Option<usize>),
}

/// Where the last frame put the panels (screen points), for tests and checks.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Layout {
    pub window: Rect,
    pub slots: Rect,
    pub side: Rect,
    pub canvas: Rect,
    pub face: Rect,
    pub preview: Rect,
    /// The current slot's row in the slot list.
    pub current_slot_row: Rect,
}

pub struct SketchMode {
    /// The character file (`FOLDER/character.json` when a folder was opened).
    pub file: PathBuf,
    /// Its folder: backgrounds and the model path are relative to it.
    pub dir: PathBuf,
    pub model_path: PathBuf,
    pub model: ExpressionModel,
    face_model: mimic_tracker::model::ExpressionModel,
    pub slots: Vec<Slot>,
    pub name: String,
    pub canvas: [f64; 2],
    /// The sketches: their history, autosave and status line.
    pub ed: Editor<Doc>,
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
    /// The selected landmark's name being typed (applied on Enter or leaving).
    pub name_input: String,
    /// The file path typed into the Open / Save as field.
    pub path_input: String,
    textures: HashMap<String, egui::TextureHandle>,
    pub help_open: bool,
    pub view: ZoomPan,
    drag: Option<(usize, Doc)>,
    pub last_geom: Option<Geom>,
    /// The mean face's screen mapping in the side panel (for ties).
    pub face_geom: Option<(Rect, Vec<egui::Pos2>)>,
    pub modeler: ModelerCommand,
    pub job: Option<modeler::Job>,
    /// The track path typed for the preview, and the track playing.
    pub track_input: String,
    pub playback: Option<preview::Playback>,
    /// A native file dialog in flight.
    pub dialog: Option<dialog::Dialog>,
    preview: preview::PreviewCache,
    pub layout: Layout,
    scroll_to_slot: bool,
}

/// What a key press does in sketch mode (SHORTCUTS), besides the editing
/// shortcuts of [`editing::edit_command`].
#[derive(Debug, Clone, PartialEq)]
pub enum Action {
    NextSlot,
    PrevSlot,
    Tool(Tool),
    Finish,
    Cancel,
    Onion,
    ResetToMean,
    Help,
    /// Delete the selected landmark.
    Delete,
    /// Move the selected landmark in this slot by this much.
    Nudge(f64, f64),
}

/// Opening a character: `path` is a character file (any name) or a folder
/// (its `character.json`). Returns the file and its folder.
pub fn resolve_path(path: &Path) -> (PathBuf, PathBuf) {
    let is_file = path.is_file()
        || (!path.is_dir()
            && path
                .extension()
                .is_some_and(|e| e.eq_ignore_ascii_case("json")));
    if is_file {
        let dir = match path.parent() {
            Some(p) if !p.as_os_str().is_empty() => p.to_path_buf(),
            _ => PathBuf::from("."),
        };
        (path.to_path_buf(), dir)
    } else {
        (path.join(CHARACTER_FILE), path.to_path_buf())
    }
}

/// The model of a character file when `--model` is not given: the one its
/// `model.path` names (relative to the file's folder).
pub fn model_of(path: &Path) -> Result<PathBuf, String> {
    let (file, dir) = resolve_path(path);
    if !file.is_file() {
        return Err(format!(
            "{}: a new character needs --model MODEL.npz",
            file.display()
        ));
    }
    let c = Character::read(&file).map_err(|e| e.to_string())?;
    let p = Path::new(&c.model.path);
    Ok(if p.is_absolute() {
        p.to_path_buf()
    } else {
        dir.join(p)
    })
}

/// The autosave of a character file, in its folder; its key names the file
/// (`sketch:` alone for a folder's `character.json`, as before files could be
/// opened, so that such an autosave is still offered back).
fn autosave_for(file: &Path, dir: &Path) -> Autosave {
    let name = file
        .file_name()
        .map(|n| n.to_string_lossy().to_string())
        .unwrap_or_default();
    let key = if name == CHARACTER_FILE {
        String::new()
    } else {
        name
    };
    Autosave::new(dir, "sketch", &format!("sketch:{key}"))
}

fn check_model(
    c: &Character,
    path: &Path,
    model: &ExpressionModel,
    model_path: &Path,
) -> Result<(), String> {
    if c.dims != 2 {
        return Err(format!(
            "{}: a 3D character (dims = 3); the annotator draws 2D ones",
            path.display()
        ));
    }
    let m = model.m();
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
}

impl Default for Layout {
    fn default() -> Layout {
        Layout {
            window: Rect::NOTHING,
            slots: Rect::NOTHING,
            side: Rect::NOTHING,
            canvas: Rect::NOTHING,
            face: Rect::NOTHING,
            preview: Rect::NOTHING,
            current_slot_row: Rect::NOTHING,
        }
    }
}

impl SketchMode {
    /// Opens `path` (a character file, or a folder: its `character.json`;
    /// either may not exist yet) against the expression model.
    pub fn open(
        path: PathBuf,
        model_path: PathBuf,
        name: Option<String>,
    ) -> Result<SketchMode, String> {
        let model = ExpressionModel::read(&model_path, None).map_err(|e| e.to_string())?;
        let face_model = mimic_tracker::convert::expression_model(&model)
            .map_err(|e| format!("{}: {e}", model_path.display()))?;
        let (file, dir) = resolve_path(&path);
        let slots = Slot::all(model.m());
        let mut status = Status::default();
        let read = |p: &Path| -> Result<(Character, Doc, Vec<String>), String> {
            let c = Character::read(p).map_err(|e| e.to_string())?;
            check_model(&c, p, &model, &model_path)?;
            let (d, unknown) = doc::doc_from_character(&c, &slots, &model.scheme)?;
            Ok((c, d, unknown))
        };
        let pre = dir.join(PREFILL_FILE);
        let prefill = if pre.is_file() {
            Some(read(&pre)?)
        } else {
            None
        };
        let (doc, name, canvas, unknown) = if file.is_file() {
            let (c, d, u) = read(&file)?;
            status.info(format!("read {}", file.display()));
            (d, c.name, c.canvas, u)
        } else if let Some((c, d, u)) = &prefill {
            status.info(format!(
                "started from the pre-filled sketches of {}",
                pre.display()
            ));
            (d.clone(), c.name.clone(), c.canvas, u.clone())
        } else {
            status.info("new character: click to place landmarks (p), connect them into strokes (c), tie them to face points (t), then Pre-fill and Build");
            let n = name.clone().unwrap_or_else(|| common::stem(&file));
            (Doc::empty(slots.len()), n, [512.0, 512.0], vec![])
        };
        if !unknown.is_empty() {
            status.error(format!(
                "ties to face points the model's scheme '{}' lacks were dropped: {}",
                model.scheme.name,
                unknown.join(", ")
            ));
        }
        let autosave = autosave_for(&file, &dir);
        let mut s = SketchMode {
            preview_e: vec![0.0; model.m()],
            file,
            dir,
            model_path,
            face_model,
            slots,
            name: if name.is_empty() { String::new() } else { name },
            canvas,
            ed: Editor::new(doc, autosave, doc_to_json),
            current: 0,
            tool: Tool::Landmark,
            selected: None,
            onion: true,
            stroke_width: 3.0,
            stroke_color: Color32::from_rgb(30, 30, 30),
            prefill: prefill.map(|(_, d, _)| d.shapes),
            background_input: String::new(),
            name_input: String::new(),
            path_input: String::new(),
            textures: HashMap::new(),
            help_open: false,
            view: ZoomPan::default(),
            drag: None,
            last_geom: None,
            face_geom: None,
            modeler: modeler::find_modeler(),
            job: None,
            dialog: None,
            track_input: String::new(),
            playback: None,
            preview: Default::default(),
            layout: Layout::default(),
            scroll_to_slot: false,
            model,
        };
        s.ed.status = status;
        if s.name.is_empty() {
            s.name = common::stem(&s.file);
        }
        s.path_input = s.file.display().to_string();
        s.check_autosave();
        Ok(s)
    }

    /// Offers an autosave of these sketches back (the imitation is not
    /// autosaved: the offer keeps the current one).
    fn check_autosave(&mut self) {
        let (slots, built) = (self.slots.len(), self.ed.doc.built.clone());
        self.ed.check_autosave(
            |v| doc_from_json(v, slots).map(|d| Doc { built, ..d }),
            &format!("a sketch autosave for {slots} slots"),
        );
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

    /// The face model's σ per mode.
    pub fn face_sigma(&self) -> &[f64] {
        self.face_model.sigma()
    }

    /// The character file as Save writes it: the sketches, edited flags, ties
    /// and the imitation model of the last Build while it is current.
    pub fn character(&self) -> Character {
        let mut c = Character {
            name: self.name.clone(),
            dims: 2,
            canvas: self.canvas,
            model: mimic_formats::ModelRef {
                path: common::relative_to(&self.model_path, &self.dir),
                m: self.model.m(),
                scheme: self.model.scheme.name.clone(),
                eigenvalues: self.model.eigenvalues.clone(),
            },
            landmarks: vec![],
            strokes: vec![],
            sketches: vec![],
            mesh: None,
            imitation: None,
            correspondence: None,
        };
        doc::write_doc_into(&mut c, &self.ed.doc, &self.slots, &self.model.scheme);
        c
    }

    /// Writes the character file (its folder is made if need be).
    pub fn save(&mut self) -> Result<PathBuf, String> {
        if self.ed.doc.landmarks.len() < 2 {
            return Err("a character needs at least 2 landmarks".into());
        }
        let path = self.file.clone();
        let c = self.character();
        // Read back what would be written, so that a bad character is named, not written.
        Character::from_bytes(&c.to_bytes(), &path.display().to_string())
            .map_err(|e| e.to_string())?;
        if !self.dir.as_os_str().is_empty() && !self.dir.is_dir() {
            std::fs::create_dir_all(&self.dir)
                .map_err(|e| format!("{}: cannot create the folder: {e}", self.dir.display()))?;
        }
        c.write(&path).map_err(|e| e.to_string())?;
        self.ed.saved();
        let what = format!(
            "saved {} ({} landmarks, {} strokes, {} sketches, {} ties)",
            path.display(),
            c.landmarks.len(),
            c.strokes.len(),
            c.sketches.len(),
            c.correspondence.as_ref().map_or(0, |c| c.pairs.len())
        );
        if c.imitation.is_some() {
            self.ed.status.info(format!(
                "{what} with its imitation model: the viewer can load it"
            ));
        } else {
            self.ed.status.info(format!(
                "{what}, without an imitation model yet (none built for these sketches): press Build, then Save, for the viewer"
            ));
        }
        Ok(path)
    }

    /// Saves to another file (Save as): the character's folder, autosave and
    /// model path follow the new file.
    pub fn save_as(&mut self, path: &Path) -> Result<PathBuf, String> {
        let (file, dir) = resolve_path(path);
        let (old_file, old_dir, old_auto) = (
            self.file.clone(),
            self.dir.clone(),
            self.ed.autosave.clone(),
        );
        self.file = file;
        self.dir = dir;
        self.ed.autosave = autosave_for(&self.file, &self.dir);
        match self.save() {
            Ok(p) => {
                old_auto.clear();
                self.path_input = p.display().to_string();
                Ok(p)
            }
            Err(e) => {
                (self.file, self.dir, self.ed.autosave) = (old_file, old_dir, old_auto);
                Err(e)
            }
        }
    }

    pub fn restore(&mut self, yes: bool) {
        self.ed.restore(yes);
    }

    /// Saves, and says how it went (ctrl+s, the Save button).
    pub(super) fn save_reporting(&mut self) {
        let saved = self.save();
        self.ed.report_save(saved);
    }

    /// Makes slot `i` the current one (and scrolls the slot list to it).
    pub fn set_slot(&mut self, i: usize) {
        self.current = i.min(self.slots.len() - 1);
        self.scroll_to_slot = true;
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        self.layout.window = ui.ctx().content_rect();
        let what = format!("the character {}", self.file.display());
        self.ed.restore_ui(ui, &what);
        self.poll_job(ui.ctx());
        self.poll_dialog(ui.ctx());
        self.handle_keys(ui);
        egui::Panel::top("sketch_top").show(ui, |ui| self.toolbar(ui));
        egui::Panel::bottom("sketch_status").show(ui, |ui| self.ed.status.ui(ui));
        let r = egui::Panel::left("sketch_slots")
            .default_size(150.0)
            .show(ui, |ui| self.slot_list(ui));
        self.layout.slots = r.response.rect;
        let r = egui::Panel::right("sketch_side")
            .default_size(280.0)
            .show(ui, |ui| self.side(ui));
        self.layout.side = r.response.rect;
        let r = egui::CentralPanel::default().show(ui, |ui| self.canvas_ui(ui));
        self.layout.canvas = r.response.rect;
        common::help_window(ui.ctx(), &mut self.help_open, "sketch", SHORTCUTS);
    }

    /// Opens another character in this window (refused while there are
    /// unsaved edits, which stay autosaved); its model is the one it names,
    /// else this one.
    pub fn open_other(&mut self, path: &Path) -> Result<(), String> {
        if self.ed.dirty {
            return Err(
                "there are unsaved edits (autosaved): Save them first, or undo them".into(),
            );
        }
        let model = model_of(path).unwrap_or_else(|_| self.model_path.clone());
        *self = SketchMode::open(path.to_path_buf(), model, None)?;
        Ok(())
    }

    /// Starts a native dialog (see [`dialog`]).
    pub fn ask(&mut self, ask: dialog::Ask) {
        if self.dialog.is_none() {
            let name = self
                .file
                .file_name()
                .map(|n| n.to_string_lossy().to_string())
                .unwrap_or_default();
            self.dialog = Some(dialog::Dialog::start(
                ask,
                std::path::absolute(&self.dir).unwrap_or(self.dir.clone()),
                name,
            ));
        }
    }

    fn poll_dialog(&mut self, ctx: &egui::Context) {
        let Some(d) = &self.dialog else { return };
        let Some(answer) = d.poll() else {
            ctx.request_repaint_after(std::time::Duration::from_millis(100));
            return;
        };
        let ask = d.ask;
        self.dialog = None;
        let r = match (ask, answer) {
            (_, None) => {
                self.ed.status.info("no file chosen (where no file dialog can be shown, type the path in the field and use Open or Save as)");
                return;
            }
            (dialog::Ask::Open, Some(p)) => self.open_other(&p),
            (dialog::Ask::SaveAs, Some(p)) => self.save_as(&p).map(|_| ()),
        };
        if let Err(e) = r {
            self.ed.status.error(e);
        }
    }

    fn texture(&mut self, ctx: &egui::Context, rel: &str) -> Option<egui::TextureId> {
        if !self.textures.contains_key(rel) {
            let f = mimic_tracker::source::read_image_rgb(&self.dir.join(rel)).ok()?;
            let t = common::rgb_texture(ctx, rel, f.width as usize, f.height as usize, &f.rgb);
            self.textures.insert(rel.to_string(), t);
        }
        self.textures.get(rel).map(|t| t.id())
    }
}

crate::editing::reads_through!(SketchMode, Doc);

/// Every key press of a frame, in order (the editing core's keys).
impl Keys<Doc> for SketchMode {
    type Action = Action;
    fn save_reporting(&mut self) {
        SketchMode::save_reporting(self);
    }
    /// The action of a key (SHORTCUTS); Delete and the arrows only while a
    /// landmark is selected (else they are left to other widgets).
    fn action(&self, key: Key, m: Modifiers) -> Option<Action> {
        if !editing::plain(m) {
            return None;
        }
        let step = if m.shift { 10.0 } else { 1.0 };
        let nudge = |dx: f64, dy: f64| self.selected.map(|_| Action::Nudge(step * dx, step * dy));
        match (m.shift, key) {
            (_, Key::ArrowLeft) => nudge(-1.0, 0.0),
            (_, Key::ArrowRight) => nudge(1.0, 0.0),
            (_, Key::ArrowUp) => nudge(0.0, -1.0),
            (_, Key::ArrowDown) => nudge(0.0, 1.0),
            (true, _) => None,
            (false, Key::Delete | Key::Backspace) => self.selected.map(|_| Action::Delete),
            (false, Key::J) => Some(Action::NextSlot),
            (false, Key::K) => Some(Action::PrevSlot),
            (false, Key::P) => Some(Action::Tool(Tool::Landmark)),
            (false, Key::C) => Some(Action::Tool(Tool::Connect(vec![]))),
            (false, Key::F) => Some(Action::Tool(Tool::Freehand(vec![]))),
            (false, Key::T) => Some(Action::Tool(Tool::Tie(None))),
            (false, Key::Enter) => Some(Action::Finish),
            (false, Key::Escape) => Some(Action::Cancel),
            (false, Key::O) => Some(Action::Onion),
            (false, Key::M) => Some(Action::ResetToMean),
            (false, Key::F1) => Some(Action::Help),
            _ => None,
        }
    }

    fn apply(&mut self, action: Action) {
        let n = self.slots.len();
        match action {
            Action::NextSlot => self.set_slot((self.current + 1) % n),
            Action::PrevSlot => self.set_slot((self.current + n - 1) % n),
            Action::Tool(t) => self.tool = t,
            Action::Finish => self.finish_stroke(),
            Action::Cancel => {
                self.tool = match self.tool {
                    Tool::Connect(_) => Tool::Connect(vec![]),
                    Tool::Freehand(_) => Tool::Freehand(vec![]),
                    Tool::Tie(_) => Tool::Tie(None),
                    Tool::Landmark => Tool::Landmark,
                };
                self.selected = None;
            }
            Action::Onion => self.onion = !self.onion,
            Action::ResetToMean => self.reset_to_mean(),
            Action::Help => self.help_open = !self.help_open,
            Action::Delete => {
                if let Some(i) = self.selected {
                    self.delete_landmark(i);
                }
            }
            Action::Nudge(dx, dy) => {
                if let Some(i) = self.selected {
                    let p = self.ed.doc.shapes[self.current][i];
                    self.move_landmark(i, [p[0] + dx, p[1] + dy]);
                }
            }
        }
    }
}
