//! `tracker bench`: speed, accuracy and robustness.

use clap::Args;

use super::CliResult;

#[derive(Args)]
pub struct BenchArgs {}

pub fn run(_args: BenchArgs) -> CliResult {
    Err("the benchmark is not written yet".into())
}
