//! Landmark error as the benchmarks report it: NME, the mean point distance over
//! the outer-eye-corner distance, on all points or the "inner" ones (iBUG's 49 for
//! ibug68: no jaw, no inner mouth corners; every non-contour point otherwise).

use mimic_formats::Scheme;

/// The outer eye corners of a scheme (right, left), by their names in the built-ins.
pub fn eye_corners(scheme: &Scheme) -> Option<(usize, usize)> {
    let find = |names: &[&str]| names.iter().find_map(|n| scheme.index_of(n));
    Some((
        find(&["eye_r_outer", "eye_r_0"])?,
        find(&["eye_l_outer", "eye_l_3"])?,
    ))
}

/// Indices of the inner points.
pub fn inner_points(scheme: &Scheme) -> Vec<usize> {
    (0..scheme.len())
        .filter(|&i| {
            scheme.points[i].group != "contour"
                && !(scheme.name == "ibug68" && (i == 60 || i == 64))
        })
        .collect()
}

/// NME of `pred` against `truth` over `subset`, normalised by the distance of the
/// truth's points `eyes`.
pub fn nme(pred: &[[f64; 2]], truth: &[[f64; 2]], subset: &[usize], eyes: (usize, usize)) -> f64 {
    let d = dist(truth[eyes.0], truth[eyes.1]);
    subset.iter().map(|&i| dist(pred[i], truth[i])).sum::<f64>() / subset.len() as f64 / d
}

pub fn dist(a: [f64; 2], b: [f64; 2]) -> f64 {
    (a[0] - b[0]).hypot(a[1] - b[1])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nme_of_a_uniform_shift_is_the_shift_over_the_eye_distance() {
        let s = Scheme::ibug68();
        let eyes = eye_corners(&s).unwrap();
        assert_eq!(eyes, (36, 45));
        let truth: Vec<[f64; 2]> = (0..68).map(|i| [i as f64 * 3.0, (i % 7) as f64]).collect();
        let pred: Vec<[f64; 2]> = truth.iter().map(|p| [p[0] + 3.0, p[1] + 4.0]).collect();
        let inner = inner_points(&s);
        assert_eq!(inner.len(), 49);
        let d = dist(truth[36], truth[45]);
        assert!((nme(&pred, &truth, &inner, eyes) - 5.0 / d).abs() < 1e-12);
        assert!(eye_corners(&Scheme::paper38()).is_some());
    }
}
