//! Post-processing of a recorded closed-loop run: metrics (JSON), CSV export, PNG figures in the
//! style of the paper, and a Markdown comparison table. Pure functions of a [`Run`]; no
//! dependence on the model, simulator or controller.
//!
//! ```no_run
//! # use smcspo::offline::report::*;
//! # fn demo(run: &Run) -> Result<(), ReportError> {
//! let dir = std::path::Path::new("out/case2");
//! let report = write_run_report(run, dir)?; // run.csv, metrics.json, *.png
//! let table = markdown_table(&[report.metrics]);
//! # Ok(()) }
//! ```

pub mod csv;
pub mod error;
pub mod metrics;
pub mod plots;
pub mod record;
pub mod table;

use std::path::{Path, PathBuf};

pub use self::csv::{csv_header, write_csv, write_csv_to, CsvWriteError};
pub use error::ReportError;
pub use metrics::{compute_metrics, write_metrics_json, Metrics};
pub use plots::write_plots;
pub use record::{PlanarWrench, Run, RunMeta, Sample, DEFAULT_SETTLE_S};
pub use table::{markdown_table, write_markdown_table};

/// Files written by [`write_run_report`].
#[derive(Debug, Clone)]
pub struct RunReport {
    /// The run's metrics (also written to `metrics.json`).
    pub metrics: Metrics,
    /// `run.csv`.
    pub csv: PathBuf,
    /// `metrics.json`.
    pub metrics_json: PathBuf,
    /// The PNG figures, see [`write_plots`].
    pub plots: Vec<PathBuf>,
}

/// Writes everything about one run into `dir` (created if needed): `run.csv`, `metrics.json`
/// and the figures of [`write_plots`].
pub fn write_run_report(run: &Run, dir: &Path) -> Result<RunReport, ReportError> {
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))?;
    let metrics = compute_metrics(run)?;
    let csv = dir.join("run.csv");
    write_csv(run, &csv)?;
    let metrics_json = dir.join("metrics.json");
    write_metrics_json(&metrics, &metrics_json)?;
    let plots = write_plots(run, dir)?;
    Ok(RunReport {
        metrics,
        csv,
        metrics_json,
        plots,
    })
}
