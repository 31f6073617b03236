//! [`World`]: both arms, their contact, the external force profiles, friction, saturation and
//! sensor noise, advanced together by one [`World::step`] call (MuJoCo's `mj_step`).

use super::forces::{envelope, friction, hunt_crossley};
use super::params::{ForceFrame, Integrator, SimParams, Start, HOME};
use crate::model::{self, ChainData, LinkFrame, Model, WorldFrame, Wrench};
use crate::params::ParamError;
use nalgebra::Vector3;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;

/// Errors of the world. After [`SimError::Diverged`] the world is frozen until [`World::reset`].
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SimError {
    #[error(transparent)]
    Param(#[from] ParamError),
    #[error(
        "{what} has {got} values, expected {expected} (all joints of all arms in model order)"
    )]
    Length {
        what: &'static str,
        expected: usize,
        got: usize,
    },
    #[error("{what} for joint '{joint}' is not finite ({value}); nothing was changed")]
    NonFinite {
        what: &'static str,
        joint: String,
        value: f64,
    },
    #[error(
        "the state of joint '{joint}' became non-finite in step {step} (from t = {time} s); \
         the world is frozen at t = {time} s until reset()"
    )]
    Diverged { time: f64, step: u64, joint: String },
    #[error("the world is frozen after a non-finite state at t = {time} s; call reset()")]
    Frozen { time: f64 },
}

/// Ground truth of one arm at the current state.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct ArmTruth {
    /// What the environment (contact + external profiles) exerts on the end effector, at its
    /// origin, in the end-effector frame: `[Rᵀ F; Rᵀ N]` with `R` the end effector's orientation.
    pub wrench_ee: Wrench<LinkFrame>,
    /// The same wrench in the world frame.
    pub wrench_world: Wrench<WorldFrame>,
    /// The end-effector spheres overlap (`δ > 0`; the force may still be 0 while separating).
    pub contact_active: bool,
    /// Some external profile acts on this arm (`s(t − t₀) > 0`).
    pub external_active: bool,
    /// Sum of the Hunt–Crossley force magnitudes on this arm, N.
    pub contact_force_n: f64,
    /// Largest sphere overlap `max(0, δ)`, m.
    pub penetration_m: f64,
}

/// What really happens, at the current state (after every step, reset or set_state).
#[derive(Clone, Debug, PartialEq)]
pub struct GroundTruth {
    pub time: f64,
    /// True external joint torque per joint (model order): `τ_ext = Jᵀ [F; N]` per arm, with the
    /// world-frame end-effector Jacobian (linear rows first) and wrench.
    pub external_torque: Vec<f64>,
    /// The command after saturation, N·m.
    pub applied_effort: Vec<f64>,
    /// Joint friction `τ_f(q̇)`, N·m (0 when friction is off).
    pub friction_torque: Vec<f64>,
    /// Per arm, model order.
    pub arms: Vec<ArmTruth>,
}

/// When an external profile starts.
#[derive(Clone, Copy, Debug)]
enum Trigger {
    Time,
    /// Global joint index, its initial position, threshold on `q − q0`.
    Joint {
        index: usize,
        q0: f64,
        above: f64,
    },
}

/// An external profile resolved against the model, acting on one arm.
#[derive(Clone, Debug)]
struct Profile {
    arm: usize,
    frame: ForceFrame,
    force: Vector3<f64>,
    torque: Vector3<f64>,
    trigger: Trigger,
    /// Start `t₀`: fixed for time triggers, latched for joint triggers.
    t_start: Option<f64>,
    t_start_initial: Option<f64>,
    ramp: f64,
    duration: Option<f64>,
}

#[derive(Clone, Debug)]
struct ContactModel {
    k: f64,
    n: f64,
    alpha: f64,
    radius: Vec<f64>,
    pairs: Vec<(usize, usize)>,
}

/// Per-arm scratch of one force evaluation.
#[derive(Clone, Copy, Debug, Default)]
struct ArmForces {
    wrench: Wrench<WorldFrame>,
    loaded: bool,
    pos: Vector3<f64>,
    contact_active: bool,
    external_active: bool,
    contact_force: f64,
    penetration: f64,
}

/// Everything a dynamics evaluation `(t, q, v) → q̈` needs; the state lives in [`World`].
struct Engine {
    model: Model,
    data: Vec<ChainData>,
    /// Index of each arm's first joint in the global vectors; `off[arms]` = total.
    off: Vec<usize>,
    contact: Option<ContactModel>,
    profiles: Vec<Profile>,
    viscous: Vec<f64>,
    coulomb: Vec<f64>,
    velocity_scale: f64,
    arms: Vec<ArmForces>,
    tau: Vec<f64>,
    /// The configuration `data[i]`'s kinematics are for (valid if `fk_valid[i]`): the state
    /// after a step is both the last truth evaluation and the next step's first RK4 stage.
    fk_q: Vec<f64>,
    fk_valid: Vec<bool>,
}

impl Engine {
    /// Forward kinematics of arm `i` at `q` (global vector), unless `data[i]` already holds them.
    #[inline]
    fn ensure_fk(&mut self, i: usize, q: &[f64]) {
        let r = self.off[i]..self.off[i + 1];
        let q = &q[r.clone()];
        let cached = &mut self.fk_q[r];
        if self.fk_valid[i]
            && cached
                .iter()
                .zip(q)
                .all(|(a, b)| a.to_bits() == b.to_bits())
        {
            return;
        }
        model::forward_kinematics(&self.model.chains[i], &mut self.data[i], q);
        cached.copy_from_slice(q);
        self.fk_valid[i] = true;
    }

    /// Forget the cached kinematics (after a model call that ran its own FK).
    fn invalidate_fk(&mut self) {
        self.fk_valid.fill(false);
    }

    /// Contact and external wrenches on every end effector at `(t, q, v)`, into `self.arms`.
    /// Leaves every arm's kinematics at `q` in `data`.
    fn wrenches(&mut self, t: f64, q: &[f64], v: &[f64]) {
        for i in 0..self.arms.len() {
            self.ensure_fk(i, q);
            self.arms[i] = ArmForces {
                pos: self.data[i].o_m_tip.trans,
                ..ArmForces::default()
            };
        }
        if let Some(c) = &self.contact {
            for &(a, b) in &c.pairs {
                let d = self.arms[b].pos - self.arms[a].pos;
                let dist = d.norm();
                let delta = c.radius[a] + c.radius[b] - dist;
                if delta <= 0.0 {
                    continue;
                }
                // Coincident centres leave the normal undefined: push along world x (a → b).
                let n = if dist > 1e-12 { d / dist } else { Vector3::x() };
                let delta_dot = if c.alpha > 0.0 {
                    let vel = |i: usize| {
                        let r = self.off[i]..self.off[i + 1];
                        model::ee_velocity_after_fk(&self.model.chains[i], &self.data[i], &v[r]).0
                    };
                    -n.dot(&(vel(b) - vel(a)))
                } else {
                    0.0
                };
                let f = hunt_crossley(c.k, c.n, c.alpha, delta, delta_dot);
                for (arm, sign) in [(a, -1.0), (b, 1.0)] {
                    let s = &mut self.arms[arm];
                    s.wrench.force += n * (sign * f);
                    s.loaded = true;
                    s.contact_active = true;
                    s.contact_force += f;
                    s.penetration = s.penetration.max(delta);
                }
            }
        }
        for p in &self.profiles {
            let Some(t0) = p.t_start else { continue };
            let s = envelope(t - t0, p.ramp, p.duration);
            if s <= 0.0 {
                continue;
            }
            let i = p.arm;
            let (f, n) = match p.frame {
                ForceFrame::World => (p.force, p.torque),
                ForceFrame::Ee => {
                    let rot = &self.data[i].o_m_tip.rot;
                    (rot * p.force, rot * p.torque)
                }
            };
            let a = &mut self.arms[i];
            a.wrench.force += f * s;
            a.wrench.torque += n * s;
            a.loaded = true;
            a.external_active = true;
        }
    }

    /// `q̈ = ABA(q, v, sat(τ_cmd) + τ_f(v), w_ext(t, q, v))` for every arm, into `out`.
    fn accel(&mut self, t: f64, q: &[f64], v: &[f64], cmd: &[f64], out: &mut [f64]) {
        self.wrenches(t, q, v);
        for j in 0..q.len() {
            self.tau[j] =
                cmd[j] + friction(self.viscous[j], self.coulomb[j], self.velocity_scale, v[j]);
        }
        for (i, chain) in self.model.chains.iter().enumerate() {
            let r = self.off[i]..self.off[i + 1];
            let a = &self.arms[i];
            let w = a.loaded.then_some(&a.wrench);
            // `wrenches` has placed every arm at q.
            let ddq = model::aba_after_fk(
                chain,
                &mut self.data[i],
                &v[r.clone()],
                &self.tau[r.clone()],
                w,
            );
            out[r].copy_from_slice(ddq.as_slice());
        }
    }
}

/// Piecewise-constant uniform noise on the physics clock.
struct NoiseGen {
    enabled: bool,
    amplitude: f64,
    hold: f64,
    seed: u64,
    rng: ChaCha8Rng,
    /// Index of the hold window of the current values (`None`: nothing drawn yet).
    window: Option<u64>,
    values: Vec<f64>,
}

impl NoiseGen {
    fn reset(&mut self) {
        self.rng = ChaCha8Rng::seed_from_u64(self.seed);
        self.window = None;
        self.values.fill(0.0);
    }

    /// Draw new values when `t` enters a new hold window `⌊t / hold⌋` (the tiny offset keeps
    /// `k·dt` that lands on a boundary from rounding down into the previous window).
    fn update(&mut self, t: f64) {
        if !self.enabled || self.amplitude == 0.0 {
            return;
        }
        let w = (t / self.hold + 1e-9).floor() as u64;
        if self.window == Some(w) {
            return;
        }
        self.window = Some(w);
        let a = self.amplitude;
        for x in &mut self.values {
            *x = self.rng.random_range(-a..=a);
        }
    }
}

/// The dual-arm world. Everything is allocated in [`World::new`]; [`World::step`] allocates
/// nothing.
pub struct World {
    eng: Engine,
    params: SimParams,
    effort: Vec<f64>,
    joint_names: Vec<String>,
    q0: Vec<f64>,
    q: Vec<f64>,
    v: Vec<f64>,
    cmd: Vec<f64>,
    // Integrator scratch.
    qs: Vec<f64>,
    vs: Vec<f64>,
    acc: Vec<f64>,
    sum_q: Vec<f64>,
    sum_v: Vec<f64>,
    q_new: Vec<f64>,
    v_new: Vec<f64>,
    noise: NoiseGen,
    measured: Vec<f64>,
    truth: GroundTruth,
    steps: u64,
    frozen: Option<f64>,
}

impl World {
    /// Build the world; checks `params` (ranges, and arm and joint names and list lengths
    /// against `model`) and starts at the initial positions at rest with a zero command.
    pub fn new(model: Model, params: SimParams) -> Result<World, SimError> {
        params.validate()?;
        let nv = model.nv();
        let arm_nv: Vec<usize> = model.chains.iter().map(|c| c.nv()).collect();
        let mut off = vec![0];
        for n in &arm_nv {
            off.push(off.last().copied().unwrap_or(0) + n);
        }
        let arm_names: Vec<&str> = model.chains.iter().map(|c| c.name.as_str()).collect();
        let joint_names = model.joint_names();
        let unknown_arm = |key: String, arm: &str| {
            ParamError::new(
                key,
                format!(
                    "no arm '{arm}' in the model (arms: {})",
                    arm_names.join(", ")
                ),
            )
        };

        for arm in params.initial_positions.keys() {
            if model.chain_index(arm).is_none() {
                return Err(unknown_arm(format!("sim.initial_positions.{arm}"), arm).into());
            }
        }
        let mut q0 = Vec::with_capacity(nv);
        for c in &model.chains {
            let key = format!("sim.initial_positions.{}", c.name);
            match params.initial_positions.get(&c.name) {
                Some(q) if q.len() == c.nv() => q0.extend_from_slice(q),
                Some(q) => {
                    return Err(ParamError::new(
                        key,
                        format!("expected {} values, got {}", c.nv(), q.len()),
                    )
                    .into())
                }
                None if c.nv() == HOME.len() => q0.extend_from_slice(&HOME),
                None => {
                    return Err(ParamError::new(key, "missing (no default for this arm)").into())
                }
            }
        }

        let f = &params.friction;
        let viscous = f.viscous.expand("sim.friction.viscous", &arm_nv)?;
        let coulomb = f.coulomb.expand("sim.friction.coulomb", &arm_nv)?;

        let contact = if params.contact.enabled {
            let c = &params.contact;
            for arm in c.radius.keys() {
                if model.chain_index(arm).is_none() {
                    return Err(unknown_arm(format!("sim.contact.radius.{arm}"), arm).into());
                }
            }
            if model.chains.len() < 2 {
                return Err(
                    ParamError::new("sim.contact.enabled", "needs at least two arms").into(),
                );
            }
            let mut pairs = Vec::new();
            for a in 0..model.chains.len() {
                for b in a + 1..model.chains.len() {
                    pairs.push((a, b));
                }
            }
            Some(ContactModel {
                k: c.stiffness,
                n: c.exponent,
                alpha: c.damping,
                // The URDF's contact pads are 2 cm spheres.
                radius: model
                    .chains
                    .iter()
                    .map(|ch| c.radius.get(&ch.name).copied().unwrap_or(0.02))
                    .collect(),
                pairs,
            })
        } else {
            None
        };

        let mut profiles = Vec::new();
        for (k, e) in params.external.iter().enumerate() {
            let arms: Vec<usize> = if e.arm == "both" {
                (0..model.chains.len()).collect()
            } else {
                match model.chain_index(&e.arm) {
                    Some(i) => vec![i],
                    None => {
                        return Err(unknown_arm(format!("sim.external[{k}].arm"), &e.arm).into())
                    }
                }
            };
            for arm in arms {
                let (trigger, t_start) = match &e.start {
                    Start::Time { time_s } => (Trigger::Time, Some(*time_s)),
                    Start::Joint { joint, above_rad } => {
                        let name = joint.replace("{arm}", &model.chains[arm].name);
                        let Some(index) = joint_names.iter().position(|j| *j == name) else {
                            return Err(ParamError::new(
                                format!("sim.external[{k}].start.joint"),
                                format!("no joint '{name}' in the model"),
                            )
                            .into());
                        };
                        let trig = Trigger::Joint {
                            index,
                            q0: q0[index],
                            above: *above_rad,
                        };
                        (trig, None)
                    }
                };
                profiles.push(Profile {
                    arm,
                    frame: e.frame,
                    force: Vector3::from(e.force),
                    torque: Vector3::from(e.torque),
                    trigger,
                    t_start,
                    t_start_initial: t_start,
                    ramp: e.ramp_s,
                    duration: e.duration_s,
                });
            }
        }

        let effort = model
            .chains
            .iter()
            .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
            .collect();
        let n_arms = model.chains.len();
        let eng = Engine {
            data: model.new_data(),
            off,
            contact,
            profiles,
            viscous,
            coulomb,
            velocity_scale: f.velocity_scale,
            arms: vec![ArmForces::default(); n_arms],
            tau: vec![0.0; nv],
            fk_q: vec![0.0; nv],
            fk_valid: vec![false; n_arms],
            model,
        };
        let nz = &params.noise;
        let noise = NoiseGen {
            enabled: nz.enabled,
            amplitude: nz.amplitude_rad,
            hold: nz.hold_s,
            seed: nz.seed,
            rng: ChaCha8Rng::seed_from_u64(nz.seed),
            window: None,
            values: vec![0.0; nv],
        };
        let zeros = vec![0.0; nv];
        let mut world = World {
            eng,
            params,
            effort,
            joint_names,
            q: q0.clone(),
            q0,
            v: zeros.clone(),
            cmd: zeros.clone(),
            qs: zeros.clone(),
            vs: zeros.clone(),
            acc: zeros.clone(),
            sum_q: zeros.clone(),
            sum_v: zeros.clone(),
            q_new: zeros.clone(),
            v_new: zeros.clone(),
            noise,
            measured: zeros.clone(),
            truth: GroundTruth {
                time: 0.0,
                external_torque: zeros.clone(),
                applied_effort: zeros.clone(),
                friction_torque: zeros,
                arms: vec![ArmTruth::default(); n_arms],
            },
            steps: 0,
            frozen: None,
        };
        world.reset();
        Ok(world)
    }

    /// Back to the initial positions at rest, `t = 0`, zero command, the noise generator
    /// re-seeded, joint triggers un-latched and the world un-frozen.
    pub fn reset(&mut self) {
        self.q.copy_from_slice(&self.q0);
        self.v.fill(0.0);
        self.cmd.fill(0.0);
        self.steps = 0;
        self.frozen = None;
        for p in &mut self.eng.profiles {
            p.t_start = p.t_start_initial;
        }
        self.noise.reset();
        self.settle();
    }

    /// Set the command, N·m, for every joint of every arm in model order. Rejects a wrong length
    /// or a non-finite value (keeping the previous command); clamps at the URDF effort limits
    /// when `effort_saturation` is on. Held until the next call.
    pub fn set_command(&mut self, tau: &[f64]) -> Result<(), SimError> {
        self.check_vector("command", tau)?;
        let sat = self.params.effort_saturation;
        for ((c, t), lim) in self.cmd.iter_mut().zip(tau).zip(&self.effort) {
            *c = if sat { t.clamp(-lim, *lim) } else { *t };
        }
        self.truth.applied_effort.copy_from_slice(&self.cmd);
        Ok(())
    }

    /// Put the world in state `(q, v)` at the current time (for tests and tools); the noise is
    /// not re-drawn and joint triggers are checked as after a step.
    pub fn set_state(&mut self, q: &[f64], v: &[f64]) -> Result<(), SimError> {
        self.check_vector("positions", q)?;
        self.check_vector("velocities", v)?;
        self.q.copy_from_slice(q);
        self.v.copy_from_slice(v);
        self.frozen = None;
        self.settle();
        Ok(())
    }

    fn check_vector(&self, what: &'static str, x: &[f64]) -> Result<(), SimError> {
        if x.len() != self.q.len() {
            return Err(SimError::Length {
                what,
                expected: self.q.len(),
                got: x.len(),
            });
        }
        if let Some(j) = x.iter().position(|t| !t.is_finite()) {
            return Err(SimError::NonFinite {
                what,
                joint: self.joint_names[j].clone(),
                value: x[j],
            });
        }
        Ok(())
    }

    /// Advance both arms by one physics step `dt` with the held command. Contact and external
    /// forces are evaluated at every integrator stage. If the new state would be non-finite the
    /// state is left as it was, an error is returned and the world stays frozen until
    /// [`World::reset`].
    pub fn step(&mut self) -> Result<(), SimError> {
        if let Some(time) = self.frozen {
            return Err(SimError::Frozen { time });
        }
        let h = self.params.dt;
        let t = self.time();
        match self.params.integrator {
            Integrator::Rk4 => self.rk4(t, h),
            Integrator::SemiImplicit => self.semi_implicit(t, h),
        }
        let bad = self
            .q_new
            .iter()
            .zip(&self.v_new)
            .position(|(q, v)| !(q.is_finite() && v.is_finite()));
        if let Some(j) = bad {
            self.frozen = Some(t);
            return Err(SimError::Diverged {
                time: t,
                step: self.steps,
                joint: self.joint_names[j].clone(),
            });
        }
        std::mem::swap(&mut self.q, &mut self.q_new);
        std::mem::swap(&mut self.v, &mut self.v_new);
        self.steps += 1;
        self.settle();
        Ok(())
    }

    /// Classical RK4 on `x = (q, v)`, `ẋ = (v, q̈(t, q, v))`:
    /// `x' = x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`.
    fn rk4(&mut self, t: f64, h: f64) {
        let n = self.q.len();
        let hh = 0.5 * h;
        self.eng
            .accel(t, &self.q, &self.v, &self.cmd, &mut self.acc);
        for i in 0..n {
            self.sum_q[i] = self.v[i];
            self.sum_v[i] = self.acc[i];
            self.qs[i] = self.q[i] + hh * self.v[i];
            self.vs[i] = self.v[i] + hh * self.acc[i];
        }
        self.eng
            .accel(t + hh, &self.qs, &self.vs, &self.cmd, &mut self.acc);
        for i in 0..n {
            self.sum_q[i] += 2.0 * self.vs[i];
            self.sum_v[i] += 2.0 * self.acc[i];
            self.qs[i] = self.q[i] + hh * self.vs[i];
            self.vs[i] = self.v[i] + hh * self.acc[i];
        }
        self.eng
            .accel(t + hh, &self.qs, &self.vs, &self.cmd, &mut self.acc);
        for i in 0..n {
            self.sum_q[i] += 2.0 * self.vs[i];
            self.sum_v[i] += 2.0 * self.acc[i];
            self.qs[i] = self.q[i] + h * self.vs[i];
            self.vs[i] = self.v[i] + h * self.acc[i];
        }
        self.eng
            .accel(t + h, &self.qs, &self.vs, &self.cmd, &mut self.acc);
        let h6 = h / 6.0;
        for i in 0..n {
            self.sum_q[i] += self.vs[i];
            self.sum_v[i] += self.acc[i];
            self.q_new[i] = self.q[i] + h6 * self.sum_q[i];
            self.v_new[i] = self.v[i] + h6 * self.sum_v[i];
        }
    }

    /// Semi-implicit Euler: `v' = v + h q̈(t, q, v)`, `q' = q + h v'`.
    fn semi_implicit(&mut self, t: f64, h: f64) {
        self.eng
            .accel(t, &self.q, &self.v, &self.cmd, &mut self.acc);
        for i in 0..self.q.len() {
            self.v_new[i] = self.v[i] + h * self.acc[i];
            self.q_new[i] = self.q[i] + h * self.v_new[i];
        }
    }

    /// Bookkeeping at an accepted state: latch joint triggers, then ground truth and noise.
    fn settle(&mut self) {
        let t = self.time();
        for p in &mut self.eng.profiles {
            if let (Trigger::Joint { index, q0, above }, None) = (p.trigger, p.t_start) {
                if self.q[index] - q0 > above {
                    p.t_start = Some(t);
                }
            }
        }
        self.update_truth(t);
        self.noise.update(t);
        for ((m, q), n) in self
            .measured
            .iter_mut()
            .zip(&self.q)
            .zip(&self.noise.values)
        {
            *m = q + n;
        }
    }

    fn update_truth(&mut self, t: f64) {
        let eng = &mut self.eng;
        eng.wrenches(t, &self.q, &self.v);
        let truth = &mut self.truth;
        truth.time = t;
        truth.applied_effort.copy_from_slice(&self.cmd);
        for j in 0..self.q.len() {
            truth.friction_torque[j] = friction(
                eng.viscous[j],
                eng.coulomb[j],
                eng.velocity_scale,
                self.v[j],
            );
        }
        for (i, chain) in eng.model.chains.iter().enumerate() {
            let r = eng.off[i]..eng.off[i + 1];
            let f = &eng.arms[i];
            let out = &mut truth.arms[i];
            // `wrenches` left the kinematics at self.q.
            *out = ArmTruth {
                wrench_ee: Wrench::ZERO,
                wrench_world: f.wrench,
                contact_active: f.contact_active,
                external_active: f.external_active,
                contact_force_n: f.contact_force,
                penetration_m: f.penetration,
            };
            let tau = &mut truth.external_torque[r.clone()];
            if !f.loaded {
                tau.fill(0.0);
                continue;
            }
            let data = &mut eng.data[i];
            let jac = model::jacobian_after_fk(chain, data);
            for (c, tc) in tau.iter_mut().enumerate() {
                let col = jac.column(c);
                *tc = (0..3)
                    .map(|k| col[k] * f.wrench.force[k] + col[k + 3] * f.wrench.torque[k])
                    .sum();
            }
            out.wrench_ee = f.wrench.in_link(&data.o_m_tip.rot);
        }
    }

    /// Simulated time, `step_count · dt` (a product, not a sum, so that it does not drift).
    pub fn time(&self) -> f64 {
        self.steps as f64 * self.params.dt
    }

    pub fn step_count(&self) -> u64 {
        self.steps
    }

    pub fn dt(&self) -> f64 {
        self.params.dt
    }

    /// True joint positions, rad, model order.
    pub fn positions(&self) -> &[f64] {
        &self.q
    }

    /// True joint velocities, rad/s, model order.
    pub fn velocities(&self) -> &[f64] {
        &self.v
    }

    /// What the encoders report: the true positions plus the held noise.
    pub fn measured_positions(&self) -> &[f64] {
        &self.measured
    }

    /// The initial positions.
    pub fn initial_positions(&self) -> &[f64] {
        &self.q0
    }

    /// The held command after saturation.
    pub fn command(&self) -> &[f64] {
        &self.cmd
    }

    pub fn truth(&self) -> &GroundTruth {
        &self.truth
    }

    pub fn model(&self) -> &Model {
        &self.eng.model
    }

    pub fn params(&self) -> &SimParams {
        &self.params
    }

    pub fn joint_names(&self) -> &[String] {
        &self.joint_names
    }

    /// Whether a non-finite state stopped the world (the time it froze at).
    pub fn frozen_at(&self) -> Option<f64> {
        self.frozen
    }

    /// Total mechanical energy of all arms (kinetic + potential, [`model::energy`]), J.
    /// Uses the model's workspaces, so it takes `&mut self`; allocates nothing.
    pub fn energy(&mut self) -> f64 {
        let eng = &mut self.eng;
        let mut e = 0.0;
        for (i, chain) in eng.model.chains.iter().enumerate() {
            let r = eng.off[i]..eng.off[i + 1];
            e += model::energy(chain, &mut eng.data[i], &self.q[r.clone()], &self.v[r]);
        }
        eng.invalidate_fk();
        e
    }

    /// Kinetic energy of all arms, J.
    pub fn kinetic_energy(&mut self) -> f64 {
        let eng = &mut self.eng;
        let mut e = 0.0;
        for (i, chain) in eng.model.chains.iter().enumerate() {
            let r = eng.off[i]..eng.off[i + 1];
            let m = model::crba(chain, &mut eng.data[i], &self.q[r.clone()]);
            let v = &self.v[r];
            for a in 0..v.len() {
                for b in 0..v.len() {
                    e += 0.5 * v[a] * m[(a, b)] * v[b];
                }
            }
        }
        eng.invalidate_fk();
        e
    }
}
