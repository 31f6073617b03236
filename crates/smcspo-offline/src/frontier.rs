//! `smcspo noise-frontier`: what the paper's noise costs the observer family we have, and what
//! jump rejection ([`smcspo_core::control::jump`]) buys.
//!
//! Each design is the SPO with bandwidth λd and boundary layer ε0 (every gain from the eq 27
//! rule), `model` decoupling, with or without jump rejection, judged by three runs of the
//! closed loop: case IV without noise (its lag and torque/wrench NRMSE: the no-noise targets),
//! case IV with the paper's noise (torque NRMSE) and case I with the paper's noise (the largest
//! false joint torque in free motion, `free_peak_nm`). The target of the noise design: lag
//! ≤ 30 ms and the case I false peak ≤ 25 % of case IV's true peak torque, with the no-noise
//! targets (torque and wrench NRMSE ≤ 0.05) still met.

use crate::report;
use crate::report::plots::FrontierLine;
use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::estimator::EstimatorKind;
use smcspo_core::control::Decoupling;
use smcspo_core::metrics::Metrics;
use smcspo_core::scenario::{self, Setup};
use std::fmt::Write as _;
use std::path::Path;

/// The bandwidths swept (rad/s).
pub const LAMBDAS: [f64; 9] = [30.0, 40.0, 50.0, 60.0, 80.0, 100.0, 120.0, 150.0, 200.0];
/// The observer boundary layers swept (rad); the paper's design uses 0.01.
pub const EPS0S: [f64; 4] = [0.003, 0.01, 0.03, 0.1];

/// One design's figures.
#[derive(Clone, Debug)]
pub struct Point {
    pub lambda_d: f64,
    pub eps0: f64,
    pub jump_rejection: bool,
    pub estimator: EstimatorKind,
    /// Case IV without noise.
    pub lag_s: f64,
    pub torque_nrmse: f64,
    pub wrench_nrmse: f64,
    /// Case IV with the paper's noise.
    pub torque_nrmse_noise: f64,
    /// Case I with the paper's noise: the largest |τ̂_ext| (N·m).
    pub free_peak_nm: f64,
}

impl Point {
    /// Within the noise design's targets (`true_peak`: case IV's true peak torque).
    pub fn meets(&self, true_peak: f64) -> bool {
        self.lag_s <= 0.030 + 1e-9
            && self.free_peak_nm <= 0.25 * true_peak
            && self.torque_nrmse <= 0.05
            && self.wrench_nrmse <= 0.05
    }
}

/// The sweep's result: every design, and case IV's true peak external torque (N·m).
pub struct Frontier {
    pub points: Vec<Point>,
    pub true_peak_nm: f64,
}

fn with_design(setup: &Setup, lambda_d: f64, eps0: f64, jump: bool) -> Setup {
    let mut s = setup.clone();
    s.control.design.lambda_d = lambda_d;
    s.control.design.eps0 = eps0;
    s.control.joint_design.clear();
    s.control.jump_rejection.enabled = jump;
    s
}

fn metrics(setup: &Setup, estimator: EstimatorKind, noise: bool) -> Result<Metrics, String> {
    let opts = LoopOptions {
        estimator: Some(estimator),
        decoupling: Some(Decoupling::Model),
        noise: Some(noise),
        ..Default::default()
    };
    let run = closed_loop::run(setup, &opts)?;
    report::compute_metrics(&run).map_err(|e| e.to_string())
}

/// One design, three runs. A design whose loop diverges or whose metrics are missing gives
/// infinities (it is off the frontier), not an error.
pub fn evaluate(
    (i, iv): (&Setup, &Setup),
    lambda_d: f64,
    eps0: f64,
    jump: bool,
    estimator: EstimatorKind,
) -> Point {
    let get = |s: &Setup, noise: bool| {
        metrics(&with_design(s, lambda_d, eps0, jump), estimator, noise).ok()
    };
    let clean = get(iv, false);
    let noisy = get(iv, true);
    let free = get(i, true);
    let inf = f64::INFINITY;
    Point {
        lambda_d,
        eps0,
        jump_rejection: jump,
        estimator,
        lag_s: clean.as_ref().and_then(|m| m.lag_s).unwrap_or(inf),
        torque_nrmse: clean.as_ref().and_then(|m| m.torque_nrmse).unwrap_or(inf),
        wrench_nrmse: clean.as_ref().and_then(|m| m.wrench_nrmse).unwrap_or(inf),
        torque_nrmse_noise: noisy.and_then(|m| m.torque_nrmse).unwrap_or(inf),
        free_peak_nm: free.and_then(|m| m.free_peak_nm).unwrap_or(inf),
    }
}

/// The sweep: every λd × ε0 without jump rejection, every λd with it at the paper's ε0
/// (0.01), for the SPO and for the momentum observer at the shipped design. `params`: an
/// overlay for both presets.
pub fn sweep(params: Option<&Path>) -> Result<Frontier, String> {
    let i = scenario::setup("I", None, params)?;
    let iv = scenario::setup("IV", None, params)?;
    let truth = closed_loop::run(
        &iv,
        &LoopOptions {
            noise: Some(false),
            ..Default::default()
        },
    )?;
    let true_peak_nm = truth
        .samples
        .iter()
        .flat_map(|s| s.tau_ext_true.iter())
        .fold(0.0f64, |m, x| m.max(x.abs()));
    let mut points = Vec::new();
    for &eps0 in &EPS0S {
        for &l in &LAMBDAS {
            points.push(evaluate((&i, &iv), l, eps0, false, EstimatorKind::Spo));
        }
    }
    for &l in &LAMBDAS {
        points.push(evaluate((&i, &iv), l, 0.01, true, EstimatorKind::Spo));
    }
    let d = &iv.control.design;
    for jump in [false, true] {
        points.push(evaluate(
            (&i, &iv),
            d.lambda_d,
            d.eps0,
            jump,
            EstimatorKind::Momentum,
        ));
    }
    Ok(Frontier {
        points,
        true_peak_nm,
    })
}

fn design_name(p: &Point) -> String {
    format!(
        "{} ε0 = {}{}",
        match p.estimator {
            EstimatorKind::Spo => "SPO",
            EstimatorKind::Momentum => "momentum",
        },
        p.eps0,
        if p.jump_rejection {
            ", jump rejection"
        } else {
            ""
        }
    )
}

/// The Markdown table of every design, the targets' verdict per row.
pub fn markdown(f: &Frontier) -> String {
    let mut s = String::new();
    let _ = writeln!(
        s,
        "| design | λd (rad/s) | lag, IV no noise (ms) | torque / wrench NRMSE, IV no noise | torque NRMSE, IV noise | case I false peak, noise (N·m) | of IV's true peak | meets |"
    );
    let _ = writeln!(s, "|---|---:|---:|---:|---:|---:|---:|---|");
    for p in &f.points {
        let _ = writeln!(
            s,
            "| {} | {} | {:.0} | {:.4} / {:.4} | {:.4} | {:.3} | {:.0} % | {} |",
            design_name(p),
            p.lambda_d,
            p.lag_s * 1e3,
            p.torque_nrmse,
            p.wrench_nrmse,
            p.torque_nrmse_noise,
            p.free_peak_nm,
            100.0 * p.free_peak_nm / f.true_peak_nm,
            if p.meets(f.true_peak_nm) { "yes" } else { "no" }
        );
    }
    s
}

/// The designs grouped as the plot draws them: one line per (estimator, ε0, jump rejection),
/// through the λd values, points as (lag ms, free peak N·m, torque NRMSE with noise).
pub fn series(f: &Frontier) -> Vec<FrontierLine> {
    let mut out: Vec<FrontierLine> = Vec::new();
    for p in &f.points {
        if !(p.lag_s.is_finite() && p.free_peak_nm.is_finite()) {
            continue;
        }
        let name = design_name(p);
        let pt = (p.lag_s * 1e3, p.free_peak_nm, p.torque_nrmse_noise);
        match out.iter_mut().find(|(n, _)| *n == name) {
            Some((_, v)) => v.push(pt),
            None => out.push((name, vec![pt])),
        }
    }
    out
}
