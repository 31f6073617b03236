//! The closed loop in one process: simulator → measured positions → controller → effort →
//! simulator, with the same [`Controller::update`] the controller node calls and the same
//! [`World::step`] the simulator node calls. The measurement at `t` gives the command applied
//! over `[t, t + period)`, as in the nodes' lockstep mode.

use super::report::{PlanarWrench, Run, RunMeta, Sample};
use crate::control::{estimator::EstimatorKind, ControlOutput, Controller, Decoupling, Wrench};
use crate::scenario::Setup;
use crate::sim::{GroundTruth, World};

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

/// The planar part `[f_x, f_z, τ_y]` of a wrench in the end-effector frame.
pub fn planar(force: [f64; 3], torque: [f64; 3]) -> PlanarWrench {
    PlanarWrench::new(force[0], force[2], torque[1])
}

fn planar_est(w: &Wrench) -> PlanarWrench {
    planar(w.force, w.torque)
}

/// One sample of the record from the loop's state.
pub fn sample(world: &World, out: &ControlOutput, q_meas: &[f64]) -> Sample {
    let truth: &GroundTruth = world.truth();
    let wrench_true: Vec<PlanarWrench> = truth
        .arms
        .iter()
        .map(|a| planar(a.wrench_ee.force.into(), a.wrench_ee.torque.into()))
        .collect();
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
        wrench_est: out.wrench.iter().map(planar_est).collect(),
    }
}

/// A force acts when a true wrench is not zero: the test the DDS monitor makes from the
/// ground-truth topics too, so that both records agree.
pub fn force_acts(wrench_true: &[PlanarWrench]) -> bool {
    wrench_true
        .iter()
        .any(|w| w.force_norm() > 0.0 || w.torque_y != 0.0)
}

/// Run the scenario and record every control cycle.
pub fn run(setup: &Setup, opts: &LoopOptions) -> Result<Run, String> {
    let (mut world, mut ctl) = build(setup, opts)?;
    let duration = opts.duration_s.unwrap_or(setup.scenario.duration_s);
    let period = opts.control_period_s.unwrap_or(1e-3);
    let steps_per_cycle = ((period / world.dt()).round() as u64).max(1);
    let cycles = (duration / (world.dt() * steps_per_cycle as f64)).round() as usize;
    let mut samples = Vec::with_capacity(cycles + 1);
    let mut q_meas = vec![0.0; world.positions().len()];
    for _ in 0..=cycles {
        q_meas.copy_from_slice(world.measured_positions());
        let out = ctl
            .update_measured(world.time(), &q_meas, Some(world.velocities()))
            .map_err(|e| e.to_string())?;
        world.set_command(&out.effort).map_err(|e| e.to_string())?;
        samples.push(sample(&world, out, &q_meas));
        for _ in 0..steps_per_cycle {
            world.step().map_err(|e| e.to_string())?;
        }
    }
    let p = ctl.params();
    let mut meta = RunMeta::new(
        setup.case.as_str(),
        p.estimator.as_str(),
        p.decoupling.as_str(),
        world.params().noise.enabled,
    );
    if let Some(s) = opts.settle_s {
        meta.settle_s = s;
    }
    Ok(Run {
        joint_names: setup.model.joint_names(),
        arm_names: setup.model.chains.iter().map(|c| c.name.clone()).collect(),
        samples,
        meta,
    })
}
