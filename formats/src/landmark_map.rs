//! A learned linear map from a landmark network's vertices to the points of a
//! scheme (SPEC.md, "landmark map"): each scheme point a weighted sum of a few
//! source vertices whose weights sum to one.

use std::path::Path;

use crate::atomic::write_checked;
use crate::error::{read_with, Ctx, Result};
use crate::npz::{self, npy_bytes, Arrays, Out};
use crate::scheme::Scheme;

pub const FORMAT: &str = "mimic.landmark_map";

/// Tolerance of the check that each row of weights sums to 1.
pub const TOLERANCE: f64 = 1e-6;

/// A landmark map (SPEC.md, "landmark map").
#[derive(Debug, Clone, PartialEq)]
pub struct LandmarkMap {
    /// The target scheme (n points).
    pub scheme: Scheme,
    /// What the map takes, e.g. `mediapipe.face_mesh.468` (not empty).
    pub source: String,
    /// How many source vertices (≥ 1).
    pub source_points: usize,
    /// n rows of K source vertex indices, each `< source_points`.
    pub indices: Vec<Vec<usize>>,
    /// n rows of K weights, each row summing to 1.
    pub weights: Vec<Vec<f64>>,
    /// Training faces the map was learned from (0 for a hand-written table).
    pub sample_count: u64,
    pub sample_ids: Option<Vec<String>>,
    /// The training faces' mean points in the canonical frame (n rows), where
    /// the appearance refinement looks; present whenever `refine` is.
    pub mean_points: Option<Vec<[f64; 2]>>,
    /// The learnt appearance refinement of the mapped points, if any.
    pub refine: Option<Refinement>,
}

/// A linear regression from gradient histograms around the mapped points to
/// their correction, both in the canonical frame (SPEC.md, "landmark map").
#[derive(Debug, Clone, PartialEq)]
pub struct Refinement {
    /// Half the side of the square patch around each point, canonical pixels.
    pub patch: usize,
    /// Side of a histogram cell (divides 2·patch).
    pub cell: usize,
    /// Orientation bins over 0..π.
    pub bins: usize,
    /// D = n · (2·patch / cell)² · bins feature means.
    pub feature_mean: Vec<f64>,
    /// D rows of 2n: correction (x0, y0, x1, y1, …) = (f − mean) · weights + bias.
    pub weights: Vec<f64>,
    pub bias: Vec<f64>,
}

impl Refinement {
    /// Feature values per point.
    pub fn per_point(&self) -> usize {
        let c = (2 * self.patch) / self.cell.max(1);
        c * c * self.bins
    }
}

impl LandmarkMap {
    /// K, the source vertices per scheme point.
    pub fn k(&self) -> usize {
        self.indices.first().map_or(0, |r| r.len())
    }

    /// The n scheme points of one set of source vertices (`source_points` of
    /// them, x and y first; a z or more is ignored). `None` when there are not
    /// `source_points` vertices, or one has fewer than 2 coordinates.
    pub fn apply<V: AsRef<[f64]>>(&self, vertices: &[V]) -> Option<Vec<[f64; 2]>> {
        if vertices.len() != self.source_points || vertices.iter().any(|v| v.as_ref().len() < 2) {
            return None;
        }
        self.indices
            .iter()
            .zip(&self.weights)
            .map(|(ix, w)| {
                let mut p = [0.0; 2];
                for (&i, &k) in ix.iter().zip(w) {
                    let v = vertices.get(i)?.as_ref();
                    p[0] += k * v[0];
                    p[1] += k * v[1];
                }
                Some(p)
            })
            .collect()
    }

    pub fn read(path: impl AsRef<Path>, expected: Option<&Scheme>) -> Result<LandmarkMap> {
        read_with(path.as_ref(), |b, name| {
            LandmarkMap::from_bytes(b, name, expected)
        })
    }

    pub fn from_bytes(bytes: &[u8], name: &str, expected: Option<&Scheme>) -> Result<LandmarkMap> {
        let ctx = Ctx::new(name);
        let z = npz::read_npz(&ctx, bytes)?;
        let ar = Arrays { ctx: &ctx, npz: &z };
        let scheme = npz::read_header_scheme(&ar, FORMAT, expected)?;
        let n = scheme.len();
        let source = ar.str0("source")?;
        if source.is_empty() {
            return Err(ctx.err("source", "a non-empty string", "\"\""));
        }
        let sp = ar.int0("source_points")?;
        if sp < 1 {
            return Err(ctx.err("source_points", "at least 1", sp));
        }
        let source_points =
            usize::try_from(sp).map_err(|_| ctx.err("source_points", "a vertex count", sp))?;
        let (ix, shape) = ar.ints("indices", &[Some(n), None])?;
        let k = shape[1];
        if k == 0 {
            return Err(ctx.err(
                "indices",
                format!("shape ({n}, K) with K ≥ 1"),
                npz::shape_str(&shape),
            ));
        }
        if let Some(i) = ix.iter().position(|&x| x < 0 || x >= sp) {
            return Err(ctx.err(
                npz::elem_field("indices", &shape, i),
                format!("a vertex index in 0..{}", sp - 1),
                ix[i],
            ));
        }
        let (w, _) = ar.floats("weights", &[Some(n), Some(k)])?;
        for (j, row) in w.chunks_exact(k).enumerate() {
            let s: f64 = row.iter().sum();
            if !s.is_finite() || (s - 1.0).abs() > TOLERANCE {
                return Err(ctx.err(
                    format!("weights[{j}]"),
                    "weights summing to 1",
                    format!("sum {s}"),
                ));
            }
        }
        let sc = ar.int0("sample_count")?;
        if sc < 0 {
            return Err(ctx.err("sample_count", "a count ≥ 0", sc));
        }
        let sample_ids = if ar.has("sample_ids") {
            let count = usize::try_from(sc).unwrap_or(usize::MAX);
            Some(ar.strs("sample_ids", &[Some(count)])?.to_vec())
        } else {
            None
        };
        let mean_points = if ar.has("mean_points") {
            let (m, _) = ar.floats("mean_points", &[Some(n), Some(2)])?;
            Some(m.chunks_exact(2).map(|p| [p[0], p[1]]).collect())
        } else {
            None
        };
        let refine = if ar.has("refine_weights") {
            if mean_points.is_none() {
                return Err(ctx.err(
                    "mean_points",
                    "present with refine_weights (the frame the refinement looks in)",
                    "missing",
                ));
            }
            Some(read_refinement(&ar, n)?)
        } else {
            None
        };
        Ok(LandmarkMap {
            scheme,
            source: source.to_string(),
            source_points,
            indices: ix
                .chunks_exact(k)
                .map(|r| r.iter().map(|&x| x as usize).collect())
                .collect(),
            weights: w.chunks_exact(k).map(|r| r.to_vec()).collect(),
            sample_count: sc as u64,
            sample_ids,
            mean_points,
            refine,
        })
    }

    /// The NPZ bytes (not validated; [`LandmarkMap::write`] validates). Rows of
    /// different lengths cannot be written: the error names the first one.
    pub fn to_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let ctx = Ctx::new(name);
        let k = self.k();
        for (key, lens) in [
            (
                "indices",
                self.indices.iter().map(|r| r.len()).collect::<Vec<_>>(),
            ),
            ("weights", self.weights.iter().map(|r| r.len()).collect()),
        ] {
            if let Some(j) = lens.iter().position(|&l| l != k) {
                return Err(ctx.err(
                    format!("{key}[{j}]"),
                    format!("K = {k} values (as indices[0])"),
                    lens[j],
                ));
            }
        }
        let mut a = npz::header_members(FORMAT, &self.scheme);
        a.push((
            "source",
            npy_bytes(&[], Out::Str(std::slice::from_ref(&self.source))),
        ));
        let sp = i64::try_from(self.source_points).unwrap_or(i64::MAX);
        a.push(("source_points", npy_bytes(&[], Out::I64(&[sp]))));
        let ix: Vec<i64> = self
            .indices
            .iter()
            .flatten()
            .map(|&i| i64::try_from(i).unwrap_or(i64::MAX))
            .collect();
        a.push((
            "indices",
            npy_bytes(&[self.indices.len(), k], Out::I64(&ix)),
        ));
        let w: Vec<f64> = self.weights.iter().flatten().copied().collect();
        a.push(("weights", npy_bytes(&[self.weights.len(), k], Out::F64(&w))));
        a.extend(npz::sample_members(self.sample_count, &self.sample_ids));
        if let Some(m) = &self.mean_points {
            let flat: Vec<f64> = m.iter().flatten().copied().collect();
            a.push(("mean_points", npy_bytes(&[m.len(), 2], Out::F64(&flat))));
        }
        if let Some(r) = &self.refine {
            let int = |v: usize| i64::try_from(v).unwrap_or(i64::MAX);
            a.push(("refine_patch", npy_bytes(&[], Out::I64(&[int(r.patch)]))));
            a.push(("refine_cell", npy_bytes(&[], Out::I64(&[int(r.cell)]))));
            a.push(("refine_bins", npy_bytes(&[], Out::I64(&[int(r.bins)]))));
            let d = r.feature_mean.len();
            a.push((
                "refine_feature_mean",
                npy_bytes(&[d], Out::F32(&r.feature_mean)),
            ));
            let cols = r.bias.len();
            a.push((
                "refine_weights",
                npy_bytes(&[d, cols], Out::F32(&r.weights)),
            ));
            a.push(("refine_bias", npy_bytes(&[cols], Out::F64(&r.bias))));
        }
        npz::npz_bytes(name, &a)
    }

    /// Writes atomically, after checking that the bytes read back. The
    /// refinement's float32 arrays are written as float32 (values rounded).
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |name| self.to_bytes(name),
            |b, name| LandmarkMap::from_bytes(b, name, None),
        )
    }
}

/// The `refine_*` members: the layout, and the arrays' shapes agreeing with
/// D = n · (2·patch / cell)² · bins.
fn read_refinement(ar: &Arrays, n: usize) -> Result<Refinement> {
    let (patch, cell, bins) = ar.feature_layout(["refine_patch", "refine_cell", "refine_bins"])?;
    let c = 2 * patch / cell;
    let d = n * c * c * bins;
    let (mean, _) = ar.floats32("refine_feature_mean", &[Some(d)])?;
    let (w, _) = ar.floats32("refine_weights", &[Some(d), Some(2 * n)])?;
    let (bias, _) = ar.floats("refine_bias", &[Some(2 * n)])?;
    Ok(Refinement {
        patch,
        cell,
        bins,
        feature_mean: mean.to_vec(),
        weights: w.to_vec(),
        bias: bias.to_vec(),
    })
}
