//! Development probe: the paper's tracker (franck, enrolled on frame 0, a model)
//! on frames of a plain colour after tracking the clip. Usage: blank_probe MODEL.npz
use mimic_formats::{ExpressionModel as ModelFile, Ref68, Scheme};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, Reference, Tracker, TrackerParams};
use mimic_tracker::source::{FrameSource, VideoSource};
fn main() {
    let a: Vec<String> = std::env::args().collect();
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/video");
    let scheme = Scheme::paper38();
    let reference = Ref68::read(dir.join("franck.ref68.csv")).unwrap();
    let truth0 = scheme.from_ibug68(&reference.frames[0].points).unwrap();
    let mut v = VideoSource::open(&dir.join("franck.webm")).unwrap();
    let f0 = v.next_frame().unwrap().unwrap();
    let params = TrackerParams::default();
    let g = GrayImage::from_rgb8(f0.width as usize, f0.height as usize, &f0.rgb);
    let (jets, _) = enroll_jets(&g, &truth0, &params, &GaborParams::default()).unwrap();
    let model = mimic_tracker::convert::expression_model(&ModelFile::read(&a[1], Some(&scheme)).unwrap()).unwrap();
    let mut t = Tracker::new(Reference::new(&[(jets, truth0.clone())], &params).unwrap(), Some(model), params, GaborParams::default()).unwrap();
    t.set_scheme(&scheme);
    t.init(&truth0).unwrap();
    for k in 1..100 {
        let f = v.next_frame().unwrap().unwrap();
        t.track_rgb(f.width as usize, f.height as usize, &f.rgb);
        if k == 99 {
            let blank: Vec<u8> = f.rgb.chunks(3).flat_map(|_| [40u8, 60, 200]).collect();
            for j in 0..25 {
                let r = t.track_rgb(f.width as usize, f.height as usize, &blank);
                println!("blank {j}: success {} conf {:.3} median sim {:.3} detected {}", r.success, r.confidence, r.median_similarity, r.detected);
            }
        }
    }
}
