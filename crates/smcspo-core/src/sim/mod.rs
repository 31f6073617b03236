//! The simulated dual-arm world (MuJoCo style: one [`World::step`] call advances everything):
//! rigid-body dynamics from [`crate::model`] integrated with RK4 or semi-implicit Euler, joint
//! friction, effort saturation at the URDF limits, Hunt–Crossley contact between the
//! end-effector spheres, the external force profiles of the paper's case II, seeded
//! piecewise-constant encoder noise, and the ground truth an estimator is judged against.
//!
//! The equations of motion of each arm, with `w = [F; N]` the environment's wrench on its end
//! effector (world frame, at the end-effector origin) and `J` its world-frame Jacobian:
//!
//! `M(q) q̈ + C(q, q̇) q̇ + g(q) = sat(τ_cmd) + τ_f(q̇) + Jᵀ w`,
//!
//! solved for `q̈` by the articulated-body algorithm. The arms are coupled only through contact,
//! which is evaluated at every integrator stage from both arms' stage states.
//!
//! This layer knows nothing of control or ROS. Frames, signs and the contact geometry are in
//! `docs/geometry.md`; defaults and why in `params/sim.yaml`.

mod forces;
mod params;
mod world;

pub use crate::params::Case;
pub use forces::{envelope, friction, hunt_crossley};
pub use params::{
    Contact, ExternalForce, ForceFrame, Friction, Integrator, Noise, PerJoint, SimParams, Start,
    CASE_II_TRIGGER_RAD, HOME,
};
pub use world::{ArmTruth, GroundTruth, SimError, World};
