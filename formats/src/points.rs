//! One shape in a scheme (SPEC.md, "points"): `mimic.points` JSON, plus the
//! interchange formats iBUG `.pts` (1-based) and menpo `.ljson` (`[y, x]`).

use std::path::Path;

use serde_json::{json, Map, Value};

use crate::atomic::{write_atomic, write_checked};
use crate::error::{idx, join, read_file, read_with, Ctx, FormatError, Result, FILE_FIELD};
use crate::json::{self, describe, J};
use crate::scheme::{scheme_from_value, scheme_to_value, Scheme};

/// The image a shape lies on.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ImageRef {
    /// Relative to the points file's folder, or absolute.
    pub path: String,
    pub width: u32,
    pub height: u32,
}

/// One shape: a scheme and a coordinate for each of its points; `None` is a
/// point that is not placed (yet).
#[derive(Debug, Clone, PartialEq)]
pub struct Points {
    pub scheme: Scheme,
    pub image: Option<ImageRef>,
    pub points: Vec<Option<[f64; 2]>>,
}

/// Which file a shape is stored in, chosen by extension.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum PointsFormat {
    /// `mimic.points` JSON (any extension other than the two below).
    Json,
    /// iBUG `.pts`.
    Pts,
    /// menpo `.ljson`.
    Ljson,
}

impl PointsFormat {
    /// `.pts` → Pts, `.ljson` → Ljson, anything else → Json.
    pub fn from_path(path: &Path) -> PointsFormat {
        match path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
        {
            Some(e) if e == "pts" => PointsFormat::Pts,
            Some(e) if e == "ljson" => PointsFormat::Ljson,
            _ => PointsFormat::Json,
        }
    }
}

fn name_of(path: &Path) -> String {
    path.display().to_string()
}

/// Fits `pts` read from an interchange file to `scheme`: equal counts pass,
/// 68 points for a scheme other than `ibug68` are converted through its
/// correspondences (SPEC.md, "Interchange").
fn fit_to_scheme(
    ctx: &Ctx,
    pts: Vec<Option<[f64; 2]>>,
    scheme: &Scheme,
    field: &str,
) -> Result<Vec<Option<[f64; 2]>>> {
    if pts.len() == 68 && scheme.name != "ibug68" {
        let mut full = Vec::with_capacity(68);
        for (i, p) in pts.iter().enumerate() {
            match p {
                Some(p) => full.push(*p),
                None => {
                    return Err(ctx.err(
                        idx(field, i),
                        "a placed point (to convert 68 points into the scheme)",
                        "null",
                    ))
                }
            }
        }
        let conv = scheme
            .from_ibug68(&full)
            .map_err(|e| e.with_path(&ctx.path).in_field("scheme"))?;
        return Ok(conv.into_iter().map(Some).collect());
    }
    if pts.len() != scheme.len() {
        return Err(ctx.err(
            field,
            format!(
                "{} points (scheme {}) or 68 iBUG-68 points",
                scheme.len(),
                scheme.name
            ),
            pts.len(),
        ));
    }
    Ok(pts)
}

impl Points {
    /// A shape with every point placed.
    pub fn new(scheme: Scheme, points: Vec<[f64; 2]>) -> Points {
        Points {
            scheme,
            image: None,
            points: points.into_iter().map(Some).collect(),
        }
    }

    /// The coordinates if every point is placed.
    pub fn placed(&self) -> Option<Vec<[f64; 2]>> {
        self.points.iter().copied().collect()
    }

    // ------------------------------------------------------------ mimic.points

    /// Reads a `mimic.points` JSON file; with `expected`, its scheme must match.
    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<Points> {
        read_with(path.as_ref(), |b, name| {
            Points::from_bytes(b, name, expected)
        })
    }

    pub fn from_bytes(bytes: &[u8], name: &str, expected: Option<&Scheme>) -> Result<Points> {
        let ctx = Ctx::new(name);
        let j = J::new(&ctx);
        let v = json::parse(&ctx, bytes)?;
        let o = j.obj(&v, "")?;
        j.header(o, "mimic.points")?;
        let scheme = scheme_from_value(&ctx, j.get(o, "", "scheme")?, "scheme", expected)?;
        let image = match j.opt(o, "image") {
            None => None,
            Some(iv) => {
                let io = j.obj(iv, "image")?;
                let path = j
                    .str(j.get(io, "image", "path")?, "image.path")?
                    .to_string();
                let dim = |k: &str| -> Result<u32> {
                    let f = join("image", k);
                    let x = j.i64(j.get(io, "image", k)?, &f)?;
                    u32::try_from(x)
                        .ok()
                        .filter(|&x| x > 0)
                        .ok_or_else(|| j.err(&f, "a positive integer", x))
                };
                Some(ImageRef {
                    path,
                    width: dim("width")?,
                    height: dim("height")?,
                })
            }
        };
        let pv = j.get(o, "", "points")?;
        let arr = j.arr(pv, "points")?;
        if arr.len() != scheme.len() {
            return Err(j.err(
                "points",
                format!("{} points (scheme {})", scheme.len(), scheme.name),
                describe(pv),
            ));
        }
        let mut points = Vec::with_capacity(arr.len());
        for (i, p) in arr.iter().enumerate() {
            points.push(opt_point(&j, p, &idx("points", i))?);
        }
        Ok(Points {
            scheme,
            image,
            points,
        })
    }

    pub fn to_value(&self) -> Value {
        let mut o = Map::new();
        o.insert("format".into(), json!("mimic.points"));
        o.insert("version".into(), json!(1));
        o.insert("scheme".into(), scheme_to_value(&self.scheme));
        o.insert(
            "image".into(),
            match &self.image {
                Some(im) => json!({"path": im.path, "width": im.width, "height": im.height}),
                None => Value::Null,
            },
        );
        o.insert(
            "points".into(),
            Value::Array(self.points.iter().map(opt_point_value).collect()),
        );
        Value::Object(o)
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        json::to_bytes(&self.to_value())
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |_| Ok(self.to_bytes()),
            |b, name| Points::from_bytes(b, name, None),
        )
    }

    // ------------------------------------------------------------ by extension

    /// Reads by extension: `.pts`, `.ljson`, else JSON. The interchange formats
    /// need a scheme: `scheme` if given, else `ibug68` for 68 points and
    /// `paper38` for 38 (for JSON it is the expected scheme).
    pub fn read_any(path: impl AsRef<Path>, scheme: Option<&Scheme>) -> Result<Points> {
        let path = path.as_ref();
        match PointsFormat::from_path(path) {
            PointsFormat::Json => Points::read(path, scheme),
            PointsFormat::Pts => Points::read_pts(path, scheme),
            PointsFormat::Ljson => Points::read_ljson(path, scheme),
        }
    }

    /// Writes by extension, like [`Points::read_any`].
    pub fn write_any(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        match PointsFormat::from_path(path) {
            PointsFormat::Json => self.write(path),
            PointsFormat::Pts => self.write_pts(path),
            PointsFormat::Ljson => self.write_ljson(path),
        }
    }

    // ------------------------------------------------------------ iBUG .pts

    /// Reads an iBUG `.pts` file (1-based on disk, 0-based in memory). With no
    /// scheme, 68 points are `ibug68` and 38 are `paper38`.
    pub fn read_pts(path: impl AsRef<Path>, scheme: Option<&Scheme>) -> Result<Points> {
        let path = path.as_ref();
        Points::pts_from_bytes(&read_file(path)?, &name_of(path), scheme)
    }

    pub fn pts_from_bytes(bytes: &[u8], name: &str, scheme: Option<&Scheme>) -> Result<Points> {
        let ctx = Ctx::new(name);
        let text = std::str::from_utf8(bytes).map_err(|e| ctx.err(FILE_FIELD, "UTF-8 text", e))?;
        let text = text.strip_prefix('\u{feff}').unwrap_or(text);
        let mut lines = text.lines().map(str::trim).filter(|l| !l.is_empty());
        let mut header = |key: &str| -> Result<String> {
            let l = lines
                .next()
                .ok_or_else(|| ctx.err(key, format!("a '{key}:' line"), "end of file"))?;
            let v = l
                .strip_prefix(key)
                .and_then(|r| r.trim_start().strip_prefix(':'))
                .ok_or_else(|| {
                    ctx.err(key, format!("a '{key}:' line"), format!("'{}'", short(l)))
                })?;
            Ok(v.trim().to_string())
        };
        let ver = header("version")?;
        if ver != "1" && ver != "1.0" {
            return Err(ctx.err("version", "1", format!("'{}'", short(&ver))));
        }
        let np = header("n_points")?;
        let n: usize = np
            .parse()
            .ok()
            .filter(|&n| n > 0 && n <= 100_000)
            .ok_or_else(|| {
                ctx.err(
                    "n_points",
                    "a positive point count",
                    format!("'{}'", short(&np)),
                )
            })?;
        match lines.next() {
            Some("{") => {}
            other => {
                return Err(ctx.err(
                    "{",
                    "a '{' line",
                    other
                        .map(|l| format!("'{}'", short(l)))
                        .unwrap_or("end of file".into()),
                ))
            }
        }
        let mut pts = Vec::with_capacity(n);
        for i in 0..n {
            let f = idx("points", i);
            let l = lines
                .next()
                .ok_or_else(|| ctx.err(&f, "an 'x y' line", "end of file"))?;
            let mut it = l.split_whitespace();
            let (Some(a), Some(b), None) = (it.next(), it.next(), it.next()) else {
                return Err(ctx.err(&f, "an 'x y' line", format!("'{}'", short(l))));
            };
            let parse = |s: &str| s.parse::<f64>().ok().filter(|x| x.is_finite());
            let (Some(x), Some(y)) = (parse(a), parse(b)) else {
                return Err(ctx.err(&f, "two finite numbers", format!("'{}'", short(l))));
            };
            pts.push(Some([x - 1.0, y - 1.0]));
        }
        match lines.next() {
            Some("}") => {}
            other => {
                return Err(ctx.err(
                    "}",
                    format!("a '}}' line after {n} points"),
                    other
                        .map(|l| format!("'{}'", short(l)))
                        .unwrap_or("end of file".into()),
                ))
            }
        }
        let scheme = match scheme {
            Some(s) => s.clone(),
            None => default_scheme(&ctx, n)?,
        };
        let points = fit_to_scheme(&ctx, pts, &scheme, "points")?;
        Ok(Points {
            scheme,
            image: None,
            points,
        })
    }

    /// The `.pts` text; every point must be placed.
    pub fn to_pts_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let mut s = format!("version: 1\nn_points: {}\n{{\n", self.points.len());
        for (i, p) in self.points.iter().enumerate() {
            match p {
                Some([x, y]) if x.is_finite() && y.is_finite() => {
                    s.push_str(&format!("{} {}\n", x + 1.0, y + 1.0))
                }
                Some(_) => {
                    return Err(FormatError::new(
                        name,
                        idx("points", i),
                        "a finite point",
                        "NaN or infinity",
                    ))
                }
                None => {
                    return Err(FormatError::new(
                        name,
                        idx("points", i),
                        "a placed point (.pts cannot hold unplaced points)",
                        "null",
                    ))
                }
            }
        }
        s.push_str("}\n");
        Ok(s.into_bytes())
    }

    pub fn write_pts(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let b = self.to_pts_bytes(&name_of(path))?;
        write_atomic(path, &b)
    }

    // ------------------------------------------------------------ menpo .ljson

    /// Reads a menpo `.ljson` file (`[y, x]` on disk), versions 1 and 2.
    pub fn read_ljson(path: impl AsRef<Path>, scheme: Option<&Scheme>) -> Result<Points> {
        let path = path.as_ref();
        Points::ljson_from_bytes(&read_file(path)?, &name_of(path), scheme)
    }

    pub fn ljson_from_bytes(bytes: &[u8], name: &str, scheme: Option<&Scheme>) -> Result<Points> {
        let ctx = Ctx::new(name);
        let j = J::new(&ctx);
        let v = json::parse(&ctx, bytes)?;
        let o = j.obj(&v, "")?;
        let ver = j.get(o, "", "version")?;
        match ver.as_i64() {
            Some(1) | Some(2) => {}
            _ => return Err(j.err("version", "1 or 2", describe(ver))),
        }
        let lm = j.obj(j.get(o, "", "landmarks")?, "landmarks")?;
        let pa = j.arr(j.get(lm, "landmarks", "points")?, "landmarks.points")?;
        let mut pts = Vec::with_capacity(pa.len());
        for (i, p) in pa.iter().enumerate() {
            let f = idx("landmarks.points", i);
            pts.push(opt_point(&j, p, &f)?.map(|[y, x]| [x, y]));
        }
        if pts.is_empty() {
            return Err(j.err("landmarks.points", "at least one point", "an empty list"));
        }
        let scheme = match scheme {
            Some(s) => s.clone(),
            None => default_scheme(&ctx, pts.len()).map_err(|e| FormatError {
                field: "landmarks.points".into(),
                ..e
            })?,
        };
        let points = fit_to_scheme(&ctx, pts, &scheme, "landmarks.points")?;
        Ok(Points {
            scheme,
            image: None,
            points,
        })
    }

    pub fn to_ljson_value(&self) -> Value {
        let pts: Vec<Value> = self
            .points
            .iter()
            .map(|p| opt_point_value(&p.map(|[x, y]| [y, x])))
            .collect();
        let labels: Vec<Value> = self
            .scheme
            .groups
            .iter()
            .map(|g| {
                let mask: Vec<usize> = self
                    .scheme
                    .points
                    .iter()
                    .enumerate()
                    .filter(|(_, p)| &p.group == g)
                    .map(|(i, _)| i)
                    .collect();
                json!({"label": g, "mask": mask})
            })
            .collect();
        json!({
            "version": 2,
            "landmarks": {"points": pts, "connectivity": self.scheme.edges()},
            "labels": labels,
        })
    }

    pub fn to_ljson_bytes(&self) -> Vec<u8> {
        json::to_bytes(&self.to_ljson_value())
    }

    pub fn write_ljson(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let b = self.to_ljson_bytes();
        Points::ljson_from_bytes(&b, &name_of(path), Some(&self.scheme))?;
        write_atomic(path, &b)
    }
}

fn short(s: &str) -> String {
    let t: String = s.chars().take(40).collect();
    if t.len() < s.len() {
        format!("{t}…")
    } else {
        t
    }
}

fn default_scheme(ctx: &Ctx, n: usize) -> Result<Scheme> {
    match n {
        68 => Ok(Scheme::ibug68()),
        38 => Ok(Scheme::paper38()),
        _ => Err(ctx.err(
            "n_points",
            "68 or 38 points (or a scheme given to the reader)",
            n,
        )),
    }
}

/// `[x, y]` or `[null, null]`.
fn opt_point(j: &J<'_>, p: &Value, f: &str) -> Result<Option<[f64; 2]>> {
    if let Some(a) = p.as_array() {
        if a.len() == 2 && a[0].is_null() && a[1].is_null() {
            return Ok(None);
        }
        if a.len() == 2 && (a[0].is_null() || a[1].is_null()) {
            return Err(j.err(f, "[x, y] or [null, null]", "one coordinate null"));
        }
    }
    j.point2(p, f).map(Some)
}

fn opt_point_value(p: &Option<[f64; 2]>) -> Value {
    match p {
        Some(p) => json::pt2(p),
        None => json!([null, null]),
    }
}
