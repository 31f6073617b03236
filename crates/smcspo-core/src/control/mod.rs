//! SMCSPO control of every arm of a [`Model`]: per-joint sliding perturbation observer and
//! sliding mode control, decoupling through the URDF model or the paper's constant inertia,
//! the external-torque estimate and the end-effector wrench. Knows nothing of ROS or of the
//! simulator: one call of [`Controller::update`] per position measurement.

pub mod estimator;
pub mod jump;
pub mod linalg;
pub mod rest;
/// The references moved to the crate's top level (shared with the simulator).
pub use crate::reference;
pub mod spo;
pub mod wrench;

use crate::friction::{Friction, FrictionModel};
use crate::model::pair::{self, Pairs};
use crate::model::{self, ChainData, LinkFrame, Model, Payload, WorldFrame, Wrench};
use crate::params::{check_positive, check_range, ParamError, Validate};
use crate::reference::{References, Trajectory, TrajectoryError};
use estimator::{EstimatorInput, EstimatorKind, MomentumObserver, SpoEstimator, TorqueEstimator};
use jump::{JumpFilter, JumpRejection};
use nalgebra::{DMatrix, DVector};
use reference::JointReference;
use serde::Deserialize;
use spo::{Desired, Gains, JointDesign, SpoState};
use std::collections::BTreeMap;

/// Longest chain the hot path supports without allocating (stack scratch).
pub const MAX_JOINTS_PER_ARM: usize = 16;

/// Accepted range of the observer bandwidth λd (rad/s): below 1 rad/s the estimate lags by
/// seconds; above 1e4 the observer's poles are beyond any sampling rate a joint_states stream
/// has.
pub const LAMBDA_D_RANGE: (f64, f64) = (1.0, 1e4);
/// Accepted range of the observer boundary layer ε0 (rad).
pub const EPS0_RANGE: (f64, f64) = (1e-6, 10.0);
/// Accepted range of the controller boundary layer ε (rad/s).
pub const EPS_RANGE: (f64, f64) = (1e-6, 1e3);

/// How the per-joint control `ū` becomes joint torque (eqs 28–30).
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Decoupling {
    /// `τ = M(θ̂) α3 ū + C(θ̂, θ̂̇) θ̂̇ + g(θ̂)` from the URDF: ψ is then M⁻¹τ_ext plus model
    /// error, so `τ̂_ext = M ψ̂` holds during motion too (beyond the paper).
    Model,
    /// The paper's `u = A α3 ū`, f = 0, with A the configuration-independent part of M: ψ also
    /// carries gravity, Coriolis and coupling (eq 8).
    Paper,
}

impl Decoupling {
    pub fn as_str(&self) -> &'static str {
        match self {
            Decoupling::Model => "model",
            Decoupling::Paper => "paper",
        }
    }
}

impl std::str::FromStr for Decoupling {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "model" => Ok(Decoupling::Model),
            "paper" => Ok(Decoupling::Paper),
            _ => Err(format!(
                "unknown decoupling '{s}' (expected model or paper)"
            )),
        }
    }
}

/// What the controller does with a measurement.
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Mode {
    /// SMCSPO drives the robot and estimates (the paper's setting).
    #[default]
    Control,
    /// Another controller drives the robot: no command, the estimators run on the measured
    /// positions and the measured joint efforts ([`Controller::update_observed`]).
    Observe,
}

impl Mode {
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Control => "control",
            Mode::Observe => "observe",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "control" => Ok(Mode::Control),
            "observe" => Ok(Mode::Observe),
            _ => Err(format!("unknown mode '{s}' (expected control or observe)")),
        }
    }
}

/// Controller parameters (the `control:` section of the parameter files). A missing key takes
/// its [`Default`]; an unknown key is an error.
#[derive(Clone, Debug, Deserialize, PartialEq)]
#[serde(deny_unknown_fields, default)]
pub struct ControlParams {
    pub mode: Mode,
    pub decoupling: Decoupling,
    pub estimator: EstimatorKind,
    /// Design of every joint (eq 27): λd, ε0, ε and optional gain overrides.
    pub design: JointDesign,
    /// Per-joint replacements of `design`, by joint name.
    #[serde(default)]
    pub joint_design: BTreeMap<String, JointDesign>,
    /// Damping μ of the least-squares wrench `F̂ = J (JᵀJ + μ²)⁻¹ τ̂` (SI units of J).
    pub wrench_damping: f64,
    /// Bandwidth K_O of the momentum observer (1/s).
    pub momentum_gain: f64,
    /// A measurement step longer than this (s), zero or negative re-initialises the observers.
    pub max_dt_s: f64,
    /// After a (re)start the estimate is marked invalid for this long (s).
    pub warmup_s: f64,
    /// When running observers restart (a silence or a gap longer than `max_dt_s` that the
    /// plant ran through), the command ramps from the one the plant last had (the held safe
    /// command, or the last control command) to the control law's over this long (s): no
    /// torque jump on resume.
    pub resume_ramp_s: f64,
    /// Reference of a joint, by joint name; a joint without one holds the position it was
    /// found at on the first measurement. Trajectories received while running
    /// ([`Controller::set_trajectory`]) take over from either.
    pub reference: BTreeMap<String, JointReference>,
    /// The plant's joint friction as the controller knows it (the simulator's family,
    /// [`crate::friction`]): compensated in the decoupling and so kept out of the estimate.
    pub friction: Friction,
    /// Bodies fixed to the arms that the URDF lacks (a tool, a grasped object), merged into
    /// the model: in M, h, g and J, and so kept out of the estimate.
    pub payload: Vec<Payload>,
    /// A tare ([`Controller::tare`]) needs the arm at rest: every joint's mean speed over the
    /// last `tare_rest_s` (the slope of its measured positions: [`rest`]) at most this (rad/s,
    /// m/s).
    pub tare_max_speed: f64,
    /// How long the arm must have been at rest for a tare (s).
    pub tare_rest_s: f64,
    /// A tare takes the mean estimate over this long (s): an exponential average of this time
    /// constant, so that measurement noise is not frozen into the zero.
    pub tare_window_s: f64,
    /// Steps of the measured positions taken out before the observers see them
    /// ([`jump`]; off by default: the paper's observer as it is).
    pub jump_rejection: JumpRejection,
}

impl Default for ControlParams {
    /// The design of `params/control.yaml`, without a reference (which is per scenario).
    fn default() -> Self {
        ControlParams {
            mode: Mode::Control,
            decoupling: Decoupling::Model,
            estimator: EstimatorKind::Spo,
            design: JointDesign {
                lambda_d: 120.0,
                eps0: 0.01,
                eps: 1.0,
                k1: None,
                k2: None,
                alpha3: None,
                c: None,
                k_switch: None,
                alpha1: 0.0,
                alpha2: 0.0,
            },
            joint_design: BTreeMap::new(),
            wrench_damping: 1e-3,
            momentum_gain: 40.0,
            max_dt_s: 0.05,
            warmup_s: 0.1,
            resume_ramp_s: 0.05,
            reference: BTreeMap::new(),
            friction: Friction::default(),
            payload: Vec::new(),
            tare_max_speed: 0.003,
            tare_rest_s: 1.0,
            tare_window_s: 0.2,
            jump_rejection: JumpRejection::default(),
        }
    }
}

impl Validate for ControlParams {
    /// The checks that need no model (names are checked by [`ControlParams::validate`]).
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError> {
        let check_design = |key: &str, d: &JointDesign| -> Result<(), ParamError> {
            let range = |name: &str, x: f64, (lo, hi): (f64, f64)| {
                check_range(&format!("{key}.{name}"), x, lo, hi)
            };
            range("lambda_d", d.lambda_d, LAMBDA_D_RANGE)?;
            range("eps0", d.eps0, EPS0_RANGE)?;
            range("eps", d.eps, EPS_RANGE)?;
            for (name, v) in [
                ("k1", d.k1),
                ("k2", d.k2),
                ("alpha3", d.alpha3),
                ("c", d.c),
                ("k_switch", d.k_switch),
            ] {
                if let Some(v) = v {
                    check_positive(&format!("{key}.{name}"), v)?;
                }
            }
            check_range(&format!("{key}.alpha1"), d.alpha1, 0.0, 1e9)?;
            check_range(&format!("{key}.alpha2"), d.alpha2, 0.0, 1e12)?;
            Ok(())
        };
        check_design(&format!("{prefix}.design"), &self.design)?;
        for (name, d) in &self.joint_design {
            check_design(&format!("{prefix}.joint_design.{name}"), d)?;
        }
        check_range(
            &format!("{prefix}.wrench_damping"),
            self.wrench_damping,
            0.0,
            1e3,
        )?;
        check_positive(&format!("{prefix}.momentum_gain"), self.momentum_gain)?;
        check_range(&format!("{prefix}.max_dt_s"), self.max_dt_s, 1e-6, 10.0)?;
        check_range(&format!("{prefix}.warmup_s"), self.warmup_s, 0.0, 100.0)?;
        check_range(
            &format!("{prefix}.resume_ramp_s"),
            self.resume_ramp_s,
            0.0,
            10.0,
        )?;
        for (name, r) in &self.reference {
            r.validate(&format!("{prefix}.reference.{name}"))?;
        }
        self.friction.validate_at(&format!("{prefix}.friction"))?;
        for (i, p) in self.payload.iter().enumerate() {
            p.inertia_in_link(&format!("{prefix}.payload[{i}]"))?;
        }
        check_range(
            &format!("{prefix}.tare_max_speed"),
            self.tare_max_speed,
            0.0,
            10.0,
        )?;
        check_range(
            &format!("{prefix}.tare_rest_s"),
            self.tare_rest_s,
            1e-2,
            10.0,
        )?;
        check_range(
            &format!("{prefix}.tare_window_s"),
            self.tare_window_s,
            1e-3,
            10.0,
        )?;
        let jr = &self.jump_rejection;
        check_range(
            &format!("{prefix}.jump_rejection.max_acceleration"),
            jr.max_acceleration,
            1e-3,
            1e9,
        )?;
        check_range(
            &format!("{prefix}.jump_rejection.decay_s"),
            jr.decay_s,
            1e-3,
            1e3,
        )?;
        check_range(
            &format!("{prefix}.jump_rejection.holdoff_s"),
            jr.holdoff_s,
            0.0,
            100.0,
        )?;
        Ok(())
    }
}

impl ControlParams {
    /// All checks, including that joint names match the model.
    pub fn validate(&self, model: &Model) -> Result<(), ParamError> {
        self.validate_at("control")?;
        let names = model.joint_names();
        for name in self.joint_design.keys() {
            if !names.contains(name) {
                return Err(ParamError::new(
                    format!("control.joint_design.{name}"),
                    "is not a joint of the model",
                ));
            }
        }
        for name in self.reference.keys() {
            if !names.contains(name) {
                return Err(ParamError::new(
                    format!("control.reference.{name}"),
                    "is not a joint of the model",
                ));
            }
        }
        Ok(())
    }

    /// The design of a joint (override or default).
    pub fn design_of(&self, joint: &str) -> &JointDesign {
        self.joint_design.get(joint).unwrap_or(&self.design)
    }
}

/// Why a tare was refused; the tare in use is kept.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TareError {
    #[error("no joint_states received yet")]
    NotStarted,
    #[error(
        "the estimate has not been valid for {window_s} s yet (a tare averages it and watches the arm at rest that long)"
    )]
    NotSettled { window_s: f64 },
    #[error(
        "the arm is moving: joint '{joint}' at {speed:.4} rad/s on average over the last {window_s} s or less (a tare needs at most {max} rad/s)"
    )]
    Moving {
        joint: String,
        /// Its mean speed over the window: the slope of its positions (rad/s, m/s).
        speed: f64,
        window_s: f64,
        max: f64,
    },
}

/// Why a measurement was refused; the controller's state is untouched.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ControlError {
    #[error("expected {expected} joint positions, got {got}")]
    Length { expected: usize, got: usize },
    #[error("position of joint '{joint}' is not finite ({value})")]
    NonFinite { joint: String, value: f64 },
    #[error("time stamp {0} is not finite")]
    Time(f64),
    #[error("expected {expected} joint velocities, got {got}")]
    VelocityLength { expected: usize, got: usize },
    #[error("velocity of joint '{joint}' is not finite ({value})")]
    VelocityNonFinite { joint: String, value: f64 },
    #[error("observe mode needs the measured joint efforts (the `effort` field)")]
    NoEffort,
    #[error("expected {expected} joint efforts, got {got}")]
    EffortLength { expected: usize, got: usize },
    #[error("effort of joint '{joint}' is not finite ({value})")]
    EffortNonFinite { joint: String, value: f64 },
}

/// Everything one cycle produces, all joints in model order, per arm for wrenches.
#[derive(Clone, Debug, Default)]
pub struct ControlOutput {
    /// Time of the measurement (s, the caller's clock).
    pub t: f64,
    /// Joint torques to apply (N·m or N), clamped at the URDF effort limits; in observe mode
    /// the measured efforts (nothing is commanded).
    pub effort: Vec<f64>,
    /// The desired state (observe mode: none is followed, the measured position and the
    /// estimated velocity).
    pub q_des: Vec<f64>,
    pub qd_des: Vec<f64>,
    pub q_hat: Vec<f64>,
    pub qd_hat: Vec<f64>,
    /// Perturbation estimate ψ̂ per joint (rad/s²).
    pub psi_hat: Vec<f64>,
    /// Estimated external joint torque τ̂_ext.
    pub tau_ext: Vec<f64>,
    /// Estimated wrench of the environment on each end effector, in the end-effector frame.
    pub wrench: Vec<Wrench<LinkFrame>>,
    /// The same wrench in the base frame (the URDF's root link), still at and about the
    /// end-effector origin: `[R F; R N]`, R the tip's orientation at θ̂ (the configuration the
    /// estimate was solved at).
    pub wrench_base: Vec<Wrench<WorldFrame>>,
    /// False while the observers converge after a (re)start.
    pub estimate_valid: bool,
    /// True on the cycle that (re)initialised the observers.
    pub reinitialised: bool,
}

struct ArmState {
    offset: usize,
    data: ChainData,
    /// The paper's constant inertia A (only used with `paper` decoupling).
    a_nominal: DMatrix<f64>,
    inertia: DMatrix<f64>,
    bias: DVector<f64>,
    scratch: DMatrix<f64>,
    estimator: Box<dyn TorqueEstimator>,
    wrench: wrench::WrenchSolver,
}

impl ArmState {
    /// `τ = B α3 ū + h` into `effort`, clamped at the effort limits and, on a resume ramp
    /// `(held, weight)`, blended with the held command (both within the limits); a
    /// non-finite torque becomes 0. Returns whether anything was changed from the law's.
    fn command(
        &self,
        alpha_u: &[f64],
        limits: &[f64],
        ramp: Option<(&[f64], f64)>,
        effort: &mut [f64],
    ) -> bool {
        let mut changed = false;
        for (i, e) in effort.iter_mut().enumerate() {
            let mut tau = self.bias[i];
            for (c, au) in alpha_u.iter().enumerate() {
                tau += self.inertia[(i, c)] * au;
            }
            let mut tau_c = if tau.is_finite() {
                tau.clamp(-limits[i], limits[i])
            } else {
                0.0
            };
            if let Some((held, w)) = ramp {
                tau_c = held[i] + w * (tau_c - held[i]);
            }
            changed |= tau_c != tau;
            *e = tau_c;
        }
        changed
    }

    /// The observers' input for a torque τ acting on this arm: `α3 ū = B⁻¹ (τ − h)`, with the
    /// arm's current decoupling inertia B and bias h; `u_bar` unchanged if B is singular.
    fn input_for_torque(&mut self, tau: &[f64], gains: &[Gains], u_bar: &mut [f64]) {
        let k = tau.len();
        let mut rhs = [0.0; MAX_JOINTS_PER_ARM];
        for (i, r) in rhs.iter_mut().enumerate().take(k) {
            *r = tau[i] - self.bias[i];
        }
        self.scratch.copy_from(&self.inertia);
        if linalg::spd_solve(&mut self.scratch, &mut rhs[..k]) {
            for (i, u) in u_bar.iter_mut().enumerate() {
                *u = rhs[i] / gains[i].alpha3;
            }
        }
    }
}

/// The SMCSPO controller of all arms.
pub struct Controller {
    model: Model,
    params: ControlParams,
    gains: Vec<Gains>,
    refs: References,
    obs: Vec<SpoState>,
    /// The previous measurement, for the observer's first-order hold.
    q_prev: Vec<f64>,
    /// Per joint: the jump rejection's state, and its corrected measurement (scratch).
    jump: Vec<JumpFilter>,
    q_meas: Vec<f64>,
    u_bar: Vec<f64>,
    /// The torque the plant had over the interval ending at the current measurement: the
    /// previous command (control), the measured effort (observe).
    applied: Vec<f64>,
    limits: Vec<f64>,
    arms: Vec<ArmState>,
    t_prev: Option<f64>,
    /// The input went stale ([`Controller::restart_observers`]): decide at the next
    /// measurement whether the plant ran on in the meantime.
    resume_pending: bool,
    /// The command held while the input was stale ([`Controller::safe_effort`]), and whether
    /// it was held since the last control cycle; on a restart, the command to ramp from.
    held: Vec<f64>,
    holding: bool,
    /// Stamp of the first cycle after a restart of running observers (a silence the plant ran
    /// through, a gap), while the ramp from `held` lasts.
    ramp_from_t: Option<f64>,
    t_valid_from: f64,
    max_substep: f64,
    faults: u64,
    /// [`ControlParams::friction`] per joint, and its torque at this cycle's θ̂̇.
    friction: FrictionModel,
    tau_f: Vec<f64>,
    /// The estimate at the last tare ([`Controller::tare`]), subtracted from every estimate.
    tare: Vec<f64>,
    /// Exponential average over `tare_window_s` of the raw estimate, and since when it has
    /// been averaging (from a restart of the observers).
    mean_tau: Vec<f64>,
    mean_since: f64,
    /// The measured positions over the last `tare_rest_s`.
    rest: rest::RestWindow,
    out: ControlOutput,
    /// The arms paired for the dynamics ([`model::pair`]); their bodies follow the model's.
    pairs: Pairs,
}

impl Controller {
    pub fn new(mut model: Model, params: ControlParams) -> Result<Controller, ParamError> {
        params.validate(&model)?;
        model.set_payloads(&params.payload, "control.payload")?;
        let arm_nv: Vec<usize> = model.chains.iter().map(model::Chain::nv).collect();
        let friction = params.friction.resolve("control.friction", &arm_nv)?;
        if let Some(c) = model.chains.iter().find(|c| c.nv() > MAX_JOINTS_PER_ARM) {
            return Err(ParamError::new(
                format!("model.arms.{}", c.name),
                format!(
                    "has {} joints; at most {MAX_JOINTS_PER_ARM} are supported",
                    c.nv()
                ),
            ));
        }
        let names = model.joint_names();
        let n = names.len();
        let refs = References::new(&model, &params.reference, "control.reference")?;
        let mut arms = Vec::with_capacity(model.chains.len());
        let mut offset = 0;
        for chain in &model.chains {
            let k = chain.nv();
            let estimator: Box<dyn TorqueEstimator> = match params.estimator {
                EstimatorKind::Spo => Box::new(SpoEstimator),
                EstimatorKind::Momentum => {
                    Box::new(MomentumObserver::new(chain, params.momentum_gain))
                }
            };
            arms.push(ArmState {
                offset,
                data: ChainData::new(chain),
                a_nominal: nominal_inertia(chain),
                inertia: DMatrix::zeros(k, k),
                bias: DVector::zeros(k),
                scratch: DMatrix::zeros(k, k),
                estimator,
                wrench: wrench::WrenchSolver::new(k),
            });
            offset += k;
        }
        let limits = model
            .chains
            .iter()
            .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
            .collect();
        let mut c = Controller {
            gains: Vec::new(),
            refs,
            obs: vec![SpoState::default(); n],
            q_prev: vec![0.0; n],
            jump: vec![JumpFilter::default(); n],
            q_meas: vec![0.0; n],
            u_bar: vec![0.0; n],
            applied: vec![0.0; n],
            limits,
            arms,
            t_prev: None,
            resume_pending: false,
            held: vec![0.0; n],
            holding: false,
            ramp_from_t: None,
            t_valid_from: 0.0,
            max_substep: 1.0,
            faults: 0,
            friction,
            tau_f: vec![0.0; n],
            tare: vec![0.0; n],
            mean_tau: vec![0.0; n],
            mean_since: f64::INFINITY,
            rest: rest::RestWindow::new(n, params.tare_rest_s),
            out: ControlOutput {
                effort: vec![0.0; n],
                q_des: vec![0.0; n],
                qd_des: vec![0.0; n],
                q_hat: vec![0.0; n],
                qd_hat: vec![0.0; n],
                psi_hat: vec![0.0; n],
                tau_ext: vec![0.0; n],
                wrench: vec![Wrench::ZERO; model.chains.len()],
                wrench_base: vec![Wrench::ZERO; model.chains.len()],
                ..Default::default()
            },
            pairs: Pairs::new(&model.chains),
            model,
            params,
        };
        c.apply_design();
        Ok(c)
    }

    /// Re-derive every gain from the design (eq 27); keeps the observer states.
    fn apply_design(&mut self) {
        let names = self.model.joint_names();
        self.gains = names
            .iter()
            .map(|j| Gains::from_design(self.params.design_of(j)))
            .collect();
        let fastest = self
            .gains
            .iter()
            .map(|g| g.observer_polynomial()[0])
            .fold(1.0, f64::max);
        // RK4 is accurate well inside |h λ| ≈ 1 for the fastest observer mode.
        self.max_substep = 0.5 / fastest;
    }

    /// Hold locked joint `i` of the model ([`Model::locked`]) at `q` from now on (as
    /// `joint_states` reports it), if it moved by more than 1e-9; the model's inertias follow
    /// (no allocation). Returns whether the model changed.
    pub fn set_locked(&mut self, i: usize, q: f64) -> bool {
        let Some(l) = self.model.locked.get(i) else {
            return false;
        };
        let clamped = q.clamp(l.limits.lower, l.limits.upper);
        if (clamped - l.position).abs() <= 1e-9 {
            return false;
        }
        let changed = self.model.set_locked_at(i, q).is_ok();
        if changed {
            self.pairs.refresh(&self.model.chains);
        }
        changed
    }

    pub fn model(&self) -> &Model {
        &self.model
    }

    pub fn params(&self) -> &ControlParams {
        &self.params
    }

    pub fn gains(&self) -> &[Gains] {
        &self.gains
    }

    /// How many times a diverged observer was restarted.
    pub fn faults(&self) -> u64 {
        self.faults
    }

    pub fn output(&self) -> &ControlOutput {
        &self.out
    }

    /// Replace the design of one joint (or of all, with `joint = None`) while running: the
    /// gains are re-derived by the design rule, the observer states are kept.
    pub fn set_design(
        &mut self,
        joint: Option<&str>,
        design: JointDesign,
    ) -> Result<(), ParamError> {
        let mut p = self.params.clone();
        match joint {
            None => {
                p.design = design;
                p.joint_design.clear();
            }
            Some(j) => {
                p.joint_design.insert(j.to_string(), design);
            }
        }
        p.validate(&self.model)?;
        self.params = p;
        self.apply_design();
        Ok(())
    }

    /// Replace the friction model and the payloads while running (checked whole: on an error
    /// nothing changes). The model's inertias follow; the estimators restart from the
    /// current estimate, since the momentum observer's `p = M q̇` changes with the model.
    pub fn set_compensation(
        &mut self,
        friction: Friction,
        payload: Vec<Payload>,
    ) -> Result<(), ParamError> {
        let mut p = self.params.clone();
        p.friction = friction;
        p.payload = payload;
        p.validate(&self.model)?;
        let arm_nv: Vec<usize> = self.model.chains.iter().map(model::Chain::nv).collect();
        let friction = p.friction.resolve("control.friction", &arm_nv)?;
        self.model.set_payloads(&p.payload, "control.payload")?;
        self.pairs.refresh(&self.model.chains);
        self.friction = friction;
        self.params = p;
        for (arm, chain) in self.arms.iter_mut().zip(&self.model.chains) {
            arm.a_nominal = nominal_inertia(chain);
            let r = arm.offset..arm.offset + chain.nv();
            let start = untared(&self.out.tau_ext[r.clone()], &self.tare[r]);
            arm.estimator.reset(Some(&start[..chain.nv()]));
        }
        Ok(())
    }

    /// Switch estimator while running; the new one starts from the current estimate.
    pub fn set_estimator(&mut self, kind: EstimatorKind) {
        if kind == self.params.estimator {
            return;
        }
        self.params.estimator = kind;
        for (arm, chain) in self.arms.iter_mut().zip(&self.model.chains) {
            arm.estimator = match kind {
                EstimatorKind::Spo => Box::new(SpoEstimator),
                EstimatorKind::Momentum => {
                    Box::new(MomentumObserver::new(chain, self.params.momentum_gain))
                }
            };
            let r = arm.offset..arm.offset + chain.nv();
            let start = untared(&self.out.tau_ext[r.clone()], &self.tare[r]);
            arm.estimator.reset(Some(&start[..chain.nv()]));
        }
    }

    pub fn mode(&self) -> Mode {
        self.params.mode
    }

    /// Follow a trajectory received now (at the last measurement's time), from its start:
    /// checked whole, refused with the reason and nothing changed, or it replaces what the
    /// joints it names were following ([`crate::reference::trajectory`]). Returns the time it
    /// takes over. Refused in observe mode (nothing is commanded).
    pub fn set_trajectory(&mut self, tr: &Trajectory) -> Result<f64, TrajectoryError> {
        if self.params.mode == Mode::Observe {
            return Err(TrajectoryError::Observing);
        }
        let now = self.t_prev.ok_or(TrajectoryError::NotStarted)?;
        self.refs.accept(now, tr)
    }

    /// What the joints follow.
    pub fn references(&self) -> &References {
        &self.refs
    }

    /// Forget the past: the next measurement re-initialises everything, the reference restarts
    /// (received trajectories are forgotten).
    pub fn reset(&mut self) {
        self.refs.reset();
        self.t_prev = None;
        self.resume_pending = false;
        self.holding = false;
        self.ramp_from_t = None;
        self.u_bar.fill(0.0);
        for o in &mut self.obs {
            *o = SpoState::default();
        }
        for a in &mut self.arms {
            a.estimator.reset(None);
        }
        self.out.tau_ext.fill(0.0);
        self.out.psi_hat.fill(0.0);
    }

    /// The input went stale; what happens at the next measurement depends on its stamp:
    ///
    /// - within `max_dt_s` of the last one, the source paused (a paused simulator, a blocked
    ///   driver): the plant did not move on and never applied the safe command, so the
    ///   observers go on as if there had been no silence, the same commands as without it;
    /// - later, the plant ran on the safe command: the observers restart from the measurement
    ///   (position, and the measured velocity when given) with ψ̂ kept, and the command ramps
    ///   from the held one over `resume_ramp_s`, the observer fed the torque actually applied.
    ///
    /// Either way the estimate is marked invalid for `warmup_s`. The reference clock is kept.
    pub fn restart_observers(&mut self) {
        if self.t_prev.is_some() {
            self.resume_pending = true;
        }
    }

    /// The command to hold while no valid measurement arrives: zero, or the model's gravity
    /// torque at the last measured position (clamped at the limits), in model order. The last
    /// control command stays in [`Controller::output`].
    pub fn safe_effort(&mut self, gravity: bool) -> &[f64] {
        let held = &mut self.held;
        held.fill(0.0);
        if gravity && self.t_prev.is_some() {
            for (arm, chain) in self.arms.iter_mut().zip(&self.model.chains) {
                let o = arm.offset;
                let k = chain.nv();
                let g = model::gravity(chain, &mut arm.data, &self.q_prev[o..o + k]);
                for i in 0..k {
                    let lim = self.limits[o + i];
                    held[o + i] = if g[i].is_finite() {
                        g[i].clamp(-lim, lim)
                    } else {
                        0.0
                    };
                }
            }
        }
        self.holding = true;
        self.out.estimate_valid = false;
        &self.held
    }

    /// The plant is given `effort` (model order) instead of this cycle's command (a reaction
    /// that zeroes it): the observers take it as the torque applied over the next interval, as
    /// they take a clamped command. Call after a cycle, before the next; ignored in observe
    /// mode, for a wrong length or a non-finite value.
    pub fn replace_command(&mut self, effort: &[f64]) {
        if self.params.mode == Mode::Observe
            || effort.len() != self.out.effort.len()
            || effort.iter().any(|x| !x.is_finite())
        {
            return;
        }
        self.out.effort.copy_from_slice(effort);
        for (arm, chain) in self.arms.iter_mut().zip(&self.model.chains) {
            let (o, k) = (arm.offset, chain.nv());
            arm.input_for_torque(
                &self.out.effort[o..o + k],
                &self.gains[o..o + k],
                &mut self.u_bar[o..o + k],
            );
        }
    }

    /// Time of the last accepted measurement.
    pub fn last_time(&self) -> Option<f64> {
        self.t_prev
    }

    /// Time on the configured references' clock for a measurement at `t`.
    pub fn reference_time(&self, t: f64) -> f64 {
        t - self.refs.origin()
    }

    /// The desired state of every joint at `t` (the measurements' clock).
    pub fn desired(&self, t: f64, out: &mut [Desired]) {
        for (j, o) in out.iter_mut().enumerate() {
            *o = self.refs.eval(j, t);
        }
    }

    /// One control cycle for the measured positions `q` (model joint order) at time `t`.
    pub fn update(&mut self, t: f64, q: &[f64]) -> Result<&ControlOutput, ControlError> {
        self.update_measured(t, q, None)
    }

    /// [`Controller::update`] with the measured joint velocities, when the source gives them:
    /// they only seed θ̂2 when the observers (re)start (the observer's own θ̂2 is better
    /// filtered), so that an arm already moving is not lost while θ̂2 converges.
    pub fn update_measured(
        &mut self,
        t: f64,
        q: &[f64],
        qd: Option<&[f64]>,
    ) -> Result<&ControlOutput, ControlError> {
        self.update_observed(t, q, qd, None)
    }

    /// A cycle with the measured joint efforts too (model order, the torque that acted over
    /// the interval ending at `t`, as a robot's `joint_states` reports it). Control mode
    /// ignores them; observe mode needs them, and estimates from them without commanding.
    ///
    /// Observe mode. The plant is `M(θ) θ̈ + h(θ, θ̇) = τ + τ_ext` with τ measured. Each joint
    /// keeps the SPO's double integrator `θ̈ = α3 ū + ψ` (eq 30), with the input now taken
    /// from the measured torque instead of from the control law:
    /// `α3 ū = B⁻¹ (τ − h_B)` (B, h_B the decoupling's inertia and bias at the interval's
    /// start: `M̂, ĥ` in `model` decoupling, `A, 0` in `paper`), held over the interval as the
    /// command is in control mode. Then `ψ = θ̈ − B⁻¹(τ − h_B) = M⁻¹(τ + τ_ext − h) − B⁻¹(τ − h_B)`,
    /// and with the model exact (`B = M`, `h_B = h`) `ψ = M⁻¹ τ_ext`: the observer estimates
    /// the same ψ as in control mode, and `τ̂_ext = M ψ̂` as there. What the model misses
    /// (friction between the measured torque and the link, mass errors:
    /// `(M⁻¹ − M̂⁻¹)(τ − ĥ) + M⁻¹(ĥ − h)`) is estimated as external torque, as in control mode. With `paper`
    /// decoupling ψ carries gravity and coupling (eq 8). The momentum observer takes the same
    /// measured τ.
    pub fn update_observed(
        &mut self,
        t: f64,
        q: &[f64],
        qd: Option<&[f64]>,
        effort: Option<&[f64]>,
    ) -> Result<&ControlOutput, ControlError> {
        let n = self.obs.len();
        let observe = self.params.mode == Mode::Observe;
        if q.len() != n {
            return Err(ControlError::Length {
                expected: n,
                got: q.len(),
            });
        }
        if !t.is_finite() {
            return Err(ControlError::Time(t));
        }
        if let Some(i) = q.iter().position(|x| !x.is_finite()) {
            return Err(ControlError::NonFinite {
                joint: self.joint_name(i),
                value: q[i],
            });
        }
        if let Some(v) = qd {
            if v.len() != n {
                return Err(ControlError::VelocityLength {
                    expected: n,
                    got: v.len(),
                });
            }
            if let Some(i) = v.iter().position(|x| !x.is_finite()) {
                return Err(ControlError::VelocityNonFinite {
                    joint: self.joint_name(i),
                    value: v[i],
                });
            }
        }
        if observe {
            let Some(e) = effort else {
                return Err(ControlError::NoEffort);
            };
            if e.len() != n {
                return Err(ControlError::EffortLength {
                    expected: n,
                    got: e.len(),
                });
            }
            if let Some(i) = e.iter().position(|x| !x.is_finite()) {
                return Err(ControlError::EffortNonFinite {
                    joint: self.joint_name(i),
                    value: e[i],
                });
            }
            self.applied.copy_from_slice(e);
        } else {
            self.applied.copy_from_slice(&self.out.effort);
        }
        let dt = self.t_prev.map_or(f64::NAN, |tp| t - tp);
        let reinit = !(dt > 0.0 && dt <= self.params.max_dt_s);
        // From here on `q` is the measurement with any rejected steps taken out (moved out of
        // `self` for the cycle and put back at its end: no allocation).
        let mut qc = std::mem::take(&mut self.q_meas);
        qc.copy_from_slice(q);
        let jr = &self.params.jump_rejection;
        if jr.enabled {
            for ((f, c), &raw) in self.jump.iter_mut().zip(qc.iter_mut()).zip(q) {
                if reinit {
                    f.reset(raw);
                } else {
                    *c = f.apply(raw, dt, jr);
                }
            }
        }
        let q: &[f64] = &qc;
        let resumed = std::mem::take(&mut self.resume_pending);
        if resumed {
            self.t_valid_from = t + self.params.warmup_s;
        }
        if reinit {
            if self.t_prev.is_none() {
                self.refs.start(t, q);
            }
            for (j, ((o, g), &qj)) in self.obs.iter_mut().zip(&self.gains).zip(q).enumerate() {
                let psi0 = o.psi(g);
                let psi0 = if psi0.is_finite() { psi0 } else { 0.0 };
                *o = SpoState::moving(qj, qd.map_or(0.0, |v| v[j]), psi0, g);
            }
            self.t_valid_from = t + self.params.warmup_s;
            // A restart of running observers: the plant ran on through the gap on the held
            // safe command, or on the last control command; start from that one.
            let running = self.t_prev.is_some();
            if running && !self.holding {
                self.held.copy_from_slice(&self.out.effort);
            }
            self.ramp_from_t = (running && self.params.resume_ramp_s > 0.0).then_some(t);
        } else {
            if observe {
                self.observed_input();
            }
            spo::advance_all(
                &mut self.obs,
                &self.q_prev,
                q,
                &self.u_bar,
                &self.gains,
                dt,
                self.max_substep,
            );
            // A diverged observer (gains far from the design rule, a wild input) starts over
            // from the measurement rather than ever putting a NaN on the output.
            if self.obs.iter().any(|o| !o.is_sane()) {
                for ((o, g), &qj) in self.obs.iter_mut().zip(&self.gains).zip(q) {
                    *o = SpoState::at(qj, 0.0, g);
                }
                self.t_valid_from = t + self.params.warmup_s;
                self.faults += 1;
            }
        }
        self.t_prev = Some(t);
        self.q_prev.copy_from_slice(q);
        self.holding = false;
        let est_dt = if reinit { 0.0 } else { dt };
        // Weight of the control law against the held command, 1 outside a resume ramp.
        let ramp = match self.ramp_from_t {
            Some(t0) if t - t0 < self.params.resume_ramp_s => (t - t0) / self.params.resume_ramp_s,
            _ => {
                self.ramp_from_t = None;
                1.0
            }
        };

        let out = &mut self.out;
        out.t = t;
        out.reinitialised = reinit;
        // The control law and the observers' states of every joint, ...
        for (j, &qj) in q.iter().enumerate() {
            let g = &self.gains[j];
            let x = &self.obs[j];
            if observe {
                out.q_des[j] = qj;
                out.qd_des[j] = x.x2;
            } else {
                let d = self.refs.eval(j, t);
                self.u_bar[j] = spo::control_law(x, qj, &d, g);
                out.q_des[j] = d.q;
                out.qd_des[j] = d.qd;
            }
            out.q_hat[j] = x.x1;
            out.qd_hat[j] = x.x2;
            out.psi_hat[j] = x.psi(g);
        }
        // ... then M, h and J of every arm at (θ̂, θ̂̇): one world-frame pass over one kinematics,
        // arms with as many joints two at a time (model::pair, the same results to the bit) ...
        for (pr, pd) in &mut self.pairs.pairs {
            let [a, b] = pr.arms;
            let k = pr.nv();
            let (oa, ob) = (self.arms[a].offset, self.arms[b].offset);
            let (lo, hi) = self.arms.split_at_mut(b);
            let (da, db) = (&mut lo[a].data, &mut hi[0].data);
            pair::forward_kinematics_pair(pr, pd, [&out.q_hat[oa..oa + k], &out.q_hat[ob..ob + k]]);
            pair::write_poses(pr, pd, 0, da);
            pair::write_poses(pr, pd, 1, db);
            pair::mass_bias_jacobian_pair(
                pr,
                pd,
                [&out.qd_hat[oa..oa + k], &out.qd_hat[ob..ob + k]],
                [da, db],
            );
        }
        for (a, (arm, chain)) in self.arms.iter_mut().zip(&self.model.chains).enumerate() {
            if self.pairs.of[a].is_none() {
                let r = arm.offset..arm.offset + chain.nv();
                model::forward_kinematics(chain, &mut arm.data, &out.q_hat[r.clone()]);
                model::mass_bias_jacobian_after_fk(chain, &mut arm.data, &out.qd_hat[r]);
            }
        }
        // ... and the rest arm by arm.
        for (a, (arm, chain)) in self.arms.iter_mut().zip(&self.model.chains).enumerate() {
            let k = chain.nv();
            let o = arm.offset;
            let mut alpha_u = [0.0; MAX_JOINTS_PER_ARM];
            if !observe {
                for (i, au) in alpha_u.iter_mut().enumerate().take(k) {
                    *au = self.gains[o + i].alpha3 * self.u_bar[o + i];
                }
            }
            let qh = &out.q_hat[o..o + k];
            let vh = &out.qd_hat[o..o + k];
            match self.params.decoupling {
                Decoupling::Model => {
                    arm.inertia.copy_from(&arm.data.mass);
                    arm.bias.copy_from(&arm.data.tau);
                }
                Decoupling::Paper => {
                    arm.inertia.copy_from(&arm.a_nominal);
                    arm.bias.fill(0.0);
                }
            }
            // Friction as the model knows it acts like a bias: `h_B − τ̂_f(θ̂̇)`, so the command
            // (and, observing, the input taken from the measured torque) cancels it and ψ
            // keeps only what the model lacks.
            for (i, &v) in vh.iter().enumerate() {
                let tf = self.friction.torque(o + i, v);
                self.tau_f[o + i] = tf;
                arm.bias[i] -= tf;
            }
            if observe {
                out.effort[o..o + k].copy_from_slice(&self.applied[o..o + k]);
            } else {
                let clamped = arm.command(
                    &alpha_u[..k],
                    &self.limits[o..o + k],
                    (ramp < 1.0).then_some((&self.held[o..o + k], ramp)),
                    &mut out.effort[o..o + k],
                );
                if clamped {
                    // The observer must see the torque actually applied.
                    arm.input_for_torque(
                        &out.effort[o..o + k],
                        &self.gains[o..o + k],
                        &mut self.u_bar[o..o + k],
                    );
                }
            }
            let input = EstimatorInput {
                chain,
                dt: est_dt,
                q: qh,
                qd: vh,
                tau_applied: &self.applied[o..o + k],
                friction: &self.tau_f[o..o + k],
                psi: &out.psi_hat[o..o + k],
                inertia: &arm.inertia,
                bias: &arm.bias,
            };
            arm.estimator.update(&input, &mut out.tau_ext[o..o + k]);
            if out.tau_ext[o..o + k].iter().any(|x| !x.is_finite()) {
                out.tau_ext[o..o + k].fill(0.0);
                arm.estimator.reset(None);
                self.t_valid_from = t + self.params.warmup_s;
            }
            // The means for a tare, of the raw estimate.
            let w = if est_dt > 0.0 {
                1.0 - (-est_dt / self.params.tare_window_s).exp()
            } else {
                1.0
            };
            for j in o..o + k {
                self.mean_tau[j] += w * (out.tau_ext[j] - self.mean_tau[j]);
                out.tau_ext[j] -= self.tare[j];
            }
            let rot = arm.data.o_m_tip.rot;
            out.wrench[a] = arm.wrench.solve(
                &arm.data.jac,
                &rot,
                &out.tau_ext[o..o + k],
                self.params.wrench_damping,
            );
            out.wrench_base[a] = out.wrench[a].in_world(&rot);
        }
        out.estimate_valid = t >= self.t_valid_from;
        if reinit || !out.estimate_valid {
            self.mean_since = f64::INFINITY;
            self.rest.clear();
        } else {
            if self.mean_since.is_infinite() {
                self.mean_since = t;
            }
            self.rest.push(t, &qc);
        }
        self.q_meas = qc;
        Ok(&self.out)
    }

    /// Zero the estimate here, as one zeroes a force/torque sensor: from now on the mean raw
    /// estimate over the last `tare_window_s` is subtracted from every estimate (torques, and
    /// the wrenches through them). Refused, the tare in use kept, unless the estimate has been
    /// valid for a window and every joint's mean speed over the last `tare_rest_s` (the slope
    /// of its measured positions: [`rest`]) is at most `tare_max_speed`.
    /// What a tare removes is a constant offset at this configuration: an unmodelled
    /// payload's gravity torque changes as the arm moves, friction and inertia errors only
    /// act while it moves, so neither stays zeroed once it does.
    pub fn tare(&mut self) -> Result<(), TareError> {
        let t = self.t_prev.ok_or(TareError::NotStarted)?;
        let window = self.params.tare_window_s.max(self.params.tare_rest_s);
        let not_settled = TareError::NotSettled { window_s: window };
        if !self.out.estimate_valid || t - self.mean_since < self.params.tare_window_s {
            return Err(not_settled);
        }
        // Said to be moving once half a window shows it; a shorter slope is the noise's.
        let max = self.params.tare_max_speed;
        if self.rest.covers_for(t, 0.5 * self.rest.window_s()) {
            if let Some(d) = self.rest.largest_speed(t).filter(|d| d.speed.abs() > max) {
                return Err(TareError::Moving {
                    joint: self.joint_name(d.joint),
                    speed: d.speed,
                    window_s: self.rest.window_s(),
                    max,
                });
            }
        }
        if !self.rest.covers(t) {
            return Err(not_settled);
        }
        self.tare.copy_from_slice(&self.mean_tau);
        Ok(())
    }

    /// Forget the tare: the estimates are the estimators' own again.
    pub fn clear_tare(&mut self) {
        self.tare.fill(0.0);
    }

    /// Steps of the measurement taken out per joint by the jump rejection since the observers
    /// last (re)started.
    pub fn jumps_rejected(&self) -> impl Iterator<Item = u64> + '_ {
        self.jump.iter().map(|f| f.jumps)
    }

    /// The offsets a tare subtracts, per joint (N·m or N).
    pub fn tare_offsets(&self) -> &[f64] {
        &self.tare
    }

    /// Observe mode: the observers' input over the interval just ended from the measured
    /// torque, with the decoupling of the interval's start (the previous cycle's).
    fn observed_input(&mut self) {
        for (arm, chain) in self.arms.iter_mut().zip(&self.model.chains) {
            let (o, k) = (arm.offset, chain.nv());
            arm.input_for_torque(
                &self.applied[o..o + k],
                &self.gains[o..o + k],
                &mut self.u_bar[o..o + k],
            );
        }
    }

    fn joint_name(&self, i: usize) -> String {
        self.model
            .chains
            .iter()
            .flat_map(|c| c.joints.iter())
            .nth(i)
            .map_or_else(|| format!("#{i}"), |j| j.name.clone())
    }
}

/// The estimators' own estimate: the output with the tare added back.
fn untared(tau: &[f64], tare: &[f64]) -> [f64; MAX_JOINTS_PER_ARM] {
    let mut s = [0.0; MAX_JOINTS_PER_ARM];
    for ((s, t), z) in s.iter_mut().zip(tau).zip(tare) {
        *s = t + z;
    }
    s
}

/// The configuration-independent part of M (the paper's A, eqs 5–7): the mean of M over the
/// revolute joints after the first, on a uniform 4-point grid per joint, which is exact for
/// the products of cosines of joint-angle sums that M of a revolute chain contains. Prismatic
/// joints are held at 0. The first joint never enters M of a serial chain.
pub fn nominal_inertia(chain: &model::Chain) -> DMatrix<f64> {
    let n = chain.nv();
    let revolute: Vec<usize> = (1..n)
        .filter(|&i| chain.joints[i].kind == model::JointKind::Revolute)
        .take(8)
        .collect();
    let mut data = ChainData::new(chain);
    let mut sum = DMatrix::zeros(n, n);
    let points = 4usize.pow(revolute.len() as u32);
    let mut q = vec![0.0; n];
    for idx in 0..points {
        let mut rest = idx;
        for &j in &revolute {
            q[j] = (rest % 4) as f64 * std::f64::consts::FRAC_PI_2;
            rest /= 4;
        }
        sum += model::crba(chain, &mut data, &q);
    }
    sum / points as f64
}
