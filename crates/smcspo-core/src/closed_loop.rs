//! The closed loop in one process: the simulator's loop in lockstep ([`SimLoop`]) hands each
//! measured state to the supervised controller ([`Supervisor`]), whose command goes back to it:
//! the same state machines the simulator node and the controller node run, with memory instead
//! of DDS in between. The measurement at `t` gives the command held over `[t, t + period)`,
//! as in the nodes' lockstep mode; with `sim.actuator` the joint torque is that command
//! through the actuator's lag and ripple, not the command itself.
//!
//! In observe mode ([`Mode::Observe`]) the robot's own controller drives instead: the
//! simulator's built-in controller ([`PlantController`]) follows the scenario's reference, and
//! ours observes the measured positions and the efforts the plant applied, commanding nothing.

use crate::control::{
    estimator::EstimatorKind, wrench::observable_axes, ControlOutput, Controller, Decoupling, Mode,
};
use crate::model::{LinkFrame, Wrench};
use crate::record::{Axes, Run, RunMeta, Sample};
use crate::reference::Desired;
use crate::scenario::Setup;
use crate::sim::World;
use crate::sim::{PlantControlKind, PlantController};
use crate::supervise::{SimEvent, SimLoop, SimLoopParams, SimSink, Supervisor, SupervisorParams};

/// Choices on top of a [`Setup`].
#[derive(Clone, Debug, Default)]
pub struct LoopOptions {
    pub estimator: Option<EstimatorKind>,
    pub decoupling: Option<Decoupling>,
    pub noise: Option<bool>,
    pub duration_s: Option<f64>,
    /// Controller period (s); default 1 ms. Rounded to whole physics steps.
    pub control_period_s: Option<f64>,
    /// Metrics settle window t0 (s); default 1 s.
    pub settle_s: Option<f64>,
    /// Control (default: the setup's) or observe.
    pub mode: Option<Mode>,
    /// Observe mode: the robot's own controller (default the setup's
    /// `sim.plant_controller`, or computed torque if that is none).
    pub plant: Option<PlantControlKind>,
    /// Observe mode: its bandwidth (Hz; default the setup's).
    pub plant_bandwidth_hz: Option<f64>,
}

/// Build the world and the controller of a setup with the options applied.
pub fn build(setup: &Setup, opts: &LoopOptions) -> Result<(World, Controller), String> {
    let mut sim = setup.sim.clone();
    if let Some(n) = opts.noise {
        sim.noise.enabled = n;
    }
    let mut control = setup.control.clone();
    if let Some(e) = opts.estimator {
        control.estimator = e;
    }
    if let Some(d) = opts.decoupling {
        control.decoupling = d;
    }
    if let Some(m) = opts.mode {
        control.mode = m;
    }
    // The plant's own URDF if `sim.plant_urdf` names one; the controller keeps the setup's.
    let plant = crate::sim::plant_model(&setup.model, &sim).map_err(|e| e.to_string())?;
    let world = World::new(plant, sim).map_err(|e| e.to_string())?;
    let ctl = Controller::new(setup.model.clone(), control).map_err(|e| e.to_string())?;
    Ok((world, ctl))
}

/// The wrench components each arm of the world resolves, judged at its initial
/// configuration and at one nearby (so that a singular start does not hide an axis).
pub fn arm_axes(world: &World) -> Vec<Axes> {
    let model = world.model();
    let q0 = world.initial_positions();
    let mut o = 0;
    model
        .chains
        .iter()
        .map(|c| {
            let a = &q0[o..o + c.nv()];
            let b: Vec<f64> = a.iter().map(|x| x + 0.3).collect();
            o += c.nv();
            observable_axes(c, &[a, &b])
        })
        .collect()
}

/// One sample of the record: the world's state and truth, and what the controller made of the
/// measurement `q_meas`.
pub fn sample(world: &World, out: &ControlOutput, q_meas: &[f64]) -> Sample {
    let truth = world.truth();
    let wrench_true: Vec<Wrench<LinkFrame>> = truth.arms.iter().map(|a| a.wrench_ee).collect();
    Sample {
        t: out.t,
        q_ref: out.q_des.clone(),
        qd_ref: out.qd_des.clone(),
        q_meas: q_meas.to_vec(),
        q_true: world.positions().to_vec(),
        qd_true: world.velocities().to_vec(),
        q_est: out.q_hat.clone(),
        qd_est: out.qd_hat.clone(),
        tau_ext_true: truth.external_torque.clone(),
        tau_ext_est: out.tau_ext.clone(),
        effort: out.effort.clone(),
        external_active: force_acts(&wrench_true, &truth.external_torque),
        wrench_true,
        wrench_est: out.wrench.clone(),
        psi_est: out.psi_hat.clone(),
        // Needs the next interval's velocity: filled by `finish`.
        psi_true: Vec::new(),
        estimate_valid: out.estimate_valid,
    }
}

/// A force acts when a true end-effector wrench or a true external joint torque is not zero:
/// the test the DDS monitor makes from the ground-truth topics too, so that both records agree.
/// The joint torque catches what the hand's wrench does not: wrenches on inner links and the
/// joint-torque disturbances (`sim.joint_torques`, for which the truth sets no flag).
pub fn force_acts(wrench_true: &[Wrench<LinkFrame>], tau_ext_true: &[f64]) -> bool {
    wrench_true
        .iter()
        .any(|w| w.force.iter().chain(w.torque.iter()).any(|x| *x != 0.0))
        || tau_ext_true.iter().any(|x| *x != 0.0)
}

/// The measured state the simulator's loop publishes, kept for the controller.
struct Measurement {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// The effort applied over the interval ending at `t` (`joint_states.effort`).
    effort: Vec<f64>,
    error: Option<String>,
}

impl Measurement {
    fn new(n: usize) -> Measurement {
        Measurement {
            t: 0.0,
            q: vec![0.0; n],
            qd: vec![0.0; n],
            effort: vec![0.0; n],
            error: None,
        }
    }
}

impl SimSink for Measurement {
    fn state(&mut self, world: &World) {
        self.t = world.time();
        self.q.copy_from_slice(world.measured_positions());
        self.qd.copy_from_slice(world.velocities());
        self.effort.copy_from_slice(&world.truth().applied_effort);
    }
    fn truth(&mut self, _world: &World) {}
    fn event(&mut self, event: SimEvent<'_>) {
        if let SimEvent::Stopped(e) = event {
            self.error = Some(e.to_string());
        }
    }
}

/// A run's control period in whole physics steps, that period (s) and the run's cycles.
fn schedule(setup: &Setup, opts: &LoopOptions, world: &World) -> (u64, f64, usize) {
    let duration = opts.duration_s.unwrap_or(setup.scenario.duration_s);
    let wanted = opts.control_period_s.unwrap_or(1e-3);
    let steps = ((wanted / world.dt()).round() as u64).max(1);
    let period = world.dt() * steps as f64;
    (steps, period, (duration / period).round() as usize)
}

/// Run the scenario and record every control cycle.
pub fn run(setup: &Setup, opts: &LoopOptions) -> Result<Run, String> {
    if opts.mode.unwrap_or(setup.control.mode) == Mode::Observe {
        return run_observed(setup, opts);
    }
    let (world, ctl) = build(setup, opts)?;
    let (steps_per_publish, _, cycles) = schedule(setup, opts, &world);
    let axes = arm_axes(&world);
    let n = world.positions().len();
    let mut sim = SimLoop::new(
        world,
        SimLoopParams {
            lockstep: true,
            steps_per_publish,
            ..Default::default()
        },
    );
    // Nothing goes stale here (`now` is the measurement's stamp and no cycle is skipped).
    let mut sup = Supervisor::new(ctl, SupervisorParams::default());
    let mut m = Measurement::new(n);
    let mut samples = Vec::with_capacity(cycles + 1);
    sim.start(0.0, &mut m);
    for _ in 0..=cycles {
        let step = sup
            .on_measurement(m.t, m.t, &m.q, Some(&m.qd))
            .map_err(|e| e.to_string())?;
        let crate::supervise::Answer::Cycle(out) = step.answer else {
            return Err(format!("the simulator repeated the state at t = {} s", m.t));
        };
        samples.push(sample(sim.world(), out, &m.q));
        let effort = out.effort.clone();
        sim.on_command(m.t, &effort, &mut m)
            .map_err(|e| e.to_string())?;
        if let Some(e) = m.error.take() {
            return Err(e);
        }
    }
    Ok(finish(
        setup,
        opts,
        &sup,
        &sim,
        axes,
        samples,
        "control".into(),
    ))
}

/// The robot's own controller of an observe run: the option's, the setup's, or computed
/// torque. It knows the plant's own model (`sim.plant_urdf`'s, when given), as a robot's
/// controller knows its robot and as the simulator node builds it; our estimators keep the
/// setup's.
pub fn plant_controller(
    setup: &Setup,
    opts: &LoopOptions,
    plant: &crate::model::Model,
) -> Result<PlantController, String> {
    let mut p = setup.sim.plant_controller.clone();
    if let Some(k) = opts.plant {
        p.kind = k;
    }
    if p.kind == PlantControlKind::None {
        p.kind = PlantControlKind::ComputedTorque;
    }
    if let Some(b) = opts.plant_bandwidth_hz {
        p.bandwidth_hz = b;
    }
    PlantController::new(plant, &p, &setup.control.reference).map_err(|e| e.to_string())
}

/// Observe mode: the simulator's built-in controller drives in real time (a tick per control
/// period), our controller estimates from each published state (positions, velocities and
/// the efforts applied over the period before it) and commands nothing. The record's
/// reference is the one the robot's controller follows.
fn run_observed(setup: &Setup, opts: &LoopOptions) -> Result<Run, String> {
    let opts = LoopOptions {
        mode: Some(Mode::Observe),
        ..opts.clone()
    };
    let (world, ctl) = build(setup, &opts)?;
    let pc = plant_controller(setup, &opts, world.model())?;
    let kind = pc.kind();
    let bandwidth = pc.params().bandwidth_hz;
    let (steps_per_publish, period, cycles) = schedule(setup, &opts, &world);
    let axes = arm_axes(&world);
    let n = world.positions().len();
    let mut sim = SimLoop::new(
        world,
        SimLoopParams {
            lockstep: false,
            steps_per_publish,
            ..Default::default()
        },
    );
    sim.set_plant_controller(Some(pc))
        .map_err(|e| e.to_string())?;
    let mut sup = Supervisor::new(ctl, SupervisorParams::default());
    let mut m = Measurement::new(n);
    let mut desired = vec![Desired::default(); n];
    let mut samples = Vec::with_capacity(cycles + 1);
    sim.start(0.0, &mut m);
    for k in 0..=cycles {
        let step = sup
            .on_joint_state(m.t, m.t, &m.q, Some(&m.qd), Some(&m.effort))
            .map_err(|e| e.to_string())?;
        let crate::supervise::Answer::Cycle(out) = step.answer else {
            return Err(format!("the simulator repeated the state at t = {} s", m.t));
        };
        let mut s = sample(sim.world(), out, &m.q);
        if let Some(pc) = sim.plant_controller() {
            pc.desired(m.t, &mut desired);
            for (j, d) in desired.iter().enumerate() {
                s.q_ref[j] = d.q;
                s.qd_ref[j] = d.qd;
            }
        }
        samples.push(s);
        // The next period under the robot's own controller (the tick's `now` is only its
        // clock; nothing here waits).
        sim.on_tick((k + 1) as f64 * period, &mut m);
        if let Some(e) = m.error.take() {
            return Err(e);
        }
    }
    let mode = format!("observe/{} {} Hz", kind.as_str(), bandwidth);
    Ok(finish(setup, &opts, &sup, &sim, axes, samples, mode))
}

fn finish(
    setup: &Setup,
    opts: &LoopOptions,
    sup: &Supervisor,
    sim: &SimLoop,
    axes: Vec<Axes>,
    mut samples: Vec<Sample>,
    mode: String,
) -> Run {
    crate::perturbation::fill_true_perturbation(&mut samples, sup.controller());
    let p = sup.controller().params();
    let mut meta = RunMeta::new(
        &setup.name,
        p.estimator.as_str(),
        p.decoupling.as_str(),
        sim.world().params().noise.enabled,
    );
    meta.mode = mode;
    meta.jump_rejection = p.jump_rejection.enabled;
    if let Some(s) = opts.settle_s {
        meta.settle_s = s;
    }
    Run {
        joint_names: setup.model.joint_names(),
        arm_names: setup.model.chains.iter().map(|c| c.name.clone()).collect(),
        arm_axes: axes,
        samples,
        meta,
    }
}
