//! Landmark schemes (SPEC.md, "scheme"): which points a shape has, their names,
//! groups, lines to draw, mirror pairs and iBUG-68 correspondences.

use std::collections::HashSet;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::atomic::write_atomic;
use crate::error::{idx, join, read_file, Ctx, FormatError, Result};
use crate::json::{self, describe, J};

/// The built-in `paper38` scheme, as shipped in `formats/schemes/`.
pub const PAPER38_JSON: &str = include_str!("../schemes/paper38.json");
/// The built-in `ibug68` scheme.
pub const IBUG68_JSON: &str = include_str!("../schemes/ibug68.json");
/// Names of the built-in schemes; the first is the default.
pub const BUILTIN_NAMES: [&str; 2] = ["paper38", "ibug68"];

/// One landmark of a scheme.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct SchemePoint {
    pub name: String,
    pub group: String,
    /// The point is the centroid of these iBUG-68 points (0-based, 0..=67);
    /// `None`: no correspondence.
    pub ibug68: Option<Vec<usize>>,
}

/// A polyline to draw through point indices.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Line {
    pub points: Vec<usize>,
    pub closed: bool,
}

/// A landmark definition (SPEC.md, "scheme").
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct Scheme {
    pub name: String,
    pub description: String,
    pub groups: Vec<String>,
    pub points: Vec<SchemePoint>,
    pub lines: Vec<Line>,
    /// Left/right pairs `[i, j]`.
    pub mirror: Vec<[usize; 2]>,
}

fn valid_name(s: &str) -> bool {
    !s.is_empty()
        && s.bytes()
            .all(|b| b.is_ascii_lowercase() || b.is_ascii_digit() || b == b'_' || b == b'-')
}

impl Scheme {
    /// A built-in scheme by name (`paper38`, `ibug68`), or `None`.
    pub fn builtin(name: &str) -> Option<Scheme> {
        let text = match name {
            "paper38" => PAPER38_JSON,
            "ibug68" => IBUG68_JSON,
            _ => return None,
        };
        Scheme::from_bytes(text.as_bytes(), &format!("<built-in {name}>")).ok()
    }

    /// The default scheme, `paper38`.
    pub fn paper38() -> Scheme {
        Scheme::builtin("paper38").unwrap_or_else(|| Scheme {
            name: "paper38".into(),
            description: String::new(),
            groups: vec![],
            points: vec![],
            lines: vec![],
            mirror: vec![],
        })
    }

    /// `ibug68`.
    pub fn ibug68() -> Scheme {
        Scheme::builtin("ibug68").unwrap_or_else(|| Scheme {
            name: "ibug68".into(),
            description: String::new(),
            groups: vec![],
            points: vec![],
            lines: vec![],
            mirror: vec![],
        })
    }

    /// A built-in name, or else the path of a scheme file (what command-line
    /// options and the track's `scheme=` take).
    pub fn from_name_or_path(s: &str) -> Result<Scheme> {
        if let Some(sc) = Scheme::builtin(s) {
            return Ok(sc);
        }
        let p = Path::new(s);
        if !p.exists() && valid_name(s) {
            return Err(FormatError::new(
                s,
                "scheme",
                format!(
                    "a built-in scheme name ({}) or a scheme file",
                    BUILTIN_NAMES.join(", ")
                ),
                format!("\"{s}\""),
            ));
        }
        Scheme::read(p)
    }

    /// Number of points.
    pub fn len(&self) -> usize {
        self.points.len()
    }

    pub fn is_empty(&self) -> bool {
        self.points.is_empty()
    }

    /// Index of the point called `name`.
    pub fn index_of(&self, name: &str) -> Option<usize> {
        self.points.iter().position(|p| p.name == name)
    }

    /// Whether this is exactly the built-in scheme of its name (writers then
    /// refer to it by name instead of embedding it).
    pub fn is_builtin(&self) -> bool {
        Scheme::builtin(&self.name).is_some_and(|b| &b == self)
    }

    /// The drawing edges `[i, j]` of every line, consecutive pairs plus the
    /// closing pair of closed lines.
    pub fn edges(&self) -> Vec<[usize; 2]> {
        let mut out = Vec::new();
        for l in &self.lines {
            for w in l.points.windows(2) {
                out.push([w[0], w[1]]);
            }
            if l.closed && l.points.len() > 2 {
                if let (Some(&a), Some(&b)) = (l.points.last(), l.points.first()) {
                    out.push([a, b]);
                }
            }
        }
        out
    }

    /// Converts an iBUG-68 shape into this scheme: each point is the centroid
    /// of its `ibug68` indices (SPEC.md, "scheme"). Errors name the point that
    /// has no correspondence, or the shape's wrong length.
    pub fn from_ibug68(&self, shape68: &[[f64; 2]]) -> Result<Vec<[f64; 2]>> {
        let ctx = Ctx::new(format!("scheme {}", self.name));
        if shape68.len() != 68 {
            return Err(ctx.err("points", "68 iBUG-68 points", shape68.len()));
        }
        let mut out = Vec::with_capacity(self.len());
        for (i, p) in self.points.iter().enumerate() {
            let f = format!("points[{i}].ibug68");
            let ids = match &p.ibug68 {
                Some(ids) if !ids.is_empty() => ids,
                _ => {
                    return Err(ctx.err(
                        f,
                        "an iBUG-68 correspondence to convert into this scheme",
                        format!("none for point '{}'", p.name),
                    ))
                }
            };
            let (mut sx, mut sy) = (0.0, 0.0);
            for &k in ids {
                let q = shape68
                    .get(k)
                    .ok_or_else(|| ctx.err(&f, "indices in 0..67", k))?;
                sx += q[0];
                sy += q[1];
            }
            let c = ids.len() as f64;
            out.push([sx / c, sy / c]);
        }
        Ok(out)
    }

    /// Reads a scheme file.
    pub fn read(path: impl AsRef<Path>) -> Result<Scheme> {
        let path = path.as_ref();
        Scheme::from_bytes(&read_file(path)?, &path.display().to_string())
    }

    /// Parses scheme JSON; `name` is used in errors.
    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<Scheme> {
        let ctx = Ctx::new(name);
        let v = json::parse(&ctx, bytes)?;
        Scheme::from_value(&ctx, &v, "")
    }

    /// Parses a scheme object found at `field` (empty for a whole file).
    pub(crate) fn from_value(ctx: &Ctx, v: &Value, field: &str) -> Result<Scheme> {
        let j = J::new(ctx);
        let o = j.obj(v, field)?;
        // Each step stops at its first error and the steps run in this fixed
        // order, so a file with several faults always gives the same error (the
        // shared invalid vectors pin it).
        check_header(&j, o, field)?;
        let name = read_name(&j, o, field)?;
        let description = match j.opt(o, "description") {
            Some(d) => j.str(d, &join(field, "description"))?.to_string(),
            None => String::new(),
        };
        let groups = read_groups(&j, o, field)?;
        let points = read_points(&j, o, field, &groups)?;
        // Lines and mirror pairs refer to points by index, so they come after
        // the points are known.
        let lines = read_lines(&j, o, field, points.len())?;
        let mirror = read_mirror(&j, o, field, points.len())?;
        Ok(Scheme {
            name,
            description,
            groups,
            points,
            lines,
            mirror,
        })
    }

    /// The scheme as a JSON object (with `format` and `version`).
    pub fn to_value(&self) -> Value {
        let points: Vec<Value> = self
            .points
            .iter()
            .map(|p| {
                json!({"name": p.name, "group": p.group,
                       "ibug68": p.ibug68.as_ref().map(|v| json!(v)).unwrap_or(Value::Null)})
            })
            .collect();
        let lines: Vec<Value> = self
            .lines
            .iter()
            .map(|l| json!({"points": l.points, "closed": l.closed}))
            .collect();
        let mut o = Map::new();
        o.insert("format".into(), json!("mimic.scheme"));
        o.insert("version".into(), json!(1));
        o.insert("name".into(), json!(self.name));
        o.insert("description".into(), json!(self.description));
        o.insert("groups".into(), json!(self.groups));
        o.insert("points".into(), Value::Array(points));
        o.insert("lines".into(), Value::Array(lines));
        o.insert("mirror".into(), json!(self.mirror));
        Value::Object(o)
    }

    /// JSON text of the scheme.
    pub fn to_bytes(&self) -> Vec<u8> {
        json::to_bytes(&self.to_value())
    }

    /// Compact JSON text, as stored in NPZ `scheme_json`.
    pub fn to_json_string(&self) -> String {
        serde_json::to_string(&self.to_value()).unwrap_or_default()
    }

    /// Checks the scheme as a reader would (names, groups, indices).
    pub fn validate(&self) -> Result<()> {
        Scheme::from_bytes(&self.to_bytes(), &format!("scheme {}", self.name)).map(|_| ())
    }

    /// Writes a scheme file atomically.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let bytes = self.to_bytes();
        Scheme::from_bytes(&bytes, &path.display().to_string())?;
        write_atomic(path, &bytes)
    }
}

// The steps of `Scheme::from_value`. `field` is where the scheme object sits
// (empty for a whole file); every error names the field below it.

/// `format` and `version`. An embedded scheme may leave both out; a scheme
/// file must have them, and so must an embedded scheme that has either.
fn check_header(j: &J, o: &Map<String, Value>, field: &str) -> Result<()> {
    if field.is_empty() || o.contains_key("format") || o.contains_key("version") {
        let f = j.get(o, field, "format")?;
        if j.str(f, &join(field, "format"))? != "mimic.scheme" {
            return Err(j.err(&join(field, "format"), "\"mimic.scheme\"", describe(f)));
        }
        let ver = j.get(o, field, "version")?;
        if ver.as_i64() != Some(1) {
            return Err(j.err(&join(field, "version"), "1", describe(ver)));
        }
    }
    Ok(())
}

/// The scheme's `name`, restricted to [a-z0-9_-]+.
fn read_name(j: &J, o: &Map<String, Value>, field: &str) -> Result<String> {
    let fname = join(field, "name");
    let name = j.str(j.get(o, field, "name")?, &fname)?.to_string();
    if !valid_name(&name) {
        return Err(j.err(&fname, "a name of [a-z0-9_-]+", format!("\"{name}\"")));
    }
    Ok(name)
}

/// `groups`: strings, no name twice (a point names its group by name).
fn read_groups(j: &J, o: &Map<String, Value>, field: &str) -> Result<Vec<String>> {
    let fg = join(field, "groups");
    let groups: Vec<String> = j
        .arr(j.get(o, field, "groups")?, &fg)?
        .iter()
        .enumerate()
        .map(|(i, g)| j.str(g, &idx(&fg, i)).map(str::to_string))
        .collect::<Result<_>>()?;
    let mut seen = HashSet::new();
    for (i, g) in groups.iter().enumerate() {
        if !seen.insert(g.as_str()) {
            return Err(j.err(
                &idx(&fg, i),
                "a unique group name",
                format!("\"{g}\" again"),
            ));
        }
    }
    Ok(groups)
}

/// `points`: at least one, names unique, each in one of `groups`.
fn read_points(
    j: &J,
    o: &Map<String, Value>,
    field: &str,
    groups: &[String],
) -> Result<Vec<SchemePoint>> {
    let fp = join(field, "points");
    let pts = j.arr(j.get(o, field, "points")?, &fp)?;
    if pts.is_empty() {
        return Err(j.err(&fp, "at least one point", "an empty list"));
    }
    let mut points = Vec::with_capacity(pts.len());
    let mut names = HashSet::new();
    for (i, p) in pts.iter().enumerate() {
        let fi = idx(&fp, i);
        let po = j.obj(p, &fi)?;
        let pname = j
            .str(j.get(po, &fi, "name")?, &join(&fi, "name"))?
            .to_string();
        if !names.insert(pname.clone()) {
            return Err(j.err(
                &join(&fi, "name"),
                "a unique point name",
                format!("\"{pname}\" again"),
            ));
        }
        let gv = j.get(po, &fi, "group")?;
        let group = j.str(gv, &join(&fi, "group"))?.to_string();
        if !groups.contains(&group) {
            return Err(j.err(
                &join(&fi, "group"),
                "one of the scheme's groups",
                describe(gv),
            ));
        }
        let ibug68 = read_ibug68(j, po, &fi)?;
        points.push(SchemePoint {
            name: pname,
            group,
            ibug68,
        });
    }
    Ok(points)
}

/// A point's optional `ibug68`: absent means no correspondence; present, it
/// must list at least one index in 0..=67 (an empty centroid is undefined).
fn read_ibug68(j: &J, po: &Map<String, Value>, fi: &str) -> Result<Option<Vec<usize>>> {
    let fib = join(fi, "ibug68");
    let Some(a) = j.opt(po, "ibug68") else {
        return Ok(None);
    };
    let a = j.arr(a, &fib)?;
    if a.is_empty() {
        return Err(j.err(
            &fib,
            "a non-empty list of iBUG-68 indices or null",
            "an empty list",
        ));
    }
    let mut ids = Vec::with_capacity(a.len());
    for (k, x) in a.iter().enumerate() {
        let v = j.i64(x, &idx(&fib, k))?;
        if !(0..=67).contains(&v) {
            return Err(j.err(&idx(&fib, k), "an iBUG-68 index in 0..67", v));
        }
        ids.push(v as usize);
    }
    Ok(Some(ids))
}

/// An index into the `n` points (`n` ≥ 1: `read_points` refuses none).
fn point_index(j: &J, x: &Value, f: &str, n: usize) -> Result<usize> {
    let v = j.i64(x, f)?;
    if v < 0 || v as usize >= n {
        return Err(j.err(f, format!("a point index in 0..{}", n - 1), v));
    }
    Ok(v as usize)
}

/// The optional `lines`: polylines of at least 2 point indices, open unless
/// `closed` says otherwise.
fn read_lines(j: &J, o: &Map<String, Value>, field: &str, n: usize) -> Result<Vec<Line>> {
    let fl = join(field, "lines");
    let mut lines = Vec::new();
    let Some(lv) = j.opt(o, "lines") else {
        return Ok(lines);
    };
    for (i, l) in j.arr(lv, &fl)?.iter().enumerate() {
        let fi = idx(&fl, i);
        let lo = j.obj(l, &fi)?;
        let fpp = join(&fi, "points");
        let lp = j.arr(j.get(lo, &fi, "points")?, &fpp)?;
        if lp.len() < 2 {
            return Err(j.err(&fpp, "at least 2 point indices", format!("{}", lp.len())));
        }
        let lpts = lp
            .iter()
            .enumerate()
            .map(|(k, x)| point_index(j, x, &idx(&fpp, k), n))
            .collect::<Result<Vec<_>>>()?;
        let closed = match j.opt(lo, "closed") {
            Some(c) => j.bool(c, &join(&fi, "closed"))?,
            None => false,
        };
        lines.push(Line {
            points: lpts,
            closed,
        });
    }
    Ok(lines)
}

/// The optional `mirror`: pairs of two different points, each point in at
/// most one pair (a point has one mirror image).
fn read_mirror(j: &J, o: &Map<String, Value>, field: &str, n: usize) -> Result<Vec<[usize; 2]>> {
    let fm = join(field, "mirror");
    let mut mirror = Vec::new();
    let mut mirrored = HashSet::new();
    let Some(mv) = j.opt(o, "mirror") else {
        return Ok(mirror);
    };
    for (i, pair) in j.arr(mv, &fm)?.iter().enumerate() {
        let fi = idx(&fm, i);
        let a = j.arr_n(pair, &fi, 2)?;
        let p = point_index(j, &a[0], &idx(&fi, 0), n)?;
        let q = point_index(j, &a[1], &idx(&fi, 1), n)?;
        if p == q {
            return Err(j.err(&fi, "a pair of two different points", format!("[{p}, {q}]")));
        }
        for (k, x) in [(0, p), (1, q)] {
            if !mirrored.insert(x) {
                return Err(j.err(
                    &idx(&fi, k),
                    "a point in at most one mirror pair",
                    format!("{x} again"),
                ));
            }
        }
        mirror.push([p, q]);
    }
    Ok(mirror)
}

/// Reads the `scheme` value of a JSON file: a built-in name or an embedded
/// object (SPEC.md, "Schemes in files"), checked against `expected`.
pub(crate) fn scheme_from_value(
    ctx: &Ctx,
    v: &Value,
    field: &str,
    expected: Option<&Scheme>,
) -> Result<Scheme> {
    let sc = match v {
        Value::String(s) => Scheme::builtin(s).ok_or_else(|| {
            ctx.err(
                field,
                format!(
                    "a built-in scheme name ({}) or a scheme object",
                    BUILTIN_NAMES.join(", ")
                ),
                describe(v),
            )
        })?,
        Value::Object(_) => Scheme::from_value(ctx, v, field)?,
        _ => return Err(ctx.err(field, "a scheme name or a scheme object", describe(v))),
    };
    check_expected(ctx, field, &sc.name, sc.len(), expected)?;
    Ok(sc)
}

/// Rejects a scheme with another name or point count than `expected`.
pub(crate) fn check_expected(
    ctx: &Ctx,
    field: &str,
    name: &str,
    n: usize,
    expected: Option<&Scheme>,
) -> Result<()> {
    if let Some(e) = expected {
        if e.name != name || e.len() != n {
            return Err(ctx.err(
                field,
                format!("scheme {} with {} points", e.name, e.len()),
                format!("scheme {name} with {n} points"),
            ));
        }
    }
    Ok(())
}

/// The `scheme` value a JSON writer puts in: the name of an unchanged
/// built-in, else the whole scheme.
pub(crate) fn scheme_to_value(s: &Scheme) -> Value {
    if s.is_builtin() {
        Value::String(s.name.clone())
    } else {
        s.to_value()
    }
}
