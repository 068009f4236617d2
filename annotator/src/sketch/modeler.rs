//! Pre-fill and Build through the modeler (the one implementation of both):
//! `modeler prefill` / `modeler character` run as subprocesses on a worker
//! thread, on a temporary copy of the document; the result is read back and
//! applied to the document as one undoable edit.

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::mpsc::{channel, Receiver, TryRecvError};

use mimic_formats::Character;

/// Which modeler command a job runs.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JobKind {
    /// `modeler prefill`; `replace_edited`: the user asked to replace the
    /// slots they edited too.
    Prefill { replace_edited: bool },
    /// `modeler character`.
    Build,
}

/// A modeler run in flight.
pub struct Job {
    pub kind: JobKind,
    rx: Receiver<Result<(Character, Vec<String>), String>>,
    /// The document's sketches when the job started (a Build's imitation
    /// belongs to them).
    pub from: super::Doc,
}

/// How to start the modeler: a program and the arguments before the command.
#[derive(Debug, Clone, PartialEq)]
pub struct ModelerCommand {
    pub program: PathBuf,
    pub prefix: Vec<String>,
}

impl ModelerCommand {
    fn command(&self) -> Command {
        let mut c = Command::new(&self.program);
        c.args(&self.prefix);
        c
    }

    /// How the modeler is named in messages.
    fn shown(&self) -> String {
        format!("{} {}", self.program.display(), self.prefix.join(" "))
    }

    /// Runs `modeler ARGS…` to the end: what it printed, or one line that says
    /// why it did not run or failed.
    pub(super) fn run(&self, args: &[&std::ffi::OsStr]) -> Result<String, String> {
        let mut cmd = self.command();
        cmd.args(args);
        let o = output(cmd, &self.shown())?;
        Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
    }
}

/// The modeler: `$MIMIC_MODELER` (a program), else the repository's
/// `.venv/bin/modeler` found above the annotator's executable, the working
/// folder or the source tree, else `python3 -m modeler`.
pub fn find_modeler() -> ModelerCommand {
    if let Some(p) = std::env::var_os("MIMIC_MODELER").filter(|p| !p.is_empty()) {
        return ModelerCommand {
            program: PathBuf::from(p),
            prefix: vec![],
        };
    }
    let mut starts: Vec<PathBuf> = vec![];
    if let Ok(exe) = std::env::current_exe() {
        starts.push(exe);
    }
    if let Ok(cwd) = std::env::current_dir() {
        starts.push(cwd);
    }
    starts.push(PathBuf::from(env!("CARGO_MANIFEST_DIR")));
    for s in &starts {
        for dir in s.ancestors() {
            let p = dir.join(".venv/bin/modeler");
            if p.is_file() {
                return ModelerCommand {
                    program: p,
                    prefix: vec![],
                };
            }
        }
    }
    ModelerCommand {
        program: PathBuf::from("python3"),
        prefix: vec!["-m".into(), "modeler".into()],
    }
}

/// A fresh temporary folder for one modeler run, removed when the value drops
/// (at the end of the run, and on every early return on error).
pub(super) fn temp_dir() -> Result<tempfile::TempDir, String> {
    tempfile::Builder::new()
        .prefix("mimic-sketch-")
        .tempdir()
        .map_err(|e| {
            format!(
                "{}: cannot create a temporary folder: {e}",
                std::env::temp_dir().display()
            )
        })
}

/// Runs the modeler on `input` (a character file in a temporary folder that
/// the thread removes) and sends back the character it wrote.
pub fn start(
    kind: JobKind,
    modeler: &ModelerCommand,
    input: Character,
    model: &Path,
    ties: &[(String, String)],
    from: super::Doc,
) -> Result<Job, String> {
    let tmp = temp_dir()?;
    let (inp, out) = (tmp.path().join("in.json"), tmp.path().join("out.json"));
    input.write(&inp).map_err(|e| e.to_string())?;
    let model = std::fs::canonicalize(model).unwrap_or_else(|_| model.to_path_buf());
    let mut cmd = modeler.command();
    match kind {
        JobKind::Prefill { .. } => {
            cmd.arg("prefill").arg(&inp);
            if ties.len() >= 3 {
                let corr = tmp.path().join("correspondence.json");
                let pairs: Vec<[&str; 2]> =
                    ties.iter().map(|(a, b)| [a.as_str(), b.as_str()]).collect();
                let v = serde_json::json!({"format": "mimic.correspondence", "version": 1, "pairs": pairs});
                std::fs::write(&corr, v.to_string())
                    .map_err(|e| format!("{}: {e}", corr.display()))?;
                cmd.arg("--correspondence").arg(corr);
            }
        }
        JobKind::Build => {
            cmd.arg("character").arg(&inp);
        }
    }
    cmd.arg("--model").arg(&model).arg("-o").arg(&out);
    let shown = modeler.shown();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let r = run(cmd, &out, &shown);
        // Removed before the result goes out, so a finished job has left nothing behind.
        drop(tmp);
        let _ = tx.send(r);
    });
    Ok(Job { kind, rx, from })
}

fn run(cmd: Command, out: &Path, shown: &str) -> Result<(Character, Vec<String>), String> {
    let o = output(cmd, shown)?;
    let warnings = String::from_utf8_lossy(&o.stderr)
        .lines()
        .filter(|l| l.contains("warning"))
        .map(|l| l.trim_start_matches("modeler: ").to_string())
        .collect();
    let c = Character::read(out).map_err(|e| format!("the modeler's output: {e}"))?;
    Ok((c, warnings))
}

/// Runs the modeler (`cmd`, `shown` in messages) to the end: its output, or one
/// line that says why it could not run or what it said last when it failed.
fn output(mut cmd: Command, shown: &str) -> Result<std::process::Output, String> {
    let o = cmd.output().map_err(|e| {
        format!(
            "cannot run the modeler ({}): {e}; set MIMIC_MODELER to the modeler program",
            shown.trim()
        )
    })?;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        let last: Vec<&str> = err
            .lines()
            .map(|l| l.trim_start_matches("modeler: error: "))
            .filter(|l| !l.trim().is_empty())
            .collect();
        let tail = last[last.len().saturating_sub(3)..].join(" ");
        return Err(format!("the modeler failed ({}): {tail}", o.status));
    }
    Ok(o)
}

impl Job {
    /// The result (the character written, the modeler's warnings) once the
    /// modeler has finished.
    pub fn poll(&self) -> Option<Result<(Character, Vec<String>), String>> {
        match self.rx.try_recv() {
            Ok(r) => Some(r),
            Err(TryRecvError::Empty) => None,
            Err(TryRecvError::Disconnected) => Some(Err("the modeler's thread ended".into())),
        }
    }
}
