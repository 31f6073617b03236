//! The controller on its own: time-step edge cases, refused input, live design changes, the
//! wrench mapping and the paper's nominal inertia.

use nalgebra::{DVector, Matrix3, Vector3};
use smcspo_core::control::spo::JointDesign;
use smcspo_core::control::wrench::WrenchSolver;
use smcspo_core::control::{nominal_inertia, ControlError, Controller};
use smcspo_core::model::{self, ChainData};
use smcspo_core::params::Case;
use smcspo_core::scenario;
use std::f64::consts::FRAC_PI_2;

fn controller() -> Controller {
    let s = scenario::setup(Case::IV.as_str(), None, None).unwrap();
    Controller::new(s.model, s.control).unwrap()
}

const HOME: [f64; 6] = [-FRAC_PI_2, FRAC_PI_2, 0.0, -FRAC_PI_2, FRAC_PI_2, 0.0];

fn all_finite(c: &Controller) -> bool {
    let o = c.output();
    o.effort
        .iter()
        .chain(&o.tau_ext)
        .chain(&o.q_hat)
        .chain(&o.qd_hat)
        .chain(&o.psi_hat)
        .all(|x| x.is_finite())
        && o.wrench.iter().all(|w| w.is_finite())
}

#[test]
fn dt_edge_cases_reinitialise_and_stay_finite() {
    let mut c = controller();
    assert!(c.update(0.0, &HOME).unwrap().reinitialised);
    assert!(!c.update(0.001, &HOME).unwrap().reinitialised);
    // zero step, negative step, huge step: re-initialise from the measurement
    for t in [0.001, 0.0005, 1000.0] {
        let o = c.update(t, &HOME).unwrap();
        assert!(o.reinitialised, "t = {t}");
        assert!(
            !o.estimate_valid,
            "a restart must mark the estimate invalid"
        );
        assert!(all_finite(&c));
    }
    // and it runs on afterwards
    let mut t = 1000.0;
    for _ in 0..500 {
        t += 0.001;
        c.update(t, &HOME).unwrap();
    }
    assert!(c.output().estimate_valid);
    assert!(all_finite(&c));
}

#[test]
fn bad_measurements_are_refused_and_change_nothing() {
    let mut c = controller();
    for k in 0..50 {
        c.update(k as f64 * 1e-3, &HOME).unwrap();
    }
    let before = c.output().clone();
    let mut bad = HOME;
    bad[4] = f64::NAN;
    match c.update(0.05, &bad) {
        Err(ControlError::NonFinite { joint, .. }) => assert_eq!(joint, "right_joint_2"),
        other => panic!("{other:?}"),
    }
    assert!(matches!(
        c.update(0.05, &HOME[..5]),
        Err(ControlError::Length {
            expected: 6,
            got: 5
        })
    ));
    assert!(matches!(
        c.update(f64::INFINITY, &HOME),
        Err(ControlError::Time(_))
    ));
    assert_eq!(c.output().effort, before.effort);
    assert_eq!(c.output().q_hat, before.q_hat);
    // the next good one continues without a restart
    assert!(!c.update(0.05, &HOME).unwrap().reinitialised);
}

#[test]
fn wild_measurements_never_produce_nan() {
    let mut c = controller();
    let mut t = 0.0;
    for k in 0..2000 {
        t += 1e-3;
        let q: Vec<f64> = HOME
            .iter()
            .map(|h| h + if k % 7 == 0 { 1e5 } else { -1e5 } * (k as f64))
            .collect();
        c.update(t, &q).unwrap();
        assert!(all_finite(&c), "cycle {k}");
        for (e, lim) in c.output().effort.iter().zip([10.0; 6]) {
            assert!(e.abs() <= lim);
        }
    }
}

#[test]
fn live_design_change_reapplies_the_rule() {
    let mut c = controller();
    let mut d: JointDesign = c.params().design.clone();
    d.lambda_d = 90.0;
    c.set_design(Some("left_joint_3"), d.clone()).unwrap();
    let g = c.gains()[2];
    assert_eq!(g.c, 90.0);
    assert!((g.k1 / g.eps0 - 270.0).abs() < 1e-9);
    assert!((g.alpha3 - 30.0f64.sqrt()).abs() < 1e-12);
    assert_ne!(c.gains()[1].c, 90.0);
    d.eps0 = -1.0;
    let e = c
        .set_design(Some("left_joint_3"), d)
        .unwrap_err()
        .to_string();
    assert!(e.contains("eps0"), "{e}");
    assert_eq!(
        c.gains()[2].c,
        90.0,
        "a refused change leaves the gains alone"
    );
}

#[test]
fn wrench_solver_inverts_the_jacobian_transpose() {
    let s = scenario::setup(Case::IV.as_str(), None, None).unwrap();
    let chain = &s.model.chains[0];
    let mut d = ChainData::new(chain);
    let q = [-1.0, 1.2, -0.3];
    let j = model::jacobian(chain, &mut d, &q).clone();
    let rot: Matrix3<f64> = d.o_m_tip.rot;
    // A planar force and torque in the world (x–z force, torque about y).
    let f_world = Vector3::new(1.5, 0.0, -2.0);
    let n_world = Vector3::new(0.0, 0.05, 0.0);
    let w6 = DVector::from_column_slice(&[
        f_world.x, f_world.y, f_world.z, n_world.x, n_world.y, n_world.z,
    ]);
    let tau = j.transpose() * w6;
    let mut solver = WrenchSolver::new(3);
    let w = solver.solve(&j, &rot, tau.as_slice(), 1e-6);
    let f_ee = rot.transpose() * f_world;
    let n_ee = rot.transpose() * n_world;
    for i in 0..3 {
        assert!(
            (w.force[i] - f_ee[i]).abs() < 1e-6,
            "force {i}: {} vs {}",
            w.force[i],
            f_ee[i]
        );
        assert!((w.torque[i] - n_ee[i]).abs() < 1e-6, "torque {i}");
    }
    // At the stretched-out singularity it stays finite.
    let q0 = [0.0, 0.0, 0.0];
    let j0 = model::jacobian(chain, &mut d, &q0).clone();
    let w0 = solver.solve(&j0, &d.o_m_tip.rot, &[0.1, 0.1, 0.1], 1e-3);
    assert!(w0.is_finite());
}

#[test]
fn nominal_inertia_is_the_constant_part_of_the_closed_form() {
    // The paper's A (eqs 5–7) drops every cos θ2, cos θ3, cos θ23 term of M.
    let (m, l) = (0.343085, 0.2);
    let s = scenario::setup(Case::I.as_str(), None, None).unwrap();
    let a = nominal_inertia(&s.model.chains[0]);
    let a11 = m * l * l / 3.0 + m * (l * l + l * l / 3.0) + m * (2.0 * l * l + l * l / 3.0);
    let a12 = m * l * l / 3.0 + m * (l * l + l * l / 3.0);
    let a13 = m * l * l / 3.0;
    let a22 = m * l * l / 3.0 + m * (l * l + l * l / 3.0);
    let expect = [[a11, a12, a13], [a12, a22, a13], [a13, a13, a13]];
    for r in 0..3 {
        for c in 0..3 {
            assert!(
                (a[(r, c)] - expect[r][c]).abs() < 1e-12,
                "A[{r},{c}] {} vs {}",
                a[(r, c)],
                expect[r][c]
            );
        }
    }
}
