//! What several test files share (each includes it whole, using a part: hence the allow).
#![allow(dead_code)]

use smcspo_core::friction::Friction;
use smcspo_core::model::{self, ChainData, Model};
use smcspo_core::params::PerJoint;

/// Issue 13's friction: viscous 0.05 N m s/rad, Coulomb 0.1 N m over 0.05 rad/s (the one of
/// `params/plants/plant_error.yaml`).
pub fn issue_friction() -> Friction {
    Friction {
        viscous: PerJoint::Scalar(0.05),
        coulomb: PerJoint::Scalar(0.1),
        velocity_scale: 0.05,
        ..Friction::default()
    }
}

/// The first arm's M, h (bias) and J at `(q, v)`, concatenated: what model tests compare.
pub fn dynamics(m: &Model, q: &[f64], v: &[f64]) -> Vec<f64> {
    let c = &m.chains[0];
    let mut d = ChainData::new(c);
    let mut out: Vec<f64> = model::crba(c, &mut d, q).iter().copied().collect();
    out.extend(model::bias(c, &mut d, q, v).iter());
    out.extend(model::jacobian(c, &mut d, q).iter());
    out
}
