//! Joint torque → end-effector wrench. `τ_ext = Jᵀ F` (J the 6×n Jacobian of the end-effector
//! origin, world frame, linear rows first), so `F̂ = J (JᵀJ + μ² I)⁻¹ τ̂_ext`: the least-norm
//! wrench that explains the torque, damped near singularities. For the planar 3R arm J has
//! three non-zero rows (the in-plane force and the torque about the joint axes) and this is
//! `J_p⁻ᵀ τ̂` away from singularities. The result is expressed in the end-effector frame.

use super::linalg::cholesky_solve_in_place;
use nalgebra::{DMatrix, Matrix3, Vector3};

/// A wrench: force (N) and torque (N·m), both in one frame.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Wrench {
    pub force: [f64; 3],
    pub torque: [f64; 3],
}

impl Wrench {
    pub fn is_finite(&self) -> bool {
        self.force.iter().chain(&self.torque).all(|x| x.is_finite())
    }
}

/// Preallocated workspace for [`WrenchSolver::solve`].
#[derive(Clone, Debug)]
pub struct WrenchSolver {
    jtj: DMatrix<f64>,
}

impl WrenchSolver {
    pub fn new(n: usize) -> Self {
        WrenchSolver {
            jtj: DMatrix::zeros(n, n),
        }
    }

    /// Wrench of the environment on the end effector, in the end-effector frame whose world
    /// orientation is `rot`, from the external joint torque `tau`.
    pub fn solve(
        &mut self,
        jac: &DMatrix<f64>,
        rot: &Matrix3<f64>,
        tau: &[f64],
        damping: f64,
    ) -> Wrench {
        let n = tau.len();
        // A tiny floor keeps the solve defined at an exact singularity with zero damping.
        let mu2 = (damping * damping).max(1e-12);
        // J is 6×n column-major: column i is jac[6 i .. 6 i + 6].
        let j = jac.as_slice();
        {
            let m = self.jtj.as_mut_slice();
            for c in 0..n {
                let jc = &j[6 * c..6 * c + 6];
                for r in c..n {
                    let jr = &j[6 * r..6 * r + 6];
                    let s: f64 = jr.iter().zip(jc).map(|(a, b)| a * b).sum();
                    m[r + n * c] = s;
                    m[c + n * r] = s;
                }
                m[c + n * c] += mu2;
            }
        }
        let mut y = [0.0; super::MAX_JOINTS_PER_ARM];
        y[..n].copy_from_slice(tau);
        if !cholesky_solve_in_place(&mut self.jtj, &mut y[..n]) {
            return Wrench::default();
        }
        let mut f = [0.0; 6];
        for (c, yc) in y[..n].iter().enumerate() {
            for (fr, jr) in f.iter_mut().zip(&j[6 * c..6 * c + 6]) {
                *fr += jr * yc;
            }
        }
        let rt = rot.transpose();
        let force = rt * Vector3::new(f[0], f[1], f[2]);
        let torque = rt * Vector3::new(f[3], f[4], f[5]);
        let w = Wrench {
            force: force.into(),
            torque: torque.into(),
        };
        if w.is_finite() {
            w
        } else {
            Wrench::default()
        }
    }
}
