//! Draws a character through the one way in (`load::load_character`), at rest,
//! with the head rolled clockwise, and moved right and down, side by side in a PNG:
//! to look at what every tool draws (2D or 3D).
//!
//! ```text
//! cargo run --release -p mimic-tracker --example character_poses -- CHARACTER.json MODEL.npz OUT.png
//! ```

use std::path::Path;
use std::process::ExitCode;

use mimic_formats::ExpressionModel;
use mimic_tracker::align::Similarity;
use mimic_tracker::pipeline::{FrameResult, TrackerParams};
use mimic_tracker::render::side_by_side;

fn run() -> Result<(), String> {
    let args: Vec<String> = std::env::args().skip(1).collect();
    let [character, model, out] = args.as_slice() else {
        return Err("usage: character_poses CHARACTER.json MODEL.npz OUT.png".into());
    };
    let model = ExpressionModel::read(model, None).map_err(|e| e.to_string())?;
    let mut c = mimic_tracker::load::load_character(Path::new(character), &model)?;
    let params = TrackerParams::default();
    let half = params.region_size as f64 / 2.0;
    // A tracked frame with e = 0 and the face region's centre at (300 + dx, 200 + dy).
    let frame = |roll: f64, dx: f64, dy: f64| {
        let r = Similarity::from_params(1.5, roll, 0.0, 0.0);
        let q = r.apply([half, half]);
        let to_image = Similarity::from_params(1.5, roll, 300.0 + dx - q[0], 200.0 + dy - q[1]);
        FrameResult {
            success: true,
            e: Some(vec![0.0; model.m()]),
            pose: to_image.inverse(),
            ..FrameResult::default()
        }
    };
    let (w, h) = (320, 320);
    let rest = c.render(c.rest_shape(), w, h, 10.0);
    c.update(&frame(0.0, 0.0, 0.0), &params);
    c.update(&frame(0.35, 0.0, 0.0), &params);
    let rolled = c.render(c.shape(), w, h, 10.0);
    c.update(&frame(0.0, 40.0, 30.0), &params);
    let moved = c.render(c.shape(), w, h, 10.0);
    let all = side_by_side(&side_by_side(&rest, &rolled), &moved);
    image::save_buffer(
        out,
        &all.to_rgb(),
        all.width(),
        all.height(),
        image::ColorType::Rgb8,
    )
    .map_err(|e| format!("{out}: cannot write the PNG: {e}"))?;
    eprintln!(
        "{}: '{}' ({}D) at rest | rolled clockwise | moved right and down: {out}",
        character, c.name, c.dims
    );
    Ok(())
}

fn main() -> ExitCode {
    match run() {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("character_poses: {e}");
            ExitCode::FAILURE
        }
    }
}
