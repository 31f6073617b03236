//! The closed loop in one process: the simulator's loop in lockstep ([`SimLoop`]) hands each
//! measured state to the supervised controller ([`Supervisor`]), whose command goes back to it:
//! the same state machines the simulator node and the controller node run, with memory instead
//! of DDS in between. The measurement at `t` gives the command applied over `[t, t + period)`,
//! as in the nodes' lockstep mode.

use crate::control::{
    estimator::EstimatorKind, wrench::observable_axes, ControlOutput, Controller, Decoupling,
};
use crate::model::{LinkFrame, Wrench};
use crate::record::{Axes, Run, RunMeta, Sample};
use crate::scenario::Setup;
use crate::sim::World;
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
    let world = World::new(setup.model.clone(), sim).map_err(|e| e.to_string())?;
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
        external_active: force_acts(&wrench_true),
        wrench_true,
        wrench_est: out.wrench.clone(),
    }
}

/// A force acts when a true wrench is not zero: the test the DDS monitor makes from the
/// ground-truth topics too, so that both records agree.
pub fn force_acts(wrench_true: &[Wrench<LinkFrame>]) -> bool {
    wrench_true
        .iter()
        .any(|w| w.force.iter().chain(w.torque.iter()).any(|x| *x != 0.0))
}

/// The measured state the simulator's loop publishes, kept for the controller.
struct Measurement {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    error: Option<String>,
}

impl SimSink for Measurement {
    fn state(&mut self, world: &World) {
        self.t = world.time();
        self.q.copy_from_slice(world.measured_positions());
        self.qd.copy_from_slice(world.velocities());
    }
    fn truth(&mut self, _world: &World) {}
    fn event(&mut self, event: SimEvent<'_>) {
        if let SimEvent::Stopped(e) = event {
            self.error = Some(e.to_string());
        }
    }
}

/// Run the scenario and record every control cycle.
pub fn run(setup: &Setup, opts: &LoopOptions) -> Result<Run, String> {
    let (world, ctl) = build(setup, opts)?;
    let duration = opts.duration_s.unwrap_or(setup.scenario.duration_s);
    let period = opts.control_period_s.unwrap_or(1e-3);
    let steps_per_publish = ((period / world.dt()).round() as u64).max(1);
    let cycles = (duration / (world.dt() * steps_per_publish as f64)).round() as usize;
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
    let mut m = Measurement {
        t: 0.0,
        q: vec![0.0; n],
        qd: vec![0.0; n],
        error: None,
    };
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
    let p = sup.controller().params();
    let mut meta = RunMeta::new(
        &setup.name,
        p.estimator.as_str(),
        p.decoupling.as_str(),
        sim.world().params().noise.enabled,
    );
    if let Some(s) = opts.settle_s {
        meta.settle_s = s;
    }
    Ok(Run {
        joint_names: setup.model.joint_names(),
        arm_names: setup.model.chains.iter().map(|c| c.name.clone()).collect(),
        arm_axes: axes,
        samples,
        meta,
    })
}
