//! [`SimParams`]: everything the world needs besides the model, read from the `sim:` section of
//! `params/sim.yaml` (every default below is the YAML file's, and a test keeps them equal).

use crate::params::{
    check_finite, check_non_negative, check_positive, check_range, load_section, section_from_str,
    Case, ParamError, Validate,
};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::f64::consts::{FRAC_PI_2, FRAC_PI_4};
use std::path::Path;

/// Home configuration of each 3R arm: link 1 hanging down, link 2 horizontal towards the other
/// arm, link 3 (the hand) tilted 45° down (see docs/geometry.md). The scenarios' references start
/// here too.
pub const HOME: [f64; 3] = [-FRAC_PI_2, FRAC_PI_2, -FRAC_PI_4];

/// The paper applies the case II force once the reference passes 36.5°.
pub const CASE_II_TRIGGER_RAD: f64 = 36.5 * std::f64::consts::PI / 180.0;

/// Parameters of the simulated world.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct SimParams {
    /// Physics step, s (`0 < dt ≤ 0.01`).
    pub dt: f64,
    pub integrator: Integrator,
    /// Initial joint positions per arm name, rad, root to tip. Arms not listed start at
    /// [`HOME`] (if they have 3 joints).
    pub initial_positions: BTreeMap<String, Vec<f64>>,
    pub friction: Friction,
    /// Clamp commands at the URDF effort limits, `|τ_j| ≤ effort_j`.
    pub effort_saturation: bool,
    pub contact: Contact,
    /// External force profiles (case II).
    pub external: Vec<ExternalForce>,
    pub noise: Noise,
}

impl Default for SimParams {
    fn default() -> Self {
        SimParams {
            dt: 0.001,
            integrator: Integrator::Rk4,
            initial_positions: ["left", "right"]
                .into_iter()
                .map(|a| (a.to_string(), HOME.to_vec()))
                .collect(),
            friction: Friction::default(),
            effort_saturation: true,
            contact: Contact::default(),
            external: Vec::new(),
            noise: Noise::default(),
        }
    }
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

/// A value for every joint: one scalar for all, or a list (one per joint of the model in model
/// order, or one per joint of an arm applied to every arm).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum PerJoint {
    Scalar(f64),
    List(Vec<f64>),
}

impl PerJoint {
    fn values(&self) -> &[f64] {
        match self {
            PerJoint::Scalar(x) => std::slice::from_ref(x),
            PerJoint::List(v) => v,
        }
    }

    /// Expand to one value per joint, given the joints per arm; `key` names errors.
    pub fn expand(&self, key: &str, arm_nv: &[usize]) -> Result<Vec<f64>, ParamError> {
        let total: usize = arm_nv.iter().sum();
        match self {
            PerJoint::Scalar(x) => Ok(vec![*x; total]),
            PerJoint::List(v) if v.len() == total => Ok(v.clone()),
            PerJoint::List(v) if arm_nv.iter().all(|&n| n == v.len()) => {
                Ok(arm_nv.iter().flat_map(|_| v.iter().copied()).collect())
            }
            PerJoint::List(v) => Err(ParamError::new(
                key,
                format!(
                    "expected a scalar, {total} values (all joints) or {} per arm, got {}",
                    arm_nv.first().copied().unwrap_or(0),
                    v.len()
                ),
            )),
        }
    }
}

/// Joint friction `τ_f = −b q̇ − c tanh(q̇ / v_s)`: viscous `b` and Coulomb `c`, the sign
/// function smoothed over the velocity scale `v_s` so that the dynamics stay smooth for RK4.
/// The smoothed Coulomb term acts like a viscous one of `c / v_s` near rest: keep
/// `(b + c/v_s) dt / m_min ≲ 1` (m_min ≈ 4.6e-3 kg·m², the last joint's inertia) or the
/// explicit integrators go unstable.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Friction {
    /// N·m·s/rad.
    pub viscous: PerJoint,
    /// N·m.
    pub coulomb: PerJoint,
    /// rad/s.
    pub velocity_scale: f64,
}

impl Default for Friction {
    fn default() -> Self {
        Friction {
            viscous: PerJoint::Scalar(0.0),
            coulomb: PerJoint::Scalar(0.0),
            velocity_scale: 0.1,
        }
    }
}

/// Hunt–Crossley contact between the end-effector spheres (centred on the end-effector frames):
/// with penetration `δ = r_a + r_b − |p_b − p_a|` and `δ̇` its rate,
/// `F = max(0, k δⁿ (1 + 1.5 α δ̇))` for `δ > 0`, along the line of centres, pushing apart.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct Contact {
    pub enabled: bool,
    /// Sphere radius per arm name, m (the URDF's contact pads: 0.02 m).
    pub radius: BTreeMap<String, f64>,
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
            radius: ["left", "right"]
                .into_iter()
                .map(|a| (a.to_string(), 0.02))
                .collect(),
            // The pads touch at r = 37°. Case IV backs off at 7 s (r ≈ 42.7°, a reference
            // overlap of 2 · 0.2 (sin 42.7° − sin 37°) = 31 mm) and case III holds 43° (32 mm);
            // the arms give way by about a quarter, so k = 500 N/m^1.5 gives measured peaks of
            // 2.0 N (IV) and 1.8 N (III): the headline 2 N (docs/geometry.md).
            stiffness: 500.0,
            exponent: 1.5,
            // e ≈ 1 − α v_in: nearly elastic at the reference's ~3 mm/s closing speed
            // (e ≈ 0.99), while faster rebounds (tens of mm/s) lose 10–30 % per bounce.
            damping: 5.0,
        }
    }
}

/// In which frame an external force profile is given.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ForceFrame {
    /// The end-effector frame: the force turns with link 3.
    Ee,
    World,
}

/// When a profile starts: at a time, or when a joint's TRUE position relative to its initial
/// position first exceeds a threshold (latched). In the joint name, `{arm}` stands for the arm the
/// profile acts on (so that `arm: both` triggers each arm on its own joint).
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

/// An external wrench on an end effector, applied at its origin: `w(t) = s(t − t₀) [F; N]` with
/// the raised-cosine envelope `s` of [`crate::sim::envelope`] (ramp up over `ramp_s` from the
/// start `t₀`, ramp down over `ramp_s` from `t₀ + duration_s`).
///
/// The default is the case II force: 2 N along the end-effector frame's −z (perpendicular to
/// link 3 in the arm's plane, down and away from the other arm while the hand is tilted 45°
/// down: −0.4 N·m at the last joint),
/// on both arms, from when `<arm>_joint_1` has moved 36.5° (joint 1 carries the main reference
/// motion).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ExternalForce {
    /// Arm name, or `both` (every arm).
    pub arm: String,
    pub frame: ForceFrame,
    /// N.
    pub force: [f64; 3],
    /// N·m.
    pub torque: [f64; 3],
    pub start: Start,
    /// s; 0 gives a step.
    pub ramp_s: f64,
    /// s from the start to the beginning of the ramp down; none: the force stays on.
    pub duration_s: Option<f64>,
}

impl Default for ExternalForce {
    fn default() -> Self {
        ExternalForce {
            arm: "both".into(),
            frame: ForceFrame::Ee,
            force: [0.0, 0.0, -2.0],
            torque: [0.0; 3],
            start: Start::Joint {
                joint: "{arm}_joint_1".into(),
                above_rad: CASE_II_TRIGGER_RAD,
            },
            ramp_s: 0.2,
            duration_s: None,
        }
    }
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
    /// The defaults with the preset of `case` applied.
    pub fn for_case(case: Case) -> SimParams {
        SimParams::default().with_case(case)
    }

    /// Apply the preset of `case`: I and II without contact (the reference would drive the tips
    /// into each other), II with the default [`ExternalForce`], III and IV with contact and no
    /// external profile (the reference makes the collision). Replaces `contact.enabled` and
    /// `external`, keeps the rest.
    pub fn with_case(mut self, case: Case) -> SimParams {
        self.contact.enabled = matches!(case, Case::III | Case::IV);
        self.external = match case {
            Case::II => vec![ExternalForce::default()],
            _ => Vec::new(),
        };
        self
    }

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
        for (arm, q) in &self.initial_positions {
            for (i, x) in q.iter().enumerate() {
                check_finite(&format!("{p}.initial_positions.{arm}[{i}]"), *x)?;
            }
        }
        let f = &self.friction;
        for (name, v) in [("viscous", &f.viscous), ("coulomb", &f.coulomb)] {
            let vals = v.values();
            for (i, x) in vals.iter().enumerate() {
                let key = match v {
                    PerJoint::Scalar(_) => format!("{p}.friction.{name}"),
                    PerJoint::List(_) => format!("{p}.friction.{name}[{i}]"),
                };
                check_non_negative(&key, *x)?;
            }
        }
        check_positive(&format!("{p}.friction.velocity_scale"), f.velocity_scale)?;
        let c = &self.contact;
        for (arm, r) in &c.radius {
            check_positive(&format!("{p}.contact.radius.{arm}"), *r)?;
        }
        check_positive(&format!("{p}.contact.stiffness"), c.stiffness)?;
        check_range(&format!("{p}.contact.exponent"), c.exponent, 1.0, 3.0)?;
        check_non_negative(&format!("{p}.contact.damping"), c.damping)?;
        for (i, e) in self.external.iter().enumerate() {
            let k = format!("{p}.external[{i}]");
            if e.arm.is_empty() {
                return Err(ParamError::new(
                    format!("{k}.arm"),
                    "must name an arm or be `both`",
                ));
            }
            for (j, x) in e.force.iter().enumerate() {
                check_finite(&format!("{k}.force[{j}]"), *x)?;
            }
            for (j, x) in e.torque.iter().enumerate() {
                check_finite(&format!("{k}.torque[{j}]"), *x)?;
            }
            match &e.start {
                Start::Time { time_s } => {
                    check_non_negative(&format!("{k}.start.time_s"), *time_s)?
                }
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
            check_non_negative(&format!("{k}.ramp_s"), e.ramp_s)?;
            if let Some(d) = e.duration_s {
                check_non_negative(&format!("{k}.duration_s"), d)?;
            }
        }
        let n = &self.noise;
        check_non_negative(&format!("{p}.noise.amplitude_rad"), n.amplitude_rad)?;
        check_positive(&format!("{p}.noise.hold_s"), n.hold_s)?;
        Ok(())
    }
}
