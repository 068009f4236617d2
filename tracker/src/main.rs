//! `tracker`: enroll a person, track faces in videos, folders and cameras, print
//! schemes, benchmark. Scripts depend on this interface (see the README).

mod cli;

use clap::{Parser, Subcommand};
use std::process::ExitCode;

#[derive(Parser)]
#[command(
    name = "tracker",
    version,
    about = "Gabor-jet face tracking and imitation (Cao & Guo)"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
// One value per run, parsed once: its size costs nothing worth a Box.
#[allow(clippy::large_enum_variant)]
enum Command {
    /// Compute a person's reference jets from an image and its marked points.
    Enroll(cli::enroll::EnrollArgs),
    /// Automatic points on a still: detect the face and fit the scheme's points.
    Fit(cli::fit::FitArgs),
    /// Track a face through a video file, a folder of images or a camera.
    Track(cli::track::TrackArgs),
    /// Print a built-in landmark scheme as JSON (paper38, ibug68).
    Scheme {
        /// Scheme name, or the path of a scheme file to validate and print.
        name: String,
    },
    /// Speed, accuracy and robustness benchmark (runs `mimic-bench`, built beside
    /// this binary; `tracker bench --help` lists its options).
    #[command(disable_help_flag = true)]
    Bench {
        /// The benchmark's options, passed to `mimic-bench` as they are.
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<std::ffi::OsString>,
    },
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let result = match cli.command {
        Command::Enroll(args) => cli::enroll::run(args),
        Command::Fit(args) => cli::fit::run(args),
        Command::Track(args) => cli::track::run(args),
        Command::Scheme { name } => cli::scheme(&name),
        Command::Bench { args } => cli::bench::run(args),
    };
    match result {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("tracker: error: {e}");
            ExitCode::from(2)
        }
    }
}
