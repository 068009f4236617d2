//! Development harness for the person-independent fit: for each line
//! `IMAGE [x0 y0 x1 y1]` of a list, detects faces (short range, then full range),
//! takes the detection that best overlaps the box (or the largest), runs the mesh,
//! and writes one CSV row: image, detections, box, score, presence, timing, 468×(x,y,z).
//! Usage: mesh_dump MODELS_DIR LIST.txt OUT.csv
use mimic_tracker::face::blazeface::{BlazeFace, Range};
use mimic_tracker::face::mesh::{FaceMesh, Roi};
use mimic_tracker::pipeline::FrameView;
use mimic_tracker::source::read_image_rgb;
use std::io::Write;
use std::time::Instant;

fn main() {
    let a: Vec<String> = std::env::args().collect();
    if a.len() < 4 {
        eprintln!("usage: mesh_dump MODELS_DIR LIST.txt OUT.csv");
        std::process::exit(2);
    }
    let dir = std::path::Path::new(&a[1]);
    let rd = |n: &str| std::fs::read(dir.join(n)).unwrap();
    let short = BlazeFace::new(&rd("face_detection_short_range.onnx"), Range::Short).unwrap();
    let full = BlazeFace::new(&rd("face_detection_full_range.onnx"), Range::Full).unwrap();
    let mesh = FaceMesh::new(&rd("face_landmark.onnx")).unwrap();
    let mut out = std::fs::File::create(&a[3]).unwrap();
    for line in std::fs::read_to_string(&a[2]).unwrap().lines() {
        let f: Vec<&str> = line.split_whitespace().collect();
        if f.is_empty() {
            continue;
        }
        let img = read_image_rgb(std::path::Path::new(f[0])).unwrap();
        let frame = FrameView::Rgb {
            width: img.width as usize,
            height: img.height as usize,
            data: &img.rgb,
        };
        let bx: Option<[f64; 4]> = if f.len() >= 5 {
            Some([
                f[1].parse().unwrap(),
                f[2].parse().unwrap(),
                f[3].parse().unwrap(),
                f[4].parse().unwrap(),
            ])
        } else {
            None
        };
        let t0 = Instant::now();
        let mut dets = short.detect(&frame).unwrap();
        let t_short = t0.elapsed().as_secs_f64() * 1e3;
        let mut used = "short";
        let pick = |dets: &Vec<mimic_tracker::face::blazeface::Detection>| -> Option<usize> {
            match bx {
                Some(b) => (0..dets.len())
                    .filter(|&i| dets[i].iou(&b) > 0.1)
                    .max_by(|&i, &j| dets[i].iou(&b).total_cmp(&dets[j].iou(&b))),
                None => (0..dets.len()).max_by(|&i, &j| dets[i].area().total_cmp(&dets[j].area())),
            }
        };
        let mut k = pick(&dets);
        let mut t_full = 0.0;
        if k.is_none() {
            let t = Instant::now();
            dets = full.detect(&frame).unwrap();
            t_full = t.elapsed().as_secs_f64() * 1e3;
            used = "full";
            k = pick(&dets);
        }
        let (roi, dbox, score) = match k {
            Some(i) => (Roi::from_detection(&dets[i]), dets[i].bbox, dets[i].score),
            None => match bx {
                Some(b) => (Roi::from_box(&b), [f64::NAN; 4], 0.0),
                None => {
                    writeln!(out, "{},0,none,nan,nan,nan,nan,0,0,{t_short:.2},{t_full:.2},0", f[0]).unwrap();
                    continue;
                }
            },
        };
        let t = Instant::now();
        let m1 = mesh.fit(&frame, &roi).unwrap();
        let m2 = mesh.fit(&frame, &Roi::from_vertices(&m1.vertices)).unwrap();
        let t_mesh = t.elapsed().as_secs_f64() * 1e3 / 2.0;
        let mut row = format!(
            "{},{},{},{:.2},{:.2},{:.2},{:.2},{:.4},{:.4},{t_short:.2},{t_full:.2},{t_mesh:.2}",
            f[0],
            dets.len(),
            used,
            dbox[0],
            dbox[1],
            dbox[2],
            dbox[3],
            score,
            m2.presence
        );
        for v in m2.vertices.iter().chain(m1.vertices.iter()) {
            row.push_str(&format!(",{:.3},{:.3},{:.3}", v[0], v[1], v[2]));
        }
        writeln!(out, "{row}").unwrap();
    }
}
