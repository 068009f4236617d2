//! The benchmark's sections for anyone out of the box: the person-independent
//! defaults on people they were not built from.
//!
//! - `people`: every clip of DATA/people/videos, franck and hamilton, no
//!   enrollment, no start; NME against the dlib reference (a reference, not the
//!   truth), failures, the mean once enrolled, the honesty of the confidence.
//! - `fit`: `tracker fit` on the 16 human-annotated stills (never used to build
//!   the fit), against the human points; the candidates side by side.
//! - `detect`: the face detector's recall on every face with an eye-corner
//!   distance ≥ 40 px (the stills, the people stills, every 10th frame of the
//!   people clips) and its time at 640×480.
//!
//! The split is fixed. The defaults (scripts/make_defaults) are built from the
//! people stills whose person appears in none of the people videos, and the
//! fit's appearance refinement also from every 4th frame of those videos. So a
//! people clip is tracked with a fit that left its person out: the people
//! clips are split by person into three folds (`assets/bench/folds.json`), and
//! a clip of fold K is tracked with `assets/bench/fit_heldout_K.npz`, whose
//! refinement learnt from the stills and the other folds' clips. franck,
//! hamilton and the human stills are in nothing the defaults learnt from; they
//! are tracked and fitted with the defaults themselves.

use std::path::{Path, PathBuf};
use std::time::Instant;

use mimic_formats::{Points, Ref68, Scheme};
use mimic_tracker::auto::Mode;
use mimic_tracker::face::finder::FacePick;
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::load::{load_tracker, ModelChoice, TrackerFiles};
use mimic_tracker::metrics::{eye_corners, inner_points, nme};
use mimic_tracker::pipeline::{enroll_jets, FrameView, Reference, Tracker, TrackerParams};
use mimic_tracker::source::{read_image_rgb, Frame};
use serde_json::{json, Value};

use crate::{open_video, write_csv, BenchArgs, CliResult};

/// A frame is off when its NME against the reference exceeds this.
const OFF: f64 = 0.08;
/// Below this confidence a found frame counts as "unsure" (formats/SPEC.md, track).
const SURE: f32 = 0.5;

fn view(f: &Frame) -> FrameView<'_> {
    FrameView::from(f)
}

/// The clips of the section: the people videos, then franck and hamilton.
fn clips(data: &Path) -> Vec<(String, PathBuf, PathBuf)> {
    let mut out = vec![];
    let dir = data.join("people/videos");
    if let Ok(rd) = std::fs::read_dir(&dir) {
        let mut names: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "mp4"))
            .collect();
        names.sort();
        for p in names {
            let stem = p
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            out.push((
                stem.clone(),
                p.clone(),
                dir.join(format!("{stem}.ref68.csv")),
            ));
        }
    }
    for (name, file) in [("franck", "franck.webm"), ("hamilton", "hamilton.mp4")] {
        let p = data.join("video").join(file);
        if p.exists() {
            out.push((
                name.into(),
                p,
                data.join("video").join(format!("{name}.ref68.csv")),
            ));
        }
    }
    out
}

/// The counts and sums of one clip, frame by frame.
#[derive(Default)]
struct ClipTally {
    with_face: u64,
    found: u64,
    fails: u64,
    ok_found: u64,
    sum: f64,
    sum_inner: f64,
    late_sum: f64,
    late_n: u64,
    off: u64,
    off_flagged: u64,
    sure: u64,
    sure_off: u64,
    jets_s: f64,
    jets_n: u64,
    fit_s: f64,
    fit_n: u64,
    tracked: u64,
}

impl ClipTally {
    /// A frame's time, on the fit's account when the fit or detector ran.
    fn time(&mut self, r: &mimic_tracker::pipeline::FrameResult, seconds: f64) {
        if r.times.fit_ms > 0.0 || r.times.detect_ms > 0.0 {
            self.fit_s += seconds;
            self.fit_n += 1;
        } else {
            self.jets_s += seconds;
            self.jets_n += 1;
        }
    }

    /// A frame with a reference face: its NME over all points (`e`) and the inner
    /// ones (`ei`), ∞ when lost; `late`: past the clip's enrolment period.
    fn score(&mut self, r: &mimic_tracker::pipeline::FrameResult, e: f64, ei: f64, late: bool) {
        self.with_face += 1;
        if r.success {
            self.found += 1;
            self.sum += e;
            self.sum_inner += ei;
            self.ok_found += (e <= OFF) as u64;
        }
        self.fails += (e.is_nan() || e > OFF) as u64;
        if late {
            self.late_n += 1;
            self.late_sum += if e.is_finite() { e } else { OFF };
        }
        let is_sure = r.success && r.confidence >= SURE;
        if r.success && e > OFF {
            self.off += 1;
            self.off_flagged += !is_sure as u64;
        }
        if is_sure {
            self.sure += 1;
            self.sure_off += (e > OFF) as u64;
        }
    }

    fn report(&self, total: usize, late_from: usize, views_learnt: usize) -> Value {
        let ratio = |a: u64, b: u64| {
            if b > 0 {
                json!(a as f64 / b as f64)
            } else {
                json!(null)
            }
        };
        let t = self;
        json!({
            "frames": total,
            "frames_with_reference_face": t.with_face,
            "found_rate": ratio(t.found, t.with_face),
            "mean_nme": if t.found > 0 { json!(t.sum / t.found as f64) } else { json!(null) },
            "mean_nme_inner": if t.found > 0 { json!(t.sum_inner / t.found as f64) } else { json!(null) },
            "failure_rate": ratio(t.fails, t.with_face),
            "found_and_within_0_08": ratio(t.ok_found, t.found),
            "late_from_frame": late_from,
            "mean_nme_late": if t.late_n > 0 { json!(t.late_sum / t.late_n as f64) } else { json!(null) },
            "off_frames": t.off,
            "off_frames_flagged": ratio(t.off_flagged, t.off),
            "sure_frames": t.sure,
            "sure_frames_off": ratio(t.sure_off, t.sure),
            "frames_by_own_jets": ratio(t.tracked, total as u64),
            "views_learnt": views_learnt,
            "fps_jets_frames": if t.jets_s > 0.0 { json!(t.jets_n as f64 / t.jets_s) } else { json!(null) },
            "fit_frames": t.fit_n,
            "ms_per_fit_frame": if t.fit_n > 0 { json!(1e3 * t.fit_s / t.fit_n as f64) } else { json!(null) },
        })
    }
}

/// The held-out fits: each people clip's file stem and the fit that never saw
/// its person (`assets/bench/folds.json`, written by scripts/make_defaults).
fn held_out_fits() -> CliResult<(PathBuf, std::collections::HashMap<String, PathBuf>)> {
    let default = mimic_tracker::assets::default_fit_map()?;
    let dir = default
        .parent()
        .and_then(Path::parent)
        .ok_or("the default fit map has no folder")?
        .join("bench");
    let path = dir.join("folds.json");
    let bad = |what: &str| {
        format!(
            "{}: {what}; remake it with scripts/make_defaults",
            path.display()
        )
    };
    let text = std::fs::read_to_string(&path).map_err(|e| bad(&format!("cannot read: {e}")))?;
    let v: Value = serde_json::from_str(&text).map_err(|e| bad(&format!("not JSON: {e}")))?;
    if v["format"] != "mimic.bench_folds" || v["version"] != 1 {
        return Err(bad("expected format mimic.bench_folds, version 1"));
    }
    let folds = v["folds"]
        .as_array()
        .ok_or_else(|| bad("field 'folds': expected a list"))?;
    let mut out = std::collections::HashMap::new();
    for (k, fold) in folds.iter().enumerate() {
        let fit = fold["fit"]
            .as_str()
            .ok_or_else(|| bad(&format!("folds[{k}].fit: expected a file name")))?;
        let fit = dir.join(fit);
        if !fit.is_file() {
            return Err(bad(&format!("folds[{k}].fit: {} not found", fit.display())));
        }
        let clips = fold["clips"]
            .as_array()
            .ok_or_else(|| bad(&format!("folds[{k}].clips: expected a list")))?;
        for c in clips {
            let c = c
                .as_str()
                .ok_or_else(|| bad(&format!("folds[{k}].clips: expected clip names")))?;
            out.insert(c.to_string(), fit.clone());
        }
    }
    Ok((path, out))
}

/// One clip with the defaults (`fit_map`: its held-out fit), as `tracker track
/// clip` runs it.
fn people_clip(
    args: &BenchArgs,
    name: &str,
    video: &Path,
    reference: &Path,
    fit_map: Option<&Path>,
) -> CliResult<Value> {
    let reference = Ref68::read(reference).map_err(|e| e.to_string())?;
    let loaded = load_tracker(
        &TrackerFiles {
            fit: true,
            model: ModelChoice::Default,
            fit_map: fit_map.map(Path::to_path_buf),
            ..TrackerFiles::default()
        },
        TrackerParams::default(),
    )?;
    let scheme = loaded.scheme.clone();
    let mut tracker = loaded.tracker;
    let eyes = eye_corners(&scheme).ok_or("the default scheme names no eye corners")?;
    let all: Vec<usize> = (0..scheme.len()).collect();
    let inner = inner_points(&scheme);
    let mut src = open_video(video)?;
    let total = reference.frames.len();
    let late_from = if total >= 500 { 250 } else { total / 2 };
    let mut tally = ClipTally::default();
    let mut rows = vec![];
    if args.ahead {
        tracker.set_threads(2).map_err(|e| e.to_string())?;
    }
    let mut next = src.next_frame().map_err(|e| e.to_string())?;
    while let Some(f) = next {
        next = src.next_frame().map_err(|e| e.to_string())?;
        let t = Instant::now();
        let ahead = next.as_ref().filter(|_| args.ahead).map(view);
        let (r, auto) = tracker.track_view_ahead(view(&f), ahead);
        tally.time(&r, t.elapsed().as_secs_f64());
        let mode = auto.as_ref().map_or(Mode::Tracked, |a| a.mode);
        tally.tracked += (mode == Mode::Tracked) as u64;
        let Some(rf) = reference.frames.get(f.index as usize) else {
            continue;
        };
        if !rf.found {
            continue;
        }
        let truth = scheme.from_ibug68(&rf.points).map_err(|e| e.to_string())?;
        let error_over = |points: &[usize]| {
            if r.success {
                nme(&r.points, &truth, points, eyes)
            } else {
                f64::INFINITY
            }
        };
        let (e, ei) = (error_over(&all), error_over(&inner));
        tally.score(&r, e, ei, f.index as usize >= late_from);
        let (verified, corrected, dis, jets_conf) =
            auto.as_ref().map_or((false, false, None, None), |a| {
                (a.verified, a.corrected, a.disagreement, a.jets_confidence)
            });
        // Where the fit checked the jets: how far each of the two was off.
        let (jets_nme, fit_nme) =
            auto.as_ref()
                .and_then(|a| a.checked.as_ref())
                .map_or((f64::NAN, f64::NAN), |c| {
                    (
                        nme(&c.jets, &truth, &all, eyes),
                        nme(&c.fit, &truth, &all, eyes),
                    )
                });
        rows.push(format!(
            "{},{:.5},{},{:.3},{:?},{},{},{:.4},{:.4},{:.3},{:.2},{:.5},{:.5}",
            f.index,
            e,
            r.success as u8,
            r.confidence,
            mode,
            verified as u8,
            corrected as u8,
            dis.unwrap_or(f64::NAN),
            r.median_similarity,
            jets_conf.unwrap_or(f32::NAN),
            r.times.fit_ms + r.times.detect_ms,
            jets_nme,
            fit_nme
        ));
    }
    write_csv(
        &args.output.join(format!("people_{name}.csv")),
        "frame,nme,success,confidence,mode,verified,corrected,disagreement,median_similarity,jets_confidence,fit_ms,jets_nme,fit_nme",
        &rows,
    )?;
    let mut report = tally.report(total, late_from, tracker.views().len());
    report["fit_map"] = json!(fit_map.map_or("default".into(), |p| p
        .file_name()
        .unwrap_or_default()
        .to_string_lossy()
        .to_string()));
    Ok(report)
}

pub fn people(args: &BenchArgs) -> CliResult<Value> {
    let mut out = serde_json::Map::new();
    let (mut off, mut flagged, mut sure, mut sure_off) = (0.0, 0.0, 0.0, 0.0);
    let (folds, held_out) = held_out_fits()?;
    let people_dir = args.data.join("people/videos");
    for (name, video, reference) in clips(&args.data) {
        if !reference.exists() {
            eprintln!("bench: people: {name}: no reference track, skipped");
            continue;
        }
        // A people clip's frames are in the default fit's training: only a fit
        // that left its person out may track it here.
        let fit_map = if video.starts_with(&people_dir) {
            Some(held_out.get(&name).ok_or_else(|| {
                format!(
                    "bench: people: {name} is in no fold of {}, and the default fit learnt from its frames; remake the folds with scripts/make_defaults",
                    folds.display()
                )
            })?)
        } else {
            None
        };
        eprintln!(
            "bench: people {name} (fit {})",
            fit_map.map_or("default".into(), |p| p.display().to_string())
        );
        let r = people_clip(
            args,
            &name,
            &video,
            &reference,
            fit_map.map(PathBuf::as_path),
        )?;
        let n = |k: &str| r[k].as_f64().unwrap_or(0.0);
        off += n("off_frames");
        flagged += n("off_frames") * n("off_frames_flagged");
        sure += n("sure_frames");
        sure_off += n("sure_frames") * n("sure_frames_off");
        out.insert(name, r);
    }
    let worst = |k: &str, skip_hamilton: bool| {
        out.iter()
            .filter(|(n, _)| !(skip_hamilton && n.as_str() == "hamilton"))
            .filter_map(|(_, v)| v[k].as_f64())
            .fold(f64::NAN, f64::max)
    };
    let summary = json!({
        "clips": out.len(),
        "worst_mean_nme": worst("mean_nme", true),
        "worst_failure_rate": worst("failure_rate", true),
        "worst_mean_nme_late": worst("mean_nme_late", true),
        "off_frames_flagged": if off > 0.0 { json!(flagged / off) } else { json!(null) },
        // The targets hold per clip: the worst clip beside the pooled figure.
        "worst_off_frames_flagged": out.values().filter_map(|v| v["off_frames_flagged"].as_f64()).fold(f64::NAN, f64::min),
        "worst_sure_frames_off": worst("sure_frames_off", false),
        "sure_frames_off": if sure > 0.0 { json!(sure_off / sure) } else { json!(null) },
        "note": "worst_mean_nme, worst_failure_rate and worst_mean_nme_late leave hamilton out (it has its own target); off_frames_flagged and sure_frames_off pool every clip, their worst_* are per clip",
    });
    Ok(json!({"clips": Value::Object(out), "summary": summary}))
}

// ---------------------------------------------------------------------------
// The fit on the human-annotated stills

fn stills_list(data: &Path) -> Vec<(PathBuf, PathBuf)> {
    let dir = data.join("stills");
    let mut out = vec![];
    if let Ok(rd) = std::fs::read_dir(&dir) {
        let mut pts: Vec<PathBuf> = rd
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "pts"))
            .collect();
        pts.sort();
        for p in pts {
            let stem = p
                .file_stem()
                .unwrap_or_default()
                .to_string_lossy()
                .to_string();
            let img = ["jpg", "png", "ppm"]
                .iter()
                .map(|e| dir.join(format!("{stem}.{e}")))
                .find(|q| q.exists());
            if let Some(img) = img {
                out.push((img, p));
            }
        }
    }
    out
}

/// The training faces of the defaults (as scripts/make_defaults picks them):
/// people stills whose person appears in none of the people videos.
fn training_faces(data: &Path) -> CliResult<Vec<(PathBuf, PathBuf)>> {
    let root = data.join("people");
    let text = std::fs::read_to_string(root.join("MANIFEST.json"))
        .map_err(|e| format!("{}: {e}", root.join("MANIFEST.json").display()))?;
    let m: Value = serde_json::from_str(&text).map_err(|e| format!("people/MANIFEST.json: {e}"))?;
    let entries = m["entries"].as_array().cloned().unwrap_or_default();
    let in_videos: std::collections::HashSet<String> = entries
        .iter()
        .filter(|e| e["kind"] == "video")
        .filter_map(|e| e["person_cluster"].as_str().map(String::from))
        .collect();
    Ok(entries
        .iter()
        .filter(|e| {
            e["kind"] == "still"
                && e["person_cluster"]
                    .as_str()
                    .is_some_and(|c| !in_videos.contains(c))
        })
        .filter_map(|e| {
            Some((
                root.join(e["file"].as_str()?),
                root.join(e["pts"].as_str()?),
            ))
        })
        .collect())
}

/// Candidate B: a generic bunch graph (Wiskott's elastic bunch graph matching):
/// the training faces' jets per point, the best one counts, the shape held by the
/// generic model; placed by the detector's eyes and matched for a few passes.
struct BunchGraph {
    tracker: Tracker,
    /// The reference shape's eye centres (region pixels), to place it on a detection.
    eyes: ([f64; 2], [f64; 2]),
}

impl BunchGraph {
    fn build(data: &Path, scheme: &Scheme) -> CliResult<BunchGraph> {
        let params = TrackerParams {
            adapt: false,
            mouth: false,
            ..TrackerParams::default()
        };
        let gabor = GaborParams::default();
        let mut views = vec![];
        for (img, pts) in training_faces(data)? {
            let frame = read_image_rgb(&img).map_err(|e| e.to_string())?;
            let points = Points::read_pts(&pts, Some(scheme))
                .map_err(|e| e.to_string())?
                .placed()
                .ok_or("unplaced points")?;
            let gray = mimic_tracker::image::GrayImage::from_rgb8(
                frame.width as usize,
                frame.height as usize,
                &frame.rgb,
            );
            if let Ok((jets, _)) = enroll_jets(&gray, &points, &params, &gabor) {
                views.push((jets, points));
            }
        }
        if views.is_empty() {
            return Err("no training faces for the bunch graph".into());
        }
        let mut reference = Reference::new(&views, &params).map_err(|e| e.to_string())?;
        // The graph's shape: the training faces' mean (aligned), not one face's.
        let first = reference.shape.clone();
        let mut mean = vec![[0.0; 2]; first.len()];
        for (_, p) in &views {
            let a = mimic_tracker::align::align(p, &first).map_err(|e| e.to_string())?;
            for (m, q) in mean.iter_mut().zip(a.apply_all(p)) {
                m[0] += q[0] / views.len() as f64;
                m[1] += q[1] / views.len() as f64;
            }
        }
        reference.shape = mean;
        let model = mimic_tracker::assets::find(&format!("model_{}.npz", scheme.name))
            .or_else(|| mimic_tracker::assets::find(mimic_tracker::assets::MODEL))
            .and_then(|p| mimic_formats::ExpressionModel::read(p, Some(scheme)).ok())
            .and_then(|m| mimic_tracker::convert::expression_model(&m).ok());
        let params = TrackerParams {
            recentre_model: false,
            ..params
        };
        let tracker = Tracker::new(reference, model, params, gabor).map_err(|e| e.to_string())?;
        let s = &tracker.reference().shape;
        let c = |ix: &[usize]| {
            [
                ix.iter().map(|&i| s[i][0]).sum::<f64>() / ix.len() as f64,
                ix.iter().map(|&i| s[i][1]).sum::<f64>() / ix.len() as f64,
            ]
        };
        let eyes = (
            c(&(36..42).collect::<Vec<_>>()),
            c(&(42..48).collect::<Vec<_>>()),
        );
        Ok(BunchGraph { tracker, eyes })
    }

    /// The points on a still: the graph placed by the detection's eye keypoints.
    fn fit(
        &mut self,
        frame: &Frame,
        det: &mimic_tracker::face::blazeface::Detection,
    ) -> Vec<[f64; 2]> {
        let from = [self.eyes.0, self.eyes.1];
        let to = [det.keypoints[0], det.keypoints[1]];
        let place = mimic_tracker::align::align(&from, &to)
            .unwrap_or(mimic_tracker::align::Similarity::IDENTITY);
        let start = place.apply_all(&self.tracker.reference().shape.clone());
        let _ = self.tracker.init(&start);
        let mut points = start;
        for _ in 0..4 {
            let r = self
                .tracker
                .track_rgb(frame.width as usize, frame.height as usize, &frame.rgb);
            points = r.points;
        }
        points
    }
}

pub fn fit(args: &BenchArgs) -> CliResult<Value> {
    let finder = mimic_tracker::assets::face_finder(None)?;
    let ibug = Scheme::ibug68();
    let inner = inner_points(&ibug);
    let mut bunch = BunchGraph::build(&args.data, &ibug)?;
    let table_map = {
        let ix: Vec<Vec<usize>> = TABLE.iter().map(|r| r.to_vec()).collect();
        let w: Vec<Vec<f64>> = TABLE
            .iter()
            .map(|r| vec![1.0 / r.len() as f64; r.len()])
            .collect();
        mimic_tracker::face::map::LandmarkMap::new(ix, w)?
    };
    let mut per = serde_json::Map::new();
    let (mut learnt, mut table, mut graph, mut missed) = (vec![], vec![], vec![], 0);
    let mut unrefined = vec![];
    let mut times = vec![];
    for (img, pts) in stills_list(&args.data) {
        let name = img
            .file_name()
            .unwrap_or_default()
            .to_string_lossy()
            .to_string();
        let frame = read_image_rgb(&img).map_err(|e| e.to_string())?;
        let truth = Points::read_pts(&pts, Some(&ibug))
            .map_err(|e| e.to_string())?
            .placed()
            .ok_or("unplaced")?;
        let t = Instant::now();
        let found = finder.find(&view(&frame), FacePick::Largest, None)?;
        times.push(t.elapsed().as_secs_f64() * 1e3);
        let Some(f) = found.filter(|f| f.mesh.presence >= 0.5) else {
            missed += 1;
            per.insert(name, json!({"found": false}));
            continue;
        };
        let e_learnt = nme(&f.points68, &truth, &inner, (36, 45));
        let e_table = nme(&table_map.apply(&f.mesh.vertices), &truth, &inner, (36, 45));
        // The same map without its appearance refinement.
        let e_unrefined = nme(
            &finder.map().apply(&f.mesh.vertices),
            &truth,
            &inner,
            (36, 45),
        );
        let e_graph = match &f.detection {
            Some(d) => nme(&bunch.fit(&frame, d), &truth, &inner, (36, 45)),
            None => f64::NAN,
        };
        learnt.push(e_learnt);
        unrefined.push(e_unrefined);
        table.push(e_table);
        graph.push(e_graph);
        per.insert(
            name,
            json!({"found": true, "mesh_learnt_map": e_learnt, "mesh_learnt_map_unrefined": e_unrefined, "mesh_published_table": e_table, "bunch_graph": e_graph}),
        );
    }
    let mean = |v: &[f64]| v.iter().sum::<f64>() / v.len().max(1) as f64;
    let n = learnt.len() + missed;
    Ok(json!({
        "stills": n,
        "missed": missed,
        "inner49_mean_nme": {
            "mesh_learnt_map (default)": mean(&learnt),
            "mesh_learnt_map_unrefined": mean(&unrefined),
            "mesh_published_table": mean(&table),
            "bunch_graph": mean(&graph),
        },
        "ms_per_still_median": crate::median_of(times),
        "per_still": Value::Object(per),
        "note": "human points of ../shared/data/stills, none used to build the fit; inner 49 = iBUG 68 without the jaw and the inner mouth corners",
    }))
}

/// The published one-to-one table (Peizhi Yan, Mediapipe_2_Dlib_Landmarks), the
/// fit map's starting point, to show what learning the map adds.
const TABLE: [&[usize]; 68] = [
    &[127],
    &[234],
    &[93],
    &[132, 58],
    &[58, 172],
    &[136],
    &[150],
    &[176],
    &[152],
    &[400],
    &[379],
    &[365],
    &[397, 288],
    &[361],
    &[323],
    &[454],
    &[356],
    &[70],
    &[63],
    &[105],
    &[66],
    &[107],
    &[336],
    &[296],
    &[334],
    &[293],
    &[300],
    &[168, 6],
    &[197, 195],
    &[5],
    &[4],
    &[75],
    &[97],
    &[2],
    &[326],
    &[305],
    &[33],
    &[160],
    &[158],
    &[133],
    &[153],
    &[144],
    &[362],
    &[385],
    &[387],
    &[263],
    &[373],
    &[380],
    &[61],
    &[39],
    &[37],
    &[0],
    &[267],
    &[269],
    &[291],
    &[321],
    &[314],
    &[17],
    &[84],
    &[91],
    &[78],
    &[82],
    &[13],
    &[312],
    &[308],
    &[317],
    &[14],
    &[87],
];

// ---------------------------------------------------------------------------
// The detector

pub fn detect(args: &BenchArgs) -> CliResult<Value> {
    let finder = mimic_tracker::assets::face_finder(None)?;
    // (source, eye-corner distance, true eye centre) of every face that counts.
    let mut faces: Vec<(String, Frame, Vec<[f64; 2]>)> = vec![];
    for (img, pts) in stills_list(&args.data) {
        let frame = read_image_rgb(&img).map_err(|e| e.to_string())?;
        let p = Points::read_pts(&pts, Some(&Scheme::ibug68()))
            .map_err(|e| e.to_string())?
            .placed()
            .ok_or("unplaced")?;
        faces.push((img.display().to_string(), frame, p));
    }
    let root = args.data.join("people");
    if let Ok(text) = std::fs::read_to_string(root.join("MANIFEST.json")) {
        let m: Value =
            serde_json::from_str(&text).map_err(|e| format!("people/MANIFEST.json: {e}"))?;
        for e in m["entries"].as_array().cloned().unwrap_or_default() {
            if e["kind"] == "still" {
                let (Some(f), Some(p)) = (e["file"].as_str(), e["pts"].as_str()) else {
                    continue;
                };
                let frame = read_image_rgb(&root.join(f)).map_err(|e| e.to_string())?;
                let pts = Points::read_pts(root.join(p), Some(&Scheme::ibug68()))
                    .map_err(|e| e.to_string())?
                    .placed()
                    .ok_or("unplaced")?;
                faces.push((format!("people/{p}"), frame, pts));
            }
        }
    }
    let mut video_faces = 0;
    for (name, video, reference) in clips(&args.data)
        .into_iter()
        .filter(|(n, _, _)| n != "franck" && n != "hamilton")
    {
        let reference = Ref68::read(&reference).map_err(|e| e.to_string())?;
        let mut src = open_video(&video)?;
        while let Some(f) = src.next_frame().map_err(|e| e.to_string())? {
            if f.index % 10 != 0 {
                continue;
            }
            if let Some(rf) = reference.frames.get(f.index as usize).filter(|r| r.found) {
                faces.push((format!("{name}#{}", f.index), f.clone(), rf.points.clone()));
                video_faces += 1;
            }
        }
    }
    let (mut counted, mut missed) = (0, vec![]);
    for (name, frame, pts) in &faces {
        let eye = (pts[36][0] - pts[45][0]).hypot(pts[36][1] - pts[45][1]);
        if eye < 40.0 {
            continue;
        }
        counted += 1;
        // Stills as `tracker fit` and the annotator look at them; video frames as the tracker does.
        let dets = if name.contains('#') {
            finder.detect(&view(frame))?
        } else {
            finder.detect_all(&view(frame))?
        };
        // Found: a detection whose box holds both true eye centres.
        let c = |ix: std::ops::Range<usize>| {
            let n = ix.len() as f64;
            let s = ix.fold([0.0, 0.0], |a, i| [a[0] + pts[i][0], a[1] + pts[i][1]]);
            [s[0] / n, s[1] / n]
        };
        let (er, el) = (c(36..42), c(42..48));
        let inside = |b: &[f64; 4], p: [f64; 2]| {
            p[0] >= b[0] && p[0] <= b[2] && p[1] >= b[1] && p[1] <= b[3]
        };
        if !dets
            .iter()
            .any(|d| inside(&d.bbox, er) && inside(&d.bbox, el))
        {
            missed.push(name.clone());
        }
    }
    // Time at 640×480: a frame of a people clip letterboxed into 640×480.
    let mut times = vec![];
    if let Some((_, frame, _)) = faces.iter().find(|(n, _, _)| n.contains('#')) {
        let mut big = vec![0u8; 640 * 480 * 3];
        for y in 0..(frame.height as usize).min(480) {
            for x in 0..(frame.width as usize).min(640) {
                let (s, d) = (3 * (y * frame.width as usize + x), 3 * (y * 640 + x));
                big[d..d + 3].copy_from_slice(&frame.rgb[s..s + 3]);
            }
        }
        let v = FrameView::Rgb {
            width: 640,
            height: 480,
            data: &big,
        };
        for _ in 0..21 {
            let t = Instant::now();
            let _ = finder.detect(&v)?;
            times.push(t.elapsed().as_secs_f64() * 1e3);
        }
    }
    Ok(json!({
        "faces_with_eye_distance_ge_40px": counted,
        "of_which_video_frames": video_faces,
        "missed": missed.len(),
        "missed_faces": missed,
        "recall": if counted > 0 { json!(1.0 - missed.len() as f64 / counted as f64) } else { json!(null) },
        "ms_per_detection_640x480_median": if times.is_empty() { json!(null) } else { json!(crate::median_of(times)) },
        "note": "found = a detection whose box holds both eye centres of the reference; stills: every face (detect_all: both graphs, tiles on large photos); videos: every 10th frame, the tracker's detection; time: the tracker's detection, one thread",
    }))
}

pub fn markdown(r: &Value) -> String {
    let f = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.4}"))
            .unwrap_or_else(|| "–".into())
    };
    let pc = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{:.1}%", 100.0 * x))
            .unwrap_or_else(|| "–".into())
    };
    let f0 = |v: &Value| {
        v.as_f64()
            .map(|x| format!("{x:.0}"))
            .unwrap_or_else(|| "–".into())
    };
    let mut s = String::new();
    if let Some(p) = r["people"].as_object() {
        s.push_str("## Anyone, out of the box (defaults, no enrollment, no start; against the dlib reference)\n\n");
        s.push_str("| clip | frames | found | mean NME | inner | failures | mean once enrolled (from) | off frames flagged | sure frames off | frames by own jets | views | jets fps | fit frames (ms) |\n|---|---|---|---|---|---|---|---|---|---|---|---|---|\n");
        if let Some(clips) = p["clips"].as_object() {
            for (k, v) in clips {
                s.push_str(&format!(
                    "| {k} | {} | {} | {} | {} | {} | {} ({}) | {} of {} | {} of {} | {} | {} | {} | {} ({}) |\n",
                    v["frames"],
                    pc(&v["found_rate"]),
                    f(&v["mean_nme"]),
                    f(&v["mean_nme_inner"]),
                    pc(&v["failure_rate"]),
                    f(&v["mean_nme_late"]),
                    v["late_from_frame"],
                    pc(&v["off_frames_flagged"]),
                    v["off_frames"],
                    pc(&v["sure_frames_off"]),
                    v["sure_frames"],
                    pc(&v["frames_by_own_jets"]),
                    v["views_learnt"],
                    f0(&v["fps_jets_frames"]),
                    v["fit_frames"],
                    f0(&v["ms_per_fit_frame"])
                ));
            }
        }
        let sm = &p["summary"];
        s.push_str(&format!(
            "\nWorst clip (hamilton aside): mean NME {}, failures {}, mean once enrolled {}. Pooled over every clip: off frames (NME > 0.08) reported lost or unsure: {}; sure frames (confidence ≥ 0.5) that are off: {}.\n\n",
            f(&sm["worst_mean_nme"]), pc(&sm["worst_failure_rate"]), f(&sm["worst_mean_nme_late"]), pc(&sm["off_frames_flagged"]), pc(&sm["sure_frames_off"])
        ));
    }
    if r["fit"].is_object() {
        let x = &r["fit"]["inner49_mean_nme"];
        s.push_str(&format!(
            "## tracker fit on the human-annotated stills (inner 49 mean NME)\n\n| fit | mean NME |\n|---|---|\n| face mesh + learnt map + appearance refinement (default) | {} |\n| face mesh + learnt map, unrefined | {} |\n| face mesh + published table | {} |\n| generic bunch graph (people's jets, EBGM) | {} |\n\n{} stills, {} missed, {} ms a still (median).\n\n",
            f(&x["mesh_learnt_map (default)"]), f(&x["mesh_learnt_map_unrefined"]), f(&x["mesh_published_table"]), f(&x["bunch_graph"]), r["fit"]["stills"], r["fit"]["missed"], f0(&r["fit"]["ms_per_still_median"])
        ));
    }
    if r["detect"].is_object() {
        let d = &r["detect"];
        s.push_str(&format!(
            "## Face detector\n\nFaces with an eye-corner distance ≥ 40 px: {} ({} video frames); missed: {}; {} ms a detection at 640×480 (median, one thread).\n\n",
            d["faces_with_eye_distance_ge_40px"], d["of_which_video_frames"], d["missed"], f(&d["ms_per_detection_640x480_median"])
        ));
    }
    s
}
