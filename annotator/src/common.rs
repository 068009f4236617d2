//! Pieces every mode shares: undo history, autosave and recovery, status line,
//! help panel, textures.

use std::path::{Path, PathBuf};

use egui::{Color32, ColorImage, Context, TextureHandle, TextureOptions};
use serde_json::Value;

/// The name of the autosave file in a mode's output folder.
pub const AUTOSAVE_NAME: &str = ".annotator-autosave.json";

/// Snapshot undo/redo: the mode's editable document is cloned before each edit.
#[derive(Debug, Clone)]
pub struct History<T> {
    undo: Vec<T>,
    redo: Vec<T>,
    limit: usize,
}

impl<T: Clone> Default for History<T> {
    fn default() -> Self {
        History {
            undo: Vec::new(),
            redo: Vec::new(),
            limit: 500,
        }
    }
}

impl<T: Clone> History<T> {
    /// Records the state before an edit; forgets what could be redone.
    pub fn record(&mut self, before: T) {
        self.undo.push(before);
        if self.undo.len() > self.limit {
            self.undo.remove(0);
        }
        self.redo.clear();
    }

    /// Swaps `current` with the state before the last edit.
    pub fn undo(&mut self, current: &mut T) -> bool {
        match self.undo.pop() {
            Some(prev) => {
                self.redo.push(std::mem::replace(current, prev));
                true
            }
            None => false,
        }
    }

    pub fn redo(&mut self, current: &mut T) -> bool {
        match self.redo.pop() {
            Some(next) => {
                self.undo.push(std::mem::replace(current, next));
                true
            }
            None => false,
        }
    }

    pub fn can_undo(&self) -> bool {
        !self.undo.is_empty()
    }

    pub fn can_redo(&self) -> bool {
        !self.redo.is_empty()
    }

    pub fn clear(&mut self) {
        self.undo.clear();
        self.redo.clear();
    }
}

/// The autosave file of one mode: written atomically after every edit, offered
/// back on the next start, removed after an explicit save.
///
/// Content: `{"annotator_autosave": 1, "mode": …, "key": …, "state": …}`; the key
/// names what is being edited (e.g. the image and frame), so that an autosave of
/// other work is never restored over this one.
#[derive(Debug, Clone)]
pub struct Autosave {
    pub path: PathBuf,
    pub mode: String,
    pub key: String,
}

/// What [`Autosave::check`] found on start.
#[derive(Debug, Clone, PartialEq)]
pub enum Found {
    Nothing,
    /// An autosave of this very work: offer to restore it.
    Restorable(Value),
    /// An autosave of other work; it was moved aside to this path.
    MovedAside(PathBuf),
    /// Unreadable: moved aside, with the reason.
    Broken(String),
}

impl Autosave {
    pub fn new(folder: &Path, mode: &str, key: &str) -> Autosave {
        Autosave {
            path: folder.join(AUTOSAVE_NAME),
            mode: mode.to_string(),
            key: key.to_string(),
        }
    }

    pub fn write(&self, state: Value) -> Result<(), String> {
        let v = serde_json::json!({"annotator_autosave": 1, "mode": self.mode, "key": self.key, "state": state});
        let bytes = serde_json::to_vec(&v).map_err(|e| e.to_string())?;
        if let Some(dir) = self.path.parent() {
            if !dir.as_os_str().is_empty() && !dir.exists() {
                std::fs::create_dir_all(dir)
                    .map_err(|e| format!("{}: cannot create the folder: {e}", dir.display()))?;
            }
        }
        mimic_formats::atomic::write_atomic(&self.path, &bytes).map_err(|e| e.to_string())
    }

    pub fn clear(&self) {
        let _ = std::fs::remove_file(&self.path);
    }

    fn aside(&self) -> PathBuf {
        let stamp = std::time::SystemTime::now()
            .duration_since(std::time::UNIX_EPOCH)
            .map(|d| d.as_secs())
            .unwrap_or(0);
        self.path
            .with_file_name(format!(".annotator-autosave.{stamp}.json"))
    }

    /// Looks for an autosave on start.
    pub fn check(&self) -> Found {
        let bytes = match std::fs::read(&self.path) {
            Ok(b) => b,
            Err(_) => return Found::Nothing,
        };
        let parsed: Result<Value, _> = serde_json::from_slice(&bytes);
        match parsed {
            Ok(v)
                if v.get("mode").and_then(Value::as_str) == Some(&self.mode)
                    && v.get("key").and_then(Value::as_str) == Some(&self.key) =>
            {
                match v.get("state") {
                    Some(s) => Found::Restorable(s.clone()),
                    None => self.move_aside_broken("no 'state'".into()),
                }
            }
            Ok(_) => {
                let to = self.aside();
                match std::fs::rename(&self.path, &to) {
                    Ok(()) => Found::MovedAside(to),
                    Err(e) => Found::Broken(format!(
                        "{}: belongs to other work and cannot be moved aside: {e}",
                        self.path.display()
                    )),
                }
            }
            Err(e) => self.move_aside_broken(format!("not JSON: {e}")),
        }
    }

    fn move_aside_broken(&self, why: String) -> Found {
        let to = self.aside();
        let _ = std::fs::rename(&self.path, &to);
        Found::Broken(format!(
            "{}: unreadable autosave ({why}); kept as {}",
            self.path.display(),
            to.display()
        ))
    }
}

/// The status line: the last message and whether it was an error.
#[derive(Debug, Clone, Default)]
pub struct Status {
    pub text: String,
    pub error: bool,
}

impl Status {
    pub fn info(&mut self, s: impl Into<String>) {
        self.text = s.into();
        self.error = false;
    }

    pub fn error(&mut self, s: impl Into<String>) {
        self.text = s.into();
        self.error = true;
    }

    /// The message, wrapped to the panel's width (a long error stays inside
    /// the window).
    pub fn ui(&self, ui: &mut egui::Ui) {
        let text = if self.error {
            egui::RichText::new(&self.text).color(Color32::from_rgb(230, 80, 60))
        } else {
            egui::RichText::new(&self.text)
        };
        ui.add(egui::Label::new(text).wrap());
    }
}

/// The restore prompt shown on start when an autosave of this work exists.
/// Returns Some(true) to restore, Some(false) to discard.
pub fn restore_prompt(ui: &mut egui::Ui, what: &str) -> Option<bool> {
    let mut answer = None;
    egui::Modal::new(egui::Id::unique("restore_autosave")).show(ui.ctx(), |ui| {
        ui.heading("Restore unsaved work?");
        ui.label(format!(
            "The annotator was closed before {what} was saved. Restore the autosaved edits?"
        ));
        ui.horizontal(|ui| {
            if ui.button("Restore").clicked() {
                answer = Some(true);
            }
            if ui.button("Discard").clicked() {
                answer = Some(false);
            }
        });
    });
    answer
}

/// The keyboard shortcuts panel.
pub fn help_window(ctx: &Context, open: &mut bool, title: &str, shortcuts: &[(&str, &str)]) {
    egui::Window::new(format!("Help: {title}"))
        .open(open)
        .resizable(false)
        .show(ctx, |ui| {
            egui::Grid::new("shortcuts").striped(true).show(ui, |ui| {
                for (k, what) in shortcuts {
                    ui.monospace(*k);
                    ui.label(*what);
                    ui.end_row();
                }
            });
        });
}

/// Uploads an RGB image as a texture.
pub fn rgb_texture(
    ctx: &Context,
    name: &str,
    width: usize,
    height: usize,
    rgb: &[u8],
) -> TextureHandle {
    ctx.load_texture(
        name,
        ColorImage::from_rgb([width, height], rgb),
        TextureOptions::LINEAR,
    )
}

/// True when no text field has the keyboard, so single-key shortcuts may act.
pub fn keys_free(ui: &egui::Ui) -> bool {
    !ui.ctx().egui_wants_keyboard_input()
}

/// The editing shortcuts every mode shares.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EditKey {
    Undo,
    Redo,
    Save,
}

/// Consumes the shared editing shortcuts of this frame (ctrl+z, ctrl+shift+z or
/// ctrl+y, ctrl+s), in the order they are to be applied.
pub fn edit_keys(ui: &egui::Ui) -> Vec<EditKey> {
    let (cmd, shift) = (egui::Modifiers::COMMAND, egui::Modifiers::SHIFT);
    let mut keys = vec![];
    if take_key(ui, cmd | shift, egui::Key::Z) || take_key(ui, cmd, egui::Key::Y) {
        keys.push(EditKey::Redo);
    }
    if take_key(ui, cmd, egui::Key::Z) {
        keys.push(EditKey::Undo);
    }
    if take_key(ui, cmd, egui::Key::S) {
        keys.push(EditKey::Save);
    }
    keys
}

/// Consumes a key with exactly these command/shift state (shift matters here,
/// unlike egui's logical matching).
pub fn take_key(ui: &egui::Ui, modifiers: egui::Modifiers, key: egui::Key) -> bool {
    ui.input_mut(|i| {
        if i.modifiers.shift != modifiers.shift {
            return false;
        }
        i.consume_key(modifiers, key)
    })
}

/// A path written relative to `folder` when it lies inside it, absolute otherwise.
pub fn relative_to(path: &Path, folder: &Path) -> String {
    let abs = |p: &Path| {
        std::fs::canonicalize(p).unwrap_or_else(|_| {
            std::env::current_dir()
                .map(|d| d.join(p))
                .unwrap_or(p.to_path_buf())
        })
    };
    let (p, f) = (abs(path), abs(folder));
    match p.strip_prefix(&f) {
        Ok(rel) => rel.display().to_string(),
        Err(_) => p.display().to_string(),
    }
}

/// `name.ext` of a path without its extension, for output names.
pub fn stem(path: &Path) -> String {
    path.file_stem()
        .map(|s| s.to_string_lossy().to_string())
        .unwrap_or_else(|| "image".into())
}
