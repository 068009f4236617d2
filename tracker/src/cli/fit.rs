//! `tracker fit IMAGE [--scheme S] [--box x,y,w,h] -o POINTS.pts`: automatic
//! points on a still, by the person-independent fit (detector + face mesh + map).

use std::path::PathBuf;

use clap::Args;
use mimic_formats::{Points, Scheme, SchemePoint};
use mimic_tracker::face::finder::FacePick;
use mimic_tracker::pipeline::FrameView;
use mimic_tracker::source::read_image_rgb;

use super::CliResult;

#[derive(Args)]
pub struct FitArgs {
    /// The image (PNG, JPEG, PNM, BMP).
    pub image: PathBuf,
    /// Landmark scheme of the points: a built-in name (paper38, ibug68) or a
    /// scheme file whose points have iBUG-68 correspondences.
    #[arg(long, default_value = "paper38")]
    pub scheme: String,
    /// Only a face overlapping this box counts (x,y,w,h, pixels); where the
    /// detector finds none there, the box itself is fitted.
    #[arg(long, value_name = "X,Y,W,H", allow_hyphen_values = true)]
    pub r#box: Option<String>,
    /// Which face when there are several: largest or center.
    #[arg(long, default_value = "largest")]
    pub face: String,
    /// Points file to write (.pts: iBUG, 1-based, in the scheme's order; .json:
    /// mimic points; .ljson). Without it, the .pts text goes to standard output.
    #[arg(short, long)]
    pub output: Option<PathBuf>,
    /// Also write the face mesh's 468 vertices (an iBUG .pts of 468 points).
    #[arg(long)]
    pub mesh_out: Option<PathBuf>,
    /// Another landmark map (default: assets/default/fit.npz).
    #[arg(long)]
    pub fit_map: Option<PathBuf>,
    /// Also write what the map's appearance refinement looks at, taken at the
    /// map's own (unrefined) points: the training data of `modeler fit-map
    /// --refine` (a mimic.fit_features NPZ). The map needs `mean_points`.
    #[arg(long)]
    pub features_out: Option<PathBuf>,
}

/// The feature frame of a landmark map: its refinement's layout where it has
/// one, else the default one; it needs the map's `mean_points`.
fn feature_frame(
    map: Option<&std::path::Path>,
) -> Result<mimic_tracker::face::refine::FeatureFrame, String> {
    use mimic_tracker::face::refine::{FeatureFrame, DEFAULT_BINS, DEFAULT_CELL, DEFAULT_PATCH};
    let path = match map {
        Some(p) => p.to_path_buf(),
        None => mimic_tracker::assets::default_fit_map()?,
    };
    let file = mimic_formats::LandmarkMap::read(&path, None).map_err(|e| e.to_string())?;
    let Some(mean) = file.mean_points.clone() else {
        return Err(format!(
            "{}: field 'mean_points': expected the canonical frame of --features-out (a map from modeler fit-map), found none",
            path.display()
        ));
    };
    let (patch, cell, bins) = file
        .refine
        .as_ref()
        .map_or((DEFAULT_PATCH, DEFAULT_CELL, DEFAULT_BINS), |r| {
            (r.patch, r.cell, r.bins)
        });
    FeatureFrame::new(mean, patch, cell, bins).map_err(|e| format!("{}: {e}", path.display()))
}

/// A scheme for the mesh's vertices, named `mediapipe468` (`v0` … `v467`), so
/// that they can travel as an interchange `.pts`.
pub fn mesh_scheme() -> Scheme {
    let mut s = Scheme::ibug68();
    s.name = "mediapipe468".into();
    s.points = (0..mimic_tracker::face::mesh::VERTICES)
        .map(|i| SchemePoint {
            name: format!("v{i}"),
            group: "mesh".into(),
            ibug68: None,
        })
        .collect();
    s.description = "MediaPipe Face Mesh vertices".into();
    s.groups = vec!["mesh".into()];
    s.lines = vec![];
    s.mirror = vec![];
    s
}

pub fn run(args: FitArgs) -> CliResult {
    let scheme = Scheme::from_name_or_path(&args.scheme).map_err(|e| e.to_string())?;
    let pick: FacePick = args.face.parse().map_err(|e| format!("--face: {e}"))?;
    let within = match &args.r#box {
        Some(text) => {
            let b: Vec<f64> = text
                .split(',')
                .filter_map(|v| v.trim().parse::<f64>().ok())
                .collect();
            if b.len() != 4 || b[2] <= 0.0 || b[3] <= 0.0 || b.iter().any(|v| !v.is_finite()) {
                return Err(format!(
                    "--box {text}: expected x,y,w,h (four numbers, w and h > 0)"
                ));
            }
            Some([b[0], b[1], b[0] + b[2], b[1] + b[3]])
        }
        None => None,
    };
    let finder = mimic_tracker::assets::face_finder(args.fit_map.as_deref())?;
    let features = match &args.features_out {
        Some(_) => Some(feature_frame(args.fit_map.as_deref())?),
        None => None,
    };
    let frame = read_image_rgb(&args.image).map_err(|e| e.to_string())?;
    let view = FrameView::Rgb {
        width: frame.width as usize,
        height: frame.height as usize,
        data: &frame.rgb,
    };
    let fit = finder
        .find(&view, pick, within)
        .map_err(|e| format!("{}: {e}", args.image.display()))?
        .ok_or_else(|| format!("{}: no face found", args.image.display()))?;
    if fit.mesh.presence < 0.5 {
        return Err(format!(
            "{}: no face found{} (the fit's face-presence score is {:.2})",
            args.image.display(),
            if within.is_some() { " in --box" } else { "" },
            fit.mesh.presence
        ));
    }
    let placed = scheme
        .from_ibug68(&fit.points68)
        .map_err(|e| format!("--scheme {}: {e}", scheme.name))?;
    let points = Points::new(scheme.clone(), placed);
    match &args.output {
        Some(p) => points.write_any(p).map_err(|e| e.to_string())?,
        None => {
            let bytes = points.to_pts_bytes("<stdout>").map_err(|e| e.to_string())?;
            print!("{}", String::from_utf8_lossy(&bytes));
        }
    }
    if let (Some(p), Some(features)) = (&args.features_out, &features) {
        let mapped = finder.map().apply(&fit.mesh.vertices);
        let f = features.features(&view, &mapped).ok_or_else(|| {
            format!(
                "{}: the fitted points cannot be aligned",
                args.image.display()
            )
        })?;
        let (patch, cell, bins) = features.layout();
        let t = f.to_frame;
        mimic_formats::FitFeatures {
            scheme: Scheme::ibug68(),
            patch,
            cell,
            bins,
            features: f.values.iter().map(|&v| v as f64).collect(),
            points: f.points,
            to_image: [t.a, t.b, t.tx, t.ty],
        }
        .write(p)
        .map_err(|e| e.to_string())?;
    }
    if let Some(p) = &args.mesh_out {
        let mesh = Points::new(
            mesh_scheme(),
            fit.mesh.vertices.iter().map(|v| [v[0], v[1]]).collect(),
        );
        mesh.write_pts(p).map_err(|e| e.to_string())?;
    }
    let d = fit
        .detection
        .as_ref()
        .map_or("no detection, the box itself".to_string(), |d| {
            format!(
                "face at {:.0},{:.0} {:.0}×{:.0} (detector score {:.2})",
                d.bbox[0],
                d.bbox[1],
                d.width(),
                d.height(),
                d.score
            )
        });
    eprintln!(
        "{}: {d}; {} points ({}) fitted, face presence {:.2}, eye-corner distance {:.0} px{}",
        args.image.display(),
        scheme.len(),
        scheme.name,
        fit.mesh.presence,
        fit.eye_distance(),
        args.output
            .as_ref()
            .map_or(String::new(), |p| format!(" → {}", p.display()))
    );
    Ok(())
}
