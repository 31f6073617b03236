//! `smcspo identify`: excite the simulated plant of a preset (or read a recorded run), fit
//! friction and payloads ([`smcspo_core::identify`]) and write a `control:` YAML that the
//! controller node (`control_params_file`) and `smcspo scenario --params` accept.

use smcspo_core::identify::{self, IdentifyOptions, Recording};
use smcspo_core::scenario::Setup;
use std::path::Path;

/// Read a recording from a run's CSV (`smcspo scenario`'s `run.csv`, or any CSV with a `t_s`
/// column and `<joint>_meas_rad`, `<joint>_effort_nm` per joint of the model, the effort being
/// the torque applied from that row's time to the next).
pub fn read_csv(path: &Path, joints: &[String]) -> Result<Recording, String> {
    let text = std::fs::read_to_string(path).map_err(|e| format!("{}: {e}", path.display()))?;
    let mut lines = text.lines();
    let header: Vec<&str> = lines
        .next()
        .ok_or_else(|| format!("{}: empty file", path.display()))?
        .split(',')
        .collect();
    let col = |name: &str| -> Result<usize, String> {
        header
            .iter()
            .position(|h| *h == name)
            .ok_or_else(|| format!("{}: no column '{name}'", path.display()))
    };
    let sanitize = |s: &str| -> String {
        s.chars()
            .map(|c| {
                if c.is_ascii_alphanumeric() || c == '_' {
                    c
                } else {
                    '_'
                }
            })
            .collect()
    };
    let t_col = col("t_s")?;
    let q_cols = joints
        .iter()
        .map(|j| col(&format!("{}_meas_rad", sanitize(j))))
        .collect::<Result<Vec<_>, _>>()?;
    let e_cols = joints
        .iter()
        .map(|j| col(&format!("{}_effort_nm", sanitize(j))))
        .collect::<Result<Vec<_>, _>>()?;
    let mut rec = Recording::new(joints.len());
    let mut q = vec![0.0; joints.len()];
    let mut e = vec![0.0; joints.len()];
    for (i, line) in lines.enumerate() {
        let f: Vec<&str> = line.split(',').collect();
        let num = |c: usize| -> Result<f64, String> {
            f.get(c)
                .and_then(|s| s.trim().parse::<f64>().ok())
                .ok_or_else(|| {
                    format!(
                        "{}: line {}: column '{}' is not a number",
                        path.display(),
                        i + 2,
                        header[c]
                    )
                })
        };
        let t = num(t_col)?;
        for j in 0..joints.len() {
            q[j] = num(q_cols[j])?;
            e[j] = num(e_cols[j])?;
        }
        rec.push(t, &q, &e);
    }
    Ok(rec)
}

/// Fit and render: the YAML text (with the report as comments) and the report for stderr.
pub fn fit(
    setup: &Setup,
    rec: &Recording,
    opts: &IdentifyOptions,
    source: &str,
    notes: &[String],
) -> Result<String, String> {
    let mut model = setup.model.clone();
    // The model the controller has without any payload.
    model
        .set_payloads(&[], "control.payload")
        .map_err(|e| e.to_string())?;
    let mut fit = identify::identify(&model, rec, opts).map_err(|e| e.to_string())?;
    fit.notes.extend(notes.iter().cloned());
    Ok(fit.to_yaml(source))
}
