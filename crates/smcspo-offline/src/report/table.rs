//! Markdown comparison table of several runs' [`Metrics`].

use std::fmt::Write as _;
use std::path::Path;

use super::error::ReportError;
use smcspo_core::metrics::Metrics;

/// Value shown for a metric that has no meaning (`None`).
pub const NULL_CELL: &str = "—";

/// Significant digits shown for metric values.
const SIG: usize = 3;

/// Formats `x` with [`SIG`] significant digits: fixed notation for `1e-3 <= |x| < 1e5`,
/// exponent notation otherwise; `NaN`/`inf` as such.
fn fmt_sig(x: f64) -> String {
    if x == 0.0 {
        return "0".into();
    }
    if !x.is_finite() {
        return format!("{x}");
    }
    let e = x.abs().log10().floor() as i32;
    if (-3..5).contains(&e) {
        let decimals = (SIG as i32 - 1 - e).max(0) as usize;
        format!("{x:.decimals$}")
    } else {
        format!("{x:.*e}", SIG - 1)
    }
}

fn cell(x: Option<f64>) -> String {
    x.map_or_else(|| NULL_CELL.to_string(), fmt_sig)
}

/// Escapes a free-text cell.
fn text(s: &str) -> String {
    s.replace('|', "\\|")
}

/// The Markdown table (one row per run, in the given order) followed by a legend defining the
/// metrics.
pub fn markdown_table(metrics: &[Metrics]) -> String {
    let mut out = String::new();
    out.push_str(
        "| scenario | estimator | decoupling | noise | duration (s) | tracking RMS (rad) \
         | tracking max (rad) | torque RMSE (N·m) | torque NRMSE | force RMSE (N) \
         | force NRMSE | lag (s) | free peak (N·m) |\n",
    );
    out.push_str("|---|---|---|---|");
    out.push_str(&"---:|".repeat(9));
    out.push('\n');
    for m in metrics {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} | {} |",
            text(&m.scenario),
            text(&m.estimator),
            text(&m.decoupling),
            if m.noise { "on" } else { "off" },
            fmt_sig(m.duration_s),
            fmt_sig(m.tracking_rms_rad),
            fmt_sig(m.tracking_max_rad),
            fmt_sig(m.torque_rmse_nm),
            cell(m.torque_nrmse),
            cell(m.wrench_rmse_n),
            cell(m.wrench_nrmse),
            cell(m.lag_s),
            cell(m.free_peak_nm),
        );
    }
    out.push_str(PSI_HEADER);
    for m in metrics {
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} | {} | {} |",
            text(&m.scenario),
            text(&m.estimator),
            text(&m.decoupling),
            if m.noise { "on" } else { "off" },
            cell(m.psi_rmse),
            cell(m.psi_nrmse),
            cell(m.psi_lag_s),
            cell(m.free_peak_wrench_n),
        );
    }
    out.push_str(LEGEND);
    out
}

/// The second table of [`markdown_table`]: the perturbation and the false force.
const PSI_HEADER: &str = "
The perturbation ψ̂ against the true ψ (eqs 22, 30), and the false force:

| scenario | estimator | decoupling | noise | ψ RMSE (rad/s²) | ψ NRMSE | ψ lag (s) \
| free peak force (N) |
|---|---|---|---|---:|---:|---:|---:|
";

/// The observe-mode table: one row per scenario and noise, the two estimators side by side
/// (runs of the same scenario, mode and noise are paired, in order of appearance).
pub fn observe_table(metrics: &[Metrics]) -> String {
    let mut out = String::new();
    out.push_str(
        "| scenario | robot's controller | noise | tracking RMS (rad) \
         | SPO torque NRMSE | SPO force NRMSE | SPO lag (s) | SPO free peak (N·m) \
         | momentum torque NRMSE | momentum force NRMSE | momentum lag (s) \
         | momentum free peak (N·m) |\n",
    );
    out.push_str("|---|---|---|");
    out.push_str(&"---:|".repeat(9));
    out.push('\n');
    let mut keys: Vec<(&str, &str, bool, bool)> = Vec::new();
    for m in metrics {
        let k = (
            m.scenario.as_str(),
            m.mode.as_str(),
            m.noise,
            m.jump_rejection,
        );
        if !keys.contains(&k) {
            keys.push(k);
        }
    }
    for (scenario, mode, noise, jump) in keys {
        let of = |est: &str| {
            metrics.iter().find(|m| {
                m.scenario == scenario
                    && m.mode == mode
                    && m.noise == noise
                    && m.jump_rejection == jump
                    && m.estimator == est
            })
        };
        let (spo, mo) = (of("spo"), of("momentum"));
        let cells = |m: Option<&Metrics>| {
            m.map_or_else(
                || vec![NULL_CELL.to_string(); 4],
                |m| {
                    vec![
                        cell(m.torque_nrmse),
                        cell(m.wrench_nrmse),
                        cell(m.lag_s),
                        cell(m.free_peak_nm),
                    ]
                },
            )
        };
        let tracking = spo
            .or(mo)
            .map_or_else(|| NULL_CELL.to_string(), |m| fmt_sig(m.tracking_rms_rad));
        let _ = writeln!(
            out,
            "| {} | {} | {} | {} | {} | {} |",
            text(scenario),
            text(mode.strip_prefix("observe/").unwrap_or(mode)),
            match (noise, jump) {
                (false, false) => "off",
                (false, true) => "off, jump rejection",
                (true, false) => "on",
                (true, true) => "on, jump rejection",
            },
            tracking,
            cells(spo).join(" | "),
            cells(mo).join(" | "),
        );
    }
    out.push_str(OBSERVE_LEGEND);
    out
}

const OBSERVE_LEGEND: &str = "
Observe mode: the simulator's built-in controller drives the robot along the scenario's
reference; SMCSPO's estimators see the published positions and the efforts the plant applied,
and command nothing. Model decoupling, exact model. Metrics as in the control table (over
t ≥ t0 = 1 s); **tracking RMS** is that of the robot's own controller. **jump rejection**:
the estimators' measurement with the noise's steps taken out (`control.jump_rejection`,
docs/noise.md), an option beside the paper's observer.
";

/// Writes [`markdown_table`] to `path`.
pub fn write_markdown_table(metrics: &[Metrics], path: &Path) -> Result<(), ReportError> {
    std::fs::write(path, markdown_table(metrics)).map_err(|e| ReportError::io(path, e))
}

const LEGEND: &str = "
All metrics over t ≥ t0 (the run's settling time, default 1 s). `—`: no meaning for the run
(no external force, no arm, or no force-free interval).

- **tracking RMS / max**: RMS and maximum over joints and time of |q_ref − q_true| (true,
  noise-free position).
- **torque RMSE**: RMS over joints and time of τ̂_ext − τ_ext; **torque NRMSE**: that divided by
  the peak |τ_ext| of the run.
- **force RMSE**: RMS over arms, time and the planar components (fx, fz) of the end-effector
  force error; **force NRMSE**: that divided by the peak true force norm √(fx² + fz²).
- **lag**: time shift in [0, 0.5] s minimising the RMS of τ̂_ext(t + lag) − τ_ext(t).
- **free peak**: max |τ̂_ext| over joints while no external force acts (from t0 until the first
  external force, or the whole run if there is none).
- **ψ RMSE**: RMS over joints and time of ψ̂ − ψ, ψ = θ̈ − α3 ū the perturbation each joint's
  observer sees (eq 30; its mean over each control interval, from the true velocities); **ψ
  NRMSE**: that divided by the peak |ψ|. In `paper` decoupling ψ carries gravity, Coriolis and
  the coupling between joints besides the external torque; in `model` decoupling it is
  M⁻¹τ_ext plus model error, so with no external force there is nothing to track and its
  NRMSE means little. The ψ columns are the same for both estimators (the SPO runs in both).
- **ψ lag**: the shift minimising the RMS of ψ̂(t + lag) − ψ(t), plus half a sample (ψ is a
  mean over the interval ending at t), to ±0.5 ms.
- **free peak force**: max over arms of |F̂| (the estimated force) at every time from t0 on
  when no external force, contact or joint disturbance acts, including after a force is gone.
";

#[cfg(test)]
mod tests {
    use super::*;

    fn metrics(noise: bool, force: bool) -> Metrics {
        Metrics {
            scenario: "case1|free".into(),
            estimator: "smcspo".into(),
            mode: "control".into(),
            decoupling: "diagonal".into(),
            noise,
            duration_s: 20.0,
            window_samples: 19_000,
            tracking_rms_rad: 0.0123456,
            tracking_max_rad: 0.05,
            torque_rmse_nm: 2.5e-7,
            torque_nrmse: force.then_some(0.1234),
            wrench_rmse_n: Some(12345.6),
            wrench_nrmse: force.then_some(0.5),
            lag_s: force.then_some(0.012),
            free_peak_nm: Some(f64::NAN),
            free_peak_wrench_n: Some(0.25),
            jump_rejection: false,
            psi_rmse: Some(0.5),
            psi_nrmse: force.then_some(0.0125),
            psi_lag_s: force.then_some(0.0255),
        }
    }

    #[test]
    fn formats_rows_nulls_and_precision() {
        let t = markdown_table(&[metrics(false, false), metrics(true, true)]);
        let lines: Vec<&str> = t.lines().collect();
        assert!(lines[0].starts_with("| scenario |"));
        assert_eq!(lines[0].matches('|').count(), lines[1].matches('|').count());
        assert_eq!(
            lines[2],
            "| case1\\|free | smcspo | diagonal | off | 20.0 | 0.0123 | 0.0500 | 2.50e-7 | — \
             | 12346 | — | — | NaN |"
        );
        assert!(
            lines[3].contains("| on |") && lines[3].contains("| 0.123 | 12346 | 0.500 | 0.0120 |")
        );
        assert!(t.contains("**lag**"));
        let psi: Vec<&str> = lines
            .iter()
            .skip_while(|l| !l.contains("ψ RMSE (rad/s²)"))
            .copied()
            .collect();
        assert_eq!(psi[0].matches('|').count(), psi[1].matches('|').count());
        assert_eq!(
            psi[2],
            "| case1\\|free | smcspo | diagonal | off | 0.500 | — | — | 0.250 |"
        );
        assert_eq!(
            psi[3],
            "| case1\\|free | smcspo | diagonal | on | 0.500 | 0.0125 | 0.0255 | 0.250 |"
        );
    }

    #[test]
    fn fmt_sig_cases() {
        assert_eq!(fmt_sig(0.0), "0");
        assert_eq!(fmt_sig(1.0), "1.00");
        assert_eq!(fmt_sig(-0.035), "-0.0350");
        assert_eq!(fmt_sig(99999.0), "99999");
        assert_eq!(fmt_sig(0.000999), "9.99e-4");
    }
}
