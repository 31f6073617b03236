//! CSV export of a run: one header line naming every column with its unit, then one row per
//! sample. Columns, grouped by quantity (each group over all joints in model order, or all arms):
//!
//! `t_s`, `<joint>_ref_rad`, `<joint>_ref_vel_rad_s`, `<joint>_meas_rad`, `<joint>_true_rad`,
//! `<joint>_true_vel_rad_s`, `<joint>_est_rad`, `<joint>_est_vel_rad_s`,
//! `<joint>_tau_ext_true_nm`, `<joint>_tau_ext_est_nm`, `<joint>_effort_nm`,
//! `<arm>_force_{x,y,z}_true_n`, `<arm>_torque_{x,y,z}_true_nm`, `<arm>_force_{x,y,z}_est_n`,
//! `<arm>_torque_{x,y,z}_est_nm` (the wrench the environment exerts on the end effector, at its
//! origin, in the end-effector frame), `external_active` (0 or 1), then, when the run recorded
//! the perturbation, `<joint>_psi_est_rad_s2` (ψ̂, eq 22) and `<joint>_psi_true_rad_s2` (the
//! true ψ = θ̈ − α3 ū of eq 30, [`smcspo_core::perturbation`]); a sample without one (the
//! first sample has no interval for the true ψ) leaves its cells empty.
//!
//! Names are sanitised to `[A-Za-z0-9_]`. Numbers are written in their shortest round-trip form
//! (exponent notation outside `1e-4 <= |x| < 1e15`), so the file reproduces the run exactly.

use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::Path;

use super::error::ReportError;
use smcspo_core::model::{LinkFrame, Wrench};
use smcspo_core::record::{Run, Sample};

/// Per-joint column groups: suffix and accessor.
type JointColumn = (&'static str, fn(&Sample) -> &[f64]);
const JOINT_COLUMNS: [JointColumn; 10] = [
    ("ref_rad", |s| &s.q_ref),
    ("ref_vel_rad_s", |s| &s.qd_ref),
    ("meas_rad", |s| &s.q_meas),
    ("true_rad", |s| &s.q_true),
    ("true_vel_rad_s", |s| &s.qd_true),
    ("est_rad", |s| &s.q_est),
    ("est_vel_rad_s", |s| &s.qd_est),
    ("tau_ext_true_nm", |s| &s.tau_ext_true),
    ("tau_ext_est_nm", |s| &s.tau_ext_est),
    ("effort_nm", |s| &s.effort),
];

/// Per-joint perturbation column groups, written when the run recorded them; a sample without
/// one leaves its cells empty.
const PSI_COLUMNS: [JointColumn; 2] = [
    ("psi_est_rad_s2", |s| &s.psi_est),
    ("psi_true_rad_s2", |s| &s.psi_true),
];

/// Whether any sample of `run` carries a perturbation.
fn has_psi(run: &Run) -> bool {
    run.samples
        .iter()
        .any(|s| !s.psi_est.is_empty() || !s.psi_true.is_empty())
}

/// Per-arm wrench column groups: true then estimated.
type ArmColumn = (&'static str, fn(&Sample) -> &[Wrench<LinkFrame>]);
const ARM_COLUMNS: [ArmColumn; 2] = [("true", |s| &s.wrench_true), ("est", |s| &s.wrench_est)];

/// Replaces anything outside `[A-Za-z0-9_]` by `_` so names are safe CSV column names.
pub(crate) fn sanitize(name: &str) -> String {
    name.chars()
        .map(|c| {
            if c.is_ascii_alphanumeric() || c == '_' {
                c
            } else {
                '_'
            }
        })
        .collect()
}

/// The column names of [`write_csv`] for this run.
pub fn csv_header(run: &Run) -> Vec<String> {
    let joints: Vec<String> = run.joint_names.iter().map(|n| sanitize(n)).collect();
    let arms: Vec<String> = run.arm_names.iter().map(|n| sanitize(n)).collect();
    let mut cols = vec!["t_s".to_string()];
    for (suffix, _) in JOINT_COLUMNS {
        cols.extend(joints.iter().map(|j| format!("{j}_{suffix}")));
    }
    for (kind, _) in ARM_COLUMNS {
        for a in &arms {
            for axis in ["x", "y", "z"] {
                cols.push(format!("{a}_force_{axis}_{kind}_n"));
            }
            for axis in ["x", "y", "z"] {
                cols.push(format!("{a}_torque_{axis}_{kind}_nm"));
            }
        }
    }
    cols.push("external_active".into());
    if has_psi(run) {
        for (suffix, _) in PSI_COLUMNS {
            cols.extend(joints.iter().map(|j| format!("{j}_{suffix}")));
        }
    }
    cols
}

/// Writes one number in shortest round-trip form, without allocating.
fn write_num<W: Write>(w: &mut W, x: f64) -> std::io::Result<()> {
    let a = x.abs();
    if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&a) {
        write!(w, "{x}")
    } else {
        write!(w, "{x:e}")
    }
}

/// Writes `run` as CSV to any writer (see the module documentation for the layout).
/// The run is validated first; I/O errors are returned unwrapped for the caller to attribute.
pub fn write_csv_to<W: Write>(run: &Run, mut w: W) -> Result<(), CsvWriteError> {
    run.validate()
        .map_err(|e| CsvWriteError::Report(e.into()))?;
    let io = CsvWriteError::Io;
    w.write_all(csv_header(run).join(",").as_bytes())
        .map_err(io)?;
    w.write_all(b"\n").map_err(io)?;
    let psi = has_psi(run);
    let nj = run.n_joints();
    for s in &run.samples {
        write_num(&mut w, s.t).map_err(io)?;
        for (_, get) in JOINT_COLUMNS {
            for &x in get(s) {
                w.write_all(b",").map_err(io)?;
                write_num(&mut w, x).map_err(io)?;
            }
        }
        for (_, get) in ARM_COLUMNS {
            for wr in get(s) {
                for x in wr.to_array() {
                    w.write_all(b",").map_err(io)?;
                    write_num(&mut w, x).map_err(io)?;
                }
            }
        }
        w.write_all(if s.external_active { b",1" } else { b",0" })
            .map_err(io)?;
        if psi {
            for (_, get) in PSI_COLUMNS {
                let v = get(s);
                for j in 0..nj {
                    w.write_all(b",").map_err(io)?;
                    if let Some(&x) = v.get(j) {
                        write_num(&mut w, x).map_err(io)?;
                    }
                }
            }
        }
        w.write_all(b"\n").map_err(io)?;
    }
    w.flush().map_err(io)
}

/// Error of [`write_csv_to`]: either the run is invalid or the writer failed.
#[derive(Debug, thiserror::Error)]
pub enum CsvWriteError {
    /// The run is inconsistent.
    #[error(transparent)]
    Report(ReportError),
    /// The writer failed.
    #[error(transparent)]
    Io(std::io::Error),
}

/// Writes `run` as CSV to the file `path` (created or truncated).
pub fn write_csv(run: &Run, path: &Path) -> Result<(), ReportError> {
    let file = File::create(path).map_err(|e| ReportError::io(path, e))?;
    write_csv_to(run, BufWriter::with_capacity(1 << 16, file)).map_err(|e| match e {
        CsvWriteError::Report(r) => r,
        CsvWriteError::Io(e) => ReportError::io(path, e),
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use smcspo_core::record::testing::synthetic_run;

    #[test]
    fn header_and_row_round_trip() {
        let mut run = synthetic_run(3, 1e-3, 2, 1, |t, s| {
            s.q_ref = vec![t + 0.1, -t];
            s.qd_true = vec![1e-17, 3.5e20];
            s.tau_ext_est = vec![-0.035, 1.0 / 3.0];
            s.wrench_true = vec![Wrench::from_arrays([1.5, 0.0, -2.25], [0.0, 0.125, 0.0])];
            s.wrench_est = vec![Wrench::from_arrays([1.25, 0.0, -2.0], [0.0, 0.1, 0.0])];
            s.external_active = t > 0.0015;
        });
        run.joint_names[1] = "arm 0/joint-1".into();
        let mut buf = Vec::new();
        write_csv_to(&run, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 1 + 10 * 2 + 12 + 1);
        assert_eq!(header, csv_header(&run));
        assert_eq!(header[0], "t_s");
        assert_eq!(header[1], "arm0_joint0_ref_rad");
        assert_eq!(header[2], "arm_0_joint_1_ref_rad");
        assert_eq!(header[21], "arm0_force_x_true_n");
        assert_eq!(header[22], "arm0_force_y_true_n");
        assert_eq!(header[30], "arm0_torque_x_est_nm");
        assert_eq!(header[32], "arm0_torque_z_est_nm");
        assert_eq!(header[33], "external_active");

        let rows: Vec<Vec<f64>> = lines
            .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
            .collect();
        assert_eq!(rows.len(), 3);
        let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
        let (r, s) = (&rows[2], &run.samples[2]);
        assert_eq!(r[col("t_s")], s.t);
        assert_eq!(r[col("arm_0_joint_1_ref_rad")], s.q_ref[1]);
        assert_eq!(r[col("arm0_joint0_true_vel_rad_s")], 1e-17);
        assert_eq!(r[col("arm_0_joint_1_true_vel_rad_s")], 3.5e20);
        assert_eq!(r[col("arm_0_joint_1_tau_ext_est_nm")], 1.0 / 3.0);
        assert_eq!(r[col("arm0_force_z_true_n")], -2.25);
        assert_eq!(r[col("arm0_force_x_est_n")], 1.25);
        assert_eq!(r[col("external_active")], 1.0);
        assert_eq!(rows[0][col("external_active")], 0.0);
    }

    #[test]
    fn perturbation_columns_when_recorded() {
        let run = synthetic_run(3, 1e-3, 2, 1, |t, s| {
            s.psi_est = vec![t, -2.5];
            if t > 0.0 {
                s.psi_true = vec![1.0 / 3.0, 7e-9];
            }
        });
        let mut buf = Vec::new();
        write_csv_to(&run, &mut buf).unwrap();
        let text = String::from_utf8(buf).unwrap();
        let mut lines = text.lines();
        let header: Vec<&str> = lines.next().unwrap().split(',').collect();
        assert_eq!(header.len(), 1 + 10 * 2 + 12 + 1 + 2 * 2);
        assert_eq!(header[34], "arm0_joint0_psi_est_rad_s2");
        assert_eq!(header[37], "arm0_joint1_psi_true_rad_s2");
        let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
        // The first sample has no true ψ: empty cells, the estimate written.
        assert_eq!(rows[0].len(), header.len());
        assert_eq!(&rows[0][34..], ["0", "-2.5", "", ""]);
        assert_eq!(rows[2][36].parse::<f64>().unwrap(), 1.0 / 3.0);
        assert_eq!(rows[2][37].parse::<f64>().unwrap(), 7e-9);
        // Not recorded: no columns.
        let bare = synthetic_run(2, 1e-3, 2, 1, |_, _| {});
        assert_eq!(csv_header(&bare).len(), 1 + 10 * 2 + 12 + 1);
    }

    #[test]
    fn io_error_names_the_path() {
        let run = synthetic_run(2, 1e-3, 1, 1, |_, _| {});
        let path = Path::new("/nonexistent-dir-smcspo/run.csv");
        let err = write_csv(&run, path).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent-dir-smcspo/run.csv"),
            "{err}"
        );
    }
}
