use mimic_tracker::face::net::Net;
use std::time::Instant;
fn main() {
    let args: Vec<String> = std::env::args().collect();
    let bytes = std::fs::read(&args[1]).unwrap();
    let s: usize = args[2].parse().unwrap();
    let t = Instant::now();
    let net = Net::from_onnx(&bytes, 3, s, s).unwrap();
    println!("load {:.1} ms", t.elapsed().as_secs_f64() * 1e3);
    let input = vec![0.1f32; 3 * s * s];
    let mut times = vec![];
    let mut out = vec![];
    for _ in 0..30 {
        let t = Instant::now();
        out = net.run(input.clone()).unwrap();
        times.push(t.elapsed().as_secs_f64() * 1e3);
    }
    times.sort_by(|a, b| a.total_cmp(b));
    println!(
        "median {:.2} ms, min {:.2}; outputs {:?} first {:?}",
        times[15],
        times[0],
        out.iter().map(|o| o.len()).collect::<Vec<_>>(),
        &out[0][..4]
    );
}
