//! What several test files share.

use smcspo_core::friction::Friction;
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
