//! Joint friction: one model family for the simulated plant (`sim.friction`) and for the
//! controller's compensation (`control.friction`), so that what identification fits is what
//! the plant has.
//!
//! Per joint, with `σ(q̇) = tanh(q̇ / v_s)` the sign function smoothed over the velocity scale
//! `v_s` (so that the dynamics stay smooth for RK4):
//!
//! `τ_f(q̇) = −b q̇ − [c + s e^{−(q̇/v_st)²}] σ(q̇)`
//!
//! viscous `b`, Coulomb `c`, and the Stribeck term `s` (the breakaway torque above Coulomb,
//! which fades over the Stribeck velocity `v_st`). The sign is that of a torque acting on the
//! joint: friction opposes motion. For fixed `v_s` and `v_st` the torque is linear in
//! `(b, c, s)`: [`FrictionModel::regressor`] gives the columns identification fits.
//!
//! The smoothed sign acts like a viscous term of `(c + s) / v_s` near rest: keep
//! `(b + (c + s)/v_s) dt / m_min ≲ 1` (`m_min` the smallest joint inertia) or the explicit
//! integrators go unstable.

use crate::params::{check_non_negative, check_positive, ParamError, PerJoint};
use serde::Deserialize;

/// Friction parameters as written in a parameter file.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    /// `b`, N·m·s/rad (N·s/m for a prismatic joint).
    pub viscous: PerJoint,
    /// `c`, N·m (N).
    pub coulomb: PerJoint,
    /// `s`, N·m (N): breakaway torque above Coulomb.
    pub stribeck: PerJoint,
    /// `v_s`, rad/s: the width of the smoothed sign.
    pub velocity_scale: f64,
    /// `v_st`, rad/s: the speed over which the Stribeck term fades.
    pub stribeck_velocity: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Friction {
            viscous: PerJoint::Scalar(0.0),
            coulomb: PerJoint::Scalar(0.0),
            stribeck: PerJoint::Scalar(0.0),
            velocity_scale: 0.1,
            stribeck_velocity: 0.1,
        }
    }
}

impl Friction {
    /// No friction on any joint.
    pub fn is_zero(&self) -> bool {
        [&self.viscous, &self.coulomb, &self.stribeck]
            .iter()
            .all(|v| v.values().iter().all(|&x| x == 0.0))
    }

    /// Range checks under the key prefix `p` (e.g. `sim.friction`): every coefficient
    /// non-negative (a negative one would feed energy in), the velocities positive.
    pub fn validate_at(&self, p: &str) -> Result<(), ParamError> {
        for (name, v) in [
            ("viscous", &self.viscous),
            ("coulomb", &self.coulomb),
            ("stribeck", &self.stribeck),
        ] {
            for (i, x) in v.values().iter().enumerate() {
                let key = match v {
                    PerJoint::Scalar(_) => format!("{p}.{name}"),
                    PerJoint::List(_) => format!("{p}.{name}[{i}]"),
                };
                check_non_negative(&key, *x)?;
            }
        }
        check_positive(&format!("{p}.velocity_scale"), self.velocity_scale)?;
        check_positive(&format!("{p}.stribeck_velocity"), self.stribeck_velocity)?;
        Ok(())
    }

    /// One value per joint, given the joints per arm; `p` prefixes errors.
    pub fn resolve(&self, p: &str, arm_nv: &[usize]) -> Result<FrictionModel, ParamError> {
        self.validate_at(p)?;
        Ok(FrictionModel {
            viscous: self.viscous.expand(&format!("{p}.viscous"), arm_nv)?,
            coulomb: self.coulomb.expand(&format!("{p}.coulomb"), arm_nv)?,
            stribeck: self.stribeck.expand(&format!("{p}.stribeck"), arm_nv)?,
            velocity_scale: self.velocity_scale,
            stribeck_velocity: self.stribeck_velocity,
        })
    }
}

/// [`Friction`] resolved to one coefficient per joint (model order).
#[derive(Clone, Debug, PartialEq)]
pub struct FrictionModel {
    pub viscous: Vec<f64>,
    pub coulomb: Vec<f64>,
    pub stribeck: Vec<f64>,
    pub velocity_scale: f64,
    pub stribeck_velocity: f64,
}

impl FrictionModel {
    /// No friction on `n` joints.
    pub fn zero(n: usize) -> FrictionModel {
        FrictionModel {
            viscous: vec![0.0; n],
            coulomb: vec![0.0; n],
            stribeck: vec![0.0; n],
            velocity_scale: 0.1,
            stribeck_velocity: 0.1,
        }
    }

    pub fn len(&self) -> usize {
        self.viscous.len()
    }

    pub fn is_empty(&self) -> bool {
        self.viscous.is_empty()
    }

    /// Every coefficient is zero.
    pub fn is_zero(&self) -> bool {
        self.viscous
            .iter()
            .chain(&self.coulomb)
            .chain(&self.stribeck)
            .all(|&x| x == 0.0)
    }

    /// `τ_f` of joint `j` at velocity `qd` (opposes the motion).
    #[inline]
    pub fn torque(&self, j: usize, qd: f64) -> f64 {
        let (b, c, s) = (self.viscous[j], self.coulomb[j], self.stribeck[j]);
        let mut t = -b * qd;
        if c != 0.0 || s != 0.0 {
            let mut level = c;
            if s != 0.0 {
                let r = qd / self.stribeck_velocity;
                level += s * (-r * r).exp();
            }
            t -= level * (qd / self.velocity_scale).tanh();
        }
        t
    }

    /// `∂τ_f/∂(b, c, s)` at velocity `qd`: `τ_f = regressor(qd) · (b, c, s)`.
    #[inline]
    pub fn regressor(&self, qd: f64) -> [f64; 3] {
        let sigma = (qd / self.velocity_scale).tanh();
        let r = qd / self.stribeck_velocity;
        [-qd, -sigma, -(-r * r).exp() * sigma]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn torque_opposes_motion_and_equals_its_regressor() {
        let m = FrictionModel {
            viscous: vec![0.05],
            coulomb: vec![0.1],
            stribeck: vec![0.04],
            velocity_scale: 0.05,
            stribeck_velocity: 0.2,
        };
        for qd in [-3.0, -0.2, -0.01, 0.0, 0.01, 0.2, 3.0] {
            let t = m.torque(0, qd);
            assert!(t * qd <= 0.0, "friction {t} at {qd} feeds energy in");
            let r = m.regressor(qd);
            let lin = r[0] * 0.05 + r[1] * 0.1 + r[2] * 0.04;
            assert!((t - lin).abs() < 1e-15, "{t} vs {lin}");
        }
        // Breakaway: at a small speed the level is close to c + s; fast, the Stribeck term is gone.
        assert!((m.torque(0, 1.0) + 0.05 + 0.1).abs() < 1e-9);
        assert!(m.torque(0, 0.5 * 0.05).abs() > 0.1 * (0.5f64).tanh());
    }

    #[test]
    fn negative_coefficients_are_refused_by_name() {
        let mut f = Friction {
            coulomb: PerJoint::List(vec![0.1, -0.2, 0.0]),
            ..Friction::default()
        };
        let e = f.validate_at("sim.friction").unwrap_err();
        assert_eq!(e.key, "sim.friction.coulomb[1]");
        f.coulomb = PerJoint::Scalar(0.0);
        f.stribeck = PerJoint::Scalar(-1.0);
        assert_eq!(
            f.validate_at("control.friction").unwrap_err().key,
            "control.friction.stribeck"
        );
        f.stribeck = PerJoint::Scalar(0.0);
        f.stribeck_velocity = 0.0;
        assert_eq!(f.validate_at("x").unwrap_err().key, "x.stribeck_velocity");
    }

    #[test]
    fn resolve_expands_per_arm_lists() {
        let f = Friction {
            viscous: PerJoint::List(vec![1.0, 2.0]),
            ..Friction::default()
        };
        let m = f.resolve("f", &[2, 2]).unwrap();
        assert_eq!(m.viscous, vec![1.0, 2.0, 1.0, 2.0]);
        assert_eq!(m.coulomb, vec![0.0; 4]);
        assert!(f.resolve("f", &[3]).is_err());
    }
}
