//! Readers never panic: random bytes and random mutations (byte flips,
//! truncations) of valid files give `Ok` or `Err` (SPEC.md, "Errors": neither
//! panics nor lets a lower-level failure escape). Case counts are kept small
//! so that the suite stays quick on a 2-core machine.

mod common;

use common::*;
use mimic_formats::*;
use proptest::prelude::*;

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
        which in 0usize..12,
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
        model_file in any::<bool>(),
        member in any::<usize>(),
        flips in proptest::collection::vec((any::<usize>(), any::<u8>()), 1..6),
        cut in proptest::option::of(any::<usize>()),
    ) {
        let good = if model_file { model().to_bytes("f").unwrap() } else { enrollment().to_bytes("f").unwrap() };
        let mut members = npz_members(&good);
        let k = member % members.len();
        let b = std::mem::take(&mut members[k].1);
        // Flips mostly in the header, where the structure is.
        let flips: Vec<(usize, u8)> = flips.iter().map(|&(p, x)| (p % 140, x)).collect();
        members[k].1 = mutate(b, &flips, cut.filter(|c| c % 3 == 0));
        let z = npz_build(&members, member % 2 == 0);
        let _ = Enrollment::from_bytes(&z, "f", None);
        let _ = ExpressionModel::from_bytes(&z, "f", None);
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
