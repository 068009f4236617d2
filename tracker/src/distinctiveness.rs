//! How well a point's jet tells it from its neighbourhood: a point on a flat
//! patch (a cheek, the forehead) has a jet like its neighbours' and will not be
//! found again reliably by the saccadic search. For choosing and checking the
//! points of an enrollment.

use crate::gabor::{GaborParams, JetTransform, TransformOptions};
use crate::image::GrayImage;
use crate::jet::magnitude_similarity;
use crate::pipeline::{canonical_pose, region_to_image, TrackerParams};

/// Ring on which a point's jet is compared with its neighbours', region pixels:
/// a few pixels is where the search must tell the point from its surroundings.
const RING_RADIUS: f32 = 5.0;
const RING_POINTS: usize = 8;

/// Jet distinctiveness of each placed point: 1 − the mean amplitude similarity
/// (`jet::magnitude_similarity`; eq. 5's phase term turns within a pixel or two
/// anywhere, so it would call every point distinct) between the point's jet and
/// those 8 points 5 region pixels around it, with the jets computed like the
/// enrollment's (`pipeline::enroll_jets`: the face-normalised region of the placed
/// points, default parameters). Near 0: a flat patch. `None` for a point not
/// placed; all `None` when the placed points do not make a face region.
pub fn jet_distinctiveness(gray: &GrayImage, points: &[Option<[f64; 2]>]) -> Vec<Option<f32>> {
    let placed: Vec<[f64; 2]> = points.iter().flatten().copied().collect();
    let params = TrackerParams::default();
    let Ok(pose) = canonical_pose(&placed, &params) else {
        return vec![None; points.len()];
    };
    let mut region = GrayImage::new(params.region_size, params.region_size);
    gray.warp_similarity_into(&region_to_image(&pose), &mut region);
    let options = TransformOptions {
        pad: Some(params.jet_pad),
        ..TransformOptions::default()
    };
    let mut transform = JetTransform::with_options(
        params.region_size,
        params.region_size,
        &GaborParams::default(),
        &options,
    );
    let field = transform.transform(&region);
    points
        .iter()
        .map(|p| {
            let q = pose.apply((*p)?);
            let (x, y) = (q[0] as f32, q[1] as f32);
            let j0 = field.jet_at(x, y);
            let mut sum = 0.0;
            for k in 0..RING_POINTS {
                let a = k as f32 * std::f32::consts::TAU / RING_POINTS as f32;
                sum += magnitude_similarity(
                    &j0,
                    &field.jet_at(x + RING_RADIUS * a.cos(), y + RING_RADIUS * a.sin()),
                );
            }
            Some(1.0 - sum / RING_POINTS as f32)
        })
        .collect()
}

/// The distinctiveness below which a point counts as flat: `ratio` of the median
/// over the points that have one (relative, because the level depends on the
/// image's contrast and sharpness). 0 (nothing is flat) with fewer than 3 points:
/// no median to speak of.
pub fn flat_limit(distinctiveness: &[Option<f32>], ratio: f32) -> f32 {
    let mut v: Vec<f32> = distinctiveness.iter().flatten().copied().collect();
    if v.len() < 3 {
        return 0.0;
    }
    v.sort_by(f32::total_cmp);
    ratio * v[v.len() / 2]
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Even shading (a linear ramp, which every DC-free Gabor kernel answers
    /// alike everywhere: a cheek) with a dark spot (a pupil, a nostril) at each of
    /// `spots`.
    fn shaded_with_spots(spots: &[[f64; 2]]) -> GrayImage {
        GrayImage::from_fn(500, 500, |x, y| {
            let on_spot = spots
                .iter()
                .any(|p| (x as f64 - p[0]).hypot(y as f64 - p[1]) < 8.0);
            if on_spot {
                0.1
            } else {
                0.5 + 0.0005 * (x as f32 - 250.0) + 0.0003 * (y as f32 - 250.0)
            }
        })
    }

    #[test]
    fn flat_points_score_low_and_spots_high() {
        // The region spans about ±2 RMS radii of the points: all inside the image,
        // and the flat points farther from the spots than the jets reach.
        let flat = [[130.0, 210.0], [135.0, 290.0], [120.0, 250.0]];
        let spots = [
            [360.0, 210.0],
            [365.0, 290.0],
            [380.0, 250.0],
            [350.0, 250.0],
        ];
        let gray = shaded_with_spots(&spots);
        let mut points: Vec<Option<[f64; 2]>> =
            flat.iter().chain(&spots).map(|p| Some(*p)).collect();
        points.push(None);
        let d = jet_distinctiveness(&gray, &points);
        assert_eq!(d.len(), points.len());
        assert_eq!(d[7], None, "a point not placed has no distinctiveness");
        let lo = d[..3].iter().map(|x| x.unwrap()).fold(0.0f32, f32::max);
        let hi = d[3..7].iter().map(|x| x.unwrap()).fold(1.0f32, f32::min);
        assert!(lo < 1e-3, "flat patch: {lo}");
        assert!(hi > 10.0 * lo.max(1e-4), "spots {hi} vs flat {lo}");
        let limit = flat_limit(&d, 0.3);
        assert!(
            d[..3].iter().all(|x| x.unwrap() < limit) && d[3..7].iter().all(|x| x.unwrap() > limit)
        );
    }

    #[test]
    fn too_few_points_give_nothing() {
        let gray = shaded_with_spots(&[]);
        // one point spans no face region
        assert_eq!(
            jet_distinctiveness(&gray, &[Some([50.0, 50.0]), None]),
            vec![None, None]
        );
        assert_eq!(flat_limit(&[Some(0.5), None, Some(0.1)], 0.3), 0.0);
        assert!((flat_limit(&[Some(0.5), Some(0.2), Some(0.1)], 0.5) - 0.1).abs() < 1e-7);
    }
}
