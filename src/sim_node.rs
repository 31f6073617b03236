//! The simulator node `dual_arm_sim`: `joint_effort` in → the simulator's loop ([`SimLoop`]) →
//! `joint_states`, `/clock` and the ground truth out. Real time at `rate_hz`, or `lockstep`:
//! one step per received command, deterministic and as fast as the loop goes. With
//! `plant_controller` the simulated robot runs its own controller instead (real time only):
//! it follows the preset's reference and `~/joint_trajectory`, `joint_effort` is not read, and
//! `joint_states` carries the efforts it applied, as a controlled robot reports them. A thin
//! adapter: when to step, hold or publish is the core's ([`smcspo_core::supervise::sim_loop`]).

use crate::messages::{diagnostics, trajectory, wrench_stamped};
use crate::node_common::{self, NodeCommon};
use crate::robot_description;
use futures::StreamExt;
use ros2_client::{ParameterValue, Publisher};
use ros2_infra::args::RosArgs;
use ros2_infra::logging::RateLimited;
use ros2_infra::msgs::{
    stamp_from_secs, wall_stamp, Clock, DiagnosticArray, Float64MultiArray, JointState,
    JointTrajectory, StringMsg, Trigger, TriggerResponse, WrenchStamped,
};
use ros2_infra::node::RosNode;
use ros2_infra::params::{value, ParamDef, ParamTable, Range};
use ros2_infra::shutdown::shutdown_signal;
use ros2_infra::ticker::Ticker;
use ros2_infra::{qos, warn_rate_limited};
use smcspo_core::joints::{command_to_model, joint_order};
use smcspo_core::params::ParamError;
use smcspo_core::scenario;
use smcspo_core::sim::{
    ForceFrame, PlantControlKind, PlantController, SimParams, World, BANDWIDTH_RANGE_HZ,
};
use smcspo_core::supervise::sim_loop::COMMAND_TIMEOUT_RANGE;
use smcspo_core::supervise::{SimEvent, SimLoop, SimLoopParams, SimSink};
use std::time::{Duration, Instant};

pub const NODE_NAME: &str = "dual_arm_sim";

/// How often a running simulator rewrites `stats_file` (a soak reads it as it goes).
const STATS_EVERY: Duration = Duration::from_secs(5);

/// How the simulator runs.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// `joint_states` at `rate_hz` of wall time.
    Realtime,
    /// One step per received command.
    Lockstep,
}

impl Mode {
    pub fn as_str(&self) -> &'static str {
        match self {
            Mode::Realtime => "realtime",
            Mode::Lockstep => "lockstep",
        }
    }
}

impl std::str::FromStr for Mode {
    type Err = String;
    fn from_str(s: &str) -> Result<Mode, String> {
        match s {
            "realtime" => Ok(Mode::Realtime),
            "lockstep" => Ok(Mode::Lockstep),
            other => Err(format!("'{other}' is not realtime or lockstep")),
        }
    }
}

/// Everything the simulator node is configured by: its parameters, typed.
#[derive(Clone, Debug)]
pub struct SimConfig {
    /// The robot, the paper's case (contact and external forces), the real-time request.
    pub common: NodeCommon,
    /// The `sim:` YAML the world's parameters come from.
    pub sim_params_file: String,
    /// The world's parameters: the file's, with the ROS parameters bound to them applied.
    pub sim: SimParams,
    pub mode: Mode,
    pub rate_hz: f64,
    pub command_timeout_s: f64,
    pub loop_period_s: f64,
    pub stats_file: String,
    pub lockstep_subscribers: i64,
    /// Ramp of a wrench set on `~/apply_wrench` or released by `~/clear_wrenches`, s.
    pub apply_wrench_ramp_s: f64,
}

crate::has_common!(SimConfig);

impl SimConfig {
    /// The defaults: the package's robot and the world of `sim_params_file` (read before the
    /// node's parameters are declared, as the controller's file is).
    pub fn defaults(sim_params_file: String) -> Result<SimConfig, String> {
        let sim =
            SimParams::load(std::path::Path::new(&sim_params_file)).map_err(|e| e.to_string())?;
        let loop_defaults = SimLoopParams::default();
        Ok(SimConfig {
            common: NodeCommon::package_default(),
            sim_params_file,
            sim,
            mode: Mode::Realtime,
            rate_hz: 1000.0,
            command_timeout_s: loop_defaults.command_timeout_s,
            loop_period_s: loop_defaults.loop_period_s,
            stats_file: String::new(),
            lockstep_subscribers: 1,
            apply_wrench_ramp_s: 0.1,
        })
    }

    fn validate(&self) -> Result<(), String> {
        self.sim.validate().map_err(|e: ParamError| e.to_string())?;
        lockstep_check(self.mode, self.sim.plant_controller.kind)
    }
}

/// The simulator's parameters (rows marked `from_file` take their default from
/// `sim_params_file`, which a ROS value overrides).
static COMMON: &[ParamDef<SimConfig>] = &node_common::rows::<SimConfig>();

type Row = ParamDef<SimConfig>;

static OWN: &[Row] = &[
    Row::new(
        "sim_params_file",
        "the sim: YAML (defaults of the rows marked so)",
        |c| ParameterValue::String(c.sim_params_file.clone()),
        |c, v| {
            c.sim_params_file = value::string(v)?;
            Ok(())
        },
    ),
    Row::new(
        "mode",
        "realtime (joint_states at rate_hz) | lockstep (one step per command)",
        |c| ParameterValue::String(c.mode.as_str().into()),
        |c, v| {
            c.mode = value::parsed::<Mode>(v)?;
            Ok(())
        },
    ),
    Row::new(
        "rate_hz",
        "joint_states rate in real time (Hz)",
        |c| ParameterValue::Double(c.rate_hz),
        |c, v| {
            c.rate_hz = value::f64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Double { min: 1.0, max: 1e4 })),
    Row::new(
        "command_timeout",
        "hold the last effort this long (s), then zero",
        |c| ParameterValue::Double(c.command_timeout_s),
        |c, v| {
            c.command_timeout_s = value::f64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Double {
        min: COMMAND_TIMEOUT_RANGE.0,
        max: COMMAND_TIMEOUT_RANGE.1,
    })),
    Row::new(
        "noise",
        "encoder noise on joint_states (amplitude, hold, seed: the sim file's)",
        |c| ParameterValue::Boolean(c.sim.noise.enabled),
        |c, v| {
            c.sim.noise.enabled = value::bool(v)?;
            Ok(())
        },
    )
    .from_file(),
    Row::new(
        "stats_file",
        "write loop statistics (JSON) here every 5 s and at exit",
        |c| ParameterValue::String(c.stats_file.clone()),
        |c, v| {
            c.stats_file = value::string(v)?;
            Ok(())
        },
    ),
    Row::new(
        "loop_period",
        "real time: restart the world at t = 0 every this many s (0: never)",
        |c| ParameterValue::Double(c.loop_period_s),
        |c, v| {
            c.loop_period_s = value::f64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Double { min: 0.0, max: 1e6 })),
    Row::new(
        "lockstep_subscribers",
        "lockstep: joint_states readers to await before the first step",
        |c| ParameterValue::Integer(c.lockstep_subscribers),
        |c, v| {
            c.lockstep_subscribers = value::i64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Integer { min: 0, max: 100 })),
    Row::new(
        "apply_wrench_ramp",
        "ramp (s) of ~/apply_wrench and ~/clear_wrenches",
        |c| ParameterValue::Double(c.apply_wrench_ramp_s),
        |c, v| {
            c.apply_wrench_ramp_s = value::f64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Double {
        min: 0.0,
        max: 10.0,
    })),
    Row::new(
        "plant_controller",
        "the robot's own: none (joint_effort drives) | pd_gravity | computed_torque (~/joint_trajectory)",
        |c| ParameterValue::String(c.sim.plant_controller.kind.as_str().into()),
        |c, v| {
            c.sim.plant_controller.kind = value::parsed::<PlantControlKind>(v)?;
            Ok(())
        },
    )
    .from_file(),
    Row::new(
        "plant_bandwidth_hz",
        "its bandwidth (Hz)",
        |c| ParameterValue::Double(c.sim.plant_controller.bandwidth_hz),
        |c, v| {
            c.sim.plant_controller.bandwidth_hz = value::f64(v)?;
            Ok(())
        },
    )
    .range(Some(Range::Double {
        min: BANDWIDTH_RANGE_HZ.0,
        max: BANDWIDTH_RANGE_HZ.1,
    }))
    .from_file(),
];

/// Lockstep steps once per `joint_effort` command: a robot that drives itself cannot run so.
fn lockstep_check(mode: Mode, kind: PlantControlKind) -> Result<(), String> {
    if mode == Mode::Lockstep && kind != PlantControlKind::None {
        return Err(format!(
            "parameters 'mode' (lockstep) and 'plant_controller' ({kind}): lockstep steps once \
             per joint_effort command, the built-in controller needs mode realtime"
        ));
    }
    Ok(())
}

/// The rows whose value, when given, wins over the preset's `sim:` overlay (the file's
/// default does not).
const OVER_PRESET: [&str; 3] = ["noise", "plant_controller", "plant_bandwidth_hz"];

pub static PARAMS: ParamTable<SimConfig> = ParamTable {
    groups: &[COMMON, OWN],
    validate: SimConfig::validate,
};

/// Write `json` to `file` through a temporary file and a rename, so that a reader never sees
/// half of it.
fn write_stats(file: &str, json: &str) {
    let tmp = format!("{file}.tmp");
    if let Err(e) =
        std::fs::write(&tmp, format!("{json}\n")).and_then(|()| std::fs::rename(&tmp, file))
    {
        log::error!("parameter 'stats_file': cannot write '{file}': {e}");
    }
}

/// The periodic writes of `stats_file`, on a thread of their own: a file write took up to
/// 3 ms here (perf sched), three periods of the loop.
struct StatsFile {
    file: String,
    tx: Option<std::sync::mpsc::Sender<String>>,
    thread: Option<std::thread::JoinHandle<()>>,
}

impl StatsFile {
    fn new(file: String) -> Result<StatsFile, String> {
        if file.is_empty() {
            return Ok(StatsFile {
                file,
                tx: None,
                thread: None,
            });
        }
        let (tx, rx) = std::sync::mpsc::channel::<String>();
        let f = file.clone();
        let thread = std::thread::Builder::new()
            .name("stats-file".into())
            .spawn(move || {
                for json in rx {
                    write_stats(&f, &json);
                }
            })
            .map_err(|e| format!("cannot start the stats_file thread: {e}"))?;
        Ok(StatsFile {
            file,
            tx: Some(tx),
            thread: Some(thread),
        })
    }

    fn enabled(&self) -> bool {
        self.tx.is_some()
    }

    fn send(&self, json: String) {
        if let Some(tx) = &self.tx {
            let _ = tx.send(json);
        }
    }

    /// The last write, after the pending ones.
    fn finish(mut self, json: &str) {
        drop(self.tx.take());
        if let Some(t) = self.thread.take() {
            let _ = t.join();
        }
        if !self.file.is_empty() {
            write_stats(&self.file, json);
        }
    }
}

/// The loop's output onto DDS.
struct Publishers {
    js: Publisher<JointState>,
    truth_js: Publisher<JointState>,
    clock: Publisher<Clock>,
    wrench: Vec<Publisher<WrenchStamped>>,
    ext: Publisher<JointState>,
    names: Vec<String>,
    /// `joint_states` lists the arms' joints, then the locked ones at their positions (as a
    /// robot reports its fingers, so that robot_state_publisher places every link).
    js_names: Vec<String>,
    js_pos: Vec<f64>,
    js_vel: Vec<f64>,
    js_eff: Vec<f64>,
    tips: Vec<String>,
    limiter: RateLimited,
}

impl SimSink for Publishers {
    /// `joint_states`: the measured (noisy) positions, true velocities, applied effort.
    fn state(&mut self, w: &World) {
        let st = stamp_from_secs(w.time());
        let n = self.names.len();
        self.js_pos[..n].copy_from_slice(w.measured_positions());
        self.js_vel[..n].copy_from_slice(w.velocities());
        self.js_eff[..n].copy_from_slice(&w.truth().applied_effort);
        for (p, l) in self.js_pos[n..].iter_mut().zip(&w.model().locked) {
            *p = l.position;
        }
        let m = JointState::new(st, &self.js_names, &self.js_pos, &self.js_vel, &self.js_eff);
        if self.js.publish(m).is_err() {
            warn_rate_limited!(self.limiter, "publish", "a publish failed");
        }
    }

    /// `/clock` and the ground truth. The loop sends them once the command for this state is
    /// in: a `/clock` sent with `joint_states` reaches the controller's process as it computes
    /// (ros2-client's spinner subscribes to it) and cost the round trip tens of µs;
    /// subscribers of the truth join by stamp.
    fn truth(&mut self, w: &World) {
        let st = stamp_from_secs(w.time());
        let truth = w.truth();
        let mut ok = self.clock.publish(Clock { clock: st }).is_ok();
        ok &= self
            .truth_js
            .publish(JointState::new(
                st,
                &self.names,
                w.positions(),
                w.velocities(),
                &truth.applied_effort,
            ))
            .is_ok();
        ok &= self
            .ext
            .publish(JointState::new(
                st,
                &self.names,
                &[],
                &[],
                &truth.external_torque,
            ))
            .is_ok();
        for ((p, a), tip) in self.wrench.iter().zip(&truth.arms).zip(&self.tips) {
            ok &= p.publish(wrench_stamped(st, tip, &a.wrench_ee)).is_ok();
        }
        if !ok {
            warn_rate_limited!(self.limiter, "publish", "a publish failed");
        }
    }

    fn event(&mut self, e: SimEvent<'_>) {
        match e {
            SimEvent::ZeroEffort { after_s } => log::warn!(
                "no effort command for {:.0} ms: applying zero effort",
                after_s * 1e3
            ),
            SimEvent::CommandsBack => log::info!("effort commands are back"),
            SimEvent::LoopRestart { period_s, count } => log::info!(
                "loop_period: {period_s} s done ({count} times): the world starts again at t = 0"
            ),
            SimEvent::Stopped(err) => {
                log::error!("simulation stopped: {err}; call ~/reset to start again")
            }
            SimEvent::Reset => log::info!("reset: the world is back at its initial state, t = 0"),
        }
    }
}

/// Run the node until SIGINT/SIGTERM.
pub async fn run(args: RosArgs) -> Result<(), String> {
    let fqn = args
        .resolver(NODE_NAME, "/")
        .map_err(|e| e.to_string())?
        .fully_qualified_node_name();
    let file = args
        .string_override(&fqn, "sim_params_file")?
        .unwrap_or_else(|| scenario::default_sim_params().display().to_string());
    let defaults = SimConfig::defaults(file)?;
    // Of OVER_PRESET, those given on the command line or in a params file.
    let given: Vec<&'static str> = {
        let ov = args.parameter_overrides(&fqn).map_err(|e| e.to_string())?;
        OVER_PRESET
            .into_iter()
            .filter(|n| ov.iter().any(|o| o.name == *n))
            .collect()
    };
    let (mut node, cfg) = RosNode::from_table(&args, NODE_NAME, "/", &PARAMS, defaults)?;
    // Whatever `serve` returns, leave the graph in order (see the controller node).
    let result = serve(&mut node, cfg, &given).await;
    node.shutdown();
    result
}

/// The node's life once it exists: the world, the endpoints, the loop until SIGINT/SIGTERM.
async fn serve(node: &mut RosNode, cfg: SimConfig, given: &[&str]) -> Result<(), String> {
    let lockstep = cfg.mode == Mode::Lockstep;
    let stats_out = StatsFile::new(cfg.stats_file.clone())?;

    let desc_sub = node
        .create_subscription::<StringMsg>("/robot_description", qos::LATCHED_SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let preset = node_common::load_preset(&cfg.common.scenario)?;
    let robot = cfg.common.robot.resolve(&preset)?;
    let model = robot_description::load_model(&robot, &desc_sub).await?;
    drop(desc_sub);
    let names = model.joint_names();
    let joints = match cfg.common.robot.joints.as_slice() {
        [] => names.clone(),
        j => j.to_vec(),
    };
    let order = joint_order(&joints, &names).map_err(|e| format!("parameter 'joints': {e}"))?;
    // The file's world with the preset's overlay; the parameters given win.
    let mut params =
        scenario::sim_params(&preset, std::path::Path::new(&cfg.sim_params_file), None)?;
    apply_given(&mut params, &cfg.sim, given);
    lockstep_check(cfg.mode, params.plant_controller.kind)?;
    for (name, q) in node_common::parse_locked(&cfg.common.locked_joints)
        .map_err(|e| format!("parameter 'locked_joints': {e}"))?
    {
        params.locked_joints.insert(name, q);
    }
    // The robot description's model, or the plant's own URDF (`sim.plant_urdf`) with its arms.
    let plant = smcspo_core::sim::plant_model(&model, &params).map_err(|e| e.to_string())?;
    let world = World::new(plant, params).map_err(|e| e.to_string())?;
    // The robot's own controller, on the model the world integrates (its locked joints set),
    // following the motion our controller follows in this preset.
    let plant =
        PlantController::from_sim(world.model(), world.params(), &preset.scenario.reference)
            .map_err(|e| format!("plant_controller: {e}"))?;
    let plant_kind = plant.as_ref().map(|p| p.kind());
    let world_locked: Vec<String> = world
        .model()
        .locked
        .iter()
        .map(|l| l.name.clone())
        .collect();
    let steps_per_publish = ((1.0 / (cfg.rate_hz * world.dt())).round() as u64).max(1);
    let dt = world.dt();
    let mut sim = SimLoop::new(
        world,
        SimLoopParams {
            lockstep,
            steps_per_publish,
            command_timeout_s: cfg.command_timeout_s,
            loop_period_s: cfg.loop_period_s,
        },
    );
    sim.set_plant_controller(plant)
        .map_err(|e| format!("parameter 'plant_controller': {e}"))?;

    let e = |e: ros2_infra::node::RosError| e.to_string();
    let out_qos = cfg.common.qos.profile();
    let mut wrench = Vec::new();
    for c in &model.chains {
        wrench.push(
            node.create_publisher::<WrenchStamped>(
                &format!("sim/{}_arm/contact_wrench", c.name),
                out_qos.clone(),
            )
            .map_err(e)?,
        );
    }
    let mut pubs = Publishers {
        js: node
            .create_publisher("joint_states", out_qos.clone())
            .map_err(e)?,
        truth_js: node
            .create_publisher("sim/true_joint_states", out_qos.clone())
            .map_err(e)?,
        clock: node
            .create_publisher("/clock", qos::CLOCK_PUBLISHER)
            .map_err(e)?,
        wrench,
        ext: node
            .create_publisher("sim/external_torque", out_qos.clone())
            .map_err(e)?,
        names: names.clone(),
        js_names: names
            .iter()
            .cloned()
            .chain(world_locked.iter().cloned())
            .collect(),
        js_pos: vec![0.0; names.len() + world_locked.len()],
        js_vel: vec![0.0; names.len() + world_locked.len()],
        js_eff: vec![0.0; names.len() + world_locked.len()],
        tips: model.chains.iter().map(|c| c.tip_link.clone()).collect(),
        limiter: RateLimited::new(Duration::from_secs(2)),
    };
    // The built-in controller drives: no effort input in the graph, a trajectory input instead.
    let cmd_sub = plant_kind
        .is_none()
        .then(|| node.create_subscription::<Float64MultiArray>("joint_effort", qos::SUBSCRIPTION))
        .transpose()
        .map_err(e)?;
    let traj_sub = plant_kind
        .is_some()
        .then(|| {
            node.create_subscription::<JointTrajectory>("~/joint_trajectory", qos::SUBSCRIPTION)
        })
        .transpose()
        .map_err(e)?;
    let reset_srv = node.create_service::<Trigger>("~/reset").map_err(e)?;
    let diag_pub = node
        .create_publisher::<DiagnosticArray>("/diagnostics", qos::PUBLISHER)
        .map_err(e)?;
    // Live wrenches (Gazebo's persistent apply-wrench): header.frame_id names the link, the
    // wrench is in that link's frame at its origin, held until replaced; zero releases it.
    let wrench_sub = node
        .create_subscription::<WrenchStamped>("~/apply_wrench", qos::SUBSCRIPTION)
        .map_err(e)?;
    let clear_srv = node
        .create_service::<Trigger>("~/clear_wrenches")
        .map_err(e)?;
    node.start_spinner().map_err(e)?;
    // Held from here (start-up checks passed) until the node exits.
    let _latency = ros2_infra::latency::hold(cfg.common.cpu_dma_latency_us);
    log::info!(
        "{} ready on domain {}: scenario {}, {} at {} Hz ({steps_per_publish} physics steps of {dt} s per publish)",
        node.names().fully_qualified_node_name(),
        node.domain_id(),
        cfg.common.scenario,
        if lockstep { "lockstep" } else { "real time" },
        cfg.rate_hz,
    );
    if let Some(k) = plant_kind {
        log::info!(
            "the built-in controller drives ({k}, {} Hz): following the scenario's reference and ~/joint_trajectory; joint_effort is not read",
            sim.world().params().plant_controller.bandwidth_hz
        );
    }

    let mut cmd = vec![0.0; names.len()];
    let mut limiter = RateLimited::new(Duration::from_secs(2));
    let period = Duration::from_secs_f64(1.0 / cfg.rate_hz);
    let fqn = node.names().fully_qualified_node_name();
    let mut traj_limiter = RateLimited::new(Duration::from_secs(2));
    let mut health = smcspo_core::supervise::health::SimHealth::default();
    let mut diag_ticker = tokio::time::interval(Duration::from_secs(1));
    diag_ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut ticker = Ticker::start(if lockstep {
        Duration::from_millis(100)
    } else {
        period
    })
    .map_err(|e| format!("cannot start the real-time ticker thread: {e}"))?;
    if lockstep {
        // One command per published state: start only once the loop's peers are matched, so
        // that no state goes unanswered and no command is answered twice.
        let want = cfg.lockstep_subscribers as usize;
        let js_topic = node
            .names()
            .resolve_topic("joint_states")
            .map_err(|e| e.to_string())?;
        let cmd_topic = node
            .names()
            .resolve_topic("joint_effort")
            .map_err(|e| e.to_string())?;
        let wait = async {
            while node.node().subscription_count(&js_topic) < want
                || node.node().publisher_count(&cmd_topic) < 1
            {
                tokio::time::sleep(Duration::from_millis(20)).await;
            }
            tokio::time::sleep(Duration::from_millis(200)).await;
        };
        tokio::select! {
            _ = wait => {}
            sig = shutdown_signal() => {
                log::info!("{sig:?} while waiting for peers: shutting down");
                return Ok(());
            }
        }
    }
    let started = Instant::now();
    let now = || started.elapsed().as_secs_f64();
    let mut last_stats = started;
    sim.start(now(), &mut pubs);

    {
        // Streams of the inputs a node without them does not have never yield.
        let cmds = match &cmd_sub {
            Some(s) => futures::future::Either::Left(s.async_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        };
        let mut cmds = std::pin::pin!(cmds);
        let trajs = match &traj_sub {
            Some(s) => futures::future::Either::Left(s.async_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        };
        let mut trajs = std::pin::pin!(trajs);
        let reqs = reset_srv.receive_request_stream();
        let mut reqs = std::pin::pin!(reqs);
        let wrenches = wrench_sub.async_stream();
        let mut wrenches = std::pin::pin!(wrenches);
        let clears = clear_srv.receive_request_stream();
        let mut clears = std::pin::pin!(clears);
        let ramp = cfg.apply_wrench_ramp_s;
        let shutdown = shutdown_signal();
        let mut shutdown = std::pin::pin!(shutdown);
        loop {
            tokio::select! {
                sig = &mut shutdown => {
                    log::info!("{}: shutting down", sig.map_or_else(|e| e.to_string(), |s| format!("{s:?}")));
                    break;
                }
                Some(m) = cmds.next() => {
                    let m = match m {
                        Ok((m, _)) => m,
                        Err(e) => {
                            warn_rate_limited!(limiter, "read", "joint_effort: cannot read a message: {e:?}");
                            continue;
                        }
                    };
                    if let Err(e) = command_to_model(&m.data, &order, &names, &mut cmd) {
                        warn_rate_limited!(limiter, e.kind(), "joint_effort refused, holding the last valid command: {e}");
                        continue;
                    }
                    match sim.on_command(now(), &cmd, &mut pubs) {
                        Err(e) => warn_rate_limited!(limiter, "cmd", "joint_effort refused: {e}"),
                        Ok(o) => {
                            // The idle part of the cycle: the figures here, the file elsewhere.
                            if o.answered && !lockstep && stats_out.enabled() && last_stats.elapsed() >= STATS_EVERY {
                                last_stats = Instant::now();
                                stats_out.send(stats_json(&sim, now()));
                            }
                        }
                    }
                }
                _ = ticker.tick() => sim.on_tick(now(), &mut pubs),
                _ = diag_ticker.tick() => {
                    let t = now();
                    let report = health.report(fqn.trim_start_matches('/'), t, &sim.stats(t), sim.is_frozen(), sim.is_holding_zero());
                    let _ = diag_pub.publish(diagnostics(wall_stamp(), &fqn, &report));
                }
                Some(m) = trajs.next() => {
                    let m = match m {
                        Ok((m, _)) => m,
                        Err(e) => {
                            warn_rate_limited!(limiter, "read", "joint_trajectory: cannot read a message: {e:?}");
                            continue;
                        }
                    };
                    let outcome = sim.set_trajectory(&trajectory(&m)).map_err(|e| match &e {
                        smcspo_core::supervise::SimLoopError::Trajectory(t) => (t.kind(), e.to_string()),
                        _ => ("trajectory", e.to_string()),
                    });
                    node_common::report_trajectory(&mut traj_limiter, &m, outcome);
                }
                Some(w) = wrenches.next() => {
                    let Ok((w, _)) = w else { continue };
                    let (f, n) = (&w.wrench.force, &w.wrench.torque);
                    match sim.world_mut().set_link_wrench(
                        &w.header.frame_id,
                        ForceFrame::Link,
                        [0.0; 3],
                        [f.x, f.y, f.z],
                        [n.x, n.y, n.z],
                        ramp,
                    ) {
                        Ok(()) => log::info!(
                            "~/apply_wrench: {} N, {} N m on '{}' (its frame, ramp {ramp} s)",
                            format_vec(&[f.x, f.y, f.z]),
                            format_vec(&[n.x, n.y, n.z]),
                            w.header.frame_id
                        ),
                        Err(e) => warn_rate_limited!(limiter, "apply_wrench", "~/apply_wrench refused: {e}"),
                    }
                }
                Some(req) = clears.next() => {
                    if let Ok((id, _)) = req {
                        sim.world_mut().clear_link_wrenches(ramp);
                        let r = TriggerResponse { success: true, message: format!("every applied wrench released over {ramp} s") };
                        if let Err(e) = clear_srv.async_send_response(id, r).await {
                            log::warn!("clear_wrenches response failed: {e:?}");
                        }
                    }
                }
                Some(req) = reqs.next() => {
                    if let Ok((id, _)) = req {
                        sim.reset(now(), &mut pubs);
                        let r = TriggerResponse { success: true, message: "simulation reset".into() };
                        if let Err(e) = reset_srv.async_send_response(id, r).await {
                            log::warn!("reset response failed: {e:?}");
                        }
                    }
                }
            }
        }
    }
    sim.finish(&mut pubs);
    let json = stats_json(&sim, now());
    stats_out.finish(&json);
    log::info!("loop statistics: {json}");
    // The endpoints drop here, before the node shuts down (they keep the participant alive).
    Ok(())
}

fn stats_json(sim: &SimLoop, now: f64) -> String {
    serde_json::to_string(&sim.stats(now)).unwrap_or_default()
}

/// The values of the rows named in `given` (set from outside) from `cfg` onto `params`.
fn apply_given(params: &mut SimParams, cfg: &SimParams, given: &[&str]) {
    for name in given {
        match *name {
            "noise" => params.noise.enabled = cfg.noise.enabled,
            "plant_controller" => params.plant_controller.kind = cfg.plant_controller.kind,
            "plant_bandwidth_hz" => {
                params.plant_controller.bandwidth_hz = cfg.plant_controller.bandwidth_hz
            }
            _ => {}
        }
    }
}

/// `[x, y, z]` with three decimals, for the log.
fn format_vec(v: &[f64; 3]) -> String {
    format!("[{:.3}, {:.3}, {:.3}]", v[0], v[1], v[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configure(args: &[&str]) -> Result<SimConfig, String> {
        let args = RosArgs::parse(std::iter::once("--ros-args").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        let ov = args
            .parameter_overrides("/dual_arm_sim")
            .map_err(|e| e.to_string())?;
        let defaults = SimConfig::defaults(scenario::default_sim_params().display().to_string())?;
        let values = PARAMS
            .decls(&defaults)
            .resolve(&ov)
            .map_err(|e| e.to_string())?;
        PARAMS.configure(defaults, &values, &ov)
    }

    #[test]
    fn the_plant_controller_parameters_reach_the_world_parameters() {
        // Defaults: the sim file's (none: joint_effort drives).
        let d = configure(&[]).unwrap();
        assert_eq!(
            d.sim.plant_controller,
            SimParams::default().plant_controller
        );
        assert_eq!(d.sim.plant_controller.kind, PlantControlKind::None);
        let c = configure(&[
            "-p",
            "plant_controller:=computed_torque",
            "-p",
            "plant_bandwidth_hz:=8.0",
        ])
        .unwrap();
        assert_eq!(
            c.sim.plant_controller.kind,
            PlantControlKind::ComputedTorque
        );
        assert_eq!(c.sim.plant_controller.bandwidth_hz, 8.0);
        // Given values win over a preset's overlay; the others are left to it.
        let mut p = SimParams::default();
        p.plant_controller.bandwidth_hz = 2.0;
        p.noise.enabled = false;
        apply_given(&mut p, &c.sim, &["plant_controller"]);
        assert_eq!(p.plant_controller.kind, PlantControlKind::ComputedTorque);
        assert_eq!(p.plant_controller.bandwidth_hz, 2.0);
        assert!(!p.noise.enabled);
        for name in OVER_PRESET {
            assert!(PARAMS.row(name).is_some(), "{name} is no row");
        }
    }

    #[test]
    fn bad_plant_controller_values_name_the_parameter() {
        for (args, needle) in [
            (
                vec!["-p", "plant_controller:=pid"],
                "parameter 'plant_controller' from command line (-p): 'pid' is not none, pd_gravity or computed_torque",
            ),
            (
                vec!["-p", "plant_bandwidth_hz:=0.0"],
                "parameter 'plant_bandwidth_hz' from command line (-p): value 0 is outside",
            ),
            (
                vec!["-p", "plant_controller:=pd_gravity", "-p", "mode:=lockstep"],
                "parameters 'mode' (lockstep) and 'plant_controller' (pd_gravity)",
            ),
        ] {
            let e = configure(&args).unwrap_err();
            assert!(e.contains(needle), "{args:?}: {e}");
        }
        // Lockstep without a built-in controller is fine.
        configure(&["-p", "mode:=lockstep"]).unwrap();
    }
}
