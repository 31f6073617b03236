//! Observe mode without the simulator's built-in controller: the plant here is driven by a PD
//! with gravity compensation written out in this test (independent of `sim::plant_control`),
//! and the controller only observes the measured positions and the efforts the plant applied.

use smcspo_core::control::{estimator::EstimatorKind, ControlError, Controller, Mode};
use smcspo_core::model::{self, ChainData};
use smcspo_core::reference::{Desired, References, Trajectory, TrajectoryError, TrajectoryPoint};
use smcspo_core::scenario;
use smcspo_core::sim::World;
use smcspo_core::supervise::{Refusal, Supervisor, SupervisorParams};

/// Case IV's motion and contact under a PD with gravity compensation (the robot's own
/// controller, 1 kHz), observed by our estimators; RMS of τ̂_ext − τ_ext over 1–10 s, divided
/// by the peak |τ_ext|.
fn observed_nrmse(estimator: EstimatorKind) -> (f64, f64) {
    let setup = scenario::setup("IV", None, None).unwrap();
    let mut sim = setup.sim.clone();
    sim.noise.enabled = false;
    let mut world = World::new(setup.model.clone(), sim).unwrap();
    let mut control = setup.control.clone();
    control.mode = Mode::Observe;
    control.estimator = estimator;
    let mut ctl = Controller::new(setup.model.clone(), control).unwrap();
    let model = setup.model.clone();
    let mut refs = References::new(&model, &setup.control.reference, "reference").unwrap();
    let n = model.nv();
    let mut data: Vec<ChainData> = model.chains.iter().map(ChainData::new).collect();
    let steps = (1e-3 / world.dt()).round() as usize;
    let (kp, kd) = (400.0, 40.0); // per unit of the mass matrix diagonal (ω = 20 rad/s)
    let mut tau = vec![0.0; n];
    let (mut sq, mut count, mut peak) = (0.0, 0usize, 0.0f64);
    refs.start(0.0, world.positions());
    for _ in 0..10_000 {
        let t = world.time();
        let q = world.measured_positions().to_vec();
        let v = world.velocities().to_vec();
        // The effort that acted over the period ending now: the last command.
        let applied = world.truth().applied_effort.clone();
        let out = ctl
            .update_observed(t, &q, Some(&v), Some(&applied))
            .unwrap();
        if t >= 1.0 {
            let truth = &world.truth().external_torque;
            for (e, g) in out.tau_ext.iter().zip(truth) {
                sq += (e - g).powi(2);
                peak = peak.max(g.abs());
            }
            count += n;
        }
        let mut o = 0;
        for (c, d) in model.chains.iter().zip(&mut data) {
            let k = c.nv();
            let m = model::crba(c, d, &q[o..o + k]).clone();
            let g = model::gravity(c, d, &q[o..o + k]).clone();
            for i in 0..k {
                let Desired { q: qr, qd: vr, .. } = refs.eval(o + i, t);
                let mii = m[(i, i)];
                tau[o + i] = g[i] + mii * (kp * (qr - q[o + i]) + kd * (vr - v[o + i]));
            }
            o += k;
        }
        world.set_command(&tau).unwrap();
        for _ in 0..steps {
            world.step().unwrap();
        }
    }
    ((sq / count as f64).sqrt() / peak, peak)
}

#[test]
fn observe_mode_estimates_the_external_torque_under_another_controller() {
    for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
        let (nrmse, peak) = observed_nrmse(est);
        println!(
            "observe, {}: torque NRMSE {nrmse:.4} (peak {peak:.3} N m)",
            est.as_str()
        );
        assert!(peak > 0.1, "case IV's contact acts ({peak} N m)");
        assert!(nrmse <= 0.05, "{}: torque NRMSE {nrmse}", est.as_str());
    }
}

fn observer() -> Supervisor {
    let setup = scenario::setup("IV", None, None).unwrap();
    let mut control = setup.control;
    control.mode = Mode::Observe;
    Supervisor::new(
        Controller::new(setup.model, control).unwrap(),
        SupervisorParams::default(),
    )
}

#[test]
fn observe_mode_needs_efforts_and_never_commands() {
    let mut sup = observer();
    let q = [-1.5, 1.5, -0.7, -1.5, 1.5, -0.7];
    let e = sup.on_joint_state(0.0, 0.0, &q, None, None).unwrap_err();
    assert_eq!(e, Refusal::Control(ControlError::NoEffort));
    assert!(e.to_string().contains("`effort` field"), "{e}");
    assert_eq!(sup.counters().refused, 1);
    let e = sup
        .on_joint_state(0.0, 0.0, &q, None, Some(&[0.0; 5]))
        .unwrap_err();
    assert!(
        e.to_string().contains("expected 6 joint efforts, got 5"),
        "{e}"
    );
    let bad = [0.0, f64::NAN, 0.0, 0.0, 0.0, 0.0];
    let e = sup
        .on_joint_state(0.0, 0.0, &q, None, Some(&bad))
        .unwrap_err();
    assert!(
        e.to_string().contains("effort of joint 'left_joint_2'"),
        "{e}"
    );
    // Accepted with efforts; a silence makes the input stale without any command.
    let eff = [0.1; 6];
    sup.on_joint_state(0.0, 0.0, &q, None, Some(&eff)).unwrap();
    let step = sup
        .on_joint_state(0.001, 0.001, &q, None, Some(&eff))
        .unwrap();
    assert_eq!(
        step.answer.effort(),
        &eff,
        "the effort of the record is the measured one"
    );
    let tick = sup.on_tick(1.0);
    assert!(tick.went_stale && tick.safe_effort.is_none());
    assert!(sup.on_tick(2.0).safe_effort.is_none());
    // Nothing to command: trajectories are refused.
    let tr = Trajectory {
        start: None,
        joint_names: vec!["left_joint_1".into()],
        points: vec![TrajectoryPoint {
            time_from_start: 1.0,
            positions: vec![0.0],
            ..Default::default()
        }],
    };
    assert_eq!(
        sup.controller_mut().set_trajectory(&tr),
        Err(TrajectoryError::Observing)
    );
}

/// The offline pairing (`smcspo scenario … --mode observe`): the simulator's built-in computed
/// torque controller (20 Hz, as stiff as ours in contact) drives, our estimators observe.
fn offline(preset: &str, estimator: EstimatorKind, noise: bool) -> smcspo_core::metrics::Metrics {
    offline_at(preset, estimator, noise, None)
}

/// [`offline`] with jump rejection on (docs/noise.md).
fn offline_jump(preset: &str, estimator: EstimatorKind) -> smcspo_core::metrics::Metrics {
    offline_with(preset, estimator, true, None, true)
}

/// [`offline`] with the observer bandwidth λd (rad/s) of every joint set.
fn offline_at(
    preset: &str,
    estimator: EstimatorKind,
    noise: bool,
    lambda_d: Option<f64>,
) -> smcspo_core::metrics::Metrics {
    offline_with(preset, estimator, noise, lambda_d, false)
}

fn offline_with(
    preset: &str,
    estimator: EstimatorKind,
    noise: bool,
    lambda_d: Option<f64>,
    jump: bool,
) -> smcspo_core::metrics::Metrics {
    use smcspo_core::closed_loop::{self, LoopOptions};
    use smcspo_core::sim::PlantControlKind;
    let mut setup = scenario::setup(preset, None, None).unwrap();
    if let Some(l) = lambda_d {
        setup.control.design.lambda_d = l;
    }
    setup.control.jump_rejection.enabled = jump;
    let opts = LoopOptions {
        estimator: Some(estimator),
        noise: Some(noise),
        mode: Some(Mode::Observe),
        plant: Some(PlantControlKind::ComputedTorque),
        plant_bandwidth_hz: Some(20.0),
        ..Default::default()
    };
    let run = closed_loop::run(&setup, &opts).unwrap();
    assert_eq!(run.meta.mode, "observe/computed_torque 20 Hz");
    smcspo_core::metrics::compute_metrics(&run).unwrap()
}

#[test]
fn offline_observe_meets_the_targets_on_the_paper_arm_and_baxter() {
    for preset in ["IV", "baxter"] {
        for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
            let m = offline(preset, est, false);
            let (t, w, lag) = (
                m.torque_nrmse.unwrap(),
                m.wrench_nrmse.unwrap(),
                m.lag_s.unwrap(),
            );
            println!(
                "{preset} {}: torque {t:.4} wrench {w:.4} lag {lag:.3}",
                est.as_str()
            );
            assert!(
                t <= 0.05 && w <= 0.05 && lag <= 0.03,
                "{preset} {}: {m:?}",
                est.as_str()
            );
        }
    }
    // With the paper's encoder noise, on its arm.
    for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
        let t = offline("IV", est, true).torque_nrmse.unwrap();
        println!("IV {} with noise: torque {t:.4}", est.as_str());
        assert!(t <= 0.15, "{}: {t}", est.as_str());
    }
}

/// The noise trade-off on Baxter (docs/observe.md): the default λd = 120 rad/s misses the
/// noise target there (0.177); λd = 100 meets every target on both robots, the lag on its bound.
#[test]
fn at_a_lower_bandwidth_the_spo_meets_every_observe_target_on_both_robots() {
    for preset in ["IV", "baxter"] {
        let m = offline_at(preset, EstimatorKind::Spo, false, Some(100.0));
        let (t, w, lag) = (
            m.torque_nrmse.unwrap(),
            m.wrench_nrmse.unwrap(),
            m.lag_s.unwrap(),
        );
        let noisy = offline_at(preset, EstimatorKind::Spo, true, Some(100.0));
        let tn = noisy.torque_nrmse.unwrap();
        println!("{preset} λd 100: torque {t:.4} wrench {w:.4} lag {lag:.3}; with noise {tn:.4}");
        assert!(
            t <= 0.05 && w <= 0.05 && lag <= 0.03 + 1e-12 && tn <= 0.15,
            "{preset}"
        );
    }
    let default = offline("baxter", EstimatorKind::Spo, true)
        .torque_nrmse
        .unwrap();
    assert!(
        default > 0.15,
        "the default design misses it on Baxter ({default}): docs say so"
    );
}

/// With jump rejection the shipped design (λd = 120 rad/s) meets the noise target in observe
/// mode on both robots, both estimators, at the no-noise lag.
#[test]
fn with_jump_rejection_observe_meets_the_noise_target_on_both_robots() {
    for preset in ["IV", "baxter"] {
        for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
            let m = offline_jump(preset, est);
            let (t, lag) = (m.torque_nrmse.unwrap(), m.lag_s.unwrap());
            println!(
                "{preset} {} noise + jump rejection: torque {t:.4} lag {lag:.3}",
                est.as_str()
            );
            assert!(m.jump_rejection && m.noise);
            assert!(
                t <= 0.05 && lag <= 0.03 + 1e-12,
                "{preset} {}: {m:?}",
                est.as_str()
            );
        }
    }
}
