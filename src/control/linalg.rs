//! Small dense solves in place, for the control hot path (n is a handful of joints): nalgebra's
//! decompositions take their matrix by value, which would allocate every cycle.

use nalgebra::DMatrix;

/// Solve `A x = b` for symmetric positive-definite `A` by Cholesky, overwriting `a` with its
/// factor and `b` with `x`. Returns false (leaving `b` unspecified) if `A` is not
/// positive-definite to working precision.
pub fn cholesky_solve_in_place(a: &mut DMatrix<f64>, b: &mut [f64]) -> bool {
    let n = b.len();
    debug_assert_eq!(a.nrows(), n);
    for j in 0..n {
        let mut d = a[(j, j)];
        for k in 0..j {
            d -= a[(j, k)] * a[(j, k)];
        }
        if !(d > 0.0) || !d.is_finite() {
            return false;
        }
        let d = d.sqrt();
        a[(j, j)] = d;
        for i in j + 1..n {
            let mut s = a[(i, j)];
            for k in 0..j {
                s -= a[(i, k)] * a[(j, k)];
            }
            a[(i, j)] = s / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= a[(i, k)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= a[(k, i)] * b[k];
        }
        b[i] = s / a[(i, i)];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn matches_nalgebra() {
        let m = DMatrix::from_row_slice(3, 3, &[4.0, 1.0, 0.5, 1.0, 3.0, 0.2, 0.5, 0.2, 2.0]);
        let b = [1.0, -2.0, 0.5];
        let expect = m
            .clone()
            .cholesky()
            .unwrap()
            .solve(&DVector::from_column_slice(&b));
        let mut a = m.clone();
        let mut x = b;
        assert!(cholesky_solve_in_place(&mut a, &mut x));
        for i in 0..3 {
            assert!((x[i] - expect[i]).abs() < 1e-14);
        }
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_solve_in_place(&mut bad, &mut [1.0, 1.0]));
    }
}
