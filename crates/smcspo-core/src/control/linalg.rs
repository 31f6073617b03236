//! Small dense solves in place, for the control hot path (n is a handful of joints): nalgebra's
//! decompositions take their matrix by value, which would allocate every cycle.

use nalgebra::{DMatrix, SMatrix, SVector};

/// Solve `A x = b` for symmetric positive-definite `A`, overwriting `b` with `x` (`a` may be
/// overwritten too). Chains of up to 6 joints go through nalgebra's fixed-size Cholesky, which
/// is unrolled and allocation-free; longer ones through [`cholesky_solve_in_place`]. Returns
/// false if `A` is not positive-definite or the solution is not finite.
pub fn spd_solve(a: &mut DMatrix<f64>, b: &mut [f64]) -> bool {
    match b.len() {
        1 => spd_solve_fixed::<1>(a, b),
        2 => spd_solve_fixed::<2>(a, b),
        3 => spd_solve_fixed::<3>(a, b),
        4 => spd_solve_fixed::<4>(a, b),
        5 => spd_solve_fixed::<5>(a, b),
        6 => spd_solve_fixed::<6>(a, b),
        _ => cholesky_solve_in_place(a, b) && b.iter().all(|x| x.is_finite()),
    }
}

fn spd_solve_fixed<const N: usize>(a: &DMatrix<f64>, b: &mut [f64]) -> bool {
    assert!(
        a.nrows() == N && a.ncols() == N,
        "spd_solve: matrix is not {N}x{N}"
    );
    let m = SMatrix::<f64, N, N>::from_column_slice(a.as_slice());
    // nalgebra's test `diag <= 0` lets a NaN through: refuse non-finite input up front.
    if !m.iter().all(|x| x.is_finite()) {
        return false;
    }
    let Some(chol) = m.cholesky() else {
        return false;
    };
    let mut x = SVector::<f64, N>::from_column_slice(b);
    chol.solve_mut(&mut x);
    if !x.iter().all(|v| v.is_finite()) {
        return false;
    }
    b.copy_from_slice(x.as_slice());
    true
}

/// Solve `A x = b` for symmetric positive-definite `A` by Cholesky, overwriting the lower
/// triangle of `a` with its factor and `b` with `x`. Returns false (leaving `b` unspecified) if
/// `A` is not positive-definite to working precision.
pub fn cholesky_solve_in_place(a: &mut DMatrix<f64>, b: &mut [f64]) -> bool {
    let n = b.len();
    assert!(
        a.nrows() == n && a.ncols() == n,
        "cholesky_solve_in_place: {}x{} matrix for {n} values",
        a.nrows(),
        a.ncols()
    );
    // Column-major storage: element (i, j) at i + n j. Plain slices let the loops vectorise.
    let m = a.as_mut_slice();
    for j in 0..n {
        let (done, rest) = m.split_at_mut(j * n);
        let col_j = &mut rest[..n];
        // Rows of L computed so far are columns 0..j: L(r, k) = done[r + n k].
        let mut d = col_j[j];
        for k in 0..j {
            let l = done[j + n * k];
            d -= l * l;
        }
        if !(d > 0.0 && d.is_finite()) {
            return false;
        }
        let d = d.sqrt();
        col_j[j] = d;
        for i in j + 1..n {
            let mut s = col_j[i];
            for k in 0..j {
                s -= done[i + n * k] * done[j + n * k];
            }
            col_j[i] = s / d;
        }
    }
    // L y = b, then Lᵀ x = y.
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= m[i + n * k] * b[k];
        }
        b[i] = s / m[i + n * i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= m[k + n * i] * b[k];
        }
        b[i] = s / m[i + n * i];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    #[test]
    fn matches_nalgebra() {
        for n in 1..9 {
            // A = BᵀB + I is SPD.
            let b = DMatrix::from_fn(n, n, |i, j| ((i * 7 + j * 3) % 5) as f64 * 0.3 - 0.5);
            let m = b.transpose() * &b + DMatrix::identity(n, n);
            let rhs: Vec<f64> = (0..n).map(|i| i as f64 - 1.5).collect();
            let expect = m
                .clone()
                .cholesky()
                .unwrap()
                .solve(&DVector::from_column_slice(&rhs));
            let mut a = m.clone();
            let mut x = rhs.clone();
            assert!(cholesky_solve_in_place(&mut a, &mut x));
            let mut a = m.clone();
            let mut y = rhs.clone();
            assert!(spd_solve(&mut a, &mut y));
            for i in 0..n {
                assert!((x[i] - expect[i]).abs() < 1e-13, "n = {n}");
                assert!((y[i] - expect[i]).abs() < 1e-13, "n = {n}");
            }
        }
        let mut bad = DMatrix::from_row_slice(2, 2, &[1.0, 2.0, 2.0, 1.0]);
        assert!(!cholesky_solve_in_place(&mut bad.clone(), &mut [1.0, 1.0]));
        assert!(!spd_solve(&mut bad, &mut [1.0, 1.0]));
        let mut nan = DMatrix::from_row_slice(2, 2, &[1.0, f64::NAN, f64::NAN, 1.0]);
        assert!(!spd_solve(&mut nan, &mut [1.0, 1.0]));
    }
}
