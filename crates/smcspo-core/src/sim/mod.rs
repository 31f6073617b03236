//! The simulated world of any URDF's arms (MuJoCo style: one [`World::step`] call advances
//! everything): rigid-body dynamics from [`crate::model`] integrated with RK4 or semi-implicit
//! Euler, joint friction, effort saturation at the URDF limits, Hunt–Crossley contact between
//! spheres on named links, external wrenches on named links and torque disturbances on named
//! joints (with start, ramp, duration), seeded piecewise-constant encoder noise, and the ground
//! truth an estimator is judged against; and, optionally, the simulated robot's own joint-space
//! controller ([`PlantController`]), for an estimator that only watches.
//!
//! The equations of motion of each arm, with `w_k = [F_k; N_k]` the environment's wrench on body
//! `k` (world frame), `J_k` the world-frame Jacobian of its point of application and `τ_d` the
//! joint disturbances:
//!
//! `M(q) q̈ + C(q, q̇) q̇ + g(q) = τ_a + τ_r(q) + τ_f(q̇) + τ_d + Σ_k J_kᵀ w_k`,
//!
//! with `τ_a` the actuators' output (`sat(τ_cmd)` itself, or through a first-order lag) and
//! `τ_r` their torque ripple ([`Actuator`]), solved for `q̈` by the articulated-body algorithm.
//! The arms are coupled only through contact, which is evaluated at every integrator stage from
//! both arms' stage states.
//!
//! Plants that are not the model (all off by default): the world may integrate the plant's own
//! URDF instead of the controller's ([`plant_model`]), joint friction ([`Friction`]), actuator
//! dynamics ([`Actuator`]), encoders that quantize and add white noise ([`Encoder`]). The
//! ground truth's external torque stays only what the environment applies (`docs/plants.md`).
//!
//! This layer knows nothing of [`crate::control`] (our controller and estimators) or ROS. Frames, signs and the contact geometry are in
//! `docs/geometry.md`; defaults and why in `params/sim.yaml`.

mod forces;
mod params;
mod plant;
mod plant_control;
mod world;

pub use crate::params::Case;
pub use forces::{envelope, hunt_crossley};
pub use params::{
    Actuator, Contact, ContactPair, Encoder, ExternalForce, ForceFrame, Friction, Integrator,
    JointTorque, Noise, PerJoint, Ripple, SimParams, Start,
};
pub use plant::plant_model;
pub use plant_control::{
    PlantControlKind, PlantControlParams, PlantController, BANDWIDTH_RANGE_HZ, DAMPING_RANGE,
};
pub use world::{initial_positions, ArmTruth, GroundTruth, SimError, World};
