//! Per-frame tracker output (SPEC.md, "track"): CSV in OpenFace's conventions
//! with a `# format=mimic.track …` first line. Columns are found by name.

use std::collections::HashMap;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use crate::atomic::{persist, temp_beside};
use crate::error::{read_file, Ctx, FormatError, Result};
use crate::scheme::{Scheme, BUILTIN_NAMES};

/// The comment line's keys.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct TrackHeader {
    /// A built-in scheme name, or the path of a scheme file.
    pub scheme: String,
    /// Points per frame.
    pub n: usize,
    /// Expression coefficients per frame (0 without a model).
    pub m: usize,
    pub model: Option<String>,
    pub source: Option<String>,
    /// Where `e = 0` lies: `enrolled` (the model re-centred on the enrollment's
    /// first view, the tracker's default) or `model` (the model's own mean).
    pub e_origin: Option<String>,
}

impl TrackHeader {
    pub fn new(scheme: &Scheme, m: usize) -> TrackHeader {
        TrackHeader {
            scheme: scheme.name.clone(),
            n: scheme.len(),
            m,
            model: None,
            source: None,
            e_origin: None,
        }
    }
}

/// `pose_x, pose_y` (face centre, pixels), `pose_scale` (pixels per model-frame
/// unit), `pose_roll` (radians, clockwise in the image).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    pub x: f64,
    pub y: f64,
    pub scale: f64,
    pub roll: f64,
}

impl Pose {
    fn values(&self) -> [f64; 4] {
        [self.x, self.y, self.scale, self.roll]
    }
}

/// One frame. In rows with `success == false`, values the file left empty are
/// NaN, and a pose or point-confidence group left wholly empty is `None`.
#[derive(Debug, Clone, PartialEq)]
pub struct TrackRow {
    pub frame: u64,
    pub timestamp: f64,
    pub confidence: f64,
    pub success: bool,
    /// n points, source-frame pixels.
    pub points: Vec<[f64; 2]>,
    /// `e_1 … e_m`.
    pub expression: Vec<f64>,
    pub pose: Option<Pose>,
    /// `p_0 … p_{n-1}` in [0, 1].
    pub point_confidence: Option<Vec<f64>>,
}

impl TrackRow {
    /// A lost frame: every value after `success` empty.
    pub fn lost(frame: u64, timestamp: f64, confidence: f64, n: usize, m: usize) -> TrackRow {
        TrackRow {
            frame,
            timestamp,
            confidence,
            success: false,
            points: vec![[f64::NAN; 2]; n],
            expression: vec![f64::NAN; m],
            pose: None,
            point_confidence: None,
        }
    }
}

/// A whole track.
#[derive(Debug, Clone, PartialEq)]
pub struct Track {
    pub header: TrackHeader,
    /// Whether the file has the four pose columns.
    pub has_pose: bool,
    /// Whether the file has the `p_i` columns.
    pub has_point_confidence: bool,
    pub rows: Vec<TrackRow>,
}

/// Percent-encodes what cannot stand in a comment value (space, `%`, control
/// characters, `=`).
fn pct_encode(s: &str) -> String {
    let mut o = String::with_capacity(s.len());
    for ch in s.chars() {
        if ch == '%' || ch == '=' || ch.is_whitespace() || ch.is_control() {
            let mut buf = [0u8; 4];
            for b in ch.encode_utf8(&mut buf).bytes() {
                o.push_str(&format!("%{b:02X}"));
            }
        } else {
            o.push(ch);
        }
    }
    o
}

/// Decodes `%XX`; a `%` not followed by two hex digits stays as it is.
fn pct_decode(s: &str) -> String {
    let b = s.as_bytes();
    let mut out = Vec::with_capacity(b.len());
    let mut i = 0;
    while i < b.len() {
        if b[i] == b'%' && i + 2 < b.len() {
            let h = std::str::from_utf8(&b[i + 1..i + 3])
                .ok()
                .and_then(|h| u8::from_str_radix(h, 16).ok());
            if let Some(v) = h {
                out.push(v);
                i += 3;
                continue;
            }
        }
        out.push(b[i]);
        i += 1;
    }
    String::from_utf8_lossy(&out).into_owned()
}

/// Column names in the order the writer uses.
pub fn column_names(h: &TrackHeader, has_pose: bool, has_point_confidence: bool) -> Vec<String> {
    let mut c: Vec<String> = ["frame", "timestamp", "confidence", "success"]
        .iter()
        .map(|s| s.to_string())
        .collect();
    c.extend((0..h.n).map(|i| format!("x_{i}")));
    c.extend((0..h.n).map(|i| format!("y_{i}")));
    c.extend((1..=h.m).map(|k| format!("e_{k}")));
    if has_pose {
        c.extend(
            ["pose_x", "pose_y", "pose_scale", "pose_roll"]
                .iter()
                .map(|s| s.to_string()),
        );
    }
    if has_point_confidence {
        c.extend((0..h.n).map(|i| format!("p_{i}")));
    }
    c
}

fn comment_line(h: &TrackHeader) -> String {
    let mut s = format!(
        "# format=mimic.track version=1 scheme={} n={} m={}",
        pct_encode(&h.scheme),
        h.n,
        h.m
    );
    if let Some(m) = &h.model {
        s.push_str(&format!(" model={}", pct_encode(m)));
    }
    if let Some(src) = &h.source {
        s.push_str(&format!(" source={}", pct_encode(src)));
    }
    if let Some(o) = &h.e_origin {
        s.push_str(&format!(" e_origin={}", pct_encode(o)));
    }
    s
}

/// A float cell: empty for NaN, else the shortest text that reads back exactly.
fn cell(x: f64) -> String {
    if x.is_nan() {
        String::new()
    } else {
        format!("{x:?}")
    }
}

fn row_line(r: &TrackRow, has_pose: bool, has_pc: bool) -> String {
    let mut c: Vec<String> = vec![
        r.frame.to_string(),
        cell(r.timestamp),
        cell(r.confidence),
        (r.success as u8).to_string(),
    ];
    c.extend(r.points.iter().map(|p| cell(p[0])));
    c.extend(r.points.iter().map(|p| cell(p[1])));
    c.extend(r.expression.iter().map(|&e| cell(e)));
    if has_pose {
        match &r.pose {
            Some(p) => c.extend(p.values().iter().map(|&x| cell(x))),
            None => c.extend(std::iter::repeat_n(String::new(), 4)),
        }
    }
    if has_pc {
        match &r.point_confidence {
            Some(p) => c.extend(p.iter().map(|&x| cell(x))),
            None => c.extend(std::iter::repeat_n(String::new(), r.points.len())),
        }
    }
    c.join(",")
}

/// Checks the header as a reader would: n ≥ 1, and n equal to a built-in
/// scheme's count; with `expected`, the scheme must match (by name, or, for a
/// scheme path, by the name of the scheme file it names).
fn check_header(
    ctx: &Ctx,
    h: &TrackHeader,
    base: Option<&Path>,
    expected: Option<&Scheme>,
) -> Result<()> {
    if h.n == 0 {
        return Err(ctx.err("n", "at least 1 point", 0));
    }
    if let Some(b) = Scheme::builtin(&h.scheme) {
        if b.len() != h.n {
            return Err(ctx.err("n", format!("{} (scheme {})", b.len(), b.name), h.n));
        }
    }
    if let Some(e) = expected {
        let name = if h.scheme == e.name || BUILTIN_NAMES.contains(&h.scheme.as_str()) {
            h.scheme.clone()
        } else {
            let p = PathBuf::from(&h.scheme);
            let p = match base {
                Some(b) if p.is_relative() => b.join(p),
                _ => p,
            };
            Scheme::read(&p)
                .map(|s| s.name)
                .unwrap_or_else(|_| h.scheme.clone())
        };
        if name != e.name || h.n != e.len() {
            return Err(ctx.err(
                "scheme",
                format!("scheme {} with {} points", e.name, e.len()),
                format!("scheme {} with {} points", h.scheme, h.n),
            ));
        }
    }
    Ok(())
}

/// Checks one row against the header (counts, finiteness, ranges, increasing frames).
fn check_row(
    ctx: &Ctx,
    i: usize,
    r: &TrackRow,
    h: &TrackHeader,
    has_pose: bool,
    has_pc: bool,
    prev: Option<u64>,
) -> Result<()> {
    let f = |c: &str| format!("rows[{i}].{c}");
    if let Some(p) = prev {
        if r.frame <= p {
            return Err(ctx.err(
                f("frame"),
                format!("a frame number > {p} (increasing)"),
                r.frame,
            ));
        }
    }
    if r.points.len() != h.n {
        return Err(ctx.err(f("x_0"), format!("{} points", h.n), r.points.len()));
    }
    if r.expression.len() != h.m {
        return Err(ctx.err(
            f("e_1"),
            format!("{} expression coefficients", h.m),
            r.expression.len(),
        ));
    }
    if !has_pose && r.pose.is_some() {
        return Err(ctx.err(
            f("pose_x"),
            "no pose (the track has no pose columns)",
            "a pose",
        ));
    }
    if let Some(pc) = &r.point_confidence {
        if !has_pc {
            return Err(ctx.err(
                f("p_0"),
                "no point confidences (the track has no p_i columns)",
                "some",
            ));
        }
        if pc.len() != h.n {
            return Err(ctx.err(f("p_0"), format!("{} point confidences", h.n), pc.len()));
        }
    }
    let num = |c: &str, x: f64, unit: bool| -> Result<()> {
        let ok = if r.success {
            x.is_finite()
        } else {
            x.is_nan() || x.is_finite()
        };
        if !ok {
            return Err(ctx.err(
                f(c),
                if r.success {
                    "a finite number (success = 1)"
                } else {
                    "a finite number or empty"
                },
                x,
            ));
        }
        if unit && x.is_finite() && !(0.0..=1.0).contains(&x) {
            return Err(ctx.err(f(c), "a value in [0, 1]", x));
        }
        Ok(())
    };
    if !r.timestamp.is_finite() {
        return Err(ctx.err(f("timestamp"), "a finite number", r.timestamp));
    }
    if !r.confidence.is_finite() || !(0.0..=1.0).contains(&r.confidence) {
        return Err(ctx.err(f("confidence"), "a value in [0, 1]", r.confidence));
    }
    for (k, p) in r.points.iter().enumerate() {
        num(&format!("x_{k}"), p[0], false)?;
        num(&format!("y_{k}"), p[1], false)?;
    }
    for (k, &e) in r.expression.iter().enumerate() {
        num(&format!("e_{}", k + 1), e, false)?;
    }
    if has_pose {
        match &r.pose {
            Some(p) => {
                for (c, x) in ["pose_x", "pose_y", "pose_scale", "pose_roll"]
                    .iter()
                    .zip(p.values())
                {
                    num(c, x, false)?;
                }
            }
            None if r.success => return Err(ctx.err(f("pose_x"), "a pose (success = 1)", "empty")),
            None => {}
        }
    }
    if has_pc {
        match &r.point_confidence {
            Some(pc) => {
                for (k, &x) in pc.iter().enumerate() {
                    num(&format!("p_{k}"), x, true)?;
                }
            }
            None if r.success => {
                return Err(ctx.err(f("p_0"), "point confidences (success = 1)", "empty"))
            }
            None => {}
        }
    }
    Ok(())
}

/// The first line's text after its `#`, and the bytes after it (the CSV).
fn split_comment_line<'a>(ctx: &Ctx, bytes: &'a [u8]) -> Result<(&'a str, &'a [u8])> {
    let bytes = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    let nl = bytes
        .iter()
        .position(|&b| b == b'\n')
        .unwrap_or(bytes.len());
    let first = std::str::from_utf8(&bytes[..nl])
        .map_err(|e| ctx.err("format", "a '# format=mimic.track …' first line", e))?
        .trim_end_matches('\r');
    let rest = bytes.get(nl + 1..).unwrap_or(&[]);
    let Some(comment) = first.strip_prefix('#') else {
        return Err(ctx.err(
            "format",
            "a '# format=mimic.track …' first line",
            format!("'{}'", first.chars().take(40).collect::<String>()),
        ));
    };
    Ok((comment, rest))
}

/// The header from the first line's `key=value` tokens (format, version, scheme,
/// counts); what it names is checked by [`check_header`].
fn parse_comment_line(ctx: &Ctx, comment: &str) -> Result<TrackHeader> {
    let mut kv: HashMap<&str, String> = HashMap::new();
    for tok in comment.split_whitespace() {
        if let Some((k, v)) = tok.split_once('=') {
            kv.insert(k, pct_decode(v));
        }
    }
    let get = |k: &str| {
        kv.get(k).ok_or_else(|| {
            ctx.err(
                k,
                format!("a '{k}=' key in the first line"),
                "nothing (missing)",
            )
        })
    };
    let fmt = get("format")?;
    if fmt != "mimic.track" {
        return Err(ctx.err("format", "\"mimic.track\"", format!("\"{fmt}\"")));
    }
    let ver = get("version")?;
    if ver != "1" {
        return Err(ctx.err("version", "1", ver));
    }
    let scheme = get("scheme")?.clone();
    if scheme.is_empty() {
        return Err(ctx.err("scheme", "a scheme name or path", "an empty value"));
    }
    let count = |k: &str| -> Result<usize> {
        let v = get(k)?;
        v.parse::<usize>()
            .ok()
            .filter(|&x| x <= 1 << 20)
            .ok_or_else(|| ctx.err(k, "a count ≥ 0", format!("\"{v}\"")))
    };
    Ok(TrackHeader {
        scheme,
        n: count("n")?,
        m: count("m")?,
        model: kv.get("model").cloned(),
        source: kv.get("source").cloned(),
        e_origin: kv.get("e_origin").cloned(),
    })
}

/// Where each of a track's values sits in a row (columns are found by name).
struct Columns {
    names: csv::StringRecord,
    frame: usize,
    timestamp: usize,
    confidence: usize,
    success: usize,
    x: Vec<usize>,
    y: Vec<usize>,
    e: Vec<usize>,
    /// pose_x, pose_y, pose_scale, pose_roll, when the track has a pose.
    pose: Option<Vec<usize>>,
    point_confidence: Option<Vec<usize>>,
}

impl Columns {
    /// Finds the columns of `n` points and `m` coefficients among `names`.
    fn locate(ctx: &Ctx, names: csv::StringRecord, n: usize, m: usize) -> Result<Columns> {
        let pos = column_positions(ctx, &names, n, m)?;
        let need = |c: &str| {
            pos.get(c)
                .copied()
                .ok_or_else(|| ctx.err(c, "a column", "nothing (missing)"))
        };
        let frame = need("frame")?;
        let timestamp = need("timestamp")?;
        let confidence = need("confidence")?;
        let success = need("success")?;
        let x = (0..n)
            .map(|i| need(&format!("x_{i}")))
            .collect::<Result<Vec<_>>>()?;
        let y = (0..n)
            .map(|i| need(&format!("y_{i}")))
            .collect::<Result<Vec<_>>>()?;
        let e = (1..=m)
            .map(|k| need(&format!("e_{k}")))
            .collect::<Result<Vec<_>>>()?;
        let pose_names = ["pose_x", "pose_y", "pose_scale", "pose_roll"];
        let npose = pose_names.iter().filter(|c| pos.contains_key(**c)).count();
        let pose = match npose {
            0 => None,
            4 => Some(
                pose_names
                    .iter()
                    .map(|c| need(c))
                    .collect::<Result<Vec<_>>>()?,
            ),
            _ => {
                let missing = pose_names
                    .iter()
                    .find(|c| !pos.contains_key(**c))
                    .copied()
                    .unwrap_or("pose_x");
                return Err(ctx.err(missing, "all four pose columns or none", "some of them"));
            }
        };
        let npc = (0..n)
            .filter(|i| pos.contains_key(&format!("p_{i}")))
            .count();
        let point_confidence = if npc == 0 {
            None
        } else {
            Some(
                (0..n)
                    .map(|i| need(&format!("p_{i}")))
                    .collect::<Result<Vec<_>>>()?,
            )
        };
        Ok(Columns {
            names,
            frame,
            timestamp,
            confidence,
            success,
            x,
            y,
            e,
            pose,
            point_confidence,
        })
    }

    /// One CSV row (`fr` names it in errors) as a track row; its values' ranges
    /// are checked by [`check_row`].
    fn row(&self, ctx: &Ctx, fr: &str, rec: &csv::StringRecord) -> Result<TrackRow> {
        let ncols = self.names.len();
        if rec.len() != ncols {
            return Err(ctx.err(fr, format!("{ncols} cells"), rec.len()));
        }
        let cellv = |c: usize| rec.get(c).unwrap_or("");
        let colname = |c: usize| self.names.get(c).unwrap_or("?");
        let int = |c: usize| -> Result<u64> {
            cellv(c).parse::<u64>().map_err(|_| {
                ctx.err(
                    format!("{fr}.{}", colname(c)),
                    "an integer ≥ 0",
                    format!("'{}'", cellv(c)),
                )
            })
        };
        let float = |c: usize, allow_empty: bool| -> Result<f64> {
            let s = cellv(c);
            if allow_empty && (s.is_empty() || s.eq_ignore_ascii_case("nan")) {
                return Ok(f64::NAN);
            }
            match s.parse::<f64>() {
                Ok(x) if x.is_finite() => Ok(x),
                _ => Err(ctx.err(
                    format!("{fr}.{}", colname(c)),
                    if allow_empty {
                        "a finite number or empty"
                    } else {
                        "a finite number"
                    },
                    format!("'{s}'"),
                )),
            }
        };
        let frame = int(self.frame)?;
        let success = match int(self.success)? {
            0 => false,
            1 => true,
            s => return Err(ctx.err(format!("{fr}.success"), "0 or 1", s)),
        };
        let timestamp = float(self.timestamp, false)?;
        let confidence = float(self.confidence, false)?;
        // A lost frame may leave its values empty.
        let lax = !success;
        let mut points = Vec::with_capacity(self.x.len());
        for (&cx, &cy) in self.x.iter().zip(&self.y) {
            points.push([float(cx, lax)?, float(cy, lax)?]);
        }
        let expression = self
            .e
            .iter()
            .map(|&c| float(c, lax))
            .collect::<Result<Vec<_>>>()?;
        // An optional group with every cell empty is absent in that row.
        let group = |cols: &Option<Vec<usize>>| -> Result<Option<Vec<f64>>> {
            let Some(cp) = cols else { return Ok(None) };
            let v = cp
                .iter()
                .map(|&c| float(c, lax))
                .collect::<Result<Vec<_>>>()?;
            Ok(if v.iter().all(|x| x.is_nan()) {
                None
            } else {
                Some(v)
            })
        };
        let pose = group(&self.pose)?.map(|v| Pose {
            x: v[0],
            y: v[1],
            scale: v[2],
            roll: v[3],
        });
        let point_confidence = group(&self.point_confidence)?;
        Ok(TrackRow {
            frame,
            timestamp,
            confidence,
            success,
            points,
            expression,
            pose,
            point_confidence,
        })
    }
}

/// Column name → position, each name once and indexed columns within their
/// group's range (`x_`, `y_`, `p_` below `n`; `e_` from 1 to `m`).
fn column_positions(
    ctx: &Ctx,
    names: &csv::StringRecord,
    n: usize,
    m: usize,
) -> Result<HashMap<String, usize>> {
    let mut pos: HashMap<String, usize> = HashMap::new();
    for (i, c) in names.iter().enumerate() {
        if pos.insert(c.to_string(), i).is_some() {
            return Err(ctx.err(c, "each column once", "a duplicate column"));
        }
        let bad = if let Some(k) = c.strip_prefix("e_") {
            k.parse::<usize>().map(|k| k == 0 || k > m).ok()
        } else if let Some(k) = c
            .strip_prefix("x_")
            .or(c.strip_prefix("y_"))
            .or(c.strip_prefix("p_"))
        {
            k.parse::<usize>().map(|k| k >= n).ok()
        } else {
            None
        };
        if bad == Some(true) {
            return Err(ctx.err(
                c,
                format!("columns for n = {n} points and m = {m} coefficients"),
                "a column outside them",
            ));
        }
    }
    Ok(pos)
}

impl Track {
    /// Reads a track; with `expected`, its scheme must match.
    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<Track> {
        let path = path.as_ref();
        Track::parse(
            &read_file(path)?,
            &path.display().to_string(),
            path.parent(),
            expected,
        )
    }

    /// Parses track bytes; `name` is used in errors.
    pub fn from_bytes(bytes: &[u8], name: &str, expected: Option<&Scheme>) -> Result<Track> {
        Track::parse(bytes, name, None, expected)
    }

    fn parse(
        bytes: &[u8],
        name: &str,
        base: Option<&Path>,
        expected: Option<&Scheme>,
    ) -> Result<Track> {
        let ctx = Ctx::new(name);
        let (comment, rest) = split_comment_line(&ctx, bytes)?;
        let header = parse_comment_line(&ctx, comment)?;
        check_header(&ctx, &header, base, expected)?;

        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(rest);
        let mut records = rdr.records();
        let names = match records.next() {
            Some(Ok(r)) => r,
            Some(Err(e)) => return Err(ctx.err("columns", "a header line of column names", e)),
            None => return Err(ctx.err("columns", "a header line of column names", "end of file")),
        };
        let columns = Columns::locate(&ctx, names, header.n, header.m)?;
        let mut rows = Vec::new();
        let mut prev = None;
        for (i, rec) in records.enumerate() {
            let fr = format!("rows[{i}]");
            let rec = rec.map_err(|e| ctx.err(&fr, "a CSV row of UTF-8 text", e))?;
            if rec.len() == 1 && rec.get(0) == Some("") {
                continue; // a blank line
            }
            let row = columns.row(&ctx, &fr, &rec)?;
            check_row(
                &ctx,
                rows.len(),
                &row,
                &header,
                columns.pose.is_some(),
                columns.point_confidence.is_some(),
                prev,
            )?;
            prev = Some(row.frame);
            rows.push(row);
        }
        Ok(Track {
            header,
            has_pose: columns.pose.is_some(),
            has_point_confidence: columns.point_confidence.is_some(),
            rows,
        })
    }

    /// The CSV text, after validating every row.
    pub fn to_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let ctx = Ctx::new(name);
        check_header(&ctx, &self.header, None, None)?;
        let mut s = comment_line(&self.header);
        s.push('\n');
        s.push_str(&column_names(&self.header, self.has_pose, self.has_point_confidence).join(","));
        s.push('\n');
        let mut prev = None;
        for (i, r) in self.rows.iter().enumerate() {
            check_row(
                &ctx,
                i,
                r,
                &self.header,
                self.has_pose,
                self.has_point_confidence,
                prev,
            )?;
            prev = Some(r.frame);
            s.push_str(&row_line(r, self.has_pose, self.has_point_confidence));
            s.push('\n');
        }
        Ok(s.into_bytes())
    }

    /// Writes the whole track atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut w = TrackWriter::create(
            path,
            self.header.clone(),
            self.has_pose,
            self.has_point_confidence,
        )?;
        for r in &self.rows {
            w.write_row(r)?;
        }
        w.finish()
    }
}

/// Writes a track row by row, as the tracker produces frames. Rows go to a
/// temporary file beside the target, which [`TrackWriter::finish`] renames over
/// it (SPEC.md, "Atomic writes"); dropping the writer without `finish` leaves
/// the target as it was.
pub struct TrackWriter {
    path: PathBuf,
    ctx: Ctx,
    header: TrackHeader,
    has_pose: bool,
    has_pc: bool,
    out: BufWriter<tempfile::NamedTempFile>,
    rows: usize,
    prev: Option<u64>,
}

impl TrackWriter {
    pub fn create(
        path: impl AsRef<Path>,
        header: TrackHeader,
        has_pose: bool,
        has_point_confidence: bool,
    ) -> Result<TrackWriter> {
        let path = path.as_ref().to_path_buf();
        let ctx = Ctx::new(path.display());
        check_header(&ctx, &header, None, None)?;
        let tmp = temp_beside(&path)?;
        let mut out = BufWriter::new(tmp);
        let head = format!(
            "{}\n{}\n",
            comment_line(&header),
            column_names(&header, has_pose, has_point_confidence).join(",")
        );
        out.write_all(head.as_bytes())
            .map_err(|e| FormatError::io(&path, "a writable file", &e))?;
        Ok(TrackWriter {
            path,
            ctx,
            header,
            has_pose,
            has_pc: has_point_confidence,
            out,
            rows: 0,
            prev: None,
        })
    }

    /// Appends one row (validated as a reader would).
    pub fn write_row(&mut self, row: &TrackRow) -> Result<()> {
        check_row(
            &self.ctx,
            self.rows,
            row,
            &self.header,
            self.has_pose,
            self.has_pc,
            self.prev,
        )?;
        let mut line = row_line(row, self.has_pose, self.has_pc);
        line.push('\n');
        self.out
            .write_all(line.as_bytes())
            .map_err(|e| FormatError::io(&self.path, "a writable file", &e))?;
        self.rows += 1;
        self.prev = Some(row.frame);
        Ok(())
    }

    /// Rows written so far.
    pub fn rows(&self) -> usize {
        self.rows
    }

    /// Flushes, syncs and renames the file into place.
    pub fn finish(self) -> Result<()> {
        let path = self.path;
        let tmp = self
            .out
            .into_inner()
            .map_err(|e| FormatError::io(&path, "a writable file", e.error()))?;
        persist(tmp, &path)
    }
}
