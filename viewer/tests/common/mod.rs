//! Self-contained test data: synthetic faces (known points), an enrollment made
//! from one of them, a small paper38 expression model and characters made in code;
//! the fit's networks and the default model are the repository's (assets/default),
//! so nothing here needs ../shared.
#![allow(dead_code)]

use std::path::{Path, PathBuf};

use mimic_formats::{
    Character, Enrollment, EnrollmentView, ExpressionModel, Imitation, ModelRef, Scheme, Sketch,
    Slot, Stroke,
};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, Reference, TrackerParams};
use mimic_tracker::source::{Frame, FrameSource};
use mimic_tracker::synthetic::{face_shape, render_face, FacePose};
use mimic_viewer::app::{Config, Controls, ViewerApp};
use mimic_viewer::cli::Args;
use mimic_viewer::worker::{SourceFactory, Tracking, Worker, WorkerConfig};

/// The repository's embedded defaults: the fit's networks, the default model.
/// (In-process, `mimic_tracker::assets` finds them by itself: the repository the
/// tracker was built from is among the places it looks.)
pub fn repo_assets() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/default")
}

pub const W: u32 = 256;
pub const H: u32 = 224;

pub fn paper38(shape68: &[[f64; 2]]) -> Vec<[f64; 2]> {
    Scheme::paper38()
        .from_ibug68(shape68)
        .expect("paper38 converts from ibug68")
}

/// The pose of frame `k` of the test sequence: a face that moves, opens its mouth and smiles.
pub fn pose_at(k: usize) -> FacePose {
    let t = k as f64 * 0.12;
    FacePose {
        center: [
            128.0 + 12.0 * (t * 0.9).sin(),
            108.0 + 6.0 * (t * 0.7).sin(),
        ],
        eye_distance: 78.0,
        roll: 0.1 * (t * 0.6).sin(),
        // Closed for the first frames, then talking: the front end enrolls
        // only from a neutral face (`AutoParams::view_max_mouth`), and the
        // half-open mouth of the talking frames sits on that line for the fit.
        mouth_open: if k < 6 {
            0.0
        } else {
            0.09 * (0.5 + 0.5 * (t * 1.3).sin())
        },
        smile: 0.03 * (t * 0.8).sin(),
        ..FacePose::default()
    }
}

pub fn face_frame(pose: &FacePose, index: u64) -> Frame {
    let mut f = render_face(&face_shape(pose), W, H, 7);
    f.index = index;
    f.timestamp = index as f64 / 25.0;
    f
}

/// A frame with no face: the synthetic background alone (a flat grey with noise).
pub fn empty_frame(index: u64) -> Frame {
    let mut rgb = vec![0u8; (W * H * 3) as usize];
    let mut s = 12345u32;
    for v in rgb.iter_mut() {
        s = s.wrapping_mul(1103515245).wrapping_add(12345);
        *v = 90 + ((s >> 24) % 40) as u8;
    }
    Frame {
        width: W,
        height: H,
        rgb,
        index,
        timestamp: index as f64 / 25.0,
    }
}

/// Frames from memory.
pub struct VecSource {
    frames: std::vec::IntoIter<Frame>,
    fps: Option<f64>,
}

impl FrameSource for VecSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, mimic_tracker::source::SourceError> {
        Ok(self.frames.next())
    }
    fn fps(&self) -> Option<f64> {
        self.fps
    }
    fn frame_count(&self) -> Option<u64> {
        None
    }
    fn size(&self) -> (u32, u32) {
        (W, H)
    }
}

/// A factory that plays `frames` (again on every restart); `fps` None: as fast as possible.
pub fn factory(frames: Vec<Frame>, fps: Option<f64>) -> SourceFactory {
    Box::new(move || {
        Ok(Box::new(VecSource {
            frames: frames.clone().into_iter(),
            fps,
        }) as Box<dyn FrameSource>)
    })
}

pub fn sequence(n: usize) -> Vec<Frame> {
    (0..n).map(|k| face_frame(&pose_at(k), k as u64)).collect()
}

/// The enrollment of frame 0 of the sequence (as `tracker enroll` makes it).
pub fn enrollment() -> Enrollment {
    let s68 = face_shape(&pose_at(0));
    let frame = face_frame(&pose_at(0), 0);
    let pts = paper38(&s68);
    let params = TrackerParams::default();
    let gabor = GaborParams::default();
    let gray = GrayImage::from_rgb8(W as usize, H as usize, &frame.rgb);
    let (jets, _) = enroll_jets(&gray, &pts, &params, &gabor).unwrap();
    let view = EnrollmentView {
        points: pts,
        jets: jets.iter().map(|j| j.0).collect(),
        image_size: [W, H],
        jet_scale: 1.0,
        source: "synthetic#frame=0".into(),
        person: String::new(),
    };
    let _ = Reference::new(&[(jets, view.points.clone())], &params).unwrap();
    Enrollment::new(Scheme::paper38(), vec![view])
}

/// Centred, unit-RMS-radius, flattened.
fn normalise(pts: &[[f64; 2]]) -> Vec<f64> {
    let n = pts.len() as f64;
    let cx = pts.iter().map(|p| p[0]).sum::<f64>() / n;
    let cy = pts.iter().map(|p| p[1]).sum::<f64>() / n;
    let r = (pts
        .iter()
        .map(|p| (p[0] - cx).powi(2) + (p[1] - cy).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    pts.iter()
        .flat_map(|p| [(p[0] - cx) / r, (p[1] - cy) / r])
        .collect()
}

/// A paper38 model with two modes: mouth opening and smile, each ±3σ at the
/// sequence's extremes.
pub fn model() -> ExpressionModel {
    let base = FacePose {
        center: [0.0, 0.0],
        eye_distance: 1.0,
        ..FacePose::default()
    };
    let mean = normalise(&paper38(&face_shape(&base)));
    let open = normalise(&paper38(&face_shape(&FacePose {
        mouth_open: 0.09,
        ..base
    })));
    let smile = normalise(&paper38(&face_shape(&FacePose {
        smile: 0.03,
        ..base
    })));
    let sub = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x - y).collect::<Vec<f64>>();
    let dot = |a: &[f64], b: &[f64]| a.iter().zip(b).map(|(x, y)| x * y).sum::<f64>();
    let d1 = sub(&open, &mean);
    let n1 = dot(&d1, &d1).sqrt();
    let m1: Vec<f64> = d1.iter().map(|x| x / n1).collect();
    let d2 = sub(&smile, &mean);
    let p = dot(&d2, &m1);
    let d2: Vec<f64> = d2.iter().zip(&m1).map(|(x, y)| x - p * y).collect();
    let n2 = dot(&d2, &d2).sqrt();
    let m2: Vec<f64> = d2.iter().map(|x| x / n2).collect();
    let pairs = |v: &[f64]| {
        v.chunks_exact(2)
            .map(|c| [c[0], c[1]])
            .collect::<Vec<[f64; 2]>>()
    };
    let lambdas = vec![(n1 / 3.0).powi(2), (n2 / 3.0).powi(2)];
    let (l1, l2) = (lambdas[0], lambdas[1]);
    let l = 38;
    ExpressionModel {
        scheme: Scheme::paper38(),
        mean: pairs(&mean),
        eigen_expressions: vec![pairs(&m1), pairs(&m2)],
        eigenvalues: if l1 >= l2 {
            lambdas.clone()
        } else {
            vec![l2, l1]
        },
        eigenvalues_all: {
            let mut v = lambdas.clone();
            v.sort_by(|a, b| b.total_cmp(a));
            v.push(1e-6);
            v
        },
        variance_explained: (l1 + l2) / (l1 + l2 + 1e-6),
        weights: vec![1.0; l],
        sample_count: 3,
        sample_ids: None,
    }
    .sorted()
}

trait Sorted {
    fn sorted(self) -> Self;
}

impl Sorted for ExpressionModel {
    /// Eigenvalues decreasing, modes with them.
    fn sorted(mut self) -> Self {
        if self.eigenvalues.len() == 2 && self.eigenvalues[0] < self.eigenvalues[1] {
            self.eigenvalues.swap(0, 1);
            self.eigen_expressions.swap(0, 1);
        }
        self
    }
}

/// A 2D character over the model's 38 points: the face mean drawn with the
/// scheme's lines, in `colour`, with an imitation model (eq. 11–12) that moves
/// like the face.
pub fn character(model: &ExpressionModel, name: &str, colour: &str) -> Character {
    let scale = 70.0;
    let (cx, cy) = (100.0, 110.0);
    let mean: Vec<[f64; 3]> = model
        .mean
        .iter()
        .map(|p| [cx + scale * p[0], cy + scale * p[1], 0.0])
        .collect();
    let sig: Vec<f64> = model.eigenvalues.iter().map(|l| l.sqrt() * scale).collect();
    let modes: Vec<Vec<[f64; 3]>> = model
        .eigen_expressions
        .iter()
        .map(|m| m.iter().map(|p| [p[0], p[1], 0.0]).collect())
        .collect();
    let shift = |k: usize, s: f64| -> Vec<[f64; 3]> {
        mean.iter()
            .zip(&modes[k])
            .map(|(p, d)| {
                [
                    p[0] + s * 3.0 * sig[k] * d[0],
                    p[1] + s * 3.0 * sig[k] * d[1],
                    0.0,
                ]
            })
            .collect()
    };
    let mut sketches = vec![Sketch {
        slot: Slot::Mean,
        landmarks: mean.clone(),
        background: None,
        edited: None,
    }];
    for k in 0..modes.len() {
        sketches.push(Sketch {
            slot: Slot::Plus(k + 1),
            landmarks: shift(k, 1.0),
            background: None,
            edited: None,
        });
        sketches.push(Sketch {
            slot: Slot::Minus(k + 1),
            landmarks: shift(k, -1.0),
            background: None,
            edited: None,
        });
    }
    let strokes = model
        .scheme
        .lines
        .iter()
        .map(|l| Stroke {
            points: l.points.clone(),
            closed: l.closed,
            width: 3.0,
            color: colour.into(),
            fill: None,
        })
        .collect();
    Character {
        name: name.into(),
        dims: 2,
        canvas: [200.0, 220.0],
        model: ModelRef {
            path: "model.npz".into(),
            m: modes.len(),
            scheme: "paper38".into(),
            eigenvalues: model.eigenvalues.clone(),
        },
        landmarks: model.scheme.points.iter().map(|p| p.name.clone()).collect(),
        strokes,
        sketches,
        mesh: None,
        imitation: Some(Imitation {
            mean,
            modes,
            sigma: sig,
            modes_negative: None,
            sigma_negative: None,
        }),
        correspondence: None,
    }
}

/// Writes model.npz, enrollment.npz, alpha.json (dark) and beta.json (red) into `dir`.
pub fn write_files(dir: &Path) -> (PathBuf, PathBuf, PathBuf, PathBuf) {
    let m = model();
    let mp = dir.join("model.npz");
    m.write(&mp).unwrap();
    let ep = dir.join("enrollment.npz");
    enrollment().write(&ep).unwrap();
    let a = dir.join("alpha.json");
    character(&m, "alpha", "#202020").write(&a).unwrap();
    let b = dir.join("beta.json");
    character(&m, "beta", "#d02020").write(&b).unwrap();
    (ep, mp, a, b)
}

/// The paper's tracker alone for the test enrollment (and model), made as the
/// viewer makes it (`viewer … --enrollment E [--model M] --no-fit`): known to
/// track the synthetic faces, with no network involved.
pub fn tracking(model: Option<&ExpressionModel>) -> Tracking {
    let dir = tempfile::tempdir().unwrap();
    let ep = dir.path().join("enrollment.npz");
    enrollment().write(&ep).unwrap();
    let mp = model.map(|m| {
        let p = dir.path().join("model.npz");
        m.write(&p).unwrap();
        p
    });
    let args = Args {
        enrollment: Some(ep),
        model: mp,
        no_fit: true,
        ..Args::default()
    };
    let setup = mimic_viewer::load_local(&args, "synthetic").unwrap();
    setup.tracking.expect("a tracker from the test enrollment")
}

/// The person-independent front end with the embedded defaults, as plain
/// `viewer INPUT` makes it (no enrollment: fit, learn, verify).
pub fn auto_tracking() -> (Tracking, Option<ExpressionModel>) {
    let setup = mimic_viewer::load_local(&Args::default(), "synthetic").unwrap();
    (
        setup.tracking.expect("a tracker from the defaults"),
        setup.model,
    )
}

/// A local viewer playing `frames` with the test model and `character`,
/// tracked by the test enrollment's jets alone.
pub fn local_app(
    frames: Vec<Frame>,
    character: Option<(PathBuf, Character)>,
    worker: WorkerConfig,
) -> ViewerApp {
    let m = model();
    let t = tracking(Some(&m));
    let w = Worker::spawn(factory(frames, None), Some(t), worker.clone(), None);
    let config = Config {
        model: Some(m),
        character,
        lines: Scheme::paper38().lines,
        controls: Controls {
            paused: worker.paused,
            looping: worker.looping,
            ..Controls::default()
        },
        frame_size: (W, H),
        enrollment: Some(PathBuf::from("enrollment.npz")),
        ..Config::default()
    };
    ViewerApp::local(w, "synthetic", true, config)
}

/// A local viewer playing `frames` as plain `viewer INPUT` does: the
/// person-independent front end, the default model, no character.
pub fn auto_app(frames: Vec<Frame>, worker: WorkerConfig) -> ViewerApp {
    let (t, model) = auto_tracking();
    let lines = t.scheme.lines.clone();
    let w = Worker::spawn(factory(frames, None), Some(t), worker.clone(), None);
    let config = Config {
        model,
        lines,
        controls: Controls {
            paused: worker.paused,
            looping: worker.looping,
            ..Controls::default()
        },
        frame_size: (W, H),
        ..Config::default()
    };
    ViewerApp::local(w, "synthetic", true, config)
}
