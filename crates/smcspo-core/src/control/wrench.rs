//! Joint torque → end-effector wrench. `τ_ext = Jᵀ F` (J the 6×n Jacobian of the end-effector
//! origin, world frame, linear rows first), so `F̂ = J (JᵀJ + μ² I)⁻¹ τ̂_ext`: the least-norm
//! wrench that explains the torque, damped near singularities. For the planar 3R arm J has
//! three non-zero rows (the in-plane force and the torque about the joint axes) and this is
//! `J_p⁻ᵀ τ̂` away from singularities. The result is expressed in the end-effector frame.
//!
//! For more than six joints the same wrench is `(J Jᵀ + μ² I₆)⁻¹ J τ̂` (the push-through
//! identity `J (JᵀJ + μ² Iₙ)⁻¹ = (J Jᵀ + μ² I₆)⁻¹ J`): a 6×6 solve instead of an n×n one.

use crate::model::{LinkFrame, WorldFrame, Wrench};
use nalgebra::{DMatrix, Matrix3, Matrix6, SMatrix, SVector, Vector3, Vector6};

/// The wrench components an arm's joints feel, `[fx, fy, fz, τx, τy, τz]` in the end-effector
/// frame: the rows of `Rᵀ J` (J the world Jacobian of the end-effector origin, linear rows
/// first, R the end effector's orientation) that are not zero relative to the largest, at the
/// configurations `qs` (any of them counts). A component no joint feels is not estimated: it
/// is outside the range of `J`, so the least-squares wrench leaves it at zero.
pub fn observable_axes(chain: &crate::model::Chain, qs: &[&[f64]]) -> crate::record::Axes {
    let mut data = crate::model::ChainData::new(chain);
    let mut seen = [false; 6];
    for q in qs {
        let jac = crate::model::jacobian(chain, &mut data, q).clone();
        let rt = data.o_m_tip.rot.transpose();
        let n = chain.nv();
        let mut rows = [0.0f64; 6];
        for c in 0..n {
            let lin = rt * Vector3::new(jac[(0, c)], jac[(1, c)], jac[(2, c)]);
            let ang = rt * Vector3::new(jac[(3, c)], jac[(4, c)], jac[(5, c)]);
            for k in 0..3 {
                rows[k] += lin[k] * lin[k];
                rows[3 + k] += ang[k] * ang[k];
            }
        }
        // Lengths and angles have different units: compare forces with forces, torques
        // with torques.
        let fmax = rows[..3].iter().fold(0.0f64, |a, b| a.max(*b));
        let tmax = rows[3..].iter().fold(0.0f64, |a, b| a.max(*b));
        for k in 0..3 {
            seen[k] |= fmax > 0.0 && rows[k] > 1e-18 * fmax;
            seen[3 + k] |= tmax > 0.0 && rows[3 + k] > 1e-18 * tmax;
        }
    }
    crate::record::Axes(seen)
}

/// The wrench solve of one arm (stack only: nothing to preallocate).
#[derive(Clone, Debug)]
pub struct WrenchSolver {
    n: usize,
}

impl WrenchSolver {
    pub fn new(n: usize) -> Self {
        WrenchSolver { n }
    }

    /// Wrench of the environment on the end effector, in the end-effector frame whose world
    /// orientation is `rot`, from the external joint torque `tau`.
    pub fn solve(
        &mut self,
        jac: &DMatrix<f64>,
        rot: &Matrix3<f64>,
        tau: &[f64],
        damping: f64,
    ) -> Wrench<LinkFrame> {
        let n = tau.len();
        debug_assert_eq!(n, self.n);
        // A tiny floor keeps the solve defined at an exact singularity with zero damping.
        let mu2 = (damping * damping).max(1e-12);
        let j = &jac.as_slice()[..6 * n];
        let f = match n {
            1 => solve_fixed::<1>(j, tau, mu2),
            2 => solve_fixed::<2>(j, tau, mu2),
            3 => solve_fixed::<3>(j, tau, mu2),
            4 => solve_fixed::<4>(j, tau, mu2),
            5 => solve_fixed::<5>(j, tau, mu2),
            6 => solve_fixed::<6>(j, tau, mu2),
            _ => solve_wide(j, tau, mu2),
        };
        let Some(f) = f else {
            return Wrench::ZERO;
        };
        let world = Wrench::<WorldFrame>::new(
            Vector3::new(f[0], f[1], f[2]),
            Vector3::new(f[3], f[4], f[5]),
        );
        let w = world.in_link(rot);
        if w.is_finite() {
            w
        } else {
            Wrench::ZERO
        }
    }
}

/// `(J Jᵀ + μ² I₆)⁻¹ J τ` for any n (the wide form, for n > 6): J is 6×n column-major, column
/// i is `j[6 i .. 6 i + 6]`.
fn solve_wide(j: &[f64], tau: &[f64], mu2: f64) -> Option<[f64; 6]> {
    let mut a = Matrix6::<f64>::zeros();
    let mut b = Vector6::<f64>::zeros();
    for (col, t) in j.chunks_exact(6).zip(tau) {
        let c = Vector6::from_column_slice(col);
        a += c * c.transpose();
        b += c * *t;
    }
    for i in 0..6 {
        a[(i, i)] += mu2;
    }
    if !a.iter().chain(b.iter()).all(|x| x.is_finite()) {
        return None;
    }
    Some(a.cholesky()?.solve(&b).into())
}

/// `J (JᵀJ + μ² I)⁻¹ τ` for a chain of `N ≤ 6` joints on the stack (unrolled by the
/// compiler; the arms of this field have 3 to 7 joints).
fn solve_fixed<const N: usize>(j: &[f64], tau: &[f64], mu2: f64) -> Option<[f64; 6]> {
    let jm = SMatrix::<f64, 6, N>::from_column_slice(j);
    let mut a = jm.tr_mul(&jm);
    for i in 0..N {
        a[(i, i)] += mu2;
    }
    if !a.iter().all(|x| x.is_finite()) {
        return None;
    }
    let y = a
        .cholesky()?
        .solve(&SVector::<f64, N>::from_column_slice(tau));
    Some((jm * y).into())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::DVector;

    /// The unrolled (n ≤ 6) and the wide path against the formula written with nalgebra's
    /// dense inverse, for every chain length (the wide form holds for any n).
    #[test]
    fn fixed_and_dynamic_paths_match_the_formula() {
        for n in 1..=8 {
            let jac = DMatrix::from_fn(6, n, |r, c| ((r * 5 + c * 3) % 7) as f64 * 0.1 - 0.3);
            let tau: Vec<f64> = (0..n).map(|i| 0.4 - 0.15 * i as f64).collect();
            let mu2 = 1e-3;
            let a = jac.transpose() * &jac + DMatrix::identity(n, n) * mu2;
            let expect = &jac * a.try_inverse().unwrap() * DVector::from_column_slice(&tau);
            let mut solver = WrenchSolver::new(n);
            let wide = solve_wide(jac.as_slice(), &tau, mu2).unwrap();
            let w = solver.solve(&jac, &Matrix3::identity(), &tau, mu2.sqrt());
            let got = w.to_array();
            for r in 0..6 {
                assert!((wide[r] - expect[r]).abs() < 1e-10, "n {n} wide row {r}");
                assert!((got[r] - expect[r]).abs() < 1e-10, "n {n} row {r}");
            }
        }
    }

    #[test]
    fn non_finite_jacobian_gives_zero_wrench() {
        let mut jac = DMatrix::from_element(6, 3, 0.1);
        jac[(2, 1)] = f64::NAN;
        let w = WrenchSolver::new(3).solve(&jac, &Matrix3::identity(), &[1.0, 2.0, 3.0], 0.0);
        assert_eq!(w, Wrench::ZERO);
    }
}
