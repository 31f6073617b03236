//! The controller's supervision: what a measurement's stamp means (a new cycle, a repeat, an
//! older one, a restarted source), when input is stale and what to command then, as a plain
//! state machine over [`Controller`]. Time comes in as arguments: `stamp`, the measurement's
//! own time (s, the source's clock), and `now`, a monotonic clock of the caller (s) against
//! which staleness is judged. The controller node and the offline closed loop run this same
//! code; only the transport differs.
//!
//! The rules, in the order they apply to a measurement at `stamp`:
//! 1. `stamp` equal to the last accepted one: a source re-announcing its state. Nothing
//!    changes; the answer is the last command, to the bit ([`Answer::Repeat`]).
//! 2. `stamp` before the last accepted one while the input is fresh: refused
//!    ([`Refusal::OldStamp`]), nothing changes.
//! 3. `stamp` before the last one after the input went stale: the source restarted (a
//!    simulator's reset, a new process). The controller starts over, reference included
//!    ([`Step::source_restarted`]).
//! 4. Otherwise a control cycle ([`Controller::update_measured`], which itself handles zero,
//!    negative and too long steps by re-initialising the observers).
//!
//! And on every tick of the caller ([`Supervisor::on_tick`]): no accepted measurement for longer
//! than `state_timeout_s` (by `now`) makes the input stale: the observers are told
//! ([`Controller::restart_observers`]), the estimate becomes invalid and the safe command
//! ([`SafeCommand`]) is what to send, on this tick and on every tick until input is back; in
//! observe mode ([`Mode::Observe`]) nothing is sent, ever: the robot's own controller drives.

use crate::control::{ControlError, ControlOutput, Controller, Mode};
use crate::params::{check_range, ParamError};
use serde::Deserialize;

/// The command held while no valid measurement arrives.
#[derive(Clone, Copy, Debug, Deserialize, PartialEq, Eq)]
#[serde(rename_all = "snake_case")]
pub enum SafeCommand {
    /// Zero effort on every joint.
    Zero,
    /// The model's gravity torque at the last measured position (clamped at the limits).
    Gravity,
}

impl SafeCommand {
    pub fn as_str(&self) -> &'static str {
        match self {
            SafeCommand::Zero => "zero",
            SafeCommand::Gravity => "gravity",
        }
    }

    /// How a log line names it.
    pub fn describe(&self) -> &'static str {
        match self {
            SafeCommand::Zero => "zero effort",
            SafeCommand::Gravity => "gravity compensation",
        }
    }
}

impl std::str::FromStr for SafeCommand {
    type Err = String;
    fn from_str(s: &str) -> Result<Self, String> {
        match s {
            "zero" => Ok(SafeCommand::Zero),
            "gravity" => Ok(SafeCommand::Gravity),
            _ => Err(format!("'{s}' is not zero or gravity")),
        }
    }
}

/// Range of [`SupervisorParams::state_timeout_s`] (s).
pub const STATE_TIMEOUT_RANGE: (f64, f64) = (1e-3, 10.0);

/// How the input is watched.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SupervisorParams {
    /// No accepted measurement for this long (s, the caller's `now`): stale.
    pub state_timeout_s: f64,
    pub safe_command: SafeCommand,
}

impl Default for SupervisorParams {
    fn default() -> Self {
        SupervisorParams {
            state_timeout_s: 0.05,
            safe_command: SafeCommand::Gravity,
        }
    }
}

impl SupervisorParams {
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let (lo, hi) = STATE_TIMEOUT_RANGE;
        check_range(
            &format!("{prefix}state_timeout"),
            self.state_timeout_s,
            lo,
            hi,
        )
    }
}

/// Why a measurement was refused; nothing changed.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum Refusal {
    #[error("stamp {stamp} s is before the previous {previous} s")]
    OldStamp { stamp: f64, previous: f64 },
    #[error(transparent)]
    Control(#[from] ControlError),
}

impl Refusal {
    /// The class of the fault, as a rate-limiter key.
    pub fn kind(&self) -> &'static str {
        match self {
            Refusal::OldStamp { .. } => "stamp",
            Refusal::Control(_) => "update",
        }
    }
}

/// What to send in answer to an accepted measurement.
#[derive(Debug)]
pub enum Answer<'a> {
    /// A control cycle ran: its command, estimates and validity.
    Cycle(&'a ControlOutput),
    /// The stamp repeats the last one: send the last command again (nothing was recomputed).
    Repeat(&'a [f64]),
}

impl Answer<'_> {
    /// The effort to send, model order.
    pub fn effort(&self) -> &[f64] {
        match self {
            Answer::Cycle(o) => &o.effort,
            Answer::Repeat(e) => e,
        }
    }
}

/// An accepted measurement: the answer, and what happened on the way (for the log).
#[derive(Debug)]
pub struct Step<'a> {
    pub answer: Answer<'a>,
    /// The input had been stale and is back.
    pub resumed: bool,
    /// The stamps went back after a silence: the controller started over. `(stamp, previous)`.
    pub source_restarted: Option<(f64, f64)>,
}

/// What a tick asks for.
#[derive(Debug, Default)]
pub struct Tick<'a> {
    /// While stale: the safe command to send now (model order).
    pub safe_effort: Option<&'a [f64]>,
    /// The input became stale on this tick.
    pub went_stale: bool,
}

/// Counts since start (or the last [`Supervisor::reset`]), for diagnostics.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Counters {
    /// Control cycles run.
    pub cycles: u64,
    /// Repeated stamps answered with the last command.
    pub repeats: u64,
    /// Measurements refused (old stamp, or by the controller).
    pub refused: u64,
    /// Times the input went stale.
    pub stale_periods: u64,
    /// Restarted sources (stamps back after a silence).
    pub source_restarts: u64,
}

/// [`Controller`] under supervision.
pub struct Supervisor {
    ctl: Controller,
    params: SupervisorParams,
    stale: bool,
    /// `now` of the last accepted measurement; none before the first.
    last_valid: Option<f64>,
    /// Stamp of the last accepted measurement: our own record, since the controller forgets
    /// its own once told the input is stale.
    last_stamp: Option<f64>,
    counters: Counters,
}

impl Supervisor {
    pub fn new(ctl: Controller, params: SupervisorParams) -> Supervisor {
        Supervisor {
            ctl,
            params,
            stale: true, // until the first measurement
            last_valid: None,
            last_stamp: None,
            counters: Counters::default(),
        }
    }

    pub fn controller(&self) -> &Controller {
        &self.ctl
    }

    /// For live changes of the controller's design or estimator.
    pub fn controller_mut(&mut self) -> &mut Controller {
        &mut self.ctl
    }

    pub fn params(&self) -> &SupervisorParams {
        &self.params
    }

    /// No accepted measurement within `state_timeout_s` (or none yet).
    pub fn is_stale(&self) -> bool {
        self.stale
    }

    pub fn counters(&self) -> Counters {
        self.counters
    }

    /// Stamp of the last accepted measurement.
    pub fn last_stamp(&self) -> Option<f64> {
        self.last_stamp
    }

    /// One measurement: positions `q` and, when the source gives them, velocities `qd` (model
    /// order) at `stamp`, received at `now`.
    pub fn on_measurement(
        &mut self,
        now: f64,
        stamp: f64,
        q: &[f64],
        qd: Option<&[f64]>,
    ) -> Result<Step<'_>, Refusal> {
        self.on_joint_state(now, stamp, q, qd, None)
    }

    /// [`Supervisor::on_measurement`] with the measured efforts when the source gives them
    /// (observe mode needs them: [`Controller::update_observed`]).
    pub fn on_joint_state(
        &mut self,
        now: f64,
        stamp: f64,
        q: &[f64],
        qd: Option<&[f64]>,
        effort: Option<&[f64]>,
    ) -> Result<Step<'_>, Refusal> {
        if let Some(prev) = self.ctl.last_time() {
            if stamp == prev {
                self.counters.repeats += 1;
                return Ok(Step {
                    answer: Answer::Repeat(&self.ctl.output().effort),
                    resumed: false,
                    source_restarted: None,
                });
            }
            if stamp < prev && !self.stale {
                self.counters.refused += 1;
                return Err(Refusal::OldStamp {
                    stamp,
                    previous: prev,
                });
            }
        }
        let restarted = self.last_stamp.filter(|&p| stamp < p).map(|p| (stamp, p));
        if restarted.is_some() {
            // Reset before the update: the reference starts again at this stamp.
            self.ctl.reset();
        }
        if let Err(e) = self.ctl.update_observed(stamp, q, qd, effort) {
            self.counters.refused += 1;
            return Err(e.into());
        }
        let resumed = self.stale && self.last_valid.is_some();
        if restarted.is_some() {
            self.counters.source_restarts += 1;
        }
        self.counters.cycles += 1;
        self.stale = false;
        self.last_valid = Some(now);
        self.last_stamp = Some(stamp);
        Ok(Step {
            answer: Answer::Cycle(self.ctl.output()),
            resumed,
            source_restarted: restarted,
        })
    }

    /// A tick of the caller's clock at `now`: the safe command while the input is stale.
    pub fn on_tick(&mut self, now: f64) -> Tick<'_> {
        let Some(last) = self.last_valid else {
            return Tick::default(); // nothing to hold before the first measurement
        };
        if now - last <= self.params.state_timeout_s {
            return Tick::default();
        }
        let went_stale = !self.stale;
        if went_stale {
            self.ctl.restart_observers();
            self.stale = true;
            self.counters.stale_periods += 1;
        }
        if self.ctl.mode() == Mode::Observe {
            return Tick {
                safe_effort: None,
                went_stale,
            };
        }
        let gravity = self.params.safe_command == SafeCommand::Gravity;
        Tick {
            safe_effort: Some(self.ctl.safe_effort(gravity)),
            went_stale,
        }
    }

    /// Forget the past (a reset service): the next measurement starts everything again.
    pub fn reset(&mut self) {
        self.ctl.reset();
        self.last_stamp = None;
    }
}
