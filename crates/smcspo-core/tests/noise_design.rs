//! Jump rejection against the paper's noise (a ±0.08° draw held for 0.1 s), the design of
//! docs/noise.md: at the shipped λd = 120 rad/s (lag 25 ms) the free-motion false peak of case I
//! falls from above case IV's true peak to under a quarter of it, case IV's noisy NRMSE to the
//! no-noise one, and without noise nothing changes (the filter never acts).

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::estimator::EstimatorKind;
use smcspo_core::metrics::{compute_metrics, Metrics};
use smcspo_core::scenario;

fn figures(case: &str, noise: bool, jump: bool, estimator: EstimatorKind) -> Metrics {
    let mut setup = scenario::setup(case, None, None).unwrap();
    setup.control.jump_rejection.enabled = jump;
    let opts = LoopOptions {
        estimator: Some(estimator),
        noise: Some(noise),
        ..LoopOptions::default()
    };
    compute_metrics(&closed_loop::run(&setup, &opts).unwrap()).unwrap()
}

#[test]
fn jump_rejection_meets_the_noise_targets_and_leaves_the_noiseless_runs_alone() {
    let truth = closed_loop::run(
        &scenario::setup("IV", None, None).unwrap(),
        &LoopOptions {
            noise: Some(false),
            ..LoopOptions::default()
        },
    )
    .unwrap();
    let true_peak = truth
        .samples
        .iter()
        .flat_map(|s| s.tau_ext_true.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
        let paper_free = figures("I", true, false, est).free_peak_nm.unwrap();
        let free = figures("I", true, true, est).free_peak_nm.unwrap();
        let noisy = figures("IV", true, true, est);
        let clean_off = figures("IV", false, false, est);
        let clean_on = figures("IV", false, true, est);
        println!(
            "{est:?}: case I false peak {paper_free:.3} -> {free:.3} N m (IV's true peak {true_peak:.3}); \
             IV noisy torque NRMSE {:.4}; clean {:.4} / lag {:?}",
            noisy.torque_nrmse.unwrap(),
            clean_on.torque_nrmse.unwrap(),
            clean_on.lag_s
        );
        // The paper's observer alone cannot (its false peak exceeds the signal) ...
        assert!(paper_free > true_peak, "{paper_free}");
        // ... with jump rejection: at most 25 % of the true peak, at the same lag.
        assert!(free <= 0.25 * true_peak, "{est:?}: {free}");
        assert!(noisy.torque_nrmse.unwrap() <= 0.05, "{noisy:?}");
        assert!(clean_on.lag_s.unwrap() <= 0.030, "{clean_on:?}");
        // Without noise, the same run to the bit.
        assert_eq!(clean_on.torque_nrmse, clean_off.torque_nrmse);
        assert_eq!(clean_on.wrench_nrmse, clean_off.wrench_nrmse);
        assert_eq!(clean_on.lag_s, clean_off.lag_s);
    }
}

/// Its parameters are checked with the key named.
#[test]
fn bad_jump_rejection_parameters_are_refused() {
    let mut c = scenario::setup("I", None, None).unwrap().control;
    c.jump_rejection.max_acceleration = -1.0;
    let e = c
        .validate(&scenario::setup("I", None, None).unwrap().model)
        .unwrap_err();
    assert!(
        e.to_string()
            .contains("control.jump_rejection.max_acceleration"),
        "{e}"
    );
    c.jump_rejection.max_acceleration = 200.0;
    c.jump_rejection.decay_s = 0.0;
    let e = c
        .validate(&scenario::setup("I", None, None).unwrap().model)
        .unwrap_err();
    assert!(
        e.to_string().contains("control.jump_rejection.decay_s"),
        "{e}"
    );
}
