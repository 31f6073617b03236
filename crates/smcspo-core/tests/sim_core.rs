//! The simulated world: integrator accuracy (energy), determinism, noise, contact, external
//! profiles, command handling, divergence, saturation, geometry, and a speed check (ignored).

use nalgebra::Vector3;
use smcspo_core::model::{self, ChainData, Model};
use smcspo_core::sim::{
    envelope, Case, ExternalForce, ForceFrame, Integrator, PerJoint, SimError, SimParams, Start,
    World,
};
use std::f64::consts::FRAC_PI_4;

/// The paper's arm at home (params/scenarios/*.yaml): link 1 down, link 2 towards the other arm,
/// the hand 45° down.
const HOME: [f64; 3] = [
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
];

/// The paper's case II trigger: joint 1 past 36.5°.
const CASE_II_TRIGGER_RAD: f64 = 36.5 * std::f64::consts::PI / 180.0;

/// Geometry of the URDF (docs/geometry.md): bases at x = ∓BASE_X, z = 0.4; 0.2 m links; 2 cm pads.
const BASE_X: f64 = 0.4818;
const PAD: f64 = 0.02;

/// Left tip x in the reference pose `r` (links 2, 3 keep their home orientation, hand 45° down).
fn left_tip_x(r: f64) -> f64 {
    -BASE_X + 0.2 * r.sin() + 0.2 + 0.2 * FRAC_PI_4.cos()
}

fn dual_arm() -> Model {
    let path = smcspo_core::data::source_dir().join("urdf/dual_arm.urdf");
    model::load_file(
        &path,
        &[("left", "left_ee"), ("right", "right_ee")],
        model::GRAVITY,
    )
    .unwrap()
}

fn world(params: SimParams) -> World {
    World::new(dual_arm(), params).unwrap()
}

/// The reference's shape: joint 1 by +r, joint 2 by −r from home, for both arms.
fn reference_pose(r: f64) -> Vec<f64> {
    let arm = [HOME[0] + r, HOME[1] - r, HOME[2]];
    [arm, arm].concat()
}

/// Gravity-compensating command at `q` (both arms).
/// `n` steps, each with the gravity torques of the current state as the command.
fn hold_gravity(w: &mut World, m: &Model, n: usize) {
    for _ in 0..n {
        let tau = gravity_command(m, w.positions());
        w.set_command(&tau).unwrap();
        w.step().unwrap();
    }
}

fn gravity_command(m: &Model, q: &[f64]) -> Vec<f64> {
    let mut out = Vec::new();
    for (i, c) in m.chains.iter().enumerate() {
        let mut d = ChainData::new(c);
        out.extend_from_slice(model::gravity(c, &mut d, &q[3 * i..3 * i + 3]).as_slice());
    }
    out
}

/// Run the free (zero-torque, frictionless, contact-free) arm for `duration` and return
/// `max |E(t) − E(0)| / max KE(t)`: the energy error relative to the energy that is exchanged.
fn free_energy_drift(integrator: Integrator, dt: f64, duration: f64) -> f64 {
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.integrator = integrator;
    p.dt = dt;
    p.noise.enabled = false;
    let mut w = world(p);
    let e0 = w.energy();
    let (mut err, mut ke_max) = (0.0f64, 0.0f64);
    let steps = (duration / dt).round() as usize;
    for _ in 0..steps {
        w.step().unwrap();
        err = err.max((w.energy() - e0).abs());
        ke_max = ke_max.max(w.kinetic_energy());
    }
    assert!(
        ke_max > 0.5,
        "the arm should fall and swing, KE max {ke_max}"
    );
    println!("{integrator:?}, dt {dt}, {duration} s: max |dE| = {err:.3e} J, max KE = {ke_max:.3} J, relative {:.3e}", err / ke_max);
    err / ke_max
}

#[test]
fn rk4_conserves_energy() {
    // Measured over 5 s of free chaotic swinging (KE up to 2.2 J): 3.6e-7 of the peak KE at
    // 1 kHz, 2.5e-8 at 2 kHz.
    let drift = free_energy_drift(Integrator::Rk4, 0.001, 5.0);
    let fine = free_energy_drift(Integrator::Rk4, 0.0005, 5.0);
    assert!(drift < 1e-6, "RK4 relative energy drift {drift:e}");
    // Fourth order: halving dt divides the error by ~16.
    assert!(drift / fine > 8.0, "RK4 order: {drift:e} → {fine:e}");
}

#[test]
fn semi_implicit_energy_error_is_first_order_and_bounded() {
    // Semi-implicit Euler in (q, q̇) is not symplectic when M depends on q, so the error is
    // O(dt) but accumulates: measured 0.11 of the peak KE over 5 s at 1 kHz (and about the same
    // at 2 kHz, because the chaotic trajectories part after ~1.5 s). Over the first second the
    // first order shows: 2.6e-2 at 1 kHz, 1.4e-2 at 2 kHz.
    let drift = free_energy_drift(Integrator::SemiImplicit, 0.001, 5.0);
    assert!(drift < 0.2, "semi-implicit relative energy drift {drift:e}");
    let coarse = free_energy_drift(Integrator::SemiImplicit, 0.001, 1.0);
    let fine = free_energy_drift(Integrator::SemiImplicit, 0.0005, 1.0);
    assert!(
        coarse / fine > 1.6,
        "semi-implicit order: {coarse:e} → {fine:e}"
    );
}

/// A busy run: contact on, a time-triggered external force, friction, noise, a changing command.
fn busy_params(seed: u64) -> SimParams {
    let mut p = smcspo_core::scenario::preset_sim(Case::III).unwrap();
    p.noise.seed = seed;
    p.friction.viscous = PerJoint::Scalar(0.01);
    p.friction.coulomb = PerJoint::Scalar(0.005);
    // Start both arms overlapping so that the contact is exercised from the first step.
    let q = reference_pose(0.73);
    p.initial_positions
        .insert("left".into(), PerJoint::List(q[..3].to_vec()));
    p.initial_positions
        .insert("right".into(), PerJoint::List(q[3..].to_vec()));
    p.external.push(ExternalForce {
        link: "right_ee".into(),
        frame: ForceFrame::Link,
        point: [0.0; 3],
        force: [0.0, 0.0, -2.0],
        torque: [0.0; 3],
        start: Start::Time { time_s: 0.1 },
        ramp_s: 0.2,
        duration_s: None,
    });
    p
}

fn run_busy(w: &mut World, steps: usize) {
    let m = w.model().clone();
    for k in 0..steps {
        let mut tau = gravity_command(&m, w.positions());
        tau[0] += 0.3 * (k as f64 * 0.01).sin();
        w.set_command(&tau).unwrap();
        w.step().unwrap();
    }
}

fn bits(x: &[f64]) -> Vec<u64> {
    x.iter().map(|v| v.to_bits()).collect()
}

#[test]
fn runs_are_bit_identical_for_the_same_seed_and_differ_for_another() {
    let mut a = world(busy_params(0));
    let mut b = world(busy_params(0));
    let mut c = world(busy_params(1));
    for w in [&mut a, &mut b, &mut c] {
        run_busy(w, 1500);
    }
    assert_eq!(bits(a.positions()), bits(b.positions()));
    assert_eq!(bits(a.velocities()), bits(b.velocities()));
    assert_eq!(bits(a.measured_positions()), bits(b.measured_positions()));
    assert_eq!(
        bits(&a.truth().external_torque),
        bits(&b.truth().external_torque)
    );
    // The seed changes the noise only: same true state, different measurements.
    assert_eq!(bits(a.positions()), bits(c.positions()));
    assert_ne!(bits(a.measured_positions()), bits(c.measured_positions()));
    // reset() replays the same run.
    let end = (bits(a.positions()), bits(a.measured_positions()));
    a.reset();
    assert_eq!(a.step_count(), 0);
    assert_eq!(a.time(), 0.0);
    run_busy(&mut a, 1500);
    assert_eq!(end, (bits(a.positions()), bits(a.measured_positions())));
}

#[test]
fn noise_is_uniform_bounded_and_held() {
    let p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    let (a, hold) = (p.noise.amplitude_rad, p.noise.hold_s);
    assert_eq!(a, 0.0013962634);
    let mut w = world(p);
    let m = w.model().clone();
    let n = w.positions().len();
    let mut windows: Vec<Vec<f64>> = Vec::new();
    let mut prev: Option<Vec<f64>> = None;
    for k in 0..=20_000u64 {
        if k > 0 {
            let tau = gravity_command(&m, w.positions());
            w.set_command(&tau).unwrap();
            w.step().unwrap();
        }
        let noise: Vec<f64> = w
            .measured_positions()
            .iter()
            .zip(w.positions())
            .map(|(m, q)| m - q)
            .collect();
        for x in &noise {
            assert!(x.abs() <= a * (1.0 + 1e-9), "noise {x} exceeds {a}");
        }
        // With dt = 1 ms and hold = 0.1 s the values change exactly every 100 steps.
        let boundary = k % 100 == 0;
        match &prev {
            Some(pv) if !boundary => {
                for (x, y) in noise.iter().zip(pv) {
                    assert!(
                        (x - y).abs() < 1e-15,
                        "noise changed inside a hold window at step {k}"
                    );
                }
            }
            _ => windows.push(noise.clone()),
        }
        prev = Some(noise);
    }
    assert_eq!(windows.len(), (20.0 / hold) as usize + 1);
    // Independent per joint and per window, spread over the whole range.
    let all: Vec<f64> = windows.iter().flatten().copied().collect();
    assert_eq!(all.len(), windows.len() * n);
    let max = all.iter().cloned().fold(f64::MIN, f64::max);
    let min = all.iter().cloned().fold(f64::MAX, f64::min);
    assert!(max > 0.95 * a && min < -0.95 * a, "range [{min}, {max}]");
    let mean = all.iter().sum::<f64>() / all.len() as f64;
    let var = all.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / all.len() as f64;
    assert!(mean.abs() < 0.1 * a, "mean {mean}");
    assert!(
        (var / (a * a / 3.0) - 1.0).abs() < 0.15,
        "variance {var} vs a²/3"
    );
    for wv in &windows {
        assert!(wv.windows(2).all(|p| p[0] != p[1]), "joints share a draw");
    }
}

#[test]
fn noise_can_be_switched_off() {
    let mut p = SimParams::default();
    p.noise.enabled = false;
    let w = world(p);
    assert_eq!(w.measured_positions(), w.positions());
}

/// Independent τ_ext = Jᵀ [F; N] and ee-frame wrench from the world-frame ground truth.
fn check_truth_against_jacobian(w: &World) {
    let m = w.model();
    let q = w.positions();
    let t = w.truth();
    for (i, c) in m.chains.iter().enumerate() {
        let mut d = ChainData::new(c);
        let j = model::jacobian(c, &mut d, &q[3 * i..3 * i + 3]).clone();
        let ww = t.arms[i].wrench_world;
        for col in 0..3 {
            let expected: f64 = (0..3)
                .map(|k| j[(k, col)] * ww.force[k] + j[(k + 3, col)] * ww.torque[k])
                .sum();
            let got = t.external_torque[3 * i + col];
            assert!(
                (got - expected).abs() < 1e-12,
                "{}: τ_ext[{col}] {got} vs {expected}",
                c.name
            );
        }
        let rt = d.o_m_tip.rot.transpose();
        assert!((t.arms[i].wrench_ee.force - rt * ww.force).norm() < 1e-12);
        assert!((t.arms[i].wrench_ee.torque - rt * ww.torque).norm() < 1e-12);
    }
}

#[test]
fn contact_is_zero_apart_and_equal_and_opposite_in_contact() {
    let p = smcspo_core::scenario::preset_sim(Case::III).unwrap();
    let c = p.contact.clone();
    let mut w = world(p);
    // Home: tips 0.28 m apart.
    assert!((left_tip_x(0.0) + 0.1404).abs() < 1e-4);
    for a in &w.truth().arms {
        assert!(!a.contact_active);
        assert_eq!(a.contact_force_n, 0.0);
        assert_eq!(a.wrench_world.force, Vector3::zeros());
    }
    assert!(w.truth().external_torque.iter().all(|&x| x == 0.0));
    // Overlap at rest: F = k δ^1.5 along the line of centres (x), pushing the arms apart.
    let r = 42f64.to_radians();
    let q = reference_pose(r);
    w.set_state(&q, &[0.0; 6]).unwrap();
    let delta = 2.0 * PAD - 2.0 * (-left_tip_x(r));
    let f = c.stiffness * delta.powf(c.exponent);
    let t = w.truth().clone();
    for a in &t.arms {
        assert!(a.contact_active);
        assert!(
            (a.penetration_m - delta).abs() < 1e-12,
            "{} vs {delta}",
            a.penetration_m
        );
        assert!(
            (a.contact_force_n - f).abs() < 1e-9,
            "{} vs {f}",
            a.contact_force_n
        );
        assert_eq!(a.wrench_world.torque, Vector3::zeros());
    }
    let (fl, fr) = (t.arms[0].wrench_world.force, t.arms[1].wrench_world.force);
    assert!(
        (fl + fr).norm() < 1e-15,
        "not equal and opposite: {fl} {fr}"
    );
    assert!(fl.x < 0.0 && (fl.x + f).abs() < 1e-9 && fl.y.abs() < 1e-12 && fl.z.abs() < 1e-9);
    check_truth_against_jacobian(&w);
    // Separating fast: damping would pull, the force is clamped at zero instead.
    let mut v = vec![0.0; 6];
    v[0] = -1.0; // left joint 1 backwards: the left tip moves away in −x
    v[3] = -1.0;
    w.set_state(&q, &v).unwrap();
    for a in &w.truth().arms {
        assert!(a.contact_active);
        assert_eq!(a.contact_force_n, 0.0);
    }
    // Approaching: damping adds to the force.
    w.set_state(&q, &[0.3, 0.0, 0.0, 0.3, 0.0, 0.0]).unwrap();
    assert!(w.truth().arms[0].contact_force_n > f);
}

#[test]
fn contact_only_ever_pushes_during_a_collision() {
    // Drive both arms into each other with gravity compensation plus a push on joint 1.
    let mut w = world(smcspo_core::scenario::preset_sim(Case::IV).unwrap());
    let m = w.model().clone();
    let (mut touched, mut released, mut peak) = (false, false, 0.0f64);
    for k in 0..4000 {
        let mut tau = gravity_command(&m, w.positions());
        let push = if k < 2000 { 0.25 } else { -0.25 };
        tau[0] += push;
        tau[3] += push;
        w.set_command(&tau).unwrap();
        w.step().unwrap();
        let t = w.truth();
        let (fl, fr) = (t.arms[0].wrench_world.force, t.arms[1].wrench_world.force);
        assert!((fl + fr).norm() <= 1e-12 * fl.norm().max(1.0));
        // Left ee centre → right ee centre.
        let mut d = ChainData::new(&m.chains[0]);
        let pl = model::ee_position(&m.chains[0], &mut d, &w.positions()[..3]);
        let mut d = ChainData::new(&m.chains[1]);
        let pr = model::ee_position(&m.chains[1], &mut d, &w.positions()[3..]);
        assert!(
            fl.dot(&(pr - pl)) <= 0.0,
            "contact pulls the left arm at step {k}"
        );
        if t.arms[0].contact_force_n > 0.0 {
            touched = true;
            check_truth_against_jacobian(&w);
        }
        if touched && !t.arms[0].contact_active {
            released = true;
        }
        peak = peak.max(t.arms[0].contact_force_n);
    }
    assert!(
        touched && released,
        "touched {touched}, released {released}"
    );
    println!("peak contact force with a 0.25 N·m push: {peak:.3} N");
}

#[test]
fn external_force_starts_on_time_and_ramps() {
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.noise.enabled = false;
    p.external.push(ExternalForce {
        link: "left_ee".into(),
        point: [0.0; 3],
        frame: ForceFrame::World,
        force: [1.0, 0.0, -2.0],
        torque: [0.0, 0.3, 0.0],
        start: Start::Time { time_s: 0.5 },
        ramp_s: 0.2,
        duration_s: Some(1.0),
    });
    let mut w = world(p);
    let m = w.model().clone();
    let mut samples = Vec::new();
    for _ in 0..2000 {
        let tau = gravity_command(&m, w.positions());
        w.set_command(&tau).unwrap();
        w.step().unwrap();
        let t = w.time();
        let a = w.truth().arms[0];
        let s = envelope(t - 0.5, 0.2, Some(1.0));
        assert!((a.wrench_world.force - Vector3::new(1.0, 0.0, -2.0) * s).norm() < 1e-12);
        assert!((a.wrench_world.torque - Vector3::new(0.0, 0.3, 0.0) * s).norm() < 1e-12);
        assert_eq!(a.external_active, s > 0.0, "t = {t}");
        assert!(!w.truth().arms[1].external_active);
        samples.push((t, s));
        if w.step_count().is_multiple_of(97) {
            check_truth_against_jacobian(&w);
        }
    }
    let at = |t: f64| {
        samples
            .iter()
            .find(|(ts, _)| (ts - t).abs() < 1e-9)
            .unwrap()
            .1
    };
    assert_eq!(at(0.5), 0.0);
    assert!((at(0.6) - 0.5).abs() < 1e-9);
    assert_eq!(at(0.7), 1.0);
    assert_eq!(at(1.5), 1.0);
    assert!((at(1.6) - 0.5).abs() < 1e-9);
    assert_eq!(at(1.7), 0.0);
}

#[test]
fn case_ii_force_triggers_on_joint_1_and_latches() {
    let mut p = smcspo_core::scenario::preset_sim(Case::IIForce).unwrap();
    p.noise.enabled = false;
    let mut w = world(p);
    let m = w.model().clone();
    let hold = |w: &mut World, n: usize| hold_gravity(w, &m, n);
    hold(&mut w, 100);
    assert!(w.truth().arms.iter().all(|a| !a.external_active));
    // Left joint 1 past 36.5° (relative), right arm still below: only the left one triggers.
    let mut q = reference_pose(CASE_II_TRIGGER_RAD + 0.01);
    q[3..].copy_from_slice(&reference_pose(CASE_II_TRIGGER_RAD - 0.01)[3..]);
    w.set_state(&q, &[0.0; 6]).unwrap();
    let t0 = w.time();
    hold(&mut w, 100); // half the 0.2 s ramp
    let t = w.truth();
    assert!(t.arms[0].external_active && !t.arms[1].external_active);
    assert!((w.time() - t0 - 0.1).abs() < 1e-12);
    // Half of 2 N along the ee frame's −z, whatever link 3's orientation.
    assert!((t.arms[0].wrench_ee.force - Vector3::new(0.0, 0.0, -1.0)).norm() < 1e-9);
    check_truth_against_jacobian(&w);
    // Latched: back below the threshold, still on (and now at full strength).
    let q = reference_pose(0.0);
    w.set_state(&q, &[0.0; 6]).unwrap();
    hold(&mut w, 150);
    let t = w.truth().clone();
    assert!(t.arms[0].external_active && !t.arms[1].external_active);
    assert!((t.arms[0].wrench_ee.force - Vector3::new(0.0, 0.0, -2.0)).norm() < 1e-9);
    // At home, 2 N along ee −z = (−√½, 0, −√½) (down and back, perpendicular to the hand):
    // τ_j = −(r_j × F)·y about each joint's −y axis, r_j from joint j to the tip.
    w.set_state(&reference_pose(0.0), &[0.0; 6]).unwrap();
    let c = FRAC_PI_4.cos() * 0.2;
    let f = [-2.0 * FRAC_PI_4.cos(), -2.0 * FRAC_PI_4.sin()]; // (x, z)
    let lever = |rx: f64, rz: f64| -(rz * f[0] - rx * f[1]);
    let want = [lever(0.2 + c, -0.2 - c), lever(0.2 + c, -c), lever(c, -c)];
    let tau = &w.truth().external_torque;
    assert!((want[2] + 0.4).abs() < 1e-12);
    for (got, want) in tau[..3].iter().zip(want) {
        assert!((got - want).abs() < 1e-9, "{tau:?} vs {want}");
    }
    assert!((want[0] + 0.9657).abs() < 1e-4 && (want[1] + 0.6828).abs() < 1e-4);
    // reset() un-latches.
    w.reset();
    hold(&mut w, 10);
    assert!(w.truth().arms.iter().all(|a| !a.external_active));
}

#[test]
fn gravity_compensation_holds_the_arm_still() {
    for integrator in [Integrator::Rk4, Integrator::SemiImplicit] {
        let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
        p.integrator = integrator;
        let mut w = world(p);
        let m = w.model().clone();
        let q0 = w.positions().to_vec();
        for _ in 0..2000 {
            let tau = gravity_command(&m, w.positions());
            w.set_command(&tau).unwrap();
            w.step().unwrap();
        }
        for (q, q0) in w.positions().iter().zip(&q0) {
            assert!(
                (q - q0).abs() < 1e-9,
                "{integrator:?}: drifted to {q} from {q0}"
            );
        }
        assert!(w.velocities().iter().all(|v| v.abs() < 1e-9));
        assert!(w.truth().external_torque.iter().all(|&x| x == 0.0));
    }
}

#[test]
fn bad_commands_are_rejected_and_the_previous_one_kept() {
    let mut w = world(SimParams::default());
    let good = [0.1, 0.2, 0.3, -0.1, -0.2, -0.3];
    w.set_command(&good).unwrap();
    assert!(matches!(
        w.set_command(&[1.0; 5]),
        Err(SimError::Length {
            expected: 6,
            got: 5,
            ..
        })
    ));
    assert_eq!(w.command(), &good);
    let mut bad = good;
    bad[4] = f64::NAN;
    let e = w.set_command(&bad).unwrap_err();
    assert!(e.to_string().contains("right_joint_2"), "{e}");
    bad[4] = f64::INFINITY;
    assert!(w.set_command(&bad).is_err());
    assert_eq!(w.command(), &good);
    assert_eq!(w.truth().applied_effort, good);
    // Held between calls.
    w.step().unwrap();
    w.step().unwrap();
    assert_eq!(w.command(), &good);
}

#[test]
fn a_non_finite_state_stops_the_world() {
    let p = SimParams {
        effort_saturation: false,
        ..SimParams::default()
    };
    let mut w = world(p);
    w.step().unwrap();
    let q = w.positions().to_vec();
    let v = w.velocities().to_vec();
    w.set_command(&[1e308, 0.0, 0.0, 0.0, 0.0, 0.0]).unwrap();
    let e = w.step().unwrap_err();
    assert!(matches!(e, SimError::Diverged { step: 1, .. }), "{e}");
    assert_eq!(w.positions(), &q[..]);
    assert_eq!(w.velocities(), &v[..]);
    assert_eq!(w.step_count(), 1);
    assert!(w
        .positions()
        .iter()
        .chain(w.measured_positions())
        .all(|x| x.is_finite()));
    assert!(matches!(w.step(), Err(SimError::Frozen { .. })));
    assert_eq!(w.frozen_at(), Some(0.001));
    w.reset();
    w.step().unwrap();
}

#[test]
fn commands_saturate_at_the_urdf_effort_limits() {
    let big = [100.0, -100.0, 5.0, 10.5, -10.0, 0.0];
    let mut w = world(SimParams::default());
    let lim: Vec<f64> = w
        .model()
        .chains
        .iter()
        .flat_map(|c| c.joints.iter().map(|j| j.limits.effort))
        .collect();
    assert_eq!(lim, [10.0; 6]);
    w.set_command(&big).unwrap();
    assert_eq!(w.command(), &[10.0, -10.0, 5.0, 10.0, -10.0, 0.0]);
    assert_eq!(
        w.truth().applied_effort,
        [10.0, -10.0, 5.0, 10.0, -10.0, 0.0]
    );
    let p = SimParams {
        effort_saturation: false,
        ..SimParams::default()
    };
    let mut w = world(p);
    w.set_command(&big).unwrap();
    assert_eq!(w.command(), &big);
}

#[test]
fn viscous_friction_dissipates_energy() {
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.friction.viscous = PerJoint::List(vec![0.02, 0.02, 0.01]);
    let mut w = world(p);
    let mut e = w.energy();
    for _ in 0..2000 {
        w.step().unwrap();
        let e1 = w.energy();
        assert!(e1 <= e + 1e-12, "energy grew from {e} to {e1}");
        e = e1;
        let tf = &w.truth().friction_torque;
        assert!((tf[2] + 0.01 * w.velocities()[2]).abs() < 1e-15);
    }
}

#[test]
fn geometry_matches_docs() {
    let m = dual_arm();
    let tip = |q: &[f64]| {
        let mut out = Vec::new();
        for (i, c) in m.chains.iter().enumerate() {
            let mut d = ChainData::new(c);
            out.push(model::ee_position(c, &mut d, &q[3 * i..3 * i + 3]));
        }
        out
    };
    // Bases at x = ∓0.4818, z = 0.4; q = 0 stretches each arm towards the other.
    let zero = tip(&[0.0; 6]);
    assert!(
        (zero[0] - Vector3::new(-BASE_X + 0.6, 0.0, 0.4)).norm() < 1e-12,
        "{}",
        zero[0]
    );
    assert!(
        (zero[1] - Vector3::new(BASE_X - 0.6, 0.0, 0.4)).norm() < 1e-12,
        "{}",
        zero[1]
    );
    // Home [-π/2, π/2, -π/4]: tips at x = ∓0.1404, z = 0.0586.
    let c = 0.2 * FRAC_PI_4.cos();
    let home = tip(&reference_pose(0.0));
    assert!(
        (home[0] - Vector3::new(-BASE_X + 0.2 + c, 0.0, 0.2 - c)).norm() < 1e-12,
        "{}",
        home[0]
    );
    assert!(
        (home[1] - Vector3::new(BASE_X - 0.2 - c, 0.0, 0.2 - c)).norm() < 1e-12,
        "{}",
        home[1]
    );
    assert!((home[0].x + 0.1404).abs() < 1e-4 && (home[0].z - 0.0586).abs() < 1e-4);
    // A positive angle raises a link: joint 3 up from home lifts both tips.
    let mut q = reference_pose(0.0);
    q[2] += 0.1;
    q[5] += 0.1;
    let up = tip(&q);
    assert!(up[0].z > home[0].z && up[1].z > home[1].z);
    // The reference pose keeps links 2 and 3 at their home orientation:
    // tip x = base + 0.2 sin r + 0.2 + 0.2 cos 45°, z = 0.4 − 0.2 cos r − 0.2 sin 45°.
    for r in [0.1f64, 0.4, 0.7, FRAC_PI_4] {
        let t = tip(&reference_pose(r));
        assert!((t[0].x - left_tip_x(r)).abs() < 1e-12);
        assert!((t[0].z - (0.4 - 0.2 * r.cos() - c)).abs() < 1e-12);
        assert!((t[1].x + t[0].x).abs() < 1e-12 && (t[1].z - t[0].z).abs() < 1e-12);
    }
    // The 2 cm pads touch when the left tip reaches x = −0.02: r* = 37.0°; at 45° the
    // reference would overlap them by 42 mm.
    let r_touch = ((-PAD - left_tip_x(0.0)) / 0.2).asin();
    assert!(
        (r_touch.to_degrees() - 37.0).abs() < 0.05,
        "{}",
        r_touch.to_degrees()
    );
    let at45 = tip(&reference_pose(FRAC_PI_4));
    assert!((2.0 * PAD - (at45[1].x - at45[0].x) - 0.042).abs() < 5e-4);
    let mut w = world(smcspo_core::scenario::preset_sim(Case::III).unwrap());
    for (dr, touching) in [(-1e-4, false), (1e-4, true)] {
        w.set_state(&reference_pose(r_touch + dr), &[0.0; 6])
            .unwrap();
        assert_eq!(w.truth().arms[0].contact_active, touching);
    }
    // The right arm's frames mirror the left's: ee x points to −x, ee −z down and outwards.
    let mut d = ChainData::new(&m.chains[1]);
    model::forward_kinematics(&m.chains[1], &mut d, &HOME);
    let s = FRAC_PI_4.cos();
    assert!((d.o_m_tip.rot * Vector3::x() - Vector3::new(-s, 0.0, -s)).norm() < 1e-12);
    assert!((d.o_m_tip.rot * -Vector3::z() - Vector3::new(s, 0.0, -s)).norm() < 1e-12);
}

#[test]
fn default_pad_radius_is_the_urdfs() {
    let path = smcspo_core::data::source_dir().join("urdf/dual_arm.urdf");
    let robot = urdf_rs::read_file(&path).unwrap();
    let p = smcspo_core::scenario::preset_sim(Case::III).unwrap();
    assert_eq!(
        (p.contact.pairs[0].a.as_str(), p.contact.pairs[0].b.as_str()),
        ("left_ee", "right_ee")
    );
    for arm in ["left", "right"] {
        let link = robot
            .links
            .iter()
            .find(|l| l.name == format!("{arm}_ee"))
            .unwrap();
        let urdf_rs::Geometry::Sphere { radius } = link.collision[0].geometry else {
            panic!("{arm}_ee: the contact pad should be a sphere");
        };
        let pair = &p.contact.pairs[0];
        let r = if arm == "left" {
            pair.radius_a
        } else {
            pair.radius_b
        };
        assert_eq!(r, radius, "{arm}");
        assert!(link.collision[0].origin.xyz.iter().all(|x| *x == 0.0));
    }
}

/// `cargo test --release --test sim_core -- --ignored --nocapture steps_per_second`
#[test]
#[ignore]
fn steps_per_second() {
    for (name, case, integrator) in [
        ("rk4, free (case I)", Case::I, Integrator::Rk4),
        (
            "rk4, case II_force force on",
            Case::IIForce,
            Integrator::Rk4,
        ),
        ("rk4, contact on (case III)", Case::III, Integrator::Rk4),
        (
            "semi-implicit, contact on",
            Case::III,
            Integrator::SemiImplicit,
        ),
    ] {
        let mut p = smcspo_core::scenario::preset_sim(case).unwrap();
        p.integrator = integrator;
        if case == Case::IIForce {
            p.external[0].start = Start::Time { time_s: 0.0 };
        }
        let mut w = world(p);
        let m = w.model().clone();
        // A cheap PD around a slowly waving pose (gravity feed-forward precomputed): pressed
        // into each other for the contact cases, around home otherwise.
        let q_ref = if case == Case::III {
            reference_pose(42f64.to_radians())
        } else {
            reference_pose(0.0)
        };
        let g = gravity_command(&m, &q_ref);
        let mut tau = vec![0.0; 6];
        w.set_state(&q_ref, &[0.0; 6]).unwrap();
        let n = 200_000;
        let start = std::time::Instant::now();
        for k in 0..n {
            // Keep the arms moving (a still arm would hit the kinematics cache every stage).
            let wave = 0.05 * (k as f64 * 2e-3 * std::f64::consts::PI).sin();
            for j in 0..6 {
                tau[j] =
                    g[j] + 20.0 * (q_ref[j] + wave - w.positions()[j]) - 0.5 * w.velocities()[j];
            }
            w.set_command(&tau).unwrap();
            w.step().unwrap();
        }
        let dt = start.elapsed().as_secs_f64();
        println!(
            "{name}: {:.0} steps/s ({:.0} ns/step)",
            n as f64 / dt,
            dt / n as f64 * 1e9
        );
    }
}

/// A wrench on an inner link at an offset point, and a joint torque disturbance: the ground
/// truth's external torque is `J_pᵀ F + J_ωᵀ N + τ_d` with the point Jacobian taken by finite
/// differences of the point's position (independent of the simulator's spatial algebra), and the
/// accelerations are `M⁻¹ (τ − h + τ_ext)` (CRBA and RNEA, not ABA).
#[test]
fn wrenches_on_any_link_and_joint_disturbances_follow_the_jacobian() {
    let mut p = SimParams::default();
    p.noise.enabled = false;
    p.initial_positions
        .insert("left".into(), PerJoint::List(vec![-1.2, 1.1, -0.5]));
    let (f, n, at) = ([0.7, -0.2, 1.3], [0.05, 0.1, -0.02], [0.05, 0.01, -0.02]);
    p.external.push(ExternalForce {
        link: "left_link_2".into(),
        frame: ForceFrame::World,
        point: at,
        force: f,
        torque: n,
        start: Start::Time { time_s: 0.0 },
        ramp_s: 0.0,
        duration_s: None,
    });
    p.joint_torques.push(smcspo_core::sim::JointTorque {
        joint: "left_joint_3".into(),
        torque: 0.25,
        start: Start::Time { time_s: 0.0 },
        ramp_s: 0.0,
        duration_s: None,
    });
    let mut w = world(p);
    let m = w.model().clone();
    let q: Vec<f64> = w.positions()[..3].to_vec();
    let (attach, pose) = m.link_placement("left_link_2").unwrap();
    let body = match attach {
        model::Attach::Body { body, .. } => body,
        _ => panic!("left_link_2 is on the arm"),
    };
    let c = &m.chains[0];
    let point = |q: &[f64]| {
        let mut d = ChainData::new(c);
        model::forward_kinematics(c, &mut d, q);
        d.o_m_i[body].act_point(&pose.act_point(&Vector3::from(at)))
    };
    let rot = |q: &[f64]| {
        let mut d = ChainData::new(c);
        model::forward_kinematics(c, &mut d, q);
        d.o_m_i[body].rot
    };
    let h = 1e-6;
    let mut expect = [0.0; 3];
    for (j, e) in expect.iter_mut().enumerate() {
        let (mut qp, mut qm) = (q.clone(), q.clone());
        qp[j] += h;
        qm[j] -= h;
        let dp = (point(&qp) - point(&qm)) / (2.0 * h);
        // Angular velocity column: vee of dR Rᵀ.
        let dr = (rot(&qp) - rot(&qm)) / (2.0 * h) * rot(&q).transpose();
        let omega = Vector3::new(dr[(2, 1)], dr[(0, 2)], dr[(1, 0)]);
        *e = dp.dot(&Vector3::from(f)) + omega.dot(&Vector3::from(n));
    }
    expect[2] += 0.25;
    let truth = w.truth().external_torque[..3].to_vec();
    for j in 0..3 {
        assert!(
            (truth[j] - expect[j]).abs() < 1e-7,
            "joint {j}: {truth:?} vs {expect:?}"
        );
    }
    // The hand carries nothing: no tip wrench.
    assert_eq!(w.truth().arms[0].wrench_world.force, Vector3::zeros());
    // Accelerations from one step at rest with a zero command: M⁻¹ (τ_ext − g).
    w.set_command(&[0.0; 6]).unwrap();
    let dt = w.dt();
    w.step().unwrap();
    let mut d = ChainData::new(c);
    let mass = model::crba(c, &mut d, &q).clone();
    let g = model::gravity(c, &mut d, &q).clone();
    let rhs = nalgebra::DVector::from_column_slice(&truth) - g;
    let qdd = mass.lu().solve(&rhs).unwrap();
    for j in 0..3 {
        let a = w.velocities()[j] / dt;
        assert!(
            (a - qdd[j]).abs() < 1e-2 * (1.0 + qdd[j].abs()),
            "joint {j}: {a} vs {}",
            qdd[j]
        );
    }
}

/// `set_link_wrench`: refused for unknown or world-fixed links and non-finite values (nothing
/// changes); applied in the link frame, reached over the ramp, replaced from where it is, and
/// released by `clear_link_wrenches`; `reset` forgets it.
#[test]
fn live_wrenches_ramp_replace_and_release() {
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.noise.enabled = false;
    let mut w = world(p);
    let m = w.model().clone();
    let hold = |w: &mut World, n: usize| hold_gravity(w, &m, n);
    for (link, force, needle) in [
        ("nope", [1.0, 0.0, 0.0], "no link 'nope'"),
        ("world", [1.0, 0.0, 0.0], "fixed to the world"),
        ("left_ee", [f64::NAN, 0.0, 0.0], "finite"),
    ] {
        let e = w
            .set_link_wrench(link, ForceFrame::Link, [0.0; 3], force, [0.0; 3], 0.1)
            .unwrap_err()
            .to_string();
        assert!(e.contains(needle), "{e}");
    }
    assert!(!w.truth().arms[0].external_active);
    w.set_link_wrench(
        "left_ee",
        ForceFrame::Link,
        [0.0; 3],
        [0.0, 0.0, -3.0],
        [0.1, 0.0, 0.0],
        0.1,
    )
    .unwrap();
    hold(&mut w, 50);
    let half = w.truth().arms[0].wrench_ee;
    assert!(
        (half.force.z + 1.5).abs() < 1e-9,
        "half way up the ramp: {half:?}"
    );
    hold(&mut w, 60);
    let full = w.truth().arms[0].wrench_ee;
    assert!(
        (full.force.z + 3.0).abs() < 1e-12 && (full.torque.x - 0.1).abs() < 1e-12,
        "{full:?}"
    );
    assert_eq!(w.truth().arms[1].wrench_ee, Default::default());
    // Replaced from where it is: from -3 to -1 over the ramp.
    w.set_link_wrench(
        "left_ee",
        ForceFrame::Link,
        [0.0; 3],
        [0.0, 0.0, -1.0],
        [0.0; 3],
        0.1,
    )
    .unwrap();
    hold(&mut w, 50);
    assert!((w.truth().arms[0].wrench_ee.force.z + 2.0).abs() < 1e-9);
    w.clear_link_wrenches(0.0);
    hold(&mut w, 1);
    assert_eq!(w.truth().arms[0].wrench_ee.force, Vector3::zeros());
    w.set_link_wrench(
        "left_ee",
        ForceFrame::World,
        [0.0; 3],
        [0.0, 0.0, -1.0],
        [0.0; 3],
        0.0,
    )
    .unwrap();
    hold(&mut w, 1);
    assert!((w.truth().arms[0].wrench_world.force.z + 1.0).abs() < 1e-12);
    w.reset();
    hold(&mut w, 1);
    assert_eq!(w.truth().arms[0].wrench_world.force, Vector3::zeros());
}
