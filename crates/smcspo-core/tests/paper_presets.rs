//! The `paper_*` presets, whose magnitudes are the paper's (docs/paper_vs_ours.md): the figures
//! that page quotes, measured and held. `--nocapture` prints them.

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::Decoupling;
use smcspo_core::metrics::compute_metrics;
use smcspo_core::model::{self, ChainData};
use smcspo_core::record::Run;
use smcspo_core::scenario::{self, Setup};

fn run(setup: &Setup, decoupling: Decoupling, noise: Option<bool>) -> Run {
    let opts = LoopOptions {
        decoupling: Some(decoupling),
        noise,
        ..Default::default()
    };
    closed_loop::run(setup, &opts).unwrap()
}

/// Start of the joint-3 torque of `paper_II` (s), from its resolved start.
fn torque_start(setup: &Setup) -> f64 {
    match setup.sim.joint_torques[0].start {
        smcspo_core::sim::Start::Time { time_s } => time_s,
        ref s => panic!("{s:?}"),
    }
}

/// Case II: 0.035 N m at joint 3, from when the reference passes 36.5°, gives the paper's
/// 0.035 N m peak estimate (without noise; the paper's noise is on in this preset, and then
/// the estimate's noise dwarfs it); the tracking error at the onset, against the paper's 1.5°.
#[test]
fn paper_ii_peak_estimate_and_tracking_error() {
    let setup = scenario::setup("paper_II", None, None).unwrap();
    assert!(
        setup.sim.noise.enabled,
        "the paper's noise is on in case II"
    );
    let t_on = torque_start(&setup);
    // r(t) = 40°(1 − e^{−t/2 s}) passes 36.5° at 2 ln(40/3.5) s.
    assert!((t_on - 2.0 * (40.0f64 / 3.5).ln()).abs() < 1e-6, "{t_on}");
    for (decoupling, noise) in [
        (Decoupling::Model, false),
        (Decoupling::Model, true),
        (Decoupling::Paper, false),
    ] {
        let r = run(&setup, decoupling, Some(noise));
        let m = compute_metrics(&r).unwrap();
        let after = |s: &&smcspo_core::record::Sample| s.t >= t_on;
        // Joint 3 of each arm: indices 2 and 5.
        let peak_est = r
            .samples
            .iter()
            .filter(after)
            .flat_map(|s| [s.tau_ext_est[2], s.tau_ext_est[5]])
            .fold(0.0f64, |a, x| a.max(x.abs()));
        let err = |s: &smcspo_core::record::Sample| {
            (0..6).fold(0.0f64, |a, j| a.max((s.q_ref[j] - s.q_true[j]).abs()))
        };
        let onset_err = r
            .samples
            .iter()
            .filter(|s| (t_on..t_on + 1.0).contains(&s.t))
            .map(err)
            .fold(0.0, f64::max);
        let before_err = r
            .samples
            .iter()
            .filter(|s| (t_on - 1.0..t_on).contains(&s.t))
            .map(err)
            .fold(0.0, f64::max);
        let late_err = r
            .samples
            .iter()
            .filter(|s| s.t >= t_on + 4.0)
            .map(err)
            .fold(0.0, f64::max);
        eprintln!(
            "paper_II {} noise {noise}: peak |τ̂_ext,3| after onset {peak_est:.4} N m; max tracking \
             error {:.4}° in the 1 s before onset, {:.4}° in the 1 s after, {:.4}° from onset + 4 s; \
             torque NRMSE {:?}, ψ NRMSE {:?}, ψ lag {:?}",
            decoupling.as_str(),
            before_err.to_degrees(),
            onset_err.to_degrees(),
            late_err.to_degrees(),
            m.torque_nrmse,
            m.psi_nrmse,
            m.psi_lag_s
        );
        if decoupling == Decoupling::Model && !noise {
            // Sized to the paper's figure.
            assert!((peak_est - 0.035).abs() < 0.035 * 0.03, "{peak_est}");
            assert!(m.psi_nrmse.unwrap() <= 0.05);
        }
    }
}

/// Cases III and IV: the arms stop at the stiff contact (peak pad overlap under 1 mm, from the
/// true positions), and ψ̂ tracks ψ in both decouplings.
#[test]
fn paper_contact_cases_stop_at_the_contact() {
    for name in ["paper_III", "paper_IV"] {
        let setup = scenario::setup(name, None, None).unwrap();
        assert!(!setup.sim.noise.enabled, "no noise in the contact cases");
        let pair = &setup.sim.contact.pairs[0];
        let reach = pair.radius_a + pair.radius_b;
        for decoupling in [Decoupling::Model, Decoupling::Paper] {
            let r = run(&setup, decoupling, None);
            let m = compute_metrics(&r).unwrap();
            let model = &setup.model;
            let mut data: Vec<ChainData> = model.chains.iter().map(ChainData::new).collect();
            let (mut overlap, mut peak_force, mut contact_s) = (0.0f64, 0.0f64, 0.0);
            for s in &r.samples {
                let p: Vec<_> = (0..2)
                    .map(|a| {
                        model::ee_position(
                            &model.chains[a],
                            &mut data[a],
                            &s.q_true[3 * a..3 * a + 3],
                        )
                    })
                    .collect();
                let d = reach - (p[1] - p[0]).norm();
                overlap = overlap.max(d);
                if d > 0.0 {
                    contact_s += 1e-3;
                }
                let f = s.wrench_true[0].force;
                peak_force = peak_force.max((f[0] * f[0] + f[2] * f[2]).sqrt());
            }
            eprintln!(
                "{name} {}: peak overlap {:.3} mm, peak contact force {peak_force:.3} N, in contact \
                 {contact_s:.2} s; tracking max {:.4}°; torque NRMSE {:?}, lag {:?}; ψ NRMSE {:?}, \
                 ψ lag {:?}",
                decoupling.as_str(),
                overlap * 1e3,
                m.tracking_max_rad.to_degrees(),
                m.torque_nrmse,
                m.lag_s,
                m.psi_nrmse,
                m.psi_lag_s
            );
            assert!(overlap > 0.0 && overlap < 1e-3, "{name}: overlap {overlap}");
            assert!(m.psi_nrmse.unwrap() <= 0.05, "{name}: {:?}", m.psi_nrmse);
        }
    }
}
