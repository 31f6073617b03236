//! The true perturbation of a recorded run: what the observer would estimate with perfect
//! knowledge.
//!
//! The decoupling `τ = B α3 ū + f` (eqs 28–29) turns each joint into the double integrator
//! `θ̈j = α3j ūj + ψj` (eq 30), whatever the plant does; so the perturbation the SPO estimates is,
//! by definition, `ψ = θ̈ − α3 ū`, with θ̈ the true acceleration and α3 ū the observer's input:
//!
//! - `model` decoupling: `α3 ū = M(θ̂)⁻¹ (τ − C(θ̂, θ̂̇)θ̂̇ − g(θ̂))`;
//! - `paper` decoupling: `α3 ū = A⁻¹ τ` (A the constant inertia of eqs 5–7, f = 0), so ψ also
//!   carries gravity, Coriolis and the coupling between joints (eq 8);
//!
//! with τ the command the controller sent, θ̂ and θ̂̇ the estimates it decoupled at: the same
//! solve the controller makes when it has to recover ū from a clamped command, so this is the
//! input the observer integrated (ū is held over the control interval, a zero-order hold).
//!
//! θ̈ comes from the simulator's true velocities, not from a model: over the interval
//! `[t_{k−1}, t_k]` the command is held, so
//! `ψ̄_k = (v_k − v_{k−1}) / (t_k − t_{k−1}) − α3 ū_{k−1}`
//! is exactly the mean of ψ over the interval, whatever the plant contains (friction, contact,
//! saturation, disturbances, model error) and with no second model of it to keep in step.
//! Forward dynamics at the true state would give ψ at an instant instead, but would need the
//! simulator's friction, contact and disturbance laws repeated here. ψ̄_k is recorded at `t_k`
//! (known there, as ψ̂_k is): it is ψ at the interval's midpoint `t_k − Δt/2` to second order,
//! which the lag metric ([`crate::metrics::Metrics::psi_lag_s`]) accounts for.
//!
//! In observe mode the input is the measured effort instead of the command: the effort recorded
//! at `t_k` is the one applied over the interval ending there, decoupled at the previous
//! cycle's estimates ([`crate::control::Controller::update_observed`]).

use crate::control::{Controller, Decoupling, Mode};
use crate::model::{self, ChainData};
use crate::record::Sample;
use nalgebra::{DMatrix, DVector};

/// Fills [`Sample::psi_true`] of `samples` (one run of `ctl`, in time order) from their true
/// velocities, commands and estimates; the first sample, with no interval before it, and any
/// sample whose interval is not positive are left without one. The controller supplies the
/// model (with its locked joints), the decoupling and the mode; α3 ū is solved for as a whole,
/// so α3 itself is not needed.
pub fn fill_true_perturbation(samples: &mut [Sample], ctl: &Controller) {
    let model = ctl.model();
    let decoupling = ctl.params().decoupling;
    let observe = ctl.params().mode == Mode::Observe;
    let nominal: Vec<DMatrix<f64>> = match decoupling {
        Decoupling::Paper => model
            .chains
            .iter()
            .map(crate::control::nominal_inertia)
            .collect(),
        Decoupling::Model => Vec::new(),
    };
    let mut data: Vec<ChainData> = model.chains.iter().map(ChainData::new).collect();
    let n: usize = model.chains.iter().map(|c| c.nv()).sum();
    let mut alpha_u = vec![0.0; n];
    for k in 1..samples.len() {
        let (before, after) = samples.split_at_mut(k);
        let (prev, cur) = (&before[k - 1], &mut after[0]);
        let dt = cur.t - prev.t;
        if dt <= 0.0
            || [&prev.qd_true, &cur.qd_true, &prev.effort, &cur.effort]
                .iter()
                .any(|v| v.len() != n)
        {
            continue;
        }
        // Control: the command sent at t_{k−1}; observe: the effort measured over the interval.
        let tau = if observe { &cur.effort } else { &prev.effort };
        let mut o = 0;
        for (a, chain) in model.chains.iter().enumerate() {
            let nv = chain.nv();
            let r = o..o + nv;
            let (b, rhs) = match decoupling {
                Decoupling::Model => {
                    let d = &mut data[a];
                    model::forward_kinematics(chain, d, &prev.q_est[r.clone()]);
                    model::mass_bias_jacobian_after_fk(chain, d, &prev.qd_est[r.clone()]);
                    let rhs = DVector::from_iterator(
                        nv,
                        tau[r.clone()].iter().zip(d.tau.iter()).map(|(t, h)| t - h),
                    );
                    (d.mass.clone(), rhs)
                }
                Decoupling::Paper => (
                    nominal[a].clone(),
                    DVector::from_column_slice(&tau[r.clone()]),
                ),
            };
            let sol = b.cholesky().map(|c| c.solve(&rhs));
            for (i, j) in r.enumerate() {
                alpha_u[j] = sol.as_ref().map_or(f64::NAN, |s| s[i]);
            }
            o += nv;
        }
        cur.psi_true = (0..n)
            .map(|j| (cur.qd_true[j] - prev.qd_true[j]) / dt - alpha_u[j])
            .collect();
    }
}
