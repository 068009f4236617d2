//! `tracker enroll IMAGE --points POINTS -o ENROLLMENT`.

use std::path::PathBuf;

use clap::Args;
use mimic_formats::{Enrollment, EnrollmentView, Points, Scheme};
use mimic_tracker::gabor::GaborParams;
use mimic_tracker::image::GrayImage;
use mimic_tracker::pipeline::{enroll_jets, TrackerParams};
use mimic_tracker::source::{read_image_rgb, InputSpec};

use super::CliResult;

#[derive(Args)]
pub struct EnrollArgs {
    /// The image (or, with --frame, the video) the points were marked on; with
    /// --auto, the video.
    pub image: PathBuf,
    /// The marked points: a mimic points file, iBUG .pts or menpo .ljson, in the
    /// scheme, or an iBUG-68 .pts for any scheme with iBUG-68 correspondences.
    #[arg(long, required_unless_present = "auto", conflicts_with = "auto")]
    pub points: Option<PathBuf>,
    /// No points: track the video (file, folder or camera:N) with the
    /// person-independent fit and enroll the person from the frames it trusts
    /// (frontal, neutral, a sure fit), as `tracker track` does on the fly.
    #[arg(long, conflicts_with_all = ["frame", "append"])]
    pub auto: bool,
    /// With --auto: look at most at this many frames.
    #[arg(long, default_value_t = 300, requires = "auto")]
    pub frames: u64,
    /// Landmark scheme: a built-in name (paper38, ibug68) or a scheme file.
    #[arg(long, default_value = "paper38")]
    pub scheme: String,
    /// Take this frame (0-based) of a video instead of an image.
    #[arg(long)]
    pub frame: Option<u64>,
    /// Who the image shows (stored with the view).
    #[arg(long, default_value = "")]
    pub person: String,
    /// Add the view to an existing enrollment (a "bunch" of several views) instead
    /// of writing a new one.
    #[arg(long)]
    pub append: bool,
    /// Where to write the enrollment (.npz).
    #[arg(short, long)]
    pub output: PathBuf,
}

/// The frame to enroll from: an image, or frame N of a video.
fn load_frame(
    image: &std::path::Path,
    frame: Option<u64>,
) -> CliResult<mimic_tracker::source::Frame> {
    match frame {
        None => read_image_rgb(image).map_err(|e| e.to_string()),
        Some(n) => {
            let spec = InputSpec::parse(&image.display().to_string()).map_err(|e| e.to_string())?;
            let mut source = mimic_tracker::source::open(&spec, 25.0).map_err(|e| e.to_string())?;
            loop {
                match source.next_frame().map_err(|e| e.to_string())? {
                    Some(f) if f.index == n => return Ok(f),
                    Some(_) => {}
                    None => return Err(format!("{}: has no frame {n}", image.display())),
                }
            }
        }
    }
}

/// `tracker enroll --auto INPUT [--frames N] -o me.npz`.
fn run_auto(args: &EnrollArgs) -> CliResult {
    use mimic_tracker::load::{load_tracker, save_views, ModelChoice, TrackerFiles};
    let files = TrackerFiles {
        enrollment: None,
        model: ModelChoice::Default,
        scheme: Some(args.scheme.clone()),
        fit_map: None,
        fit: true,
    };
    let loaded = load_tracker(&files, TrackerParams::default())?;
    let mut tracker = loaded.tracker;
    let input = args.image.display().to_string();
    let (_, mut source) = super::open_input(&input)?;
    let max_views = tracker.auto().map_or(0, |a| a.auto.max_views);
    let mut frames = 0;
    while frames < args.frames {
        let Some(frame) = source.next_frame().map_err(|e| e.to_string())? else {
            break;
        };
        tracker.track_rgb(frame.width as usize, frame.height as usize, &frame.rgb);
        frames += 1;
        if tracker.views().len() >= max_views {
            break;
        }
    }
    if frames == 0 {
        return Err(format!("{input}: no frames could be read"));
    }
    let n = save_views(&tracker, &loaded.scheme, &input, &args.output).map_err(|e| {
        format!("{e} in the {frames} frames looked at (try more --frames, or face the camera)")
    })?;
    eprintln!(
        "enrolled {} points ({}) from {n} frame(s) of the first {frames} of {input}: {}",
        loaded.scheme.len(),
        loaded.scheme.name,
        args.output.display()
    );
    Ok(())
}

pub fn run(args: EnrollArgs) -> CliResult {
    if args.auto {
        return run_auto(&args);
    }
    let scheme = Scheme::from_name_or_path(&args.scheme).map_err(|e| e.to_string())?;
    let points_path = args
        .points
        .clone()
        .ok_or("give --points (the marked points) or --auto")?;
    let points = Points::read_any(&points_path, Some(&scheme)).map_err(|e| e.to_string())?;
    let placed = points.placed().ok_or_else(|| {
        format!(
            "{}: not every point is placed; enrollment needs all {}",
            points_path.display(),
            scheme.len()
        )
    })?;
    let frame = load_frame(&args.image, args.frame)?;
    let (w, h) = (frame.width as f64, frame.height as f64);
    if let Some((i, p)) = placed
        .iter()
        .enumerate()
        .find(|(_, p)| p[0] < 0.0 || p[1] < 0.0 || p[0] > w - 1.0 || p[1] > h - 1.0)
    {
        return Err(format!(
            "{}: point {i} ({}) at ({:.1}, {:.1}) lies outside the {}×{} image",
            points_path.display(),
            scheme.points[i].name,
            p[0],
            p[1],
            frame.width,
            frame.height
        ));
    }
    let gray = GrayImage::from_rgb8(frame.width as usize, frame.height as usize, &frame.rgb);
    let params = TrackerParams::default();
    let (jets, pose) = enroll_jets(&gray, &placed, &params, &GaborParams::default())
        .map_err(|e| format!("{}: {e}", points_path.display()))?;
    let source = match args.frame {
        Some(n) => format!("{}#frame={n}", args.image.display()),
        None => args.image.display().to_string(),
    };
    let view = EnrollmentView {
        jets: jets.iter().map(|j| j.0).collect(),
        points: placed,
        image_size: [frame.width, frame.height],
        jet_scale: 1.0 / pose.scale(),
        source,
        person: args.person.clone(),
    };
    let enrollment = if args.append && args.output.exists() {
        let mut e = Enrollment::read(&args.output, Some(&scheme)).map_err(|e| e.to_string())?;
        e.views.push(view);
        e
    } else {
        Enrollment::new(scheme.clone(), vec![view])
    };
    enrollment.write(&args.output).map_err(|e| e.to_string())?;
    eprintln!(
        "enrolled {} points ({}) from {}: {} view(s) in {}",
        scheme.len(),
        scheme.name,
        args.image.display(),
        enrollment.views.len(),
        args.output.display()
    );
    Ok(())
}
