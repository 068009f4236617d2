//! The one way in for characters (`load::load_character`): its checks, the 3D axis
//! convention (meshes are y-up in files, drawn upright), 2D drawing unchanged,
//! and `tracker track --character 3d.json --video-out` drawing it upright.

mod common;

use std::path::Path;

use common::{arg, enroll_first_frame, stderr, testdata, tracker};
use mimic_formats::{Character, ExpressionModel, Imitation, ModelRef, Sketch, Slot, Stroke};
use mimic_tracker::align::Similarity;
use mimic_tracker::character_view::LoadedCharacter;
use mimic_tracker::load::load_character;
use mimic_tracker::pipeline::{FrameResult, TrackerParams};
use mimic_tracker::render::{render_character, Canvas, CharacterStrokes};
use mimic_tracker::source::{FrameSource, VideoSource};
use mimic_tracker::synthetic::FacePose;

fn tiny_model() -> ExpressionModel {
    ExpressionModel::read(testdata("model_tiny6.npz"), None).unwrap()
}

/// A 3D character for `model`: one triangle whose apex (vertex 2) has the
/// largest file y, i.e. it points up in the file's y-up convention; e = 0 only.
fn triangle_3d(model: &ExpressionModel) -> Character {
    let mean = vec![[0.0, 0.0, 0.0], [2.0, 0.0, 0.0], [1.0, 3.0, 0.0]];
    let m = model.m();
    let zero = vec![[0.0; 3]; 3];
    Character {
        name: "triangle".into(),
        dims: 3,
        canvas: [320.0, 240.0],
        model: ModelRef {
            path: "model.npz".into(),
            m,
            scheme: model.scheme.name.clone(),
            eigenvalues: model.eigenvalues.clone(),
        },
        landmarks: vec!["left".into(), "right".into(), "apex".into()],
        strokes: vec![Stroke {
            points: vec![0, 1, 2],
            closed: true,
            width: 1.0,
            color: "#000000".into(),
            fill: Some("#c08040".into()),
        }],
        sketches: Slot::all(m)
            .into_iter()
            .map(|slot| Sketch {
                slot,
                landmarks: mean.clone(),
                background: None,
                edited: None,
            })
            .collect(),
        mesh: Some(vec![[0, 1, 2]]),
        imitation: Some(Imitation {
            mean,
            modes: vec![zero; m],
            sigma: vec![0.0; m],
            modes_negative: None,
            sigma_negative: None,
        }),
        correspondence: None,
    }
}

/// The drawn (non-white) pixels of the part `x0..x1` of a canvas or frame.
fn drawn(
    width: u32,
    height: u32,
    px: impl Fn(u32, u32) -> [u8; 3],
    x0: u32,
    x1: u32,
) -> Vec<[f64; 2]> {
    let mut out = vec![];
    for y in 0..height {
        for x in x0..x1.min(width) {
            if px(x, y).iter().any(|&v| v < 230) {
                out.push([x as f64, y as f64]);
            }
        }
    }
    out
}

/// A triangle's area centroid lies a third of the way from its base to its apex:
/// with the apex up (smaller image y) the drawn pixels' mean y is below the middle
/// of their vertical extent. Positive: apex up.
fn apex_up_margin(pixels: &[[f64; 2]]) -> f64 {
    let ys: Vec<f64> = pixels.iter().map(|p| p[1]).collect();
    let (lo, hi) = ys
        .iter()
        .fold((f64::MAX, f64::MIN), |(a, b), &y| (a.min(y), b.max(y)));
    let mean = ys.iter().sum::<f64>() / ys.len() as f64;
    (mean - (lo + hi) / 2.0) / (hi - lo).max(1.0)
}

fn canvas_pixels(c: &Canvas) -> Vec<[f64; 2]> {
    drawn(
        c.width(),
        c.height(),
        |x, y| c.pixel_rgb(x, y).unwrap(),
        0,
        c.width(),
    )
}

fn mean_x(pixels: &[[f64; 2]]) -> f64 {
    pixels.iter().map(|p| p[0]).sum::<f64>() / pixels.len() as f64
}

/// A tracked frame with e = 0 and the head where `region_to_image` puts the
/// normalised face region (the tracker's pose is its inverse).
fn frame(m: usize, region_to_image: Similarity) -> FrameResult {
    FrameResult {
        success: true,
        e: Some(vec![0.0; m]),
        pose: region_to_image.inverse(),
        ..FrameResult::default()
    }
}

#[test]
fn a_3d_character_is_drawn_upright_and_follows_the_head() {
    let model = tiny_model();
    let mut c =
        LoadedCharacter::from_character(triangle_3d(&model), Path::new("triangle.json"), &model)
            .unwrap();
    assert_eq!(c.dims, 3);
    // The convention applied once: shapes are y-down.
    assert_eq!(c.rest_shape()[7], -3.0);
    let rest = c.render(c.rest_shape(), 200, 200, 10.0);
    let rest_px = canvas_pixels(&rest);
    assert!(rest_px.len() > 1000, "{} pixels drawn", rest_px.len());
    let up = apex_up_margin(&rest_px);
    assert!(
        up > 0.08,
        "the apex (file y largest) is not drawn at the top: {up:.3}"
    );

    let params = TrackerParams::default();
    let (half, s) = (params.region_size as f64 / 2.0, 1.5);
    let at = |theta: f64, tx: f64, ty: f64| {
        // The region's centre goes to (200 + tx, 150 + ty) of the image.
        let r = Similarity::from_params(s, theta, 0.0, 0.0);
        let q = r.apply([half, half]);
        Similarity::from_params(s, theta, 200.0 + tx - q[0], 150.0 + ty - q[1])
    };
    c.update(&frame(model.m(), at(0.0, 0.0, 0.0)), &params);
    // The first tracked frame is the rest pose.
    assert!(c
        .shape()
        .iter()
        .zip(c.rest_shape())
        .all(|(a, b)| (a - b).abs() < 1e-9));

    // The head rolls: a point above the face's centre goes to the right, and so
    // does the character's apex (the top of its drawing); it stays upright.
    let roll = 0.3;
    let head_top = at(roll, 0.0, 0.0).apply([half, half - 50.0]);
    assert!(
        head_top[0] > 200.0 + 5.0,
        "the test's roll turns the head clockwise: {head_top:?}"
    );
    let shape = c
        .update(&frame(model.m(), at(roll, 0.0, 0.0)), &params)
        .to_vec();
    let rolled = canvas_pixels(&c.render(&shape, 200, 200, 10.0));
    let top_row = rolled.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
    let apex_x = mean_x(
        &rolled
            .iter()
            .copied()
            .filter(|p| p[1] <= top_row + 2.0)
            .collect::<Vec<_>>(),
    );
    let rest_top = rest_px.iter().map(|p| p[1]).fold(f64::MAX, f64::min);
    let rest_apex_x = mean_x(
        &rest_px
            .iter()
            .copied()
            .filter(|p| p[1] <= rest_top + 2.0)
            .collect::<Vec<_>>(),
    );
    assert!(
        apex_x > rest_apex_x + 5.0,
        "apex at x {apex_x:.1}, at rest {rest_apex_x:.1}"
    );
    assert!(
        apex_up_margin(&rolled) > 0.03,
        "rolled: {:.3}",
        apex_up_margin(&rolled)
    );

    // The head moves down and right: so does the character, still upright.
    let shape = c
        .update(&frame(model.m(), at(0.0, 30.0, 20.0)), &params)
        .to_vec();
    let moved = canvas_pixels(&c.render(&shape, 200, 200, 10.0));
    let mean_y = |p: &[[f64; 2]]| p.iter().map(|q| q[1]).sum::<f64>() / p.len() as f64;
    assert!(mean_x(&moved) > mean_x(&rest_px) + 3.0 && mean_y(&moved) > mean_y(&rest_px) + 3.0);
    assert!(apex_up_margin(&moved) > 0.08);

    // Stateless: the same through shape_for with the poses given.
    let pose = |sim: Similarity| mimic_tracker::convert::face_pose(&sim.inverse(), &params);
    let (p0, p1) = (pose(at(0.0, 0.0, 0.0)), pose(at(0.0, 30.0, 20.0)));
    let again = c.shape_for(&vec![0.0; model.m()], Some((&p0, &p1)));
    assert!(again.iter().zip(&shape).all(|(a, b)| (a - b).abs() < 1e-9));
}

#[test]
fn a_2d_character_draws_as_it_did_before() {
    let model = tiny_model();
    let path = testdata("character_2d.json");
    let c = load_character(&path, &model).unwrap();
    assert_eq!((c.dims, c.name.is_empty()), (2, false));
    let file = Character::read(&path).unwrap();
    let strokes = CharacterStrokes::from_character(&file).unwrap();
    let mean: Vec<f64> = file
        .imitation
        .as_ref()
        .unwrap()
        .mean
        .iter()
        .flat_map(|p| [p[0], p[1]])
        .collect();
    assert_eq!(c.rest_shape(), &mean[..]);
    let before = render_character(&strokes, &mean, 2, 240, 200, 10.0);
    let now = c.render(c.rest_shape(), 240, 200, 10.0);
    assert_eq!(now.to_rgb(), before.to_rgb());
    assert!(canvas_pixels(&now).len() > 200);
}

#[test]
fn bad_characters_are_refused_naming_the_file_and_field() {
    let model = tiny_model();
    let at = Path::new("/chars/bad.json");
    let check = |c: Character, model: &ExpressionModel, want: &[&str]| {
        let e = LoadedCharacter::from_character(c, at, model)
            .err()
            .expect("refused");
        assert!(e.starts_with("/chars/bad.json: "), "{e}");
        for w in want {
            assert!(e.contains(w), "expected '{w}' in: {e}");
        }
        assert!(!e.contains('\n'), "{e}");
    };
    let mut other = model.clone();
    other.eigen_expressions.truncate(1);
    other.eigenvalues.truncate(1);
    check(
        triangle_3d(&model),
        &other,
        &["model.m", &format!("m = {}", model.m()), "m = 1"],
    );

    let mut c = triangle_3d(&model);
    c.mesh = Some(vec![[0, 1, 2], [0, 2, 7]]);
    check(c, &model, &["mesh.faces[1][2]", "0..2", "found 7"]);

    let mut c = triangle_3d(&model);
    c.mesh = None;
    check(c, &model, &["mesh:"]);

    let mut c = Character::read(testdata("character_2d.json")).unwrap();
    c.strokes[1].points = vec![3, 9, 2];
    check(c, &model, &["strokes[1].points", "0..5", "found 9"]);

    let mut c = Character::read(testdata("character_2d.json")).unwrap();
    c.imitation = None;
    check(c, &model, &["imitation", "modeler character"]);

    let mut c = triangle_3d(&model);
    c.strokes[0].fill = Some("orange".into());
    check(c, &model, &["strokes[0].fill"]);

    let e = load_character(Path::new("/no/such/character.json"), &model)
        .err()
        .unwrap();
    assert!(e.contains("/no/such/character.json"), "{e}");
}

#[test]
fn tracker_track_draws_a_3d_character_upright() {
    let dir = tempfile::tempdir().unwrap();
    let clip = common::synthetic_clip(dir.path(), 6, |k| FacePose {
        center: [128.0 + 2.0 * k as f64, 116.0],
        mouth_open: 0.04,
        ..FacePose::default()
    });
    let model_path = common::default_model();
    let model = ExpressionModel::read(&model_path, None).unwrap();
    let character = dir.path().join("triangle.json");
    triangle_3d(&model).write(&character).unwrap();

    let enr = enroll_first_frame(dir.path(), &clip);
    let video = dir.path().join("side.y4m");
    // `tracker track` of the clip with the enrollment, the model and the character.
    let track = |more: &[&str]| {
        let args = [
            "track",
            arg(&clip),
            "--enrollment",
            arg(&enr),
            "--model",
            arg(&model_path),
            "--character",
            arg(&character),
        ];
        tracker(&[&args[..], more].concat())
    };
    let o = track(&["--video-out", arg(&video), "-q"]);
    assert!(o.status.success(), "track: {}", stderr(&o));

    let mut src = VideoSource::open(&video).unwrap();
    assert_eq!(src.size(), (512, 256));
    let mut n = 0;
    while let Some(f) = src.next_frame().unwrap() {
        let px = |x: u32, y: u32| {
            let i = ((y * f.width + x) * 3) as usize;
            [f.rgb[i], f.rgb[i + 1], f.rgb[i + 2]]
        };
        let right = drawn(f.width, f.height, px, 256, 512);
        assert!(
            right.len() > 1000,
            "frame {n}: {} pixels of the character",
            right.len()
        );
        let up = apex_up_margin(&right);
        assert!(
            up > 0.05,
            "frame {n}: the character is not upright ({up:.3})"
        );
        n += 1;
    }
    assert_eq!(n, 6);

    // A character for another model is refused before any frame, naming it.
    let mut other = model.clone();
    other.eigen_expressions.truncate(1);
    other.eigenvalues.truncate(1);
    triangle_3d(&other).write(&character).unwrap();
    let o = track(&["-q"]);
    let err = stderr(&o);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("triangle.json") && err.contains("model.m"),
        "{err}"
    );
}
