//! Choosing diverse frames to sample for an expression model: farthest-point
//! sampling in the space of aligned shapes (see `align::align_to_common_mean`),
//! so that a few samples cover the expressions a video holds instead of many
//! near-copies of the neutral face.

use crate::align::mean_shape;

/// Squared distance between two shapes: the sum over points (the PCA's metric).
fn sq_dist(a: &[[f64; 2]], b: &[[f64; 2]]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(p, q)| (p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2))
        .sum()
}

/// Farthest-point sampling: up to `k` indices into `shapes` (in one frame, equal
/// lengths), each the shape farthest from every shape in `taken` (already
/// sampled) and every one chosen before it. With nothing taken the first is the
/// shape nearest the mean: the most neutral one, which a model needs anyway.
/// Stops early when every shape coincides with one already taken or chosen.
pub fn farthest_point_sampling(shapes: &[Vec<[f64; 2]>], taken: &[usize], k: usize) -> Vec<usize> {
    let mut out = Vec::new();
    if shapes.is_empty() || k == 0 {
        return out;
    }
    let mut nearest = vec![f64::INFINITY; shapes.len()];
    let take = |nearest: &mut Vec<f64>, j: usize| {
        for (d, s) in nearest.iter_mut().zip(shapes) {
            *d = d.min(sq_dist(s, &shapes[j]));
        }
    };
    for &j in taken {
        take(&mut nearest, j);
    }
    if taken.is_empty() {
        let mean = mean_shape(shapes).expect("shapes is not empty");
        let j = (0..shapes.len())
            .min_by(|&a, &b| sq_dist(&shapes[a], &mean).total_cmp(&sq_dist(&shapes[b], &mean)))
            .expect("shapes is not empty");
        out.push(j);
        take(&mut nearest, j);
    }
    while out.len() < k {
        let Some((j, d)) = nearest
            .iter()
            .copied()
            .enumerate()
            .max_by(|a, b| a.1.total_cmp(&b.1))
        else {
            break;
        };
        if d <= 0.0 || d.is_nan() {
            break;
        }
        out.push(j);
        take(&mut nearest, j);
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    fn shape(dx: f64, dy: f64) -> Vec<[f64; 2]> {
        vec![[0.0, 0.0], [1.0, 0.0], [dx, 1.0 + dy]]
    }

    #[test]
    fn starts_neutral_then_takes_the_extremes() {
        // a cluster near neutral and two far expressions
        let shapes = vec![
            shape(0.0, 0.0),
            shape(0.1, 0.0),
            shape(-0.1, 0.0),
            shape(3.0, 0.0),
            shape(-3.0, 0.0),
        ];
        let got = farthest_point_sampling(&shapes, &[], 3);
        assert_eq!(got[0], 0, "the first is the one nearest the mean");
        let mut rest = got[1..].to_vec();
        rest.sort();
        assert_eq!(rest, vec![3, 4]);
    }

    #[test]
    fn taken_samples_are_avoided_and_duplicates_end_the_sampling() {
        let shapes = vec![
            shape(0.0, 0.0),
            shape(3.0, 0.0),
            shape(3.0, 0.0),
            shape(0.0, -2.0),
        ];
        // 1 is already sampled: its copy 2 is worth nothing, 3 and 0 are new
        let got = farthest_point_sampling(&shapes, &[1], 10);
        assert_eq!(got[0], 3);
        assert_eq!(got[1], 0);
        assert_eq!(got.len(), 2, "only copies are left: {got:?}");
        assert!(farthest_point_sampling(&[], &[], 3).is_empty());
        assert!(farthest_point_sampling(&shapes, &[], 0).is_empty());
    }
}
