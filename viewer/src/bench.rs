//! `viewer INPUT --bench N`: the window's per-frame work without the window.
//!
//! N frames go through exactly what the window does for each: decode and track
//! on the worker thread, then on this thread an egui pass of `ViewerApp::ui`
//! (imitation, both panels drawn and turned into textures, plots, layout) and its
//! tessellation. Only the GPU upload and the swap are left out.

use std::time::{Duration, Instant};

use crate::app::ViewerApp;

pub struct BenchReport {
    pub frames: u64,
    pub seconds: f64,
    pub passes: u64,
    pub tracked: u64,
}

impl BenchReport {
    pub fn fps(&self) -> f64 {
        self.frames as f64 / self.seconds.max(1e-9)
    }
}

/// Runs `app` until it has taken `n` frames (or the input ends, or 10 minutes pass).
pub fn run(app: &mut ViewerApp, n: u64, window: (f32, f32)) -> BenchReport {
    let ctx = egui::Context::default();
    let input = || egui::RawInput {
        screen_rect: Some(egui::Rect::from_min_size(
            egui::Pos2::ZERO,
            egui::vec2(window.0, window.1),
        )),
        ..Default::default()
    };
    let start = Instant::now();
    let mut last_frames = 0;
    let mut idle_since = Instant::now();
    while app.frames < n && start.elapsed() < Duration::from_secs(600) {
        let mut out = ctx.run_ui(input(), |ui| app.ui(ui));
        // What a renderer would upload; nothing to upload it to here.
        out.textures_delta.clear();
        let _ = ctx.tessellate(out.shapes, out.pixels_per_point);
        if app.frames == last_frames {
            if app.ended || idle_since.elapsed() > Duration::from_secs(20) {
                break;
            }
            std::thread::sleep(Duration::from_micros(500));
        } else {
            last_frames = app.frames;
            idle_since = Instant::now();
        }
    }
    BenchReport {
        frames: app.frames,
        seconds: start.elapsed().as_secs_f64(),
        passes: app.passes,
        tracked: app.tracked,
    }
}
