//! One frame of live results for UDP (SPEC.md, "stream packet"): little-endian,
//! fixed layout, CRC-32 at the end.

use std::path::Path;

use crate::atomic::write_atomic;
use crate::error::{read_file, Ctx, Result};

pub const MAGIC: &[u8; 4] = b"MIMC";
pub const VERSION: u16 = 1;
pub const MAX_POINTS: usize = 4096;
pub const MAX_MODES: usize = 256;
/// Flag bit 0: a face is tracked.
pub const FLAG_SUCCESS: u16 = 1;
/// Flag bit 1: the pose is valid.
pub const FLAG_POSE: u16 = 2;

/// A decoded packet. Every float is finite (a sender fills values it has not
/// got with 0).
#[derive(Debug, Clone, PartialEq)]
pub struct Packet {
    pub success: bool,
    pub pose_valid: bool,
    /// Wraps.
    pub sequence: u32,
    /// Seconds since the stream started.
    pub timestamp: f64,
    /// Overall confidence in [0, 1].
    pub confidence: f32,
    /// x, y, scale, roll, as in the track.
    pub pose: [f32; 4],
    /// n points (1 … 4096), source pixels.
    pub points: Vec<[f32; 2]>,
    /// m coefficients (0 … 256).
    pub expression: Vec<f32>,
    /// Per-point confidence × 255, rounded (n values).
    pub point_confidence: Vec<u8>,
}

/// Packet size for n points and m coefficients: `48 + 9n + 4m`.
pub fn packet_len(n: usize, m: usize) -> usize {
    48 + 9 * n + 4 * m
}

/// Per-point confidence in [0, 1] to its byte.
pub fn confidence_byte(c: f64) -> u8 {
    if c.is_finite() {
        (c.clamp(0.0, 1.0) * 255.0).round() as u8
    } else {
        0
    }
}

impl Packet {
    /// Encodes a packet, rejecting counts, lengths and floats the spec does not allow.
    pub fn encode(&self) -> Result<Vec<u8>> {
        let ctx = Ctx::new("<packet>");
        let n = self.points.len();
        let m = self.expression.len();
        if !(1..=MAX_POINTS).contains(&n) {
            return Err(ctx.err("n", format!("1 … {MAX_POINTS} points"), n));
        }
        if m > MAX_MODES {
            return Err(ctx.err("m", format!("0 … {MAX_MODES} coefficients"), m));
        }
        if self.point_confidence.len() != n {
            return Err(ctx.err(
                "point_confidence",
                format!("{n} values"),
                self.point_confidence.len(),
            ));
        }
        let mut b = Vec::with_capacity(packet_len(n, m));
        b.extend_from_slice(MAGIC);
        b.extend_from_slice(&VERSION.to_le_bytes());
        let flags = (self.success as u16 * FLAG_SUCCESS) | (self.pose_valid as u16 * FLAG_POSE);
        b.extend_from_slice(&flags.to_le_bytes());
        b.extend_from_slice(&self.sequence.to_le_bytes());
        b.extend_from_slice(&self.timestamp.to_le_bytes());
        b.extend_from_slice(&(n as u16).to_le_bytes());
        b.extend_from_slice(&(m as u16).to_le_bytes());
        b.extend_from_slice(&self.confidence.to_le_bytes());
        for x in self.pose {
            b.extend_from_slice(&x.to_le_bytes());
        }
        for p in &self.points {
            b.extend_from_slice(&p[0].to_le_bytes());
            b.extend_from_slice(&p[1].to_le_bytes());
        }
        for e in &self.expression {
            b.extend_from_slice(&e.to_le_bytes());
        }
        b.extend_from_slice(&self.point_confidence);
        let crc = crc32fast::hash(&b);
        b.extend_from_slice(&crc.to_le_bytes());
        // The same checks as a receiver (floats, confidence range).
        Packet::decode(&b, "<packet>")?;
        Ok(b)
    }

    /// Decodes one datagram; `name` is used in errors.
    pub fn decode(b: &[u8], name: &str) -> Result<Packet> {
        let ctx = Ctx::new(name);
        let u16at = |o: usize| b.get(o..o + 2).map(|s| u16::from_le_bytes([s[0], s[1]]));
        let u32at = |o: usize| {
            b.get(o..o + 4)
                .map(|s| u32::from_le_bytes([s[0], s[1], s[2], s[3]]))
        };
        let f32at = |o: usize| u32at(o).map(f32::from_bits);
        if b.len() < 48 {
            return Err(ctx.err("length", "at least 48 bytes", b.len()));
        }
        if &b[0..4] != MAGIC {
            return Err(ctx.err("magic", "\"MIMC\"", format!("{:02x?}", &b[0..4])));
        }
        let version = u16at(4).unwrap_or(0);
        if version != VERSION {
            return Err(ctx.err("version", VERSION, version));
        }
        let flags = u16at(6).unwrap_or(0);
        if flags & !(FLAG_SUCCESS | FLAG_POSE) != 0 {
            return Err(ctx.err("flags", "only bits 0 and 1", format!("{flags:#06x}")));
        }
        let n = u16at(20).unwrap_or(0) as usize;
        let m = u16at(22).unwrap_or(0) as usize;
        if !(1..=MAX_POINTS).contains(&n) {
            return Err(ctx.err("n", format!("1 … {MAX_POINTS}"), n));
        }
        if m > MAX_MODES {
            return Err(ctx.err("m", format!("0 … {MAX_MODES}"), m));
        }
        let len = packet_len(n, m);
        if b.len() != len {
            return Err(ctx.err("length", format!("{len} bytes (n = {n}, m = {m})"), b.len()));
        }
        let body = len - 4;
        let crc = u32at(body).unwrap_or(0);
        let actual = crc32fast::hash(&b[..body]);
        if crc != actual {
            return Err(ctx.err("crc", format!("{actual:#010x}"), format!("{crc:#010x}")));
        }
        let ts = b.get(12..20).map(|s| {
            let mut a = [0u8; 8];
            a.copy_from_slice(s);
            f64::from_le_bytes(a)
        });
        let timestamp = ts.unwrap_or(f64::NAN);
        if !timestamp.is_finite() {
            return Err(ctx.err("timestamp", "a finite number", timestamp));
        }
        let finite = |o: usize, field: String| -> Result<f32> {
            let x = f32at(o).unwrap_or(f32::NAN);
            if x.is_finite() {
                Ok(x)
            } else {
                Err(ctx.err(field, "a finite number", x))
            }
        };
        let confidence = finite(24, "confidence".into())?;
        if !(0.0..=1.0).contains(&confidence) {
            return Err(ctx.err("confidence", "a value in [0, 1]", confidence));
        }
        let mut pose = [0f32; 4];
        for (k, (p, nm)) in pose
            .iter_mut()
            .zip(["pose.x", "pose.y", "pose.scale", "pose.roll"])
            .enumerate()
        {
            *p = finite(28 + 4 * k, nm.into())?;
        }
        let mut points = Vec::with_capacity(n);
        for i in 0..n {
            let o = 44 + 8 * i;
            points.push([
                finite(o, format!("points[{i}].x"))?,
                finite(o + 4, format!("points[{i}].y"))?,
            ]);
        }
        let eo = 44 + 8 * n;
        let expression = (0..m)
            .map(|k| finite(eo + 4 * k, format!("expression[{k}]")))
            .collect::<Result<Vec<_>>>()?;
        let co = eo + 4 * m;
        let point_confidence = b.get(co..co + n).map(<[u8]>::to_vec).unwrap_or_default();
        Ok(Packet {
            success: flags & FLAG_SUCCESS != 0,
            pose_valid: flags & FLAG_POSE != 0,
            sequence: u32at(8).unwrap_or(0),
            timestamp,
            confidence,
            pose,
            points,
            expression,
            point_confidence,
        })
    }

    /// Reads a file holding one packet (`.bin`, `.packet`).
    pub fn read(path: impl AsRef<Path>) -> Result<Packet> {
        let path = path.as_ref();
        Packet::decode(&read_file(path)?, &path.display().to_string())
    }

    /// Writes one packet to a file, atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let b = self.encode().map_err(|e| e.with_path(path.display()))?;
        write_atomic(path, &b)
    }

    /// A packet from a track row (floats narrowed to f32; NaN, from a lost
    /// frame, sent as 0).
    pub fn from_track_row(row: &crate::track::TrackRow, sequence: u32) -> Packet {
        let z = |x: f64| if x.is_finite() { x as f32 } else { 0.0 };
        Packet {
            success: row.success,
            pose_valid: row.success
                && row
                    .pose
                    .is_some_and(|p| [p.x, p.y, p.scale, p.roll].iter().all(|v| v.is_finite())),
            sequence,
            timestamp: if row.timestamp.is_finite() {
                row.timestamp
            } else {
                0.0
            },
            confidence: z(row.confidence.clamp(0.0, 1.0)),
            pose: row
                .pose
                .map(|p| [z(p.x), z(p.y), z(p.scale), z(p.roll)])
                .unwrap_or([0.0; 4]),
            points: row.points.iter().map(|p| [z(p[0]), z(p[1])]).collect(),
            expression: row.expression.iter().map(|&e| z(e)).collect(),
            point_confidence: match &row.point_confidence {
                Some(pc) => pc.iter().map(|&c| confidence_byte(c)).collect(),
                None => vec![0; row.points.len()],
            },
        }
    }
}
