//! Import SVG / Export SVG: the character's sketches to and from SVG files
//! that Inkscape edits, through `modeler import-svg` / `modeler export-svg`
//! (the one conversion: `mimic_formats.svg`, formats/SPEC.md "SVG sketches"),
//! run as subprocesses with the modeler [`super::modeler`] finds. Both are
//! short (a second), so they run while the click is handled. An import
//! replaces the document's landmarks, strokes and sketches as one undoable edit.

use std::path::{Path, PathBuf};
use std::process::Command;

use super::modeler::ModelerCommand;
use super::{doc, SketchMode};

/// The folder the SVG buttons use when the path field names no SVG:
/// `svg/` beside the character file.
pub const SVG_FOLDER: &str = "svg";

/// Runs the modeler with `args`; its one-line error when it fails.
fn run_modeler(m: &ModelerCommand, args: &[&std::ffi::OsStr]) -> Result<String, String> {
    let shown = format!("{} {}", m.program.display(), m.prefix.join(" "));
    let o = Command::new(&m.program)
        .args(&m.prefix)
        .args(args)
        .output()
        .map_err(|e| {
            format!(
                "cannot run the modeler ({}): {e}; set MIMIC_MODELER to the modeler program",
                shown.trim()
            )
        })?;
    if !o.status.success() {
        let err = String::from_utf8_lossy(&o.stderr);
        let lines: Vec<&str> = err.lines().filter(|l| !l.trim().is_empty()).collect();
        let tail = lines[lines.len().saturating_sub(2)..].join(" ");
        return Err(tail.trim_start_matches("modeler: error: ").to_string());
    }
    Ok(String::from_utf8_lossy(&o.stdout).trim().to_string())
}

/// A fresh temporary folder (removed by [`TempDir`]'s drop).
struct TempDir(PathBuf);

impl TempDir {
    fn new() -> Result<TempDir, String> {
        let p = std::env::temp_dir().join(format!(
            "mimic-svg-{}-{}",
            std::process::id(),
            std::time::SystemTime::now()
                .duration_since(std::time::UNIX_EPOCH)
                .map(|d| d.as_nanos())
                .unwrap_or(0)
        ));
        std::fs::create_dir_all(&p)
            .map_err(|e| format!("{}: cannot create a temporary folder: {e}", p.display()))?;
        Ok(TempDir(p))
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

/// Whether `text` names SVG: a file ending in `.svg`, a folder, or a name ending in '/'.
pub fn names_svg(text: &str) -> bool {
    let t = text.trim();
    !t.is_empty()
        && (t.to_ascii_lowercase().ends_with(".svg")
            || t.ends_with('/')
            || t.ends_with('\\')
            || Path::new(t).is_dir())
}

impl SketchMode {
    /// Where Import SVG / Export SVG read and write: the path field when it
    /// names SVG (relative to the character's folder), else `svg/` beside the
    /// character file.
    pub fn svg_target(&self) -> PathBuf {
        let typed = self.path_input.trim();
        if names_svg(typed) {
            let p = Path::new(typed);
            if p.is_absolute() {
                p.to_path_buf()
            } else {
                self.dir.join(p)
            }
        } else {
            self.dir.join(SVG_FOLDER)
        }
    }

    /// `modeler export-svg`: the sketches as they are now (saved or not) into
    /// `target`, a folder of slot files or one layered `.svg`.
    pub fn export_svg(&mut self, target: &Path) -> Result<String, String> {
        let tmp = TempDir::new()?;
        let inp = tmp.0.join("character.json");
        let mut c = self.character();
        c.imitation = None;
        c.write(&inp).map_err(|e| e.to_string())?;
        run_modeler(
            &self.modeler,
            &[
                "export-svg".as_ref(),
                inp.as_os_str(),
                "-o".as_ref(),
                target.as_os_str(),
            ],
        )?;
        Ok(format!(
            "exported the sketches as SVG to {}",
            target.display()
        ))
    }

    /// `modeler import-svg`: the sketches in `source` replace the document's
    /// landmarks, strokes, sketches and ties, as one undoable edit (ctrl+z
    /// brings the drawing back). The canvas takes the SVG's size.
    pub fn import_svg(&mut self, source: &Path) -> Result<String, String> {
        let tmp = TempDir::new()?;
        let out = tmp.0.join("character.json");
        let model =
            std::fs::canonicalize(&self.model_path).unwrap_or_else(|_| self.model_path.clone());
        run_modeler(
            &self.modeler,
            &[
                "import-svg".as_ref(),
                source.as_os_str(),
                "--model".as_ref(),
                model.as_os_str(),
                "-o".as_ref(),
                out.as_os_str(),
            ],
        )?;
        let c = mimic_formats::Character::read(&out)
            .map_err(|e| format!("the modeler's output: {e}"))?;
        let (d, _unknown) = doc::doc_from_character(&c, &self.slots, &self.model.scheme)?;
        let (l, s) = (d.landmarks.len(), d.strokes.len());
        self.edit(move |doc| *doc = d);
        self.canvas = c.canvas;
        Ok(format!(
            "imported {} ({l} landmarks, {s} strokes; ctrl+z undoes)",
            source.display()
        ))
    }

    /// The toolbar's Import SVG / Export SVG buttons.
    pub(super) fn svg_buttons(&mut self, ui: &mut egui::Ui) {
        let target = self.svg_target();
        let shown = target.display().to_string();
        if ui
            .button("Import SVG")
            .on_hover_text(format!(
                "modeler import-svg {shown}: sketches drawn in Inkscape (a file per slot, or a layer per slot) replace these; ctrl+z undoes. Type a .svg file or a folder in the path field to choose"
            ))
            .clicked()
        {
            match self.import_svg(&target) {
                Ok(msg) => self.status.info(msg),
                Err(e) => self.status.error(format!("not imported: {e}")),
            }
        }
        if ui
            .button("Export SVG")
            .on_hover_text(format!(
                "modeler export-svg -o {shown}: these sketches as SVG for Inkscape (mean.svg, +1.svg, ...; a name ending in .svg: one file, a layer per slot)"
            ))
            .clicked()
        {
            match self.export_svg(&target) {
                Ok(msg) => self.status.info(msg),
                Err(e) => self.status.error(format!("not exported: {e}")),
            }
        }
    }
}
