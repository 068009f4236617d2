//! Curated training shapes (SPEC.md, "sample set"): JSON, because people edit it.

use std::collections::HashSet;
use std::path::Path;

use serde_json::{json, Map, Value};

use crate::atomic::write_atomic;
use crate::error::{idx, join, read_file, Ctx, Result};
use crate::json::{self, describe, J};
use crate::scheme::{scheme_from_value, scheme_to_value, Scheme};

/// Where a sample comes from; paths are relative to the sample file's folder,
/// or absolute.
#[derive(Debug, Clone, PartialEq, Eq)]
pub enum SampleSource {
    Video { path: String, frame: u64 },
    Image { path: String },
}

/// A person's verdict on a sample.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SampleStatus {
    Accepted,
    /// Accepted after a person moved points.
    Corrected,
    Rejected,
}

impl SampleStatus {
    pub fn as_str(self) -> &'static str {
        match self {
            SampleStatus::Accepted => "accepted",
            SampleStatus::Corrected => "corrected",
            SampleStatus::Rejected => "rejected",
        }
    }

    pub fn parse(s: &str) -> Option<SampleStatus> {
        match s {
            "accepted" => Some(SampleStatus::Accepted),
            "corrected" => Some(SampleStatus::Corrected),
            "rejected" => Some(SampleStatus::Rejected),
            _ => None,
        }
    }

    /// Whether the modeler uses it (accepted and corrected).
    pub fn is_used(self) -> bool {
        self != SampleStatus::Rejected
    }
}

#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Unique in the file, e.g. `franck#120`.
    pub id: String,
    pub source: SampleSource,
    pub person: String,
    pub status: SampleStatus,
    /// n points, source pixels.
    pub points: Vec<[f64; 2]>,
    pub note: Option<String>,
}

/// A sample set (SPEC.md, "sample set").
#[derive(Debug, Clone, PartialEq)]
pub struct SampleSet {
    pub scheme: Scheme,
    pub samples: Vec<Sample>,
}

impl SampleSet {
    /// The samples the modeler uses (accepted and corrected).
    pub fn used(&self) -> impl Iterator<Item = &Sample> {
        self.samples.iter().filter(|s| s.status.is_used())
    }

    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<SampleSet> {
        let path = path.as_ref();
        SampleSet::from_bytes(&read_file(path)?, &path.display().to_string(), expected)
    }

    pub fn from_bytes(bytes: &[u8], name: &str, expected: Option<&Scheme>) -> Result<SampleSet> {
        let ctx = Ctx::new(name);
        let j = J::new(&ctx);
        let v = json::parse(&ctx, bytes)?;
        let o = j.obj(&v, "")?;
        j.header(o, "mimic.samples")?;
        let scheme = scheme_from_value(&ctx, j.get(o, "", "scheme")?, "scheme", expected)?;
        let n = scheme.len();
        let sa = j.arr(j.get(o, "", "samples")?, "samples")?;
        let mut samples = Vec::with_capacity(sa.len());
        let mut ids = HashSet::new();
        for (i, s) in sa.iter().enumerate() {
            let f = idx("samples", i);
            let so = j.obj(s, &f)?;
            let idv = j.get(so, &f, "id")?;
            let id = j.str(idv, &join(&f, "id"))?.to_string();
            if !ids.insert(id.clone()) {
                return Err(j.err(&join(&f, "id"), "an id unique in the file", describe(idv)));
            }
            let fs = join(&f, "source");
            let src = j.obj(j.get(so, &f, "source")?, &fs)?;
            let source = match (src.get("video"), src.get("image")) {
                (Some(vp), None) => {
                    let path = j.str(vp, &join(&fs, "video"))?.to_string();
                    let ff = join(&fs, "frame");
                    let frame = j.i64(j.get(src, &fs, "frame")?, &ff)?;
                    let frame = u64::try_from(frame)
                        .map_err(|_| j.err(&ff, "a frame number ≥ 0", frame))?;
                    SampleSource::Video { path, frame }
                }
                (None, Some(ip)) => SampleSource::Image {
                    path: j.str(ip, &join(&fs, "image"))?.to_string(),
                },
                _ => {
                    return Err(j.err(
                        &fs,
                        "{\"video\": path, \"frame\": n} or {\"image\": path}",
                        describe(&Value::Object(src.clone())),
                    ))
                }
            };
            let person = j
                .str(j.get(so, &f, "person")?, &join(&f, "person"))?
                .to_string();
            let stv = j.get(so, &f, "status")?;
            let status =
                SampleStatus::parse(j.str(stv, &join(&f, "status"))?).ok_or_else(|| {
                    j.err(
                        &join(&f, "status"),
                        "\"accepted\", \"corrected\" or \"rejected\"",
                        describe(stv),
                    )
                })?;
            let points = j.points2(j.get(so, &f, "points")?, &join(&f, "points"), Some(n))?;
            let note = match j.opt(so, "note") {
                Some(nv) => Some(j.str(nv, &join(&f, "note"))?.to_string()),
                None => None,
            };
            samples.push(Sample {
                id,
                source,
                person,
                status,
                points,
                note,
            });
        }
        Ok(SampleSet { scheme, samples })
    }

    pub fn to_value(&self) -> Value {
        let samples: Vec<Value> = self
            .samples
            .iter()
            .map(|s| {
                let mut o = Map::new();
                o.insert("id".into(), json!(s.id));
                o.insert(
                    "source".into(),
                    match &s.source {
                        SampleSource::Video { path, frame } => {
                            json!({"video": path, "frame": frame})
                        }
                        SampleSource::Image { path } => json!({"image": path}),
                    },
                );
                o.insert("person".into(), json!(s.person));
                o.insert("status".into(), json!(s.status.as_str()));
                o.insert("points".into(), json::pts2(&s.points));
                if let Some(nt) = &s.note {
                    o.insert("note".into(), json!(nt));
                }
                Value::Object(o)
            })
            .collect();
        json!({"format": "mimic.samples", "version": 1,
               "scheme": scheme_to_value(&self.scheme), "samples": samples})
    }

    pub fn to_bytes(&self) -> Vec<u8> {
        json::to_bytes(&self.to_value())
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let b = self.to_bytes();
        SampleSet::from_bytes(&b, &path.display().to_string(), None)?;
        write_atomic(path, &b)
    }
}
