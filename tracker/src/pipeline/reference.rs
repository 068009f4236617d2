//! The enrolled appearance (every point's bunch of jets) and the canonical
//! region an enrollment's jets are computed in.

use super::params::{TrackerError, TrackerParams};
use crate::align::Similarity;
use crate::gabor::{GaborParams, JetTransform, TransformOptions};
use crate::image::{GrayImage, SimilarityTransform};
use crate::jet::{Jet, NormJet};

/// The image → normalised transform that puts `points` at the region's centre with
/// the configured RMS radius, without rotating them: the frame in which an
/// enrollment's jets are computed.
pub fn canonical_pose(
    points: &[[f64; 2]],
    params: &TrackerParams,
) -> Result<Similarity, TrackerError> {
    let n = points.len() as f64;
    if points.is_empty()
        || points
            .iter()
            .any(|p| !p[0].is_finite() || !p[1].is_finite())
    {
        return Err(TrackerError(
            "the points must be finite and at least one".into(),
        ));
    }
    let c = [
        points.iter().map(|p| p[0]).sum::<f64>() / n,
        points.iter().map(|p| p[1]).sum::<f64>() / n,
    ];
    let rms = (points
        .iter()
        .map(|p| (p[0] - c[0]).powi(2) + (p[1] - c[1]).powi(2))
        .sum::<f64>()
        / n)
        .sqrt();
    if rms < 1.0 {
        return Err(TrackerError(format!(
            "the points span {rms:.2} px: too small a face to track"
        )));
    }
    let s = params.rms_radius / rms;
    let half = params.region_size as f64 / 2.0;
    Ok(Similarity {
        a: s,
        b: 0.0,
        tx: half - s * c[0],
        ty: half - s * c[1],
    })
}

/// The region → image map that [`GrayImage::warp_similarity_into`] wants, from an
/// image → region pose.
pub fn region_to_image(pose: &Similarity) -> SimilarityTransform {
    pose.inverse().into()
}

/// Jets of `points` (image pixels) of one image, computed in the canonical region.
/// Returns the jets and the region pose used.
pub fn enroll_jets(
    gray: &GrayImage,
    points: &[[f64; 2]],
    params: &TrackerParams,
    gabor: &GaborParams,
) -> Result<(Vec<Jet>, Similarity), TrackerError> {
    let pose = canonical_pose(points, params)?;
    let mut region = GrayImage::new(params.region_size, params.region_size);
    gray.warp_similarity_into(&region_to_image(&pose), &mut region);
    let options = TransformOptions {
        pad: Some(params.jet_pad),
        ..TransformOptions::default()
    };
    let mut transform =
        JetTransform::with_options(params.region_size, params.region_size, gabor, &options);
    let field = transform.transform(&region);
    let jets = points
        .iter()
        .map(|p| {
            let q = pose.apply(*p);
            field.jet_at(q[0] as f32, q[1] as f32)
        })
        .collect();
    Ok((jets, pose))
}

/// The enrolled appearance of every point: for each point, one jet per view (a
/// "bunch"), and the reference shape in normalised coordinates.
#[derive(Clone, Debug)]
pub struct Reference {
    /// `bunches[i]`: point i's jets, one per view, normalised for eq. 5.
    pub bunches: Vec<Vec<NormJet>>,
    /// `raw[i]`: the same jets unnormalised (the phase estimate wants amplitudes).
    pub raw: Vec<Vec<Jet>>,
    /// The first view's points in the normalised region.
    pub shape: Vec<[f64; 2]>,
}

impl Reference {
    /// From the views' jets and points (image pixels). The first view defines the
    /// reference shape; every view's jets must come from [`enroll_jets`].
    pub fn new(
        views: &[(Vec<Jet>, Vec<[f64; 2]>)],
        params: &TrackerParams,
    ) -> Result<Reference, TrackerError> {
        let (first_jets, first_points) = views
            .first()
            .ok_or_else(|| TrackerError("the enrollment has no views".into()))?;
        let n = first_points.len();
        if n < 3 {
            return Err(TrackerError(format!(
                "the enrollment has {n} points; at least 3 are needed"
            )));
        }
        for (k, (jets, pts)) in views.iter().enumerate() {
            if jets.len() != n || pts.len() != n {
                return Err(TrackerError(format!(
                    "enrollment view {k} has {} jets and {} points, expected {n}",
                    jets.len(),
                    pts.len()
                )));
            }
        }
        let pose = canonical_pose(first_points, params)?;
        let shape = pose.apply_all(first_points);
        let mut bunches = vec![Vec::with_capacity(views.len()); n];
        let mut raw = vec![Vec::with_capacity(views.len()); n];
        for (jets, _) in views {
            for i in 0..n {
                if jets[i].norm() > 0.0 && jets[i].norm().is_finite() {
                    bunches[i].push(jets[i].normalized());
                    raw[i].push(jets[i]);
                }
            }
        }
        if let Some(i) = bunches.iter().position(|b| b.is_empty()) {
            return Err(TrackerError(format!(
                "point {i} has no usable (non-zero) jet in any view"
            )));
        }
        let _ = first_jets;
        Ok(Reference {
            bunches,
            raw,
            shape,
        })
    }

    pub fn len(&self) -> usize {
        self.shape.len()
    }

    pub fn is_empty(&self) -> bool {
        self.shape.is_empty()
    }

    /// Best similarity (eq. 5) of point `i`'s bunch with `jet`, and which view gave it.
    #[inline]
    pub fn similarity(&self, i: usize, jet: &NormJet) -> (f32, usize) {
        let mut best = (f32::NEG_INFINITY, 0);
        for (v, r) in self.bunches[i].iter().enumerate() {
            let s = r.dot(jet);
            if s > best.0 {
                best = (s, v);
            }
        }
        best
    }
}
