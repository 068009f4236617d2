//! Where frames come from: video files, folders of images, cameras.
//!
//! This is the I/O edge of the tracker: the tracking core only ever sees the
//! [`Frame`] buffers produced here. Everything FFmpeg reads (WebM, MP4, `.y4m`, …)
//! is a video; `camera:N` is the V4L2 device `/dev/videoN` on Linux.

use std::fmt;
use std::path::{Path, PathBuf};

/// One decoded frame, 8-bit RGB, rows top to bottom, no padding.
#[derive(Clone, Debug)]
pub struct Frame {
    pub width: u32,
    pub height: u32,
    pub rgb: Vec<u8>,
    /// 0-based position in the input.
    pub index: u64,
    /// Seconds from the start of the input.
    pub timestamp: f64,
}

/// What the user named as input.
#[derive(Clone, Debug, PartialEq)]
pub enum InputSpec {
    Video(PathBuf),
    Folder(PathBuf),
    Camera(u32),
}

impl InputSpec {
    /// `camera:N`, a folder, or anything else as a video file.
    pub fn parse(s: &str) -> Result<InputSpec, SourceError> {
        if let Some(rest) = s.strip_prefix("camera:") {
            return rest
                .parse::<u32>()
                .map(InputSpec::Camera)
                .map_err(|_| SourceError {
                    input: s.to_string(),
                    message: "expected camera:N with N a device number, e.g. camera:0".into(),
                });
        }
        let path = PathBuf::from(s);
        if path.is_dir() {
            Ok(InputSpec::Folder(path))
        } else if path.is_file() {
            Ok(InputSpec::Video(path))
        } else {
            Err(SourceError {
                input: s.to_string(),
                message: "no such file or folder".into(),
            })
        }
    }

    pub fn is_live(&self) -> bool {
        matches!(self, InputSpec::Camera(_))
    }
}

impl fmt::Display for InputSpec {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            InputSpec::Video(p) | InputSpec::Folder(p) => write!(f, "{}", p.display()),
            InputSpec::Camera(n) => write!(f, "camera:{n}"),
        }
    }
}

/// An input that cannot be opened or decoded; names the input.
#[derive(Clone, Debug, PartialEq)]
pub struct SourceError {
    pub input: String,
    pub message: String,
}

impl fmt::Display for SourceError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.input, self.message)
    }
}

impl std::error::Error for SourceError {}

/// A sequence of frames. `next_frame` returns `Ok(None)` at the end of a file.
pub trait FrameSource: Send {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError>;
    /// Frames per second, when the input says.
    fn fps(&self) -> Option<f64>;
    /// Number of frames, when known in advance (files and folders).
    fn frame_count(&self) -> Option<u64>;
    /// (width, height) of the frames.
    fn size(&self) -> (u32, u32);
}

/// Opens any input. `folder_fps` is the frame rate given to a folder of images.
pub fn open(spec: &InputSpec, folder_fps: f64) -> Result<Box<dyn FrameSource>, SourceError> {
    match spec {
        InputSpec::Video(p) => Ok(Box::new(VideoSource::open(p)?)),
        InputSpec::Folder(p) => Ok(Box::new(FolderSource::open(p, folder_fps)?)),
        InputSpec::Camera(n) => Ok(Box::new(VideoSource::open_camera(*n)?)),
    }
}

// ---------------------------------------------------------------------------
// FFmpeg

use ffmpeg_next as ffmpeg;

/// A video file or a camera, decoded by FFmpeg and converted to RGB24.
pub struct VideoSource {
    name: String,
    input: ffmpeg::format::context::Input,
    decoder: ffmpeg::decoder::Video,
    scaler: ffmpeg::software::scaling::Context,
    stream_index: usize,
    time_base: f64,
    fps: Option<f64>,
    frame_count: Option<u64>,
    next_index: u64,
    flushed: bool,
    decoded: ffmpeg::util::frame::video::Video,
    converted: ffmpeg::util::frame::video::Video,
}

// SAFETY: the FFmpeg contexts are owned by this struct alone and are only ever used
// from one thread at a time (FrameSource takes &mut self); FFmpeg's decoders allow
// being moved between threads, just not shared.
unsafe impl Send for VideoSource {}

fn ff_err(name: &str, what: &str, e: ffmpeg::Error) -> SourceError {
    SourceError {
        input: name.to_string(),
        message: format!("{what}: {e}"),
    }
}

fn init_ffmpeg() {
    use std::sync::Once;
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        let _ = ffmpeg::init();
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Error);
        ffmpeg::device::register_all();
    });
}

impl VideoSource {
    pub fn open(path: &Path) -> Result<VideoSource, SourceError> {
        init_ffmpeg();
        let name = path.display().to_string();
        if path.to_str().is_none() {
            return Err(SourceError {
                input: name,
                message: "the path is not valid UTF-8".into(),
            });
        }
        let input = ffmpeg::format::input(path)
            .map_err(|e| ff_err(&name, "not a video FFmpeg can read", e))?;
        Self::from_input(name, input)
    }

    pub fn open_camera(n: u32) -> Result<VideoSource, SourceError> {
        init_ffmpeg();
        let name = format!("camera:{n}");
        let device = format!("/dev/video{n}");
        if !Path::new(&device).exists() {
            return Err(SourceError {
                input: name,
                message: format!("no camera at {device}"),
            });
        }
        let format = ffmpeg::device::input::video()
            .find(|f| {
                f.name()
                    .split(',')
                    .any(|n| n == "v4l2" || n == "video4linux2")
            })
            .ok_or_else(|| SourceError {
                input: name.clone(),
                message: "this FFmpeg has no V4L2 input device".into(),
            })?;
        let ctx = ffmpeg::format::open_with(&device, &format, ffmpeg::Dictionary::new())
            .map_err(|e| ff_err(&name, "cannot open the camera", e))?;
        match ctx {
            ffmpeg::format::context::Context::Input(input) => Self::from_input(name, input),
            _ => Err(SourceError {
                input: name,
                message: "the camera opened as an output".into(),
            }),
        }
    }

    fn from_input(
        name: String,
        input: ffmpeg::format::context::Input,
    ) -> Result<VideoSource, SourceError> {
        let stream = input
            .streams()
            .best(ffmpeg::media::Type::Video)
            .ok_or_else(|| SourceError {
                input: name.clone(),
                message: "has no video stream".into(),
            })?;
        let stream_index = stream.index();
        let tb = stream.time_base();
        let time_base = if tb.denominator() != 0 {
            tb.numerator() as f64 / tb.denominator() as f64
        } else {
            0.0
        };
        let rate = stream.avg_frame_rate();
        let fps = (rate.denominator() != 0 && rate.numerator() > 0)
            .then(|| rate.numerator() as f64 / rate.denominator() as f64);
        // WebM stores no frame count; the duration times the rate is a good estimate
        // (used for progress bars only).
        let frame_count = if stream.frames() > 0 {
            Some(stream.frames() as u64)
        } else {
            let seconds = input.duration() as f64 / f64::from(ffmpeg::ffi::AV_TIME_BASE);
            fps.filter(|_| seconds > 0.0)
                .map(|f| (seconds * f).round() as u64)
        };
        let ctx = ffmpeg::codec::context::Context::from_parameters(stream.parameters())
            .map_err(|e| ff_err(&name, "cannot set up a decoder", e))?;
        let decoder = ctx
            .decoder()
            .video()
            .map_err(|e| ff_err(&name, "no decoder for its video codec", e))?;
        if decoder.width() == 0 || decoder.height() == 0 {
            return Err(SourceError {
                input: name,
                message: "its video stream has no frame size".into(),
            });
        }
        let scaler = ffmpeg::software::scaling::Context::get(
            decoder.format(),
            decoder.width(),
            decoder.height(),
            ffmpeg::format::Pixel::RGB24,
            decoder.width(),
            decoder.height(),
            ffmpeg::software::scaling::Flags::BILINEAR,
        )
        .map_err(|e| ff_err(&name, "cannot convert its pixel format", e))?;
        Ok(VideoSource {
            name,
            input,
            decoder,
            scaler,
            stream_index,
            time_base,
            fps,
            frame_count,
            next_index: 0,
            flushed: false,
            decoded: ffmpeg::util::frame::video::Video::empty(),
            converted: ffmpeg::util::frame::video::Video::empty(),
        })
    }

    fn take_decoded(&mut self) -> Result<Frame, SourceError> {
        self.scaler
            .run(&self.decoded, &mut self.converted)
            .map_err(|e| ff_err(&self.name, "pixel conversion failed", e))?;
        let (w, h) = (self.converted.width(), self.converted.height());
        let stride = self.converted.stride(0);
        let data = self.converted.data(0);
        let row = w as usize * 3;
        let mut rgb = Vec::with_capacity(row * h as usize);
        for y in 0..h as usize {
            rgb.extend_from_slice(&data[y * stride..y * stride + row]);
        }
        let index = self.next_index;
        self.next_index += 1;
        let timestamp = match (self.decoded.timestamp(), self.fps) {
            (Some(pts), _) if self.time_base > 0.0 => pts as f64 * self.time_base,
            (_, Some(fps)) => index as f64 / fps,
            _ => 0.0,
        };
        Ok(Frame {
            width: w,
            height: h,
            rgb,
            index,
            timestamp,
        })
    }
}

impl FrameSource for VideoSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        loop {
            if self.decoder.receive_frame(&mut self.decoded).is_ok() {
                return self.take_decoded().map(Some);
            }
            if self.flushed {
                return Ok(None);
            }
            match self.input.packets().next() {
                Some((stream, packet)) => {
                    if stream.index() == self.stream_index {
                        // A corrupt packet is skipped, as players do; the next one may decode.
                        let _ = self.decoder.send_packet(&packet);
                    }
                }
                None => {
                    let _ = self.decoder.send_eof();
                    self.flushed = true;
                }
            }
        }
    }

    fn fps(&self) -> Option<f64> {
        self.fps
    }

    fn frame_count(&self) -> Option<u64> {
        self.frame_count
    }

    fn size(&self) -> (u32, u32) {
        (self.decoder.width(), self.decoder.height())
    }
}

// ---------------------------------------------------------------------------
// Folders of images

const IMAGE_EXTENSIONS: &[&str] = &["png", "jpg", "jpeg", "ppm", "pgm", "pnm", "bmp"];

/// The images of a folder in name order, each a frame.
pub struct FolderSource {
    files: Vec<PathBuf>,
    fps: f64,
    next: usize,
    size: (u32, u32),
}

impl FolderSource {
    pub fn open(dir: &Path, fps: f64) -> Result<FolderSource, SourceError> {
        let name = dir.display().to_string();
        let entries = std::fs::read_dir(dir).map_err(|e| SourceError {
            input: name.clone(),
            message: format!("cannot list the folder: {e}"),
        })?;
        let mut files: Vec<PathBuf> = entries
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.extension()
                    .and_then(|e| e.to_str())
                    .is_some_and(|e| IMAGE_EXTENSIONS.contains(&e.to_ascii_lowercase().as_str()))
            })
            .collect();
        files.sort();
        let first = files.first().ok_or_else(|| SourceError {
            input: name.clone(),
            message: format!(
                "holds no images (looked for {})",
                IMAGE_EXTENSIONS.join(", ")
            ),
        })?;
        let size = image::image_dimensions(first).map_err(|e| SourceError {
            input: first.display().to_string(),
            message: format!("not a readable image: {e}"),
        })?;
        Ok(FolderSource {
            files,
            fps,
            next: 0,
            size,
        })
    }
}

/// Reads one image file as 8-bit RGB.
pub fn read_image_rgb(path: &Path) -> Result<Frame, SourceError> {
    let img = image::open(path)
        .map_err(|e| SourceError {
            input: path.display().to_string(),
            message: format!("not a readable image: {e}"),
        })?
        .into_rgb8();
    let (width, height) = img.dimensions();
    Ok(Frame {
        width,
        height,
        rgb: img.into_raw(),
        index: 0,
        timestamp: 0.0,
    })
}

impl FrameSource for FolderSource {
    fn next_frame(&mut self) -> Result<Option<Frame>, SourceError> {
        let Some(path) = self.files.get(self.next) else {
            return Ok(None);
        };
        let mut frame = read_image_rgb(path)?;
        frame.index = self.next as u64;
        frame.timestamp = self.next as f64 / self.fps;
        self.next += 1;
        Ok(Some(frame))
    }

    fn fps(&self) -> Option<f64> {
        Some(self.fps)
    }

    fn frame_count(&self) -> Option<u64> {
        Some(self.files.len() as u64)
    }

    fn size(&self) -> (u32, u32) {
        self.size
    }
}
