//! The tracker on real footage with the embedded defaults, against the dlib
//! reference track. Needs ../shared/data; skips (saying why) where it is absent.

use std::path::{Path, PathBuf};

use mimic_formats::{Enrollment, ExpressionModel as ModelFile, Ref68, Scheme};
use mimic_tracker::convert;
use mimic_tracker::pipeline::{Tracker, TrackerParams};
use mimic_tracker::source::{FrameSource, VideoSource};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn shared_video() -> Option<PathBuf> {
    let d = repo().join("../shared/data/video");
    d.join("franck.webm").exists().then_some(d)
}

#[test]
fn default_enrollment_and_model_track_franck() {
    let Some(dir) = shared_video() else {
        eprintln!("skipped: ../shared/data/video/franck.webm is not here (the shared real data)");
        return;
    };
    let scheme = Scheme::paper38();
    let enrollment = Enrollment::read(repo().join("assets/default/enrollment.npz"), Some(&scheme)).unwrap();
    let model = ModelFile::read(repo().join("assets/default/model.npz"), Some(&scheme)).unwrap();
    let params = TrackerParams::default();
    let mut tracker = Tracker::new(
        convert::reference(&enrollment, &params).unwrap(),
        Some(convert::expression_model(&model).unwrap()),
        params.clone(),
        convert::gabor_params(&enrollment).unwrap(),
    )
    .unwrap();
    tracker.set_scheme(&scheme);
    let reference = Ref68::read(dir.join("franck.ref68.csv")).unwrap();
    let (r, l) = (scheme.index_of("eye_r_outer").unwrap(), scheme.index_of("eye_l_outer").unwrap());
    let mut video = VideoSource::open(&dir.join("franck.webm")).unwrap();
    let (mut tracked, mut nmes) = (0, vec![]);
    // No --init: the tracker finds the face in the first frame itself.
    for k in 0..300 {
        let Some(f) = video.next_frame().unwrap() else { break };
        let res = tracker.track_rgb(f.width as usize, f.height as usize, &f.rgb);
        let truth = scheme.from_ibug68(&reference.frames[k].points).unwrap();
        if res.success {
            tracked += 1;
            let d = ((truth[r][0] - truth[l][0]).powi(2) + (truth[r][1] - truth[l][1]).powi(2)).sqrt();
            let e = res.points.iter().zip(&truth).map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt()).sum::<f64>();
            nmes.push(e / truth.len() as f64 / d);
        }
    }
    let mean = nmes.iter().sum::<f64>() / nmes.len().max(1) as f64;
    eprintln!("franck, 300 frames: tracked {tracked}, mean NME {mean:.4}");
    assert!(tracked >= 295, "face tracked in only {tracked} of 300 frames");
    assert!(mean < 0.05, "mean NME {mean:.4}");
}
