//! Readers never panic: random bytes and random mutations (byte flips,
//! truncations) of valid files give `Ok` or `Err` (SPEC.md, "Errors": neither
//! panics nor lets a lower-level failure escape). Case counts are kept small
//! so that the suite stays quick on a 2-core machine.

mod common;

use common::*;
use mimic_formats::*;
use proptest::prelude::*;

fn testdata() -> std::path::PathBuf {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("testdata")
}

/// Every reader, on the same bytes.
fn read_all(b: &[u8]) {
    let p = Some(Scheme::paper38());
    let _ = Scheme::from_bytes(b, "f");
    let _ = Points::from_bytes(b, "f", None);
    let _ = Points::from_bytes(b, "f", p.as_ref());
    let _ = Points::pts_from_bytes(b, "f", None);
    let _ = Points::pts_from_bytes(b, "f", p.as_ref());
    let _ = Points::ljson_from_bytes(b, "f", None);
    let _ = Points::ljson_from_bytes(b, "f", p.as_ref());
    let _ = Enrollment::from_bytes(b, "f", None);
    let _ = ExpressionModel::from_bytes(b, "f", None);
    let _ = LandmarkMap::from_bytes(b, "f", None);
    let _ = SampleSet::from_bytes(b, "f", None);
    let _ = Character::from_bytes(b, "f");
    let _ = Track::from_bytes(b, "f", None);
    let _ = Track::from_bytes(b, "f", p.as_ref());
    let _ = Packet::decode(b, "f");
    let _ = Ref68::from_bytes(b, "f");
    let _ = Kind::infer_bytes(std::path::Path::new("f.json"), b);
    let _ = Kind::infer_bytes(std::path::Path::new("f.npz"), b);
    let _ = Kind::infer_bytes(std::path::Path::new("f"), b);
}

fn valid_files() -> Vec<Vec<u8>> {
    let mut pts = Points::new(Scheme::paper38(), shape(38, 0.0));
    pts.image = None;
    vec![
        Scheme::paper38().to_bytes(),
        points().to_bytes(),
        pts.to_pts_bytes("f").unwrap(),
        points().to_ljson_bytes(),
        enrollment().to_bytes("f").unwrap(),
        model().to_bytes("f").unwrap(),
        landmark_map().to_bytes("f").unwrap(),
        samples().to_bytes(),
        character2d().to_bytes(),
        character3d().to_bytes(),
        track().to_bytes("f").unwrap(),
        packet().encode().unwrap(),
        ref68().to_bytes(),
    ]
}

/// Applies flips `(position, xor)` and a truncation to `b`.
fn mutate(mut b: Vec<u8>, flips: &[(usize, u8)], cut: Option<usize>) -> Vec<u8> {
    if b.is_empty() {
        return b;
    }
    for &(pos, x) in flips {
        let i = pos % b.len();
        b[i] ^= x.max(1);
    }
    if let Some(c) = cut {
        b.truncate(c % (b.len() + 1));
    }
    b
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, failure_persistence: None, ..ProptestConfig::default() })]

    #[test]
    fn random_bytes_never_panic(b in proptest::collection::vec(any::<u8>(), 0..600)) {
        read_all(&b);
    }

    #[test]
    fn text_like_bytes_never_panic(s in "[\\[\\]{}\",:0-9a-zA-Z_.#= \\n-]{0,300}") {
        read_all(s.as_bytes());
        let with_head = format!("# format=mimic.track version=1 scheme=paper38 n=38 m=0\n{s}");
        read_all(with_head.as_bytes());
    }

    #[test]
    fn mutated_valid_files_never_panic(
        which in 0usize..13,
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 0..6),
        cut in proptest::option::of(any::<usize>()),
    ) {
        let files = valid_files();
        let b = mutate(files[which % files.len()].clone(), &flips, cut);
        read_all(&b);
    }

    /// Mutations inside one NPY member of a re-built archive (so that the zip
    /// CRC does not stop them before the NPY decoder).
    #[test]
    fn mutated_npy_members_never_panic(
        which in 0usize..3,
        member in any::<usize>(),
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6),
        cut in proptest::option::of(any::<usize>()),
    ) {
        let good = match which {
            0 => model().to_bytes("f").unwrap(),
            1 => enrollment().to_bytes("f").unwrap(),
            _ => landmark_map().to_bytes("f").unwrap(),
        };
        let mut members = npz_members(&good);
        let k = member % members.len();
        let b = std::mem::take(&mut members[k].1);
        // Flips mostly in the header, where the structure is.
        let flips: Vec<(usize, u8)> = flips.iter().map(|&(p, x)| (p % 140, x)).collect();
        members[k].1 = mutate(b, &flips, cut.filter(|c| c % 3 == 0));
        let z = npz_build(&members, member % 2 == 0);
        let _ = Enrollment::from_bytes(&z, "f", None);
        let _ = ExpressionModel::from_bytes(&z, "f", None);
        let _ = LandmarkMap::from_bytes(&z, "f", None);
    }

    /// Landmark maps with random indices, weights and counts: the reader
    /// accepts exactly those whose indices are in range and whose rows sum to 1,
    /// and what it accepts reads back the same.
    #[test]
    fn random_landmark_maps_are_checked(
        k in 1usize..5,
        source_points in -2i64..40,
        cells in proptest::collection::vec((-3i64..45, -2.0f64..2.0), 6 * 4),
        normalise in any::<bool>(),
        sample_count in -2i64..4,
    ) {
        let tiny = Scheme::from_bytes(&std::fs::read(testdata().join("valid/scheme_tiny6.json")).unwrap(), "s").unwrap();
        let mut ix: Vec<i64> = cells.iter().take(6 * k).map(|c| c.0).collect();
        let mut w: Vec<f64> = cells.iter().take(6 * k).map(|c| c.1).collect();
        if normalise {
            for row in w.chunks_mut(k) {
                let s: f64 = row[1..].iter().sum();
                row[0] = 1.0 - s;
            }
            for i in ix.iter_mut() {
                *i = i.rem_euclid(source_points.max(1));
            }
        }
        let good = LandmarkMap {
            scheme: tiny,
            source: "s".into(),
            source_points: 1,
            indices: vec![vec![0]; 6],
            weights: vec![vec![1.0]; 6],
            sample_count: 0,
            sample_ids: None,
            mean_points: None,
            refine: None,
        }
        .to_bytes("f")
        .unwrap();
        let z = npz_replace(&good, "indices", Some(npy_i64(&[6, k], &ix)));
        let z = npz_replace(&z, "weights", Some(npy_f64(&[6, k], &w)));
        let z = npz_replace(&z, "source_points", Some(npy_i64(&[], &[source_points])));
        let z = npz_replace(&z, "sample_count", Some(npy_i64(&[], &[sample_count])));
        let in_range = source_points >= 1 && ix.iter().all(|&i| (0..source_points).contains(&i));
        let sums_ok = w.chunks(k).all(|r| (r.iter().sum::<f64>() - 1.0).abs() <= 1e-6);
        match LandmarkMap::from_bytes(&z, "f", None) {
            Ok(lm) => {
                prop_assert!(in_range && sums_ok && sample_count >= 0);
                prop_assert_eq!(lm.k(), k);
                prop_assert_eq!(LandmarkMap::from_bytes(&lm.to_bytes("g").unwrap(), "g", None).unwrap(), lm);
            }
            Err(_) => prop_assert!(!(in_range && sums_ok && sample_count >= 0)),
        }
    }

    /// Packet mutations with the CRC recomputed, so that the field checks run.
    #[test]
    fn mutated_packets_with_fixed_crc_never_panic(
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6),
    ) {
        let mut b = packet().encode().unwrap();
        let n = b.len();
        for &(p, x) in &flips {
            b[p % (n - 4)] ^= x.max(1);
        }
        let crc = crc32fast::hash(&b[..n - 4]);
        b[n - 4..].copy_from_slice(&crc.to_le_bytes());
        let _ = Packet::decode(&b, "f");
    }
}
