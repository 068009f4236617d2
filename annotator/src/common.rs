//! Pieces every mode shares: status line, restore prompt, help panel,
//! textures, paths. The editing core (undo history, autosave and recovery,
//! keys) is [`crate::editing`], which uses these.

use std::path::Path;

use egui::{Color32, ColorImage, Context, TextureHandle, TextureOptions};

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
