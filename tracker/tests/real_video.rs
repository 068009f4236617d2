//! The tracker on real footage with the embedded (person-independent) defaults,
//! against the dlib reference track. Needs ../shared/data; skips (saying why) where it is absent.

use std::path::{Path, PathBuf};

use mimic_formats::Ref68;
use mimic_tracker::auto::Mode;
use mimic_tracker::load::{load_tracker, TrackerFiles};
use mimic_tracker::metrics::{eye_corners, nme};
use mimic_tracker::pipeline::{FrameView, TrackerParams};
use mimic_tracker::source::{FrameSource, VideoSource};

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn shared_video() -> Option<PathBuf> {
    let d = repo().join("../shared/data/video");
    d.join("franck.webm").exists().then_some(d)
}

#[test]
fn defaults_track_franck_a_stranger_to_them() {
    let Some(dir) = shared_video() else {
        eprintln!("skipped: ../shared/data/video/franck.webm is not here (the shared real data)");
        return;
    };
    // No enrollment, no start: the defaults were built from other people only.
    let files = TrackerFiles {
        fit: true,
        ..TrackerFiles::default()
    };
    let loaded = load_tracker(&files, TrackerParams::default()).unwrap();
    let scheme = loaded.scheme.clone();
    assert_eq!(scheme.name, "paper38");
    let mut tracker = loaded.tracker;
    let reference = Ref68::read(dir.join("franck.ref68.csv")).unwrap();
    let eyes = eye_corners(&scheme).unwrap();
    let all: Vec<usize> = (0..scheme.len()).collect();
    let mut video = VideoSource::open(&dir.join("franck.webm")).unwrap();
    let (mut tracked, mut nmes, mut jets) = (0, vec![], 0);
    for k in 0..300 {
        let Some(f) = video.next_frame().unwrap() else {
            break;
        };
        let (res, auto) = tracker.track_view(FrameView::Rgb {
            width: f.width as usize,
            height: f.height as usize,
            data: &f.rgb,
        });
        jets += (auto.map(|a| a.mode) == Some(Mode::Tracked)) as usize;
        let truth = scheme.from_ibug68(&reference.frames[k].points).unwrap();
        if res.success {
            tracked += 1;
            nmes.push(nme(&res.points, &truth, &all, eyes));
        }
    }
    let mean = nmes.iter().sum::<f64>() / nmes.len().max(1) as f64;
    eprintln!("franck, 300 frames: tracked {tracked}, by his own jets {jets}, mean NME {mean:.4}, views {}", tracker.views().len());
    assert!(
        tracked >= 295,
        "face tracked in only {tracked} of 300 frames"
    );
    assert!(
        jets >= 200,
        "only {jets} of 300 frames tracked by the jets learnt from the video"
    );
    assert!(mean < 0.045, "mean NME {mean:.4}");
}
