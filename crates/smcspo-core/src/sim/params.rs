//! [`SimParams`]: everything the world needs besides the model, read from the `sim:` section of
//! `params/sim.yaml` (every default below is the YAML file's, and a test keeps them equal).

use super::plant_control::PlantControlParams;
pub use crate::friction::Friction;
pub use crate::params::PerJoint;
use crate::params::{
    check_finite, check_non_negative, check_positive, check_range, load_section, section_from_str,
    ParamError, Validate,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

/// Parameters of the simulated world.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Physics step, s (`0 < dt ≤ 0.01`).
    pub dt: f64,
    pub integrator: Integrator,
    /// Initial joint positions, rad or m: an arm name → one value per joint of the arm (root to
    /// tip), or a joint name → its value. Joints not given start at 0 clamped into their limits.
    pub initial_positions: BTreeMap<String, PerJoint>,
    /// Positions of the locked joints (moving joints on no arm's path: fingers, a head), name →
    /// rad or m; the others at 0 clamped into their limits.
    pub locked_joints: BTreeMap<String, f64>,
    pub friction: Friction,
    /// Clamp commands at the URDF effort limits, `|τ_j| ≤ effort_j`.
    pub effort_saturation: bool,
    pub contact: Contact,
    /// External wrenches on named links.
    pub external: Vec<ExternalForce>,
    /// Pure torque disturbances on named joints.
    pub joint_torques: Vec<JointTorque>,
    pub noise: Noise,
    /// The simulated robot's own controller (none: the efforts come from outside).
    pub plant_controller: PlantControlParams,
    /// The plant's own URDF (absolute, or found as the package's data files are): the world
    /// integrates its model while the controller keeps the scenario's (mass, inertia, payload
    /// errors). None: the plant is the model. See [`crate::sim::plant_model`].
    pub plant_urdf: Option<PathBuf>,
    pub actuator: Actuator,
    pub encoder: Encoder,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt: 0.001,
            integrator: Integrator::Rk4,
            initial_positions: BTreeMap::new(),
            locked_joints: BTreeMap::new(),
            friction: Friction::default(),
            effort_saturation: true,
            contact: Contact::default(),
            external: Vec::new(),
            joint_torques: Vec::new(),
            noise: Noise::default(),
            plant_controller: PlantControlParams::default(),
            plant_urdf: None,
            actuator: Actuator::default(),
            encoder: Encoder::default(),
        }
    }
}

/// Actuator dynamics between the (saturated) command and the joint, per joint `j`:
///
/// `τ̇_a = (sat(τ_cmd) − τ_a) / T_j` (a first-order lag; `T_j = 0`: `τ_a = sat(τ_cmd)`), and the
/// torque that acts `τ_a + A_j sin(n q_j)` (torque ripple of a motor with `n` periods per
/// joint revolution: cogging, commutation). With the command held over a step the lag is
/// solved exactly, `τ_a(t + s) = τ_cmd + (τ_a(t) − τ_cmd) e^{−s/T}` (stable for any `T`, even
/// below `dt`); RK4 takes it at its stage times, the first stage's value chosen so that the
/// step's impulse `∫ τ_a ds` is exact (`docs/plants.md`). A `T` so small that `e^{−dt/T}`
/// underflows (below `dt/745`) is ideal.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Actuator {
    /// `T`, s, per joint (0: ideal).
    pub time_constant_s: PerJoint,
    pub ripple: Ripple,
}

impl Default for Actuator {
    fn default() -> Self {
        Actuator {
            time_constant_s: PerJoint::Scalar(0.0),
            ripple: Ripple::default(),
        }
    }
}

impl Actuator {
    /// No lag and no ripple on any joint.
    pub fn is_ideal(&self) -> bool {
        [&self.time_constant_s, &self.ripple.amplitude]
            .iter()
            .all(|v| v.values().iter().all(|&x| x == 0.0))
    }
}

/// Torque ripple `τ_r = A sin(n q)`: absolute amplitude `A` (N·m, per joint), `n` periods per
/// joint revolution (revolute joints only: a prismatic joint with `A > 0` is refused).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Ripple {
    /// `A`, N·m, per joint.
    pub amplitude: PerJoint,
    /// `n`, periods per revolution (e.g. 6 for a 6-pole-pair motor on the joint).
    pub per_turn: f64,
}

impl Default for Ripple {
    fn default() -> Self {
        Ripple {
            amplitude: PerJoint::Scalar(0.0),
            per_turn: 6.0,
        }
    }
}

/// Encoder models on the measured positions, besides the paper's held noise ([`Noise`]):
/// `q_meas = Q(q + w) + n_held`, with `w` white Gaussian noise (a new draw per joint at every
/// physics step) and `Q(x) = Δ round(x / Δ)` quantization, `Δ = 2π / counts_per_turn` on a
/// revolute joint and `resolution_m` on a prismatic one. The noise goes in before the
/// quantizer, as a real encoder's does (it dithers the count). Positions only: the velocity
/// the world reports stays the true one, as with the held noise.
#[derive(Clone, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Encoder {
    /// Counts per revolution of a revolute joint (≥ 2); none: no quantization.
    pub counts_per_turn: Option<u64>,
    /// Resolution of a prismatic joint, m; none: not quantized. With `counts_per_turn` set, a
    /// prismatic joint needs it (refused otherwise: a count per turn means nothing there).
    pub resolution_m: Option<f64>,
    /// Standard deviation of `w`, rad (m on a prismatic joint); drawn from
    /// `ChaCha8Rng::seed_from_u64(noise.seed)` on stream 1 (the held noise uses stream 0), so
    /// the two are independent and reproducible.
    pub white_noise_rad: f64,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Integrator {
    /// Classical 4th-order Runge–Kutta: 4 dynamics evaluations per step, energy error O(dt⁴).
    Rk4,
    /// Semi-implicit Euler, `v' = v + h a(q, v)`, `q' = q + h v'`: one evaluation, first order.
    /// Not symplectic here (the mass matrix depends on q), so energy errors accumulate: ~10 % of
    /// the peak kinetic energy over 5 s of free chaotic swinging at 1 kHz. For quick previews.
    SemiImplicit,
}

/// Hunt–Crossley contact between pairs of spheres fixed to named links: with penetration
/// `δ = r_a + r_b − |p_b − p_a|` and `δ̇` its rate,
/// `F = max(0, k δⁿ (1 + 1.5 α δ̇))` for `δ > 0`, along the line of centres, pushing apart.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    pub enabled: bool,
    /// The sphere pairs that can touch (no other contact is modelled).
    pub pairs: Vec<ContactPair>,
    /// `k`, N/mⁿ.
    pub stiffness: f64,
    /// `n` (1.5: Hertz for spheres).
    pub exponent: f64,
    /// `α`, s/m; the coefficient of restitution is about `e ≈ 1 − α v_in`.
    pub damping: f64,
}

impl Default for Contact {
    fn default() -> Self {
        Contact {
            enabled: false,
            pairs: Vec::new(),
            stiffness: 500.0,
            exponent: 1.5,
            damping: 5.0,
        }
    }
}

/// Two spheres that can touch: one on link `a` (radius `radius_a`, centre at `offset_a` in the
/// link's frame) and one on link `b`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ContactPair {
    pub a: String,
    pub b: String,
    /// m.
    pub radius_a: f64,
    pub radius_b: f64,
    /// m, in the link frame.
    #[serde(default)]
    pub offset_a: [f64; 3],
    #[serde(default)]
    pub offset_b: [f64; 3],
}

/// In which frame an external wrench is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceFrame {
    /// The link's frame: the wrench turns with the link.
    #[serde(alias = "ee")]
    Link,
    World,
}

/// When a profile starts: at a time, or when a joint's TRUE position relative to its initial
/// position first exceeds a threshold (latched).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(try_from = "StartRaw")]
pub enum Start {
    Time { time_s: f64 },
    Joint { joint: String, above_rad: f64 },
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct StartRaw {
    time_s: Option<f64>,
    joint: Option<String>,
    above_rad: Option<f64>,
}

impl TryFrom<StartRaw> for Start {
    type Error = String;
    fn try_from(r: StartRaw) -> Result<Start, String> {
        match (r.time_s, r.joint, r.above_rad) {
            (Some(time_s), None, None) => Ok(Start::Time { time_s }),
            (None, Some(joint), Some(above_rad)) => Ok(Start::Joint { joint, above_rad }),
            _ => Err("start: give either `time_s`, or `joint` and `above_rad`".into()),
        }
    }
}

impl Default for Start {
    fn default() -> Self {
        Start::Time { time_s: 0.0 }
    }
}

/// An external wrench on a named link (mujoco_ros2_control's and Gazebo's apply-wrench):
/// `w(t) = s(t − t₀) [F; N]` applied at `point` (in the link frame), with the raised-cosine
/// envelope `s` of [`crate::sim::envelope`] (ramp up over `ramp_s` from the start `t₀`, ramp
/// down over `ramp_s` from `t₀ + duration_s`).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ExternalForce {
    pub link: String,
    #[serde(default = "default_frame")]
    pub frame: ForceFrame,
    /// Point of application in the link frame, m.
    #[serde(default)]
    pub point: [f64; 3],
    /// N.
    #[serde(default)]
    pub force: [f64; 3],
    /// N·m.
    #[serde(default)]
    pub torque: [f64; 3],
    #[serde(default)]
    pub start: Start,
    /// s; 0 gives a step.
    #[serde(default)]
    pub ramp_s: f64,
    /// s from the start to the beginning of the ramp down; none: the force stays on.
    #[serde(default)]
    pub duration_s: Option<f64>,
}

fn default_frame() -> ForceFrame {
    ForceFrame::Link
}

/// A pure torque (or force, for a prismatic joint) on a named joint, as a disturbance at its
/// actuator: `τ(t) = s(t − t₀) torque`, with the envelope of [`ExternalForce`].
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct JointTorque {
    pub joint: String,
    /// N·m (N for a prismatic joint).
    pub torque: f64,
    #[serde(default)]
    pub start: Start,
    #[serde(default)]
    pub ramp_s: f64,
    #[serde(default)]
    pub duration_s: Option<f64>,
}

/// Measurement noise on the joint positions: uniform in `[−a, a]`, an independent draw per
/// joint every `hold_s` of simulated time, from `ChaCha8Rng::seed_from_u64(seed)`.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Noise {
    pub enabled: bool,
    /// rad (the paper's 0.08°).
    pub amplitude_rad: f64,
    /// s.
    pub hold_s: f64,
    pub seed: u64,
}

impl Default for Noise {
    fn default() -> Self {
        Noise {
            enabled: true,
            amplitude_rad: 0.0013962634,
            hold_s: 0.1,
            seed: 0,
        }
    }
}

impl SimParams {
    /// Read and validate the `sim:` section of a YAML file.
    pub fn load(path: &Path) -> Result<SimParams, ParamError> {
        load_section(path, "sim")
    }

    /// Parse and validate the `sim:` section of YAML text; `name` prefixes errors.
    pub fn from_yaml_str(name: &str, text: &str) -> Result<SimParams, ParamError> {
        section_from_str(name, text, "sim")
    }

    /// Range checks that need no model (the world checks names and lengths against the model).
    pub fn validate(&self) -> Result<(), ParamError> {
        self.validate_at("sim")
    }
}

impl Validate for SimParams {
    fn validate_at(&self, p: &str) -> Result<(), ParamError> {
        check_positive(&format!("{p}.dt"), self.dt)?;
        if self.dt > 0.01 {
            // Contact and the controller's boundary layers need a fine step.
            return Err(ParamError::new(
                format!("{p}.dt"),
                format!("must be at most 0.01 s, got {}", self.dt),
            ));
        }
        for (name, q) in &self.initial_positions {
            match q {
                PerJoint::Scalar(x) => check_finite(&format!("{p}.initial_positions.{name}"), *x)?,
                PerJoint::List(v) => {
                    for (i, x) in v.iter().enumerate() {
                        check_finite(&format!("{p}.initial_positions.{name}[{i}]"), *x)?;
                    }
                }
            }
        }
        for (name, x) in &self.locked_joints {
            check_finite(&format!("{p}.locked_joints.{name}"), *x)?;
        }
        self.friction.validate_at(&format!("{p}.friction"))?;
        let c = &self.contact;
        for (i, pair) in c.pairs.iter().enumerate() {
            let k = format!("{p}.contact.pairs[{i}]");
            check_positive(&format!("{k}.radius_a"), pair.radius_a)?;
            check_positive(&format!("{k}.radius_b"), pair.radius_b)?;
            for (j, x) in pair.offset_a.iter().chain(&pair.offset_b).enumerate() {
                let which = if j < 3 { "offset_a" } else { "offset_b" };
                check_finite(&format!("{k}.{which}[{}]", j % 3), *x)?;
            }
        }
        check_positive(&format!("{p}.contact.stiffness"), c.stiffness)?;
        check_range(&format!("{p}.contact.exponent"), c.exponent, 1.0, 3.0)?;
        check_non_negative(&format!("{p}.contact.damping"), c.damping)?;
        for (i, e) in self.external.iter().enumerate() {
            let k = format!("{p}.external[{i}]");
            if e.link.is_empty() {
                return Err(ParamError::new(format!("{k}.link"), "must name a link"));
            }
            for (name, v) in [
                ("point", &e.point),
                ("force", &e.force),
                ("torque", &e.torque),
            ] {
                for (j, x) in v.iter().enumerate() {
                    check_finite(&format!("{k}.{name}[{j}]"), *x)?;
                }
            }
            check_profile(&k, &e.start, e.ramp_s, e.duration_s)?;
        }
        for (i, e) in self.joint_torques.iter().enumerate() {
            let k = format!("{p}.joint_torques[{i}]");
            if e.joint.is_empty() {
                return Err(ParamError::new(format!("{k}.joint"), "must name a joint"));
            }
            check_finite(&format!("{k}.torque"), e.torque)?;
            check_profile(&k, &e.start, e.ramp_s, e.duration_s)?;
        }
        let n = &self.noise;
        check_non_negative(&format!("{p}.noise.amplitude_rad"), n.amplitude_rad)?;
        check_positive(&format!("{p}.noise.hold_s"), n.hold_s)?;
        self.plant_controller
            .validate_at(&format!("{p}.plant_controller"))?;
        if let Some(u) = &self.plant_urdf {
            if u.as_os_str().is_empty() {
                return Err(ParamError::new(
                    format!("{p}.plant_urdf"),
                    "must name a URDF file (leave it out, or null, for a plant equal to the model)",
                ));
            }
        }
        let a = &self.actuator;
        per_joint_non_negative(&format!("{p}.actuator.time_constant_s"), &a.time_constant_s)?;
        per_joint_non_negative(
            &format!("{p}.actuator.ripple.amplitude"),
            &a.ripple.amplitude,
        )?;
        check_positive(&format!("{p}.actuator.ripple.per_turn"), a.ripple.per_turn)?;
        let e = &self.encoder;
        if let Some(c) = e.counts_per_turn {
            if c < 2 {
                return Err(ParamError::new(
                    format!("{p}.encoder.counts_per_turn"),
                    format!("must be at least 2 (or null: no quantization), got {c}"),
                ));
            }
        }
        if let Some(r) = e.resolution_m {
            check_positive(&format!("{p}.encoder.resolution_m"), r)?;
        }
        check_non_negative(&format!("{p}.encoder.white_noise_rad"), e.white_noise_rad)?;
        Ok(())
    }
}

/// Every value of `v` finite and `≥ 0`; a list's errors name the index (`key[2]`).
fn per_joint_non_negative(key: &str, v: &PerJoint) -> Result<(), ParamError> {
    match v {
        PerJoint::Scalar(x) => check_non_negative(key, *x),
        PerJoint::List(l) => l
            .iter()
            .enumerate()
            .try_for_each(|(i, x)| check_non_negative(&format!("{key}[{i}]"), *x)),
    }
}

/// The timing of a profile: a start, a ramp, a duration.
fn check_profile(
    k: &str,
    start: &Start,
    ramp_s: f64,
    duration_s: Option<f64>,
) -> Result<(), ParamError> {
    match start {
        Start::Time { time_s } => check_non_negative(&format!("{k}.start.time_s"), *time_s)?,
        Start::Joint { joint, above_rad } => {
            if joint.is_empty() {
                return Err(ParamError::new(
                    format!("{k}.start.joint"),
                    "must name a joint",
                ));
            }
            check_finite(&format!("{k}.start.above_rad"), *above_rad)?;
        }
    }
    check_non_negative(&format!("{k}.ramp_s"), ramp_s)?;
    if let Some(d) = duration_s {
        check_non_negative(&format!("{k}.duration_s"), d)?;
    }
    Ok(())
}
