//! The simulator's loop as a plain state machine over [`World`]: when to step, when to hold,
//! what to publish and when, in real time (a tick per period) or in lockstep (one step per
//! command). Time comes in as `now`, a monotonic clock of the caller (s); what is published
//! goes out through a [`SimSink`], so that the simulator node (DDS) and tests (memory) run the
//! same loop.
//!
//! Real time, per tick:
//! - before the first command (or after a loop restart) the world holds its initial state and
//!   announces it on every tick, so that a controller that is still being discovered starts
//!   from it instead of from arms that fell meanwhile;
//! - otherwise one publish period of physics steps, then the measured state; a state whose
//!   command has not come by the next tick is a missed cycle (the held command is applied);
//! - no command for `command_timeout_s`: zero effort (once, with an event), until the next
//!   command;
//! - `loop_period_s > 0`: at that simulated time the world starts again at t = 0 and waits for
//!   the controller as at start.
//!
//! Lockstep: every command advances the world by one publish period and publishes the state;
//! a tick only re-announces the state after a second of silence (a controller that joined
//! late).
//!
//! In both, the ground truth of a state (and `/clock`) goes out once the command for it is in,
//! off the loop's critical path: the measured state alone is on it.
//!
//! With the simulated robot's own controller ([`SimLoop::set_plant_controller`]: real time
//! only) nothing comes from outside: every tick it computes the torque from the state the
//! encoders give (the measured positions and the velocities at the world's time), applies it,
//! advances one publish period and publishes the state, then its truth. There is no waiting for
//! a first command and no command timeout; `joint_effort` commands are refused (the built-in
//! controller drives) and trajectories go to it ([`SimLoop::set_trajectory`]).
//!
//! Whoever drives, the effort in the state stamped `t_{k+1}` is the torque applied over
//! `[t_k, t_{k+1}]`, as a real robot's measured effort is. With an actuator model
//! (`sim.actuator`: a first-order lag, ripple) the torque varies over the interval and the
//! effort is its value at the stamp, as a sampled torque sensor or current reading gives it.

use crate::reference::{Trajectory, TrajectoryError};
use crate::sim::{PlantController, SimError, World};

/// Where the loop's output goes.
pub trait SimSink {
    /// The measured state (`joint_states`): the loop's critical path.
    fn state(&mut self, world: &World);
    /// The clock and the ground truth of the current state.
    fn truth(&mut self, world: &World);
    /// Something worth a log line.
    fn event(&mut self, event: SimEvent<'_>);
}

/// What happened, for the log.
#[derive(Debug)]
pub enum SimEvent<'a> {
    /// No command for the timeout (s): zero effort from now on.
    ZeroEffort { after_s: f64 },
    /// A command arrived after the zero-effort fallback.
    CommandsBack,
    /// `loop_period_s` (`period_s`) reached: the world starts again (`count` times so far).
    LoopRestart { period_s: f64, count: u64 },
    /// The world stopped on a non-finite state; it stays frozen until a reset.
    Stopped(&'a SimError),
    /// The world is back at its initial state (a reset service).
    Reset,
}

/// Why the loop refused a command, a trajectory or a controller.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum SimLoopError {
    /// The world refused it (wrong length, non-finite).
    #[error(transparent)]
    Sim(#[from] SimError),
    /// An effort command while the built-in controller (its kind) drives.
    #[error(
        "the simulator's built-in controller ({0}) drives the arms: effort commands are refused"
    )]
    BuiltInDrives(&'static str),
    /// A trajectory without a built-in controller to follow it.
    #[error("the simulator has no built-in controller: trajectories go to the controller that sends the efforts")]
    NoPlantController,
    /// A built-in controller on a lockstep loop.
    #[error("lockstep steps once per effort command from outside: a built-in controller needs real time")]
    Lockstep,
    /// The built-in controller refused the trajectory (the motion in progress goes on).
    #[error(transparent)]
    Trajectory(#[from] TrajectoryError),
}

/// Range of [`SimLoopParams::command_timeout_s`] (s).
pub const COMMAND_TIMEOUT_RANGE: (f64, f64) = (1e-3, 60.0);
/// A lockstep loop re-announces its state after this long without a command (s): long
/// against a round trip, so that no command in a running loop is ever answered twice.
pub const LOCKSTEP_REANNOUNCE_S: f64 = 1.0;

/// How the loop runs.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SimLoopParams {
    /// One step per command instead of one per tick.
    pub lockstep: bool,
    /// Physics steps per published state.
    pub steps_per_publish: u64,
    /// Hold the last command this long (s of `now`), then zero effort (real time only).
    pub command_timeout_s: f64,
    /// Start again at t = 0 every so many s of simulated time (0: never; real time only).
    pub loop_period_s: f64,
}

impl Default for SimLoopParams {
    fn default() -> Self {
        SimLoopParams {
            lockstep: false,
            steps_per_publish: 1,
            command_timeout_s: 0.1,
            loop_period_s: 0.0,
        }
    }
}

/// Latency histogram in 1 µs bins, preallocated: nothing allocates per sample.
#[derive(Clone, Debug)]
pub struct Histogram {
    bins: Vec<u32>,
    max_us: f64,
    n: u64,
}

impl Default for Histogram {
    fn default() -> Self {
        Histogram {
            bins: vec![0; 100_000],
            max_us: 0.0,
            n: 0,
        }
    }
}

impl Histogram {
    /// One sample of `s` seconds (negative counts as 0; beyond 0.1 s in the last bin).
    pub fn add(&mut self, s: f64) {
        let us = (s * 1e6).max(0.0);
        let i = (us as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.max_us = self.max_us.max(us);
        self.n += 1;
    }

    pub fn count(&self) -> u64 {
        self.n
    }

    /// Empty again, keeping its storage.
    pub fn clear(&mut self) {
        self.bins.fill(0);
        self.max_us = 0.0;
        self.n = 0;
    }

    pub fn max_us(&self) -> f64 {
        self.max_us
    }

    /// The `q`-quantile (µs, the middle of its bin); NaN without samples.
    pub fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let target = (q * self.n as f64).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (i, b) in self.bins.iter().enumerate() {
            acc += *b as u64;
            if acc >= target {
                return i as f64 + 0.5;
            }
        }
        self.max_us
    }
}

/// The loop's statistics: round trip from publishing a state to receiving its command.
#[derive(Clone, Debug, Default, PartialEq, serde::Serialize)]
pub struct LoopStats {
    pub mode: String,
    pub cycles: u64,
    pub commands: u64,
    pub missed_cycles: u64,
    pub round_trip_p50_us: f64,
    pub round_trip_p99_us: f64,
    pub round_trip_max_us: f64,
    pub wall_s: f64,
    pub sim_time_s: f64,
    pub steps_per_s: f64,
    /// Times the world started again at t = 0 (`loop_period_s`).
    pub scenario_loops: u64,
}

/// What an accepted command did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct CommandOutcome {
    /// It answered the last published state (a round trip was measured).
    pub answered: bool,
}

/// The simulator's loop.
pub struct SimLoop {
    world: World,
    params: SimLoopParams,
    /// `now` of the last accepted command; none before the first (and after a loop restart).
    last_cmd: Option<f64>,
    holding_zero: bool,
    /// `now` of the last published state.
    last_pub: f64,
    /// The last published state got its command.
    answered: bool,
    frozen: bool,
    /// The ground truth of the last published state is still to be sent.
    truth_pending: bool,
    zero: Vec<f64>,
    started: f64,
    cycles: u64,
    commands: u64,
    missed: u64,
    loops: u64,
    hist: Histogram,
    /// The simulated robot's own controller, if it drives.
    plant: Option<PlantController>,
}

impl SimLoop {
    pub fn new(world: World, params: SimLoopParams) -> SimLoop {
        let n = world.positions().len();
        SimLoop {
            world,
            params,
            last_cmd: None,
            holding_zero: false,
            last_pub: 0.0,
            answered: true,
            frozen: false,
            truth_pending: false,
            zero: vec![0.0; n],
            started: 0.0,
            cycles: 0,
            commands: 0,
            missed: 0,
            loops: 0,
            hist: Histogram::default(),
            plant: None,
        }
    }

    /// Let the simulated robot's own controller drive (`None`: the efforts come from outside
    /// again, as at start). Refused on a lockstep loop, which steps once per outside command.
    /// Its references start at the next tick.
    pub fn set_plant_controller(
        &mut self,
        pc: Option<PlantController>,
    ) -> Result<(), SimLoopError> {
        if pc.is_some() && self.params.lockstep {
            return Err(SimLoopError::Lockstep);
        }
        self.plant = pc.map(|mut pc| {
            pc.reset();
            pc
        });
        Ok(())
    }

    pub fn plant_controller(&self) -> Option<&PlantController> {
        self.plant.as_ref()
    }

    /// A trajectory for the built-in controller, received now (the world's time): the time it
    /// takes over, or why it was refused (the motion in progress goes on); refused without a
    /// built-in controller.
    pub fn set_trajectory(&mut self, tr: &Trajectory) -> Result<f64, SimLoopError> {
        let now = self.world.time();
        let pc = self.plant.as_mut().ok_or(SimLoopError::NoPlantController)?;
        Ok(pc.set_trajectory(now, tr)?)
    }

    pub fn world(&self) -> &World {
        &self.world
    }

    /// The world, to apply live wrenches between steps.
    pub fn world_mut(&mut self) -> &mut World {
        &mut self.world
    }

    pub fn params(&self) -> &SimLoopParams {
        &self.params
    }

    /// No command for the timeout: zero effort applied (real time).
    pub fn is_holding_zero(&self) -> bool {
        self.holding_zero
    }

    /// The world stopped on a non-finite state (until [`SimLoop::reset`]).
    pub fn is_frozen(&self) -> bool {
        self.frozen
    }

    /// Start at `now`: announce the initial state and its truth.
    pub fn start(&mut self, now: f64, sink: &mut dyn SimSink) {
        self.started = now;
        self.publish_all(now, sink);
    }

    /// A command (model order), received at `now`. Refused (nothing changes) if the world
    /// refuses it (wrong length, non-finite) or the built-in controller drives.
    pub fn on_command(
        &mut self,
        now: f64,
        cmd: &[f64],
        sink: &mut dyn SimSink,
    ) -> Result<CommandOutcome, SimLoopError> {
        if let Some(pc) = &self.plant {
            return Err(SimLoopError::BuiltInDrives(pc.kind().as_str()));
        }
        if self.truth_pending {
            // The state's ground truth, now that the loop's critical path is done (and before
            // the new command changes the applied effort it reports).
            sink.truth(&self.world);
            self.truth_pending = false;
        }
        self.world.set_command(cmd)?;
        if self.holding_zero {
            sink.event(SimEvent::CommandsBack);
            self.holding_zero = false;
        }
        self.commands += 1;
        self.last_cmd = Some(now);
        let mut out = CommandOutcome::default();
        if !self.answered {
            self.hist.add(now - self.last_pub);
            self.answered = true;
            out.answered = true;
        }
        if self.params.lockstep && !self.frozen && self.advance(sink) {
            self.publish_state(now, sink);
        }
        Ok(out)
    }

    /// A tick of the caller's clock at `now`.
    pub fn on_tick(&mut self, now: f64, sink: &mut dyn SimSink) {
        if self.params.lockstep {
            if now - self.last_pub >= LOCKSTEP_REANNOUNCE_S && !self.frozen {
                sink.state(&self.world);
                self.last_pub = now;
                self.answered = false;
            }
            return;
        }
        if self.plant.is_some() {
            self.plant_tick(now, sink);
            return;
        }
        let Some(last_cmd) = self.last_cmd else {
            // No controller yet: hold the initial state and keep announcing it.
            self.publish_all(now, sink);
            return;
        };
        if now - last_cmd > self.params.command_timeout_s && !self.holding_zero {
            // (a valid zero vector of the right length: set_command cannot refuse it)
            let _ = self.world.set_command(&self.zero);
            self.holding_zero = true;
            sink.event(SimEvent::ZeroEffort {
                after_s: self.params.command_timeout_s,
            });
        }
        if self.loop_restart(now, sink) {
            return;
        }
        if self.frozen {
            return;
        }
        if self.commands > 0 && !self.answered && !self.holding_zero {
            self.missed += 1;
        }
        self.flush_truth(sink);
        if self.advance(sink) {
            self.publish_state(now, sink);
        }
    }

    /// A tick with the built-in controller: the torque from the encoders' state at the world's
    /// time, applied over the next publish period; the state it leads to, then its truth (no
    /// command to wait for).
    fn plant_tick(&mut self, now: f64, sink: &mut dyn SimSink) {
        if self.loop_restart(now, sink) || self.frozen {
            return;
        }
        let Some(pc) = self.plant.as_mut() else {
            return;
        };
        let w = &mut self.world;
        let tau = pc.command(w.time(), w.measured_positions(), w.velocities());
        if let Err(e) = w.set_command(tau) {
            // Only a non-finite torque gets here: stop as a diverged world does.
            self.frozen = true;
            sink.event(SimEvent::Stopped(&e));
            return;
        }
        if self.advance(sink) {
            self.publish_state(now, sink);
            self.answered = true;
            self.flush_truth(sink);
        }
    }

    /// `loop_period_s` reached: the world (and the built-in controller) start again, and
    /// without one it waits for the controller as at start. True if it restarted.
    fn loop_restart(&mut self, now: f64, sink: &mut dyn SimSink) -> bool {
        let p = self.params.loop_period_s;
        if !(p > 0.0 && self.world.time() >= p - 0.5 * self.world.dt()) {
            return false;
        }
        self.flush_truth(sink);
        self.world.reset();
        if let Some(pc) = &mut self.plant {
            pc.reset();
        }
        self.frozen = false;
        self.last_cmd = None;
        self.holding_zero = false;
        self.loops += 1;
        sink.event(SimEvent::LoopRestart {
            period_s: p,
            count: self.loops,
        });
        self.publish_all(now, sink);
        self.answered = true;
        true
    }

    /// Back to the initial state at t = 0 (a reset service), announced at once; the built-in
    /// controller's references start again at the next tick.
    pub fn reset(&mut self, now: f64, sink: &mut dyn SimSink) {
        self.world.reset();
        if let Some(pc) = &mut self.plant {
            pc.reset();
        }
        self.frozen = false;
        self.truth_pending = false;
        sink.event(SimEvent::Reset);
        self.publish_all(now, sink);
        // (a round trip to measure, unless nothing answers from outside)
        self.answered = self.plant.is_some();
    }

    /// The truth still owed for the last published state (at shutdown).
    pub fn finish(&mut self, sink: &mut dyn SimSink) {
        self.flush_truth(sink);
    }

    /// The statistics so far (wall time measured from [`SimLoop::start`] to `now`).
    pub fn stats(&self, now: f64) -> LoopStats {
        let wall_s = now - self.started;
        LoopStats {
            mode: if self.params.lockstep {
                "lockstep"
            } else {
                "realtime"
            }
            .into(),
            cycles: self.cycles,
            commands: self.commands,
            missed_cycles: self.missed,
            round_trip_p50_us: self.hist.quantile(0.5),
            round_trip_p99_us: self.hist.quantile(0.99),
            round_trip_max_us: self.hist.max_us(),
            wall_s,
            sim_time_s: self.world.time(),
            steps_per_s: self.cycles as f64 / wall_s.max(1e-9),
            scenario_loops: self.loops,
        }
    }

    fn flush_truth(&mut self, sink: &mut dyn SimSink) {
        if self.truth_pending {
            sink.truth(&self.world);
            self.truth_pending = false;
        }
    }

    /// The state and its truth at once (nothing to wait for). Leaves `answered` to the caller:
    /// an announcement before the first command is not a round trip.
    fn publish_all(&mut self, now: f64, sink: &mut dyn SimSink) {
        sink.state(&self.world);
        sink.truth(&self.world);
        self.last_pub = now;
    }

    fn publish_state(&mut self, now: f64, sink: &mut dyn SimSink) {
        self.cycles += 1;
        self.last_pub = now;
        self.answered = false;
        sink.state(&self.world);
        self.truth_pending = true;
    }

    /// One publish period of physics; false (with one event) once the state stops being
    /// finite.
    fn advance(&mut self, sink: &mut dyn SimSink) -> bool {
        for _ in 0..self.params.steps_per_publish {
            if let Err(e) = self.world.step() {
                self.frozen = true;
                sink.event(SimEvent::Stopped(&e));
                return false;
            }
        }
        true
    }
}
