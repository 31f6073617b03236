//! Post-processing of a recorded closed-loop run: metrics (JSON), CSV export, PNG figures in the
//! style of the paper, and a Markdown comparison table. Pure functions of a [`Run`]; no
//! dependence on the model, simulator or controller.
//!
//! ```no_run
//! # use smcspo_offline::report::*;
//! # fn demo(run: &Run) -> Result<(), ReportError> {
//! let dir = std::path::Path::new("out/case2");
//! let report = write_run_report(run, dir)?; // run.csv, run.mcap, metrics.json, *.png
//! let table = markdown_table(&[report.metrics]);
//! # Ok(()) }
//! ```

pub mod csv;
pub mod error;
pub mod mcap;
pub mod plots;
pub mod table;

use std::path::{Path, PathBuf};

pub use self::csv::{csv_header, write_csv, write_csv_to, CsvWriteError};
pub use error::ReportError;
pub use mcap::{write_run_mcap, McapFrames};
pub use plots::{write_frontier_plot, write_plots};
pub use smcspo_core::metrics::{compute_metrics, Metrics, MetricsError};
pub use smcspo_core::record::{Axes, Run, RunMeta, Sample, DEFAULT_SETTLE_S};
pub use table::{markdown_table, observe_table, write_markdown_table};

/// Writes `metrics` as pretty JSON to `path`.
pub fn write_metrics_json(metrics: &Metrics, path: &Path) -> Result<(), ReportError> {
    let json = serde_json::to_string_pretty(metrics).map_err(|source| ReportError::Json {
        path: path.to_path_buf(),
        source,
    })?;
    std::fs::write(path, json + "\n").map_err(|e| ReportError::io(path, e))
}

/// Files written by [`write_run_report`].
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The run's metrics (also written to `metrics.json`).
    pub metrics: Metrics,
    /// `run.csv`.
    pub csv: PathBuf,
    /// `run.mcap`: the run as the DDS pair's topics ([`write_run_mcap`]).
    pub mcap: PathBuf,
    /// `metrics.json`.
    pub metrics_json: PathBuf,
    /// The PNG figures, see [`write_plots`].
    pub plots: Vec<PathBuf>,
}

/// Writes everything about one run into `dir` (created if needed): `run.csv`, `run.mcap`,
/// `metrics.json` and the figures of [`write_plots`]. The wrench topics of `run.mcap` take their
/// frames from the preset the run names ([`McapFrames::of_run`]); see
/// [`write_run_report_with`] to give them.
pub fn write_run_report(run: &Run, dir: &Path) -> Result<RunReport, ReportError> {
    write_run_report_with(run, dir, None)
}

/// [`write_run_report`] with the frames of `run.mcap` given (`None`: [`McapFrames::of_run`]).
pub fn write_run_report_with(
    run: &Run,
    dir: &Path,
    frames: Option<&McapFrames>,
) -> Result<RunReport, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))?;
    let metrics = compute_metrics(run)?;
    let csv = dir.join("run.csv");
    write_csv(run, &csv)?;
    let mcap = dir.join("run.mcap");
    let own;
    let frames = match frames {
        Some(f) => f,
        None => {
            own = McapFrames::of_run(run);
            &own
        }
    };
    write_run_mcap(run, frames, &mcap)?;
    let metrics_json = dir.join("metrics.json");
    write_metrics_json(&metrics, &metrics_json)?;
    let plots = write_plots(run, dir)?;
    Ok(RunReport {
        metrics,
        csv,
        mcap,
        metrics_json,
        plots,
    })
}
