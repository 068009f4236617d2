use mimic_tracker::pipeline::FrameView;
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};
fn main() {
    let finder = mimic_tracker::assets::face_finder(None).unwrap();
    for seed in [1u32, 2, 3] {
        let pose = FacePose::default();
        let shape = face_shape(&pose);
        let f = render_face(&shape, 320, 240, seed);
        image::save_buffer(
            format!("/tmp/fit/synth_{seed}.png"),
            &f.rgb,
            f.width,
            f.height,
            image::ColorType::Rgb8,
        )
        .unwrap();
        let view = FrameView::Rgb {
            width: f.width as usize,
            height: f.height as usize,
            data: &f.rgb,
        };
        let dets = finder.detect(&view).unwrap();
        println!(
            "seed {seed}: {} detections {:?}",
            dets.len(),
            dets.iter().map(|d| (d.score, d.bbox)).collect::<Vec<_>>()
        );
        if let Ok(Some(fit)) = finder.find(&view, Default::default(), None) {
            let e = mimic_tracker::metrics::nme(&fit.points68, &shape, &(17..68).collect::<Vec<_>>(), (36, 45));
            println!("  presence {:.3} nme {:.4}", fit.mesh.presence, e);
        }
    }
}
