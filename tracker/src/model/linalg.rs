//! Tiny dense helpers for the m × m normal equations (m ≈ 10), written out so the
//! per-frame path does not allocate (nalgebra's dynamic matrices would).

/// Solves `A x = b` for symmetric positive definite `A` (row-major `m × m`, only
/// the lower triangle is read) by Cholesky, in place: `a` is overwritten with the
/// factor, `b` with the solution. Returns false when `A` is not (numerically)
/// positive definite, leaving `b` unspecified.
pub(crate) fn cholesky_solve(a: &mut [f64], b: &mut [f64], m: usize) -> bool {
    debug_assert!(a.len() >= m * m && b.len() >= m);
    let mut trace = 0.0;
    for i in 0..m {
        trace += a[i * m + i].abs();
    }
    // A pivot this small relative to the matrix is rank deficiency, not data.
    let tiny = 1e-13 * trace.max(f64::MIN_POSITIVE);
    for j in 0..m {
        let mut d = a[j * m + j];
        for k in 0..j {
            d -= a[j * m + k] * a[j * m + k];
        }
        if !(d > tiny) {
            return false;
        }
        let d = d.sqrt();
        a[j * m + j] = d;
        for i in j + 1..m {
            let mut s = a[i * m + j];
            for k in 0..j {
                s -= a[i * m + k] * a[j * m + k];
            }
            a[i * m + j] = s / d;
        }
    }
    // forward: L y = b
    for i in 0..m {
        let mut s = b[i];
        for k in 0..i {
            s -= a[i * m + k] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    // backward: Lᵀ x = y
    for i in (0..m).rev() {
        let mut s = b[i];
        for k in i + 1..m {
            s -= a[k * m + i] * b[k];
        }
        b[i] = s / a[i * m + i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn solves_spd_and_rejects_singular() {
        // A = M Mᵀ + I
        let m = 4;
        let mm = [
            1.0, 2.0, 0.0, 1.0, 0.5, -1.0, 3.0, 0.0, 2.0, 0.0, 1.0, 1.0, 0.0, 1.0, -2.0, 4.0,
        ];
        let mut a = vec![0.0; 16];
        for i in 0..m {
            for j in 0..m {
                a[i * m + j] = (0..m).map(|k| mm[i * m + k] * mm[j * m + k]).sum::<f64>()
                    + if i == j { 1.0 } else { 0.0 };
            }
        }
        let x = [1.0, -2.0, 0.5, 3.0];
        let mut b: Vec<f64> = (0..m)
            .map(|i| (0..m).map(|j| a[i * m + j] * x[j]).sum())
            .collect();
        let mut f = a.clone();
        assert!(cholesky_solve(&mut f, &mut b, m));
        for i in 0..m {
            assert!((b[i] - x[i]).abs() < 1e-10);
        }
        let mut s = vec![1.0, 1.0, 1.0, 1.0];
        let mut r = vec![1.0, 1.0];
        assert!(!cholesky_solve(&mut s, &mut r, 2));
    }
}
