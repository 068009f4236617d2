//! `tracker bench`: runs the benchmark harness, the `mimic-bench` binary of
//! `bench/harness/`, found beside this executable. The harness knows the shared
//! data's file names and draws synthetic faces, so it lives outside the shipping
//! binary; this command only keeps `tracker bench …` working.

use std::ffi::OsString;
use std::path::PathBuf;

use super::CliResult;

const HARNESS: &str = "mimic-bench";

/// `tracker bench ARGS…`: `mimic-bench ARGS…`, its exit status passed on.
pub fn run(args: Vec<OsString>) -> CliResult {
    let harness = harness_path()?;
    let status = std::process::Command::new(&harness)
        .args(args)
        .status()
        .map_err(|e| format!("{}: cannot run: {e}", harness.display()))?;
    if status.success() {
        return Ok(());
    }
    // The harness has already said what went wrong; a second message would repeat it.
    std::process::exit(status.code().unwrap_or(2));
}

fn harness_path() -> CliResult<PathBuf> {
    let me = std::env::current_exe()
        .map_err(|e| format!("cannot locate the tracker executable: {e}"))?;
    let harness = me.with_file_name(format!("{HARNESS}{}", std::env::consts::EXE_SUFFIX));
    if harness.is_file() {
        Ok(harness)
    } else {
        Err(format!(
            "{} not found: the benchmark is its own binary; build it with `cargo build --release -p mimic-bench` (scripts/setup builds it)",
            harness.display()
        ))
    }
}
