//! Import SVG / Export SVG: the character's sketches to and from SVG files
//! that Inkscape edits, through `modeler import-svg` / `modeler export-svg`
//! (the one conversion: `mimic_formats.svg`, formats/SPEC.md "SVG sketches"),
//! run as subprocesses with the modeler [`super::modeler`] finds. Both are
//! short (a second), so they run while the click is handled. An import
//! replaces the document's landmarks, strokes and sketches as one undoable edit.

use std::path::{Path, PathBuf};

use super::modeler::temp_dir;
use super::{doc, SketchMode};

/// The folder the SVG buttons use when the path field names no SVG:
/// `svg/` beside the character file.
pub const SVG_FOLDER: &str = "svg";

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
        let tmp = temp_dir()?;
        let inp = tmp.path().join("character.json");
        let mut c = self.character();
        c.imitation = None;
        c.write(&inp).map_err(|e| e.to_string())?;
        self.modeler.run(&[
            "export-svg".as_ref(),
            inp.as_os_str(),
            "-o".as_ref(),
            target.as_os_str(),
        ])?;
        Ok(format!(
            "exported the sketches as SVG to {}",
            target.display()
        ))
    }

    /// `modeler import-svg`: the sketches in `source` replace the document's
    /// landmarks, strokes, sketches and ties, as one undoable edit (ctrl+z
    /// brings the drawing back). The canvas takes the SVG's size.
    pub fn import_svg(&mut self, source: &Path) -> Result<String, String> {
        let tmp = temp_dir()?;
        let out = tmp.path().join("character.json");
        let model =
            std::fs::canonicalize(&self.model_path).unwrap_or_else(|_| self.model_path.clone());
        self.modeler.run(&[
            "import-svg".as_ref(),
            source.as_os_str(),
            "--model".as_ref(),
            model.as_os_str(),
            "-o".as_ref(),
            out.as_os_str(),
        ])?;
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
