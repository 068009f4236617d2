//! The viewer draws a character as the tracker does: the picture the window
//! uploads (`ViewerApp::character_image`), from packets as `tracker track --udp`
//! sends them, is the tracker library's (`LoadedCharacter::render`, what
//! `tracker track --video-out`, `mimic_tracker.render` and `modeler render`
//! draw) for the same frames, pixel for pixel, 2D and 3D.

mod common;

use std::net::UdpSocket;
use std::time::{Duration, Instant};

use mimic_formats::{ExpressionModel, Packet};
use mimic_tracker::convert::{region_pose, track_row};
use mimic_tracker::model::imitation::FacePose;
use mimic_tracker::pipeline::{FrameResult, TrackerParams};
use mimic_viewer::app::{Config, ViewerApp};
use mimic_viewer::remote::Listener;
use mimic_viewer::scene::panel_margin;

/// Not square, so that a transposed or flipped picture cannot pass.
const PANEL: (u32, u32) = (320, 240);
const FRAMES: usize = 6;

/// Tracked frames as the tracker gives them: the head moves and turns, and
/// every eigen-expression moves within ±σ.
fn results(model: &ExpressionModel, params: &TrackerParams) -> Vec<FrameResult> {
    let sigmas = model.sigmas();
    let n = model.scheme.len();
    (0..FRAMES)
        .map(|k| {
            let t = k as f64;
            let face = FacePose {
                centre: [170.0 + 9.0 * (0.7 * t).sin(), 130.0 + 5.0 * (0.5 * t).cos()],
                scale: 60.0 + 4.0 * (0.6 * t).sin(),
                roll: 0.08 * (0.8 * t).sin(),
            };
            let e = sigmas
                .iter()
                .enumerate()
                .map(|(i, s)| s * (0.9 * t + i as f64).sin())
                .collect();
            FrameResult {
                success: true,
                confidence: 0.9,
                points: (0..n)
                    .map(|i| [face.centre[0] + i as f64, face.centre[1]])
                    .collect(),
                point_confidence: vec![0.9; n],
                e: Some(e),
                pose: region_pose(&face, params).unwrap(),
                ..FrameResult::default()
            }
        })
        .collect()
}

/// Mean absolute difference over the RGB of two RGBA images, in grey levels.
fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
    assert_eq!(a.len(), b.len());
    let sum: u64 = a
        .chunks_exact(4)
        .zip(b.chunks_exact(4))
        .flat_map(|(p, q)| (0..3).map(move |c| p[c].abs_diff(q[c]) as u64))
        .sum();
    sum as f64 / (a.len() / 4 * 3) as f64
}

fn dark_pixels(rgba: &[u8]) -> usize {
    rgba.chunks_exact(4)
        .filter(|p| (p[0] as u32 + p[1] as u32 + p[2] as u32) < 3 * 200)
        .count()
}

/// Sends each frame to a remote-mode viewer as `tracker track --udp` would and
/// compares the window's picture with the library's after every one.
fn viewer_draws_as_the_tracker(name: &str) {
    let assets = common::repo_assets();
    let model = ExpressionModel::read(assets.join("model.npz"), None).unwrap();
    let path = assets.join(name);
    let params = TrackerParams::default();

    // The viewer's way in, as `viewer --listen … --character PATH`.
    let (character, notices) =
        mimic_viewer::assets::load_character_for(Some(&path), &[], Some(&model)).unwrap();
    assert!(character.is_some(), "{notices:?}");
    let listener = Listener::bind("127.0.0.1:0", None).unwrap();
    let addr = listener.local_addr;
    let config = Config {
        model: Some(model.clone()),
        character,
        frame_size: PANEL,
        ..Config::default()
    };
    let mut app = ViewerApp::remote(listener, addr.to_string(), config);
    // `tracker track --video-out`'s: the character from the file, updated per frame.
    let mut tracker_side = mimic_tracker::load::load_character(&path, &model).unwrap();
    let mut previous: Option<Vec<u8>> = None;

    let tx = UdpSocket::bind("127.0.0.1:0").unwrap();
    tx.connect(addr).unwrap();
    for (k, r) in results(&model, &params).iter().enumerate() {
        let row = track_row(k as u64, k as f64 / 25.0, r, model.m(), &params, true, true);
        tx.send(&Packet::from_track_row(&row, k as u32).encode().unwrap())
            .unwrap();
        let start = Instant::now();
        while app.frames < k as u64 + 1 {
            assert!(
                start.elapsed() < Duration::from_secs(10),
                "frame {k} never arrived"
            );
            std::thread::sleep(Duration::from_millis(2));
            app.poll();
        }
        tracker_side.update(r, &params);

        let got = app.character_image().expect("a character is shown");
        assert_eq!(got.size, [PANEL.0 as usize, PANEL.1 as usize], "{name}");
        let want = tracker_side
            .render(
                tracker_side.shape(),
                PANEL.0,
                PANEL.1,
                panel_margin(PANEL.0, PANEL.1),
            )
            .to_rgba();
        // The panel is opaque, so egui's premultiplied pixels are the plain ones.
        assert!(want.chunks_exact(4).all(|p| p[3] == 255));
        let diff = mean_abs_diff(got.as_raw(), &want);
        // The same pixels: the packet's f32 values move nothing by a grey level
        // on average (a neighbouring frame differs by several).
        assert!(
            diff < 0.05,
            "{name}, frame {k}: mean |viewer - tracker| = {diff:.3}"
        );
        assert!(dark_pixels(&want) > 500, "{name}: the character is drawn");
        if let Some(prev) = &previous {
            let other = mean_abs_diff(got.as_raw(), prev);
            assert!(
                other > 1.0,
                "{name}, frame {k}: the last frame's picture differs by only {other:.3}"
            );
        }
        previous = Some(want);
    }
}

#[test]
fn the_viewer_draws_a_2d_character_as_the_tracker() {
    viewer_draws_as_the_tracker("boy.json");
}

#[test]
fn the_viewer_draws_the_3d_head_as_the_tracker() {
    viewer_draws_as_the_tracker("head.json");
}
