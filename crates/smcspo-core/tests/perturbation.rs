//! The perturbation recorded with every run: the true ψ = θ̈ − α3 ū of eq 30
//! (`smcspo_core::perturbation`, from the true velocities over each control interval) checked
//! against forward dynamics at the true state, and the observer's ψ̂ (eq 22) held to it in the
//! paper's cases, in both decouplings (the target: NRMSE ≤ 0.05 without noise).

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::{nominal_inertia, Decoupling};
use smcspo_core::metrics::compute_metrics;
use smcspo_core::model::{self, ChainData};
use smcspo_core::params::Case;
use smcspo_core::record::Run;
use smcspo_core::scenario::{self, Setup};

fn run(setup: &Setup, decoupling: Decoupling) -> Run {
    let opts = LoopOptions {
        decoupling: Some(decoupling),
        noise: Some(false),
        ..Default::default()
    };
    closed_loop::run(setup, &opts).unwrap()
}

/// ψ̂ tracks the true ψ in cases II–IV (and II_force), in both decouplings: in `paper` mode ψ
/// carries gravity, Coriolis and coupling besides the external torque, in `model` mode mostly
/// M⁻¹τ_ext. The lag is the observer's, ≈ 3/λd = 25 ms at λd = 120 rad/s.
#[test]
fn estimate_tracks_the_true_perturbation_in_the_force_cases() {
    for case in [Case::II, Case::IIForce, Case::III, Case::IV] {
        let setup = scenario::setup(case.as_str(), None, None).unwrap();
        for decoupling in [Decoupling::Model, Decoupling::Paper] {
            let r = run(&setup, decoupling);
            let m = compute_metrics(&r).unwrap();
            eprintln!(
                "{case} {}: psi_rmse {:?} psi_nrmse {:?} psi_lag_s {:?}",
                decoupling.as_str(),
                m.psi_rmse,
                m.psi_nrmse,
                m.psi_lag_s
            );
            // Every sample but the first carries both.
            assert!(r.samples[0].psi_true.is_empty());
            assert!(r.samples[1..]
                .iter()
                .all(|s| s.psi_true.len() == 6 && s.psi_est.len() == 6));
            let nrmse = m.psi_nrmse.unwrap();
            assert!(nrmse <= 0.05, "{case} {decoupling:?}: psi_nrmse {nrmse}");
            let lag = m.psi_lag_s.unwrap();
            assert!(
                (0.015..=0.03).contains(&lag),
                "{case} {decoupling:?}: psi_lag_s {lag}"
            );
        }
    }
}

/// The recorded ψ (mean over each interval, from velocity differences) against ψ from forward
/// dynamics at the true state at the interval's start, `M(θ)⁻¹(τ + τ_ext − h(θ, θ̇)) − α3 ū`,
/// with α3 ū solved here with CRBA/RNEA (`model`) or A (`paper`): the two agree to the change
/// of ψ over one interval. The simulator here has no friction, so forward dynamics is all.
#[test]
fn true_perturbation_matches_forward_dynamics() {
    // Measured: 2.2e-4, 3.6e-4 and 2.8e-4.
    for (case, decoupling) in [
        (Case::IIForce, Decoupling::Model),
        (Case::IIForce, Decoupling::Paper),
        (Case::III, Decoupling::Model),
    ] {
        let setup = scenario::setup(case.as_str(), None, None).unwrap();
        let f = &setup.sim.friction;
        assert!([&f.viscous, &f.coulomb, &f.stribeck]
            .iter()
            .all(|p| p.values().iter().all(|x| *x == 0.0)));
        let r = run(&setup, decoupling);
        let model = &setup.model;
        let mut data: Vec<ChainData> = model.chains.iter().map(ChainData::new).collect();
        let a: Vec<_> = model.chains.iter().map(nominal_inertia).collect();
        let (mut sq, mut n, mut peak) = (0.0, 0usize, 0.0f64);
        let t0 = 1.0;
        for k in 0..r.samples.len() - 1 {
            let (s, next) = (&r.samples[k], &r.samples[k + 1]);
            if s.t < t0 {
                continue;
            }
            let mut o = 0;
            for (c, chain) in model.chains.iter().enumerate() {
                let nv = chain.nv();
                let rg = o..o + nv;
                let tau: Vec<f64> = (0..nv)
                    .map(|i| s.effort[o + i] + s.tau_ext_true[o + i])
                    .collect();
                let qdd = model::aba(
                    chain,
                    &mut data[c],
                    &s.q_true[rg.clone()],
                    &s.qd_true[rg.clone()],
                    &tau,
                    None,
                )
                .clone();
                let (b, h) = match decoupling {
                    Decoupling::Model => {
                        let mass = model::crba(chain, &mut data[c], &s.q_est[rg.clone()]).clone();
                        let h = model::bias(
                            chain,
                            &mut data[c],
                            &s.q_est[rg.clone()],
                            &s.qd_est[rg.clone()],
                        )
                        .clone();
                        (mass, h)
                    }
                    Decoupling::Paper => (a[c].clone(), nalgebra::DVector::zeros(nv)),
                };
                let rhs =
                    nalgebra::DVector::from_iterator(nv, (0..nv).map(|i| s.effort[o + i] - h[i]));
                let alpha_u = b.lu().solve(&rhs).unwrap();
                for i in 0..nv {
                    let want = qdd[i] - alpha_u[i];
                    let d = next.psi_true[o + i] - want;
                    sq += d * d;
                    n += 1;
                    peak = peak.max(want.abs());
                }
                o += nv;
            }
        }
        let nrmse = (sq / n as f64).sqrt() / peak;
        eprintln!("{case} {decoupling:?}: recorded ψ against forward dynamics, NRMSE {nrmse:.2e} (peak {peak:.3} rad/s²)");
        assert!(peak > 1.0, "{case}: a perturbation to compare ({peak})");
        assert!(nrmse <= 2e-3, "{case} {decoupling:?}: {nrmse}");
    }
}
