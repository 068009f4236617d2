//! What the fit's appearance refinement looks at for one training face
//! (SPEC.md, "fit features"): written by `tracker fit --features-out`, read by
//! `modeler fit-map --refine`, so the modeler learns from the tracker's own
//! numbers and never computes features itself.

use std::path::Path;

use crate::atomic::write_checked;
use crate::error::{read_with, Ctx, Result};
use crate::npz::{self, npy_bytes, Arrays, Out};
use crate::scheme::Scheme;

pub const FORMAT: &str = "mimic.fit_features";

#[derive(Debug, Clone, PartialEq)]
pub struct FitFeatures {
    /// The scheme of the points (the landmark map's, n points).
    pub scheme: Scheme,
    /// Patch half side, cell side and orientation bins of the features.
    pub patch: usize,
    pub cell: usize,
    pub bins: usize,
    /// D = n · (2·patch / cell)² · bins values (float32 in the file).
    pub features: Vec<f64>,
    /// The map's points in the canonical frame (n rows).
    pub points: Vec<[f64; 2]>,
    /// Canonical → image pixels: x = a·u − b·v + tx, y = b·u + a·v + ty.
    pub to_image: [f64; 4],
}

impl FitFeatures {
    pub fn read(path: impl AsRef<Path>) -> Result<FitFeatures> {
        read_with(path.as_ref(), FitFeatures::from_bytes)
    }

    pub fn from_bytes(bytes: &[u8], name: &str) -> Result<FitFeatures> {
        let ctx = Ctx::new(name);
        let z = npz::read_npz(&ctx, bytes)?;
        let ar = Arrays { ctx: &ctx, npz: &z };
        let scheme = npz::read_header_scheme(&ar, FORMAT, None)?;
        let n = scheme.len();
        let (patch, cell, bins) = ar.feature_layout(["patch", "cell", "bins"])?;
        let c = 2 * patch / cell;
        let (f, _) = ar.floats32("features", &[Some(n * c * c * bins)])?;
        let (p, _) = ar.floats("points", &[Some(n), Some(2)])?;
        let (t, _) = ar.floats("to_image", &[Some(4)])?;
        if t[0] == 0.0 && t[1] == 0.0 {
            return Err(ctx.err("to_image", "a similarity of non-zero scale", "scale 0"));
        }
        Ok(FitFeatures {
            scheme,
            patch,
            cell,
            bins,
            features: f.to_vec(),
            points: p.chunks_exact(2).map(|q| [q[0], q[1]]).collect(),
            to_image: [t[0], t[1], t[2], t[3]],
        })
    }

    pub fn to_bytes(&self, name: &str) -> Result<Vec<u8>> {
        let mut a = npz::header_members(FORMAT, &self.scheme);
        let int = |v: usize| i64::try_from(v).unwrap_or(i64::MAX);
        a.push(("patch", npy_bytes(&[], Out::I64(&[int(self.patch)]))));
        a.push(("cell", npy_bytes(&[], Out::I64(&[int(self.cell)]))));
        a.push(("bins", npy_bytes(&[], Out::I64(&[int(self.bins)]))));
        a.push((
            "features",
            npy_bytes(&[self.features.len()], Out::F32(&self.features)),
        ));
        let p: Vec<f64> = self.points.iter().flatten().copied().collect();
        a.push(("points", npy_bytes(&[self.points.len(), 2], Out::F64(&p))));
        a.push(("to_image", npy_bytes(&[4], Out::F64(&self.to_image))));
        npz::npz_bytes(name, &a)
    }

    /// Writes atomically, after checking that the bytes read back.
    pub fn write(&self, path: impl AsRef<Path>) -> Result<()> {
        write_checked(
            path.as_ref(),
            |name| self.to_bytes(name),
            FitFeatures::from_bytes,
        )
    }
}
