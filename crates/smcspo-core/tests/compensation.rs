//! Compensation of what the model lacks: the plant's joint friction and an unmodelled payload,
//! given to the controller, leave the estimate as good as on a plant equal to the model; a
//! tare at rest zeroes what is left, until the arm moves. The plant here is the simulator with
//! friction and with a payload merged into its own model (the controller keeps the URDF's).

mod common;

use smcspo_core::control::{estimator::EstimatorKind, ControlParams, Controller, TareError};
use smcspo_core::model::{Model, Payload};
use smcspo_core::params::PerJoint;
use smcspo_core::scenario::{self, Setup};
use smcspo_core::sim::World;

use common::issue_friction as friction;

/// 0.1 kg, 1 cm out along the tip's x, on every arm's tip link.
fn payloads(model: &Model) -> Vec<Payload> {
    model
        .chains
        .iter()
        .map(|c| Payload {
            link: c.tip_link.clone(),
            mass: 0.1,
            com: [0.01, 0.0, 0.0],
            inertia: [1e-5, 0.0, 0.0, 1e-5, 0.0, 1e-5],
        })
        .collect()
}

#[derive(Debug, Default)]
struct Figures {
    /// RMS of τ̂_ext − τ_ext over t ≥ 1 s over the peak |τ_ext|.
    torque_nrmse: f64,
    /// Largest |F̂| while no force acts, t ≥ 1 s (N).
    free_peak_n: f64,
}

#[derive(Default)]
struct Plant {
    plant_payload: bool,
    plant_friction: bool,
    /// The paper's encoder noise (held ±0.08°).
    noise: bool,
}

/// Closed loop at 1 kHz, no noise: the world is `plant`, the controller `setup`'s with `tweak`
/// applied; `each(t, ctl)` runs after every cycle.
fn run(
    setup: &Setup,
    plant: &Plant,
    tweak: impl FnOnce(&mut smcspo_core::control::ControlParams),
    duration: f64,
    mut each: impl FnMut(f64, &mut Controller, &mut Figures, bool),
) -> Figures {
    let mut sim = setup.sim.clone();
    sim.noise.enabled = plant.noise;
    if plant.plant_friction {
        sim.friction = friction();
    }
    let mut plant_model = setup.model.clone();
    if plant.plant_payload {
        plant_model
            .set_payloads(&payloads(&setup.model), "plant")
            .unwrap();
    }
    let mut world = World::new(plant_model, sim).unwrap();
    let mut control = setup.control.clone();
    tweak(&mut control);
    let mut ctl = Controller::new(setup.model.clone(), control).unwrap();
    let steps = (1e-3 / world.dt()).round() as usize;
    let (mut sq, mut count, mut peak) = (0.0, 0usize, 0.0f64);
    let mut fig = Figures::default();
    while world.time() < duration {
        let t = world.time();
        let q = world.measured_positions().to_vec();
        let v = world.velocities().to_vec();
        let out = ctl.update_measured(t, &q, Some(&v)).unwrap();
        let effort = out.effort.clone();
        let truth = world.truth();
        let free = !truth
            .arms
            .iter()
            .any(|a| a.contact_active || a.external_active);
        if t >= 1.0 {
            for (e, g) in out.tau_ext.iter().zip(&truth.external_torque) {
                sq += (e - g).powi(2);
                peak = peak.max(g.abs());
            }
            count += q.len();
            if free {
                for w in &out.wrench {
                    fig.free_peak_n = fig.free_peak_n.max(w.force.norm());
                }
            }
        }
        each(t, &mut ctl, &mut fig, free);
        world.set_command(&effort).unwrap();
        for _ in 0..steps {
            world.step().unwrap();
        }
    }
    fig.torque_nrmse = (sq / count.max(1) as f64).sqrt() / peak.max(1e-12);
    fig
}

#[test]
fn friction_compensation_takes_friction_out_of_the_estimate() {
    let setup = scenario::setup("IV", None, None).unwrap();
    for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
        let ideal = run(
            &setup,
            &Plant {
                plant_payload: false,
                plant_friction: false,
                ..Default::default()
            },
            |c| c.estimator = est,
            10.0,
            |_, _, _, _| {},
        );
        let plant = Plant {
            plant_payload: false,
            plant_friction: true,
            ..Default::default()
        };
        let raw = run(&setup, &plant, |c| c.estimator = est, 10.0, |_, _, _, _| {});
        let compensated = run(
            &setup,
            &plant,
            |c| {
                c.estimator = est;
                c.friction = friction();
            },
            10.0,
            |_, _, _, _| {},
        );
        println!(
            "{}: case IV torque NRMSE: model = plant {:.4}; friction unmodelled {:.4}, compensated {:.4}",
            est.as_str(),
            ideal.torque_nrmse,
            raw.torque_nrmse,
            compensated.torque_nrmse
        );
        // The model's friction at θ̂̇ is not the plant's at q̇: a residual near velocity
        // reversals, where the smoothed Coulomb term is steep.
        assert!(
            raw.torque_nrmse > 3.0 * compensated.torque_nrmse,
            "friction shows in the estimate unless compensated: {} vs {}",
            raw.torque_nrmse,
            compensated.torque_nrmse
        );
        assert!(
            compensated.torque_nrmse <= 0.05 && ideal.torque_nrmse <= 0.05,
            "{}: compensated {} vs ideal {}",
            est.as_str(),
            compensated.torque_nrmse,
            ideal.torque_nrmse
        );
    }
}

#[test]
fn a_known_payload_leaves_no_false_force_in_free_motion() {
    let setup = scenario::setup("I", None, None).unwrap();
    let plant = Plant {
        plant_payload: true,
        plant_friction: false,
        ..Default::default()
    };
    let raw = run(&setup, &plant, |_| {}, 6.0, |_, _, _, _| {});
    let known = run(
        &setup,
        &plant,
        |c| c.payload = payloads(&setup.model),
        6.0,
        |_, _, _, _| {},
    );
    println!(
        "case I, 0.1 kg payloads: false force peak {:.4} N unmodelled, {:.4} N given",
        raw.free_peak_n, known.free_peak_n
    );
    // 0.1 kg hangs with 0.98 N.
    assert!(raw.free_peak_n > 0.5, "{}", raw.free_peak_n);
    assert!(known.free_peak_n < 0.02, "{}", known.free_peak_n);
}

#[test]
fn a_tare_at_rest_zeroes_the_payload_until_the_arm_moves() {
    // Case I with its motion 3 s late: at rest until then (a tare needs 2 s at rest).
    let setup = case_i_delayed(3.0);
    let plant = Plant {
        plant_payload: true,
        plant_friction: false,
        ..Default::default()
    };
    let (mut before, mut after_tare, mut moving) = (0.0f64, 0.0f64, 0.0f64);
    let mut refusals = Vec::new();
    let (mut tared, mut tried_moving) = (false, false);
    run(
        &setup,
        &plant,
        |_| {},
        7.0,
        |t, ctl, _, _| {
            let f = ctl
                .output()
                .wrench
                .iter()
                .fold(0.0f64, |m, w| m.max(w.force.norm()));
            if t < 0.05 {
                // Too early: not settled for a window.
                if let Err(e) = ctl.tare() {
                    refusals.push(e);
                }
            } else if (1.0..2.5).contains(&t) {
                before = before.max(f);
            } else if t >= 2.5 && !tared {
                tared = true;
                ctl.tare().unwrap();
            } else if (2.501..3.0).contains(&t) {
                after_tare = after_tare.max(f);
            } else if t > 4.0 {
                moving = moving.max(f);
                if !tried_moving {
                    tried_moving = true;
                    refusals.push(ctl.tare().unwrap_err());
                }
            }
        },
    );
    println!(
        "payload unmodelled: |F̂| at rest {before:.4} N, after a tare {after_tare:.2e} N, moving {moving:.4} N"
    );
    assert!(before > 0.5, "{before}");
    assert!(
        after_tare <= 0.1 * before.min(1.0) && after_tare < 0.01,
        "{after_tare}"
    );
    assert!(
        moving > 0.1,
        "a tare cannot follow the payload's moving gravity: {moving}"
    );
    assert!(
        matches!(refusals[0], TareError::NotSettled { .. }),
        "{refusals:?}"
    );
    let last = refusals.last().unwrap();
    assert!(
        matches!(last, TareError::Moving { .. }) && last.to_string().contains("is moving: joint '"),
        "{last}"
    );
}

/// Case I's references `delay_s` late (at rest until then).
fn case_i_delayed(delay_s: f64) -> Setup {
    let mut setup = scenario::setup("I", None, None).unwrap();
    for r in setup.control.reference.values_mut() {
        for m in &mut r.moves {
            m.start_s += delay_s;
        }
    }
    setup
}

#[test]
fn at_rest_means_stopped_not_slow() {
    // The paper's noise at rest moves the reading by up to 2.8 mrad at each draw and the arm,
    // chasing it, by up to 12 mrad: a tare tried every 50 ms over 20 s is accepted every time,
    // for 3 seeds. With `tare_max_speed` 0 every try is refused, giving the mean speed seen.
    let plant = Plant {
        plant_payload: true,
        noise: true,
        ..Default::default()
    };
    let (mut tried, mut refused, mut fastest) = (0, 0, 0.0f64);
    for seed in 0..3 {
        let mut setup = case_i_delayed(60.0);
        setup.sim.noise.seed = seed;
        for max in [None, Some(0.0)] {
            let tweak = |c: &mut ControlParams| {
                if let Some(m) = max {
                    c.tare_max_speed = m;
                }
            };
            run(&setup, &plant, tweak, 20.0, |t, ctl, _, _| {
                let k = (t * 1e3).round() as u64;
                if k >= 1200 && k.is_multiple_of(50) {
                    match (ctl.tare(), max) {
                        (Ok(()), None) => tried += 1,
                        (Err(TareError::Moving { speed, .. }), Some(_)) => {
                            fastest = fastest.max(speed.abs())
                        }
                        (r, _) => {
                            refused += 1;
                            println!("t = {t}: {r:?}");
                        }
                    }
                }
            });
        }
    }
    println!(
        "at rest with the paper's noise, 3 seeds: {refused} of {} tares refused; fastest mean \
         speed over tare_rest_s {fastest:.5} rad/s",
        tried + refused
    );
    assert!(tried > 900 && refused == 0);
    assert!(fastest > 0.0 && fastest < 0.5 * ControlParams::default().tare_max_speed);

    // Case I's rise on a frictional plant with the payload unmodelled: it still creeps at 9 s
    // (a tare then drifts away), slowly enough for a mean speed over 0.2 s to pass it; it has
    // stopped by 11.5 s.
    let plant = Plant {
        plant_payload: true,
        plant_friction: true,
        ..Default::default()
    };
    // Tried every 0.1 s from 9 s until one is taken (the tare then stays).
    let (mut at_9, mut taken, mut after) = (None, None, 0.0f64);
    run(
        &case_i_delayed(0.0),
        &plant,
        |_| {},
        12.0,
        |t, ctl, _, _| {
            let k = (t * 1e3).round() as u64;
            if taken.is_some() {
                let f = ctl.output().wrench.iter().map(|w| w.force.norm());
                after = f.fold(after, f64::max);
            }
            if k >= 9000 && k.is_multiple_of(100) && taken.is_none() {
                match ctl.tare() {
                    Ok(()) => taken = Some(t),
                    Err(e) if k == 9000 => at_9 = Some(e),
                    Err(_) => {}
                }
            }
        },
    );
    println!(
        "frictional plant after case I's rise: at 9 s {at_9:?}; first tare taken at {taken:?} s, \
         |F̂| after it until 12 s at most {after:.4} N"
    );
    match &at_9 {
        Some(e @ TareError::Moving { speed, max, .. }) => {
            assert!(e.to_string().contains("is moving: joint '"), "{e}");
            // Under the 20 mrad/s that a mean speed over 0.2 s has to allow for the noise.
            assert!(speed.abs() > *max && speed.abs() < 0.02, "{e}");
        }
        other => panic!("at 9 s: {other:?}"),
    }
    assert!(taken.is_some_and(|t| t <= 11.5), "{taken:?}");
    // It still creeps, below the limit, and the tared force follows slowly.
    assert!(after < 0.1, "{after}");
}

#[test]
fn bad_compensation_parameters_are_refused_by_name() {
    let setup = scenario::setup("I", None, None).unwrap();
    let refuse = |tweak: &dyn Fn(&mut smcspo_core::control::ControlParams)| {
        let mut c = setup.control.clone();
        tweak(&mut c);
        Controller::new(setup.model.clone(), c)
            .err()
            .expect("refused")
            .to_string()
    };
    assert_eq!(
        refuse(&|c| c.friction.viscous = PerJoint::List(vec![0.1, -0.05, 0.0])),
        "control.friction.viscous[1]: must be non-negative, got -0.05"
    );
    assert_eq!(
        refuse(&|c| c.friction.coulomb = PerJoint::List(vec![0.1; 4])),
        "control.friction.coulomb: expected a scalar, 6 values (all joints) or 3 per arm, got 4"
    );
    let p = payloads(&setup.model);
    assert_eq!(
        refuse(&|c| {
            c.payload = p.clone();
            c.payload[1].mass = -1.0;
        }),
        "control.payload[1]: mass -1 must be positive"
    );
    assert_eq!(
        refuse(&|c| {
            c.payload = p.clone();
            c.payload[0].link = "left_gripper".into();
        }),
        "control.payload[0].link: no link 'left_gripper' in the model"
    );
    assert_eq!(
        refuse(&|c| c.tare_window_s = 0.0),
        "control.tare_window_s: must be in [0.001, 10], got 0"
    );
}
