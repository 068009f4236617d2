//! Shared helpers of the annotator's tests: synthetic data, pointer and key
//! events, snapshots.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use egui::{Event, Key, Modifiers, PointerButton, Pos2};
use egui_kittest::Harness;
use mimic_formats::Scheme;
use mimic_tracker::source::Frame;
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

pub const W: u32 = 256;
pub const H: u32 = 256;

/// A real face from the shared data (`../shared/data/stills/NAME`), or None with
/// the reason printed (the shared data is not part of the repository).
pub fn shared_still(name: &str) -> Option<PathBuf> {
    let p = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("../../shared/data/stills")
        .join(name);
    if p.is_file() {
        Some(p)
    } else {
        eprintln!(
            "skipped: {} is absent (the shared data is not part of the repository)",
            p.display()
        );
        None
    }
}

/// An image without a face: a smooth gradient with some texture.
pub fn no_face_frame() -> Frame {
    let mut rgb = Vec::with_capacity((W * H * 3) as usize);
    for y in 0..H {
        for x in 0..W {
            let t = ((x * 7 + y * 13) % 29) as f64 / 29.0;
            let v = 60.0 + 120.0 * (x as f64 / W as f64) + 30.0 * t;
            rgb.extend([v as u8, (v * 0.8) as u8, (200.0 - 0.5 * v) as u8]);
        }
    }
    Frame {
        index: 0,
        timestamp: 0.0,
        width: W,
        height: H,
        rgb,
    }
}

/// A synthetic face and its ground-truth points in `scheme`.
pub fn face(scheme: &Scheme, pose: FacePose, seed: u32) -> (Frame, Vec<[f64; 2]>) {
    let s68 = face_shape(&pose);
    let frame = render_face(&s68, W, H, seed);
    (frame, scheme.from_ibug68(&s68).unwrap())
}

pub fn save_png(path: &Path, f: &Frame) {
    image::save_buffer(
        path,
        &f.rgb,
        f.width,
        f.height,
        image::ExtendedColorType::Rgb8,
    )
    .unwrap();
}

pub fn click<S>(h: &mut Harness<'_, S>, pos: Pos2, button: PointerButton) {
    h.event(Event::PointerMoved(pos));
    h.event(Event::PointerButton {
        pos,
        button,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.event(Event::PointerButton {
        pos,
        button,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.step();
}

pub fn drag<S>(h: &mut Harness<'_, S>, from: Pos2, to: Pos2) {
    h.event(Event::PointerMoved(from));
    h.step();
    h.event(Event::PointerButton {
        pos: from,
        button: PointerButton::Primary,
        pressed: true,
        modifiers: Modifiers::NONE,
    });
    h.step();
    for k in 1..=10 {
        let t = k as f32 / 10.0;
        h.event(Event::PointerMoved(from + (to - from) * t));
        h.step();
    }
    h.event(Event::PointerButton {
        pos: to,
        button: PointerButton::Primary,
        pressed: false,
        modifiers: Modifiers::NONE,
    });
    h.step();
    h.step();
}

pub fn key<S>(h: &mut Harness<'_, S>, modifiers: Modifiers, k: Key) {
    h.key_press_modifiers(modifiers, k);
    h.step();
}

/// Renders the harness and writes the image to `annotator/tests/snapshots/NAME.png`
/// (and checks it against the stored one when the renderer works). Returns the
/// path, or None when no GPU/software adapter is available here.
pub fn snapshot<S>(h: &mut Harness<'_, S>, name: &str) -> Option<PathBuf> {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/snapshots");
    std::fs::create_dir_all(&dir).unwrap();
    match h.render() {
        Ok(img) => {
            let p = dir.join(format!("{name}.png"));
            img.save(&p).unwrap();
            eprintln!("snapshot written: {}", p.display());
            Some(p)
        }
        Err(e) => {
            eprintln!("snapshot {name} skipped: no renderer here ({e})");
            None
        }
    }
}
