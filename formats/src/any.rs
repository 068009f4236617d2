//! Any mimic file, by kind: what the `mimic-formats` tool and the shared test
//! vectors use (kinds as in `testdata/invalid/MANIFEST.json`).

use std::fmt;
use std::path::Path;

use crate::compare::Tree;
use crate::error::{read_file, Ctx, Result, FILE_FIELD};
use crate::{
    Character, Enrollment, EnrollmentView, ExpressionModel, Jet, LandmarkMap, Packet, Points,
    PointsFormat, Ref68, SampleSet, Scheme, Track, TrackRow,
};

/// A kind of file, named as on the command line.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Kind {
    Scheme,
    Points,
    Pts,
    Ljson,
    Enrollment,
    Samples,
    Model,
    LandmarkMap,
    Character,
    Track,
    Packet,
    Ref68,
}

impl Kind {
    pub const ALL: [Kind; 12] = [
        Kind::Scheme,
        Kind::Points,
        Kind::Pts,
        Kind::Ljson,
        Kind::Enrollment,
        Kind::Samples,
        Kind::Model,
        Kind::LandmarkMap,
        Kind::Character,
        Kind::Track,
        Kind::Packet,
        Kind::Ref68,
    ];

    pub fn name(self) -> &'static str {
        match self {
            Kind::Scheme => "scheme",
            Kind::Points => "points",
            Kind::Pts => "pts",
            Kind::Ljson => "ljson",
            Kind::Enrollment => "enrollment",
            Kind::Samples => "samples",
            Kind::Model => "model",
            Kind::LandmarkMap => "landmark_map",
            Kind::Character => "character",
            Kind::Track => "track",
            Kind::Packet => "packet",
            Kind::Ref68 => "ref68",
        }
    }

    pub fn parse(s: &str) -> Option<Kind> {
        Kind::ALL.into_iter().find(|k| k.name() == s)
    }

    /// Infers the kind from the extension and, where it does not decide, the
    /// content (`format` key of JSON and NPZ, first line of CSV, magic).
    pub fn infer(path: &Path) -> Result<Kind> {
        let bytes = read_file(path)?;
        Kind::infer_bytes(path, &bytes)
    }

    pub fn infer_bytes(path: &Path, bytes: &[u8]) -> Result<Kind> {
        let ctx = Ctx::new(path.display());
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(|e| e.to_ascii_lowercase())
            .unwrap_or_default();
        match ext.as_str() {
            "pts" => return Ok(Kind::Pts),
            "ljson" => return Ok(Kind::Ljson),
            "bin" | "packet" => return Ok(Kind::Packet),
            "npz" => return infer_npz(&ctx, bytes),
            "json" => return infer_json(&ctx, bytes),
            "csv" => return Ok(infer_csv(bytes)),
            _ => {}
        }
        if bytes.starts_with(b"MIMC") {
            Ok(Kind::Packet)
        } else if bytes.starts_with(b"PK") {
            infer_npz(&ctx, bytes)
        } else if bytes.trim_ascii_start().starts_with(b"{") {
            infer_json(&ctx, bytes)
        } else if bytes.trim_ascii_start().starts_with(b"version") {
            Ok(Kind::Pts)
        } else if bytes.starts_with(b"#") || bytes.starts_with(b"frame,found") {
            Ok(infer_csv(bytes))
        } else {
            Err(ctx.err(
                FILE_FIELD,
                "a mimic file (by extension or content)",
                "an unknown kind",
            ))
        }
    }
}

impl fmt::Display for Kind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

fn infer_npz(ctx: &Ctx, bytes: &[u8]) -> Result<Kind> {
    let z = crate::npz::read_npz(ctx, bytes)?;
    let ar = crate::npz::Arrays { ctx, npz: &z };
    match ar.str0("format")? {
        crate::enrollment::FORMAT => Ok(Kind::Enrollment),
        crate::expression_model::FORMAT => Ok(Kind::Model),
        crate::landmark_map::FORMAT => Ok(Kind::LandmarkMap),
        f => Err(ctx.err(
            "format",
            "\"mimic.enrollment\", \"mimic.expression_model\" or \"mimic.landmark_map\"",
            format!("\"{f}\""),
        )),
    }
}

fn infer_json(ctx: &Ctx, bytes: &[u8]) -> Result<Kind> {
    let v = crate::json::parse(ctx, bytes)?;
    let Some(o) = v.as_object() else {
        return Err(ctx.err(FILE_FIELD, "a JSON object", crate::json::describe(&v)));
    };
    match o.get("format") {
        None if o.contains_key("landmarks") => Ok(Kind::Ljson),
        None => Err(ctx.err("format", "a \"format\" key", "nothing (missing)")),
        Some(f) => match f.as_str() {
            Some("mimic.scheme") => Ok(Kind::Scheme),
            Some("mimic.points") => Ok(Kind::Points),
            Some("mimic.samples") => Ok(Kind::Samples),
            Some("mimic.character") => Ok(Kind::Character),
            _ => Err(ctx.err(
                "format",
                "\"mimic.scheme\", \"mimic.points\", \"mimic.samples\" or \"mimic.character\"",
                crate::json::describe(f),
            )),
        },
    }
}

fn infer_csv(bytes: &[u8]) -> Kind {
    let b = bytes.strip_prefix(b"\xef\xbb\xbf").unwrap_or(bytes);
    if b.starts_with(b"frame,found") {
        Kind::Ref68
    } else {
        Kind::Track
    }
}

/// The content of any mimic file.
#[derive(Debug, Clone, PartialEq)]
pub enum AnyFile {
    Scheme(Scheme),
    /// Points, from `mimic.points`, `.pts` or `.ljson`.
    Points(Points),
    Enrollment(Enrollment),
    Samples(SampleSet),
    Model(ExpressionModel),
    LandmarkMap(LandmarkMap),
    Character(Character),
    Track(Track),
    Packet(Packet),
    Ref68(Ref68),
}

impl AnyFile {
    /// Reads `path` as `kind` (inferred when `None`). `scheme` is the expected
    /// scheme of files that have one, and the scheme `.pts`/`.ljson` are read in.
    pub fn read(
        path: impl AsRef<Path>,
        kind: Option<Kind>,
        scheme: Option<&Scheme>,
    ) -> Result<(Kind, AnyFile)> {
        let path = path.as_ref();
        let kind = match kind {
            Some(k) => k,
            None => Kind::infer(path)?,
        };
        let f = match kind {
            Kind::Scheme => AnyFile::Scheme(Scheme::read(path)?),
            Kind::Points => AnyFile::Points(Points::read(path, scheme)?),
            Kind::Pts => AnyFile::Points(Points::read_pts(path, scheme)?),
            Kind::Ljson => AnyFile::Points(Points::read_ljson(path, scheme)?),
            Kind::Enrollment => AnyFile::Enrollment(Enrollment::read(path, scheme)?),
            Kind::Samples => AnyFile::Samples(SampleSet::read(path, scheme)?),
            Kind::Model => AnyFile::Model(ExpressionModel::read(path, scheme)?),
            Kind::LandmarkMap => AnyFile::LandmarkMap(LandmarkMap::read(path, scheme)?),
            Kind::Character => AnyFile::Character(Character::read(path)?),
            Kind::Track => AnyFile::Track(Track::read(path, scheme)?),
            Kind::Packet => AnyFile::Packet(Packet::read(path)?),
            Kind::Ref68 => AnyFile::Ref68(Ref68::read(path)?),
        };
        Ok((kind, f))
    }

    /// Writes with the Rust writer; points go by `out`'s extension (`.pts`,
    /// `.ljson`, else JSON) unless `kind` says `pts` or `ljson`.
    pub fn write(&self, path: impl AsRef<Path>, kind: Option<Kind>) -> Result<()> {
        let path = path.as_ref();
        match self {
            AnyFile::Scheme(x) => x.write(path),
            AnyFile::Points(x) => match (kind, PointsFormat::from_path(path)) {
                (Some(Kind::Pts), _) | (None | Some(Kind::Points), PointsFormat::Pts) => {
                    x.write_pts(path)
                }
                (Some(Kind::Ljson), _) | (None | Some(Kind::Points), PointsFormat::Ljson) => {
                    x.write_ljson(path)
                }
                _ => x.write(path),
            },
            AnyFile::Enrollment(x) => x.write(path),
            AnyFile::Samples(x) => x.write(path),
            AnyFile::Model(x) => x.write(path),
            AnyFile::LandmarkMap(x) => x.write(path),
            AnyFile::Character(x) => x.write(path),
            AnyFile::Track(x) => x.write(path),
            AnyFile::Packet(x) => x.write(path),
            AnyFile::Ref68(x) => x.write(path),
        }
    }

    /// A one-line summary, e.g. `expression model, scheme paper38, n=38, m=10`.
    pub fn summary(&self) -> String {
        match self {
            AnyFile::Scheme(s) => format!(
                "scheme {}, n={}, {} groups, {} lines, {} mirror pairs",
                s.name,
                s.len(),
                s.groups.len(),
                s.lines.len(),
                s.mirror.len()
            ),
            AnyFile::Points(p) => format!(
                "points, scheme {}, n={}, {} placed",
                p.scheme.name,
                p.scheme.len(),
                p.points.iter().filter(|x| x.is_some()).count()
            ),
            AnyFile::Enrollment(e) => {
                format!(
                    "enrollment, scheme {}, n={}, V={}",
                    e.scheme.name,
                    e.scheme.len(),
                    e.views.len()
                )
            }
            AnyFile::Samples(s) => format!(
                "sample set, scheme {}, n={}, {} samples ({} used)",
                s.scheme.name,
                s.scheme.len(),
                s.samples.len(),
                s.used().count()
            ),
            AnyFile::Model(m) => {
                format!(
                    "expression model, scheme {}, n={}, m={}",
                    m.scheme.name,
                    m.scheme.len(),
                    m.m()
                )
            }
            AnyFile::LandmarkMap(l) => format!(
                "landmark map, scheme {}, {} points from {} (K = {}), {} training faces",
                l.scheme.name,
                l.scheme.len(),
                l.source,
                l.k(),
                l.sample_count
            ),
            AnyFile::Character(c) => format!(
                "character {}, dims={}, l={}, m={}, {} strokes, imitation {}",
                c.name,
                c.dims,
                c.landmarks.len(),
                c.model.m,
                c.strokes.len(),
                if c.imitation.is_some() { "yes" } else { "no" }
            ),
            AnyFile::Track(t) => format!(
                "track, scheme {}, n={}, m={}, {} rows ({} success)",
                t.header.scheme,
                t.header.n,
                t.header.m,
                t.rows.len(),
                t.rows.iter().filter(|r| r.success).count()
            ),
            AnyFile::Packet(p) => format!(
                "packet, n={}, m={}, sequence {}, success {}",
                p.points.len(),
                p.expression.len(),
                p.sequence,
                p.success as u8
            ),
            AnyFile::Ref68(r) => format!(
                "reference track, {} frames ({} found)",
                r.frames.len(),
                r.frames.iter().filter(|f| f.found).count()
            ),
        }
    }

    /// The content as a [`Tree`] for comparison. Schemes are compared whole,
    /// whether a file named a built-in or embedded it.
    pub fn tree(&self) -> Tree {
        match self {
            AnyFile::Scheme(s) => scheme_tree(s),
            AnyFile::Points(p) => json_tree_with_scheme(p.to_value(), &p.scheme),
            AnyFile::Samples(s) => json_tree_with_scheme(s.to_value(), &s.scheme),
            AnyFile::Character(c) => Tree::from_json(&c.to_value()),
            AnyFile::Enrollment(e) => enrollment_tree(e),
            AnyFile::Model(m) => model_tree(m),
            AnyFile::LandmarkMap(l) => landmark_map_tree(l),
            AnyFile::Track(t) => track_tree(t),
            AnyFile::Packet(p) => packet_tree(p),
            AnyFile::Ref68(r) => ref68_tree(r),
        }
    }
}

// The trees of `AnyFile::tree`, one function per kind. The JSON kinds go
// through their `to_value`; the others (npz, packet, CSV) have no JSON form, so
// their fields are spelled out here, named as in SPEC.md so that a difference
// names the field a reader would look for.

/// A scheme compared whole: its full JSON, whether a file named a built-in or
/// embedded it.
fn scheme_tree(s: &Scheme) -> Tree {
    Tree::from_json(&s.to_value())
}

/// A JSON file's tree with its top-level `scheme` (a name or an embedded
/// scheme on disk) replaced by the whole scheme it resolved to.
fn json_tree_with_scheme(v: serde_json::Value, s: &Scheme) -> Tree {
    let mut t = Tree::from_json(&v);
    if let Tree::Map(m) = &mut t {
        for (k, x) in m.iter_mut() {
            if k == "scheme" {
                *x = scheme_tree(s);
            }
        }
    }
    t
}

/// Optional string lists (`sample_ids`) are `Null` when absent, so that a
/// missing list and an empty one differ.
fn opt_strings_tree(v: &Option<Vec<String>>) -> Tree {
    v.as_ref()
        .map(|v| Tree::List(v.iter().map(|s| Tree::S(s.clone())).collect()))
        .unwrap_or(Tree::Null)
}

fn enrollment_tree(e: &Enrollment) -> Tree {
    Tree::map(vec![
        ("scheme", scheme_tree(&e.scheme)),
        (
            "views",
            Tree::List(e.views.iter().map(enrollment_view_tree).collect()),
        ),
        ("gabor_k", Tree::f64s(&e.gabor_k)),
        ("gabor_phi", Tree::f64s(&e.gabor_phi)),
        ("gabor_sigma", Tree::F(e.gabor_sigma)),
    ])
}

fn enrollment_view_tree(v: &EnrollmentView) -> Tree {
    Tree::map(vec![
        ("jets", Tree::List(v.jets.iter().map(jet_tree).collect())),
        ("points", Tree::pts(&v.points)),
        (
            "image_size",
            Tree::List(v.image_size.iter().map(|&s| Tree::I(s as i64)).collect()),
        ),
        ("jet_scale", Tree::F(v.jet_scale)),
        ("source", Tree::S(v.source.clone())),
        ("person", Tree::S(v.person.clone())),
    ])
}

/// A jet as its re, im pairs, each `F32` (the looser tolerance): jets are
/// single precision.
fn jet_tree(j: &Jet) -> Tree {
    Tree::List(
        j.iter()
            .flat_map(|c| [Tree::F32(c.re as f64), Tree::F32(c.im as f64)])
            .collect(),
    )
}

fn model_tree(m: &ExpressionModel) -> Tree {
    Tree::map(vec![
        ("scheme", scheme_tree(&m.scheme)),
        ("mean", Tree::pts(&m.mean)),
        (
            "eigen_expressions",
            Tree::List(m.eigen_expressions.iter().map(|e| Tree::pts(e)).collect()),
        ),
        ("eigenvalues", Tree::f64s(&m.eigenvalues)),
        ("eigenvalues_all", Tree::f64s(&m.eigenvalues_all)),
        ("variance_explained", Tree::F(m.variance_explained)),
        ("weights", Tree::f64s(&m.weights)),
        ("sample_count", Tree::I(m.sample_count as i64)),
        ("sample_ids", opt_strings_tree(&m.sample_ids)),
    ])
}

fn landmark_map_tree(l: &LandmarkMap) -> Tree {
    Tree::map(vec![
        ("scheme", scheme_tree(&l.scheme)),
        ("source", Tree::S(l.source.clone())),
        ("source_points", Tree::I(l.source_points as i64)),
        (
            "indices",
            Tree::List(
                l.indices
                    .iter()
                    .map(|r| Tree::List(r.iter().map(|&i| Tree::I(i as i64)).collect()))
                    .collect(),
            ),
        ),
        (
            "weights",
            Tree::List(l.weights.iter().map(|r| Tree::f64s(r)).collect()),
        ),
        ("sample_count", Tree::I(l.sample_count as i64)),
        ("sample_ids", opt_strings_tree(&l.sample_ids)),
        (
            "mean_points",
            l.mean_points
                .as_ref()
                .map(|m| Tree::List(m.iter().map(|p| Tree::f64s(p)).collect()))
                .unwrap_or(Tree::Null),
        ),
        (
            "refine",
            l.refine
                .as_ref()
                .map(|r| {
                    Tree::map(vec![
                        ("patch", Tree::I(r.patch as i64)),
                        ("cell", Tree::I(r.cell as i64)),
                        ("bins", Tree::I(r.bins as i64)),
                        ("feature_mean", Tree::f64s(&r.feature_mean)),
                        ("weights", Tree::f64s(&r.weights)),
                        ("bias", Tree::f64s(&r.bias)),
                    ])
                })
                .unwrap_or(Tree::Null),
        ),
    ])
}

fn track_tree(t: &Track) -> Tree {
    Tree::map(vec![
        (
            "header",
            Tree::map(vec![
                ("scheme", Tree::S(t.header.scheme.clone())),
                ("n", Tree::I(t.header.n as i64)),
                ("m", Tree::I(t.header.m as i64)),
                ("model", Tree::opt_s(&t.header.model)),
                ("source", Tree::opt_s(&t.header.source)),
            ]),
        ),
        ("has_pose", Tree::B(t.has_pose)),
        ("has_point_confidence", Tree::B(t.has_point_confidence)),
        (
            "rows",
            Tree::List(t.rows.iter().map(track_row_tree).collect()),
        ),
    ])
}

/// One row; the optional columns are `Null` where the track has none.
fn track_row_tree(r: &TrackRow) -> Tree {
    Tree::map(vec![
        ("frame", Tree::I(r.frame as i64)),
        ("timestamp", Tree::F(r.timestamp)),
        ("confidence", Tree::F(r.confidence)),
        ("success", Tree::B(r.success)),
        ("points", Tree::pts(&r.points)),
        ("expression", Tree::f64s(&r.expression)),
        (
            "pose",
            r.pose
                .map(|p| Tree::f64s(&[p.x, p.y, p.scale, p.roll]))
                .unwrap_or(Tree::Null),
        ),
        (
            "point_confidence",
            r.point_confidence
                .as_ref()
                .map(|p| Tree::f64s(p))
                .unwrap_or(Tree::Null),
        ),
    ])
}

/// A packet's floats are f32 on the wire, so they are `F32` (the looser
/// tolerance).
fn packet_tree(p: &Packet) -> Tree {
    let f32s = |v: &[f32]| Tree::List(v.iter().map(|&x| Tree::F32(x as f64)).collect());
    Tree::map(vec![
        ("success", Tree::B(p.success)),
        ("pose_valid", Tree::B(p.pose_valid)),
        ("sequence", Tree::I(p.sequence as i64)),
        ("timestamp", Tree::F(p.timestamp)),
        ("confidence", Tree::F32(p.confidence as f64)),
        ("pose", f32s(&p.pose)),
        (
            "points",
            Tree::List(p.points.iter().map(|q| f32s(q)).collect()),
        ),
        ("expression", f32s(&p.expression)),
        (
            "point_confidence",
            Tree::List(
                p.point_confidence
                    .iter()
                    .map(|&c| Tree::I(c as i64))
                    .collect(),
            ),
        ),
    ])
}

fn ref68_tree(r: &Ref68) -> Tree {
    Tree::List(
        r.frames
            .iter()
            .map(|f| {
                Tree::map(vec![
                    ("frame", Tree::I(f.frame as i64)),
                    ("found", Tree::B(f.found)),
                    ("points", Tree::pts(&f.points)),
                ])
            })
            .collect(),
    )
}

/// Reads two files as the same kind and returns their first difference.
pub fn same_content(a: &AnyFile, b: &AnyFile) -> Option<String> {
    crate::compare::diff(&a.tree(), &b.tree())
}
