//! `annotator enroll | curate | sketch`: the mimic annotation GUI.

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use mimic_annotator::app::{AnnotatorApp, Mode};
use mimic_annotator::{curate, enroll, sketch};

#[derive(Parser)]
#[command(
    name = "annotator",
    about = "Enroll a person, curate samples, author a character"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
    /// Write a PNG screenshot of the window after the first frames, then quit.
    #[arg(long, global = true)]
    screenshot: Option<PathBuf>,
    /// Window size, WIDTHxHEIGHT.
    #[arg(long, global = true, default_value = "1280x800")]
    size: String,
}

#[derive(Subcommand)]
enum Command {
    /// Click a person's feature points on an image (or a video frame); save the
    /// points and the enrollment.
    Enroll {
        /// An image, or a video / image folder with --frame.
        image: PathBuf,
        /// Frame of the video (0-based).
        #[arg(long)]
        frame: Option<u64>,
        /// Landmark scheme: built-in name or scheme file.
        #[arg(long, default_value = "paper38")]
        scheme: String,
        /// Output folder (default: the image's folder).
        #[arg(short, long)]
        output: Option<PathBuf>,
        /// Who the image shows.
        #[arg(long, default_value = "")]
        person: String,
        /// Do not pre-fill the points with Auto (the person-independent fit) on
        /// opening; the Auto button still does.
        #[arg(long)]
        no_auto: bool,
        /// Another landmark map for Auto (default: assets/default/fit.npz).
        #[arg(long)]
        fit_map: Option<PathBuf>,
    },
    /// Review a track frame by frame; accept, correct or reject frames into a sample set.
    Curate {
        video: PathBuf,
        track: PathBuf,
        /// The sample set to add to (default: TRACK with .samples.json).
        samples: Option<PathBuf>,
        /// The person's enrollment for re-running the tracker from a corrected
        /// frame (without one, the person-independent fit finds the face).
        #[arg(long)]
        enrollment: Option<PathBuf>,
        /// Expression model for the re-run (default: the one the track's first
        /// line names, else the default model).
        #[arg(long)]
        model: Option<PathBuf>,
    },
    /// Draw a character's 2m+1 sketches against an expression model; pre-fill
    /// them, build the imitation model and save it for the viewer.
    Sketch {
        /// A character file (FILE.json), or a folder (its character.json); a
        /// new one is made on Save.
        character: PathBuf,
        /// The expression model (default: the one the character file names).
        #[arg(long)]
        model: Option<PathBuf>,
        /// Character name (new characters).
        #[arg(long)]
        name: Option<String>,
        /// The slot shown first: mean, +k or -k.
        #[arg(long)]
        slot: Option<String>,
    },
}

fn run(cli: Cli) -> Result<(), String> {
    let mode = match cli.command {
        Command::Enroll {
            image,
            frame,
            scheme,
            output,
            person,
            no_auto,
            fit_map,
        } => {
            let scheme =
                mimic_formats::Scheme::from_name_or_path(&scheme).map_err(|e| e.to_string())?;
            let fr = mimic_annotator::io::load_frame(&image, frame)?;
            let out = output.unwrap_or_else(|| enroll::default_out_dir(&image));
            let options = enroll::EnrollOptions {
                auto: !no_auto,
                fit_map,
            };
            let mut m = enroll::EnrollMode::with_options(scheme, image, frame, out, fr, options);
            m.person = person;
            Mode::Enroll(Box::new(m))
        }
        Command::Curate {
            video,
            track,
            samples,
            enrollment,
            model,
        } => Mode::Curate(Box::new(curate::CurateMode::open(
            video, track, samples, enrollment, model,
        )?)),
        Command::Sketch {
            character,
            model,
            name,
            slot,
        } => {
            let model = match model {
                Some(m) => m,
                None => sketch::model_of(&character)?,
            };
            let mut m = sketch::SketchMode::open(character, model, name)?;
            if let Some(text) = slot {
                let k = mimic_formats::Slot::parse(&text)
                    .and_then(|sl| m.slots.iter().position(|x| *x == sl))
                    .ok_or_else(|| {
                        format!(
                            "--slot: expected mean, +k or -k with k in 1..{}; found '{text}'",
                            m.model.m()
                        )
                    })?;
                m.set_slot(k);
            }
            Mode::Sketch(Box::new(m))
        }
    };
    let (w, h) = cli
        .size
        .split_once(['x', 'X'])
        .and_then(|(w, h)| Some((w.trim().parse::<f32>().ok()?, h.trim().parse::<f32>().ok()?)))
        .ok_or_else(|| {
            format!(
                "--size: expected WIDTHxHEIGHT, e.g. 1280x800; found '{}'",
                cli.size
            )
        })?;
    let mut app = AnnotatorApp::new(mode);
    app.screenshot = cli.screenshot.map(|p| (p, 10));
    let title = app.title();
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default()
            .with_inner_size([w, h])
            .with_title(&title),
        ..Default::default()
    };
    eframe::run_native(&title, options, Box::new(move |_cc| Ok(Box::new(app))))
        .map_err(|e| format!("cannot open a window: {e}"))
}

fn main() {
    let cli = Cli::parse();
    if let Err(e) = run(cli) {
        eprintln!("annotator: {e}");
        std::process::exit(1);
    }
}
