//! A glTF head (`.glb`) as the viewer's character: given on the command line
//! (`--character head.glb`, through `assets::load_character_for`), listed beside
//! the character JSONs, and picked from that list at run time.

mod common;

use std::path::{Path, PathBuf};

use mimic_viewer::app::{Config, ViewerApp};
use mimic_viewer::assets;
use mimic_viewer::scene::CharacterView;
use mimic_viewer::worker::{Worker, WorkerConfig};

fn fixture(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../formats/testdata/gltf")
        .join(name)
}

fn model() -> mimic_formats::ExpressionModel {
    mimic_formats::ExpressionModel::read(common::repo_assets().join("model.npz"), None).unwrap()
}

#[test]
fn a_glb_given_on_the_command_line_is_the_character() {
    let model = model();
    let glb = fixture("head.glb");
    let (c, notices) = assets::load_character_for(Some(&glb), &[], Some(&model)).unwrap();
    let (path, c) = c.unwrap();
    assert!(notices.is_empty());
    assert_eq!((c.dims, c.imitation.is_some()), (3, true));
    let view = CharacterView::new(c, &path, &model).unwrap();
    let panel = view.render(80, 60);
    assert_eq!((panel.width(), panel.height()), (80, 60));
    // Without a model it cannot be read, and says why.
    let e = assets::load_character_for(Some(&glb), &[], None).unwrap_err();
    assert!(e.contains("head.glb") && e.contains("--model"), "{e}");
}

#[test]
fn glb_heads_are_listed_beside_the_characters_and_load() {
    let dir = tempfile::tempdir().unwrap();
    let json = dir.path().join("head.json");
    let glb = dir.path().join("head.glb");
    std::fs::copy(fixture("head.json"), &json).unwrap();
    std::fs::copy(fixture("head.glb"), &glb).unwrap();
    std::fs::write(dir.path().join("notes.json"), b"{\"not\": \"a character\"}").unwrap();
    std::fs::write(dir.path().join("mesh.obj"), b"v 0 0 0\n").unwrap();
    let model = model();
    let c = assets::read_character(&json, Some(&model)).unwrap();
    let w = Worker::spawn(
        common::factory(common::sequence(2), None),
        None,
        WorkerConfig::default(),
        None,
    );
    let config = Config {
        model: Some(model),
        character: Some((json.clone(), c)),
        ..Default::default()
    };
    let mut app = ViewerApp::local(w, "synthetic", false, config);
    assert_eq!(app.character_list, vec![glb.clone(), json.clone()]);
    assert!(app.load_character(&glb));
    let c = app.character.as_ref().unwrap();
    assert_eq!((c.dims, c.path.clone()), (3, glb.clone()));
    assert_eq!(app.character_list, vec![glb, json]);
}
