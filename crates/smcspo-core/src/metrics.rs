//! Scalar metrics of one run.
//!
//! All metrics are computed over the *window* of samples with `t >= t0`, where
//! `t0 = run.meta.settle_s` (default 1 s), so that the start-up transient does not dominate.
//! Sampling is assumed uniform; the sample period is `(t_last - t_first) / (n - 1)` of the run.
//!
//! Non-finite data (a diverged run) propagate: the affected metrics are NaN, which
//! `serde_json` writes as `null` and the Markdown table as `NaN`.

use serde::{Deserialize, Serialize};

use crate::record::Run;

/// Why metrics could not be computed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricsError {
    /// The samples do not match the joint/arm names, or time is not ordered.
    #[error("inconsistent run: {0}")]
    Shape(String),
    /// No sample at or after the settling time, so no metric can be computed.
    #[error("no sample at or after the settling time t0 = {settle_s} s ({n_samples} samples)")]
    Empty {
        /// The settling time of the run.
        settle_s: f64,
        /// Total number of samples in the run.
        n_samples: usize,
    },
}

/// A peak external torque (N·m) or force (N) below this means "no external force in the run".
pub const NO_FORCE_EPS: f64 = 1e-9;

/// Largest time shift searched by the lag metric (s).
pub const MAX_LAG_S: f64 = 0.5;

/// The metrics of one run. Serialises to JSON with exactly these keys, in this order; `None` is
/// `null` and means the metric has no meaning for the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Metrics {
    /// Scenario name ([`RunMeta::scenario`](super::record::RunMeta::scenario)).
    pub scenario: String,
    /// Estimator name.
    pub estimator: String,
    /// Decoupling mode.
    pub decoupling: String,
    /// Whether measurement noise was on.
    pub noise: bool,
    /// Time of the last sample (s).
    pub duration_s: f64,
    /// Samples in the metrics window (`t >= t0`): what every figure below is judged on.
    pub window_samples: usize,
    /// RMS over joints and window samples of the tracking error `q_ref - q_true` (rad), using
    /// the true (noise-free) position.
    pub tracking_rms_rad: f64,
    /// Maximum over joints and window samples of `|q_ref - q_true|` (rad).
    pub tracking_max_rad: f64,
    /// RMS over joints and window samples of `tau_ext_est - tau_ext_true` (N·m).
    pub torque_rmse_nm: f64,
    /// `torque_rmse_nm` divided by the peak `|tau_ext_true|` over joints and window samples;
    /// `null` if that peak is below [`NO_FORCE_EPS`] (no external force).
    pub torque_nrmse: Option<f64>,
    /// RMS over arms, window samples and the force components each arm resolves
    /// ([`Run::arm_axes`]: fx and fz, in its plane, for a planar arm) of the end-effector force
    /// error `f_est - f_true` (N, end-effector frame); `null` if the run has no arm. The torque
    /// part of the wrench is not included.
    pub wrench_rmse_n: Option<f64>,
    /// `wrench_rmse_n` divided by the peak norm of the true force (its resolved components) over arms and
    /// window samples (frame-independent); `null` if that peak is below [`NO_FORCE_EPS`].
    pub wrench_nrmse: Option<f64>,
    /// Estimation lag (s): the shift `lag` in `0..=MAX_LAG_S` (0.5 s), searched in steps of the
    /// sample period, that minimises the RMS over joints of `tau_ext_est(t + lag) -
    /// tau_ext_true(t)` for `t` in the window (the shift is further limited to half the window
    /// so that at least half of it overlaps; ties go to the smaller shift); `null` if the run has
    /// no external force (as for `torque_nrmse`).
    pub lag_s: Option<f64>,
    /// False perturbation (N·m): maximum over joints of `|tau_ext_est|` while no external force
    /// acts, i.e. over the whole window if `external_active` is never set in it, otherwise from
    /// `t0` up to (excluding) the first window sample with `external_active`; `null` if that
    /// interval is empty (external force already active at `t0`).
    pub free_peak_nm: Option<f64>,
    /// [`RunMeta::mode`](super::record::RunMeta::mode): `control`, or `observe/<the robot's
    /// own controller>`.
    pub mode: String,
    /// False force (N): maximum over arms of the norm of the estimated end-effector force
    /// (`wrench_est`'s force part) over the window samples where no external force, contact or
    /// joint disturbance acts (`external_active` unset), wherever they are in the run: also
    /// between and after forces, so it includes the estimate's decay once a force is gone;
    /// `null` if the run has no arm or no such sample.
    pub free_peak_wrench_n: Option<f64>,
    /// [`RunMeta::jump_rejection`](super::record::RunMeta::jump_rejection).
    #[serde(default)]
    pub jump_rejection: bool,
    /// RMS over joints and window samples of the perturbation error `psi_est − psi_true`
    /// (rad/s², eq 22 against eq 30's ψ, [`crate::perturbation`]), over the samples that carry
    /// both; `null` if none does (the perturbation was not recorded).
    pub psi_rmse: Option<f64>,
    /// `psi_rmse` divided by the peak `|psi_true|` over joints and those samples; `null` if that
    /// peak is below [`NO_FORCE_EPS`] or nothing was recorded.
    pub psi_nrmse: Option<f64>,
    /// Lag (s) of `psi_est` behind the true perturbation: the shift minimising the RMS of
    /// `psi_est(t + lag) − psi_true(t)`, searched as [`Metrics::lag_s`] is, plus half a sample
    /// period: `psi_true` at `t_k` is the mean over `[t_{k−1}, t_k]`, i.e. ψ at `t_k − Δt/2`, so
    /// the shift found is the lag behind ψ less Δt/2 (resolution ±Δt/2); `null` as `psi_nrmse`.
    pub psi_lag_s: Option<f64>,
}

impl Metrics {
    /// Pretty-printed JSON.
    pub fn to_json(&self) -> String {
        serde_json::to_string_pretty(self).expect("Metrics serialises infallibly")
    }
}

/// Maximum that propagates NaN (unlike `f64::max`).
fn nan_max(acc: f64, x: f64) -> f64 {
    if acc.is_nan() || x.is_nan() {
        f64::NAN
    } else {
        acc.max(x)
    }
}

/// Whether a peak magnitude counts as an external force (NaN does, so it propagates).
fn is_force(peak: f64) -> bool {
    peak.is_nan() || peak >= NO_FORCE_EPS
}

/// Computes the metrics of `run` (see [`Metrics`] for the definitions).
///
/// Errors: [`MetricsError::Shape`] if the run is inconsistent or has no joint,
/// [`MetricsError::Empty`] if no sample has `t >= settle_s` (in particular an empty run).
pub fn compute_metrics(run: &Run) -> Result<Metrics, MetricsError> {
    run.validate()?;
    let nj = run.n_joints();
    if nj == 0 {
        return Err(MetricsError::Shape("run has no joint".into()));
    }
    let samples = &run.samples;
    let start = run.window_start();
    let win = &samples[start..];
    if win.is_empty() {
        return Err(MetricsError::Empty {
            settle_s: run.meta.settle_s,
            n_samples: samples.len(),
        });
    }
    let n_w = win.len();
    let count_j = (n_w * nj) as f64;

    // Tracking and torque errors.
    let (mut track_sq, mut track_max, mut tau_sq, mut tau_peak) = (0.0, 0.0, 0.0, 0.0);
    for s in win {
        for j in 0..nj {
            let e = s.q_ref[j] - s.q_true[j];
            track_sq += e * e;
            track_max = nan_max(track_max, e.abs());
            let d = s.tau_ext_est[j] - s.tau_ext_true[j];
            tau_sq += d * d;
            tau_peak = nan_max(tau_peak, s.tau_ext_true[j].abs());
        }
    }
    let torque_rmse = (tau_sq / count_j).sqrt();
    let has_torque = is_force(tau_peak);

    // End-effector force, over the components each arm resolves (the in-plane ones of a
    // planar arm): a component no joint feels is neither estimated nor judged.
    let na = run.n_arms();
    let n_axes: usize = run.arm_axes.iter().map(|a| a.n_force()).sum();
    let (wrench_rmse, wrench_nrmse) = if na == 0 || n_axes == 0 {
        (None, None)
    } else {
        let (mut sq, mut peak) = (0.0, 0.0);
        for s in win {
            for ((est, tru), axes) in s.wrench_est.iter().zip(&s.wrench_true).zip(&run.arm_axes) {
                for k in (0..3).filter(|&k| axes.force(k)) {
                    let d = est.force[k] - tru.force[k];
                    sq += d * d;
                }
                peak = nan_max(peak, axes.force_norm(tru));
            }
        }
        let rmse = (sq / (n_axes * n_w) as f64).sqrt();
        let nrmse = is_force(peak).then(|| rmse / peak);
        (Some(rmse), nrmse)
    };

    // The perturbation, where recorded.
    let (mut psi_sq, mut psi_peak, mut psi_n) = (0.0, 0.0, 0usize);
    for s in win.iter().filter(|s| has_psi(s)) {
        for j in 0..nj {
            let d = s.psi_est[j] - s.psi_true[j];
            psi_sq += d * d;
            psi_peak = nan_max(psi_peak, s.psi_true[j].abs());
        }
        psi_n += nj;
    }
    let psi_rmse = (psi_n > 0).then(|| (psi_sq / psi_n as f64).sqrt());
    let psi_judged = psi_n > 0 && is_force(psi_peak);
    let psi_nrmse = psi_rmse.filter(|_| psi_judged).map(|r| r / psi_peak);
    let psi_lag_s = if psi_judged {
        best_shift(
            run,
            start,
            |s| (!s.psi_est.is_empty()).then_some(&s.psi_est[..]),
            |s| (!s.psi_true.is_empty()).then_some(&s.psi_true[..]),
        )
        .map(|(k, dt)| (k as f64 + 0.5) * dt)
    } else {
        None
    };

    // False perturbation before the first external force.
    let free_end = win.iter().position(|s| s.external_active).unwrap_or(n_w);
    let free_peak = (free_end > 0).then(|| {
        win[..free_end]
            .iter()
            .flat_map(|s| s.tau_ext_est.iter())
            .fold(0.0, |acc, x| nan_max(acc, x.abs()))
    });

    Ok(Metrics {
        scenario: run.meta.scenario.clone(),
        estimator: run.meta.estimator.clone(),
        mode: run.meta.mode.clone(),
        jump_rejection: run.meta.jump_rejection,
        decoupling: run.meta.decoupling.clone(),
        noise: run.meta.noise,
        duration_s: samples.last().map_or(0.0, |s| s.t),
        window_samples: n_w,
        tracking_rms_rad: (track_sq / count_j).sqrt(),
        tracking_max_rad: track_max,
        torque_rmse_nm: torque_rmse,
        torque_nrmse: has_torque.then(|| torque_rmse / tau_peak),
        wrench_rmse_n: wrench_rmse,
        wrench_nrmse,
        lag_s: if has_torque {
            estimate_lag(run, start)
        } else {
            None
        },
        free_peak_nm: free_peak,
        free_peak_wrench_n: free_peak_wrench(run, win),
        psi_rmse,
        psi_nrmse,
        psi_lag_s,
    })
}

/// [`Metrics::free_peak_wrench_n`].
fn free_peak_wrench(run: &Run, win: &[crate::record::Sample]) -> Option<f64> {
    if run.n_arms() == 0 {
        return None;
    }
    win.iter()
        .filter(|s| !s.external_active)
        .map(|s| {
            s.wrench_est.iter().fold(0.0, |acc, w| {
                nan_max(acc, w.force.iter().map(|x| x * x).sum::<f64>().sqrt())
            })
        })
        .reduce(nan_max)
}

/// Whether sample `s` carries both perturbations.
fn has_psi(s: &crate::record::Sample) -> bool {
    !s.psi_est.is_empty() && !s.psi_true.is_empty()
}

/// Lag search of [`Metrics::lag_s`]; `start` is the first window index. `None` if every
/// candidate RMS is non-finite.
fn estimate_lag(run: &Run, start: usize) -> Option<f64> {
    best_shift(
        run,
        start,
        |s| Some(&s.tau_ext_est[..]),
        |s| Some(&s.tau_ext_true[..]),
    )
    .map(|(k, dt)| k as f64 * dt)
}

/// The shift `k` (samples, with the sample period) in `0..=MAX_LAG_S / dt` (at most half the
/// window) minimising the RMS over joints of `est(s[i + k]) − tru(s[i])` for window indices `i`,
/// over the pairs where both are given; ties go to the smaller shift. `None` if every candidate
/// RMS is non-finite.
fn best_shift<'a>(
    run: &'a Run,
    start: usize,
    est: impl Fn(&'a crate::record::Sample) -> Option<&'a [f64]>,
    tru: impl Fn(&'a crate::record::Sample) -> Option<&'a [f64]>,
) -> Option<(usize, f64)> {
    let s = &run.samples;
    let n = s.len();
    let n_w = n - start;
    let dt = if n >= 2 {
        (s[n - 1].t - s[0].t) / (n - 1) as f64
    } else {
        0.0
    };
    let max_shift = if dt > 0.0 {
        ((MAX_LAG_S / dt + 1e-6).floor() as usize).min(n_w / 2)
    } else {
        0
    };
    let nj = run.n_joints();
    let mut best: Option<(usize, f64)> = None;
    for k in 0..=max_shift {
        let (mut sq, mut count) = (0.0, 0usize);
        for i in start..n - k {
            let (Some(e), Some(t)) = (est(&s[i + k]), tru(&s[i])) else {
                continue;
            };
            for j in 0..nj {
                let d = e[j] - t[j];
                sq += d * d;
            }
            count += nj;
        }
        let rms = (sq / count as f64).sqrt();
        if rms.is_finite() && best.is_none_or(|(_, b)| rms < b) {
            best = Some((k, rms));
        }
    }
    best.map(|(k, _)| (k, dt))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Wrench;
    use crate::record::testing::synthetic_run;
    use crate::record::Axes;
    use std::f64::consts::{PI, SQRT_2};

    const DT: f64 = 1e-3;

    /// 3 s at 1 kHz: window [1, 3) s holds exactly two periods of a 1 Hz sine.
    fn sine(t: f64) -> f64 {
        (2.0 * PI * t).sin()
    }

    #[test]
    fn scaled_copy_gives_known_nrmse_and_zero_lag() {
        let mut run = synthetic_run(3000, DT, 2, 1, |t, s| {
            s.tau_ext_true = vec![sine(t), 2.0 * sine(t)];
            s.tau_ext_est = s.tau_ext_true.iter().map(|x| 1.2 * x).collect();
            s.external_active = true;
            s.wrench_true = vec![Wrench::from_arrays([3.0 * sine(t), 0.0, 0.0], [0.0; 3])];
            s.wrench_est = vec![Wrench::from_arrays([4.5 * sine(t), 0.0, 0.0], [0.0; 3])];
        });
        // A planar arm: fx and fz are resolved.
        run.arm_axes = vec![Axes([true, false, true, false, true, false])];
        let m = compute_metrics(&run).unwrap();
        // Error 0.2·A sin: mean square 0.04·(1 + 4)/2 / 2 joints.
        let rmse = (0.04 * 5.0 / 4.0_f64).sqrt();
        assert!((m.torque_rmse_nm - rmse).abs() < 1e-12, "{m:?}");
        assert!((m.torque_nrmse.unwrap() - rmse / 2.0).abs() < 1e-12);
        assert_eq!(m.lag_s, Some(0.0));
        // Force: error 1.5 sin on fx only, averaged with fz → rms 1.5/√2/√2 = 0.75; peak 3.
        assert!((m.wrench_rmse_n.unwrap() - 0.75).abs() < 1e-12);
        assert!((m.wrench_nrmse.unwrap() - 0.25).abs() < 1e-12);
        assert_eq!(m.free_peak_nm, None); // force active from t0
        assert!((m.duration_s - 2.999).abs() < 1e-12);
    }

    #[test]
    fn delayed_copy_gives_its_delay() {
        let pulse = |t: f64| (-((t - 2.0) / 0.2).powi(2)).exp();
        let run = synthetic_run(4000, DT, 3, 2, |t, s| {
            s.tau_ext_true = vec![pulse(t), -pulse(t), 0.0];
            s.tau_ext_est = vec![pulse(t - 0.137), -pulse(t - 0.137), 0.0];
        });
        let m = compute_metrics(&run).unwrap();
        assert!((m.lag_s.unwrap() - 0.137).abs() < 1e-9, "{m:?}");
    }

    #[test]
    fn tracking_error_uses_true_position() {
        let run = synthetic_run(2001, DT, 2, 2, |t, s| {
            s.q_ref = vec![0.1 * sine(t), 0.0];
            s.q_true = vec![0.1 * sine(t) - 0.02, 0.03];
            s.q_meas = vec![5.0, 5.0]; // noisy measurement is ignored
        });
        let m = compute_metrics(&run).unwrap();
        let rms = ((0.02f64.powi(2) + 0.03f64.powi(2)) / 2.0).sqrt();
        assert!((m.tracking_rms_rad - rms).abs() < 1e-12);
        assert!((m.tracking_max_rad - 0.03).abs() < 1e-12);
    }

    #[test]
    fn no_force_run_gives_nulls() {
        let run = synthetic_run(3000, DT, 2, 2, |t, s| {
            // Start-up transient before t0 is excluded from the free peak.
            let spurious = if t < 1.0 { 10.0 } else { 0.035 * sine(t) };
            s.tau_ext_est = vec![spurious, -0.5 * spurious];
        });
        let m = compute_metrics(&run).unwrap();
        assert_eq!(m.torque_nrmse, None);
        assert_eq!(m.wrench_nrmse, None);
        assert_eq!(m.lag_s, None);
        assert!((m.free_peak_nm.unwrap() - 0.035).abs() < 1e-12);
        assert!((m.torque_rmse_nm - 0.035 / SQRT_2 * (1.25f64 / 2.0).sqrt()).abs() < 1e-12);
        let json: serde_json::Value = serde_json::from_str(&m.to_json()).unwrap();
        assert!(json["lag_s"].is_null() && json["torque_nrmse"].is_null());
    }

    #[test]
    fn free_peak_stops_at_first_external_force() {
        let run = synthetic_run(3000, DT, 1, 1, |t, s| {
            s.external_active = (2.0..2.5).contains(&t);
            let f = if s.external_active { 5.0 } else { 0.0 };
            s.tau_ext_true = vec![f];
            s.tau_ext_est = vec![if t < 2.0 { 0.3 * sine(t) } else { f + 1.0 }];
        });
        let m = compute_metrics(&run).unwrap();
        assert!((m.free_peak_nm.unwrap() - 0.3).abs() < 1e-12);
        assert!(m.torque_nrmse.is_some());
    }

    #[test]
    fn perturbation_metrics_and_half_sample_lag() {
        // ψ(t) a pulse; the recorded true ψ at t_k its mean over [t_k − dt, t_k], the estimate
        // ψ delayed by 37.5 ms: found as a 37-sample shift plus the half sample.
        let psi = |t: f64| 3.0 * (-((t - 2.0) / 0.2).powi(2)).exp() - 9.81;
        let mean = |t: f64| {
            (0..100)
                .map(|i| psi(t - DT * (i as f64 + 0.5) / 100.0))
                .sum::<f64>()
                / 100.0
        };
        let run = synthetic_run(4000, DT, 2, 1, |t, s| {
            s.psi_est = vec![psi(t - 0.0375), -psi(t - 0.0375)];
            if t > 0.0 {
                s.psi_true = vec![mean(t), -mean(t)];
            }
        });
        let m = compute_metrics(&run).unwrap();
        assert!((m.psi_lag_s.unwrap() - 0.0375).abs() < 1e-9, "{m:?}");
        let peak = 9.81; // |ψ| is largest away from the pulse (the pulse lowers it)
        let sq: f64 = run.samples[1000..]
            .iter()
            .map(|s| (s.psi_est[0] - s.psi_true[0]).powi(2))
            .sum();
        let rmse = (sq / 3000.0).sqrt();
        assert!((m.psi_rmse.unwrap() - rmse).abs() < 1e-12);
        assert!((m.psi_nrmse.unwrap() - rmse / peak).abs() < 1e-6);
        // Not recorded: null.
        let bare = synthetic_run(1500, DT, 1, 1, |_, _| {});
        let m = compute_metrics(&bare).unwrap();
        assert_eq!((m.psi_rmse, m.psi_nrmse, m.psi_lag_s), (None, None, None));
    }

    #[test]
    fn free_peak_force_skips_forces_and_the_settle_window() {
        let run = synthetic_run(5000, DT, 1, 2, |t, s| {
            s.external_active = (2.0..3.0).contains(&t);
            let f = if t < 1.0 {
                50.0 // start-up, excluded
            } else if s.external_active {
                10.0
            } else if t > 3.0 && t < 3.05 {
                0.7 // the estimate's decay once the force is gone: counted
            } else {
                0.1
            };
            s.wrench_est = vec![
                Wrench::from_arrays([0.6 * f, 0.0, 0.8 * f], [0.0, 5.0, 0.0]),
                Wrench::ZERO,
            ];
        });
        let m = compute_metrics(&run).unwrap();
        assert!((m.free_peak_wrench_n.unwrap() - 0.7).abs() < 1e-12, "{m:?}");
        let no_arm = synthetic_run(1500, DT, 1, 0, |_, _| {});
        assert_eq!(compute_metrics(&no_arm).unwrap().free_peak_wrench_n, None);
    }

    #[test]
    fn json_keys_in_order() {
        let run = synthetic_run(1500, DT, 1, 1, |_, _| {});
        let json = compute_metrics(&run).unwrap().to_json();
        let keys: Vec<&str> = json
            .lines()
            .filter_map(|l| l.trim().strip_prefix('"')?.split('"').next())
            .collect();
        assert_eq!(
            keys,
            [
                "scenario",
                "estimator",
                "decoupling",
                "noise",
                "duration_s",
                "window_samples",
                "tracking_rms_rad",
                "tracking_max_rad",
                "torque_rmse_nm",
                "torque_nrmse",
                "wrench_rmse_n",
                "wrench_nrmse",
                "lag_s",
                "free_peak_nm",
                "mode",
                "free_peak_wrench_n",
                "jump_rejection",
                "psi_rmse",
                "psi_nrmse",
                "psi_lag_s"
            ]
        );
    }

    #[test]
    fn empty_and_inconsistent_runs_are_errors() {
        let mut run = synthetic_run(0, DT, 2, 1, |_, _| {});
        assert!(matches!(
            compute_metrics(&run),
            Err(MetricsError::Empty { .. })
        ));
        // Only samples before t0.
        run = synthetic_run(500, DT, 2, 1, |_, _| {});
        assert!(matches!(
            compute_metrics(&run),
            Err(MetricsError::Empty { .. })
        ));
        run = synthetic_run(1500, DT, 2, 1, |_, _| {});
        run.samples[7].tau_ext_est.pop();
        assert!(matches!(compute_metrics(&run), Err(MetricsError::Shape(_))));
    }

    #[test]
    fn nan_propagates() {
        let run = synthetic_run(1500, DT, 1, 1, |t, s| {
            if t > 1.2 {
                s.q_true = vec![f64::NAN];
            }
        });
        let m = compute_metrics(&run).unwrap();
        assert!(m.tracking_max_rad.is_nan() && m.tracking_rms_rad.is_nan());
    }
}
