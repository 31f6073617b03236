//! The paper's four cases in closed loop (offline, fixed seed), held to the targets of the
//! README's metrics table. Each test runs the same code as `smcspo scenario`.

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::{estimator::EstimatorKind, Decoupling};
use smcspo_core::metrics::{compute_metrics, Metrics};
use smcspo_core::params::Case;
use smcspo_core::scenario;

fn metrics(case: Case, estimator: EstimatorKind, decoupling: Decoupling, noise: bool) -> Metrics {
    let setup = scenario::setup(case.as_str(), None, None).unwrap();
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
    let setup = scenario::setup(case.as_str(), None, None).unwrap();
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
    if case == Case::II {
        // A torque at a joint's actuator is no wrench on the end effector: no true force to
        // judge the estimated one against.
        assert_eq!(m.wrench_nrmse, None, "{case}");
    } else {
        assert!(
            m.wrench_nrmse.unwrap() <= 0.05,
            "{case} wrench_nrmse {:?}",
            m.wrench_nrmse
        );
    }
    assert!(m.lag_s.unwrap() <= 0.03, "{case} lag {:?}", m.lag_s);
    assert!(
        m.tracking_max_rad <= 0.026,
        "{case} tracking_max {}",
        m.tracking_max_rad
    );
    let n = metrics(case, SPO, MODEL, true);
    if case == Case::II {
        // Not met (issue 15, item 4, the noise design): the paper's noise leaves the same
        // absolute error as in II_force (0.089 N m RMS), against a peak of 0.4 N m here instead
        // of 1.08, so NRMSE 0.22. Held to that floor, so that a change in it shows.
        let f = metrics(Case::IIForce, SPO, MODEL, true);
        let (a, b) = (n.torque_rmse_nm, f.torque_rmse_nm);
        assert!(
            (a - b).abs() <= 0.1 * b,
            "{case} noisy torque RMSE {a} vs II_force's {b}"
        );
    } else {
        assert!(
            n.torque_nrmse.unwrap() <= 0.15,
            "{case} noisy torque_nrmse {:?}",
            n.torque_nrmse
        );
    }
}

#[test]
fn case_ii_joint_torque_meets_targets() {
    check_force_case(Case::II);
}

#[test]
fn case_ii_force_end_effector_force_meets_targets() {
    check_force_case(Case::IIForce);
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
    for case in [Case::II, Case::IIForce, Case::III, Case::IV] {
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

/// Regression gate beside the targets: every metric of every run of `docs/metrics.md` (the 8
/// runs per case of `smcspo table`, both of its tables) within `FACTOR` of the figure recorded
/// there, so that a several-fold regression fails while it is still under target. The table is regenerated when a change
/// moves the figures on purpose (`target/release/smcspo table --out docs/metrics.md`), and
/// the change says why.
#[test]
fn metrics_stay_within_a_factor_of_docs_metrics_md() {
    const FACTOR: f64 = 1.5;
    // The table rounds to three significant digits; tiny figures are noise-level.
    const FLOOR: f64 = 1e-6;
    let path = smcspo_core::data::source_dir().join("docs/metrics.md");
    let text = std::fs::read_to_string(&path).unwrap();
    let cell = |s: &str| -> Option<f64> {
        let s = s.trim();
        (s != "—").then(|| s.parse::<f64>().unwrap_or(f64::NAN))
    };
    let mut checked = 0;
    // The rows of each table: the lines after its header and separator, up to the first line
    // that is not a row.
    let rows = |header: &str| -> Vec<&str> {
        let mut lines = text.lines().skip_while(|l| !l.starts_with(header));
        assert!(
            lines.next().is_some(),
            "no table {header} in docs/metrics.md"
        );
        lines.skip(1).take_while(|l| l.starts_with("| ")).collect()
    };
    let main = rows("| scenario | estimator | decoupling | noise | duration (s) |");
    let psi = rows("| scenario | estimator | decoupling | noise | ψ RMSE");
    assert_eq!(main.len(), 8 * Case::ALL.len());
    assert_eq!(psi.len(), main.len());
    for (line, psi_line) in main.into_iter().zip(psi) {
        let c: Vec<&str> = line.trim_matches('|').split('|').map(str::trim).collect();
        assert_eq!(c.len(), 13, "{line}");
        let p: Vec<&str> = psi_line
            .trim_matches('|')
            .split('|')
            .map(str::trim)
            .collect();
        assert_eq!(p.len(), 8, "{psi_line}");
        assert_eq!(c[..4], p[..4], "the two tables' rows in the same order");
        let case: Case = c[0].parse().unwrap();
        let est = match c[1] {
            "spo" => SPO,
            "momentum" => MOMENTUM,
            other => panic!("{other}"),
        };
        let dec = match c[2] {
            "model" => MODEL,
            "paper" => PAPER,
            other => panic!("{other}"),
        };
        let m = metrics(case, est, dec, c[3] == "on");
        let now = [
            Some(m.tracking_rms_rad),
            Some(m.tracking_max_rad),
            Some(m.torque_rmse_nm),
            m.torque_nrmse,
            m.wrench_rmse_n,
            m.wrench_nrmse,
            m.lag_s,
            m.free_peak_nm,
            m.psi_rmse,
            m.psi_nrmse,
            m.psi_lag_s,
            m.free_peak_wrench_n,
        ];
        let names = [
            "tracking RMS",
            "tracking max",
            "torque RMSE",
            "torque NRMSE",
            "force RMSE",
            "force NRMSE",
            "lag",
            "free peak",
            "psi RMSE",
            "psi NRMSE",
            "psi lag",
            "free peak force",
        ];
        let recorded_cells: Vec<&str> = c[5..].iter().chain(&p[4..]).copied().collect();
        for (k, (got, name)) in now.iter().zip(names).enumerate() {
            let recorded = cell(recorded_cells[k]);
            assert_eq!(got.is_some(), recorded.is_some(), "{line}: {name}");
            if let (Some(g), Some(r)) = (got, recorded) {
                assert!(
                    *g <= FACTOR * r + FLOOR,
                    "{case} {} {} noise {}: {name} {g:.3e} against {r:.3e} in docs/metrics.md",
                    c[1],
                    c[2],
                    c[3]
                );
                checked += 1;
            }
        }
    }
    assert!(checked >= 350, "{checked} figures checked");
}
