//! `viewer INPUT [--enrollment E] [--model M] [--character C] …` or
//! `viewer --listen udp://HOST:PORT --character C [--model M]`.

use std::process::ExitCode;
use std::sync::{Arc, OnceLock};

use clap::Parser;
use mimic_viewer::cli::Args;
use mimic_viewer::worker::{Waker, WorkerConfig};

fn main() -> ExitCode {
    let args = Args::parse();
    match run(args) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("viewer: {e}");
            ExitCode::from(2)
        }
    }
}

fn run(args: Args) -> Result<(), String> {
    args.validate()?;

    if let Some(n) = args.bench {
        let input = args.input.clone().unwrap_or_default();
        let config = WorkerConfig {
            paused: false,
            looping: true,
            realtime: false,
            max_frames: Some(n),
            save_on_exit: args.save_enrollment.clone(),
        };
        let mut app = mimic_viewer::local_app(&args, &input, None, config)?;
        if !app.can_track() {
            return Err(format!(
                "--bench: cannot track: {}",
                app.notices
                    .iter()
                    .map(|n| n.text.as_str())
                    .collect::<Vec<_>>()
                    .join("; ")
            ));
        }
        let r = mimic_viewer::bench::run(&mut app, n, (args.window.0 as f32, args.window.1 as f32));
        println!(
            "viewer bench: {} frames in {:.2} s: {:.1} frames per second (decode + track + imitate + draw + egui pass), {} tracked, {} egui passes",
            r.frames,
            r.seconds,
            r.fps(),
            r.tracked,
            r.passes
        );
        println!("viewer bench: {}", app.front_end_summary());
        let saved = app.shutdown();
        if r.frames == 0 {
            return Err(format!("{input}: no frames could be read"));
        }
        // --save-enrollment that wrote nothing is a failure, as in `tracker track`
        // (the message is out already).
        if let Some(Err(_)) = saved {
            return Err("--save-enrollment: nothing written".into());
        }
        return Ok(());
    }

    // The app is built before the window opens, so that a bad input is a
    // command-line error; the waker finds the window's context once it exists.
    let ctx_cell: Arc<OnceLock<egui::Context>> = Arc::new(OnceLock::new());
    let cell = ctx_cell.clone();
    let waker: Waker = Arc::new(move || {
        if let Some(c) = cell.get() {
            c.request_repaint();
        }
    });
    let app = match (&args.input, &args.listen) {
        (Some(input), _) => {
            let config = WorkerConfig {
                paused: args.paused,
                looping: args.looping,
                realtime: !args.fast,
                max_frames: None,
                save_on_exit: args.save_enrollment.clone(),
            };
            mimic_viewer::local_app(&args, input, Some(waker), config)?
        }
        (None, Some(listen)) => mimic_viewer::remote_app(&args, listen, Some(waker))?,
        (None, None) => return Err("nothing to show".into()),
    };
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_title("mimic viewer")
            .with_inner_size([args.window.0 as f32, args.window.1 as f32]),
        ..Default::default()
    };
    eframe::run_native(
        "mimic viewer",
        options,
        Box::new(move |cc| {
            let _ = ctx_cell.set(cc.egui_ctx.clone());
            Ok(Box::new(Window(app)) as Box<dyn eframe::App>)
        }),
    )
    .map_err(|e| format!("cannot open the window: {e}"))
}

struct Window(mimic_viewer::app::ViewerApp);

impl eframe::App for Window {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        self.0.ui(ui);
    }

    /// The window closes: stop tracking, finish a recording, write --save-enrollment.
    fn on_exit(&mut self) {
        let _ = self.0.shutdown();
    }
}
