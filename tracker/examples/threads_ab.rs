//! One tracker on one thread against the same tracker on N threads, on the same
//! stream, in alternating blocks of frames so that a shared machine's drifting load
//! falls on both alike:
//! `cargo run --release -p mimic-tracker --example threads_ab -- [N] [WIDTH] [POINTS] [ahead]`
//! (defaults 2, 256, 38; POINTS 68 tracks the iBUG scheme; `ahead`: the N threads
//! make each next frame's jets beside this one's search, `Tracker::track_view_ahead`;
//! `avx2`: one thread both, the second tracker without the AVX-512 paths (the
//! jets' taps), the same points bit for bit; `streams`: N one-thread trackers on N streams at once against one alone, the
//! most N threads can give on this machine; `all`: one thread, the split, frames
//! ahead and N streams in turn, a block each, 60 rounds, so that all four meet the
//! same moment's load; `beside`: one tracker alone against the same beside N−1
//! threads of arithmetic, of a walk over memory and of trackers, where the N
//! streams' shortfall comes from). `MODEL=PATH` in the environment
//! adds the expression model of that file (its scheme's: paper38 for 38 points,
//! ibug68 for 68) to both trackers.
//!
//! `paced [GAP_MS]`: latency at a camera's pace, frames GAP_MS (33) apart, so that
//! the helpers sleep between them: one thread against N, a frame of each in turn,
//! then the same back to back; the median and 99th percentile of a frame's call.
//!
//! `SERIES=1` in the environment also prints each block's (each round's) ratios, to
//! see the host's epochs; `BLOCKS=N` sets the default mode's blocks (40).
//!
//! Prints the median per-frame time of each stage for both and their ratio, and
//! checks that both give the same points bit for bit (frames ahead: how far apart,
//! and on how many frames the jets made ahead were used).

use mimic_formats::Scheme;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, FrameResult, Reference, Tracker, TrackerParams};
use mimic_tracker::source::Frame;
use mimic_tracker::synthetic::{face_shape, forth_and_back, render_face, FacePose};
use std::time::{Duration, Instant};

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v[v.len() / 2]
}

fn pose(w: f64, h: f64, t: f64) -> FacePose {
    let eye = w.min(h) * 0.3;
    FacePose {
        center: [
            w / 2.0 + eye * 0.15 * (t * 0.9).sin(),
            h * 0.42 + eye * 0.08 * (t * 0.7).sin(),
        ],
        eye_distance: eye * (1.0 + 0.05 * (t * 0.5).sin()),
        roll: 0.1 * (t * 0.6).sin(),
        mouth_open: 0.08 * (0.5 + 0.5 * (t * 1.3).sin()),
        ..Default::default()
    }
}

fn main() {
    let arg = |k: usize, d: usize| {
        std::env::args()
            .nth(k)
            .map_or(d, |s| s.parse().expect("a number"))
    };
    let (threads, width, points) = (arg(1, 2), arg(2, 256), arg(3, 38));
    let ahead = std::env::args().nth(4).is_some_and(|a| a == "ahead");
    let (w, h) = (width as u32, (width * 3 / 4).max(256).min(width) as u32);
    let frames: Vec<Frame> = (0..30)
        .map(|k| {
            render_face(
                &face_shape(&pose(w as f64, h as f64, k as f64 * 0.2)),
                w,
                h,
                1,
            )
        })
        .collect();
    let shape = face_shape(&pose(w as f64, h as f64, 0.0));
    let (scheme, pts) = if points == 68 {
        (Scheme::ibug68(), shape)
    } else {
        let s = Scheme::paper38();
        let p = s.from_ibug68(&shape).expect("paper38 from ibug68");
        (s, p)
    };
    let params = TrackerParams::default();
    let gabor = GaborParams::default();
    let f0 = &frames[0];
    let gray = GrayImage::from_rgb8(f0.width as usize, f0.height as usize, &f0.rgb);
    let (jets, _) = enroll_jets(&gray, &pts, &params, &gabor).expect("enrollment");
    let model = std::env::var_os("MODEL").map(|p| {
        let file = mimic_formats::ExpressionModel::read(std::path::Path::new(&p), None)
            .expect("MODEL: an expression model file");
        mimic_tracker::convert::expression_model(&file).expect("MODEL: a usable model")
    });
    let make = |n: usize| {
        let reference = Reference::new(&[(jets.clone(), pts.clone())], &params).unwrap();
        let mut t = Tracker::new(reference, model.clone(), params.clone(), gabor).unwrap();
        t.set_scheme(&scheme);
        t.set_threads(n).unwrap();
        t.init(&pts).unwrap();
        t
    };
    if std::env::args().nth(4).is_some_and(|a| a == "streams") {
        streams(threads, &frames, &make);
        return;
    }
    if std::env::args().nth(4).is_some_and(|a| a == "all") {
        all(threads, &frames, &make);
        return;
    }
    if std::env::args().nth(4).is_some_and(|a| a == "beside") {
        beside(threads, &frames, &make);
        return;
    }
    if std::env::args().nth(4).is_some_and(|a| a == "paced") {
        let gap: u64 = std::env::args()
            .nth(5)
            .map_or(33, |s| s.parse().expect("GAP_MS: a number"));
        paced(threads, &frames, &make, Duration::from_millis(gap));
        return;
    }
    // `avx2`: one thread both, the second tracker built without the AVX-512 paths.
    let simd = std::env::args().nth(4).is_some_and(|a| a == "avx2");
    let mut trackers = if simd {
        let wide = make(1);
        mimic_tracker::cpu::allow_avx512(false);
        let narrow = make(1);
        mimic_tracker::cpu::allow_avx512(true);
        [wide, narrow]
    } else {
        [make(1), make(threads)]
    };
    // Per tracker: per block, the median frame's total and stage times (ms).
    let mut blocks: [Vec<[f64; 5]>; 2] = [vec![], vec![]];
    let stages = |r: &FrameResult, total: f64| {
        let t = &r.times;
        [total, t.warp_ms, t.jets_ms, t.search_ms, t.adjust_ms]
    };
    // Frames ahead: per frame, the mean distance between the two trackers' points.
    let mut apart: Vec<f64> = vec![];
    let mut blocks_ahead: Vec<bool> = vec![];
    let mut k = 0;
    let nblocks: usize = std::env::var("BLOCKS")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(40);
    for _block in 0..nblocks {
        let mut results: [Vec<FrameResult>; 2] = [vec![], vec![]];
        for (which, tracker) in trackers.iter_mut().enumerate() {
            let mut times: Vec<[f64; 5]> = vec![];
            for j in 0..50 {
                let f = forth_and_back(&frames, k + j);
                let s = Instant::now();
                let r = if ahead && which == 1 {
                    let next = forth_and_back(&frames, k + j + 1);
                    tracker.track_view_ahead(f.into(), Some(next.into()))
                } else {
                    tracker.track_rgb(f.width as usize, f.height as usize, &f.rgb)
                };
                times.push(stages(&r, s.elapsed().as_secs_f64() * 1e3));
                if which == 1 {
                    blocks_ahead.push(r.ahead);
                }
                results[which].push(r);
            }
            blocks[which].push(std::array::from_fn(|c| {
                median(times.iter().map(|t| t[c]).collect())
            }));
        }
        for (a, b) in results[0].iter().zip(&results[1]) {
            if ahead {
                let d: Vec<f64> = a
                    .points
                    .iter()
                    .zip(&b.points)
                    .map(|(p, q)| (p[0] - q[0]).hypot(p[1] - q[1]))
                    .collect();
                apart.push(d.iter().sum::<f64>() / d.len() as f64);
            } else {
                assert_eq!(a.points, b.points, "the two trackers' points differ");
            }
        }
        k += 50;
    }
    if std::env::var_os("SERIES").is_some() {
        let r: Vec<String> = blocks[0]
            .iter()
            .zip(&blocks[1])
            .map(|(a, b)| format!("{:.2}", a[0] / b[0]))
            .collect();
        println!("per block: {}", r.join(" "));
    }
    let names = ["frame", "warp", "jets", "search", "adjust+mouth"];
    let how = if ahead { " (frames ahead)" } else { "" };
    if simd {
        println!("{width}-wide frames, {points} points, one thread, with the AVX-512 paths vs without (AVX2 only), 40 alternating blocks of 50 frames (median of the blocks' medians, ms; × is without ÷ with):");
        for (c, name) in names.iter().enumerate() {
            let wide = median(blocks[0].iter().map(|b| b[c]).collect());
            let narrow = median(blocks[1].iter().map(|b| b[c]).collect());
            println!(
                "  {name:>13}: {wide:.3} / {narrow:.3}  (×{:.3})",
                narrow / wide
            );
        }
        println!("  the same points, bit for bit, in all {} frames", k);
        return;
    }
    println!("{width}-wide frames, {points} points, 1 thread vs {threads}{how}, 40 alternating blocks of 50 frames (median of the blocks' medians, ms):");
    for (c, name) in names.iter().enumerate() {
        let one = median(blocks[0].iter().map(|b| b[c]).collect());
        let many = median(blocks[1].iter().map(|b| b[c]).collect());
        println!("  {name:>13}: {one:.3} → {many:.3}  (×{:.2})", one / many);
    }
    if ahead {
        let p = |q: f64| {
            let mut v = apart.clone();
            v.sort_by(f64::total_cmp);
            v[((v.len() - 1) as f64 * q) as usize]
        };
        let used = blocks_ahead.iter().filter(|&&a| a).count();
        println!(
            "  made ahead and used: {used} of {} frames",
            blocks_ahead.len()
        );
        println!(
            "  the two trackers' points apart, mean over a frame's points (px): median {:.3}, 99th percentile {:.3}, worst {:.3}",
            p(0.5),
            p(0.99),
            p(1.0)
        );
    } else {
        println!("  the same points, bit for bit, in all 2000 frames");
    }
}

/// Tracks the 50 frames of a block from `from` (with the next frame's jets made
/// ahead where `ahead`): the wall time per frame and the stage times per frame
/// (warp, jets, search, adjust), ms.
fn block(t: &mut Tracker, frames: &[Frame], from: usize, ahead: bool) -> (f64, [f64; 4]) {
    let s = Instant::now();
    let mut st = [0.0; 4];
    for j in 0..50 {
        let f = forth_and_back(frames, from + j);
        let r = if ahead {
            let next = forth_and_back(frames, from + j + 1);
            t.track_view_ahead(f.into(), Some(next.into()))
        } else {
            t.track_rgb(f.width as usize, f.height as usize, &f.rgb)
        };
        let x = &r.times;
        for (a, b) in st
            .iter_mut()
            .zip([x.warp_ms, x.jets_ms, x.search_ms, x.adjust_ms])
        {
            *a += b / 50.0;
        }
    }
    (s.elapsed().as_secs_f64() * 1e3 / 50.0, st)
}

/// N one-thread trackers on their own streams at once against one alone, in
/// alternating blocks of 50 frames: the frame time of each (wall time over frames
/// tracked) and their ratio, the ceiling of any split of one stream over N threads.
fn streams(n: usize, frames: &[Frame], make: &(dyn Fn(usize) -> Tracker + Sync)) {
    let mut alone = make(1);
    let mut many: Vec<Tracker> = (0..n).map(|_| make(1)).collect();
    let (mut one_ms, mut n_ms) = (vec![], vec![]);
    for b in 0..40 {
        one_ms.push(block(&mut alone, frames, b * 50, false).0);
        let s = Instant::now();
        std::thread::scope(|scope| {
            for t in many.iter_mut() {
                scope.spawn(move || block(t, frames, b * 50, false));
            }
        });
        n_ms.push(s.elapsed().as_secs_f64() * 1e3 / (50.0 * n as f64));
    }
    let (a, b) = (median(one_ms), median(n_ms));
    println!(
        "one stream alone {a:.3} ms a frame; {n} streams at once {b:.3} ms a frame of throughput (×{:.2}), median of 40 alternating blocks of 50 frames",
        a / b
    );
}

/// One one-thread tracker alone against the same beside N−1 busy threads of three
/// kinds, in alternating blocks of 50 frames: arithmetic on registers only (what a
/// slower core, or a host that shares it, costs), a walk over a buffer larger than
/// a core's L2 (what contention for the shared cache and memory costs) and other
/// trackers (what `streams` measures). Where the tracker slows as much beside the
/// arithmetic as beside trackers, the shortfall of N streams is the host's, not
/// the memory the tracker touches.
fn beside(n: usize, frames: &[Frame], make: &(dyn Fn(usize) -> Tracker + Sync)) {
    use std::sync::atomic::{AtomicBool, Ordering};
    let run = |t: &mut Tracker, from: usize| block(t, frames, from, false).0;
    let spin = |stop: &AtomicBool| {
        let mut x = 1u64;
        while !stop.load(Ordering::Relaxed) {
            for _ in 0..1000 {
                x = x
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
            }
        }
        std::hint::black_box(x);
    };
    let walk = |stop: &AtomicBool| {
        let mut buf = vec![1.0f32; 8 << 20];
        let mut s = 0.0f32;
        while !stop.load(Ordering::Relaxed) {
            for c in buf.chunks_mut(16) {
                s += c[0];
                c[1] = s;
            }
        }
        std::hint::black_box(s);
    };
    let mut alone = make(1);
    let mut others: Vec<Tracker> = (0..n.saturating_sub(1)).map(|_| make(1)).collect();
    let mut ms: [Vec<f64>; 4] = Default::default();
    for b in 0..40 {
        ms[0].push(run(&mut alone, b * 50));
        for (kind, slot) in ms.iter_mut().enumerate().skip(1) {
            let stop = AtomicBool::new(false);
            let t = std::thread::scope(|scope| {
                for o in others.iter_mut() {
                    let stop = &stop;
                    scope.spawn(move || match kind {
                        1 => spin(stop),
                        2 => walk(stop),
                        _ => {
                            let mut k = b * 50;
                            while !stop.load(Ordering::Relaxed) {
                                run(o, k);
                                k += 50;
                            }
                        }
                    });
                }
                let t = run(&mut alone, b * 50);
                stop.store(true, Ordering::Relaxed);
                t
            });
            slot.push(t);
        }
    }
    let a = median(ms[0].clone());
    print!(
        "one tracker alone {a:.3} ms a frame; beside {} thread(s) of:",
        n - 1
    );
    for (name, m) in ["arithmetic", "a 32 MB walk", "trackers"]
        .iter()
        .zip(&ms[1..])
    {
        let b = median(m.clone());
        print!(" {name} {b:.3} (×{:.2})", a / b);
    }
    println!("  (median of 40 alternating blocks of 50 frames)");
}

/// One round of [`all`]: per way (one thread, split, ahead, streams) the frame time
/// and the stage times (warp, jets, search, adjust), ms.
type Round = [(f64, [f64; 4]); 5];

/// One thread, the split over N, frames ahead over N and N streams, each a block of
/// 50 frames in turn, 60 rounds: the four under the same moment's load. Prints each
/// one's frame time, × one thread (each round's own ratio) and stage times (the
/// round's mean per frame), medians over the rounds, ms.
fn all(n: usize, frames: &[Frame], make: &(dyn Fn(usize) -> Tracker + Sync)) {
    let (mut one, mut split, mut ahead) = (make(1), make(n), make(n));
    // `TURNS=1`: frames ahead with each frame searched on the calling thread too.
    let turns = std::env::var_os("TURNS").is_some();
    let mut fixed = turns.then(|| {
        let mut t = make(n);
        t.set_ahead_turns(false);
        t
    });
    let mut many: Vec<Tracker> = (0..n).map(|_| make(1)).collect();
    // Per round: the four's frame times and stage times.
    let mut rounds: Vec<Round> = vec![];
    for r in 0..60 {
        let k = r * 50;
        let a = block(&mut one, frames, k, false);
        let s = block(&mut split, frames, k, false);
        let h = block(&mut ahead, frames, k, true);
        let f = match fixed.as_mut() {
            Some(t) => block(t, frames, k, true),
            None => (f64::NAN, [f64::NAN; 4]),
        };
        let t0 = Instant::now();
        let st: Vec<[f64; 4]> = std::thread::scope(|scope| {
            let hs: Vec<_> = many
                .iter_mut()
                .map(|t| scope.spawn(move || block(t, frames, k, false).1))
                .collect();
            hs.into_iter().map(|h| h.join().unwrap()).collect()
        });
        let m = t0.elapsed().as_secs_f64() * 1e3 / (50.0 * n as f64);
        let mean: [f64; 4] =
            std::array::from_fn(|c| st.iter().map(|x| x[c]).sum::<f64>() / st.len() as f64);
        rounds.push([a, s, h, (m, mean), f]);
    }
    if std::env::var_os("SERIES").is_some() {
        for r in &rounds {
            print!(
                "{:.2}/{:.2}/{:.2} ",
                r[0].0 / r[1].0,
                r[0].0 / r[2].0,
                r[0].0 / r[3].0
            );
        }
        println!();
    }
    let names = [
        "one thread",
        "split",
        "frames ahead",
        "streams",
        "ahead, fixed",
    ];
    let names = &names[..if turns { 5 } else { 4 }];
    println!(
        "one thread against {n} threads, 60 rounds of 50 frames each way (median over rounds):"
    );
    println!(
        "  {:>13} {:>7} {:>6} {:>6} {:>6} {:>6} {:>6}",
        "", "frame", "×one", "warp", "jets", "search", "adjust"
    );
    for (w, name) in names.iter().enumerate() {
        let med = |f: &dyn Fn(&Round) -> f64| median(rounds.iter().map(f).collect());
        print!(
            "  {name:>13} {:7.3} {:6.2}",
            med(&|r| r[w].0),
            med(&|r| r[0].0 / r[w].0)
        );
        for c in 0..4 {
            print!(" {:6.3}", med(&|r| r[w].1[c]));
        }
        println!();
    }
    if turns {
        let med = |f: &dyn Fn(&Round) -> f64| median(rounds.iter().map(f).collect());
        println!(
            "  frames ahead in turns against always searched on the calling thread: ×{:.3} (each round's own ratio, median)",
            med(&|r| r[4].0 / r[2].0)
        );
    }
}

/// The `q` quantile (0..1) by the nearest rank.
fn percentile(mut v: Vec<f64>, q: f64) -> f64 {
    v.sort_by(f64::total_cmp);
    v[((v.len() - 1) as f64 * q).round() as usize]
}

/// One thread against `n`, a frame of each in turn, `gap` apart (half of it
/// before each tracker's frame), then back to back: the median and 99th
/// percentile of a frame's call, ms.
fn paced(n: usize, frames: &[Frame], make: &(dyn Fn(usize) -> Tracker + Sync), gap: Duration) {
    let mut trackers = [make(1), make(n)];
    for (name, pause) in [("paced", gap / 2), ("back to back", Duration::ZERO)] {
        let mut lat: [Vec<f64>; 2] = [vec![], vec![]];
        for k in 0..200 {
            for (t, lat) in trackers.iter_mut().zip(&mut lat) {
                std::thread::sleep(pause);
                let f = forth_and_back(frames, k);
                let s = Instant::now();
                t.track_rgb(f.width as usize, f.height as usize, &f.rgb);
                lat.push(s.elapsed().as_secs_f64() * 1e3);
            }
        }
        let [one, many] = lat;
        println!(
            "{name:>13}: one thread {:.3} / {:.3} ms, {n} threads {:.3} / {:.3} ms (median / p99)",
            percentile(one.clone(), 0.5),
            percentile(one, 0.99),
            percentile(many.clone(), 0.5),
            percentile(many, 0.99)
        );
    }
}
