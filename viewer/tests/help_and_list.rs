//! The viewer's F1 help (like the annotator's) and its character list, which
//! offers character files only.

mod common;

use egui_kittest::kittest::Queryable;
use egui_kittest::Harness;
use mimic_viewer::app::ViewerApp;
use mimic_viewer::worker::WorkerConfig;

/// A local app on the test sequence with `alpha.json` loaded, from a folder
/// that also holds a sample set, a correspondence and a broken JSON file.
fn app_in_a_busy_folder() -> (tempfile::TempDir, Harness<'static, ViewerApp>) {
    let dir = tempfile::tempdir().unwrap();
    let (_, _, alpha, _) = common::write_files(dir.path());
    std::fs::write(
        dir.path().join("t.samples.json"),
        br#"{"format": "mimic.samples", "version": 1, "scheme": "paper38", "samples": []}"#,
    )
    .unwrap();
    std::fs::write(dir.path().join("corr.json"), br#"{"pairs": []}"#).unwrap();
    std::fs::write(dir.path().join("broken.json"), b"{ not json").unwrap();
    let c = mimic_formats::Character::read(&alpha).unwrap();
    let app = common::local_app(
        common::sequence(20),
        Some((alpha, c)),
        WorkerConfig {
            realtime: false,
            ..Default::default()
        },
    );
    let mut h = Harness::builder()
        .with_size(egui::vec2(1280.0, 820.0))
        .build_ui_state(|ui, app: &mut ViewerApp| app.ui(ui), app);
    h.step();
    (dir, h)
}

#[test]
fn the_character_list_offers_character_files_only() {
    let (dir, h) = app_in_a_busy_folder();
    let names: Vec<String> = h
        .state()
        .character_list
        .iter()
        .map(|p| p.file_name().unwrap().to_string_lossy().into_owned())
        .collect();
    assert_eq!(
        names,
        ["alpha.json", "beta.json"],
        "in {}",
        dir.path().display()
    );
    assert!(h.query_by_label("t.samples.json").is_none());
    h.get_by_label("beta.json");
}

#[test]
fn f1_and_the_help_button_show_the_shortcuts() {
    let (_dir, mut h) = app_in_a_busy_folder();
    assert!(h.query_by_label("this help").is_none());
    h.key_press(egui::Key::F1);
    h.step();
    h.step();
    assert!(h.state().help_open);
    h.get_by_label("Help: viewer");
    h.get_by_label("pause / play");
    h.key_press(egui::Key::F1);
    h.step();
    h.step();
    assert!(!h.state().help_open);
    assert!(h.query_by_label("pause / play").is_none());
    h.get_by_label("Help").click();
    h.step();
    h.step();
    assert!(h.state().help_open);
}
