//! The sketch window's Import SVG / Export SVG buttons (they run `modeler
//! export-svg` / `import-svg`; skipped when the modeler does not run here).

use std::path::{Path, PathBuf};

use egui::{Key, Modifiers};
use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_annotator::sketch::SketchMode;

fn assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default")
}

fn modeler_runs() -> bool {
    let m = mimic_annotator::sketch::modeler::find_modeler();
    let ok = std::process::Command::new(&m.program)
        .args(&m.prefix)
        .args(["export-svg", "--help"])
        .output()
        .is_ok_and(|o| o.status.success());
    if !ok {
        eprintln!(
            "skipped: the modeler ({}) does not run here (or has no export-svg)",
            m.program.display()
        );
    }
    ok
}

fn harness(m: SketchMode) -> Harness<'static, SketchMode> {
    let mut h = Harness::builder()
        .with_size([1400.0, 860.0])
        .build_ui_state(|ui, m: &mut SketchMode| m.ui(ui), m);
    h.run();
    h
}

#[test]
fn export_then_import_svg_is_one_undoable_edit() {
    if !modeler_runs() {
        return;
    }
    let dir = tempfile::tempdir().unwrap();
    std::fs::copy(assets().join("boy.json"), dir.path().join("boy.json")).unwrap();
    std::fs::copy(assets().join("model.npz"), dir.path().join("model.npz")).unwrap();
    let model = dir.path().join("model.npz");

    // Export the boy's sketches into the folder typed in the path field.
    let m = SketchMode::open(dir.path().join("boy.json"), model.clone(), None).unwrap();
    let (l, s) = (m.doc.landmarks.len(), m.doc.strokes.len());
    let mut h = harness(m);
    let out = dir.path().join("boy_svg");
    h.state_mut().path_input = format!("{}/", out.display());
    h.run();
    h.get_by_label("Export SVG").click();
    h.run();
    assert!(
        h.state().status.text.contains("exported"),
        "{}",
        h.state().status.text
    );
    for slot in ["mean", "+1", "-1", "+10", "-10"] {
        assert!(out.join(format!("{slot}.svg")).is_file(), "{slot}.svg");
    }

    // Import them into a new, empty character: one edit, undone by ctrl+z.
    let m = SketchMode::open(dir.path().join("new.json"), model, None).unwrap();
    assert_eq!(m.doc.landmarks.len(), 0);
    let mut h = harness(m);
    h.state_mut().path_input = out.display().to_string();
    h.run();
    h.get_by_label("Import SVG").click();
    h.run();
    let st = h.state();
    assert!(st.status.text.contains("imported"), "{}", st.status.text);
    assert_eq!((st.doc.landmarks.len(), st.doc.strokes.len()), (l, s));
    let boy = mimic_formats::Character::read(dir.path().join("boy.json")).unwrap();
    let got = &st.doc.shapes[1];
    let want = &boy.sketch(mimic_formats::Slot::Plus(1)).unwrap().landmarks;
    for (g, w) in got.iter().zip(want) {
        assert!((g[0] - w[0]).abs() < 1e-3 && (g[1] - w[1]).abs() < 1e-3);
    }
    h.key_press_modifiers(Modifiers::COMMAND, Key::Z);
    h.run();
    assert_eq!(h.state().doc.landmarks.len(), 0, "ctrl+z undoes the import");

    // A broken SVG: the error in the status line, the document unchanged.
    std::fs::write(out.join("+1.svg"), "<svg").unwrap();
    h.get_by_label("Import SVG").click();
    h.run();
    assert!(
        h.state().status.text.contains("not imported") && h.state().status.text.contains("+1.svg"),
        "{}",
        h.state().status.text
    );
    assert_eq!(h.state().doc.landmarks.len(), 0);
}
