//! Draws a character's mean sketch to a PNG, and a side-by-side test image.
//!
//! ```text
//! cargo run --release -p mimic-tracker --example render_character -- CHARACTER.json OUT.png
//! cargo run --release -p mimic-tracker --example render_character -- - OUT.png   # built-in face
//! ```
//!
//! Without a character file (or with `-`, or a file that does not exist) it draws
//! a small hand-made face. It also writes `OUT_side.png`: a synthetic face with its
//! tracked points coloured by confidence | the same face "lost" | the character.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use mimic_formats::{Character, Scheme, Slot, Stroke};
use mimic_tracker::render::{
    draw_character, draw_points, render_character, side_by_side, Canvas, CharacterStrokes,
    PointStyle, Transform2D,
};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

fn stroke(points: &[usize], closed: bool, width: f64, color: &str, fill: Option<&str>) -> Stroke {
    Stroke {
        points: points.to_vec(),
        closed,
        width,
        color: color.into(),
        fill: fill.map(String::from),
    }
}

/// A hand-made cartoon face on a 400 × 480 canvas: landmarks and strokes.
fn builtin_face() -> (CharacterStrokes, Vec<[f64; 2]>) {
    let mut pts: Vec<[f64; 2]> = Vec::new();
    let mut add = |ps: &[[f64; 2]]| -> Vec<usize> {
        let start = pts.len();
        pts.extend_from_slice(ps);
        (start..pts.len()).collect()
    };
    // Head: 9 unevenly spaced points on an egg shape (wider at the top).
    let head: Vec<[f64; 2]> = [0.0f64, 35.0, 80.0, 125.0, 165.0, 200.0, 240.0, 285.0, 325.0]
        .iter()
        .map(|deg| {
            let a = (deg - 90.0).to_radians();
            // y is down: sin(a) > 0 is the upper half (forehead), wider and taller.
            let ry = if a.sin() > 0.0 { 200.0 } else { 175.0 };
            let rx = if a.sin() > 0.0 { 160.0 } else { 140.0 };
            [200.0 + rx * a.cos(), 250.0 - ry * a.sin()]
        })
        .collect();
    let head = add(&head);
    let hair = add(&[
        [45.0, 215.0],
        [75.0, 105.0],
        [200.0, 42.0],
        [325.0, 105.0],
        [355.0, 215.0],
        [290.0, 130.0],
        [200.0, 112.0],
        [110.0, 130.0],
    ]);
    let eye = |cx: f64| {
        [
            [cx - 40.0, 220.0],
            [cx - 15.0, 200.0],
            [cx + 18.0, 202.0],
            [cx + 40.0, 220.0],
            [cx + 15.0, 236.0],
            [cx - 18.0, 235.0],
        ]
    };
    let eye_r = add(&eye(130.0));
    let eye_l = add(&eye(270.0));
    let pupil = |cx: f64| {
        [
            [cx, 206.0],
            [cx + 12.0, 218.0],
            [cx, 230.0],
            [cx - 12.0, 218.0],
        ]
    };
    let pupil_r = add(&pupil(135.0));
    let pupil_l = add(&pupil(265.0));
    let brow_r = add(&[[85.0, 180.0], [125.0, 158.0], [170.0, 170.0]]);
    let brow_l = add(&[[230.0, 170.0], [275.0, 158.0], [315.0, 180.0]]);
    let nose = add(&[
        [200.0, 230.0],
        [192.0, 280.0],
        [180.0, 305.0],
        [200.0, 315.0],
        [218.0, 308.0],
    ]);
    let mouth = add(&[
        [140.0, 350.0],
        [175.0, 342.0],
        [200.0, 347.0],
        [225.0, 342.0],
        [260.0, 350.0],
        [225.0, 385.0],
        [175.0, 385.0],
    ]);
    let cheek = |cx: f64| {
        [
            [cx - 25.0, 300.0],
            [cx, 288.0],
            [cx + 25.0, 300.0],
            [cx, 312.0],
        ]
    };
    let cheek_r = add(&cheek(105.0));
    let cheek_l = add(&cheek(295.0));
    let strokes = vec![
        stroke(&head, true, 5.0, "#503020", Some("#f5d0b0")),
        stroke(&hair, true, 3.0, "#3a2010", Some("#6b3d1e")),
        stroke(&cheek_r, true, 1.0, "#ff606000", Some("#ff606060")),
        stroke(&cheek_l, true, 1.0, "#ff606000", Some("#ff606060")),
        stroke(&eye_r, true, 3.0, "#202020", Some("#ffffff")),
        stroke(&eye_l, true, 3.0, "#202020", Some("#ffffff")),
        stroke(&pupil_r, true, 1.5, "#102040", Some("#3060c0")),
        stroke(&pupil_l, true, 1.5, "#102040", Some("#3060c0")),
        stroke(&brow_r, false, 9.0, "#402010", None),
        stroke(&brow_l, false, 9.0, "#402010", None),
        stroke(&nose, false, 3.0, "#a06040", None),
        stroke(&mouth, true, 3.0, "#801020", Some("#c03040")),
    ];
    (
        CharacterStrokes::from_strokes(&strokes, [400.0, 480.0]).expect("valid built-in strokes"),
        pts,
    )
}

fn save_png(path: &Path, c: &Canvas) -> Result<(), String> {
    image::save_buffer(
        path,
        &c.to_rgb(),
        c.width(),
        c.height(),
        image::ColorType::Rgb8,
    )
    .map_err(|e| format!("{}: cannot write the PNG: {e}", path.display()))
}

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let (char_arg, out) = match args.as_slice() {
        [c, o] => (Some(c.clone()), PathBuf::from(o)),
        [o] => (None, PathBuf::from(o)),
        _ => return Err("usage: render_character [CHARACTER.json | -] OUT.png".into()),
    };
    // The character: a file, or the built-in face.
    let (strokes, shape, dims) = match char_arg.filter(|c| c != "-" && Path::new(c).exists()) {
        Some(c) => {
            let ch = Character::read(&c).map_err(|e| e.to_string())?;
            let mean = ch
                .sketch(Slot::Mean)
                .ok_or_else(|| format!("{c}: has no mean sketch"))?;
            let strokes = CharacterStrokes::from_character(&ch).map_err(|e| format!("{c}: {e}"))?;
            eprintln!(
                "{c}: {} strokes, {} landmarks, canvas {:?}",
                ch.strokes.len(),
                ch.landmarks.len(),
                ch.canvas
            );
            (strokes, mean.landmarks.as_flattened().to_vec(), 3)
        }
        None => {
            eprintln!("no character file: drawing the built-in face");
            let (s, p) = builtin_face();
            (s, p.as_flattened().to_vec(), 2)
        }
    };
    let [cw, ch] = strokes.canvas();
    let scale = (600.0 / cw.max(ch)).max(1.0);
    let (w, h) = ((cw * scale).round() as u32, (ch * scale).round() as u32);
    let sketch = render_character(&strokes, &shape, dims, w, h, 0.0);
    save_png(&out, &sketch)?;
    eprintln!("wrote {} ({w}×{h})", out.display());

    // Side by side: synthetic frame with points | the same, lost | the character.
    let pose = FacePose {
        center: [160.0, 140.0],
        eye_distance: 110.0,
        roll: 0.12,
        mouth_open: 0.12,
        smile: 0.05,
        ..FacePose::default()
    };
    let face = face_shape(&pose);
    let frame = render_face(&face, 320, 320, 7);
    let scheme = Scheme::builtin("ibug68").ok_or("no built-in ibug68 scheme")?;
    // Confidence falling off from the nose tip outwards, so that all colours show.
    let conf: Vec<f64> = face
        .iter()
        .map(|p| 1.0 - (((p[0] - face[30][0]).hypot(p[1] - face[30][1])) / 170.0).min(1.0))
        .collect();
    // The frame with its points drawn (`lost`: as for a face not found).
    let with_points = |conf: &[f64], lost: bool| -> Result<Canvas, String> {
        let mut c =
            Canvas::from_rgb(&frame.rgb, frame.width, frame.height).map_err(|e| e.to_string())?;
        draw_points(
            &mut c,
            &face,
            conf,
            lost,
            Some(&scheme.lines),
            &Transform2D::IDENTITY,
            &PointStyle::default(),
        );
        Ok(c)
    };
    let tracked = with_points(&conf, false)?;
    let lost = with_points(&[], true)?;
    let mut panel = Canvas::new(320, 320);
    panel.clear(mimic_tracker::render::Rgba::WHITE);
    let fit = Transform2D::fit(strokes.canvas(), [0.0, 0.0, 320.0, 320.0], 10.0);
    draw_character(&mut panel, &strokes, &shape, dims, &fit);
    let both = side_by_side(&side_by_side(&tracked, &lost), &panel);
    // What a frame of `--video-out` costs to draw at this size.
    let t0 = std::time::Instant::now();
    let reps = 50;
    for _ in 0..reps {
        let a = with_points(&conf, false)?;
        let b = render_character(&strokes, &shape, dims, 320, 320, 10.0);
        std::hint::black_box(side_by_side(&a, &b).to_rgb());
    }
    eprintln!(
        "one 640×320 side-by-side frame: {:.2} ms",
        t0.elapsed().as_secs_f64() * 1e3 / reps as f64
    );
    let stem = out.file_stem().and_then(|s| s.to_str()).unwrap_or("out");
    let side = out.with_file_name(format!("{stem}_side.png"));
    save_png(&side, &both)?;
    eprintln!(
        "wrote {} ({}×{})",
        side.display(),
        both.width(),
        both.height()
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("render_character: {e}");
            ExitCode::FAILURE
        }
    }
}
