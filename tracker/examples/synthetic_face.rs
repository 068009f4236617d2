//! Writes a few synthetic faces as PNGs, to look at: `cargo run --example synthetic_face -- OUT_DIR`.
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

fn main() {
    let out = std::path::PathBuf::from(
        std::env::args()
            .nth(1)
            .unwrap_or_else(|| "out/synthetic".into()),
    );
    std::fs::create_dir_all(&out).expect("cannot create the output folder");
    let poses = [
        ("neutral", FacePose::default()),
        (
            "open_smile_roll",
            FacePose {
                mouth_open: 0.15,
                smile: 0.06,
                roll: 0.2,
                ..Default::default()
            },
        ),
        (
            "yaw_brows",
            FacePose {
                yaw: 0.6,
                brow_raise: 0.08,
                ..Default::default()
            },
        ),
    ];
    for (k, (name, pose)) in poses.iter().enumerate() {
        let f = render_face(&face_shape(pose), 256, 256, k as u32);
        let path = out.join(format!("{name}.png"));
        image::save_buffer(&path, &f.rgb, f.width, f.height, image::ColorType::Rgb8)
            .expect("cannot write PNG");
        println!("{}", path.display());
    }
}
