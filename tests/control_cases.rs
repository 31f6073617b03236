//! The paper's four cases in closed loop (offline, fixed seed), held to the targets of the
//! README's metrics table. Each test runs the same code as `smcspo scenario`.

use smcspo::control::{estimator::EstimatorKind, Decoupling};
use smcspo::offline::closed_loop::{self, LoopOptions};
use smcspo::offline::report::{compute_metrics, Metrics};
use smcspo::params::Case;
use smcspo::scenario;

fn metrics(case: Case, estimator: EstimatorKind, decoupling: Decoupling, noise: bool) -> Metrics {
    let setup = scenario::setup(case, &scenario::default_urdf(), None).unwrap();
    let opts = LoopOptions {
        estimator: Some(estimator),
        decoupling: Some(decoupling),
        noise: Some(noise),
        ..Default::default()
    };
    let run = closed_loop::run(&setup, &opts).unwrap();
    let m = compute_metrics(&run).unwrap();
    eprintln!("{}", serde_json::to_string(&m).unwrap());
    m
}

fn peak_true_torque(case: Case) -> f64 {
    let setup = scenario::setup(case, &scenario::default_urdf(), None).unwrap();
    let run = closed_loop::run(
        &setup,
        &LoopOptions {
            noise: Some(false),
            ..Default::default()
        },
    )
    .unwrap();
    run.samples
        .iter()
        .flat_map(|s| s.tau_ext_true.iter())
        .fold(0.0f64, |a, t| a.max(t.abs()))
}

const SPO: EstimatorKind = EstimatorKind::Spo;
const MOMENTUM: EstimatorKind = EstimatorKind::Momentum;
const MODEL: Decoupling = Decoupling::Model;
const PAPER: Decoupling = Decoupling::Paper;

fn check_force_case(case: Case) {
    let m = metrics(case, SPO, MODEL, false);
    assert!(
        m.torque_nrmse.unwrap() <= 0.05,
        "{case} torque_nrmse {:?}",
        m.torque_nrmse
    );
    assert!(
        m.wrench_nrmse.unwrap() <= 0.05,
        "{case} wrench_nrmse {:?}",
        m.wrench_nrmse
    );
    assert!(m.lag_s.unwrap() <= 0.03, "{case} lag {:?}", m.lag_s);
    assert!(
        m.tracking_max_rad <= 0.026,
        "{case} tracking_max {}",
        m.tracking_max_rad
    );
    let n = metrics(case, SPO, MODEL, true);
    assert!(
        n.torque_nrmse.unwrap() <= 0.15,
        "{case} noisy torque_nrmse {:?}",
        n.torque_nrmse
    );
}

#[test]
fn case_ii_external_force_meets_targets() {
    check_force_case(Case::II);
}

#[test]
fn case_iii_collision_meets_targets() {
    check_force_case(Case::III);
}

#[test]
fn case_iv_rise_and_fall_meets_targets() {
    check_force_case(Case::IV);
}

#[test]
fn case_i_free_motion_has_no_false_force() {
    let m = metrics(Case::I, SPO, MODEL, false);
    assert_eq!(m.torque_nrmse, None);
    assert_eq!(m.lag_s, None);
    let peak_iv = peak_true_torque(Case::IV);
    assert!(
        peak_iv > 0.5,
        "case IV must push: peak true torque {peak_iv}"
    );
    let free = m.free_peak_nm.unwrap();
    assert!(
        free <= 0.02 * peak_iv,
        "free peak {free} vs 2% of {peak_iv}"
    );
}

/// The paper's decoupling leaves gravity and coupling in ψ, so its "estimate" is far from the
/// external torque; the model decoupling removes them. The table shows the difference.
#[test]
fn paper_decoupling_shows_gravity_in_the_estimate() {
    let paper = metrics(Case::I, SPO, PAPER, false);
    let model = metrics(Case::I, SPO, MODEL, false);
    assert!(
        paper.free_peak_nm.unwrap() > 0.5,
        "paper mode should carry gravity: {:?}",
        paper.free_peak_nm
    );
    assert!(paper.free_peak_nm.unwrap() > 50.0 * model.free_peak_nm.unwrap());
    // It still tracks: the SPO compensates what it estimates.
    assert!(paper.tracking_max_rad < 0.05, "{}", paper.tracking_max_rad);
}

#[test]
fn momentum_observer_on_the_same_cases() {
    for case in [Case::II, Case::III, Case::IV] {
        let m = metrics(case, MOMENTUM, MODEL, false);
        assert!(
            m.torque_nrmse.unwrap() <= 0.1,
            "{case} momentum torque_nrmse {:?}",
            m.torque_nrmse
        );
        assert!(
            m.lag_s.unwrap() <= 0.06,
            "{case} momentum lag {:?}",
            m.lag_s
        );
    }
    let free = metrics(Case::I, MOMENTUM, MODEL, false);
    assert!(free.free_peak_nm.unwrap() < 0.05, "{:?}", free.free_peak_nm);
}

#[test]
fn runs_are_reproducible() {
    let a = metrics(Case::IV, SPO, MODEL, true);
    let b = metrics(Case::IV, SPO, MODEL, true);
    assert_eq!(
        serde_json::to_string(&a).unwrap(),
        serde_json::to_string(&b).unwrap()
    );
}
