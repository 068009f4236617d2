//! Shared helpers of the tracker's integration tests: the `tracker` binary, the
//! repository's test data, and synthetic clips written to disk.
#![allow(dead_code)]

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use mimic_formats::{Points, Scheme};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

/// Runs the `tracker` binary with `args`.
pub fn tracker(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tracker"))
        .args(args)
        .output()
        .expect("the tracker binary runs")
}

pub fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// A path as a command-line argument.
pub fn arg(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// A file of `formats/testdata/valid`.
pub fn testdata(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../formats/testdata/valid")
        .join(name)
}

/// The repository's default expression model.
pub fn default_model() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz")
}

/// Writes 8-bit RGB pixels as a PNG.
pub fn save_rgb(path: &Path, rgb: &[u8], width: u32, height: u32) {
    image::save_buffer(path, rgb, width, height, image::ColorType::Rgb8).unwrap();
}

/// A folder `dir/clip` of `frames` synthetic 256×256 frames, frame `k` posed by
/// `pose(k)`, and the points of a face at (128, 116) with the mouth a little
/// open as an iBUG-68 `dir/first.pts`.
pub fn synthetic_clip(dir: &Path, frames: usize, pose: impl Fn(usize) -> FacePose) -> PathBuf {
    let clip = dir.join("clip");
    std::fs::create_dir_all(&clip).unwrap();
    for k in 0..frames {
        let f = render_face(&face_shape(&pose(k)), 256, 256, 2);
        save_rgb(&clip.join(format!("{k:04}.png")), &f.rgb, f.width, f.height);
    }
    let pts68 = face_shape(&FacePose {
        center: [128.0, 116.0],
        mouth_open: 0.04,
        ..FacePose::default()
    });
    Points::new(Scheme::ibug68(), pts68)
        .write_pts(dir.join("first.pts"))
        .unwrap();
    clip
}

/// `tracker enroll` of the clip's first frame at `dir/first.pts` (from
/// `synthetic_clip`) into `dir/me.npz`, which it returns.
pub fn enroll_first_frame(dir: &Path, clip: &Path) -> PathBuf {
    let enr = dir.join("me.npz");
    let o = tracker(&[
        "enroll",
        arg(&clip.join("0000.png")),
        "--points",
        arg(&dir.join("first.pts")),
        "-o",
        arg(&enr),
    ]);
    assert!(o.status.success(), "enroll: {}", stderr(&o));
    enr
}
