//! The subcommands of the `tracker` binary: argument handling and file I/O around
//! the library. No tracking math lives here.

pub mod bench;
pub mod enroll;
pub mod fit;
pub mod track;

use mimic_formats::Scheme;

/// A user-facing error: one line, naming what is wrong.
pub type CliResult<T = ()> = Result<T, String>;

/// `tracker scheme NAME`.
pub fn scheme(name: &str) -> CliResult {
    let scheme = Scheme::from_name_or_path(name).map_err(|e| e.to_string())?;
    println!("{}", scheme.to_json_string());
    Ok(())
}

/// Opens an input (video file, folder, `camera:N`) with a clear error.
pub fn open_input(
    input: &str,
) -> CliResult<(
    mimic_tracker::source::InputSpec,
    Box<dyn mimic_tracker::source::FrameSource>,
)> {
    let spec = mimic_tracker::source::InputSpec::parse(input).map_err(|e| e.to_string())?;
    let source = mimic_tracker::source::open(&spec, 25.0).map_err(|e| e.to_string())?;
    Ok((spec, source))
}
