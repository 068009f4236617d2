//! Drawing and video writing together: what `tracker track --video-out` does per
//! frame (synthetic face with its points | a character), written and read back.

use mimic_formats::Stroke;
use mimic_tracker::render::{
    draw_points, render_character, side_by_side, Canvas, CharacterStrokes, PointStyle, Transform2D,
};
use mimic_tracker::sink::VideoWriter;
use mimic_tracker::source::{FrameSource, VideoSource};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

fn stroke(points: Vec<usize>, closed: bool, width: f64, color: &str, fill: Option<&str>) -> Stroke {
    Stroke {
        points,
        closed,
        width,
        color: color.into(),
        fill: fill.map(String::from),
    }
}

#[test]
fn side_by_side_video_round_trip() {
    // A tiny character: a filled blue square-ish blob whose size follows the mouth.
    let strokes = CharacterStrokes::from_strokes(
        &[stroke(
            vec![0, 1, 2, 3],
            true,
            4.0,
            "#000000",
            Some("#2040ff"),
        )],
        [100.0, 100.0],
    )
    .unwrap();
    let dir = tempfile::tempdir().unwrap();
    for ext in ["y4m", "mp4"] {
        let path = dir.path().join(format!("side.{ext}"));
        let (fw, fh) = (160u32, 120u32);
        let mut writer: Option<VideoWriter> = None;
        for t in 0..10 {
            let pose = FacePose {
                center: [80.0, 50.0],
                eye_distance: 50.0,
                mouth_open: 0.02 * t as f64,
                ..FacePose::default()
            };
            let face = face_shape(&pose);
            let frame = render_face(&face, fw, fh, 3);
            let mut left = Canvas::from_rgb(&frame.rgb, fw, fh).unwrap();
            draw_points(
                &mut left,
                &face,
                &[0.9],
                t == 9,
                None,
                &Transform2D::IDENTITY,
                &PointStyle::default(),
            );
            let r = 20.0 + 2.0 * t as f64;
            let shape = [
                50.0 - r,
                50.0,
                50.0,
                50.0 - r,
                50.0 + r,
                50.0,
                50.0,
                50.0 + r,
            ];
            let right = render_character(&strokes, &shape, 2, fw, fh, 4.0);
            let both = side_by_side(&left, &right);
            let w = writer.get_or_insert_with(|| {
                VideoWriter::create(&path, both.width(), both.height(), 10.0).unwrap()
            });
            w.write_rgb(&both.to_rgb()).unwrap();
        }
        assert_eq!(writer.unwrap().finish().unwrap(), 10);

        let mut src = VideoSource::open(&path).unwrap();
        assert_eq!(src.size(), (2 * fw, fh));
        let mut n = 0;
        while let Some(f) = src.next_frame().unwrap() {
            let px = |x: u32, y: u32| {
                let i = ((y * f.width + x) * 3) as usize;
                [f.rgb[i], f.rgb[i + 1], f.rgb[i + 2]]
            };
            // The character's fill at the panel centre; white panel corner.
            let c = px(fw + fw / 2, fh / 2);
            assert!(c[2] > 200 && c[0] < 80, "{ext} frame {n}: centre {c:?}");
            let corner = px(2 * fw - 3, 2);
            assert!(
                corner.iter().all(|&v| v > 235),
                "{ext} frame {n}: corner {corner:?}"
            );
            n += 1;
        }
        assert_eq!(n, 10, "{ext}");
    }
}
