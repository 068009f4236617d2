//! Times the face detector at 640×480 (a synthetic face), one thread: the
//! whole detection and the network alone. Usage: detect_speed
use mimic_tracker::face::blazeface::{BlazeFace, Range};
use mimic_tracker::pipeline::FrameView;
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};
use std::time::Instant;
fn main() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default");
    let short = BlazeFace::new(&std::fs::read(dir.join("face_detection_short_range.onnx")).unwrap(), Range::Short).unwrap();
    let f = render_face(
        &face_shape(&FacePose {
            center: [320.0, 220.0],
            eye_distance: 110.0,
            ..FacePose::default()
        }),
        640,
        480,
        1,
    );
    let v = FrameView::Rgb {
        width: 640,
        height: 480,
        data: &f.rgb,
    };
    let mut t = vec![];
    for _ in 0..31 {
        let s = Instant::now();
        let d = short.detect(&v).unwrap();
        assert!(!d.is_empty());
        t.push(s.elapsed().as_secs_f64() * 1e3);
    }
    t.sort_by(|a, b| a.total_cmp(b));
    let mut c = vec![];
    for _ in 0..31 {
        let s = Instant::now();
        let x = mimic_tracker::face::crop::warp_to_tensor(
            &v,
            &mimic_tracker::image::SimilarityTransform {
                a: 5.0,
                b: 0.0,
                tx: 2.0,
                ty: -80.0,
            },
            128,
            1.0 / 127.5,
            -1.0,
        );
        std::hint::black_box(x);
        c.push(s.elapsed().as_secs_f64() * 1e3);
    }
    c.sort_by(|a, b| a.total_cmp(b));
    println!(
        "short-range detection at 640x480: median {:.2} ms (min {:.2}); of which the input warp {:.2} ms",
        t[15], t[0], c[15]
    );
}
