//! What the fit's appearance refinement costs beside the face mesh it refines:
//! `cargo run --release -p mimic-tracker --example refine_cost -- FACE.png`.
use mimic_tracker::face::finder::FacePick;
use mimic_tracker::pipeline::FrameView;
use mimic_tracker::source::read_image_rgb;
use std::time::Instant;
fn main() {
    let img = std::env::args().nth(1).unwrap();
    let finder = mimic_tracker::assets::face_finder(None).unwrap();
    let f = read_image_rgb(std::path::Path::new(&img)).unwrap();
    let v = FrameView::Rgb {
        width: f.width as usize,
        height: f.height as usize,
        data: &f.rgb,
    };
    let fit = finder.find(&v, FacePick::Largest, None).unwrap().unwrap();
    let mapped = finder.map().apply(&fit.mesh.vertices);
    let r = finder.refiner().unwrap();
    let med = |mut t: Vec<f64>| {
        t.sort_by(f64::total_cmp);
        t[t.len() / 2]
    };
    for round in 0..3 {
        let ts: Vec<f64> = (0..50)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(r.refine(&v, &mapped));
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        let tm: Vec<f64> = (0..20)
            .map(|_| {
                let t = Instant::now();
                std::hint::black_box(finder.mesh_at(&v, fit.mesh.roi).unwrap());
                t.elapsed().as_secs_f64() * 1e3
            })
            .collect();
        println!(
            "round {round}: refine median {:.2} ms; mesh (2 passes) median {:.2} ms",
            med(ts),
            med(tm)
        );
    }
}
