//! Contact and collision detection from the estimate, as collaborative arms do it: two levels
//! (contact, collision) per arm, each raised when a channel of the estimate exceeds its
//! threshold for a minimum duration and released, with hysteresis, when every channel has
//! stayed below `release_ratio` × its threshold for a minimum duration; and an optional
//! reaction on collision (hold position, or zero effort) that latches until cleared.
//!
//! The channels of an arm, each with its own threshold (0: unused):
//! - its joints: `|τ̂_ext_j| > τ_thr_j` (N·m, or N for a prismatic joint);
//! - the six axes of its wrench **in the base frame** (`ControlOutput::wrench_base`: the URDF's
//!   root link, at and about the end-effector origin, what Franka calls `O_F_ext_hat_K`):
//!   `|F_x|, |F_y|, |F_z|` (N) and `|N_x|, |N_y|, |N_z|` (N·m). The base frame is fixed, so an
//!   axis threshold means the same direction (e.g. vertical) whatever the hand's orientation.
//!
//! The largest exceedance of a cycle is the channel with the largest `|x| / x_thr`. A level is
//! evaluated only while the estimate is valid (`estimate_valid`): while it is not, the level
//! keeps its state and no pending raise or release runs on. Time comes in as the measurement's
//! stamp; nothing allocates per cycle or panics.

use crate::control::{ControlOutput, Controller, Mode};
use crate::model::{Model, WorldFrame, Wrench};
use crate::params::{check_non_negative, check_range, ParamError, PerJoint, Validate};
use crate::reference::{Trajectory, TrajectoryError, TrajectoryPoint};
use serde::Deserialize;
use std::collections::BTreeMap;
use std::fmt;

/// Longest minimum duration accepted (s).
pub const MAX_DURATION_S: f64 = 10.0;

/// Durations are compared with this slack (s), below a stamp's nanosecond: stamps that differ by
/// exactly a duration (1 kHz stamps as `k · 1e-3`) count as that long despite rounding.
const STAMP_TOLERANCE_S: f64 = 1e-10;

/// What the controller does when a collision is raised (latched until cleared).
#[derive(Clone, Copy, Debug, Default, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum Reaction {
    /// Report only.
    #[default]
    None,
    /// Hold every joint where the estimate has it (θ̂) on the detecting cycle: a setpoint.
    Hold,
    /// Command zero effort on every joint.
    ZeroEffort,
}

impl Reaction {
    pub fn as_str(&self) -> &'static str {
        match self {
            Reaction::None => "none",
            Reaction::Hold => "hold",
            Reaction::ZeroEffort => "zero_effort",
        }
    }
}

impl std::str::FromStr for Reaction {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "none" => Ok(Reaction::None),
            "hold" => Ok(Reaction::Hold),
            "zero_effort" => Ok(Reaction::ZeroEffort),
            _ => Err(format!("'{s}' is not none, hold or zero_effort")),
        }
    }
}

/// Joint thresholds: one for every joint, a list (every joint of the model, or one arm's
/// applied to every arm: [`PerJoint`]), or by joint name (joints not named: unused).
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(untagged)]
pub enum JointThresholds {
    Scalar(f64),
    List(Vec<f64>),
    ByName(BTreeMap<String, f64>),
}

/// Thresholds on the base-frame wrench's axes; 0 (or absent): the axis is unused.
#[derive(Clone, Copy, Debug, Default, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct AxisThresholds {
    /// Force (N).
    pub fx: f64,
    pub fy: f64,
    pub fz: f64,
    /// Torque (N·m).
    pub nx: f64,
    pub ny: f64,
    pub nz: f64,
}

impl AxisThresholds {
    /// `[fx, fy, fz, nx, ny, nz]`, the order of [`Axis`].
    pub fn as_array(&self) -> [f64; 6] {
        [self.fx, self.fy, self.fz, self.nx, self.ny, self.nz]
    }
}

/// One level's thresholds, hysteresis and minimum durations.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LevelParams {
    /// `|τ̂_ext_j|` thresholds (N·m or N), each > 0; absent: no joint channel.
    pub joint_torque: Option<JointThresholds>,
    /// Base-frame wrench thresholds.
    pub wrench: AxisThresholds,
    /// Released when every channel is below `release_ratio` × its threshold, in (0, 1].
    pub release_ratio: f64,
    /// A channel above its threshold for this long (s, stamps) raises the level; 0: at once.
    pub raise_s: f64,
    /// Every channel below the release level for this long (s) releases it.
    pub release_s: f64,
}

impl Default for LevelParams {
    fn default() -> Self {
        LevelParams {
            joint_torque: None,
            wrench: AxisThresholds::default(),
            release_ratio: 0.5,
            raise_s: 0.0,
            release_s: 0.0,
        }
    }
}

/// The `detection:` section of the control parameter file. A missing key takes its
/// [`Default`] (the values of `params/control.yaml`); an unknown key is an error.
#[derive(Clone, Debug, PartialEq, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DetectionParams {
    /// The reaction on a raised collision.
    pub reaction: Reaction,
    pub contact: LevelParams,
    pub collision: LevelParams,
}

impl Default for DetectionParams {
    /// `params/control.yaml`'s section (docs/detection.md: how these were chosen).
    fn default() -> Self {
        DetectionParams {
            reaction: Reaction::None,
            contact: LevelParams {
                joint_torque: Some(JointThresholds::Scalar(0.05)),
                wrench: AxisThresholds::default(),
                release_ratio: 0.5,
                raise_s: 0.08,
                release_s: 0.03,
            },
            collision: LevelParams {
                joint_torque: Some(JointThresholds::Scalar(0.1)),
                wrench: AxisThresholds::default(),
                release_ratio: 0.5,
                raise_s: 0.06,
                release_s: 0.03,
            },
        }
    }
}

impl Validate for LevelParams {
    /// The checks that need no model (names and lengths: [`DetectionParams::validate`]).
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError> {
        let positive = |key: String, x: f64| {
            if x.is_finite() && x > 0.0 {
                Ok(())
            } else {
                Err(ParamError::new(key, format!("must be positive, got {x}")))
            }
        };
        let jt = format!("{prefix}.joint_torque");
        match &self.joint_torque {
            None => {}
            Some(JointThresholds::Scalar(x)) => positive(jt, *x)?,
            Some(JointThresholds::List(v)) => {
                if v.is_empty() {
                    return Err(ParamError::new(jt, "is an empty list"));
                }
                for (i, x) in v.iter().enumerate() {
                    positive(format!("{jt}[{i}]"), *x)?;
                }
            }
            Some(JointThresholds::ByName(m)) => {
                for (name, x) in m {
                    positive(format!("{jt}.{name}"), *x)?;
                }
            }
        }
        for (axis, x) in Axis::ALL.iter().zip(self.wrench.as_array()) {
            check_non_negative(&format!("{prefix}.wrench.{}", axis.as_str()), x)?;
        }
        let rr = format!("{prefix}.release_ratio");
        if !(self.release_ratio.is_finite()
            && self.release_ratio > 0.0
            && self.release_ratio <= 1.0)
        {
            return Err(ParamError::new(
                rr,
                format!("must be in (0, 1], got {}", self.release_ratio),
            ));
        }
        for (k, x) in [("raise_s", self.raise_s), ("release_s", self.release_s)] {
            check_range(&format!("{prefix}.{k}"), x, 0.0, MAX_DURATION_S)?;
        }
        Ok(())
    }
}

impl Validate for DetectionParams {
    fn validate_at(&self, prefix: &str) -> Result<(), ParamError> {
        self.contact.validate_at(&format!("{prefix}.contact"))?;
        self.collision.validate_at(&format!("{prefix}.collision"))
    }
}

impl DetectionParams {
    /// All checks, including joint names and list lengths against the model.
    pub fn validate(&self, model: &Model) -> Result<(), ParamError> {
        self.validate_at("detection")?;
        for (level, p) in [
            (Level::Contact, &self.contact),
            (Level::Collision, &self.collision),
        ] {
            joint_thresholds(model, p, &format!("detection.{}", level.as_str()))?;
        }
        Ok(())
    }
}

/// One threshold per joint of the model, in model order (0: unused).
fn joint_thresholds(model: &Model, p: &LevelParams, prefix: &str) -> Result<Vec<f64>, ParamError> {
    let names = model.joint_names();
    let arm_nv: Vec<usize> = model.chains.iter().map(|c| c.nv()).collect();
    let key = format!("{prefix}.joint_torque");
    match &p.joint_torque {
        None => Ok(vec![0.0; names.len()]),
        Some(JointThresholds::Scalar(x)) => PerJoint::Scalar(*x).expand(&key, &arm_nv),
        Some(JointThresholds::List(v)) => PerJoint::List(v.clone()).expand(&key, &arm_nv),
        Some(JointThresholds::ByName(m)) => {
            let mut out = vec![0.0; names.len()];
            for (name, x) in m {
                let i = names.iter().position(|n| n == name).ok_or_else(|| {
                    ParamError::new(format!("{key}.{name}"), "is not a joint of the model")
                })?;
                out[i] = *x;
            }
            Ok(out)
        }
    }
}

/// The two levels.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
pub enum Level {
    Contact,
    Collision,
}

impl Level {
    pub const ALL: [Level; 2] = [Level::Contact, Level::Collision];

    pub fn as_str(&self) -> &'static str {
        match self {
            Level::Contact => "contact",
            Level::Collision => "collision",
        }
    }
}

/// An axis of the base-frame wrench.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Axis {
    Fx,
    Fy,
    Fz,
    Nx,
    Ny,
    Nz,
}

impl Axis {
    pub const ALL: [Axis; 6] = [Axis::Fx, Axis::Fy, Axis::Fz, Axis::Nx, Axis::Ny, Axis::Nz];

    pub fn as_str(&self) -> &'static str {
        match self {
            Axis::Fx => "fx",
            Axis::Fy => "fy",
            Axis::Fz => "fz",
            Axis::Nx => "nx",
            Axis::Ny => "ny",
            Axis::Nz => "nz",
        }
    }

    fn unit(&self) -> &'static str {
        match self {
            Axis::Fx | Axis::Fy | Axis::Fz => "N",
            _ => "N·m",
        }
    }
}

/// Which channel of an arm.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Channel {
    /// A joint, by its index in the model's joint order.
    Joint(usize),
    /// An axis of the base-frame wrench.
    Axis(Axis),
}

/// A channel's value against its threshold.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exceedance {
    pub channel: Channel,
    /// The signed estimate (N·m, N).
    pub value: f64,
    pub threshold: f64,
}

impl Exceedance {
    /// `|value| / threshold`.
    pub fn ratio(&self) -> f64 {
        self.value.abs() / self.threshold
    }
}

/// Raised or released.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EventKind {
    Raised,
    Released,
}

/// A level of an arm changed at `t` (the measurement's stamp). `peak`: raised, the largest
/// exceedance of the raising cycle; released, the largest of the whole episode.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Event {
    pub t: f64,
    pub arm: usize,
    pub level: Level,
    pub kind: EventKind,
    pub peak: Exceedance,
    /// When the level was raised (the same as `t` for a raise).
    pub raised_at: f64,
}

/// One level of one arm.
#[derive(Clone, Debug)]
struct LevelState {
    /// Per joint of the arm, then per axis; 0: unused.
    joint_thr: Vec<f64>,
    axis_thr: [f64; 6],
    release_ratio: f64,
    raise_s: f64,
    release_s: f64,
    active: bool,
    /// Since when the condition for the pending change (raise or release) has held.
    since: Option<f64>,
    raised_at: f64,
    peak: Option<Exceedance>,
}

impl LevelState {
    fn new(p: &LevelParams, joint_thr: Vec<f64>) -> LevelState {
        LevelState {
            joint_thr,
            axis_thr: p.wrench.as_array(),
            release_ratio: p.release_ratio,
            raise_s: p.raise_s,
            release_s: p.release_s,
            active: false,
            since: None,
            raised_at: 0.0,
            peak: None,
        }
    }

    fn reset(&mut self) {
        self.active = false;
        self.since = None;
        self.peak = None;
    }

    /// The channel with the largest `|x| / x_thr`; none if no channel is used.
    fn largest(&self, offset: usize, tau: &[f64], w: &Wrench<WorldFrame>) -> Option<Exceedance> {
        let mut best: Option<Exceedance> = None;
        let mut consider = |e: Exceedance| {
            if best.is_none_or(|b| e.ratio() > b.ratio()) {
                best = Some(e);
            }
        };
        for (i, (&x, &thr)) in tau.iter().zip(&self.joint_thr).enumerate() {
            if thr > 0.0 {
                consider(Exceedance {
                    channel: Channel::Joint(offset + i),
                    value: x,
                    threshold: thr,
                });
            }
        }
        let axes = [
            w.force.x, w.force.y, w.force.z, w.torque.x, w.torque.y, w.torque.z,
        ];
        for ((axis, &x), &thr) in Axis::ALL.iter().zip(&axes).zip(&self.axis_thr) {
            if thr > 0.0 {
                consider(Exceedance {
                    channel: Channel::Axis(*axis),
                    value: x,
                    threshold: thr,
                });
            }
        }
        best
    }

    /// One valid cycle at `t`; the event if the level changed.
    fn update(
        &mut self,
        t: f64,
        offset: usize,
        tau: &[f64],
        w: &Wrench<WorldFrame>,
    ) -> Option<(EventKind, Exceedance)> {
        let e = self.largest(offset, tau, w)?;
        // A non-finite value counts as neither above nor below: nothing pending runs on.
        let r = e.ratio();
        if !r.is_finite() {
            self.since = None;
            return None;
        }
        // Stamps going back (a restarted source the caller did not reset for): start over.
        if self.since.is_some_and(|s| t < s) {
            self.since = None;
        }
        if !self.active {
            if r <= 1.0 {
                self.since = None;
                return None;
            }
            let since = *self.since.get_or_insert(t);
            if t - since >= self.raise_s - STAMP_TOLERANCE_S {
                self.active = true;
                self.since = None;
                self.raised_at = t;
                self.peak = Some(e);
                return Some((EventKind::Raised, e));
            }
            return None;
        }
        if self.peak.is_none_or(|p| r > p.ratio()) {
            self.peak = Some(e);
        }
        if r >= self.release_ratio {
            self.since = None;
            return None;
        }
        let since = *self.since.get_or_insert(t);
        if t - since >= self.release_s - STAMP_TOLERANCE_S {
            self.active = false;
            self.since = None;
            return Some((EventKind::Released, self.peak.take().unwrap_or(e)));
        }
        None
    }
}

/// The two levels of one arm.
#[derive(Clone, Debug)]
struct ArmDetector {
    offset: usize,
    nv: usize,
    levels: [LevelState; 2],
}

/// Why `~/clear_collision` was refused.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ClearRefusal {
    #[error("no collision reaction is latched")]
    NotLatched,
    #[error("the collision is still detected on arm '{0}'")]
    StillDetected(String),
}

/// A latched reaction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Latch {
    pub reaction: Reaction,
    /// The arm whose collision latched it, and when (s, stamps).
    pub arm: usize,
    pub t: f64,
}

/// Detection on every arm of a model, and the reaction on collision: what the controller node
/// (and the offline loop) run after each control cycle.
///
/// Per cycle: [`Detection::update`] with the cycle's output (events for the log), then
/// [`Detection::effort`] on the command to send, then [`Detection::apply`] on the controller
/// (the hold setpoint from the next cycle on, and the zero command made known to the
/// observers). The reaction latches until [`Detection::clear`] (refused while a collision is
/// still detected) or [`Detection::reset`].
pub struct Detection {
    arms: Vec<ArmDetector>,
    arm_names: Vec<String>,
    joint_names: Vec<String>,
    lower: Vec<f64>,
    upper: Vec<f64>,
    reaction: Reaction,
    /// Observe mode: nothing is commanded, no reaction.
    observing: bool,
    latched: Option<Latch>,
    /// A hold setpoint is to be sent to the controller (latched, or resumed after a restart).
    hold_pending: bool,
    /// Where to hold: θ̂ on the detecting cycle, model order.
    hold_q: Vec<f64>,
    zero: Vec<f64>,
    events: Vec<Event>,
}

impl Detection {
    pub fn new(
        model: &Model,
        params: &DetectionParams,
        mode: Mode,
    ) -> Result<Detection, ParamError> {
        params.validate(model)?;
        let contact = joint_thresholds(model, &params.contact, "detection.contact")?;
        let collision = joint_thresholds(model, &params.collision, "detection.collision")?;
        let mut arms = Vec::with_capacity(model.chains.len());
        let mut offset = 0;
        for c in &model.chains {
            let nv = c.nv();
            let r = offset..offset + nv;
            arms.push(ArmDetector {
                offset,
                nv,
                levels: [
                    LevelState::new(&params.contact, contact[r.clone()].to_vec()),
                    LevelState::new(&params.collision, collision[r].to_vec()),
                ],
            });
            offset += nv;
        }
        let joints: Vec<_> = model.chains.iter().flat_map(|c| c.joints.iter()).collect();
        Ok(Detection {
            events: Vec::with_capacity(2 * arms.len()),
            arms,
            arm_names: model.chains.iter().map(|c| c.name.clone()).collect(),
            joint_names: model.joint_names(),
            lower: joints.iter().map(|j| j.limits.lower).collect(),
            upper: joints.iter().map(|j| j.limits.upper).collect(),
            reaction: params.reaction,
            observing: mode == Mode::Observe,
            latched: None,
            hold_pending: false,
            hold_q: vec![0.0; offset],
            zero: vec![0.0; offset],
        })
    }

    /// The reaction a collision triggers from now on (a latched one stays as it is).
    pub fn set_reaction(&mut self, r: Reaction) {
        self.reaction = r;
    }

    pub fn reaction(&self) -> Reaction {
        self.reaction
    }

    /// Whether `level` is raised on arm `arm` (false for an unknown arm).
    pub fn is_raised(&self, arm: usize, level: Level) -> bool {
        self.arms
            .get(arm)
            .is_some_and(|a| a.levels[level as usize].active)
    }

    pub fn n_arms(&self) -> usize {
        self.arms.len()
    }

    pub fn latched(&self) -> Option<Latch> {
        self.latched
    }

    /// The events of the last [`Detection::update`].
    pub fn events(&self) -> &[Event] {
        &self.events
    }

    /// Evaluate one control cycle; the levels that changed (at most one event per level and
    /// arm). A raised collision latches the reaction (not in observe mode).
    pub fn update(&mut self, out: &ControlOutput) -> &[Event] {
        self.events.clear();
        if !out.estimate_valid {
            for a in &mut self.arms {
                for l in &mut a.levels {
                    l.since = None;
                }
            }
            return &self.events;
        }
        let t = out.t;
        for (i, a) in self.arms.iter_mut().enumerate() {
            let (Some(tau), Some(w)) = (
                out.tau_ext.get(a.offset..a.offset + a.nv),
                out.wrench_base.get(i),
            ) else {
                continue;
            };
            for (level, l) in Level::ALL.iter().zip(a.levels.iter_mut()) {
                if let Some((kind, peak)) = l.update(t, a.offset, tau, w) {
                    self.events.push(Event {
                        t,
                        arm: i,
                        level: *level,
                        kind,
                        peak,
                        raised_at: l.raised_at,
                    });
                }
            }
        }
        let collided = self
            .events
            .iter()
            .find(|e| e.level == Level::Collision && e.kind == EventKind::Raised)
            .map(|e| e.arm);
        if let Some(arm) = collided {
            if self.latched.is_none() && self.reaction != Reaction::None && !self.observing {
                self.latched = Some(Latch {
                    reaction: self.reaction,
                    arm,
                    t,
                });
                if self.reaction == Reaction::Hold {
                    self.set_hold_here(&out.q_hat);
                }
            }
        }
        &self.events
    }

    fn set_hold_here(&mut self, q_hat: &[f64]) {
        for (i, (h, q)) in self.hold_q.iter_mut().zip(q_hat).enumerate() {
            // Within the limits: the setpoint must be one the controller accepts.
            *h = if q.is_finite() {
                q.clamp(self.lower[i], self.upper[i])
            } else {
                *h
            };
        }
        self.hold_pending = true;
    }

    /// The command to send: zero while a zero-effort reaction is latched, else `effort`.
    pub fn effort<'a>(&'a self, effort: &'a [f64]) -> &'a [f64] {
        match self.latched {
            Some(l) if l.reaction == Reaction::ZeroEffort => {
                &self.zero[..effort.len().min(self.zero.len())]
            }
            _ => effort,
        }
    }

    /// Make the controller follow the reaction: the hold setpoint when one is pending (from
    /// the controller's next cycle on; it allocates once, on the event), and with zero effort
    /// latched, the zero command as the torque the plant had (so that the observers and the
    /// estimate stay right). Call after each cycle, with the cycle's answer sent.
    pub fn apply(&mut self, ctl: &mut Controller) -> Result<(), TrajectoryError> {
        if let Some(l) = self.latched {
            if l.reaction == Reaction::ZeroEffort {
                ctl.replace_command(&self.zero);
            }
        }
        if self.hold_pending {
            self.hold_pending = false;
            let tr = Trajectory {
                start: None,
                joint_names: self.joint_names.clone(),
                points: vec![TrajectoryPoint {
                    time_from_start: 0.0,
                    positions: self.hold_q.clone(),
                    ..Default::default()
                }],
            };
            ctl.set_trajectory(&tr)?;
        }
        Ok(())
    }

    /// Whether new trajectories must be refused: a reaction is latched.
    pub fn blocks_trajectories(&self) -> bool {
        self.latched.is_some()
    }

    /// Unlatch the reaction (`~/clear_collision`): refused while no reaction is latched or a
    /// collision is still raised on an arm. After zero effort the controller resumes holding
    /// where the estimate has the arm now (`q_hat`), not at its reference; after a hold it
    /// keeps holding until a new trajectory.
    pub fn clear(&mut self, q_hat: &[f64]) -> Result<Reaction, ClearRefusal> {
        let l = self.latched.ok_or(ClearRefusal::NotLatched)?;
        if let Some(i) = (0..self.arms.len()).find(|&i| self.is_raised(i, Level::Collision)) {
            return Err(ClearRefusal::StillDetected(self.arm_names[i].clone()));
        }
        self.latched = None;
        if l.reaction == Reaction::ZeroEffort {
            self.set_hold_here(q_hat);
        }
        Ok(l.reaction)
    }

    /// Forget the levels (a restarted source: the estimate starts over); a latched reaction
    /// stays, and a hold is sent again at the next cycle (the controller forgot it).
    pub fn restart(&mut self) {
        for a in &mut self.arms {
            for l in &mut a.levels {
                l.reset();
            }
        }
        if self.latched.is_some_and(|l| l.reaction == Reaction::Hold) {
            self.hold_pending = true;
        }
    }

    /// Forget everything, the latched reaction included (`~/reset`).
    pub fn reset(&mut self) {
        self.restart();
        self.latched = None;
        self.hold_pending = false;
    }

    /// A log line for an event: level, arm, the channel with its value and threshold.
    pub fn describe(&self, e: &Event) -> String {
        let arm = self.arm_names.get(e.arm).map_or("?", String::as_str);
        let what = match e.peak.channel {
            Channel::Joint(j) => format!(
                "joint {} τ̂_ext = {:.3} (threshold {})",
                self.joint_names.get(j).map_or("?", String::as_str),
                e.peak.value,
                e.peak.threshold
            ),
            Channel::Axis(a) => format!(
                "base-frame {} = {:.3} {} (threshold {})",
                a.as_str(),
                e.peak.value,
                a.unit(),
                e.peak.threshold
            ),
        };
        match e.kind {
            EventKind::Raised => format!("{} detected on arm '{arm}' at t = {:.3} s: {what}", e.level.as_str(), e.t),
            EventKind::Released => format!(
                "{} released on arm '{arm}' at t = {:.3} s, {:.3} s after it was raised; its peak: {what}",
                e.level.as_str(),
                e.t,
                e.t - e.raised_at
            ),
        }
    }
}

impl fmt::Display for Level {
    fn fmt(&self, f: &mut fmt::Formatter) -> fmt::Result {
        f.write_str(self.as_str())
    }
}
