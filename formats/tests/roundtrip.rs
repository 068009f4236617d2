//! Round trips of every format and the errors each reader gives (SPEC.md).

mod common;

use common::*;
use mimic_formats::any::{same_content, AnyFile};
use mimic_formats::*;

fn tmp() -> tempfile::TempDir {
    tempfile::tempdir().unwrap()
}

fn same(a: AnyFile, b: AnyFile) {
    if let Some(d) = same_content(&a, &b) {
        panic!("round trip changed content: {d}");
    }
}

#[test]
fn builtin_schemes_are_valid() {
    let p = Scheme::paper38();
    assert_eq!(p.len(), 38);
    assert_eq!(p.name, "paper38");
    let i = Scheme::ibug68();
    assert_eq!(i.len(), 68);
    assert!(p.is_builtin() && i.is_builtin());
    assert!(Scheme::builtin("nope").is_none());
    assert_eq!(Scheme::from_name_or_path("ibug68").unwrap(), i);
    assert!(!p.edges().is_empty());
    p.validate().unwrap();
    i.validate().unwrap();
}

#[test]
fn ibug68_to_paper38_takes_centroids() {
    let sh: Vec<[f64; 2]> = (0..68).map(|i| [i as f64, 2.0 * i as f64]).collect();
    let p = Scheme::paper38();
    let c = p.from_ibug68(&sh).unwrap();
    assert_eq!(c.len(), 38);
    let upper = p.index_of("eye_r_upper").unwrap();
    assert_eq!(c[upper], [37.5, 75.0]);
    let pupil = p.index_of("pupil_r").unwrap();
    assert_eq!(c[pupil], [38.5, 77.0]);
    assert_eq!(Scheme::ibug68().from_ibug68(&sh).unwrap(), sh);
    // A point without correspondence cannot be converted into, and is named.
    let mut s = p.clone();
    s.points[3].ibug68 = None;
    let e = assert_field(s.from_ibug68(&sh), "points[3].ibug68");
    assert!(e.found.contains("chin"), "{e}");
}

#[test]
fn scheme_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("s.json");
    let mut s = Scheme::paper38();
    s.name = "mine".into();
    s.write(&f).unwrap();
    assert_eq!(Scheme::read(&f).unwrap(), s);
    assert_eq!(Scheme::from_name_or_path(f.to_str().unwrap()).unwrap(), s);
    let text = String::from_utf8(s.to_bytes()).unwrap();
    let bad = |from: &str, to: &str| text.replacen(from, to, 1).into_bytes();
    let e = assert_field(
        Scheme::from_bytes(&bad("\"mimic.scheme\"", "\"mimic.points\""), "s.json"),
        "format",
    );
    assert!(
        e.to_string()
            .starts_with("s.json: field 'format': expected"),
        "{e}"
    );
    assert_field(
        Scheme::from_bytes(&bad("\"version\": 1", "\"version\": 2"), "s.json"),
        "version",
    );
    assert_field(
        Scheme::from_bytes(&bad("\"contour_r2\"", "\"contour_r1\""), "s.json"),
        "points[1].name",
    );
    assert_field(
        Scheme::from_bytes(
            &bad("\"group\": \"brows\"", "\"group\": \"hair\""),
            "s.json",
        ),
        "points[7].group",
    );
    let mut t = s.clone();
    t.points[0].ibug68 = Some(vec![68]);
    assert_field(
        Scheme::from_bytes(&t.to_bytes(), "s.json"),
        "points[0].ibug68[0]",
    );
    let mut t = s.clone();
    t.lines[0].points.push(38);
    assert_field(
        Scheme::from_bytes(&t.to_bytes(), "s.json"),
        "lines[0].points[7]",
    );
    let mut t = s.clone();
    t.lines[0].points.truncate(1);
    assert_field(
        Scheme::from_bytes(&t.to_bytes(), "s.json"),
        "lines[0].points",
    );
    let mut t = s.clone();
    t.mirror.push([0, 1]);
    assert_field(Scheme::from_bytes(&t.to_bytes(), "s.json"), "mirror[15]");
    let mut t = s.clone();
    t.name = "Bad Name".into();
    assert_field(Scheme::from_bytes(&t.to_bytes(), "s.json"), "name");
    assert_field(
        Scheme::from_bytes(&text.as_bytes()[..100], "s.json"),
        "(file)",
    );
    assert_field(Scheme::from_name_or_path("nosuchscheme"), "scheme");
}

#[test]
fn points_round_trip_json_pts_ljson() {
    let d = tmp();
    let p = points();
    let f = d.path().join("p.json");
    p.write(&f).unwrap();
    assert_eq!(Points::read(&f, Some(&Scheme::paper38())).unwrap(), p);
    // Unplaced points cannot go into .pts …
    assert_field(p.write_pts(d.path().join("p.pts")), "points[5]");
    // … but can into .ljson.
    let lj = d.path().join("p.ljson");
    p.write_ljson(&lj).unwrap();
    let back = Points::read_ljson(&lj, Some(&Scheme::paper38())).unwrap();
    assert_eq!(back.points, p.points);
    let full = Points::new(Scheme::paper38(), shape(38, 0.0));
    let pts = d.path().join("p.pts");
    full.write_any(&pts).unwrap();
    let text = std::fs::read_to_string(&pts).unwrap();
    assert!(
        text.starts_with("version: 1\nn_points: 38\n{\n101 201\n"),
        "{text}"
    );
    let back = Points::read_any(&pts, None).unwrap();
    assert_eq!(back, full);
    // ljson stores [y, x].
    let v: serde_json::Value = serde_json::from_slice(&full.to_ljson_bytes()).unwrap();
    assert_eq!(
        v["landmarks"]["points"][0],
        serde_json::json!([200.0, 100.0])
    );
    assert_eq!(v["labels"][0]["label"], "contour");
    assert!(!v["landmarks"]["connectivity"]
        .as_array()
        .unwrap()
        .is_empty());
}

#[test]
fn pts_68_converts_crlf_and_1_0_header() {
    let mut s = String::from("version: 1.0\r\nn_points: 68\r\n{\r\n");
    for i in 0..68 {
        s.push_str(&format!("{} {}\r\n", i + 1, 2 * i + 1));
    }
    s.push_str("}\r\n");
    let p = Points::pts_from_bytes(s.as_bytes(), "f.pts", Some(&Scheme::paper38())).unwrap();
    assert_eq!(p.points.len(), 38);
    let upper = Scheme::paper38().index_of("eye_r_upper").unwrap();
    assert_eq!(p.points[upper], Some([37.5, 75.0]));
    let p = Points::pts_from_bytes(s.as_bytes(), "f.pts", None).unwrap();
    assert_eq!(p.scheme.name, "ibug68");
    assert_eq!(p.points[0], Some([0.0, 0.0]));
    // Errors.
    assert_field(
        Points::pts_from_bytes(b"version: 2\nn_points: 1\n{\n1 1\n}\n", "f.pts", None),
        "version",
    );
    assert_field(
        Points::pts_from_bytes(&s.as_bytes()[..200], "f.pts", None),
        "points[",
    );
    let bad = s.replace("5 9\r\n", "5 nan\r\n");
    assert_field(
        Points::pts_from_bytes(bad.as_bytes(), "f.pts", None),
        "points[4]",
    );
    let five = "version: 1\nn_points: 5\n{\n1 1\n2 2\n3 3\n4 4\n5 5\n}\n";
    assert_field(
        Points::pts_from_bytes(five.as_bytes(), "f.pts", Some(&Scheme::paper38())),
        "points",
    );
}

#[test]
fn points_errors() {
    let p = points();
    let text = String::from_utf8(p.to_bytes()).unwrap();
    let r = |t: &str| Points::from_bytes(t.as_bytes(), "p.json", None);
    assert_field(
        r(&text.replacen("mimic.points", "mimic.samples", 1)),
        "format",
    );
    assert_field(
        r(&text.replacen("\"version\": 1", "\"version\": 3", 1)),
        "version",
    );
    assert_field(r(&text.replacen("100.0", "NaN", 1)), "points[0][0]");
    assert_field(
        r(&text.replacen("\"width\": 640", "\"width\": 0", 1)),
        "image.width",
    );
    assert_field(r(&text.replacen("\"paper38\"", "\"ibug68\"", 1)), "points");
    assert_field(r(&text.replacen("\"paper38\"", "\"nope\"", 1)), "scheme");
    let e = assert_field(
        Points::from_bytes(text.as_bytes(), "p.json", Some(&Scheme::ibug68())),
        "scheme",
    );
    assert!(e.to_string().contains("ibug68"), "{e}");
    let mut q = p.clone();
    q.points[2] = Some([f64::NAN, 1.0]);
    assert_field(q.write(tmp().path().join("q.json")), "points[2]");
    // An embedded scheme is read and written whole.
    let mut s = Scheme::paper38();
    s.name = "custom".into();
    let c = Points::new(s.clone(), shape(38, 0.0));
    let back = Points::from_bytes(&c.to_bytes(), "c.json", Some(&s)).unwrap();
    assert_eq!(back.scheme, s);
}

#[test]
fn enrollment_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("e.npz");
    let e = enrollment();
    e.write(&f).unwrap();
    let back = Enrollment::read(&f, Some(&Scheme::paper38())).unwrap();
    assert_eq!(back, e);
    let good = std::fs::read(&f).unwrap();
    let r = |b: &[u8]| Enrollment::from_bytes(b, "e.npz", None);
    assert_field(r(&good[..good.len() / 2]), "(file)");
    assert_field(r(b"not a zip"), "(file)");
    assert_field(r(&npz_replace(&good, "jet_scale", None)), "jet_scale");
    assert_members_refused(
        r,
        &good,
        vec![
            ("version", npy_i64(&[], &[2]), "version"),
            ("format", npy_str("mimic.expression_model"), "format"),
            ("jet_scale", npy_f64(&[3], &[1.0, 1.0, 1.0]), "jet_scale"),
            ("jet_scale", npy_f64(&[2], &[1.0, 0.0]), "jet_scale[1]"),
            ("jet_scale", npy_f64(&[2], &[1.0, f64::NAN]), "jet_scale[1]"),
            ("gabor_sigma", npy_i64(&[], &[6]), "gabor_sigma"),
            (
                "image_size",
                npy_i64(&[2, 2], &[640, 0, 1, 1]),
                "image_size[0][1]",
            ),
            ("scheme", npy_str("ibug68"), "scheme"),
        ],
    );
    // Corrupt member bytes.
    let mut members = npz_members(&good);
    for (n, b) in &mut members {
        if n == "points" {
            b.truncate(b.len() - 8);
        }
    }
    assert_field(r(&npz_build(&members, false)), "points");
    let mut z = e.clone();
    z.views[1].jets[3] = [num_complex::Complex32::new(0.0, 0.0); 24];
    assert_field(z.write(d.path().join("z.npz")), "jets[1][3]");
    let e2 = assert_field(Enrollment::read(&f, Some(&Scheme::ibug68())), "scheme");
    assert!(e2.path.ends_with("e.npz"));
    // Compressed archives read the same.
    let comp = npz_build(&npz_members(&good), true);
    assert_eq!(r(&comp).unwrap(), e);
}

#[test]
fn model_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("m.npz");
    let m = model();
    m.write(&f).unwrap();
    assert_eq!(
        ExpressionModel::read(&f, Some(&Scheme::paper38())).unwrap(),
        m
    );
    let good = std::fs::read(&f).unwrap();
    let r = |b: &[u8]| ExpressionModel::from_bytes(b, "m.npz", None);
    let e = assert_field(
        r(&npz_replace(
            &good,
            "eigenvalues",
            Some(npy_f64(&[2], &[4.0, 2.0])),
        )),
        "eigenvalues",
    );
    assert_eq!(
        e.to_string(),
        "m.npz: field 'eigenvalues': expected shape (3,), found (2,)"
    );
    assert_members_refused(
        r,
        &good,
        vec![
            (
                "eigenvalues",
                npy_f64(&[3], &[4.0, 5.0, 1.0]),
                "eigenvalues[1]",
            ),
            ("m", npy_i64(&[], &[2]), "m"),
            (
                "variance_explained",
                npy_f64(&[], &[0.5]),
                "variance_explained",
            ),
            ("weights", npy_f64(&[38], &[0.0; 38]), "weights"),
            ("sample_count", npy_i64(&[], &[1]), "sample_count"),
            ("sample_count", npy_i64(&[], &[5]), "sample_ids"),
        ],
    );
    let without_ids = r(&npz_replace(&good, "sample_ids", None)).unwrap();
    assert!(without_ids.sample_ids.is_none());
    let mut bad = m.clone();
    bad.eigen_expressions[1] = bad.eigen_expressions[0].clone(); // not orthogonal to mode 0
    assert_field(bad.write(d.path().join("b.npz")), "eigen_expressions[1]");
    let mut bad = m.clone();
    bad.eigen_expressions[0][0] = [1.0, 0.0];
    assert_field(bad.write(d.path().join("b.npz")), "eigen_expressions[0]");
    let mut bad = m.clone();
    bad.mean[3][1] = f64::INFINITY;
    assert_field(bad.write(d.path().join("b.npz")), "mean[3][1]");
    let mut bad = m.clone();
    bad.eigenvalues_all[1] = 2.5;
    assert_field(bad.write(d.path().join("b.npz")), "eigenvalues_all[1]");
    assert_field(
        ExpressionModel::read(d.path().join("missing.npz"), None),
        "(file)",
    );
}

#[test]
fn landmark_map_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("map.npz");
    let lm = landmark_map();
    lm.write(&f).unwrap();
    assert_eq!(LandmarkMap::read(&f, Some(&Scheme::ibug68())).unwrap(), lm);
    assert_eq!(lm.k(), 4);
    let good = std::fs::read(&f).unwrap();
    let r = |b: &[u8]| LandmarkMap::from_bytes(b, "map.npz", None);
    assert_field(r(&good[..good.len() / 2]), "(file)");
    assert_field(LandmarkMap::read(&f, Some(&Scheme::paper38())), "scheme");
    assert_members_refused(
        r,
        &good,
        vec![
            ("version", npy_i64(&[], &[2]), "version"),
            ("format", npy_str("mimic.expression_model"), "format"),
            ("source", npy_str(""), "source"),
            ("source_points", npy_i64(&[], &[0]), "source_points"),
            ("sample_count", npy_i64(&[], &[-1]), "sample_count"),
            ("sample_count", npy_i64(&[], &[5]), "sample_ids"),
            ("weights", npy_f64(&[68, 3], &[1.0 / 3.0; 204]), "weights"),
            ("indices", npy_i64(&[68, 0], &[]), "indices"),
            ("indices", npy_f64(&[68, 4], &[0.0; 272]), "indices"),
        ],
    );
    let without_ids = r(&npz_replace(&good, "sample_ids", None)).unwrap();
    assert!(without_ids.sample_ids.is_none());
    // An index past the source's vertices, or negative, is named with its place.
    let e = assert_field(
        r(&npz_replace(
            &good,
            "source_points",
            Some(npy_i64(&[], &[200])),
        )),
        "indices[",
    );
    assert_eq!(e.expected, "a vertex index in 0..199");
    let mut bad = lm.clone();
    bad.indices[3][2] = 468;
    let e = assert_field(bad.write(d.path().join("b.npz")), "indices[3][2]");
    assert_eq!(
        e.to_string(),
        format!(
            "{}: field 'indices[3][2]': expected a vertex index in 0..467, found 468",
            d.path().join("b.npz").display()
        )
    );
    let mut ix: Vec<i64> = lm.indices.iter().flatten().map(|&i| i as i64).collect();
    ix[1] = -1;
    assert_field(
        r(&npz_replace(&good, "indices", Some(npy_i64(&[68, 4], &ix)))),
        "indices[0][1]",
    );
    // A row whose weights do not sum to 1 is named.
    let mut bad = lm.clone();
    bad.weights[5][0] += 1e-3;
    let e = assert_field(bad.write(d.path().join("b.npz")), "weights[5]");
    assert_eq!(e.expected, "weights summing to 1");
    let mut bad = lm.clone();
    bad.weights[7][1] = f64::NAN;
    assert_field(bad.write(d.path().join("b.npz")), "weights[7][1]");
    // Within 1e-6 is fine; repeated indices in a row are allowed.
    let mut ok = lm.clone();
    ok.weights[5][0] += 5e-7;
    ok.indices[5] = vec![9, 9, 9, 2];
    ok.write(d.path().join("ok.npz")).unwrap();
    // Ragged rows cannot be written, and no file is left.
    let mut bad = lm.clone();
    bad.weights[2].pop();
    assert_field(bad.write(d.path().join("r.npz")), "weights[2]");
    assert!(!d.path().join("r.npz").exists());
    let mut bad = lm.clone();
    bad.indices.pop();
    bad.weights.pop();
    assert_field(bad.write(d.path().join("r.npz")), "indices");
    // A hand-written table: no training faces.
    let mut table = lm.clone();
    table.sample_count = 0;
    table.sample_ids = None;
    table.write(&f).unwrap();
    assert_eq!(LandmarkMap::read(&f, None).unwrap(), table);
    // Compressed archives read the same.
    assert_eq!(r(&npz_build(&npz_members(&good), true)).unwrap(), lm);
}

#[test]
fn landmark_map_refinement_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("map.npz");
    let lm = landmark_map_refined();
    lm.write(&f).unwrap();
    assert_eq!(LandmarkMap::read(&f, None).unwrap(), lm);
    assert_eq!(lm.refine.as_ref().unwrap().per_point(), 12);
    let good = std::fs::read(&f).unwrap();
    let r = |b: &[u8]| LandmarkMap::from_bytes(b, "map.npz", None);
    let d_len = 68 * 12;
    assert_members_refused(
        r,
        &good,
        vec![
            ("refine_cell", npy_i64(&[], &[3]), "refine_cell"),
            ("refine_bins", npy_i64(&[], &[0]), "refine_bins"),
            ("refine_patch", npy_i64(&[], &[8]), "refine_feature_mean"),
            ("refine_bias", npy_f64(&[10], &[0.0; 10]), "refine_bias"),
            (
                "refine_feature_mean",
                npy_f64(&[d_len], &vec![0.0; d_len]),
                "refine_feature_mean",
            ),
            ("mean_points", npy_f64(&[67, 2], &[0.0; 134]), "mean_points"),
        ],
    );
    // The refinement needs the frame it looks in.
    let e = assert_field(r(&npz_replace(&good, "mean_points", None)), "mean_points");
    assert!(e.expected.contains("refine_weights"), "{e}");
    // Without the refinement's members the map reads without one.
    let mut plain = good.clone();
    for k in [
        "refine_weights",
        "refine_bias",
        "refine_feature_mean",
        "refine_patch",
        "refine_cell",
        "refine_bins",
    ] {
        plain = npz_replace(&plain, k, None);
    }
    let p = r(&plain).unwrap();
    assert!(p.refine.is_none() && p.mean_points.is_some());
}

#[test]
fn fit_features_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("face.npz");
    let ff = FitFeatures {
        scheme: Scheme::ibug68(),
        patch: 2,
        cell: 2,
        bins: 3,
        features: (0..68 * 12).map(|i| (i % 9) as f64 * 0.25).collect(),
        points: (0..68).map(|j| [j as f64, 2.0 * j as f64]).collect(),
        to_image: [1.5, -0.25, 10.0, 20.0],
    };
    ff.write(&f).unwrap();
    assert_eq!(FitFeatures::read(&f).unwrap(), ff);
    let good = std::fs::read(&f).unwrap();
    let r = |b: &[u8]| FitFeatures::from_bytes(b, "face.npz");
    assert_members_refused(
        r,
        &good,
        vec![
            ("cell", npy_i64(&[], &[3]), "cell"),
            ("patch", npy_i64(&[], &[4]), "features"),
            ("features", npy_f64(&[68 * 12], &[0.0; 68 * 12]), "features"),
            ("to_image", npy_f64(&[4], &[0.0, 0.0, 1.0, 1.0]), "to_image"),
            ("points", npy_f64(&[67, 2], &[0.0; 134]), "points"),
        ],
    );
}

#[test]
fn landmark_map_commutes_with_similarity_motion() {
    let lm = landmark_map();
    let mesh: Vec<[f64; 3]> = (0..468)
        .map(|i| [(i % 23) as f64 * 4.5, (i / 23) as f64 * 3.25, i as f64])
        .collect();
    let p = lm.apply(&mesh).unwrap();
    assert_eq!(p.len(), 68);
    // Row 0: 0.5 v0 + 0.25 v3 + 0.125 v6 + 0.125 v9.
    assert!((p[0][0] - (0.25 * 13.5 + 0.125 * 27.0 + 0.125 * 40.5)).abs() < 1e-12);
    let (c, s, tx, ty) = (0.8 * 1.5, 0.6 * 1.5, -40.0, 12.5);
    let moved: Vec<[f64; 2]> = mesh
        .iter()
        .map(|v| [c * v[0] - s * v[1] + tx, s * v[0] + c * v[1] + ty])
        .collect();
    let q = lm.apply(&moved).unwrap();
    for (a, b) in p.iter().zip(&q) {
        assert!(
            (c * a[0] - s * a[1] + tx - b[0]).abs() < 1e-9
                && (s * a[0] + c * a[1] + ty - b[1]).abs() < 1e-9
        );
    }
    assert!(lm.apply(&mesh[..467]).is_none());
    assert!(lm.apply(&vec![vec![1.0]; 468]).is_none());
}

#[test]
fn samples_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("s.json");
    let s = samples();
    s.write(&f).unwrap();
    assert_eq!(SampleSet::read(&f, None).unwrap(), s);
    assert_eq!(s.used().count(), 2);
    let text = String::from_utf8(s.to_bytes()).unwrap();
    let r = |t: String| SampleSet::from_bytes(t.as_bytes(), "s.json", None);
    assert_field(
        r(text.replacen("\"me\"", "\"franck#0\"", 1)),
        "samples[1].id",
    );
    assert_field(
        r(text.replacen("\"corrected\"", "\"maybe\"", 1)),
        "samples[1].status",
    );
    assert_field(
        r(text.replacen("\"frame\": 9", "\"frame\": -1", 1)),
        "samples[2].source.frame",
    );
    assert_field(
        r(text.replacen("105.25", "Infinity", 1)),
        "samples[1].points[1][0]",
    );
    let mut b = s.clone();
    b.samples[2].points.pop();
    assert_field(b.write(d.path().join("b.json")), "samples[2].points");
    assert_field(SampleSet::read(&f, Some(&Scheme::ibug68())), "scheme");
}

#[test]
fn character_round_trip_and_errors() {
    let d = tmp();
    for c in [character2d(), character3d()] {
        let f = d.path().join("c.json");
        c.write(&f).unwrap();
        assert_eq!(Character::read(&f).unwrap(), c);
    }
    let mut c = character2d();
    c.imitation = None;
    c.write(d.path().join("n.json")).unwrap();
    assert_eq!(Character::read(d.path().join("n.json")).unwrap(), c);
    let w = |c: &Character| c.write(d.path().join("x.json"));
    let mut b = character2d();
    b.sketches.pop();
    assert_field(w(&b), "sketches");
    let mut b = character2d();
    b.sketches[2].slot = Slot::Plus(1);
    assert_field(w(&b), "sketches[2].slot");
    let mut b = character2d();
    b.sketches[2].slot = Slot::Plus(3);
    assert_field(w(&b), "sketches[2].slot");
    let mut b = character2d();
    b.strokes[1].points.push(5);
    assert_field(w(&b), "strokes[1].points[3]");
    let mut b = character2d();
    b.strokes[0].color = "red".into();
    assert_field(w(&b), "strokes[0].color");
    let mut b = character2d();
    b.sketches[0].landmarks.pop();
    assert_field(w(&b), "sketches[0].landmarks");
    let mut b = character2d();
    b.model.eigenvalues.pop();
    assert_field(w(&b), "model.eigenvalues");
    let mut b = character3d();
    b.mesh = None;
    assert_field(w(&b), "mesh");
    let mut b = character3d();
    b.mesh = Some(vec![[0, 1, 9]]);
    assert_field(w(&b), "mesh.faces[0][2]");
    let mut b = character3d();
    b.imitation.as_mut().unwrap().sigma_negative = None;
    assert_field(w(&b), "imitation.sigma_negative");
    let mut b = character2d();
    b.imitation.as_mut().unwrap().modes[0][0] = [0.5, 0.0, 0.0];
    assert_field(w(&b), "imitation.modes[0]");
    let mut b = character2d();
    b.imitation.as_mut().unwrap().sigma[1] = -1.0;
    assert_field(w(&b), "imitation.sigma[1]");
    // 2D files have [x, y]; [x, y, z] in a 2D file is a wrong shape.
    let text = String::from_utf8(character2d().to_bytes()).unwrap();
    let v: serde_json::Value = serde_json::from_str(&text).unwrap();
    assert_eq!(
        v["sketches"][0]["landmarks"][0].as_array().unwrap().len(),
        2
    );
    let three = text.replacen("\"dims\": 2", "\"dims\": 3", 1);
    assert!(Character::from_bytes(three.as_bytes(), "c.json").is_err());
}

#[test]
fn track_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("t.csv");
    let t = track();
    t.write(&f).unwrap();
    let text = std::fs::read_to_string(&f).unwrap();
    assert!(text.starts_with("# format=mimic.track version=1 scheme=paper38 n=38 m=2 model=my%20model.npz source=franck.webm e_origin=enrolled\nframe,timestamp,confidence,success,x_0,"), "{text}");
    let back = Track::read(&f, Some(&Scheme::paper38())).unwrap();
    same(AnyFile::Track(back.clone()), AnyFile::Track(t.clone()));
    assert_eq!(back.header.model.as_deref(), Some("my model.npz"));
    assert_eq!(back.header.e_origin.as_deref(), Some("enrolled"));
    assert!(back.rows[2].points[0][0].is_nan());
    assert!(back.rows[2].pose.is_none());
    let r = |s: String| Track::from_bytes(s.as_bytes(), "t.csv", None);
    assert_field(
        r(text.replacen("format=mimic.track", "format=mimic.trick", 1)),
        "format",
    );
    assert_field(r(text.replacen("version=1", "version=2", 1)), "version");
    assert_field(r(text.replacen("n=38", "n=37", 1)), "n");
    assert_field(r(text.replacen("# format", "format", 1)), "format");
    assert_field(r(text.replacen(",pose_roll", ",pose_rol", 1)), "pose_roll");
    assert_field(r(text.replacen(",x_3,", ",x_3b,", 1)), "x_3");
    assert_field(Track::read(&f, Some(&Scheme::ibug68())), "scheme");
    // A success=1 row with an empty cell.
    let lines: Vec<&str> = text.lines().collect();
    let mut cells: Vec<&str> = lines[3].split(',').collect();
    cells[7] = "";
    let mut l2 = lines.clone();
    let joined = cells.join(",");
    l2[3] = &joined;
    assert_field(r(l2.join("\n")), "rows[1].x_3");
    let mut cells: Vec<&str> = lines[3].split(',').collect();
    cells[0] = "0";
    let joined = cells.join(",");
    l2[3] = &joined;
    assert_field(r(l2.join("\n")), "rows[1].frame");
    let truncated = &text[..text.len() - 30];
    assert_field(r(truncated.to_string()), "rows[3]");
    // Columns in another order are found by name.
    let mut t2 = t.clone();
    t2.has_point_confidence = false;
    for row in &mut t2.rows {
        row.point_confidence = None;
    }
    let b = String::from_utf8(t2.to_bytes("t2.csv").unwrap()).unwrap();
    let rows: Vec<Vec<&str>> = b.lines().skip(1).map(|l| l.split(',').collect()).collect();
    let swapped: Vec<String> = rows
        .iter()
        .map(|c| {
            let mut c = c.clone();
            c.rotate_left(4); // move frame,timestamp,confidence,success to the end
            c.join(",")
        })
        .collect();
    let shuffled = format!("{}\n{}\n", b.lines().next().unwrap(), swapped.join("\n"));
    let back = r(shuffled).unwrap();
    same(AnyFile::Track(back), AnyFile::Track(t2));
}

#[test]
fn track_writer_streams_and_validates() {
    let d = tmp();
    let f = d.path().join("live.csv");
    let t = track();
    let mut w = TrackWriter::create(&f, t.header.clone(), true, true).unwrap();
    for r in &t.rows {
        w.write_row(r).unwrap();
    }
    assert!(w.write_row(&t.rows[0]).is_err(), "frames must increase");
    let mut bad = t.rows[0].clone();
    bad.frame = 10;
    bad.confidence = 1.5;
    assert_field(w.write_row(&bad), "rows[4].confidence");
    assert!(!f.exists(), "nothing at the target before finish");
    assert_eq!(w.rows(), 4);
    w.finish().unwrap();
    let back = Track::read(&f, None).unwrap();
    same(AnyFile::Track(back), AnyFile::Track(t));
    // Dropping a writer without finish leaves no file and no temporary.
    let g = d.path().join("dropped.csv");
    drop(TrackWriter::create(&g, track().header, false, false).unwrap());
    assert!(!g.exists());
    let left: Vec<_> = std::fs::read_dir(d.path()).unwrap().collect();
    assert_eq!(left.len(), 1, "only live.csv remains");
}

#[test]
fn packet_round_trip_and_errors() {
    let p = packet();
    let b = p.encode().unwrap();
    assert_eq!(b.len(), 430);
    assert_eq!(packet::packet_len(38, 10), 430);
    assert_eq!(&b[0..4], b"MIMC");
    let crc = u32::from_le_bytes(b[426..430].try_into().unwrap());
    assert_eq!(crc, crc32fast::hash(&b[..426]));
    assert_eq!(Packet::decode(&b, "p").unwrap(), p);
    let r = |b: &[u8]| Packet::decode(b, "p.bin");
    assert_field(r(&b[..100]), "length");
    assert_field(r(&b[..10]), "length");
    let mut c = b.clone();
    c[0] = b'X';
    assert_field(r(&c), "magic");
    let mut c = b.clone();
    c[4] = 2;
    assert_field(r(&c), "version");
    let mut c = b.clone();
    c[6] = 4;
    assert_field(r(&c), "flags");
    let mut c = b.clone();
    c[100] ^= 1;
    assert_field(r(&c), "crc");
    let mut c = b.clone();
    c[20] = 0;
    c[21] = 0;
    assert_field(r(&c), "n");
    let mut q = p.clone();
    q.points[3][1] = f32::NAN;
    assert_field(q.encode(), "points[3].y");
    let mut q = p.clone();
    q.confidence = 2.0;
    assert_field(q.encode(), "confidence");
    let d = tmp();
    p.write(d.path().join("p.bin")).unwrap();
    assert_eq!(Packet::read(d.path().join("p.bin")).unwrap(), p);
    let row = &track().rows[2];
    let lost = Packet::from_track_row(row, 3);
    assert!(!lost.success);
    Packet::decode(&lost.encode().unwrap(), "x").unwrap();
}

#[test]
fn ref68_round_trip_and_errors() {
    let d = tmp();
    let f = d.path().join("r.ref68.csv");
    let r = ref68();
    r.write(&f).unwrap();
    let back = Ref68::read(&f).unwrap();
    same(AnyFile::Ref68(back), AnyFile::Ref68(r.clone()));
    let text = std::fs::read_to_string(&f).unwrap();
    let rd = |s: String| Ref68::from_bytes(s.as_bytes(), "r.csv");
    assert_field(
        rd(text.replacen("frame,found", "frame,fond", 1)),
        "header[1]",
    );
    assert_field(rd(text.replacen("\n1,0,", "\n1,2,", 1)), "rows[1].found");
    assert_field(rd(text.replacen("\n2,1,101.5", "\n2,1,", 1)), "rows[2].x0");
    assert_field(rd(text.replacen("\n2,1,", "\n0,1,", 1)), "rows[2].frame");
}

#[test]
fn reads_the_shared_reference_tracks_if_present() {
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../../shared/data/video");
    let Ok(entries) = std::fs::read_dir(&dir) else {
        return;
    };
    for e in entries.flatten() {
        let p = e.path();
        if p.to_string_lossy().ends_with(".ref68.csv") {
            let r = Ref68::read(&p).unwrap();
            assert!(!r.frames.is_empty());
            assert_eq!(r.frames[0].points.len(), 68);
        }
    }
}

#[test]
fn error_display_follows_the_spec() {
    let e = FormatError::new("model.npz", "eigenvalues", "shape (10,)", "(9,)");
    assert_eq!(
        e.to_string(),
        "model.npz: field 'eigenvalues': expected shape (10,), found (9,)"
    );
}
