//! What the Rust writer produces reads in an independent NPY reader (npyz)
//! with the dtypes SPEC.md gives; numpy itself was checked by hand (see the
//! crate's report) and by the cross-language tests in /tests.

mod common;

use std::io::Cursor;

use common::*;
use npyz::npz::NpzArchive;

#[test]
fn npyz_reads_our_npz_with_spec_dtypes() {
    let m = model();
    let bytes = m.to_bytes("m.npz").unwrap();
    let mut z = NpzArchive::new(Cursor::new(&bytes)).unwrap();
    let mean = z.by_name("mean").unwrap().unwrap();
    assert_eq!(mean.shape(), &[38, 2]);
    let v: Vec<f64> = mean.into_vec().unwrap();
    assert_eq!(v[0], m.mean[0][0]);
    let f = z.by_name("format").unwrap().unwrap();
    assert_eq!(f.shape(), &[] as &[u64]);
    assert_eq!(
        f.into_vec::<String>().unwrap(),
        vec!["mimic.expression_model".to_string()]
    );
    let ver = z.by_name("version").unwrap().unwrap();
    assert_eq!(ver.into_vec::<i64>().unwrap(), vec![1]);

    let e = enrollment();
    let bytes = e.to_bytes("e.npz").unwrap();
    let mut z = NpzArchive::new(Cursor::new(&bytes)).unwrap();
    let jets = z.by_name("jets").unwrap().unwrap();
    assert_eq!(jets.shape(), &[2, 38, 24]);
    let j: Vec<num_complex::Complex32> = jets.into_vec().unwrap();
    assert_eq!(j[24 * 38 + 5], e.views[1].jets[0][5]);
    let s = z
        .by_name("sources")
        .unwrap()
        .unwrap()
        .into_vec::<String>()
        .unwrap();
    assert_eq!(
        s,
        vec!["a.png".to_string(), "franck.webm#frame=12".to_string()]
    );

    let lm = landmark_map();
    let bytes = lm.to_bytes("map.npz").unwrap();
    let mut z = NpzArchive::new(Cursor::new(&bytes)).unwrap();
    let ix = z.by_name("indices").unwrap().unwrap();
    assert_eq!(ix.shape(), &[68, 4]);
    assert_eq!(ix.into_vec::<i64>().unwrap()[5], lm.indices[1][1] as i64);
    let w = z.by_name("weights").unwrap().unwrap();
    assert_eq!(w.into_vec::<f64>().unwrap()[4..8], lm.weights[1][..]);
    let sp = z.by_name("source_points").unwrap().unwrap();
    assert_eq!(sp.into_vec::<i64>().unwrap(), vec![468]);
}

#[test]
fn slots_parse_and_print() {
    use mimic_formats::Slot;
    for s in ["mean", "+1", "-1", "+12"] {
        assert_eq!(Slot::parse(s).unwrap().to_string(), s);
    }
    for s in ["", "+0", "+01", "1", "+", "mean ", "- 1"] {
        assert!(Slot::parse(s).is_none(), "{s}");
    }
    assert_eq!(Slot::all(2).len(), 5);
}
