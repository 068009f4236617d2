//! Where results go: video files written with FFmpeg, and UDP datagrams
//! ([`UdpSender`], for `--stream` and `--osc`; addresses by [`parse_udp`]).
//!
//! The I/O counterpart of [`crate::source`]. The codec follows the extension:
//!
//! | extension | codec | container |
//! |---|---|---|
//! | `.mp4`, `.mkv` | H.264 (libx264; MPEG-4 part 2 when this FFmpeg has no H.264 encoder) | MP4 / Matroska |
//! | `.webm` | VP9 (libvpx-vp9), else VP8 | WebM |
//! | `.y4m` | raw 4:2:0 | YUV4MPEG2 (always available; big) |
//!
//! Frames go in as 8-bit RGB and are converted to YUV 4:2:0. A width or height
//! that is odd is padded by one pixel (the last column or row repeated), because
//! 4:2:0 codecs need even sizes; [`VideoWriter::encoded_size`] says what the file
//! holds. The file is written under a temporary name in the target's folder and
//! renamed over the target by [`VideoWriter::finish`]; a writer dropped unfinished
//! (an error, Ctrl-C unwinding) removes its temporary file and leaves no
//! half-written video under the final name.

use std::fmt;
use std::net::{SocketAddr, ToSocketAddrs, UdpSocket};
use std::path::{Path, PathBuf};

use ffmpeg::{codec, encoder, format, frame, software::scaling, Dictionary, Packet, Rational};
use ffmpeg_next as ffmpeg;

/// A video that cannot be created or written; names the file.
#[derive(Clone, Debug, PartialEq)]
pub struct SinkError {
    pub output: String,
    pub message: String,
}

impl fmt::Display for SinkError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.output, self.message)
    }
}

impl std::error::Error for SinkError {}

fn init_ffmpeg() {
    use std::sync::Once;
    static INIT: Once = Once::new();
    INIT.call_once(|| {
        let _ = ffmpeg::init();
        ffmpeg::util::log::set_level(ffmpeg::util::log::Level::Error);
    });
}

/// The extensions [`VideoWriter::create`] knows, lower case, without the dot.
pub const EXTENSIONS: &[&str] = &["mp4", "mkv", "webm", "y4m"];

/// What a file name asks for: muxer, then encoder names to try in order.
struct Plan {
    muxer: &'static str,
    encoders: &'static [&'static str],
}

fn plan_for(path: &Path) -> Result<Plan, String> {
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(|e| e.to_ascii_lowercase());
    match ext.as_deref() {
        Some("mp4") => Ok(Plan {
            muxer: "mp4",
            encoders: &["libx264", "h264", "mpeg4"],
        }),
        Some("mkv") => Ok(Plan {
            muxer: "matroska",
            encoders: &["libx264", "h264", "mpeg4"],
        }),
        Some("webm") => Ok(Plan {
            muxer: "webm",
            encoders: &["libvpx-vp9", "libvpx"],
        }),
        Some("y4m") => Ok(Plan {
            muxer: "yuv4mpegpipe",
            encoders: &["wrapped_avframe"],
        }),
        Some(other) => Err(format!(
            "cannot write video with the extension '.{other}' (known: {})",
            EXTENSIONS
                .iter()
                .map(|e| format!(".{e}"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
        None => Err(format!(
            "has no extension to choose a video format by (known: {})",
            EXTENSIONS
                .iter()
                .map(|e| format!(".{e}"))
                .collect::<Vec<_>>()
                .join(", ")
        )),
    }
}

/// The encoder this FFmpeg would use for `path`, e.g. `"libx264"`, or why none:
/// for checking an output name before a long run starts. Creates nothing.
pub fn encoder_for(path: &Path) -> Result<&'static str, SinkError> {
    init_ffmpeg();
    let name = path.display().to_string();
    let plan = plan_for(path).map_err(|message| SinkError {
        output: name.clone(),
        message,
    })?;
    plan.encoders
        .iter()
        .copied()
        .find(|e| encoder::find_by_name(e).is_some())
        .ok_or_else(|| SinkError {
            output: name,
            message: format!(
                "this FFmpeg has none of the encoders {}",
                plan.encoders.join(", ")
            ),
        })
}

/// Writes RGB frames to a video file (see the module documentation).
pub struct VideoWriter {
    name: String,
    target: PathBuf,
    /// Holds the temporary path; removes the file when dropped unpersisted.
    temp: Option<tempfile::TempPath>,
    octx: Option<format::context::Output>,
    encoder: encoder::Video,
    scaler: scaling::Context,
    rgb: frame::Video,
    yuv: frame::Video,
    width: u32,
    height: u32,
    padded: (u32, u32),
    time_base: Rational,
    stream_time_base: Rational,
    codec_name: &'static str,
    frames: u64,
}

// SAFETY: as for `source::VideoSource`: the FFmpeg contexts belong to this struct
// alone and are used from one thread at a time (every method takes &mut self).
unsafe impl Send for VideoWriter {}

impl fmt::Debug for VideoWriter {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.debug_struct("VideoWriter")
            .field("target", &self.target)
            .field("codec", &self.codec_name)
            .field("size", &(self.width, self.height))
            .field("frames", &self.frames)
            .finish()
    }
}

/// The output's name, for the errors about it.
struct Named(String);

impl Named {
    fn fail(&self, message: String) -> SinkError {
        SinkError {
            output: self.0.clone(),
            message,
        }
    }

    fn ff(&self, what: &str, e: ffmpeg::Error) -> SinkError {
        self.fail(format!("{what}: {e}"))
    }
}

/// The temporary file a video is written to: in the target's folder, with the
/// same extension (for tools that look), removed on drop unless persisted.
/// Returns it and its path as FFmpeg takes it.
fn temp_video_beside(path: &Path, out: &Named) -> Result<(tempfile::TempPath, String), SinkError> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    let suffix = format!(
        ".{}",
        path.extension().and_then(|e| e.to_str()).unwrap_or("tmp")
    );
    let mut builder = tempfile::Builder::new();
    builder.prefix(".mimic-tmp-").suffix(&suffix);
    // An ordinary file once renamed (tempfile's default is owner-only); the
    // umask still applies.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        builder.permissions(std::fs::Permissions::from_mode(0o644));
    }
    let temp = builder
        .tempfile_in(dir)
        .map_err(|e| out.fail(format!("cannot create a file in {}: {e}", dir.display())))?
        .into_temp_path();
    let temp_str = temp
        .to_str()
        .ok_or_else(|| out.fail("the temporary path is not valid UTF-8".into()))?
        .to_string();
    Ok((temp, temp_str))
}

/// The encoder for `padded`-sized YUV 4:2:0 frames at `fps`, with this
/// project's settings for each codec.
fn open_encoder(
    codec: ffmpeg::Codec,
    codec_name: &str,
    padded: (u32, u32),
    fps: f64,
    global_header: bool,
    out: &Named,
) -> Result<encoder::Video, SinkError> {
    let frame_rate = Rational::from(fps);
    let mut enc = codec::context::Context::new_with_codec(codec)
        .encoder()
        .video()
        .map_err(|e| out.ff(&format!("cannot set up the {codec_name} encoder"), e))?;
    enc.set_width(padded.0);
    enc.set_height(padded.1);
    enc.set_format(format::Pixel::YUV420P);
    enc.set_time_base(frame_rate.invert());
    enc.set_frame_rate(Some(frame_rate));
    if global_header {
        enc.set_flags(codec::Flags::GLOBAL_HEADER);
    }
    let mut opts = Dictionary::new();
    match codec_name {
        "libx264" => {
            opts.set("preset", "veryfast");
            opts.set("crf", "20");
        }
        "libvpx-vp9" => {
            enc.set_bit_rate(0);
            opts.set("crf", "32");
            opts.set("deadline", "good");
            opts.set("cpu-used", "5");
            opts.set("row-mt", "1");
        }
        "libvpx" => {
            // VP8 needs a bit-rate ceiling with crf.
            enc.set_bit_rate(bit_rate(padded, fps, 0.15));
            opts.set("crf", "10");
            opts.set("deadline", "good");
            opts.set("cpu-used", "4");
        }
        "wrapped_avframe" => {}
        _ => {
            // MPEG-4 part 2 or another fallback: a generous bit rate.
            enc.set_bit_rate(bit_rate(padded, fps, 0.2));
            enc.set_gop(12);
        }
    }
    enc.open_with(opts)
        .map_err(|e| out.ff(&format!("cannot open the {codec_name} encoder"), e))
}

/// Adds the video stream (`time_base`: one frame) and writes the file header;
/// returns the stream's time base (the muxer may change it).
fn start_stream(
    octx: &mut format::context::Output,
    codec: ffmpeg::Codec,
    encoder: &encoder::Video,
    time_base: Rational,
    out: &Named,
) -> Result<Rational, SinkError> {
    let frame_rate = time_base.invert();
    {
        let mut ost = octx
            .add_stream(codec)
            .map_err(|e| out.ff("cannot add a video stream", e))?;
        ost.set_parameters(encoder);
        ost.set_time_base(time_base);
        ost.set_avg_frame_rate(frame_rate);
        ost.set_rate(frame_rate);
    }
    // A later reader must not see the encoder's codec tag guess for another
    // container (the remuxing examples do the same).
    unsafe {
        if let Some(st) = octx.stream_mut(0) {
            (*st.parameters().as_mut_ptr()).codec_tag = 0;
        }
    }
    octx.write_header()
        .map_err(|e| out.ff("cannot write the file header", e))?;
    Ok(octx.stream(0).map(|s| s.time_base()).unwrap_or(time_base))
}

impl VideoWriter {
    /// Starts a video of `width × height` frames at `fps` frames per second. The
    /// codec is chosen by the extension; the folder must exist.
    pub fn create(
        path: impl AsRef<Path>,
        width: u32,
        height: u32,
        fps: f64,
    ) -> Result<VideoWriter, SinkError> {
        VideoWriter::create_with(path.as_ref(), width, height, fps, None)
    }

    /// `only`: use just this one of the plan's encoders (tests of the fallbacks).
    fn create_with(
        path: &Path,
        width: u32,
        height: u32,
        fps: f64,
        only: Option<&str>,
    ) -> Result<VideoWriter, SinkError> {
        let out = Named(path.display().to_string());
        if path.to_str().is_none() {
            return Err(out.fail("the path is not valid UTF-8".into()));
        }
        let plan = plan_for(path).map_err(|m| out.fail(m))?;
        if width == 0 || height == 0 || width > 16384 || height > 16384 {
            return Err(out.fail(format!(
                "cannot write {width}×{height} frames (1 … 16384 pixels a side)"
            )));
        }
        if !(fps.is_finite() && fps > 0.0 && fps <= 1000.0) {
            return Err(out.fail(format!(
                "cannot write at {fps} frames per second (expected 0 < fps ≤ 1000)"
            )));
        }
        let (codec_name, codec) = plan
            .encoders
            .iter()
            .filter(|e| !matches!(only, Some(o) if o != **e))
            .find_map(|e| encoder::find_by_name(e).map(|c| (*e, c)))
            .ok_or_else(|| {
                out.fail(format!(
                    "this FFmpeg has none of the encoders {}",
                    plan.encoders.join(", ")
                ))
            })?;
        let padded = (width + width % 2, height + height % 2);
        let (temp, temp_str) = temp_video_beside(path, &out)?;
        let mut octx = format::output_as(&temp_str, plan.muxer)
            .map_err(|e| out.ff("cannot open for writing", e))?;
        let global_header = octx.format().flags().contains(format::Flags::GLOBAL_HEADER);

        let frame_rate = Rational::from(fps);
        if frame_rate.numerator() <= 0 || frame_rate.denominator() <= 0 {
            return Err(out.fail(format!("cannot express {fps} frames per second as a ratio")));
        }
        let time_base = frame_rate.invert();
        let encoder = open_encoder(codec, codec_name, padded, fps, global_header, &out)?;
        let stream_time_base = start_stream(&mut octx, codec, &encoder, time_base, &out)?;

        let scaler = scaling::Context::get(
            format::Pixel::RGB24,
            padded.0,
            padded.1,
            format::Pixel::YUV420P,
            padded.0,
            padded.1,
            scaling::Flags::BICUBIC | scaling::Flags::ACCURATE_RND | scaling::Flags::FULL_CHR_H_INP,
        )
        .map_err(|e| out.ff("cannot convert RGB to YUV 4:2:0", e))?;
        let rgb = frame::Video::new(format::Pixel::RGB24, padded.0, padded.1);
        let yuv = frame::Video::new(format::Pixel::YUV420P, padded.0, padded.1);
        Ok(VideoWriter {
            name: out.0,
            target: path.to_path_buf(),
            temp: Some(temp),
            octx: Some(octx),
            encoder,
            scaler,
            rgb,
            yuv,
            width,
            height,
            padded,
            time_base,
            stream_time_base,
            codec_name,
            frames: 0,
        })
    }

    fn err(&self, message: String) -> SinkError {
        SinkError {
            output: self.name.clone(),
            message,
        }
    }

    /// (width, height) of the frames [`VideoWriter::write_rgb`] takes.
    pub fn size(&self) -> (u32, u32) {
        (self.width, self.height)
    }

    /// (width, height) in the file: [`VideoWriter::size`] made even.
    pub fn encoded_size(&self) -> (u32, u32) {
        self.padded
    }

    /// The FFmpeg encoder in use, e.g. `"libx264"`.
    pub fn codec(&self) -> &'static str {
        self.codec_name
    }

    pub fn frames_written(&self) -> u64 {
        self.frames
    }

    /// Appends one frame: 8-bit RGB, `width × height` as created, rows top to
    /// bottom, no padding.
    pub fn write_rgb(&mut self, rgb: &[u8]) -> Result<(), SinkError> {
        if self.octx.is_none() {
            return Err(self.err("the video is already finished".into()));
        }
        let (w, h) = (self.width as usize, self.height as usize);
        if rgb.len() != w * h * 3 {
            return Err(self.err(format!(
                "a {}×{} RGB frame needs {} bytes, got {}",
                self.width,
                self.height,
                w * h * 3,
                rgb.len()
            )));
        }
        // Copy into the RGB frame, repeating the last column and row as padding.
        let (pw, ph) = (self.padded.0 as usize, self.padded.1 as usize);
        let stride = self.rgb.stride(0);
        let data = self.rgb.data_mut(0);
        for y in 0..ph {
            let sy = y.min(h - 1);
            let src = &rgb[sy * w * 3..(sy + 1) * w * 3];
            let dst = &mut data[y * stride..y * stride + pw * 3];
            dst[..w * 3].copy_from_slice(src);
            if pw > w {
                let last = [src[(w - 1) * 3], src[(w - 1) * 3 + 1], src[(w - 1) * 3 + 2]];
                dst[w * 3..w * 3 + 3].copy_from_slice(&last);
            }
        }
        // The encoder may still hold a reference to the last frame's buffers.
        let r = unsafe { ffmpeg::ffi::av_frame_make_writable(self.yuv.as_mut_ptr()) };
        if r < 0 {
            return Err(self.err(format!(
                "cannot get a frame buffer: {}",
                ffmpeg::Error::from(r)
            )));
        }
        self.scaler
            .run(&self.rgb, &mut self.yuv)
            .map_err(|e| SinkError {
                output: self.name.clone(),
                message: format!("RGB to YUV conversion failed: {e}"),
            })?;
        self.yuv.set_pts(Some(self.frames as i64));
        self.encoder.send_frame(&self.yuv).map_err(|e| SinkError {
            output: self.name.clone(),
            message: format!(
                "the {} encoder refused frame {}: {e}",
                self.codec_name, self.frames
            ),
        })?;
        self.frames += 1;
        self.drain()
    }

    /// Writes the packets the encoder has ready.
    fn drain(&mut self) -> Result<(), SinkError> {
        let Some(octx) = self.octx.as_mut() else {
            return Ok(());
        };
        let mut packet = Packet::empty();
        while self.encoder.receive_packet(&mut packet).is_ok() {
            packet.set_stream(0);
            packet.rescale_ts(self.time_base, self.stream_time_base);
            packet.write_interleaved(octx).map_err(|e| SinkError {
                output: self.name.clone(),
                message: format!("cannot write to the file: {e}"),
            })?;
        }
        Ok(())
    }

    /// Flushes the encoder, writes the trailer and renames the file into place.
    /// Returns the number of frames written.
    pub fn finish(mut self) -> Result<u64, SinkError> {
        if self.octx.is_none() {
            return Err(self.err("the video is already finished".into()));
        }
        self.encoder.send_eof().map_err(|e| SinkError {
            output: self.name.clone(),
            message: format!("cannot flush the {} encoder: {e}", self.codec_name),
        })?;
        self.drain()?;
        let mut octx = self.octx.take().expect("checked above");
        octx.write_trailer()
            .map_err(|e| self.err(format!("cannot write the file trailer: {e}")))?;
        // Close the file (avio_close) before renaming it.
        drop(octx);
        let temp = self.temp.take().expect("present until finish");
        std::fs::File::open(&temp)
            .and_then(|f| f.sync_all())
            .map_err(|e| self.err(format!("cannot sync the file: {e}")))?;
        temp.persist(&self.target).map_err(|e| {
            self.err(format!(
                "cannot rename the finished file into place: {}",
                e.error
            ))
        })?;
        Ok(self.frames)
    }
}

impl Drop for VideoWriter {
    fn drop(&mut self) {
        // Close FFmpeg's handle first; then `temp` removes the unfinished file.
        self.octx.take();
        self.temp.take();
    }
}

fn bit_rate(size: (u32, u32), fps: f64, bits_per_pixel: f64) -> usize {
    (size.0 as f64 * size.1 as f64 * fps * bits_per_pixel).clamp(200_000.0, 50_000_000.0) as usize
}

/// `udp://HOST:PORT` → `HOST:PORT`, the one parser of every UDP address the tools
/// take (`tracker track --stream`, `--osc`, `viewer --listen`, `--osc`). HOST is a
/// name, an IPv4 address or a bracketed IPv6 one (`udp://[::1]:8338`). Without a
/// `:PORT`, `default_port` is used where the flag has one (`--osc`: FaceOSC's 8338),
/// else it is an error. Errors are one line naming `flag`, the value and what was
/// expected. Nothing is resolved here: a name that does not resolve fails where the
/// socket is opened ([`UdpSender::connect`]), with the flag named as well.
pub fn parse_udp(flag: &str, target: &str, default_port: Option<u16>) -> Result<String, String> {
    let form = match default_port {
        Some(p) => format!("udp://HOST[:PORT] (port {p} when left out)"),
        None => "udp://HOST:PORT".to_string(),
    };
    let bad = |why: &str| format!("{flag} {target}: expected {form}{why}");
    let addr = target.strip_prefix("udp://").ok_or_else(|| bad(""))?;
    let (host, port) = if let Some(rest) = addr.strip_prefix('[') {
        // A bracketed IPv6 host: its colons are not the port's.
        let (inside, after) = rest
            .split_once(']')
            .ok_or_else(|| bad(", with a closing ] after an IPv6 host"))?;
        if inside.is_empty() {
            return Err(bad(", with a host"));
        }
        match after {
            "" => (format!("[{inside}]"), None),
            _ => match after.strip_prefix(':') {
                Some(p) => (format!("[{inside}]"), Some(p)),
                None => return Err(bad(", with a port number after the ]")),
            },
        }
    } else {
        match addr.split_once(':') {
            Some((h, p)) if !p.contains(':') => (h.to_string(), Some(p)),
            Some(_) => return Err(bad(" (an IPv6 host goes in brackets: udp://[::1]:PORT)")),
            None => (addr.to_string(), None),
        }
    };
    if host.is_empty() || host.contains(['/', ' ']) {
        return Err(bad(", with a host and a port number"));
    }
    let port = match (port, default_port) {
        (Some(p), _) => p
            .parse::<u16>()
            .map_err(|_| bad(", with a port number (0 … 65535)"))?,
        (None, Some(d)) => d,
        (None, None) => return Err(bad(", with a host and a port number")),
    };
    Ok(format!("{host}:{port}"))
}

/// Sends datagrams to one address and never waits: the socket is non-blocking,
/// and a datagram that cannot go (nobody listening yet, a full buffer, a network
/// that went away) is counted in [`UdpSender::dropped`] and forgotten, so that a
/// receiver that is not there never stalls tracking. UDP is fire and forget.
#[derive(Debug)]
pub struct UdpSender {
    socket: UdpSocket,
    /// Where the datagrams go, resolved.
    pub peer: SocketAddr,
    sent: u64,
    dropped: u64,
}

impl UdpSender {
    /// Opens a socket for `HOST:PORT` (as from [`parse_udp`]); `flag` and `target`
    /// (what the user wrote) name the errors: a host that does not resolve, no
    /// socket to be had.
    pub fn connect(flag: &str, target: &str, addr: &str) -> Result<UdpSender, String> {
        let peer = addr
            .to_socket_addrs()
            .map_err(|e| format!("{flag} {target}: cannot resolve the host: {e}"))?
            .next()
            .ok_or_else(|| format!("{flag} {target}: the host has no address"))?;
        let local: SocketAddr = if peer.is_ipv4() {
            ([0, 0, 0, 0], 0).into()
        } else {
            (std::net::Ipv6Addr::UNSPECIFIED, 0).into()
        };
        let open = |e: std::io::Error| format!("{flag} {target}: cannot open a UDP socket: {e}");
        let socket = UdpSocket::bind(local).map_err(open)?;
        socket.connect(peer).map_err(open)?;
        socket.set_nonblocking(true).map_err(open)?;
        Ok(UdpSender {
            socket,
            peer,
            sent: 0,
            dropped: 0,
        })
    }

    /// Sends one datagram; false (and counted) when it could not go.
    pub fn send(&mut self, bytes: &[u8]) -> bool {
        match self.socket.send(bytes) {
            Ok(n) if n == bytes.len() => {
                self.sent += 1;
                true
            }
            _ => {
                self.dropped += 1;
                false
            }
        }
    }

    /// Datagrams handed to the network.
    pub fn sent(&self) -> u64 {
        self.sent
    }

    /// Datagrams that could not go (see the type's documentation).
    pub fn dropped(&self) -> u64 {
        self.dropped
    }
}

/// `--osc`: one FaceOSC-compatible OSC bundle per frame ([`crate::osc`]) to a UDP
/// address, never waiting (see [`UdpSender`]).
#[derive(Debug)]
pub struct OscSender {
    map: crate::osc::FaceOscMap,
    pub udp: UdpSender,
}

impl OscSender {
    /// For points of `scheme`, to `target` (`udp://HOST[:PORT]`, FaceOSC's port
    /// 8338 when none is given); `flag` names the errors.
    pub fn connect(
        flag: &str,
        target: &str,
        scheme: &mimic_formats::Scheme,
    ) -> Result<OscSender, String> {
        let addr = parse_udp(flag, target, Some(crate::osc::DEFAULT_PORT))?;
        Ok(OscSender {
            map: crate::osc::FaceOscMap::new(scheme),
            udp: UdpSender::connect(flag, target, &addr)?,
        })
    }

    /// The frame's bundle, with the character's landmarks when one is imitated;
    /// false (and counted as dropped) when it could not go.
    pub fn send(
        &mut self,
        result: &crate::pipeline::FrameResult,
        character: Option<&[f64]>,
    ) -> bool {
        match crate::osc::frame_datagram(&self.map, result, character) {
            Ok(bytes) => self.udp.send(&bytes),
            Err(_) => {
                self.udp.dropped += 1;
                false
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::source::{FrameSource, VideoSource};

    /// A moving pattern: smooth gradients plus a bright square that moves right.
    fn pattern(w: u32, h: u32, t: u32) -> Vec<u8> {
        let mut v = Vec::with_capacity((w * h * 3) as usize);
        for y in 0..h {
            for x in 0..w {
                let in_square = (x as i64 - (8 + 4 * t) as i64).unsigned_abs() < 6
                    && (y as i64 - h as i64 / 2).unsigned_abs() < 6;
                if in_square {
                    v.extend_from_slice(&[250, 250, 250]);
                } else {
                    v.extend_from_slice(&[
                        (x * 255 / w) as u8,
                        (y * 255 / h) as u8,
                        (((x + y) * 2 + t * 10) % 256) as u8 / 2 + 40,
                    ]);
                }
            }
        }
        v
    }

    fn mean_abs_diff(a: &[u8], b: &[u8]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(&x, &y)| (x as f64 - y as f64).abs())
            .sum::<f64>()
            / a.len() as f64
    }

    fn round_trip(ext: &str, w: u32, h: u32, tolerance: f64) -> String {
        round_trip_with(ext, w, h, tolerance, None)
    }

    fn round_trip_with(ext: &str, w: u32, h: u32, tolerance: f64, only: Option<&str>) -> String {
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("out.{ext}"));
        let mut wr = VideoWriter::create_with(&path, w, h, 25.0, only).unwrap();
        let codec = wr.codec();
        for t in 0..10 {
            wr.write_rgb(&pattern(w, h, t)).unwrap();
        }
        assert!(!path.exists(), "the final name exists before finish");
        assert_eq!(wr.finish().unwrap(), 10);
        assert!(path.exists());
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(&path).unwrap().permissions().mode();
            // Not tempfile's owner-only 0600 (unless the umask says so).
            assert_eq!(mode & 0o600, 0o600, "mode {mode:o}");
        }
        // No temporary file is left beside it.
        let names: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .collect();
        assert_eq!(names.len(), 1, "{names:?}");

        let mut src = VideoSource::open(&path).unwrap();
        let (pw, ph) = (w + w % 2, h + h % 2);
        assert_eq!(src.size(), (pw, ph));
        let fps = src.fps().unwrap();
        assert!((fps - 25.0).abs() < 0.01, "{ext}: fps {fps}");
        let mut n = 0;
        while let Some(f) = src.next_frame().unwrap() {
            // Crop the padding off and compare.
            let crop: Vec<u8> = (0..h as usize)
                .flat_map(|y| {
                    f.rgb[y * pw as usize * 3..(y * pw as usize + w as usize) * 3].to_vec()
                })
                .collect();
            let want = pattern(w, h, n);
            let d = mean_abs_diff(&crop, &want);
            assert!(
                d < tolerance,
                "{ext} ({codec}) frame {n}: mean abs diff {d}"
            );
            // The square is where it was drawn.
            let (sx, sy) = ((8 + 4 * n) as usize, (h / 2) as usize);
            let px = &crop[(sy * w as usize + sx) * 3..][..3];
            assert!(
                px.iter().all(|&v| v > 200),
                "{ext} frame {n}: square missing, {px:?}"
            );
            n += 1;
        }
        assert_eq!(n, 10, "{ext}: frame count");
        codec.to_string()
    }

    #[test]
    fn y4m_round_trip() {
        // 4:2:0 chroma subsampling costs a little even without compression.
        round_trip("y4m", 64, 48, 4.0);
    }

    #[test]
    fn mp4_round_trip() {
        let codec = round_trip("mp4", 64, 48, 8.0);
        assert!(["libx264", "h264", "mpeg4"].contains(&codec.as_str()));
    }

    #[test]
    fn odd_sizes_are_padded() {
        round_trip("y4m", 63, 47, 4.0);
    }

    #[test]
    fn mkv_and_webm_round_trip() {
        round_trip("mkv", 64, 48, 8.0);
        if encoder_for(Path::new("x.webm")).is_ok() {
            round_trip("webm", 64, 48, 10.0);
        }
    }

    #[test]
    fn fallback_encoders() {
        // What a build without libx264 / libvpx-vp9 would use, where this one has them.
        for (ext, enc, tol) in [("mp4", "mpeg4", 12.0), ("webm", "libvpx", 12.0)] {
            if encoder::find_by_name(enc).is_some() {
                assert_eq!(round_trip_with(ext, 64, 48, tol, Some(enc)), enc);
            }
        }
    }

    #[test]
    fn errors_name_the_file_and_leave_nothing() {
        let dir = tempfile::tempdir().unwrap();
        let e = VideoWriter::create(dir.path().join("a.gif"), 64, 48, 25.0).unwrap_err();
        assert!(
            e.to_string().contains("a.gif") && e.message.contains(".gif"),
            "{e}"
        );
        let e = VideoWriter::create(dir.path().join("noext"), 64, 48, 25.0).unwrap_err();
        assert!(e.message.contains("extension"), "{e}");
        let e = VideoWriter::create(dir.path().join("missing/a.y4m"), 64, 48, 25.0).unwrap_err();
        assert!(e.to_string().contains("a.y4m"), "{e}");
        assert!(VideoWriter::create(dir.path().join("a.y4m"), 0, 48, 25.0).is_err());
        assert!(VideoWriter::create(dir.path().join("a.y4m"), 64, 48, f64::NAN).is_err());

        let path = dir.path().join("b.mp4");
        let mut w = VideoWriter::create(&path, 64, 48, 25.0).unwrap();
        let e = w.write_rgb(&[0; 10]).unwrap_err();
        assert!(e.message.contains("9216 bytes"), "{e}");
        w.write_rgb(&pattern(64, 48, 0)).unwrap();
        drop(w);
        // Dropped unfinished: no file at all, neither final nor temporary.
        assert_eq!(std::fs::read_dir(dir.path()).unwrap().count(), 0);
        assert!(encoder_for(Path::new("x.y4m")).is_ok());
        assert!(encoder_for(Path::new("x.avi")).is_err());
    }

    #[test]
    fn udp_addresses_parse_with_and_without_a_default_port() {
        let ok = |t: &str, d: Option<u16>| parse_udp("--osc", t, d).unwrap();
        assert_eq!(ok("udp://127.0.0.1:9000", None), "127.0.0.1:9000");
        assert_eq!(ok("udp://localhost:0", None), "localhost:0");
        assert_eq!(ok("udp://127.0.0.1", Some(8338)), "127.0.0.1:8338");
        assert_eq!(ok("udp://127.0.0.1:9", Some(8338)), "127.0.0.1:9");
        assert_eq!(ok("udp://[::1]:7000", None), "[::1]:7000");
        assert_eq!(ok("udp://[::1]", Some(8338)), "[::1]:8338");
        let err = |t: &str, d: Option<u16>| parse_udp("--osc", t, d).unwrap_err();
        for (t, d, want) in [
            ("127.0.0.1:9", None, "expected udp://HOST:PORT"),
            (
                "tcp://x:1",
                Some(8338),
                "expected udp://HOST[:PORT] (port 8338",
            ),
            ("udp://127.0.0.1", None, "with a host and a port number"),
            ("udp://:9000", None, "with a host"),
            ("udp://127.0.0.1:notaport", None, "with a port number"),
            ("udp://127.0.0.1:70000", Some(8338), "with a port number"),
            ("udp://127.0.0.1:", Some(8338), "with a port number"),
            ("udp://::1:9", None, "in brackets"),
            ("udp://[::1:9", None, "closing ]"),
            ("udp://[::1]9", None, "after the ]"),
            ("udp://host/path:9", None, "with a host"),
        ] {
            let e = err(t, d);
            assert!(e.starts_with(&format!("--osc {t}: ")), "{e}");
            assert!(e.contains(want), "{t}: {e}");
            assert!(!e.contains('\n'), "{e}");
        }
    }

    #[test]
    fn a_sender_with_nobody_listening_never_blocks_and_counts_what_it_drops() {
        // A port that was just free: nobody listens there.
        let port = UdpSocket::bind("127.0.0.1:0")
            .unwrap()
            .local_addr()
            .unwrap()
            .port();
        let addr = format!("127.0.0.1:{port}");
        let mut s = UdpSender::connect("--osc", "udp://x", &addr).unwrap();
        let t = std::time::Instant::now();
        for _ in 0..2000 {
            s.send(&[0u8; 1200]);
        }
        assert!(t.elapsed().as_secs_f64() < 2.0, "{:?}", t.elapsed());
        assert_eq!(s.sent() + s.dropped(), 2000);
        // The kernel's "port unreachable" answers make later sends fail: counted, not raised.
        assert!(s.dropped() > 0, "sent {} dropped {}", s.sent(), s.dropped());
    }

    #[test]
    fn a_sender_delivers_to_a_listener_and_names_a_bad_host() {
        let rx = UdpSocket::bind("127.0.0.1:0").unwrap();
        rx.set_read_timeout(Some(std::time::Duration::from_secs(5)))
            .unwrap();
        let addr = rx.local_addr().unwrap().to_string();
        let mut s = UdpSender::connect("--stream", "udp://here", &addr).unwrap();
        assert!(s.send(b"hello"));
        let mut buf = [0u8; 16];
        let n = rx.recv(&mut buf).unwrap();
        assert_eq!(&buf[..n], b"hello");
        assert_eq!((s.sent(), s.dropped()), (1, 0));
        let e = UdpSender::connect(
            "--osc",
            "udp://no-such-host.invalid",
            "no-such-host.invalid:8338",
        )
        .unwrap_err();
        assert!(e.starts_with("--osc udp://no-such-host.invalid: "), "{e}");
    }
}
