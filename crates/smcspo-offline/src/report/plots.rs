//! PNG figures of one run, in the style of the paper's figures.
//!
//! Text is rendered with the DejaVu Sans font embedded from `assets/DejaVuSans.ttf` (registered
//! with plotters' `ab_glyph` backend), so no system font library is needed. Each series is
//! decimated to at most [`MAX_POINTS`] points by min/max bucketing, which keeps peaks and
//! contact oscillations visible. Intervals where `external_active` is set are shaded.

use std::path::{Path, PathBuf};
use std::sync::OnceLock;

use plotters::coord::Shift;
use plotters::prelude::*;
use plotters::style::{register_font, FontStyle};

use super::error::ReportError;
use smcspo_core::metrics::MetricsError;
use smcspo_core::record::{Run, Sample};

/// Maximum number of points drawn per series.
pub const MAX_POINTS: usize = 2000;

const FONT: &str = "sans-serif";
const TRUE_COLOR: RGBColor = RGBColor(0, 0, 0);
const EST_COLOR: RGBColor = RGBColor(220, 30, 30);
const REF_COLOR: RGBColor = RGBColor(30, 90, 220);
const SHADE_COLOR: RGBColor = RGBColor(255, 225, 170);

/// Registers the embedded font once; plotters looks fonts up by family name.
fn ensure_font() -> Result<(), String> {
    static REGISTERED: OnceLock<Result<(), String>> = OnceLock::new();
    REGISTERED
        .get_or_init(|| {
            register_font(
                FONT,
                FontStyle::Normal,
                include_bytes!("../../assets/DejaVuSans.ttf"),
            )
            .map_err(|_| "embedded font assets/DejaVuSans.ttf is invalid".to_string())
        })
        .clone()
}

/// One line of a panel.
struct Series {
    label: &'static str,
    color: RGBColor,
    width: u32,
    points: Vec<(f64, f64)>,
}

/// One subplot.
struct Panel {
    title: String,
    y_label: &'static str,
    series: Vec<Series>,
}

/// Min/max decimation of `y(t)` over samples to at most `max_points` points: each bucket of
/// consecutive samples contributes its minimum and maximum, in time order. Non-finite values are
/// skipped.
fn decimate(samples: &[Sample], max_points: usize, y: impl Fn(&Sample) -> f64) -> Vec<(f64, f64)> {
    let n = samples.len();
    let finite = |s: &Sample| {
        let v = y(s);
        v.is_finite().then_some((s.t, v))
    };
    if n <= max_points {
        return samples.iter().filter_map(finite).collect();
    }
    let buckets = (max_points / 2).max(1);
    let mut out = Vec::with_capacity(2 * buckets);
    for b in 0..buckets {
        let chunk = &samples[b * n / buckets..(b + 1) * n / buckets];
        let mut lo: Option<(usize, f64)> = None;
        let mut hi: Option<(usize, f64)> = None;
        for (i, s) in chunk.iter().enumerate() {
            let v = y(s);
            if !v.is_finite() {
                continue;
            }
            if lo.is_none_or(|(_, m)| v < m) {
                lo = Some((i, v));
            }
            if hi.is_none_or(|(_, m)| v > m) {
                hi = Some((i, v));
            }
        }
        if let (Some((i, a)), Some((k, c))) = (lo, hi) {
            let (first, second) = if i <= k {
                ((i, a), (k, c))
            } else {
                ((k, c), (i, a))
            };
            out.push((chunk[first.0].t, first.1));
            if second.0 != first.0 {
                out.push((chunk[second.0].t, second.1));
            }
        }
    }
    out
}

/// Time intervals where `external_active` is set, merging gaps shorter than `min_gap` (so a
/// chattering contact gives a few bands, not thousands).
fn active_intervals(samples: &[Sample], min_gap: f64) -> Vec<(f64, f64)> {
    let mut out: Vec<(f64, f64)> = Vec::new();
    let mut i = 0;
    while i < samples.len() {
        if !samples[i].external_active {
            i += 1;
            continue;
        }
        let start = samples[i].t;
        while i < samples.len() && samples[i].external_active {
            i += 1;
        }
        let end = samples[i.min(samples.len() - 1)].t;
        match out.last_mut() {
            Some(last) if start - last.1 < min_gap => last.1 = end,
            _ => out.push((start, end)),
        }
    }
    out
}

/// `(rows, cols)` of the joint grid and the grid slot of joint `j`. With `n_joints` a multiple of
/// the number of arms, joints are taken arm-major (model order): one column per arm.
fn joint_grid(n_joints: usize, n_arms: usize) -> (usize, usize, impl Fn(usize) -> usize) {
    let (rows, cols, per_arm) = if n_arms > 0 && n_joints.is_multiple_of(n_arms) && n_joints > 0 {
        (n_joints / n_arms, n_arms, n_joints / n_arms)
    } else {
        let cols = n_joints.clamp(1, 2);
        (n_joints.div_ceil(cols).max(1), cols, 0)
    };
    let slot = move |j: usize| {
        if per_arm > 0 {
            (j % per_arm) * cols + j / per_arm
        } else {
            j
        }
    };
    (rows, cols, slot)
}

fn plot_err(path: &Path, e: impl std::fmt::Display) -> ReportError {
    ReportError::Plot {
        path: path.to_path_buf(),
        message: e.to_string(),
    }
}

/// Draws `panels` in a `rows × cols` grid (panel `k` in slot `slot[k]`) under `title`.
fn draw_figure(
    path: &Path,
    title: &str,
    (rows, cols): (usize, usize),
    panels: &[(usize, Panel)],
    t_range: (f64, f64),
    shade: &[(f64, f64)],
) -> Result<(), ReportError> {
    let pe = |e| plot_err(path, e);
    let size = (800 * cols.max(2) as u32, 70 + 300 * rows as u32);
    let root = BitMapBackend::new(path, size).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let body = root.titled(title, (FONT, 26)).map_err(pe)?;
    let areas = body.split_evenly((rows, cols));
    for (slot, panel) in panels {
        draw_panel(&areas[*slot], panel, t_range, shade).map_err(pe)?;
    }
    root.present().map_err(pe)
}

type AreaResult<'a> = Result<
    (),
    DrawingAreaErrorKind<<BitMapBackend<'a> as plotters::prelude::DrawingBackend>::ErrorType>,
>;

fn draw_panel<'a>(
    area: &DrawingArea<BitMapBackend<'a>, Shift>,
    panel: &Panel,
    (t0, t1): (f64, f64),
    shade: &[(f64, f64)],
) -> AreaResult<'a> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for &(_, y) in panel.series.iter().flat_map(|s| &s.points) {
        lo = lo.min(y);
        hi = hi.max(y);
    }
    if lo > hi {
        (lo, hi) = (-1.0, 1.0);
    }
    let pad = if hi - lo > 1e-12 * (1.0 + hi.abs()) {
        0.06 * (hi - lo)
    } else {
        0.1 * hi.abs().max(1e-3)
    };
    let (lo, hi) = (lo - pad, hi + pad);

    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, (FONT, 20))
        .margin(8)
        .margin_right(20)
        .x_label_area_size(45)
        .y_label_area_size(80)
        .build_cartesian_2d(t0..t1, lo..hi)?;
    chart
        .configure_mesh()
        .x_desc("time (s)")
        .y_desc(panel.y_label)
        .label_style((FONT, 14))
        .axis_desc_style((FONT, 16))
        .light_line_style(RGBColor(235, 235, 235))
        .bold_line_style(RGBColor(205, 205, 205))
        .draw()?;
    if !shade.is_empty() {
        chart
            .draw_series(
                shade.iter().map(|&(a, b)| {
                    Rectangle::new([(a, lo), (b, hi)], SHADE_COLOR.mix(0.6).filled())
                }),
            )?
            .label("external force active")
            .legend(|(x, y)| {
                Rectangle::new([(x, y - 6), (x + 20, y + 6)], SHADE_COLOR.mix(0.6).filled())
            });
    }
    for s in &panel.series {
        let style = s.color.stroke_width(s.width);
        chart
            .draw_series(LineSeries::new(s.points.iter().copied(), style))?
            .label(s.label)
            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperLeft)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(150, 150, 150))
        .label_font((FONT, 14))
        .draw()
}

/// Writes the figures of `run` into `dir` (created if needed) and returns their paths:
///
/// * `trajectory.png`: reference and real (true) position per joint, deg;
/// * `tracking_error.png`: tracking error `q_ref - q_true` per joint, deg;
/// * `torque.png`: estimated vs true external joint torque per joint, N·m;
/// * `perturbation.png` (only if the run recorded it): estimated perturbation ψ̂ vs the true
///   ψ = θ̈ − α3 ū per joint, deg/s², as the paper's Figs 6, 10, 12 and 15 (their plots did not
///   survive; the text says estimated against real perturbation over time);
/// * `wrench.png` (only if the run has arms): estimated vs true end-effector force (N) and
///   torque (N·m), end-effector frame, one row per component that some arm resolves
///   ([`Run::arm_axes`]: fx, fz and τy for a planar arm), one column per arm.
///
/// Joint panels have one column per arm when the joint count is a multiple of the arm count
/// (joints arm-major), otherwise two columns. The whole run is shown, including `t < t0`.
/// Errors: [`ReportError::Metrics`] for a run without samples or an inconsistent one, [`ReportError::Io`]/[`ReportError::Plot`] naming the file otherwise.
pub fn write_plots(run: &Run, dir: &Path) -> Result<Vec<PathBuf>, ReportError> {
    run.validate()?;
    let samples = &run.samples;
    let (Some(first), Some(last)) = (samples.first(), samples.last()) else {
        return Err(MetricsError::Empty {
            settle_s: run.meta.settle_s,
            n_samples: 0,
        }
        .into());
    };
    ensure_font().map_err(|m| plot_err(dir, m))?;
    std::fs::create_dir_all(dir).map_err(|e| ReportError::io(dir, e))?;

    let t_range = if last.t > first.t {
        (first.t, last.t)
    } else {
        (first.t, first.t + 1.0)
    };
    let shade = active_intervals(samples, 0.005 * (t_range.1 - t_range.0));
    let label = run.meta.label();
    let series = |label, color, width, f: &dyn Fn(&Sample) -> f64| Series {
        label,
        color,
        width,
        points: decimate(samples, MAX_POINTS, f),
    };
    let deg = 180.0 / std::f64::consts::PI;
    let (rows, cols, slot) = joint_grid(run.n_joints(), run.n_arms());
    let joint_panels = |y_label, make: &dyn Fn(usize) -> Vec<Series>| -> Vec<(usize, Panel)> {
        (0..run.n_joints())
            .map(|j| {
                let panel = Panel {
                    title: run.joint_names[j].clone(),
                    y_label,
                    series: make(j),
                };
                (slot(j), panel)
            })
            .collect()
    };

    let mut written = Vec::new();
    let mut figure = |name: &str, what: &str, grid, panels: Vec<(usize, Panel)>| {
        let path = dir.join(name);
        draw_figure(
            &path,
            &format!("{what} — {label}"),
            grid,
            &panels,
            t_range,
            &shade,
        )?;
        written.push(path);
        Ok::<(), ReportError>(())
    };

    figure(
        "trajectory.png",
        "Joint trajectory",
        (rows, cols),
        joint_panels("position (deg)", &|j| {
            vec![
                series("reference", REF_COLOR, 2, &|s| s.q_ref[j] * deg),
                series("real", EST_COLOR, 2, &|s| s.q_true[j] * deg),
            ]
        }),
    )?;
    figure(
        "tracking_error.png",
        "Tracking error q_ref − q",
        (rows, cols),
        joint_panels("error (deg)", &|j| {
            vec![series("tracking error", EST_COLOR, 2, &|s| {
                (s.q_ref[j] - s.q_true[j]) * deg
            })]
        }),
    )?;
    figure(
        "torque.png",
        "External joint torque",
        (rows, cols),
        joint_panels("torque (N·m)", &|j| {
            vec![
                series("true", TRUE_COLOR, 3, &|s| s.tau_ext_true[j]),
                series("estimated", EST_COLOR, 2, &|s| s.tau_ext_est[j]),
            ]
        }),
    )?;

    // The paper's Figs 6, 10, 12 and 15: estimated against real perturbation, over time.
    if samples
        .iter()
        .any(|s| !s.psi_est.is_empty() || !s.psi_true.is_empty())
    {
        let at = |v: &[f64], j: usize| v.get(j).map_or(f64::NAN, |x| x * deg);
        figure(
            "perturbation.png",
            // No combining accents: the embedded font's renderer misplaces them.
            "Perturbation: estimated against real (ψ = θ'' − α3·u_bar, eq 30)",
            (rows, cols),
            joint_panels("perturbation (deg/s²)", &|j| {
                vec![
                    series("real", TRUE_COLOR, 3, &|s| at(&s.psi_true, j)),
                    series("estimated (SPO, eq 22)", EST_COLOR, 2, &|s| {
                        at(&s.psi_est, j)
                    }),
                ]
            }),
        )?;
    }

    if run.n_arms() > 0 {
        const NAMES: [(&str, &str); 6] = [
            ("force x", "force (N)"),
            ("force y", "force (N)"),
            ("force z", "force (N)"),
            ("torque x", "torque (N·m)"),
            ("torque y", "torque (N·m)"),
            ("torque z", "torque (N·m)"),
        ];
        // The components some arm resolves, in the order above.
        let components: Vec<(usize, &str, &str)> = NAMES
            .iter()
            .enumerate()
            .filter(|(k, _)| run.arm_axes.iter().any(|a| a.0[*k]))
            .map(|(k, (name, unit))| (k, *name, *unit))
            .collect();
        let na = run.n_arms();
        let mut panels = Vec::new();
        for (a, arm) in run.arm_names.iter().enumerate() {
            for (c, &(k, name, y_label)) in components.iter().enumerate() {
                let panel = Panel {
                    title: format!("{arm}: end-effector {name}"),
                    y_label,
                    series: vec![
                        series("true", TRUE_COLOR, 3, &|s| s.wrench_true[a].to_array()[k]),
                        series("estimated", EST_COLOR, 2, &|s| {
                            s.wrench_est[a].to_array()[k]
                        }),
                    ],
                };
                panels.push((c * na + a, panel));
            }
        }
        figure(
            "wrench.png",
            "End-effector wrench",
            (components.len(), na),
            panels,
        )?;
    }
    Ok(written)
}

/// One line of the noise frontier: its name and its points `(lag ms, false peak N·m, noisy
/// torque NRMSE)`.
pub type FrontierLine = (String, Vec<(f64, f64, f64)>);

/// Colours of the noise frontier's lines, in order.
const PALETTE: [RGBColor; 8] = [
    RGBColor(30, 90, 220),
    RGBColor(0, 150, 140),
    RGBColor(120, 60, 200),
    RGBColor(150, 150, 150),
    RGBColor(0, 160, 0),
    RGBColor(230, 140, 0),
    RGBColor(0, 0, 0),
    RGBColor(200, 0, 160),
];

/// The noise frontier (`smcspo noise-frontier`): per design line (through its λd values, given
/// as `(lag ms, case I false peak N·m, case IV torque NRMSE with noise)`), the false peak
/// against the lag (log scale) and the noisy torque NRMSE against the lag, with the targets:
/// lag ≤ 30 ms and a false peak ≤ `peak_target` (N·m).
pub fn write_frontier_plot(
    series: &[FrontierLine],
    peak_target: f64,
    path: &Path,
) -> Result<(), ReportError> {
    ensure_font().map_err(|m| plot_err(path, m))?;
    let pe = |e: DrawingAreaErrorKind<_>| plot_err(path, e);
    let root = BitMapBackend::new(path, (1600, 700)).into_drawing_area();
    root.fill(&WHITE).map_err(pe)?;
    let body = root
        .titled(
            "Paper's noise: lag (case IV, no noise) against false estimates (case I) and noisy NRMSE (case IV)",
            (FONT, 24),
        )
        .map_err(pe)?;
    let areas = body.split_evenly((1, 2));
    let all = || series.iter().flat_map(|(_, v)| v.iter());
    let x_max = all().map(|p| p.0).fold(35.0f64, f64::max) * 1.05;
    let (mut y_lo, mut y_hi) = (f64::INFINITY, 0.0f64);
    for p in all() {
        y_lo = y_lo.min(p.1);
        y_hi = y_hi.max(p.1);
    }
    let (y_lo, y_hi) = (
        (y_lo.min(peak_target) * 0.7).max(1e-6),
        y_hi.max(peak_target) * 1.4,
    );
    let (mut n_lo, mut n_hi) = (f64::INFINITY, 0.15f64);
    for p in all().filter(|p| p.2.is_finite()) {
        n_lo = n_lo.min(p.2);
        n_hi = n_hi.max(p.2);
    }
    let (n_lo, n_hi) = ((n_lo.min(0.15) * 0.7).max(1e-6), n_hi * 1.4);
    // One panel: y = pick(point) on a log axis over `range`, with target lines (the first
    // one labelled) and, if `legend`, the designs' names.
    type Pick = fn(&(f64, f64, f64)) -> f64;
    struct PanelSpec<'s> {
        caption: &'s str,
        y_desc: &'s str,
        range: (f64, f64),
        pick: Pick,
        targets: Vec<[(f64, f64); 2]>,
        target_label: &'s str,
        legend: bool,
    }
    let draw = |area: &DrawingArea<BitMapBackend, Shift>, p: &PanelSpec| -> AreaResult<'_> {
        let mut c = ChartBuilder::on(area)
            .margin(10)
            .margin_right(25)
            .x_label_area_size(45)
            .y_label_area_size(80)
            .caption(p.caption, (FONT, 20))
            .build_cartesian_2d(0.0..x_max, (p.range.0..p.range.1).log_scale())?;
        c.configure_mesh()
            .x_desc("lag, case IV without noise (ms)")
            .y_desc(p.y_desc)
            .label_style((FONT, 14))
            .axis_desc_style((FONT, 16))
            .light_line_style(RGBColor(235, 235, 235))
            .draw()?;
        let target = RED.stroke_width(2);
        for (i, t) in p.targets.iter().enumerate() {
            let drawn = c.draw_series(LineSeries::new(t.iter().copied(), target))?;
            if i == 0 {
                drawn
                    .label(p.target_label)
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], target));
            }
        }
        for (k, s) in series.iter().enumerate() {
            let col = PALETTE[k % PALETTE.len()];
            let st = col.stroke_width(if s.0.contains("jump") { 3 } else { 2 });
            let drawn =
                c.draw_series(LineSeries::new(s.1.iter().map(|q| (q.0, (p.pick)(q))), st))?;
            if p.legend {
                drawn
                    .label(s.0.as_str())
                    .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], st));
            }
            c.draw_series(
                s.1.iter()
                    .map(|q| Circle::new((q.0, (p.pick)(q)), 4, col.filled())),
            )?;
        }
        c.configure_series_labels()
            .position(SeriesLabelPosition::UpperRight)
            .background_style(WHITE.mix(0.85))
            .border_style(RGBColor(150, 150, 150))
            .label_font((FONT, 14))
            .draw()
    };
    let left = PanelSpec {
        caption: "case I false peak |τ̂_ext| (N·m, log)",
        y_desc: "false peak (N·m)",
        range: (y_lo, y_hi),
        pick: |q| q.1,
        targets: vec![
            [(0.0, peak_target), (30.0, peak_target)],
            [(30.0, y_lo), (30.0, peak_target)],
        ],
        target_label: "target: ≤ 25 % of IV's true peak at lag ≤ 30 ms",
        legend: true,
    };
    let right = PanelSpec {
        caption: "case IV torque NRMSE with the paper's noise (log)",
        y_desc: "torque NRMSE",
        range: (n_lo, n_hi),
        pick: |q| q.2,
        targets: vec![[(0.0, 0.15), (x_max, 0.15)]],
        target_label: "0.15: the noisy target of cases II-IV",
        legend: false,
    };
    draw(&areas[0], &left).map_err(pe)?;
    draw(&areas[1], &right).map_err(pe)?;
    root.present().map_err(pe)
}

#[cfg(test)]
mod tests {
    use super::*;
    use smcspo_core::model::Wrench;
    use smcspo_core::record::testing::synthetic_run;

    #[test]
    fn decimation_keeps_extremes_and_bounds_points() {
        let run = synthetic_run(20_000, 1e-3, 1, 1, |t, s| {
            s.q_ref = vec![if (t - 7.3217).abs() < 5e-4 {
                9.0
            } else {
                t.sin()
            }];
        });
        let pts = decimate(&run.samples, MAX_POINTS, |s| s.q_ref[0]);
        assert!(pts.len() <= MAX_POINTS);
        assert!(pts.iter().any(|&(_, y)| y == 9.0));
        assert!(pts.windows(2).all(|w| w[0].0 < w[1].0));
    }

    #[test]
    fn intervals_merge_short_gaps() {
        let run = synthetic_run(1000, 1e-2, 1, 1, |t, s| {
            s.external_active = (2.0..5.0).contains(&t) && (t * 100.0).round() as i64 % 3 != 0
                || (7.0..8.0).contains(&t);
        });
        let iv = active_intervals(&run.samples, 0.05);
        assert_eq!(iv.len(), 2, "{iv:?}");
    }

    #[test]
    fn writes_non_empty_pngs() {
        use std::f64::consts::PI;
        let names = ["joint1", "joint2", "joint3", "joint4", "joint5", "joint6"];
        let mut run = synthetic_run(12_000, 1e-3, 6, 2, |t, s| {
            let r = 0.65 * (1.0 - (-t / 2.5).exp());
            let active = (5.0..10.0).contains(&t);
            let f = if active {
                2.0 * (1.0 - (-(t - 5.0) / 0.3).exp()) * (1.0 + 0.3 * (2.0 * PI * 3.0 * t).sin())
            } else {
                0.0
            };
            let lagged = if t > 5.05 { f * 0.97 } else { 0.0 };
            for j in 0..6 {
                let k = 1.0 + j as f64 * 0.2;
                s.q_ref[j] = r * k;
                s.q_true[j] = r * k - 0.01 * f * k + 0.002 * (-t).exp();
                s.tau_ext_true[j] = 0.3 * f / k;
                s.tau_ext_est[j] = 0.3 * lagged / k + 0.01 * (-t).exp();
            }
            s.psi_true = s.tau_ext_true.iter().map(|x| 40.0 * x - 9.8).collect();
            s.psi_est = s.tau_ext_est.iter().map(|x| 40.0 * x - 9.8).collect();
            s.wrench_true = vec![Wrench::from_arrays([f, 0.0, -0.5 * f], [0.0, 0.05 * f, 0.0]); 2];
            s.wrench_est =
                vec![
                    Wrench::from_arrays([lagged, 0.0, -0.5 * lagged], [0.0, 0.05 * lagged, 0.0]);
                    2
                ];
            s.external_active = active;
        });
        for (j, n) in names.iter().enumerate() {
            run.joint_names[j] = format!("{}_{n}", if j < 3 { "left" } else { "right" });
        }
        run.arm_names = vec!["left".into(), "right".into()];
        run.meta.scenario = "case3_collision".into();
        run.meta.noise = true;
        let dir = std::env::temp_dir().join(format!("smcspo-report-plots-{}", std::process::id()));
        let t = std::time::Instant::now();
        let files = write_plots(&run, &dir).unwrap();
        eprintln!("plots in {:?}: {files:?}", t.elapsed());
        assert_eq!(files.len(), 5);
        assert!(files.iter().any(|f| f.ends_with("perturbation.png")));
        for f in &files {
            let len = std::fs::metadata(f).unwrap().len();
            assert!(len > 10_000, "{f:?}: {len} bytes");
            let bytes = std::fs::read(f).unwrap();
            assert_eq!(&bytes[1..4], b"PNG");
        }
        if std::env::var_os("SMCSPO_KEEP_PLOTS").is_none() {
            std::fs::remove_dir_all(&dir).unwrap();
        }
    }

    #[test]
    fn empty_run_is_an_error() {
        let run = synthetic_run(0, 1e-3, 2, 1, |_, _| {});
        let dir = std::env::temp_dir().join("smcspo-report-empty");
        assert!(matches!(
            write_plots(&run, &dir),
            Err(ReportError::Metrics(MetricsError::Empty { .. }))
        ));
    }
}
