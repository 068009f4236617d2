//! The dlib reference tracks (SPEC.md, "reference track (import only)"):
//! `frame,found,x0,y0,…,x67,y67`, iBUG-68 order, 0-based pixel centres.
//! A writer exists for tests and for tools that make such references.

use std::path::Path;

use crate::atomic::write_atomic;
use crate::error::{read_file, Ctx, Result};

/// One frame of a reference track.
#[derive(Debug, Clone, PartialEq)]
pub struct Ref68Frame {
    pub frame: u64,
    pub found: bool,
    /// 68 points; NaN when not found.
    pub points: Vec<[f64; 2]>,
}

/// A reference track.
#[derive(Debug, Clone, PartialEq)]
pub struct Ref68 {
    pub frames: Vec<Ref68Frame>,
}

/// The header columns.
pub fn column_names() -> Vec<String> {
    let mut c = vec!["frame".to_string(), "found".to_string()];
    for i in 0..68 {
        c.push(format!("x{i}"));
        c.push(format!("y{i}"));
    }
    c
}

impl Ref68 {
    pub fn read(path: impl AsRef<Path>) -> Result<Ref68> {
        let path = path.as_ref();
        Ref68::from_bytes(&read_file(path)?, &path.display().to_string())
    }

    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Ref68> {
        let ctx = Ctx::new(name);
        let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(bytes);
        let mut records = rdr.records();
        let head = match records.next() {
            Some(Ok(r)) => r,
            Some(Err(e)) => {
                return Err(ctx.err("header", "a header 'frame,found,x0,y0,…,x67,y67'", e))
            }
            None => {
                return Err(ctx.err(
                    "header",
                    "a header 'frame,found,x0,y0,…,x67,y67'",
                    "end of file",
                ))
            }
        };
        let names = column_names();
        if head.len() != names.len() {
            return Err(ctx.err(
                "header",
                format!("{} columns 'frame,found,x0,y0,…,x67,y67'", names.len()),
                head.len(),
            ));
        }
        for (i, (h, e)) in head.iter().zip(&names).enumerate() {
            if h != e {
                return Err(ctx.err(format!("header[{i}]"), format!("'{e}'"), format!("'{h}'")));
            }
        }
        let mut frames = Vec::new();
        let mut prev: Option<u64> = None;
        for (i, rec) in records.enumerate() {
            let fr = format!("rows[{i}]");
            let rec = rec.map_err(|e| ctx.err(&fr, "a CSV row of UTF-8 text", e))?;
            if rec.len() == 1 && rec.get(0) == Some("") {
                continue;
            }
            if rec.len() != names.len() {
                return Err(ctx.err(&fr, format!("{} cells", names.len()), rec.len()));
            }
            let cell = |c: usize| rec.get(c).unwrap_or("");
            let frame = cell(0).parse::<u64>().map_err(|_| {
                ctx.err(
                    format!("{fr}.frame"),
                    "an integer ≥ 0",
                    format!("'{}'", cell(0)),
                )
            })?;
            if let Some(p) = prev {
                if frame <= p {
                    return Err(ctx.err(
                        format!("{fr}.frame"),
                        format!("a frame number > {p} (increasing)"),
                        frame,
                    ));
                }
            }
            prev = Some(frame);
            let found = match cell(1) {
                "0" => false,
                "1" => true,
                s => return Err(ctx.err(format!("{fr}.found"), "0 or 1", format!("'{s}'"))),
            };
            let mut points = Vec::with_capacity(68);
            for k in 0..68 {
                let mut p = [f64::NAN; 2];
                for (d, v) in p.iter_mut().enumerate() {
                    let c = 2 + 2 * k + d;
                    let s = cell(c);
                    let col = names.get(c).map(String::as_str).unwrap_or("?");
                    if !found && (s.is_empty() || s.eq_ignore_ascii_case("nan")) {
                        continue;
                    }
                    match s.parse::<f64>() {
                        Ok(x) if x.is_finite() => *v = x,
                        _ => {
                            return Err(ctx.err(
                                format!("{fr}.{col}"),
                                if found {
                                    "a finite number (found = 1)"
                                } else {
                                    "a finite number or empty"
                                },
                                format!("'{s}'"),
                            ))
                        }
                    }
                }
                points.push(p);
            }
            frames.push(Ref68Frame {
                frame,
                found,
                points,
            });
        }
        Ok(Ref68 { frames })
    }

    /// The CSV text; found frames must have 68 finite points.
    pub fn to_bytes(&self) -> Vec<u8> {
        let mut s = column_names().join(",");
        s.push('\n');
        for f in &self.frames {
            s.push_str(&format!("{},{}", f.frame, f.found as u8));
            for k in 0..68 {
                let p = f.points.get(k).copied().unwrap_or([f64::NAN; 2]);
                for x in p {
                    s.push(',');
                    if !x.is_nan() {
                        s.push_str(&format!("{x:?}"));
                    }
                }
            }
            s.push('\n');
        }
        s.into_bytes()
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let b = self.to_bytes();
        Ref68::from_bytes(&b, &path.display().to_string())?;
        write_atomic(path, &b)
    }
}
