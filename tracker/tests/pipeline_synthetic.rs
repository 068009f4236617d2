//! The whole tracker on synthetic faces whose true points are known.

use mimic_formats::Scheme;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, FrameView, Reference, Tracker, TrackerParams};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

fn gray(f: &mimic_tracker::source::Frame) -> GrayImage {
    GrayImage::from_rgb8(f.width as usize, f.height as usize, &f.rgb)
}

fn paper38(shape68: &[[f64; 2]]) -> Vec<[f64; 2]> {
    Scheme::paper38()
        .from_ibug68(shape68)
        .expect("paper38 converts from ibug68")
}

/// Mean point error over the outer-eye-corner distance.
fn nme(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    let s = Scheme::paper38();
    let (r, l) = (
        s.index_of("eye_r_outer").unwrap(),
        s.index_of("eye_l_outer").unwrap(),
    );
    let d = ((b[r][0] - b[l][0]).powi(2) + (b[r][1] - b[l][1]).powi(2)).sqrt();
    a.iter()
        .zip(b)
        .map(|(p, q)| ((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2)).sqrt())
        .sum::<f64>()
        / a.len() as f64
        / d
}

fn sequence(t: f64) -> FacePose {
    FacePose {
        center: [
            128.0 + 20.0 * (t * 0.9).sin(),
            112.0 + 10.0 * (t * 0.7).sin(),
        ],
        eye_distance: 80.0 + 8.0 * (t * 0.5).sin(),
        roll: 0.15 * (t * 0.6).sin(),
        mouth_open: 0.08 * (0.5 + 0.5 * (t * 1.3).sin()),
        smile: 0.03 * (t * 0.8).sin(),
        brow_raise: 0.03 * (t * 1.1).sin().max(0.0),
        yaw: 0.0,
    }
}

fn make_tracker(seed: u32) -> (Tracker, Vec<[f64; 2]>) {
    make_tracker_with(seed, TrackerParams::default())
}

fn make_tracker_with(seed: u32, params: TrackerParams) -> (Tracker, Vec<[f64; 2]>) {
    let pose0 = sequence(0.0);
    let s68 = face_shape(&pose0);
    let frame0 = render_face(&s68, 256, 256, seed);
    let pts = paper38(&s68);
    let gabor = GaborParams::default();
    let (jets, _) = enroll_jets(&gray(&frame0), &pts, &params, &gabor).unwrap();
    let reference = Reference::new(&[(jets, pts.clone())], &params).unwrap();
    (Tracker::new(reference, None, params, gabor).unwrap(), pts)
}

#[test]
fn tracks_a_moving_synthetic_face_from_init() {
    let (mut tracker, pts0) = make_tracker(3);
    tracker.init(&pts0).unwrap();
    let mut errors = vec![];
    for k in 0..60 {
        let t = k as f64 * 0.1;
        let s68 = face_shape(&sequence(t));
        let frame = render_face(&s68, 256, 256, 3);
        let r = tracker.track(&gray(&frame));
        assert!(r.success, "frame {k}: lost (confidence {})", r.confidence);
        errors.push(nme(&r.points, &paper38(&s68)));
    }
    let mean = errors.iter().sum::<f64>() / errors.len() as f64;
    let worst = errors.iter().cloned().fold(0.0, f64::max);
    eprintln!("synthetic tracking: mean NME {mean:.4}, worst {worst:.4}");
    assert!(mean < 0.03, "mean NME {mean}");
    assert!(worst < 0.06, "worst NME {worst}");
}

/// The anchors' motion: most points place only the grid's inner rings, started
/// where the best-matching points say the face went. On a face that jumps up to
/// 9 px a frame (6 normalised px: beyond those rings, within the whole grid's),
/// it tracks as the paper's whole grid does, with fewer jets.
#[test]
fn anchored_searches_follow_a_fast_face_as_the_whole_grid_does_with_fewer_jets() {
    let fast = |k: usize| {
        let t = k as f64 * 0.3;
        let mut p = sequence(t);
        p.center = [128.0 + 30.0 * t.sin(), 112.0 + 12.0 * (t * 0.7).sin()];
        p
    };
    let run = |anchors: usize| {
        let params = TrackerParams {
            anchors,
            ..TrackerParams::default()
        };
        let (mut tracker, start) = make_tracker_with(7, params);
        tracker.init(&start).unwrap();
        let (mut errors, mut jets) = (vec![], 0);
        for k in 1..50 {
            let s68 = face_shape(&fast(k));
            let r = tracker.track(&gray(&render_face(&s68, 256, 256, 7)));
            assert!(r.success, "anchors {anchors}, frame {k}: lost");
            errors.push(nme(&r.points, &paper38(&s68)));
            jets += r.evaluations;
        }
        let mean = errors.iter().sum::<f64>() / errors.len() as f64;
        let worst = errors.iter().cloned().fold(0.0, f64::max);
        (mean, worst, jets)
    };
    let (paper, paper_worst, paper_jets) = run(0);
    let (anchored, anchored_worst, anchored_jets) = run(8);
    eprintln!(
        "fast face: whole grid NME {paper:.4} (worst {paper_worst:.4}, {paper_jets} jets), \
         anchored {anchored:.4} (worst {anchored_worst:.4}, {anchored_jets} jets)"
    );
    assert!(paper < 0.03, "the whole grid: mean NME {paper}");
    assert!(
        anchored < paper + 0.003,
        "anchored: mean NME {anchored} against {paper}"
    );
    assert!(
        anchored_worst < 0.06,
        "anchored: worst NME {anchored_worst}"
    );
    assert!(
        (anchored_jets as f64) < 0.85 * paper_jets as f64,
        "anchored: {anchored_jets} jets against {paper_jets}"
    );
}

/// Threads split each frame's work, not its arithmetic: the same points, the
/// same similarities and the same e, bit for bit, with three threads as with one.
#[test]
fn threads_give_the_same_track_bit_for_bit() {
    let (mut one, pts0) = make_tracker(5);
    let (mut three, _) = make_tracker(5);
    three.set_threads(3).unwrap();
    one.init(&pts0).unwrap();
    three.init(&pts0).unwrap();
    for k in 0..30 {
        let s68 = face_shape(&sequence(k as f64 * 0.15));
        let frame = gray(&render_face(&s68, 256, 256, 5));
        let (a, b) = (one.track(&frame), three.track(&frame));
        assert_eq!(a.success, b.success, "frame {k}");
        let bits = |r: &mimic_tracker::pipeline::FrameResult| -> Vec<u64> {
            r.points
                .iter()
                .flatten()
                .map(|v| v.to_bits())
                .chain(r.point_confidence.iter().map(|s| s.to_bits() as u64))
                .chain([r.confidence.to_bits() as u64])
                .collect()
        };
        assert_eq!(bits(&a), bits(&b), "frame {k}: the tracks differ");
    }
    // Back to one thread: still the same.
    three.set_threads(1).unwrap();
    let frame = gray(&render_face(&face_shape(&sequence(4.6)), 256, 256, 5));
    assert_eq!(one.track(&frame).points, three.track(&frame).points);
}

#[test]
fn finds_the_face_without_init_and_after_it_was_gone() {
    let (mut tracker, _) = make_tracker(5);
    let pose = FacePose {
        center: [150.0, 120.0],
        eye_distance: 70.0,
        ..FacePose::default()
    };
    let s68 = face_shape(&pose);
    let frame = render_face(&s68, 320, 256, 5);
    let r = tracker.track(&gray(&frame));
    assert!(
        r.detected && r.success,
        "not found: {:?} {}",
        r.detected,
        r.confidence
    );
    let e = nme(&r.points, &paper38(&s68));
    eprintln!("detected NME {e:.4}");
    assert!(e < 0.06, "detected NME {e}");

    // The face leaves: a blank textured frame says lost.
    let empty = GrayImage::from_fn(320, 256, |x, y| {
        (((x / 7 + y / 5) % 3) as f32) * 40.0 + 60.0
    });
    for _ in 0..5 {
        let r = tracker.track(&empty);
        assert!(
            !r.success,
            "tracked a face that is not there (confidence {})",
            r.confidence
        );
    }
    // … and comes back somewhere else.
    let pose = FacePose {
        center: [120.0, 130.0],
        eye_distance: 75.0,
        ..FacePose::default()
    };
    let s68 = face_shape(&pose);
    let frame = render_face(&s68, 320, 256, 5);
    let mut recovered_after = None;
    for k in 0..10 {
        let r = tracker.track(&gray(&frame));
        if r.success && nme(&r.points, &paper38(&s68)) < 0.08 {
            recovered_after = Some(k + 1);
            break;
        }
    }
    assert!(
        matches!(recovered_after, Some(k) if k <= 5),
        "recovered after {recovered_after:?} frames"
    );
}

#[test]
fn the_model_is_recentred_except_when_sparse_or_asked_not_to() {
    let mut p = TrackerParams::default();
    assert!(p.recentres());
    p.subset = Some(vec![0, 1, 2]);
    assert!(!p.recentres(), "sparse tracking must keep the model's mean");
    p.subset = None;
    p.recentre_model = false;
    assert!(!p.recentres());
}

/// A plain frame (the face gone, a wall of one colour) holds no signal at all: the
/// search can maximise rounding noise's similarity to the person's jets up to ~0.5,
/// which passed for a face and held the track there after the face came back.
#[test]
fn a_plain_frame_is_lost_every_time_and_the_face_is_found_after_it() {
    let model_path =
        std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz");
    let file = mimic_formats::ExpressionModel::read(&model_path, None).unwrap();
    let model = mimic_tracker::convert::expression_model(&file).unwrap();
    let (w, h) = (320u32, 256u32);
    let pose = |k: usize| FacePose {
        center: [160.0 + 3.0 * (k as f64 * 0.3).sin(), 128.0],
        eye_distance: 70.0,
        mouth_open: 0.02,
        ..FacePose::default()
    };
    let s0 = face_shape(&pose(0));
    let f0 = render_face(&s0, w, h, 7);
    let pts = paper38(&s0);
    let params = TrackerParams::default();
    let gabor = GaborParams::default();
    let (jets, _) = enroll_jets(&gray(&f0), &pts, &params, &gabor).unwrap();
    let reference = Reference::new(&[(jets, pts.clone())], &params).unwrap();
    let mut tracker = Tracker::new(reference, Some(model), params, gabor).unwrap();
    tracker.init(&pts).unwrap();
    let rgb = |f: &mimic_tracker::source::Frame| f.rgb.clone();
    fn view(data: &[u8]) -> FrameView<'_> {
        FrameView::Rgb {
            width: 320,
            height: 256,
            data,
        }
    }
    for k in 0..10 {
        let f = render_face(&face_shape(&pose(k)), w, h, 7);
        assert!(tracker.track_view(view(&rgb(&f))).success, "frame {k} lost");
    }
    let plain: Vec<u8> = (0..w * h).flat_map(|_| [40u8, 60, 200]).collect();
    for k in 0..30 {
        let r = tracker.track_view(view(&plain));
        // Not even a weak match: the jets there are rounding noise.
        assert!(
            !(r.median_similarity > 0.05),
            "plain frame {k}: median similarity {} to the person's jets",
            r.median_similarity
        );
        assert!(
            !r.success,
            "plain frame {k}: reported found (confidence {}, median similarity {})",
            r.confidence, r.median_similarity
        );
    }
    let s68 = face_shape(&pose(0));
    let frame = rgb(&render_face(&s68, w, h, 7));
    let back = (0..10).position(|_| {
        let r = tracker.track_view(view(&frame));
        r.success && nme(&r.points, &paper38(&s68)) < 0.08
    });
    assert!(
        matches!(back, Some(k) if k < 5),
        "found again after {back:?} frames"
    );
}

/// A face found again after it was gone, at another size and place: the detector
/// places the reference shape only at its coarse scale (1.25 apart) and position, so
/// the tracker searches the frame again until the points settle, and the frame it
/// is found in is already on the face. Until it is on the face, it is not reported
/// sure: the confidence stays relative to how well the face matched before.
#[test]
fn a_face_found_again_is_on_the_face_in_the_frame_it_is_found_and_never_sure_before() {
    let (mut tracker, pts0) = make_tracker(11);
    tracker.init(&pts0).unwrap();
    for k in 0..8 {
        let s68 = face_shape(&sequence(k as f64 * 0.1));
        assert!(
            tracker
                .track(&gray(&render_face(&s68, 256, 256, 11)))
                .success
        );
    }
    let empty = GrayImage::from_fn(256, 256, |x, y| {
        (((x / 9 + y / 4) % 3) as f32) * 30.0 + 70.0
    });
    for _ in 0..4 {
        assert!(!tracker.track(&empty).success);
    }
    let mut worst_first = 0.0f64;
    for (center, eye_distance, roll) in [([110.0, 140.0], 68.0, 0.2), ([150.0, 110.0], 92.0, -0.25)]
    {
        let pose = FacePose {
            center,
            eye_distance,
            roll,
            ..FacePose::default()
        };
        let s68 = face_shape(&pose);
        let truth = paper38(&s68);
        let frame = gray(&render_face(&s68, 256, 256, 11));
        let r = tracker.track(&frame);
        let e = nme(&r.points, &truth);
        eprintln!(
            "found again at {center:?}, eye distance {eye_distance}: NME {e:.4}, detected {}, confidence {:.2}",
            r.detected, r.confidence
        );
        assert!(r.success && r.detected, "not found again: {}", r.confidence);
        worst_first = worst_first.max(e);
        for k in 1..6 {
            let r = tracker.track(&frame);
            let e = nme(&r.points, &truth);
            assert!(
                !(r.success && r.confidence >= 0.5 && e > 0.08),
                "frame {k} after: sure (confidence {}) but off (NME {e})",
                r.confidence
            );
        }
        for _ in 0..4 {
            assert!(!tracker.track(&empty).success);
        }
    }
    assert!(
        worst_first < 0.04,
        "the first frame back is off: NME {worst_first}"
    );
}

/// Frames ahead (`track_view_ahead`): each frame's jets are made on a helper
/// beside the last frame's search, from its region cut one frame earlier. They
/// are used on the frames they were made for, tracking as well as without; a
/// frame that is not the promised one, or a tracker told to forget, makes its
/// own jets again.
#[test]
fn frames_ahead_are_used_on_the_frame_they_were_made_for_and_track_as_well() {
    let (mut plain, pts0) = make_tracker(7);
    let (mut ahead, _) = make_tracker(7);
    ahead.set_threads(2).unwrap();
    plain.init(&pts0).unwrap();
    ahead.init(&pts0).unwrap();
    let n = 60;
    let shapes: Vec<_> = (0..n)
        .map(|k| face_shape(&sequence(k as f64 * 0.1)))
        .collect();
    let frames: Vec<GrayImage> = shapes
        .iter()
        .map(|s| gray(&render_face(s, 256, 256, 7)))
        .collect();
    let (mut e_plain, mut e_ahead, mut used) = (0.0, 0.0, 0);
    for k in 0..n {
        let a = plain.track(&frames[k]);
        let b = ahead.track_view_ahead(
            FrameView::Gray(&frames[k]),
            frames.get(k + 1).map(FrameView::Gray),
        );
        assert!(a.success && b.success, "frame {k}");
        let truth = paper38(&shapes[k]);
        e_plain += nme(&a.points, &truth) / n as f64;
        e_ahead += nme(&b.points, &truth) / n as f64;
        used += usize::from(b.ahead);
    }
    eprintln!("frames ahead: mean NME {e_ahead:.4} (plain {e_plain:.4}), used on {used} of {n}");
    // Every frame after the first was made ahead (the face moves well within the
    // pose tolerance); none of the plain tracker's were.
    assert_eq!(used, n - 1);
    assert!(
        e_ahead < 0.03 && e_ahead < e_plain * 1.1 + 0.002,
        "{e_ahead} vs {e_plain}"
    );

    // Who searches a point (the searching threads, or the other thread once it
    // has made the next frame's jets) and on which thread a frame is searched (the
    // threads taking turns, or the calling thread always) move no number: the same
    // frames ahead on 2 and on 3 threads, on 2 again, and on 2 without turns,
    // give the same points bit for bit.
    let runs: Vec<Vec<Vec<[f64; 2]>>> = [(2, true), (3, true), (2, true), (2, false)]
        .into_iter()
        .map(|(threads, turns)| {
            let (mut t, _) = make_tracker(7);
            t.set_threads(threads).unwrap();
            t.set_ahead_turns(turns);
            t.init(&pts0).unwrap();
            (0..n)
                .map(|k| {
                    let next = frames.get(k + 1).map(FrameView::Gray);
                    t.track_view_ahead(FrameView::Gray(&frames[k]), next).points
                })
                .collect()
        })
        .collect();
    assert!(
        runs[1..].iter().all(|r| *r == runs[0]),
        "frames ahead differ with who searched"
    );

    // Promised frame 0 next, given frame 5: its jets are made again.
    let r = ahead.track_view_ahead(
        FrameView::Gray(&frames[n - 1]),
        Some(FrameView::Gray(&frames[0])),
    );
    assert!(r.success);
    let r = ahead.track_view(FrameView::Gray(&frames[5]));
    assert!(!r.ahead, "jets made for another frame were used");
    // Promised, then forgotten.
    ahead.track_view_ahead(
        FrameView::Gray(&frames[4]),
        Some(FrameView::Gray(&frames[5])),
    );
    ahead.forget_ahead();
    assert!(!ahead.track_view(FrameView::Gray(&frames[5])).ahead);
    // Without helpers nothing is made ahead.
    let mut one = make_tracker(7).0;
    one.init(&pts0).unwrap();
    one.track_view_ahead(
        FrameView::Gray(&frames[0]),
        Some(FrameView::Gray(&frames[1])),
    );
    assert!(!one.track_view(FrameView::Gray(&frames[1])).ahead);
}

/// The default model (other people's faces, re-centred on this one) and a copy of
/// it whose σ are a hundred times smaller.
fn default_model_and_a_narrow_copy() -> (
    mimic_tracker::model::ExpressionModel,
    mimic_tracker::model::ExpressionModel,
) {
    let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default/model.npz");
    let file = mimic_formats::ExpressionModel::read(&path, None).unwrap();
    let model = mimic_tracker::convert::expression_model(&file).unwrap();
    let (n, m) = (model.n(), model.m());
    let modes: Vec<Vec<f64>> = model
        .modes_flat()
        .chunks_exact(2 * n)
        .map(|v| v.to_vec())
        .collect();
    assert_eq!(modes.len(), m);
    let narrow = mimic_tracker::model::ExpressionModel::new(
        model.mean().to_vec(),
        modes,
        model.eigenvalues().iter().map(|l| l * 1e-4).collect(),
        model.weights().to_vec(),
    )
    .unwrap();
    (model, narrow)
}

/// The confidence is the shape's too: a face tracked well stays sure with the
/// default model, and the same track with a model in which its expressions lie
/// far beyond the σ it knows (every shape implausible) is found but unsure.
#[test]
fn an_implausible_shape_is_reported_unsure_and_a_plausible_one_is_not() {
    let (model, narrow) = default_model_and_a_narrow_copy();
    let make = |m: mimic_tracker::model::ExpressionModel| {
        let pose0 = sequence(0.0);
        let s68 = face_shape(&pose0);
        let frame0 = render_face(&s68, 256, 256, 11);
        let pts = paper38(&s68);
        let params = TrackerParams::default();
        let gabor = GaborParams::default();
        let (jets, _) = enroll_jets(&gray(&frame0), &pts, &params, &gabor).unwrap();
        let reference = Reference::new(&[(jets, pts.clone())], &params).unwrap();
        let mut t = Tracker::new(reference, Some(m), params, gabor).unwrap();
        t.init(&pts).unwrap();
        t
    };
    let (mut plain, mut narrowed) = (make(model), make(narrow));
    let (mut sure, mut unsure) = (0, 0);
    for k in 0..30 {
        let s68 = face_shape(&sequence(k as f64 * 0.1));
        let frame = gray(&render_face(&s68, 256, 256, 11));
        let a = plain.track(&frame);
        let b = narrowed.track(&frame);
        assert!(a.success && b.success, "frame {k}");
        sure += usize::from(a.confidence >= 0.5);
        unsure += usize::from(b.confidence < 0.5);
    }
    assert_eq!(sure, 30, "plausible shapes called unsure");
    assert!(
        unsure >= 25,
        "{unsure} of 30 implausible shapes called unsure"
    );
}
