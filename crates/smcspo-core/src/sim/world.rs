//! [`World`]: both arms, their contact, the external force profiles, friction, saturation,
//! actuator dynamics and encoder models, advanced together by one [`World::step`] call
//! (MuJoCo's `mj_step`).

use super::forces::{envelope, hunt_crossley};
use super::params::{ForceFrame, Integrator, PerJoint, SimParams, Start};
use crate::friction::FrictionModel;
use crate::model::pair::{self, Pairs};
use crate::model::spatial::{stack, Pose};
use crate::model::{self, Attach, ChainData, JointKind, LinkFrame, Model, WorldFrame, Wrench};
use crate::params::ParamError;
use nalgebra::{Vector3, Vector6};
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
    /// What the environment (contact + external wrenches) exerts on the arm's last body (the
    /// hand: the tip link and everything fixed or locked to it), moved to the end effector's
    /// origin, in the end-effector frame: `[Rᵀ F; Rᵀ N]` with `R` the end effector's orientation.
    /// Wrenches on other links of the arm appear in [`GroundTruth::external_torque`] only.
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
    /// True external joint torque per joint (model order): `τ_ext = Jᵀ [F; N]` of the hand's
    /// wrench (world-frame end-effector Jacobian, linear rows first), plus `Sⱼᵀ f_k` for a wrench
    /// `f_k` on any other body `k ≥ j` of the arm, plus the joint torque disturbances.
    pub external_torque: Vec<f64>,
    /// The torque the actuators apply at this state, N·m: `τ_a + τ_r(q)`, the lag's output
    /// (the saturated command itself when `sim.actuator` is ideal) plus the ripple; what a
    /// joint torque sensor between actuator and link would read (friction is apart, in
    /// `friction_torque`). With a lag it changes within a step; this is its value at `time`.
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

/// A point fixed to a link, resolved against the model.
#[derive(Clone, Copy, Debug)]
struct LinkPoint {
    attach: Attach,
    /// Pose of the point's frame in the carrier's frame (the world's for [`Attach::World`]).
    pose: Pose,
    /// The point is the arm's end-effector origin: use the end-effector pose as computed by
    /// forward kinematics (the same bits as before links could be named).
    is_tip: bool,
}

/// When and how strongly a profile acts.
#[derive(Clone, Copy, Debug)]
struct Timing {
    trigger: Trigger,
    /// Start `t₀`: fixed for time triggers, latched for joint triggers.
    t_start: Option<f64>,
    t_start_initial: Option<f64>,
    ramp: f64,
    duration: Option<f64>,
}

impl Timing {
    fn envelope(&self, t: f64) -> f64 {
        self.t_start
            .map_or(0.0, |t0| envelope(t - t0, self.ramp, self.duration))
    }
}

/// An external wrench resolved against the model.
#[derive(Clone, Debug)]
struct Profile {
    at: LinkPoint,
    frame: ForceFrame,
    force: Vector3<f64>,
    torque: Vector3<f64>,
    timing: Timing,
}

/// A joint torque disturbance resolved against the model.
#[derive(Clone, Debug)]
struct JointProfile {
    index: usize,
    torque: f64,
    timing: Timing,
}

/// A wrench set while running ([`World::set_link_wrench`]): held until replaced, moving from
/// `from` to `to` with the raised-cosine ramp over `ramp` from `t0`.
#[derive(Clone, Debug)]
struct LiveWrench {
    link: String,
    at: LinkPoint,
    frame: ForceFrame,
    from: (Vector3<f64>, Vector3<f64>),
    to: (Vector3<f64>, Vector3<f64>),
    t0: f64,
    ramp: f64,
}

impl LiveWrench {
    fn value(&self, t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let s = envelope(t - self.t0, self.ramp, None);
        (
            self.from.0 + (self.to.0 - self.from.0) * s,
            self.from.1 + (self.to.1 - self.from.1) * s,
        )
    }
}

#[derive(Clone, Debug)]
struct ContactModel {
    k: f64,
    n: f64,
    alpha: f64,
    /// `(a, radius a, b, radius b)`.
    pairs: Vec<(LinkPoint, f64, LinkPoint, f64)>,
}

/// Per-arm scratch of one force evaluation.
#[derive(Clone, Debug, Default)]
struct ArmForces {
    /// The wrench on each body (world frame) about its reference point: the end-effector
    /// origin for the last body, the body frame's origin for the others.
    body: Vec<Wrench<WorldFrame>>,
    /// Some wrench acts on a body before the last.
    inner_loaded: bool,
    loaded: bool,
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
    joint_profiles: Vec<JointProfile>,
    live: Vec<LiveWrench>,
    friction: FrictionModel,
    /// Every friction coefficient is zero.
    frictionless: bool,
    /// Torque ripple amplitude `A_j`, N·m (all zero: no ripple).
    ripple: Vec<f64>,
    /// Ripple periods per revolution `n`.
    ripple_n: f64,
    rippled: bool,
    arms: Vec<ArmForces>,
    tau: Vec<f64>,
    /// World-origin spatial force per body for [`model::aba_after_fk_bodies`].
    f_bodies: Vec<Vec<Vector6<f64>>>,
    /// Joint torque disturbances at the current evaluation, model order.
    disturbance: Vec<f64>,
    /// The configuration `data[i]`'s kinematics are for (valid if `fk_valid[i]`): the state
    /// after a step is both the last truth evaluation and the next step's first RK4 stage.
    fk_q: Vec<f64>,
    fk_valid: Vec<bool>,
    /// Arms with the same number of joints, evaluated two at a time ([`model::pair`]).
    pairs: Pairs,
    /// `data[i]`'s world poses are older than its pair's workspace ([`Engine::sync_poses`]).
    poses_stale: Vec<bool>,
}

impl Engine {
    /// Forward kinematics of arm `i` at `q` (global vector), unless `data[i]` already holds them.
    #[inline]
    fn ensure_fk(&mut self, i: usize, q: &[f64]) {
        let r = self.off[i]..self.off[i + 1];
        if self.fk_valid[i]
            && self.fk_q[r.clone()]
                .iter()
                .zip(&q[r.clone()])
                .all(|(a, b)| a.to_bits() == b.to_bits())
        {
            return;
        }
        match self.pairs.of[i] {
            Some(p) => {
                // Both arms of the pair at once (the other one's kinematics at q come free).
                let (pr, pd) = &mut self.pairs.pairs[p];
                let [a, b] = pr.arms;
                let (ra, rb) = (self.off[a]..self.off[a + 1], self.off[b]..self.off[b + 1]);
                pair::forward_kinematics_pair(pr, pd, [&q[ra.clone()], &q[rb.clone()]]);
                // The ABA reads the pair's own poses; `data` gets them when something asks.
                self.poses_stale[a] = true;
                self.poses_stale[b] = true;
                self.fk_q[ra.clone()].copy_from_slice(&q[ra]);
                self.fk_q[rb.clone()].copy_from_slice(&q[rb]);
                self.fk_valid[a] = true;
                self.fk_valid[b] = true;
            }
            None => {
                model::forward_kinematics(&self.model.chains[i], &mut self.data[i], &q[r.clone()]);
                self.fk_q[r.clone()].copy_from_slice(&q[r]);
                self.fk_valid[i] = true;
            }
        }
    }

    /// Arm `i`'s world poses from its pair's workspace into `data[i]`, if they are newer.
    #[inline]
    fn sync_poses(&mut self, i: usize) {
        if self.poses_stale[i] {
            if let Some(p) = self.pairs.of[i] {
                let (pr, pd) = &self.pairs.pairs[p];
                let lane = usize::from(pr.arms[1] == i);
                pair::write_poses(pr, pd, lane, &mut self.data[i]);
            }
            self.poses_stale[i] = false;
        }
    }

    /// What carries `p`, made current in `data` ([`Engine::sync_poses`]).
    #[inline]
    fn sync_point(&mut self, p: &LinkPoint) {
        if let Attach::Body { arm, .. } = p.attach {
            self.sync_poses(arm);
        }
    }

    /// Arm `i`'s wrenches as world-origin spatial forces per body into `f_bodies[i]` (the
    /// kinematics current).
    fn body_forces(&mut self, i: usize) {
        self.sync_poses(i);
        let data = &self.data[i];
        let last = self.model.chains[i].nv() - 1;
        for (b, (f, w)) in self.f_bodies[i]
            .iter_mut()
            .zip(&self.arms[i].body)
            .enumerate()
        {
            let reference = if b == last {
                data.o_m_tip.trans
            } else {
                data.o_m_i[b].trans
            };
            *f = stack(&(w.torque + reference.cross(&w.force)), &w.force);
        }
    }

    fn timings_mut(&mut self) -> impl Iterator<Item = &mut Timing> {
        self.profiles
            .iter_mut()
            .map(|p| &mut p.timing)
            .chain(self.joint_profiles.iter_mut().map(|p| &mut p.timing))
    }

    /// Forget the cached kinematics (after a model call that ran its own FK).
    fn invalidate_fk(&mut self) {
        self.fk_valid.fill(false);
        self.poses_stale.fill(false);
    }

    /// World pose of a link point (kinematics current).
    #[inline]
    fn place(&self, p: &LinkPoint) -> Pose {
        match p.attach {
            Attach::World => p.pose,
            Attach::Body { arm, .. } if p.is_tip => self.data[arm].o_m_tip,
            Attach::Body { arm, body } => self.data[arm].o_m_i[body].compose(&p.pose),
        }
    }

    /// World velocity of a link point at world position `x`.
    #[inline]
    fn point_velocity(&self, p: &LinkPoint, x: &Vector3<f64>, v: &[f64]) -> Vector3<f64> {
        match p.attach {
            Attach::World => Vector3::zeros(),
            Attach::Body { arm, body } => {
                let r = self.off[arm]..self.off[arm + 1];
                model::point_velocity_after_fk(&self.data[arm], body, x, &v[r])
            }
        }
    }

    /// Add a wrench (world frame, force `f` at world point `x`, couple `n`) to what `at` is on.
    #[inline]
    fn add_wrench(&mut self, at: &LinkPoint, x: &Vector3<f64>, f: &Vector3<f64>, n: &Vector3<f64>) {
        let Attach::Body { arm, body } = at.attach else {
            return;
        };
        let last = self.model.chains[arm].nv() - 1;
        let data = &self.data[arm];
        let a = &mut self.arms[arm];
        let w = &mut a.body[body];
        w.force += f;
        if at.is_tip {
            w.torque += n;
        } else {
            let reference = if body == last {
                data.o_m_tip.trans
            } else {
                data.o_m_i[body].trans
            };
            w.torque += n + (x - reference).cross(f);
        }
        a.loaded = true;
        a.inner_loaded |= body != last;
    }

    /// Contact and external wrenches on every body at `(t, q, v)`, into `self.arms`, and the
    /// joint disturbances into `self.disturbance`. Leaves every arm's kinematics at `q`.
    fn wrenches(&mut self, t: f64, q: &[f64], v: &[f64]) {
        for i in 0..self.arms.len() {
            self.ensure_fk(i, q);
            let a = &mut self.arms[i];
            // Only `add_wrench` writes `body`, and it sets `loaded`.
            if a.loaded {
                a.body.fill(Wrench::ZERO);
            }
            a.inner_loaded = false;
            a.loaded = false;
            a.contact_active = false;
            a.external_active = false;
            a.contact_force = 0.0;
            a.penetration = 0.0;
        }
        if let Some(c) = self.contact.take() {
            for i in 0..self.arms.len() {
                self.sync_poses(i);
            }
            for (pa, ra, pb, rb) in &c.pairs {
                let xa = self.place(pa).trans;
                let xb = self.place(pb).trans;
                let d = xb - xa;
                let dist = d.norm();
                let delta = ra + rb - dist;
                if delta <= 0.0 {
                    continue;
                }
                // Coincident centres leave the normal undefined: push along world x (a → b).
                let n = if dist > 1e-12 { d / dist } else { Vector3::x() };
                let delta_dot = if c.alpha > 0.0 {
                    let va = self.point_velocity(pa, &xa, v);
                    let vb = self.point_velocity(pb, &xb, v);
                    -n.dot(&(vb - va))
                } else {
                    0.0
                };
                let f = hunt_crossley(c.k, c.n, c.alpha, delta, delta_dot);
                for (p, x, sign) in [(pa, xa, -1.0), (pb, xb, 1.0)] {
                    self.add_wrench(p, &x, &(n * (sign * f)), &Vector3::zeros());
                    if let Attach::Body { arm, .. } = p.attach {
                        let s = &mut self.arms[arm];
                        s.contact_active = true;
                        s.contact_force += f;
                        s.penetration = s.penetration.max(delta);
                    }
                }
            }
            self.contact = Some(c);
        }
        for k in 0..self.profiles.len() {
            let p = &self.profiles[k];
            let s = p.timing.envelope(t);
            if s <= 0.0 {
                continue;
            }
            let at = p.at;
            self.sync_point(&at);
            let p = &self.profiles[k];
            let pose = self.place(&p.at);
            let (f, n) = match p.frame {
                ForceFrame::World => (p.force, p.torque),
                ForceFrame::Link => (pose.rot * p.force, pose.rot * p.torque),
            };
            let at = p.at;
            self.add_wrench(&at, &pose.trans, &(f * s), &(n * s));
            if let Attach::Body { arm, .. } = at.attach {
                self.arms[arm].external_active = true;
            }
        }
        for k in 0..self.live.len() {
            let l = &self.live[k];
            let (f, n) = l.value(t);
            if f == Vector3::zeros() && n == Vector3::zeros() {
                continue;
            }
            let at = l.at;
            self.sync_point(&at);
            let l = &self.live[k];
            let pose = self.place(&l.at);
            let (f, n) = match l.frame {
                ForceFrame::World => (f, n),
                ForceFrame::Link => (pose.rot * f, pose.rot * n),
            };
            let at = l.at;
            self.add_wrench(&at, &pose.trans, &f, &n);
            if let Attach::Body { arm, .. } = at.attach {
                self.arms[arm].external_active = true;
            }
        }
        if !self.joint_profiles.is_empty() {
            self.disturbance.fill(0.0);
            for p in &self.joint_profiles {
                self.disturbance[p.index] += p.torque * p.timing.envelope(t);
            }
        }
    }

    /// Torque ripple `A_j sin(n q)` of joint `j`, N·m.
    #[inline]
    fn ripple(&self, j: usize, q: f64) -> f64 {
        if self.rippled {
            self.ripple[j] * (self.ripple_n * q).sin()
        } else {
            0.0
        }
    }

    /// `q̈ = ABA(q, v, τ_a + τ_r(q) + τ_f(v) + τ_d(t), w_ext(t, q, v))` for every arm, into
    /// `out`; `act` is the actuators' output `τ_a` at `t`.
    fn accel(&mut self, t: f64, q: &[f64], v: &[f64], act: &[f64], out: &mut [f64]) {
        self.wrenches(t, q, v);
        if !self.rippled && self.frictionless {
            // Their terms are zeros, which change no sum (only a zero's sign).
            self.tau.copy_from_slice(act);
        } else {
            for j in 0..q.len() {
                self.tau[j] = act[j] + self.ripple(j, q[j]) + self.friction.torque(j, v[j]);
            }
        }
        if !self.joint_profiles.is_empty() {
            for (t, d) in self.tau.iter_mut().zip(&self.disturbance) {
                *t += d;
            }
        }
        // `wrenches` has placed every arm at q (and every pair's workspace with them).
        for p in 0..self.pairs.pairs.len() {
            let [a, b] = self.pairs.pairs[p].0.arms;
            for l in [a, b] {
                if self.arms[l].loaded {
                    self.body_forces(l);
                }
            }
            let (ra, rb) = (self.off[a]..self.off[a + 1], self.off[b]..self.off[b + 1]);
            let f = |l: usize| self.arms[l].loaded.then_some(&self.f_bodies[l][..]);
            let (fa, fb) = (f(a), f(b));
            let (lo, hi) = out.split_at_mut(rb.start);
            let (pr, pd) = &mut self.pairs.pairs[p];
            pair::aba_pair(
                pr,
                pd,
                [&v[ra.clone()], &v[rb.clone()]],
                [&self.tau[ra.clone()], &self.tau[rb]],
                [fa, fb],
                [&mut lo[ra], &mut hi[..pr.nv()]],
            );
        }
        for i in 0..self.model.chains.len() {
            if self.pairs.of[i].is_some() {
                continue;
            }
            let r = self.off[i]..self.off[i + 1];
            let chain = &self.model.chains[i];
            let a = &self.arms[i];
            let ddq = if a.inner_loaded {
                self.body_forces(i);
                let chain = &self.model.chains[i];
                model::aba_after_fk_bodies(
                    chain,
                    &mut self.data[i],
                    &v[r.clone()],
                    &self.tau[r.clone()],
                    &self.f_bodies[i],
                )
            } else {
                let w = a.loaded.then(|| a.body[chain.nv() - 1]);
                model::aba_after_fk(
                    chain,
                    &mut self.data[i],
                    &v[r.clone()],
                    &self.tau[r.clone()],
                    w.as_ref(),
                )
            };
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

/// White Gaussian encoder noise: a new independent draw per joint at every physics step.
struct WhiteGen {
    sigma: f64,
    seed: u64,
    rng: ChaCha8Rng,
    values: Vec<f64>,
}

impl WhiteGen {
    /// The noise seed's stream 1: independent of the held noise (stream 0).
    fn rng(seed: u64) -> ChaCha8Rng {
        let mut r = ChaCha8Rng::seed_from_u64(seed);
        r.set_stream(1);
        r
    }

    fn reset(&mut self) {
        self.rng = WhiteGen::rng(self.seed);
        self.values.fill(0.0);
    }

    /// Box–Muller: `√(−2 ln u₁) cos(2π u₂)`, `u₁ ∈ (0, 1]` so that the logarithm is finite.
    fn draw(&mut self) {
        if self.sigma == 0.0 {
            return;
        }
        for x in &mut self.values {
            let u1 = 1.0 - self.rng.random::<f64>();
            let u2: f64 = self.rng.random();
            *x = self.sigma * (-2.0 * u1.ln()).sqrt() * (std::f64::consts::TAU * u2).cos();
        }
    }
}

/// `Δ round(x / Δ)`, or `x` for `Δ = 0` (not quantized).
#[inline]
fn quantize(x: f64, delta: f64) -> f64 {
    if delta > 0.0 {
        (x / delta).round() * delta
    } else {
        x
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
    /// The actuators' output `τ_a` (the lag's state; equal to `cmd` where `T = 0`).
    act: Vec<f64>,
    /// Per joint, the weights `w` of `τ_a − τ_cmd` in the lag's exact solution over a step,
    /// `τ(s) = τ_cmd + (τ_a − τ_cmd) w` (all 0 where `T = 0`): at the mid and end stage times
    /// (`e^{−dt/2T}`, `e^{−dt/T}`), its mean over the step (`(T/dt)(1 − e^{−dt/T})`), and the
    /// first stage's ([`World::rk4`]).
    decay_half: Vec<f64>,
    decay_full: Vec<f64>,
    decay_mean: Vec<f64>,
    decay_first: Vec<f64>,
    /// Some joint has a lag (else `act == cmd` and the stages use `cmd`).
    lagged: bool,
    /// `τ_a` at the first, mid and end stages of a step.
    act_first: Vec<f64>,
    act_half: Vec<f64>,
    act_full: Vec<f64>,
    /// Encoder resolution `Δ` per joint (0: not quantized).
    resolution: Vec<f64>,
    white: WhiteGen,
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
    pub fn new(mut model: Model, params: SimParams) -> Result<World, SimError> {
        params.validate()?;
        for (name, q) in &params.locked_joints {
            model
                .set_locked(name, *q)
                .map_err(|e| ParamError::new(format!("sim.locked_joints.{name}"), e.to_string()))?;
        }
        let nv = model.nv();
        let arm_nv: Vec<usize> = model.chains.iter().map(|c| c.nv()).collect();
        let mut off = vec![0];
        for n in &arm_nv {
            off.push(off.last().copied().unwrap_or(0) + n);
        }
        let joint_names = model.joint_names();
        let q0 = initial_positions(&model, &params.initial_positions)?;
        let friction = params.friction.resolve("sim.friction", &arm_nv)?;
        let kinds: Vec<JointKind> = model
            .chains
            .iter()
            .flat_map(|c| c.joints.iter().map(|j| j.kind))
            .collect();
        let act = &params.actuator;
        let tc = act
            .time_constant_s
            .expand("sim.actuator.time_constant_s", &arm_nv)?;
        let decay = |s: f64| -> Vec<f64> {
            tc.iter()
                .map(|&t| if t > 0.0 { (-s / t).exp() } else { 0.0 })
                .collect()
        };
        let (decay_half, decay_full) = (decay(0.5 * params.dt), decay(params.dt));
        let h = params.dt;
        let decay_mean: Vec<f64> = tc
            .iter()
            .map(|&t| {
                if t > 0.0 {
                    -(-h / t).exp_m1() * t / h
                } else {
                    0.0
                }
            })
            .collect();
        let decay_first = (0..nv)
            .map(|j| 6.0 * decay_mean[j] - 4.0 * decay_half[j] - decay_full[j])
            .collect();
        let ripple = act
            .ripple
            .amplitude
            .expand("sim.actuator.ripple.amplitude", &arm_nv)?;
        if let Some(j) = (0..nv).find(|&j| ripple[j] != 0.0 && kinds[j] == JointKind::Prismatic) {
            return Err(ParamError::new(
                "sim.actuator.ripple.amplitude",
                format!(
                    "joint '{}' is prismatic: ripple is per revolution, give it 0",
                    joint_names[j]
                ),
            )
            .into());
        }
        let enc = &params.encoder;
        let mut resolution = vec![0.0; nv];
        for j in 0..nv {
            resolution[j] = match kinds[j] {
                JointKind::Revolute => enc
                    .counts_per_turn
                    .map_or(0.0, |c| std::f64::consts::TAU / c as f64),
                JointKind::Prismatic => match (enc.resolution_m, enc.counts_per_turn) {
                    (Some(r), _) => r,
                    (None, Some(_)) => {
                        return Err(ParamError::new(
                            "sim.encoder.counts_per_turn",
                            format!(
                                "joint '{}' is prismatic: give its resolution in \
                                 sim.encoder.resolution_m (m)",
                                joint_names[j]
                            ),
                        )
                        .into())
                    }
                    (None, None) => 0.0,
                },
            };
        }
        let point = |key: String, link: &str, offset: [f64; 3]| -> Result<LinkPoint, ParamError> {
            let (attach, pose) = model
                .link_placement(link)
                .ok_or_else(|| ParamError::new(key, format!("no link '{link}' in the model")))?;
            let is_tip = offset == [0.0; 3]
                && matches!(attach, Attach::Body { arm, .. } if model.chains[arm].tip_link == link);
            Ok(LinkPoint {
                attach,
                pose: pose.compose(&Pose::translation(Vector3::from(offset))),
                is_tip,
            })
        };
        let contact = if params.contact.enabled {
            let c = &params.contact;
            let mut pairs = Vec::with_capacity(c.pairs.len());
            for (i, pair) in c.pairs.iter().enumerate() {
                let k = format!("sim.contact.pairs[{i}]");
                let a = point(format!("{k}.a"), &pair.a, pair.offset_a)?;
                let b = point(format!("{k}.b"), &pair.b, pair.offset_b)?;
                if a.attach == b.attach {
                    return Err(ParamError::new(
                        k,
                        format!(
                            "'{}' and '{}' are carried by the same body: they cannot touch",
                            pair.a, pair.b
                        ),
                    )
                    .into());
                }
                pairs.push((a, pair.radius_a, b, pair.radius_b));
            }
            Some(ContactModel {
                k: c.stiffness,
                n: c.exponent,
                alpha: c.damping,
                pairs,
            })
        } else {
            None
        };
        let timing = |key: &str, start: &Start, ramp: f64, duration: Option<f64>| {
            let (trigger, t_start) = match start {
                Start::Time { time_s } => (Trigger::Time, Some(*time_s)),
                Start::Joint { joint, above_rad } => {
                    let Some(index) = joint_names.iter().position(|j| j == joint) else {
                        return Err(ParamError::new(
                            format!("{key}.start.joint"),
                            format!("no joint '{joint}' in the model's arms"),
                        ));
                    };
                    let trig = Trigger::Joint {
                        index,
                        q0: q0[index],
                        above: *above_rad,
                    };
                    (trig, None)
                }
            };
            Ok(Timing {
                trigger,
                t_start,
                t_start_initial: t_start,
                ramp,
                duration,
            })
        };
        let mut profiles = Vec::with_capacity(params.external.len());
        for (k, e) in params.external.iter().enumerate() {
            let key = format!("sim.external[{k}]");
            let at = point(format!("{key}.link"), &e.link, e.point)?;
            if at.attach == Attach::World {
                return Err(ParamError::new(
                    format!("{key}.link"),
                    format!(
                        "'{}' is fixed to the world: a wrench on it moves nothing",
                        e.link
                    ),
                )
                .into());
            }
            profiles.push(Profile {
                at,
                frame: e.frame,
                force: Vector3::from(e.force),
                torque: Vector3::from(e.torque),
                timing: timing(&key, &e.start, e.ramp_s, e.duration_s)?,
            });
        }
        let mut joint_profiles = Vec::with_capacity(params.joint_torques.len());
        for (k, e) in params.joint_torques.iter().enumerate() {
            let key = format!("sim.joint_torques[{k}]");
            let Some(index) = joint_names.iter().position(|j| *j == e.joint) else {
                return Err(ParamError::new(
                    format!("{key}.joint"),
                    format!("no joint '{}' in the model's arms", e.joint),
                )
                .into());
            };
            joint_profiles.push(JointProfile {
                index,
                torque: e.torque,
                timing: timing(&key, &e.start, e.ramp_s, e.duration_s)?,
            });
        }
        let effort = model
            .chains
            .iter()
            .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
            .collect();
        let n_arms = model.chains.len();
        let pairs = Pairs::new(&model.chains);
        let eng = Engine {
            data: model.new_data(),
            off,
            contact,
            profiles,
            joint_profiles,
            live: Vec::new(),
            frictionless: friction.is_zero(),
            friction,
            rippled: ripple.iter().any(|&a| a != 0.0),
            ripple,
            ripple_n: act.ripple.per_turn,
            arms: arm_nv
                .iter()
                .map(|&n| ArmForces {
                    body: vec![Wrench::ZERO; n],
                    ..ArmForces::default()
                })
                .collect(),
            tau: vec![0.0; nv],
            f_bodies: arm_nv.iter().map(|&n| vec![Vector6::zeros(); n]).collect(),
            disturbance: vec![0.0; nv],
            fk_q: vec![0.0; nv],
            fk_valid: vec![false; n_arms],
            poses_stale: vec![false; n_arms],
            pairs,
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
        let white = WhiteGen {
            sigma: params.encoder.white_noise_rad,
            seed: nz.seed,
            rng: WhiteGen::rng(nz.seed),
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
            act: zeros.clone(),
            lagged: decay_full.iter().any(|&d| d > 0.0),
            decay_half,
            decay_full,
            decay_mean,
            decay_first,
            act_first: zeros.clone(),
            act_half: zeros.clone(),
            act_full: zeros.clone(),
            resolution,
            white,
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

    /// Back to the initial positions at rest, `t = 0`, zero command and actuator output, the
    /// noise generators re-seeded, joint triggers un-latched and the world un-frozen.
    pub fn reset(&mut self) {
        self.q.copy_from_slice(&self.q0);
        self.v.fill(0.0);
        self.cmd.fill(0.0);
        self.act.fill(0.0);
        self.steps = 0;
        self.frozen = None;
        for t in self.eng.timings_mut() {
            t.t_start = t.t_start_initial;
        }
        // Live wrenches belong to the run, not to the parameters.
        self.eng.live.clear();
        self.noise.reset();
        self.white.reset();
        self.white.draw();
        self.settle();
    }

    /// Apply a wrench to `link` from now on, held until replaced (Gazebo's persistent
    /// apply-wrench): force (N) and torque (N·m) in the link's frame or the world's, at `point`
    /// (m, link frame), reached from the link's current live wrench over a raised-cosine ramp of
    /// `ramp_s`. A zero wrench releases it. Refused (nothing changed) for a link that no arm
    /// carries, a non-finite value or a negative ramp.
    pub fn set_link_wrench(
        &mut self,
        link: &str,
        frame: ForceFrame,
        point: [f64; 3],
        force: [f64; 3],
        torque: [f64; 3],
        ramp_s: f64,
    ) -> Result<(), SimError> {
        let key = format!("apply_wrench.{link}");
        if !point
            .iter()
            .chain(&force)
            .chain(&torque)
            .all(|x| x.is_finite())
        {
            return Err(ParamError::new(key, "point, force and torque must be finite").into());
        }
        if !(ramp_s.is_finite() && ramp_s >= 0.0) {
            return Err(
                ParamError::new(key, format!("ramp must be non-negative, got {ramp_s}")).into(),
            );
        }
        let (attach, pose) = self.eng.model.link_placement(link).ok_or_else(|| {
            ParamError::new(key.clone(), format!("no link '{link}' in the model"))
        })?;
        if attach == Attach::World {
            return Err(ParamError::new(
                key,
                format!("'{link}' is fixed to the world: a wrench on it moves nothing"),
            )
            .into());
        }
        let at = LinkPoint {
            attach,
            pose: pose.compose(&Pose::translation(Vector3::from(point))),
            is_tip: false,
        };
        let t = self.time();
        let to = (Vector3::from(force), Vector3::from(torque));
        match self.eng.live.iter_mut().find(|l| l.link == link) {
            Some(l) => {
                // From where it is now, in the new frame's terms if the frame changes.
                l.from = if l.frame == frame {
                    l.value(t)
                } else {
                    (Vector3::zeros(), Vector3::zeros())
                };
                l.to = to;
                l.at = at;
                l.frame = frame;
                l.t0 = t;
                l.ramp = ramp_s;
            }
            None => self.eng.live.push(LiveWrench {
                link: link.to_string(),
                at,
                frame,
                from: (Vector3::zeros(), Vector3::zeros()),
                to,
                t0: t,
                ramp: ramp_s,
            }),
        }
        self.settle_truth();
        Ok(())
    }

    /// Release every live wrench over `ramp_s`.
    pub fn clear_link_wrenches(&mut self, ramp_s: f64) {
        let t = self.time();
        for l in &mut self.eng.live {
            l.from = l.value(t);
            l.to = (Vector3::zeros(), Vector3::zeros());
            l.t0 = t;
            l.ramp = ramp_s.max(0.0);
        }
    }

    fn settle_truth(&mut self) {
        let t = self.time();
        self.update_truth(t);
    }

    /// Set the command, N·m, for every joint of every arm in model order. Rejects a wrong length
    /// or a non-finite value (keeping the previous command); clamps at the URDF effort limits
    /// when `effort_saturation` is on. Held until the next call. An ideal actuator applies it
    /// at once; a lagged one's output moves towards it from the next step on.
    pub fn set_command(&mut self, tau: &[f64]) -> Result<(), SimError> {
        self.check_vector("command", tau)?;
        let sat = self.params.effort_saturation;
        for ((c, t), lim) in self.cmd.iter_mut().zip(tau).zip(&self.effort) {
            *c = if sat { t.clamp(-lim, *lim) } else { *t };
        }
        for ((a, c), d) in self.act.iter_mut().zip(&self.cmd).zip(&self.decay_full) {
            if *d == 0.0 {
                *a = *c;
            }
        }
        self.applied_truth();
        Ok(())
    }

    /// `applied_effort = τ_a + τ_r(q)` at the current state.
    fn applied_truth(&mut self) {
        for (j, e) in self.truth.applied_effort.iter_mut().enumerate() {
            *e = self.act[j] + self.eng.ripple(j, self.q[j]);
        }
    }

    /// Put the world in state `(q, v)` at the current time (for tests and tools); the noise is
    /// not re-drawn, the actuators' output is kept (it is not part of `(q, v)`) and joint
    /// triggers are checked as after a step.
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
        if self.lagged {
            // Exact over the step with the command held (also where T < dt).
            for ((a, c), d) in self.act.iter_mut().zip(&self.cmd).zip(&self.decay_full) {
                *a = c + (*a - c) * d;
            }
        }
        self.steps += 1;
        self.white.draw();
        self.settle();
        Ok(())
    }

    /// Classical RK4 on `x = (q, v)`, `ẋ = (v, q̈(t, q, v))`:
    /// `x' = x + h/6 (k₁ + 2k₂ + 2k₃ + k₄)`.
    fn rk4(&mut self, t: f64, h: f64) {
        let n = self.q.len();
        let hh = 0.5 * h;
        // The lag's exact output at the stage times, the command held: τ_c + (τ_a − τ_c) e^{−s/T},
        // except at the first stage, whose value makes RK4's weights (1/6, 4/6, 1/6) give the
        // step's exact impulse `∫ τ_a ds`: `6 mean − 4 mid − end`. For T ≳ dt that differs from
        // the sample at t by O((dt/T)⁴) (4th order kept); for T ≪ dt it tends to τ_c, where the
        // sample τ_a(t) would miss a sixth of the step's torque on every command change.
        let (a0, ah, af) = if self.lagged {
            for j in 0..n {
                let (c, e) = (self.cmd[j], self.act[j] - self.cmd[j]);
                self.act_first[j] = c + e * self.decay_first[j];
                self.act_half[j] = c + e * self.decay_half[j];
                self.act_full[j] = c + e * self.decay_full[j];
            }
            (&self.act_first, &self.act_half, &self.act_full)
        } else {
            (&self.cmd, &self.cmd, &self.cmd)
        };
        // Each stage's combination over slices of exactly n, so that it carries no bounds checks.
        let (q, v) = (&self.q[..n], &self.v[..n]);
        let (qs, vs, acc) = (&mut self.qs[..n], &mut self.vs[..n], &mut self.acc[..n]);
        let (sum_q, sum_v) = (&mut self.sum_q[..n], &mut self.sum_v[..n]);
        self.eng.accel(t, q, v, a0, acc);
        for i in 0..n {
            sum_q[i] = v[i];
            sum_v[i] = acc[i];
            qs[i] = q[i] + hh * v[i];
            vs[i] = v[i] + hh * acc[i];
        }
        self.eng.accel(t + hh, qs, vs, ah, acc);
        for i in 0..n {
            sum_q[i] += 2.0 * vs[i];
            sum_v[i] += 2.0 * acc[i];
            qs[i] = q[i] + hh * vs[i];
            vs[i] = v[i] + hh * acc[i];
        }
        self.eng.accel(t + hh, qs, vs, ah, acc);
        for i in 0..n {
            sum_q[i] += 2.0 * vs[i];
            sum_v[i] += 2.0 * acc[i];
            qs[i] = q[i] + h * vs[i];
            vs[i] = v[i] + h * acc[i];
        }
        self.eng.accel(t + h, qs, vs, af, acc);
        let h6 = h / 6.0;
        let (q_new, v_new) = (&mut self.q_new[..n], &mut self.v_new[..n]);
        for i in 0..n {
            sum_q[i] += vs[i];
            sum_v[i] += acc[i];
            q_new[i] = q[i] + h6 * sum_q[i];
            v_new[i] = v[i] + h6 * sum_v[i];
        }
    }

    /// Semi-implicit Euler: `v' = v + h q̈(t, q, v)`, `q' = q + h v'` (a lagged actuator's
    /// output taken as its exact mean over the step, so that the step's impulse is right for
    /// any time constant).
    fn semi_implicit(&mut self, t: f64, h: f64) {
        let a0 = if self.lagged {
            for j in 0..self.q.len() {
                let c = self.cmd[j];
                self.act_first[j] = c + (self.act[j] - c) * self.decay_mean[j];
            }
            &self.act_first
        } else {
            &self.cmd
        };
        self.eng.accel(t, &self.q, &self.v, a0, &mut self.acc);
        for i in 0..self.q.len() {
            self.v_new[i] = self.v[i] + h * self.acc[i];
            self.q_new[i] = self.q[i] + h * self.v_new[i];
        }
    }

    /// Bookkeeping at an accepted state: latch joint triggers, then ground truth and noise.
    fn settle(&mut self) {
        let t = self.time();
        let q = &self.q;
        for p in self.eng.timings_mut() {
            if let (Trigger::Joint { index, q0, above }, None) = (p.trigger, p.t_start) {
                if q[index] - q0 > above {
                    p.t_start = Some(t);
                }
            }
        }
        self.update_truth(t);
        self.noise.update(t);
        // q_meas = Q(q + w) + n_held (the encoder counts the jittered position; the paper's
        // held noise is on the reading).
        for j in 0..self.q.len() {
            self.measured[j] = quantize(self.q[j] + self.white.values[j], self.resolution[j])
                + self.noise.values[j];
        }
    }

    fn update_truth(&mut self, t: f64) {
        let eng = &mut self.eng;
        eng.wrenches(t, &self.q, &self.v);
        // The loaded arms' poses are current (their wrenches were placed); the others' are
        // not read below.
        let truth = &mut self.truth;
        truth.time = t;
        for j in 0..self.q.len() {
            truth.applied_effort[j] = self.act[j] + eng.ripple(j, self.q[j]);
            truth.friction_torque[j] = eng.friction.torque(j, self.v[j]);
        }
        for (i, chain) in eng.model.chains.iter().enumerate() {
            let r = eng.off[i]..eng.off[i + 1];
            let f = &eng.arms[i];
            let last = chain.nv() - 1;
            let hand = f.body[last];
            let out = &mut truth.arms[i];
            // `wrenches` left the kinematics at self.q.
            *out = ArmTruth {
                wrench_ee: Wrench::ZERO,
                wrench_world: hand,
                contact_active: f.contact_active,
                external_active: f.external_active,
                contact_force_n: f.contact_force,
                penetration_m: f.penetration,
            };
            let tau = &mut truth.external_torque[r.clone()];
            debug_assert!(
                !(f.loaded && eng.poses_stale[i]),
                "arm {i}: poses not synced"
            );
            if !f.loaded {
                tau.fill(0.0);
            } else {
                let data = &mut eng.data[i];
                let jac = model::jacobian_after_fk(chain, data);
                for (c, tc) in tau.iter_mut().enumerate() {
                    let col = jac.column(c);
                    *tc = (0..3)
                        .map(|k| col[k] * hand.force[k] + col[k + 3] * hand.torque[k])
                        .sum();
                }
                if f.inner_loaded {
                    // τⱼ += Sⱼᵀ Σ_{j ≤ k < last} f_k (world-origin forces), summed from the tip.
                    let mut sum = Vector6::zeros();
                    for k in (0..last).rev() {
                        let w = &f.body[k];
                        let x = data.o_m_i[k].trans;
                        sum += stack(&(w.torque + x.cross(&w.force)), &w.force);
                        tau[k] += data.o_m_i[k].act_motion(&data.s[k]).dot(&sum);
                    }
                }
                out.wrench_ee = hand.in_link(&data.o_m_tip.rot);
            }
            if !eng.joint_profiles.is_empty() {
                for (tj, d) in tau.iter_mut().zip(&eng.disturbance[r]) {
                    *tj += d;
                }
            }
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

    /// What the encoders report: the true positions through the encoder model (white noise,
    /// quantization: [`crate::sim::Encoder`]) plus the held noise.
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

    /// The actuators' output `τ_a` before ripple, N·m (the held command where the actuator is
    /// ideal).
    pub fn actuator_torque(&self) -> &[f64] {
        &self.act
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

/// Initial positions: 0 clamped into each joint's limits, then `given` (an arm name → one value
/// per joint, or a joint name → one value).
pub fn initial_positions(
    model: &Model,
    given: &std::collections::BTreeMap<String, PerJoint>,
) -> Result<Vec<f64>, ParamError> {
    let mut q0: Vec<f64> = model
        .chains
        .iter()
        .flat_map(|c| {
            c.joints
                .iter()
                .map(|j| 0.0f64.clamp(j.limits.lower, j.limits.upper))
        })
        .collect();
    let names = model.joint_names();
    let mut off = 0;
    let offsets: Vec<usize> = model
        .chains
        .iter()
        .map(|c| {
            let o = off;
            off += c.nv();
            o
        })
        .collect();
    for (name, value) in given {
        let key = format!("sim.initial_positions.{name}");
        if let Some(a) = model.chain_index(name) {
            let n = model.chains[a].nv();
            let v = value.values();
            if v.len() != n {
                return Err(ParamError::new(
                    key,
                    format!("arm '{name}' has {n} joints, got {} values", v.len()),
                ));
            }
            q0[offsets[a]..offsets[a] + n].copy_from_slice(v);
        } else if let Some(j) = names.iter().position(|j| j == name) {
            match value {
                PerJoint::Scalar(x) => q0[j] = *x,
                PerJoint::List(_) => {
                    return Err(ParamError::new(key, "a joint takes one value, not a list"))
                }
            }
        } else {
            return Err(ParamError::new(
                key,
                format!(
                    "no arm or joint '{name}' in the model (arms: {})",
                    model
                        .chains
                        .iter()
                        .map(|c| c.name.as_str())
                        .collect::<Vec<_>>()
                        .join(", ")
                ),
            ));
        }
    }
    Ok(q0)
}
