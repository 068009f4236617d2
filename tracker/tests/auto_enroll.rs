//! The automatic front end on synthetic faces of two different "people", with the
//! repository's own networks and defaults (no ../shared): it starts from the
//! person-independent fit, enrolls each person from their own frames, and then
//! tracks with that person's jets.

use mimic_formats::Scheme;
use mimic_tracker::auto::{AutoTracker, Mode};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::metrics::{eye_corners, nme};
use mimic_tracker::pipeline::{FrameView, TrackerParams};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};

/// A person: how their face differs from the template, and their skin/background seed.
struct Person {
    seed: u32,
    /// Horizontal stretch of the jaw and cheeks, vertical stretch of the lower face.
    width: f64,
    length: f64,
}

fn shape(person: &Person, pose: &FacePose) -> Vec<[f64; 2]> {
    let mut p = face_shape(&FacePose {
        center: [0.0, 0.0],
        eye_distance: 1.0,
        roll: 0.0,
        ..*pose
    });
    for q in p.iter_mut() {
        q[0] *= if q[1] > 0.2 { person.width } else { 1.0 };
        q[1] = if q[1] > 0.0 {
            q[1] * person.length
        } else {
            q[1]
        };
    }
    let (c, s) = (pose.roll.cos(), pose.roll.sin());
    p.iter()
        .map(|q| {
            [
                pose.center[0] + pose.eye_distance * (c * q[0] - s * q[1]),
                pose.center[1] + pose.eye_distance * (s * q[0] + c * q[1]),
            ]
        })
        .collect()
}

/// Frame k of a person's clip: a slow drift, a nod of roll, talking.
fn pose_at(k: usize) -> FacePose {
    let t = k as f64;
    FacePose {
        center: [
            160.0 + 12.0 * (t / 17.0).sin(),
            120.0 + 6.0 * (t / 23.0).sin(),
        ],
        eye_distance: 80.0 + 4.0 * (t / 31.0).sin(),
        roll: 0.06 * (t / 19.0).sin(),
        mouth_open: if k < 8 {
            0.0
        } else {
            0.06 * (0.5 + 0.5 * (t / 5.0).sin())
        },
        ..FacePose::default()
    }
}

struct Run {
    modes: Vec<Mode>,
    errors: Vec<f64>,
    tracker: AutoTracker,
    /// Per frame: (verified, corrected, confidence) and the answered points.
    decisions: Vec<(bool, bool, f32)>,
    points: Vec<Vec<[f64; 2]>>,
}

fn run(person: &Person, frames: usize) -> Run {
    run_with(person, frames, |_| {})
}

fn run_with(person: &Person, frames: usize, set: impl Fn(&mut AutoTracker)) -> Run {
    let scheme = Scheme::ibug68();
    let finder =
        mimic_tracker::assets::face_finder(None).expect("the fit's files ship in assets/default");
    let mut tracker = AutoTracker::new(
        finder,
        scheme.clone(),
        None,
        TrackerParams::default(),
        GaborParams::default(),
        None,
    )
    .unwrap();
    set(&mut tracker);
    let eyes = eye_corners(&scheme).unwrap();
    let inner: Vec<usize> = (17..68).collect();
    let (mut modes, mut errors, mut decisions, mut points) = (vec![], vec![], vec![], vec![]);
    for k in 0..frames {
        let truth = shape(person, &pose_at(k));
        let f = render_face(&truth, 320, 240, person.seed);
        let r = tracker.track_view(FrameView::Rgb {
            width: 320,
            height: 240,
            data: &f.rgb,
        });
        modes.push(r.mode);
        decisions.push((r.verified, r.corrected, r.frame.confidence));
        points.push(r.frame.points.clone());
        errors.push(if r.frame.success {
            nme(&r.frame.points, &truth, &inner, eyes)
        } else {
            f64::INFINITY
        });
    }
    Run {
        modes,
        errors,
        tracker,
        decisions,
        points,
    }
}

#[test]
fn automatic_enrollment_switches_from_the_fit_to_each_persons_own_jets() {
    let a = Person {
        seed: 3,
        width: 1.0,
        length: 1.0,
    };
    let b = Person {
        seed: 11,
        width: 1.12,
        length: 0.9,
    };
    let ra = run(&a, 60);
    let rb = run(&b, 60);
    for (name, r) in [("A", &ra), ("B", &rb)] {
        // Unknown at first: the first frame is the fit's.
        assert_eq!(
            r.modes[0],
            Mode::Fitted,
            "person {name}: the first frame comes from the person-independent fit"
        );
        // Then enrolled from its own frames, and the jets take over.
        let views = r.tracker.views();
        assert!(!views.is_empty(), "person {name}: no view learnt");
        assert!(views.len() <= r.tracker.auto.max_views);
        let tracked = r.modes.iter().filter(|m| **m == Mode::Tracked).count();
        assert!(
            tracked >= 40,
            "person {name}: only {tracked} of 60 frames tracked by the jets"
        );
        let first_tracked = r.modes.iter().position(|m| *m == Mode::Tracked).unwrap();
        assert!(
            first_tracked <= 10,
            "person {name}: the jets took over only at frame {first_tracked}"
        );
        // Accurate against the known points, on the jets' frames too.
        let jets_err: Vec<f64> = r
            .modes
            .iter()
            .zip(&r.errors)
            .filter(|(m, _)| **m == Mode::Tracked)
            .map(|(_, e)| *e)
            .collect();
        let mean = jets_err.iter().sum::<f64>() / jets_err.len() as f64;
        assert!(
            mean < 0.06,
            "person {name}: mean NME of the jets' frames {mean:.4}"
        );
        assert!(
            r.errors.iter().all(|e| e.is_finite()),
            "person {name}: a frame was lost"
        );
    }
    // Each run enrolled its own person: the views' shapes differ as the people do.
    let wa = |r: &Run| {
        let v = &r.tracker.views()[0].points;
        (v[12][0] - v[4][0]) / (v[45][0] - v[36][0])
    };
    let (ja, jb) = (wa(&ra), wa(&rb));
    // (Truth: 1.42 vs 1.59; the fit, pulled towards average faces, sees part of it.)
    assert!(
        jb > ja * 1.03,
        "B's face is wider than A's (jaw / eye width {ja:.3} vs {jb:.3}), so its enrolled shape must be"
    );
    // And the tracker of B holds B's jets, not A's: B's first view matches its own frame better.
    let (sa, sb) = (&ra.tracker.views()[0].jets, &rb.tracker.views()[0].jets);
    let mean_sim: f64 = sa
        .iter()
        .zip(sb)
        .map(|(x, y)| x.normalized().dot(&y.normalized()) as f64)
        .sum::<f64>()
        / sa.len() as f64;
    assert!(
        mean_sim < 0.95,
        "the two people's enrolled jets are nearly the same (mean similarity {mean_sim:.3})"
    );
}

#[test]
fn no_face_is_reported_lost_not_found() {
    let finder = mimic_tracker::assets::face_finder(None).unwrap();
    let mut tracker = AutoTracker::new(
        finder,
        Scheme::ibug68(),
        None,
        TrackerParams::default(),
        GaborParams::default(),
        None,
    )
    .unwrap();
    // A textured background without a face.
    let f = render_face(&[[-1000.0, -1000.0]; 68], 320, 240, 5);
    for _ in 0..3 {
        let r = tracker.track_view(FrameView::Rgb {
            width: 320,
            height: 240,
            data: &f.rgb,
        });
        assert_eq!(r.mode, Mode::Lost);
        assert!(!r.frame.success && r.frame.confidence < 0.5);
    }
    assert!(tracker.views().is_empty());
}

#[test]
fn the_offset_to_the_fit_moves_only_the_answer_of_unchecked_frames() {
    let a = Person {
        seed: 3,
        width: 1.0,
        length: 1.0,
    };
    let off = run_with(&a, 60, |t| t.auto.offset_rate = 0.0);
    let on = run_with(&a, 60, |t| t.auto.offset_rate = 0.5);
    // Every decision is the jets' own: the same modes, checks, corrections and
    // confidences with and without the offset.
    assert_eq!(off.modes, on.modes);
    assert_eq!(off.decisions, on.decisions);
    // The frames the fit checked answer the same; the unchecked jets frames move.
    let mut moved = 0;
    for k in 0..60 {
        let d = off.points[k]
            .iter()
            .zip(&on.points[k])
            .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
            .fold(0.0, f64::max);
        let checked = off.decisions[k].0 || off.modes[k] != Mode::Tracked;
        if checked {
            assert!(
                d < 1e-9,
                "frame {k}: checked by the fit, yet moved {d:.3} px"
            );
        } else if d > 1e-3 {
            moved += 1;
        }
    }
    assert!(moved > 0, "the offset moved no unchecked frame's answer");
}
