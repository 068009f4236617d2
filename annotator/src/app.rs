//! The window: one mode per run.

use crate::curate::CurateMode;
use crate::enroll::EnrollMode;
use crate::sketch::SketchMode;

pub enum Mode {
    Enroll(Box<EnrollMode>),
    Curate(Box<CurateMode>),
    Sketch(Box<SketchMode>),
}

pub struct AnnotatorApp {
    pub mode: Mode,
    /// Write a screenshot of the window to this path once the UI settled, then quit
    /// (for headless checks under Xvfb).
    pub screenshot: Option<(std::path::PathBuf, u32)>,
}

impl AnnotatorApp {
    pub fn new(mode: Mode) -> Self {
        AnnotatorApp {
            mode,
            screenshot: None,
        }
    }

    pub fn ui(&mut self, ui: &mut egui::Ui) {
        match &mut self.mode {
            Mode::Enroll(m) => m.ui(ui),
            Mode::Curate(m) => m.ui(ui),
            Mode::Sketch(m) => m.ui(ui),
        }
    }

    pub fn title(&self) -> String {
        match &self.mode {
            Mode::Enroll(_) => "mimic annotator — enroll".into(),
            Mode::Curate(_) => "mimic annotator — curate".into(),
            Mode::Sketch(_) => "mimic annotator — sketch".into(),
        }
    }
}

impl eframe::App for AnnotatorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        AnnotatorApp::ui(self, ui);
        if let Some((path, frames_left)) = &mut self.screenshot {
            ui.ctx().request_repaint();
            if *frames_left > 1 {
                *frames_left -= 1;
            } else if *frames_left == 1 {
                *frames_left = 0;
                let path = path.clone();
                let ctx = ui.ctx().clone();
                ui.ctx().request_screenshot(move |image| {
                    match save_rgba(&path, image.width(), image.height(), image.as_raw()) {
                        Ok(()) => eprintln!("annotator: screenshot written to {}", path.display()),
                        Err(e) => eprintln!("annotator: screenshot: {e}"),
                    }
                    ctx.send_viewport_cmd(egui::ViewportCommand::Close);
                });
            }
        }
    }
}

fn save_rgba(path: &std::path::Path, w: usize, h: usize, rgba: &[u8]) -> Result<(), String> {
    image::save_buffer(
        path,
        rgba,
        w as u32,
        h as u32,
        image::ExtendedColorType::Rgba8,
    )
    .map_err(|e| e.to_string())
}
