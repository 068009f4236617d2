//! Sample values of every format, shared by the integration tests.
#![allow(dead_code)]

use mimic_formats::character::{
    Character, Correspondence, Imitation, ModelRef, Sketch, Slot, Stroke,
};
use mimic_formats::track::{Pose, Track, TrackHeader, TrackRow};
use mimic_formats::*;
use num_complex::Complex32;

pub fn shape(n: usize, seed: f64) -> Vec<[f64; 2]> {
    (0..n)
        .map(|i| {
            [
                100.0 + i as f64 * 3.25 + seed,
                200.0 - i as f64 * 1.5 + seed * 0.5,
            ]
        })
        .collect()
}

pub fn points() -> Points {
    let mut p = Points::new(Scheme::paper38(), shape(38, 0.0));
    p.points[5] = None;
    p.image = Some(ImageRef {
        path: "me.png".into(),
        width: 640,
        height: 480,
    });
    p
}

pub fn enrollment() -> Enrollment {
    let sc = Scheme::paper38();
    let views = (0..2)
        .map(|v| EnrollmentView {
            jets: (0..38)
                .map(|p| {
                    let mut j = [Complex32::new(0.0, 0.0); 24];
                    for (k, c) in j.iter_mut().enumerate() {
                        *c = Complex32::new((v + p + k) as f32 * 0.5 + 1.0, (k as f32) * -0.25);
                    }
                    j
                })
                .collect(),
            points: shape(38, v as f64),
            image_size: [640, 480],
            jet_scale: 1.0 + v as f64,
            source: if v == 0 {
                "a.png".into()
            } else {
                "franck.webm#frame=12".into()
            },
            person: if v == 0 {
                "franck".into()
            } else {
                String::new()
            },
        })
        .collect();
    Enrollment::new(sc, views)
}

pub fn samples() -> SampleSet {
    SampleSet {
        scheme: Scheme::paper38(),
        samples: vec![
            Sample {
                id: "franck#0".into(),
                source: SampleSource::Video {
                    path: "franck.webm".into(),
                    frame: 0,
                },
                person: "franck".into(),
                status: SampleStatus::Accepted,
                points: shape(38, 0.0),
                note: None,
            },
            Sample {
                id: "me".into(),
                source: SampleSource::Image {
                    path: "/abs/me.png".into(),
                },
                person: String::new(),
                status: SampleStatus::Corrected,
                points: shape(38, 2.0),
                note: Some("moved the chin".into()),
            },
            Sample {
                id: "franck#9".into(),
                source: SampleSource::Video {
                    path: "franck.webm".into(),
                    frame: 9,
                },
                person: "franck".into(),
                status: SampleStatus::Rejected,
                points: shape(38, 1.0),
                note: None,
            },
        ],
    }
}

pub fn model() -> ExpressionModel {
    let n = 38;
    let m = 3;
    let eigen_expressions = (0..m)
        .map(|i| {
            let mut e = vec![[0.0; 2]; n];
            // Orthonormal: each mode moves two points, disjoint from the others.
            e[2 * i] = [0.6, 0.0];
            e[2 * i + 1] = [0.0, 0.8];
            e
        })
        .collect();
    let eigenvalues = vec![4.0, 2.0, 1.0];
    let eigenvalues_all = vec![4.0, 2.0, 1.0, 0.5, 0.5];
    ExpressionModel {
        scheme: Scheme::paper38(),
        mean: shape(n, 0.0)
            .iter()
            .map(|p| [p[0] / 100.0, p[1] / 100.0])
            .collect(),
        eigen_expressions,
        variance_explained: 7.0 / 8.0,
        eigenvalues,
        eigenvalues_all,
        weights: vec![1.0; n],
        sample_count: 12,
        sample_ids: Some((0..12).map(|i| format!("s#{i}")).collect()),
    }
}

/// iBUG-68 from a 468-vertex mesh, K = 4 (rows summing to exactly 1).
pub fn landmark_map() -> LandmarkMap {
    let n = 68;
    LandmarkMap {
        scheme: Scheme::ibug68(),
        source: "mediapipe.face_mesh.468".into(),
        source_points: 468,
        indices: (0..n)
            .map(|j| (0..4).map(|k| (7 * j + 3 * k) % 468).collect())
            .collect(),
        weights: (0..n)
            .map(|j| {
                if j % 2 == 0 {
                    vec![0.5, 0.25, 0.125, 0.125]
                } else {
                    vec![1.25, -0.5, 0.25, 0.0]
                }
            })
            .collect(),
        sample_count: 3,
        sample_ids: Some(vec!["a#0".into(), "a#9".into(), "b".into()]),
        mean_points: None,
        refine: None,
    }
}

/// The same map with an appearance refinement (patch 4, cell 4: 2×2 cells of 3
/// bins; values exact in float32).
pub fn landmark_map_refined() -> LandmarkMap {
    let n = 68;
    let d = n * 2 * 2 * 3;
    LandmarkMap {
        mean_points: Some((0..n).map(|j| [j as f64, 0.5 * j as f64]).collect()),
        refine: Some(mimic_formats::Refinement {
            patch: 4,
            cell: 4,
            bins: 3,
            feature_mean: (0..d).map(|i| (i % 7) as f64 * 0.125).collect(),
            weights: (0..d * 2 * n).map(|i| (i % 5) as f64 - 2.0).collect(),
            bias: (0..2 * n).map(|i| 0.1 * i as f64).collect(),
        }),
        ..landmark_map()
    }
}

fn unit_mode(l: usize, k: usize, d: usize) -> Vec<[f64; 3]> {
    let mut v = vec![[0.0; 3]; l];
    v[k % l][k % d] = 1.0;
    v
}

pub fn character2d() -> Character {
    let l = 5;
    let m = 2;
    let lm = |s: f64| -> Vec<[f64; 3]> {
        (0..l)
            .map(|i| [10.0 * i as f64 + s, 20.0 + s, 0.0])
            .collect()
    };
    Character {
        name: "cat".into(),
        dims: 2,
        canvas: [400.0, 300.0],
        model: ModelRef {
            path: "../model.npz".into(),
            m,
            scheme: "paper38".into(),
            eigenvalues: vec![4.0, 2.0],
        },
        landmarks: (0..l).map(|i| format!("lm{i}")).collect(),
        strokes: vec![
            Stroke {
                points: vec![0, 1, 2],
                closed: false,
                width: 2.5,
                color: "#112233".into(),
                fill: None,
            },
            Stroke {
                points: vec![2, 3, 4],
                closed: true,
                width: 1.0,
                color: "#aabbccdd".into(),
                fill: Some("#ffffff".into()),
            },
        ],
        sketches: Slot::all(m)
            .into_iter()
            .enumerate()
            .map(|(i, slot)| Sketch {
                slot,
                landmarks: lm(i as f64),
                background: if i == 0 { Some("bg.png".into()) } else { None },
                // All three states of the flag, so the round trip covers each.
                edited: [None, Some(true), Some(false)][i % 3],
            })
            .collect(),
        mesh: None,
        imitation: Some(Imitation {
            mean: lm(0.0),
            modes: (0..m).map(|k| unit_mode(l, k, 2)).collect(),
            sigma: vec![1.5, 0.0],
            modes_negative: None,
            sigma_negative: None,
        }),
        correspondence: Some(Correspondence {
            pairs: vec![
                ("lm0".into(), "left_eye_outer".into()),
                ("lm3".into(), "mouth_left".into()),
            ],
        }),
    }
}

pub fn character3d() -> Character {
    let mut c = character2d();
    c.dims = 3;
    c.name = "head".into();
    for s in &mut c.sketches {
        for (i, p) in s.landmarks.iter_mut().enumerate() {
            p[2] = i as f64 * 0.5;
        }
    }
    c.mesh = Some(vec![[0, 1, 2], [2, 3, 4]]);
    let l = c.landmarks.len();
    c.imitation = Some(Imitation {
        mean: c.sketches[0].landmarks.clone(),
        modes: (0..2).map(|k| unit_mode(l, k + 1, 3)).collect(),
        sigma: vec![1.0, 2.0],
        modes_negative: Some((0..2).map(|k| unit_mode(l, k + 2, 3)).collect()),
        sigma_negative: Some(vec![0.5, 0.25]),
    });
    c
}

pub fn track() -> Track {
    let n = 38;
    let m = 2;
    let header = TrackHeader {
        scheme: "paper38".into(),
        n,
        m,
        model: Some("my model.npz".into()),
        source: Some("franck.webm".into()),
        e_origin: Some("enrolled".into()),
    };
    let row = |f: u64, s: f64| TrackRow {
        frame: f,
        timestamp: f as f64 / 25.0,
        confidence: 0.93,
        success: true,
        points: shape(n, s),
        expression: vec![0.1 * s, -0.2],
        pose: Some(Pose {
            x: 160.0,
            y: 120.0,
            scale: 80.5,
            roll: -0.05,
        }),
        point_confidence: Some((0..n).map(|i| i as f64 / n as f64).collect()),
    };
    Track {
        header,
        has_pose: true,
        has_point_confidence: true,
        rows: vec![
            row(0, 0.0),
            row(1, 1.0),
            TrackRow::lost(2, 0.08, 0.0, n, m),
            row(4, 2.0),
        ],
    }
}

pub fn packet() -> Packet {
    Packet {
        success: true,
        pose_valid: true,
        sequence: 7,
        timestamp: 1.25,
        confidence: 0.75,
        pose: [160.0, 120.0, 80.0, -0.1],
        points: shape(38, 0.0)
            .iter()
            .map(|p| [p[0] as f32, p[1] as f32])
            .collect(),
        expression: (0..10).map(|i| i as f32 * 0.1).collect(),
        point_confidence: (0..38).map(|i| (i * 6) as u8).collect(),
    }
}

pub fn ref68() -> Ref68 {
    Ref68 {
        frames: vec![
            Ref68Frame {
                frame: 0,
                found: true,
                points: shape(68, 0.0),
            },
            Ref68Frame {
                frame: 1,
                found: false,
                points: vec![[f64::NAN; 2]; 68],
            },
            Ref68Frame {
                frame: 2,
                found: true,
                points: shape(68, 1.5),
            },
        ],
    }
}

/// Asserts `r` is an error that names `field` (a substring of the field path).
#[track_caller]
pub fn assert_field<T: std::fmt::Debug>(r: mimic_formats::Result<T>, field: &str) -> FormatError {
    assert_field_in("", r, field)
}

/// `assert_field`, its failure message starting with `case`.
#[track_caller]
fn assert_field_in<T: std::fmt::Debug>(
    case: &str,
    r: mimic_formats::Result<T>,
    field: &str,
) -> FormatError {
    match r {
        Ok(v) => panic!("{case}expected an error naming '{field}', got Ok({v:?})"),
        Err(e) => {
            assert!(
                e.field.contains(field),
                "{case}error should name field '{field}': {e}"
            );
            e
        }
    }
}

/// Asserts, for each `(member, with, field)`, that `read` of the NPZ `good`
/// with `member` replaced by the bytes `with` is an error naming `field`; a
/// failure says which case it was.
#[track_caller]
pub fn assert_members_refused<T: std::fmt::Debug>(
    read: impl Fn(&[u8]) -> mimic_formats::Result<T>,
    good: &[u8],
    cases: Vec<(&str, Vec<u8>, &str)>,
) {
    for (i, (member, with, field)) in cases.into_iter().enumerate() {
        let case = format!("case {i} ({member} replaced): ");
        assert_field_in(&case, read(&npz_replace(good, member, Some(with))), field);
    }
}

/// Encodes an NPY 1.0 array by hand (for building broken NPZ files).
pub fn npy(descr: &str, shape: &[usize], data: &[u8]) -> Vec<u8> {
    // As numpy prints shapes: `()`, `(5,)`, `(3, 2)`.
    let dims: Vec<String> = shape.iter().map(usize::to_string).collect();
    let shape_s = match shape {
        [_] => format!("({},)", dims[0]),
        _ => format!("({})", dims.join(", ")),
    };
    let mut h = format!("{{'descr': '{descr}', 'fortran_order': False, 'shape': {shape_s}, }}");
    while (10 + h.len() + 1) % 64 != 0 {
        h.push(' ');
    }
    h.push('\n');
    let mut out = b"\x93NUMPY\x01\x00".to_vec();
    out.extend_from_slice(&(h.len() as u16).to_le_bytes());
    out.extend_from_slice(h.as_bytes());
    out.extend_from_slice(data);
    out
}

pub fn npy_f64(shape: &[usize], v: &[f64]) -> Vec<u8> {
    npy(
        "<f8",
        shape,
        &v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>(),
    )
}

pub fn npy_i64(shape: &[usize], v: &[i64]) -> Vec<u8> {
    npy(
        "<i8",
        shape,
        &v.iter().flat_map(|x| x.to_le_bytes()).collect::<Vec<_>>(),
    )
}

pub fn npy_str(s: &str) -> Vec<u8> {
    let n = s.chars().count().max(1);
    let mut d: Vec<u8> = s.chars().flat_map(|c| (c as u32).to_le_bytes()).collect();
    d.resize(n * 4, 0);
    npy(&format!("<U{n}"), &[], &d)
}

/// The members of an NPZ, as (name without .npy, bytes).
pub fn npz_members(bytes: &[u8]) -> Vec<(String, Vec<u8>)> {
    use std::io::Read;
    let mut z = zip::ZipArchive::new(std::io::Cursor::new(bytes)).unwrap();
    (0..z.len())
        .map(|i| {
            let mut f = z.by_index(i).unwrap();
            let mut d = Vec::new();
            f.read_to_end(&mut d).unwrap();
            (f.name().trim_end_matches(".npy").to_string(), d)
        })
        .collect()
}

pub fn npz_build(members: &[(String, Vec<u8>)], compressed: bool) -> Vec<u8> {
    use std::io::Write;
    let mut w = zip::ZipWriter::new(std::io::Cursor::new(Vec::new()));
    let method = if compressed {
        zip::CompressionMethod::Deflated
    } else {
        zip::CompressionMethod::Stored
    };
    let o = zip::write::FileOptions::default().compression_method(method);
    for (n, d) in members {
        w.start_file(format!("{n}.npy"), o).unwrap();
        w.write_all(d).unwrap();
    }
    w.finish().unwrap().into_inner()
}

/// A copy of an NPZ with member `name` replaced (or removed with `None`).
pub fn npz_replace(bytes: &[u8], name: &str, with: Option<Vec<u8>>) -> Vec<u8> {
    let mut m: Vec<(String, Vec<u8>)> = npz_members(bytes)
        .into_iter()
        .filter(|(n, _)| n != name)
        .collect();
    if let Some(w) = with {
        m.push((name.to_string(), w));
    }
    npz_build(&m, false)
}
