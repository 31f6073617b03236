//! The offline tool `smcspo`: model inspection, the paper's four cases, the metrics table and
//! benchmarks, all in one process over the same `control` and `sim` code as the nodes.

use super::bench;
use super::identify_cmd;
use super::report::{self, Metrics};
use clap::{Parser, Subcommand, ValueEnum};
use serde::Serialize;
use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::{estimator::EstimatorKind, Decoupling, Mode};
use smcspo_core::identify::IdentifyOptions;
use smcspo_core::model::{self, ChainData};
use smcspo_core::params::Case;
use smcspo_core::scenario;
use smcspo_core::sim::PlantControlKind;
use std::path::{Path, PathBuf};

#[derive(Parser, Debug)]
#[command(
    name = "smcspo",
    version,
    about = "SMCSPO sensorless reaction-force estimation: offline tool"
)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum OnOff {
    On,
    Off,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum EstimatorArg {
    Spo,
    Momentum,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum DecouplingArg {
    Model,
    Paper,
}

#[derive(Clone, Copy, Debug, PartialEq, ValueEnum)]
enum ModeArg {
    /// SMCSPO drives the robot and estimates.
    Control,
    /// The simulator's built-in controller drives; SMCSPO's estimators observe.
    Observe,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum PlantArg {
    /// PD with gravity compensation.
    PdGravity,
    /// Computed torque.
    ComputedTorque,
}

impl PlantArg {
    fn kind(self) -> PlantControlKind {
        match self {
            PlantArg::PdGravity => PlantControlKind::PdGravity,
            PlantArg::ComputedTorque => PlantControlKind::ComputedTorque,
        }
    }
}

#[derive(Subcommand, Debug)]
enum Command {
    /// Inspect a URDF: mass matrix, gravity, bias, Jacobian and end-effector position per arm.
    Model {
        #[arg(long)]
        urdf: PathBuf,
        /// Joint positions, comma-separated, all joints, arm after arm (rad; default zeros).
        #[arg(long, allow_hyphen_values = true)]
        q: Option<String>,
        /// Joint velocities, comma-separated (rad/s; default zeros).
        #[arg(long, allow_hyphen_values = true)]
        v: Option<String>,
        /// Arms as NAME:TIP_LINK pairs, comma-separated (the paper's arm:
        /// `left:left_ee,right:right_ee`).
        #[arg(long)]
        arms: String,
        /// Positions of locked joints (moving joints on no arm's path: fingers, a head), as
        /// NAME=VALUE pairs, comma-separated (rad or m; default 0 clamped into the limits).
        #[arg(long, allow_hyphen_values = true)]
        locked: Option<String>,
        /// Print one JSON object (the only output format).
        #[arg(long)]
        json: bool,
    },
    /// Run a preset in closed loop and write CSV, plots and metrics: the paper's cases I..IV
    /// (and II_force, case II with a force on the end effector), baxter, or a preset file
    /// (params/scenarios/*.yaml shows the form).
    Scenario {
        /// A preset name (params/scenarios/NAME.yaml) or a YAML file.
        scenario: String,
        #[command(flatten)]
        robot: RobotArgs,
        /// A YAML file with any of the sections sim:, control:, scenario: replacing the defaults.
        #[arg(long)]
        params: Option<PathBuf>,
        /// A control: YAML whose friction: and payload: replace those in use (what `smcspo
        /// identify` writes; the controller node's `compensation_file`).
        #[arg(long)]
        compensation: Option<PathBuf>,
        #[arg(long, value_enum)]
        estimator: Option<EstimatorArg>,
        #[arg(long, value_enum)]
        decoupling: Option<DecouplingArg>,
        #[arg(long, value_enum)]
        noise: Option<OnOff>,
        /// Jump rejection on the measured positions (control.jump_rejection, docs/noise.md;
        /// default: the file's, off).
        #[arg(long, value_enum)]
        jump_rejection: Option<OnOff>,
        /// control: SMCSPO drives; observe: the simulator's own controller drives and
        /// SMCSPO's estimators observe its positions and efforts (default: the preset's).
        #[arg(long, value_enum)]
        mode: Option<ModeArg>,
        /// The robot's own controller in observe mode (default: sim.plant_controller, else
        /// computed-torque).
        #[arg(long, value_enum)]
        plant_controller: Option<PlantArg>,
        /// Its closed-loop bandwidth (Hz; default sim.plant_controller.bandwidth_hz).
        #[arg(long)]
        plant_bandwidth: Option<f64>,
        /// Output directory (default out/<case>_<estimator>_<decoupling>_noise-<on|off>, with
        /// _observe for observe mode).
        #[arg(long)]
        out: Option<PathBuf>,
        /// Print only the metrics JSON line.
        #[arg(long)]
        json: bool,
        /// Metrics settle window t0 (s).
        #[arg(long, default_value_t = 1.0)]
        settle: f64,
    },
    /// Run every case × estimator × decoupling × noise and write the Markdown metrics table;
    /// with --mode observe, every case and baxter × estimator × noise under the robot's own
    /// controller: computed torque at 20 Hz (as stiff as ours in contact) and PD with gravity
    /// compensation at 5 Hz (a compliant robot).
    Table {
        #[arg(long)]
        out: Option<PathBuf>,
        #[arg(long)]
        params: Option<PathBuf>,
        #[arg(long, value_enum, default_value = "control")]
        mode: ModeArg,
    },
    /// The paper's noise against the observer's design: sweep λd × ε0 (and jump rejection),
    /// judging each design by its lag (case IV, no noise), its false peak (case I, noise) and
    /// its noisy NRMSE (case IV); write the table (Markdown) and the frontier plot.
    NoiseFrontier {
        /// Directory for noise_frontier.md and noise_frontier.png.
        #[arg(long, default_value = "docs")]
        out: PathBuf,
        #[arg(long)]
        params: Option<PathBuf>,
    },
    /// Fit joint friction and a payload per arm by least squares on the model's regressor,
    /// from a multi-sine excitation of the preset's simulated plant (contact and forces off),
    /// or from a recorded run's CSV, or from a robot's `joint_states` in a rosbag2 MCAP bag,
    /// and write a `control:` YAML that the controller and `smcspo scenario --params` accept.
    Identify {
        /// A preset name or a YAML file (its robot, initial positions, the plant).
        #[arg(long, default_value = "IV")]
        scenario: String,
        #[command(flatten)]
        robot: RobotArgs,
        /// A YAML file with sim:/control: sections replacing the defaults (the plant to
        /// identify: sim.friction, sim.plant_urdf, ...).
        #[arg(long)]
        params: Option<PathBuf>,
        /// Fit a recorded run instead (columns t_s, <joint>_meas_rad, <joint>_effort_nm).
        #[arg(long, conflicts_with = "bag")]
        csv: Option<PathBuf>,
        /// Fit a robot's recorded state instead: a rosbag2 bag in MCAP (its directory or a
        /// .mcap file), sensor_msgs/JointState on --topic with positions and efforts of every
        /// joint of the model (docs/compensation.md, "On a real robot").
        #[arg(long)]
        bag: Option<PathBuf>,
        /// The bag's JointState topic.
        #[arg(long, default_value = "/joint_states", requires = "bag")]
        topic: String,
        /// Also write the recording that was fitted (the excitation's, or the bag's resampled)
        /// as a CSV that --csv reads.
        #[arg(long)]
        write_csv: Option<PathBuf>,
        /// Write the excitation (--duration, --amplitude, about the preset's initial positions)
        /// as a trajectory_msgs/JointTrajectory YAML for a robot's trajectory controller
        /// (`ros2 topic pub --once TOPIC trajectory_msgs/msg/JointTrajectory "$(cat FILE)"`),
        /// and fit nothing.
        #[arg(long, conflicts_with_all = ["csv", "bag"])]
        write_excitation: Option<PathBuf>,
        /// With --write-excitation: the time to move to the excitation's start first (s).
        #[arg(long, default_value_t = 2.0)]
        lead: f64,
        /// Length of the excitation (s).
        #[arg(long, default_value_t = 20.0)]
        duration: f64,
        /// Its amplitude per joint (rad; kept inside the limits).
        #[arg(long, default_value_t = 0.5)]
        amplitude: f64,
        /// The position noise of the sim YAML (default), or not.
        #[arg(long, value_enum)]
        noise: Option<OnOff>,
        /// Fit the Stribeck term too.
        #[arg(long)]
        stribeck: bool,
        /// Payload links, one per arm, comma-separated (default: every arm's tip link;
        /// `none` for no payload).
        #[arg(long)]
        payload_links: Option<String>,
        /// Half-width of the derivative filter's window (samples).
        #[arg(long, default_value_t = 15)]
        half_window: usize,
        /// Where to write the control: YAML (default: print it).
        #[arg(long)]
        out: Option<PathBuf>,
    },
    /// Benchmarks of the dynamics (per arm), the simulator step and the control cycle (whole
    /// robot) of a preset's robot.
    Bench {
        /// A preset name or a YAML file (its robot, initial positions and contacts).
        #[arg(long, default_value = "IV")]
        scenario: String,
        #[command(flatten)]
        robot: RobotArgs,
        #[arg(long)]
        json: bool,
    },
}

/// Another robot than the preset's: both or neither.
#[derive(clap::Args, Debug)]
struct RobotArgs {
    /// URDF of the robot (replaces the preset's; needs --arms).
    #[arg(long, requires = "arms")]
    urdf: Option<PathBuf>,
    /// Arms as NAME:TIP_LINK pairs, comma-separated (with --urdf).
    #[arg(long, requires = "urdf")]
    arms: Option<String>,
}

impl RobotArgs {
    fn robot(&self) -> Result<Option<scenario::RobotParams>, String> {
        let (Some(urdf), Some(arms)) = (&self.urdf, &self.arms) else {
            return Ok(None);
        };
        let urdf = std::path::absolute(urdf).map_err(|e| format!("--urdf: {e}"))?;
        Ok(Some(scenario::RobotParams {
            urdf,
            arms: parse_arms(arms)?
                .into_iter()
                .map(|(name, tip)| scenario::ArmParam { name, tip })
                .collect(),
        }))
    }
}

/// Entry point of the `smcspo` binary; returns the process exit code.
pub fn main() -> i32 {
    let cli = Cli::parse();
    match run(cli.command) {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("smcspo: {e}");
            2
        }
    }
}

fn run(cmd: Command) -> Result<(), String> {
    match cmd {
        Command::Model {
            urdf,
            q,
            v,
            arms,
            locked,
            json: _,
        } => {
            let out = model_json(&urdf, &arms, locked.as_deref(), q.as_deref(), v.as_deref())?;
            println!("{out}");
            Ok(())
        }
        Command::Scenario {
            scenario: name,
            robot,
            params,
            compensation,
            estimator,
            decoupling,
            noise,
            jump_rejection,
            mode,
            plant_controller,
            plant_bandwidth,
            out,
            json,
            settle,
        } => {
            let mut opts = options(estimator, decoupling, noise, settle);
            opts.mode = mode.map(|m| match m {
                ModeArg::Control => Mode::Control,
                ModeArg::Observe => Mode::Observe,
            });
            opts.plant = plant_controller.map(PlantArg::kind);
            opts.plant_bandwidth_hz = plant_bandwidth;
            let robot = robot.robot()?;
            let mut setup = scenario::setup(&name, robot.as_ref(), params.as_deref())?;
            if let Some(path) = &compensation {
                let c: smcspo_core::control::ControlParams =
                    smcspo_core::params::load_section(path, "control")
                        .map_err(|e| e.to_string())?;
                setup.control.friction = c.friction;
                setup.control.payload = c.payload;
            }
            if let Some(j) = jump_rejection {
                setup.control.jump_rejection.enabled = matches!(j, OnOff::On);
            }
            let run = closed_loop::run(&setup, &opts)?;
            let dir = out.unwrap_or_else(|| {
                PathBuf::from(format!(
                    "out/{}_{}_{}_noise-{}{}{}",
                    setup.name,
                    run.meta.estimator,
                    run.meta.decoupling,
                    if run.meta.noise { "on" } else { "off" },
                    if setup.control.jump_rejection.enabled {
                        "_jump-rejection"
                    } else {
                        ""
                    },
                    if run.meta.mode == "control" {
                        ""
                    } else {
                        "_observe"
                    }
                ))
            });
            // The frames of run.mcap from the run's own model (also for --urdf robots).
            let frames = report::McapFrames::of_model(&setup.model);
            let rep = report::write_run_report_with(&run, &dir, Some(&frames))
                .map_err(|e| e.to_string())?;
            if !json {
                eprintln!("wrote {}", rep.csv.display());
                for p in &rep.plots {
                    eprintln!("wrote {}", p.display());
                }
            }
            println!(
                "{}",
                serde_json::to_string(&rep.metrics).map_err(|e| e.to_string())?
            );
            Ok(())
        }
        Command::Table { out, params, mode } => {
            let md = if mode == ModeArg::Observe {
                let rows = observe_table_runs(params.as_deref())?;
                report::observe_table(&rows)
            } else {
                report::markdown_table(&table_runs(params.as_deref())?)
            };
            match out {
                Some(p) => {
                    std::fs::write(&p, &md).map_err(|e| format!("{}: {e}", p.display()))?;
                    eprintln!("wrote {}", p.display());
                }
                None => print!("{md}"),
            }
            Ok(())
        }
        Command::NoiseFrontier { out, params } => {
            let f = crate::frontier::sweep(params.as_deref())?;
            std::fs::create_dir_all(&out).map_err(|e| format!("{}: {e}", out.display()))?;
            let md_path = out.join("noise_frontier.md");
            let md = format!(
                "Generated by `target/release/smcspo noise-frontier --out {}` (fixed seed 0). \
                 Case IV's true peak external torque: {:.3} N·m; the target: lag ≤ 30 ms and a \
                 false peak ≤ {:.3} N·m (25 %), no-noise NRMSE ≤ 0.05.\n\n{}",
                out.display(),
                f.true_peak_nm,
                0.25 * f.true_peak_nm,
                crate::frontier::markdown(&f)
            );
            std::fs::write(&md_path, md).map_err(|e| format!("{}: {e}", md_path.display()))?;
            let png = out.join("noise_frontier.png");
            report::write_frontier_plot(&crate::frontier::series(&f), 0.25 * f.true_peak_nm, &png)
                .map_err(|e| e.to_string())?;
            eprintln!("wrote {} and {}", md_path.display(), png.display());
            Ok(())
        }
        Command::Identify {
            scenario: name,
            robot,
            params,
            csv,
            bag,
            topic,
            write_csv,
            write_excitation,
            lead,
            duration,
            amplitude,
            noise,
            stribeck,
            payload_links,
            half_window,
            out,
        } => {
            let setup = scenario::setup(&name, robot.robot()?.as_ref(), params.as_deref())?;
            if let Some(p) = &write_excitation {
                if !(lead.is_finite() && lead >= 0.0) {
                    return Err(format!(
                        "--lead: must be a time of at least 0 s, got {lead}"
                    ));
                }
                let q0 = smcspo_core::closed_loop::build(&setup, &Default::default())?
                    .0
                    .positions()
                    .to_vec();
                let traj =
                    smcspo_core::identify::excitation(&setup.model, &q0, duration, amplitude);
                let yaml = identify_cmd::excitation_yaml(&traj, lead);
                std::fs::write(p, yaml).map_err(|e| format!("{}: {e}", p.display()))?;
                eprintln!(
                    "wrote {} ({} points, {duration} s after a {lead} s move to the start)",
                    p.display(),
                    traj.points.len()
                );
                return Ok(());
            }
            let joints = setup.model.joint_names();
            let (rec, notes, source) = match (&csv, &bag) {
                (Some(path), _) => {
                    let rec = identify_cmd::read_csv(path, &joints)?;
                    (rec, Vec::new(), path.display().to_string())
                }
                (None, Some(path)) => {
                    let (rec, notes) = identify_cmd::read_bag(path, &topic, &joints)?;
                    (rec, notes, format!("{} ({topic})", path.display()))
                }
                (None, None) => {
                    let ex = smcspo_core::identify::Excitation {
                        duration_s: duration,
                        amplitude_rad: amplitude,
                        noise: noise.map(|n| matches!(n, OnOff::On)),
                    };
                    let (rec, notes) = smcspo_core::identify::excite(&setup, &ex)?;
                    let src = format!(
                        "{duration} s multi-sine of ±{amplitude} rad on {}{}",
                        setup.name,
                        params
                            .as_ref()
                            .map(|p| format!(" with {}", p.display()))
                            .unwrap_or_default()
                    );
                    (rec, notes, src)
                }
            };
            let opts = IdentifyOptions {
                payload_links: payload_links.map(|l| {
                    if l == "none" {
                        vec![String::new(); setup.model.chains.len()]
                    } else {
                        l.split(',').map(|s| s.trim().to_string()).collect()
                    }
                }),
                stribeck,
                half_window,
                ..Default::default()
            };
            if let Some(p) = &write_csv {
                identify_cmd::write_csv(p, &rec, &joints)?;
                eprintln!("wrote {}", p.display());
            }
            let yaml = identify_cmd::fit(&setup, &rec, &opts, &source, &notes)?;
            match out {
                Some(p) => {
                    std::fs::write(&p, &yaml).map_err(|e| format!("{}: {e}", p.display()))?;
                    eprint!(
                        "{}",
                        yaml.lines()
                            .take_while(|l| l.starts_with('#'))
                            .map(|l| format!("{l}\n"))
                            .collect::<String>()
                    );
                    eprintln!("wrote {}", p.display());
                }
                None => print!("{yaml}"),
            }
            Ok(())
        }
        Command::Bench {
            scenario: name,
            robot,
            json,
        } => {
            let b = bench::run_all(&name, robot.robot()?.as_ref())?;
            if json {
                println!("{}", serde_json::to_string(&b).map_err(|e| e.to_string())?);
            } else {
                println!(
                    "{}",
                    serde_json::to_string_pretty(&b).map_err(|e| e.to_string())?
                );
            }
            Ok(())
        }
    }
}

fn options(
    estimator: Option<EstimatorArg>,
    decoupling: Option<DecouplingArg>,
    noise: Option<OnOff>,
    settle: f64,
) -> LoopOptions {
    LoopOptions {
        estimator: estimator.map(|e| match e {
            EstimatorArg::Spo => EstimatorKind::Spo,
            EstimatorArg::Momentum => EstimatorKind::Momentum,
        }),
        decoupling: decoupling.map(|d| match d {
            DecouplingArg::Model => Decoupling::Model,
            DecouplingArg::Paper => Decoupling::Paper,
        }),
        noise: noise.map(|n| matches!(n, OnOff::On)),
        settle_s: Some(settle),
        ..Default::default()
    }
}

/// All 40 runs of the table (8 per case of [`Case::ALL`]), in a fixed order.
pub fn table_runs(params: Option<&Path>) -> Result<Vec<Metrics>, String> {
    let mut rows = Vec::new();
    for case in Case::ALL {
        let setup = scenario::setup(case.as_str(), None, params)?;
        for estimator in [EstimatorKind::Spo, EstimatorKind::Momentum] {
            for decoupling in [Decoupling::Model, Decoupling::Paper] {
                for noise in [false, true] {
                    let opts = LoopOptions {
                        estimator: Some(estimator),
                        decoupling: Some(decoupling),
                        noise: Some(noise),
                        ..Default::default()
                    };
                    let run = closed_loop::run(&setup, &opts)?;
                    rows.push(report::compute_metrics(&run).map_err(|e| e.to_string())?);
                }
            }
        }
    }
    Ok(rows)
}

/// The presets of the observe table: the paper's cases and the real robot.
pub const OBSERVE_PRESETS: [&str; 6] = ["I", "II", "II_force", "III", "IV", "baxter"];

/// The robots' own controllers of the observe table: computed torque as stiff as SMCSPO in
/// contact (20 Hz), and a compliant PD with gravity compensation (5 Hz; it rings in hard
/// contact at 20 Hz).
pub const OBSERVE_PLANTS: [(PlantControlKind, f64); 2] = [
    (PlantControlKind::ComputedTorque, 20.0),
    (PlantControlKind::PdGravity, 5.0),
];

/// Observe mode: every preset of [`OBSERVE_PRESETS`] × [`OBSERVE_PLANTS`] × noise (off, on,
/// on with jump rejection) × estimator, `model` decoupling (the `paper` one would estimate
/// gravity as external torque).
pub fn observe_table_runs(params: Option<&Path>) -> Result<Vec<Metrics>, String> {
    let mut rows = Vec::new();
    for name in OBSERVE_PRESETS {
        let base = scenario::setup(name, None, params)?;
        for (plant, bandwidth) in OBSERVE_PLANTS {
            for (noise, jump) in [(false, false), (true, false), (true, true)] {
                let mut setup = base.clone();
                setup.control.jump_rejection.enabled = jump;
                for estimator in [EstimatorKind::Spo, EstimatorKind::Momentum] {
                    let opts = LoopOptions {
                        estimator: Some(estimator),
                        decoupling: Some(Decoupling::Model),
                        noise: Some(noise),
                        mode: Some(Mode::Observe),
                        plant: Some(plant),
                        plant_bandwidth_hz: Some(bandwidth),
                        ..Default::default()
                    };
                    let run = closed_loop::run(&setup, &opts)?;
                    rows.push(report::compute_metrics(&run).map_err(|e| e.to_string())?);
                }
            }
        }
    }
    Ok(rows)
}

#[derive(Serialize)]
struct ModelJson {
    arms: Vec<ArmJson>,
    /// Every locked joint and the position it is held at.
    locked: std::collections::BTreeMap<String, f64>,
}

#[derive(Serialize)]
struct ArmJson {
    name: String,
    joints: Vec<String>,
    mass_matrix: Vec<Vec<f64>>,
    gravity: Vec<f64>,
    bias: Vec<f64>,
    jacobian: Vec<Vec<f64>>,
    ee_position: [f64; 3],
}

fn parse_vector(what: &str, s: Option<&str>, n: usize) -> Result<Vec<f64>, String> {
    let Some(s) = s else {
        return Ok(vec![0.0; n]);
    };
    let v: Vec<f64> = s
        .split(',')
        .enumerate()
        .map(|(i, x)| {
            let x = x.trim();
            x.parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("--{what}: value {} ('{x}') is not a finite number", i + 1))
        })
        .collect::<Result<_, _>>()?;
    if v.len() != n {
        return Err(format!(
            "--{what}: expected {n} comma-separated values (all joints, arm after arm), got {}",
            v.len()
        ));
    }
    Ok(v)
}

/// `NAME:TIP,NAME:TIP` of `--arms`.
pub fn parse_arms(arms: &str) -> Result<Vec<(String, String)>, String> {
    arms.split(',')
        .map(|p| {
            p.split_once(':')
                .map(|(a, b)| (a.trim().to_string(), b.trim().to_string()))
                .filter(|(a, b)| !a.is_empty() && !b.is_empty())
                .ok_or_else(|| format!("--arms: '{p}' is not NAME:TIP_LINK"))
        })
        .collect()
}

/// `NAME=VALUE,NAME=VALUE` of `--locked`, applied to `m`.
fn apply_locked(m: &mut model::Model, locked: &str) -> Result<(), String> {
    let entries = locked.split(',').filter(|p| !p.trim().is_empty());
    for (name, value) in
        smcspo_core::params::parse_name_values(entries).map_err(|e| format!("--locked: {e}"))?
    {
        m.set_locked(&name, value)
            .map_err(|e| format!("--locked: {e}"))?;
    }
    Ok(())
}

/// The JSON of `smcspo model`.
pub fn model_json(
    urdf: &Path,
    arms: &str,
    locked: Option<&str>,
    q: Option<&str>,
    v: Option<&str>,
) -> Result<String, String> {
    let pairs = parse_arms(arms)?;
    let spec: Vec<(&str, &str)> = pairs
        .iter()
        .map(|(a, b)| (a.as_str(), b.as_str()))
        .collect();
    let mut m = model::load_file(urdf, &spec, model::GRAVITY).map_err(|e| e.to_string())?;
    if let Some(l) = locked {
        apply_locked(&mut m, l)?;
    }
    let n = m.nv();
    let q = parse_vector("q", q, n)?;
    let v = parse_vector("v", v, n)?;
    let mut arms = Vec::new();
    let mut o = 0;
    for chain in &m.chains {
        let k = chain.nv();
        let (qa, va) = (&q[o..o + k], &v[o..o + k]);
        let mut d = ChainData::new(chain);
        let mm = model::crba(chain, &mut d, qa).clone();
        let g = model::gravity(chain, &mut d, qa).clone();
        let h = model::bias(chain, &mut d, qa, va).clone();
        let j = model::jacobian(chain, &mut d, qa).clone();
        let p = d.o_m_tip.trans;
        arms.push(ArmJson {
            name: chain.name.clone(),
            joints: chain.joint_names().map(str::to_string).collect(),
            mass_matrix: (0..k)
                .map(|r| (0..k).map(|c| mm[(r, c)]).collect())
                .collect(),
            gravity: g.iter().copied().collect(),
            bias: h.iter().copied().collect(),
            jacobian: (0..6)
                .map(|r| (0..k).map(|c| j[(r, c)]).collect())
                .collect(),
            ee_position: [p.x, p.y, p.z],
        });
        o += k;
    }
    let locked = m
        .locked
        .iter()
        .map(|l| (l.name.clone(), l.position))
        .collect();
    serde_json::to_string(&ModelJson { arms, locked }).map_err(|e| e.to_string())
}
