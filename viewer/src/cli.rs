//! The command line: `viewer INPUT [--enrollment E] [--model M] [--character C] …`
//! or `viewer --listen udp://HOST:PORT --character C [--model M]`.

use std::path::PathBuf;

use clap::Parser;
use mimic_tracker::face::finder::FacePick;
use mimic_tracker::load::{ModelChoice, TrackerFiles};
use mimic_tracker::sink::parse_udp;

/// Live preview of tracking and imitation, locally or over UDP.
#[derive(Parser, Debug, Clone, Default)]
#[command(name = "viewer", version, about, long_about = None)]
pub struct Args {
    /// A video file (anything FFmpeg reads), a folder of images, or camera:N.
    pub input: Option<String>,
    /// The person's enrollment (.npz, from `tracker enroll` or --save-enrollment).
    /// Without one, anyone is tracked: the face is found and fitted by the
    /// person-independent fit, and the person is enrolled from the video itself.
    #[arg(long)]
    pub enrollment: Option<PathBuf>,
    /// Write the enrollment learnt from the video to this file when the window
    /// closes or the run ends (the "Save enrollment…" button writes it at any time).
    #[arg(long, value_name = "FILE")]
    pub save_enrollment: Option<PathBuf>,
    /// Expression model (.npz, from `modeler build`); default: the embedded one of
    /// the scheme (assets/default/model.npz, model_<scheme>.npz) when its scheme fits.
    #[arg(long)]
    pub model: Option<PathBuf>,
    /// Landmark scheme without an enrollment: built-in name or scheme file
    /// (default: the model's, else paper38).
    #[arg(long)]
    pub scheme: Option<String>,
    /// Which face to follow when there are several: largest or center (it is
    /// kept while it stays).
    #[arg(long, default_value = "largest", value_parser = parse_face)]
    pub face: FacePick,
    /// Threads for each frame's jets and searches: the same track as one, less
    /// time from a frame to its result.
    #[arg(long, default_value_t = 1, value_parser = clap::value_parser!(u16).range(1..))]
    pub threads: u16,
    /// Another landmark map for the fit (default: assets/default/fit.npz).
    #[arg(long)]
    pub fit_map: Option<PathBuf>,
    /// The paper's tracker alone: no person-independent fit (needs --enrollment;
    /// the face is found by the enrolled jets, and nothing checks them).
    #[arg(long)]
    pub no_fit: bool,
    /// Character (.json) to imitate; default: assets/default/character.json.
    #[arg(long)]
    pub character: Option<PathBuf>,
    /// Points of the first frame (.pts, .ljson, points .json); without it the face is found automatically.
    #[arg(long)]
    pub init: Option<PathBuf>,
    /// Remote mode ("visual chatting"): draw the character from the packets of
    /// `tracker track … --stream udp://HOST:PORT` arriving at this address.
    #[arg(long, value_name = "udp://HOST:PORT")]
    pub listen: Option<String>,
    /// Send every tracked frame as a FaceOSC-compatible OSC bundle to
    /// udp://HOST[:PORT] (port 8338, FaceOSC's, when left out): FaceOSC's
    /// addresses and units, and /mimic/e, /mimic/confidence (formats/SPEC.md,
    /// "OSC output"). Local tracking only.
    #[arg(long, value_name = "udp://HOST[:PORT]")]
    pub osc: Option<String>,
    /// Remote mode: the size of the sender's video frames, to compare bytes per frame.
    #[arg(long, value_name = "WxH", default_value = "360x288", value_parser = parse_size)]
    pub frame_size: (u32, u32),
    /// Frame rate given to a folder of images.
    #[arg(long, default_value_t = 25.0)]
    pub fps: f64,
    /// Start at the end of a file again (can be toggled in the window).
    #[arg(long = "loop")]
    pub looping: bool,
    /// Start paused.
    #[arg(long)]
    pub paused: bool,
    /// Do not pace a file to its frame rate: run as fast as tracking allows.
    #[arg(long)]
    pub fast: bool,
    /// Start recording the imitation to this video file at once.
    #[arg(long, value_name = "VIDEO")]
    pub record: Option<PathBuf>,
    /// Record the side-by-side view (frame with points | imitation) instead of the imitation alone.
    #[arg(long)]
    pub side_by_side: bool,
    /// Close the window after this many frames and print the frame rate the window kept.
    #[arg(long, value_name = "N")]
    pub frames: Option<u64>,
    /// No window: run N frames through the viewer's whole per-frame path
    /// (decode, track, imitate, draw both panels) and print frames per second.
    #[arg(long, value_name = "N")]
    pub bench: Option<u64>,
    /// Window size, logical pixels.
    #[arg(long, value_name = "WxH", default_value = "1280x820", value_parser = parse_size)]
    pub window: (u32, u32),
}

fn parse_face(s: &str) -> Result<FacePick, String> {
    s.parse()
}

pub fn parse_size(s: &str) -> Result<(u32, u32), String> {
    let (w, h) = s
        .split_once(['x', 'X'])
        .ok_or_else(|| format!("expected WxH, e.g. 640x480, got '{s}'"))?;
    let w: u32 = w
        .trim()
        .parse()
        .map_err(|_| format!("expected WxH with whole numbers, got '{s}'"))?;
    let h: u32 = h
        .trim()
        .parse()
        .map_err(|_| format!("expected WxH with whole numbers, got '{s}'"))?;
    if w == 0 || h == 0 || w > 8192 || h > 8192 {
        return Err(format!("expected WxH between 1 and 8192, got '{s}'"));
    }
    Ok((w, h))
}

impl Args {
    /// What the tracker is made of (`mimic_tracker::load::load_tracker`).
    pub fn tracker_files(&self) -> TrackerFiles {
        TrackerFiles {
            enrollment: self.enrollment.clone(),
            model: match &self.model {
                Some(p) => ModelChoice::Path(p.clone()),
                None => ModelChoice::Default,
            },
            scheme: self.scheme.clone(),
            fit_map: self.fit_map.clone(),
            fit: !self.no_fit,
        }
    }

    /// Whether the command line names any of the tracker's files or choices:
    /// then a tracker that cannot be made is an error of the command line, not
    /// a notice in the window.
    pub fn names_tracker_files(&self) -> bool {
        self.enrollment.is_some()
            || self.model.is_some()
            || self.scheme.is_some()
            || self.fit_map.is_some()
            || self.no_fit
    }

    /// Checks what clap cannot: one of INPUT and --listen, and the address.
    pub fn validate(&self) -> Result<(), String> {
        let r: Result<(), String> = match (&self.input, &self.listen) {
            (Some(_), Some(_)) => Err("give either INPUT (track locally) or --listen udp://HOST:PORT (remote mode), not both".into()),
            (None, None) => Err("nothing to show: give INPUT (a video, a folder of images or camera:N) or --listen udp://HOST:PORT".into()),
            (None, Some(l)) => {
                parse_udp("--listen", l, None)?;
                if self.bench.is_some() {
                    return Err("--bench runs a local INPUT, not --listen".into());
                }
                if self.save_enrollment.is_some() || self.enrollment.is_some() || self.no_fit {
                    return Err("--enrollment, --save-enrollment and --no-fit are for tracking a local INPUT, not --listen".into());
                }
                if self.osc.is_some() {
                    return Err("--osc sends what is tracked here: it is for a local INPUT, not --listen".into());
                }
                Ok(())
            }
            (Some(_), None) => match &self.osc {
                Some(o) => parse_udp("--osc", o, Some(mimic_tracker::osc::DEFAULT_PORT)).map(|_| ()),
                None => Ok(()),
            },
        };
        r?;
        if self.save_enrollment.is_some() && (self.enrollment.is_some() || self.no_fit) {
            return Err("--save-enrollment writes what was learnt from the video: it needs neither --enrollment nor --no-fit".into());
        }
        if self.no_fit && self.enrollment.is_none() {
            return Err(
                "--no-fit (the paper's tracker alone) needs the person's --enrollment".into(),
            );
        }
        if !(self.fps.is_finite() && self.fps > 0.0) {
            return Err(format!("--fps {}: expected a positive number", self.fps));
        }
        if let Some(p) = &self.record {
            mimic_tracker::sink::encoder_for(p).map_err(|e| format!("--record: {e}"))?;
        }
        Ok(())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn local(osc: &str) -> Args {
        Args {
            input: Some("clip.webm".into()),
            osc: Some(osc.into()),
            fps: 25.0,
            ..Args::default()
        }
    }

    #[test]
    fn osc_takes_a_udp_address_with_or_without_a_port_and_only_when_tracking_here() {
        assert_eq!(local("udp://127.0.0.1").validate(), Ok(()));
        assert_eq!(local("udp://[::1]:9000").validate(), Ok(()));
        let e = local("tcp://127.0.0.1:8338").validate().unwrap_err();
        assert!(
            e.starts_with("--osc tcp://127.0.0.1:8338: expected udp://HOST[:PORT]"),
            "{e}"
        );
        let e = local("udp://127.0.0.1:port").validate().unwrap_err();
        assert!(e.contains("with a port number"), "{e}");
        let remote = Args {
            input: None,
            listen: Some("udp://127.0.0.1:9000".into()),
            ..local("udp://127.0.0.1")
        };
        let e = remote.validate().unwrap_err();
        assert!(e.contains("--osc") && e.contains("not --listen"), "{e}");
    }
}
