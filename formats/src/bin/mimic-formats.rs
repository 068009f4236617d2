//! `mimic-formats`: check and convert mimic files (SPEC.md). Used by the
//! cross-language tests; exit status 0 on success, 1 on a bad file, 2 on bad usage.

use std::path::PathBuf;
use std::process::ExitCode;

use clap::{Parser, Subcommand};
use mimic_formats::any::same_content;
use mimic_formats::{AnyFile, Kind, Scheme};

#[derive(Parser)]
#[command(
    name = "mimic-formats",
    about = "Check and convert mimic files (see formats/SPEC.md)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// Read FILE, print a one-line summary; exit 1 if it is not valid.
    Check {
        file: PathBuf,
        /// scheme, points, pts, ljson, enrollment, samples, model, landmark_map, character, track, packet, ref68
        #[arg(long)]
        kind: Option<String>,
        /// Also read OTHER as the same kind and require the same content.
        #[arg(long)]
        same_as: Option<PathBuf>,
        /// Expected scheme (built-in name or file); also the scheme .pts/.ljson are read in.
        #[arg(long)]
        scheme: Option<String>,
    },
    /// Read IN and write it to OUT with the Rust writer.
    Convert {
        input: PathBuf,
        output: PathBuf,
        #[arg(long)]
        kind: Option<String>,
        /// Expected scheme (built-in name or file); also the scheme .pts/.ljson are read in.
        #[arg(long)]
        scheme: Option<String>,
    },
}

fn parse_kind(k: &Option<String>) -> Result<Option<Kind>, String> {
    match k {
        None => Ok(None),
        Some(s) => Kind::parse(s).map(Some).ok_or_else(|| {
            format!(
                "unknown kind '{s}'; kinds: {}",
                Kind::ALL
                    .iter()
                    .map(|k| k.name())
                    .collect::<Vec<_>>()
                    .join(", ")
            )
        }),
    }
}

fn parse_scheme(s: &Option<String>) -> Result<Option<Scheme>, String> {
    match s {
        None => Ok(None),
        Some(s) => Scheme::from_name_or_path(s)
            .map(Some)
            .map_err(|e| e.to_string()),
    }
}

fn run(cli: Cli) -> Result<String, (u8, String)> {
    let usage = |e: String| (2u8, e);
    let bad = |e: mimic_formats::FormatError| (1u8, e.to_string());
    match cli.cmd {
        Cmd::Check {
            file,
            kind,
            same_as,
            scheme,
        } => {
            let kind = parse_kind(&kind).map_err(usage)?;
            let scheme = parse_scheme(&scheme).map_err(usage)?;
            let (k, a) = AnyFile::read(&file, kind, scheme.as_ref()).map_err(bad)?;
            if let Some(other) = same_as {
                // With --kind both files are read as that kind; without, OTHER's
                // kind is inferred too (so that q.pts can be compared with
                // p.json), and must be the same kind of content.
                let other_kind = if kind.is_some() { Some(k) } else { None };
                let (k2, b) = AnyFile::read(&other, other_kind, scheme.as_ref()).map_err(bad)?;
                let family = |k: Kind| {
                    if matches!(k, Kind::Pts | Kind::Ljson) {
                        Kind::Points
                    } else {
                        k
                    }
                };
                if family(k) != family(k2) {
                    return Err((
                        1,
                        format!(
                            "{} is a {k} file, {} a {k2} file",
                            file.display(),
                            other.display()
                        ),
                    ));
                }
                if let Some(d) = same_content(&a, &b) {
                    return Err((
                        1,
                        format!("{} and {} differ: {d}", file.display(), other.display()),
                    ));
                }
                return Ok(format!(
                    "ok: {} (same content as {})",
                    a.summary(),
                    other.display()
                ));
            }
            Ok(format!("ok: {}", a.summary()))
        }
        Cmd::Convert {
            input,
            output,
            kind,
            scheme,
        } => {
            let kind = parse_kind(&kind).map_err(usage)?;
            let scheme = parse_scheme(&scheme).map_err(usage)?;
            let (k, a) = AnyFile::read(&input, kind, scheme.as_ref()).map_err(bad)?;
            // A kind given for the input that is a points container does not
            // force the output's container: the output's extension picks it.
            let out_kind = if matches!(k, Kind::Pts | Kind::Ljson | Kind::Points) {
                None
            } else {
                Some(k)
            };
            a.write(&output, out_kind).map_err(bad)?;
            Ok(format!("ok: wrote {} ({})", output.display(), a.summary()))
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(msg) => {
            println!("{msg}");
            ExitCode::SUCCESS
        }
        Err((code, msg)) => {
            eprintln!("{msg}");
            ExitCode::from(code)
        }
    }
}
