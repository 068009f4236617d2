//! The editing core every mode shares, over the mode's own document type `D`
//! (what one undo step restores): the document, its undo history, the
//! autosave file (written after every edit), the restore offer of an autosave
//! found on start, the dirty flag, the status line, and the keyboard: every
//! key press of a frame, in order, key repeats included.
//!
//! A mode holds an [`Editor<D>`] and reads through to it (`Deref`), so that
//! `mode.doc`, `mode.history`, `mode.autosave`, `mode.restore_offer`,
//! `mode.dirty` and `mode.status` are the editor's.

use std::path::{Path, PathBuf};

use egui::{Key, Modifiers};
use serde_json::Value;

use crate::common::Status;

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

/// The autosave form of a mode's document (each mode keeps its own JSON
/// layout, so that autosaves written before the core still restore).
pub type ToJson<D> = Box<dyn Fn(&D) -> Value>;

/// One mode's editing state over its document `D`.
pub struct Editor<D> {
    pub doc: D,
    pub history: History<D>,
    pub autosave: Autosave,
    /// An autosave of this work found on start, waiting for the user's answer.
    pub restore_offer: Option<D>,
    /// Edits since the last save.
    pub dirty: bool,
    pub status: Status,
    to_json: ToJson<D>,
}

impl<D: Clone + PartialEq> Editor<D> {
    pub fn new(doc: D, autosave: Autosave, to_json: impl Fn(&D) -> Value + 'static) -> Editor<D> {
        Editor {
            doc,
            history: History::default(),
            autosave,
            restore_offer: None,
            dirty: false,
            status: Status::default(),
            to_json: Box::new(to_json),
        }
    }

    /// Applies an edit as one undo step, then autosaves. Returns whether the
    /// document changed.
    pub fn edit(&mut self, f: impl FnOnce(&mut D)) -> bool {
        let before = self.doc.clone();
        f(&mut self.doc);
        self.commit(before)
    }

    /// Makes an edit already applied to `doc` (a drag) one undo step from
    /// `before`, and autosaves; nothing when the document is still `before`.
    pub fn commit(&mut self, before: D) -> bool {
        if self.doc == before {
            return false;
        }
        self.history.record(before);
        self.after_edit();
        true
    }

    /// Replaces the document as one undo step that is not autosaved (the
    /// mode's own pre-fill on opening: nothing the user did yet).
    pub fn replace_unsaved(&mut self, doc: D) {
        let before = std::mem::replace(&mut self.doc, doc);
        self.history.record(before);
        self.dirty = true;
    }

    /// Marks the document changed and autosaves it (a failure goes to the
    /// status line); returns whether the autosave was written.
    pub fn after_edit(&mut self) -> bool {
        self.dirty = true;
        let written = self.autosave.write((self.to_json)(&self.doc));
        if let Err(e) = &written {
            self.status.error(format!("autosave failed: {e}"));
        }
        written.is_ok()
    }

    /// Undoes the last edit (autosaved); returns whether there was one.
    pub fn undo(&mut self) -> bool {
        let done = self.history.undo(&mut self.doc);
        if done && self.after_edit() {
            self.status.info("undone");
        }
        done
    }

    /// Redoes the last undone edit (autosaved); returns whether there was one.
    pub fn redo(&mut self) -> bool {
        let done = self.history.redo(&mut self.doc);
        if done && self.after_edit() {
            self.status.info("redone");
        }
        done
    }

    /// After an explicit save: nothing unsaved, no autosave to offer.
    pub fn saved(&mut self) {
        self.dirty = false;
        self.autosave.clear();
    }

    /// Looks for an autosave on start: one of this work that `parse` reads and
    /// that differs from the document is offered back (`restore_offer`); what
    /// became of any other goes to the status line, and is returned with
    /// whether it is an error. `what` names the mode's autosave for the message
    /// (`"a curate autosave for this scheme"`).
    pub fn check_autosave(
        &mut self,
        parse: impl FnOnce(&Value) -> Option<D>,
        what: &str,
    ) -> Option<(String, bool)> {
        let note = match self.autosave.check() {
            Found::Nothing => None,
            Found::Restorable(v) => match parse(&v) {
                Some(d) if d != self.doc => {
                    self.restore_offer = Some(d);
                    None
                }
                Some(_) => None,
                None => Some((
                    format!("{}: not {what}; ignored", self.autosave.path.display()),
                    true,
                )),
            },
            Found::MovedAside(p) => Some((
                format!("an autosave of other work was kept as {}", p.display()),
                false,
            )),
            Found::Broken(e) => Some((e, true)),
        };
        match &note {
            Some((text, true)) => self.status.error(text.clone()),
            Some((text, false)) => self.status.info(text.clone()),
            None => {}
        }
        note
    }

    /// The user's answer to the restore offer: the autosaved document comes
    /// back as one undo step, or the autosave is removed. Returns the answer,
    /// None when nothing was offered.
    pub fn restore(&mut self, yes: bool) -> Option<bool> {
        let d = self.restore_offer.take()?;
        if yes {
            let before = std::mem::replace(&mut self.doc, d);
            self.history.record(before);
            self.dirty = true;
            self.status.info("restored the autosaved edits");
        } else {
            self.autosave.clear();
            self.status.info("discarded the autosave");
        }
        Some(yes)
    }

    /// Shows the restore prompt while an autosave is on offer, and takes the answer.
    pub fn restore_ui(&mut self, ui: &mut egui::Ui, what: &str) -> Option<bool> {
        self.restore_offer.as_ref()?;
        let answer = crate::common::restore_prompt(ui, what)?;
        self.restore(answer)
    }

    /// The Undo and Redo buttons (for a toolbar), applied when clicked.
    pub fn undo_redo_buttons(&mut self, ui: &mut egui::Ui) {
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
    }

    /// How a save went, on the status line (a success says what it wrote itself).
    pub fn report_save<T>(&mut self, saved: Result<T, String>) {
        if let Err(e) = saved {
            self.status.error(format!("not saved: {e}"));
        }
    }
}

/// A mode's keyboard: its own actions beside the editing shortcuts every mode
/// shares, all read by [`take_commands`]. The mode reads through to its
/// editor ([`reads_through!`]).
pub trait Keys<D: Clone + PartialEq>: std::ops::DerefMut<Target = Editor<D>> {
    type Action;
    /// The mode's action of a key with exactly these modifiers, if any.
    fn action(&self, key: Key, m: Modifiers) -> Option<Self::Action>;
    /// ctrl+s: save, and say how it went.
    fn save_reporting(&mut self);
    fn apply(&mut self, action: Self::Action);

    /// Applies every key press of this frame, in order, key repeats included
    /// (twenty presses of a key in one frame act twenty times; egui's
    /// `consume_key` reported a key once per frame, which dropped fast presses).
    fn handle_keys(&mut self, ui: &egui::Ui) {
        for c in take_commands(ui, |k, m| self.action(k, m)) {
            match c {
                Command::Undo => {
                    self.undo();
                }
                Command::Redo => {
                    self.redo();
                }
                Command::Save => self.save_reporting(),
                Command::Mode(a) => self.apply(a),
            }
        }
    }
}

/// Makes a mode read through to its editor (`mode.doc`, `mode.status`, …):
/// `reads_through!(EnrollMode, Doc)` for a mode with the field `ed: Editor<Doc>`.
macro_rules! reads_through {
    ($mode:ty, $doc:ty) => {
        impl std::ops::Deref for $mode {
            type Target = $crate::editing::Editor<$doc>;
            fn deref(&self) -> &Self::Target {
                &self.ed
            }
        }

        impl std::ops::DerefMut for $mode {
            fn deref_mut(&mut self) -> &mut Self::Target {
                &mut self.ed
            }
        }
    };
}
pub(crate) use reads_through;

/// A key press, as the core reads it: the editing shortcuts every mode
/// shares, or one of the mode's own actions.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Command<A> {
    /// ctrl+z
    Undo,
    /// ctrl+shift+z or ctrl+y
    Redo,
    /// ctrl+s
    Save,
    Mode(A),
}

/// The shared editing shortcut of a key with exactly these modifiers (shift
/// counts; alt combinations are none).
pub fn edit_command<A>(key: Key, m: Modifiers) -> Option<Command<A>> {
    if m.alt || !(m.command || m.ctrl) {
        return None;
    }
    match (m.shift, key) {
        (true, Key::Z) | (false, Key::Y) => Some(Command::Redo),
        (false, Key::Z) => Some(Command::Undo),
        (false, Key::S) => Some(Command::Save),
        _ => None,
    }
}

/// True when a key has no command, ctrl or alt with it (a mode's single-key
/// shortcuts; shift is the mode's to read).
pub fn plain(m: Modifiers) -> bool {
    !(m.command || m.ctrl || m.alt)
}

/// Takes this frame's key presses, in the order they came, each one (key
/// repeats included: egui's `consume_key` reports a key once per frame however
/// often it came) and each consumed so no widget sees it too: the shared
/// editing shortcuts always, the mode's own (`action`) only while no text field
/// has the keyboard.
pub fn take_commands<A>(
    ui: &egui::Ui,
    action: impl Fn(Key, Modifiers) -> Option<A>,
) -> Vec<Command<A>> {
    let keys_free = crate::common::keys_free(ui);
    take_keys(ui, |key, m| {
        edit_command(key, m).or_else(|| {
            keys_free
                .then(|| action(key, m).map(Command::Mode))
                .flatten()
        })
    })
}

/// The one reading of a frame's key presses: every press `read` gives a
/// meaning, in order and repeats included, is taken out of the frame's input
/// (no widget sees it too); the others stay.
pub fn take_keys<T>(ui: &egui::Ui, mut read: impl FnMut(Key, Modifiers) -> Option<T>) -> Vec<T> {
    ui.input_mut(|i| {
        let mut out = vec![];
        i.events.retain(|e| match e {
            egui::Event::Key {
                key,
                pressed: true,
                modifiers,
                ..
            } => match read(*key, *modifiers) {
                Some(t) => {
                    out.push(t);
                    false
                }
                None => true,
            },
            _ => true,
        });
        out
    })
}
