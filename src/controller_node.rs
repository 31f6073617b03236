//! The controller node `smcspo_controller`: `joint_states` in → the supervised controller
//! ([`Supervisor`]) → `joint_effort`, the reaction-force estimates and the desired state out;
//! `~/joint_trajectory` in sets where to go. In `observe` mode another controller drives: no
//! command, the estimates from `joint_states` positions and efforts. Contact and collision
//! detection ([`smcspo_core::detect`]) per arm on `<arm>_arm/contact_detected` and
//! `…/collision_detected`, with its reaction on collision latched until `~/clear_collision`.
//! A thin adapter: it maps messages onto the model's joints and back, gives the supervisor the
//! stamps and its own clock, and publishes what comes out; what a stamp means, when input is
//! stale and what to command then are the core's ([`smcspo_core::supervise`]).

use crate::messages::{diagnostics, effort_command, named_sample, trajectory, wrench_stamped};
use crate::node_common::{self, NodeCommon};
use crate::robot_description;
use futures::StreamExt;
use ros2_client::ParameterValue;
use ros2_infra::args::RosArgs;
use ros2_infra::logging::RateLimited;
use ros2_infra::msgs::{
    time_to_secs_f64, wall_stamp, BoolMsg, DiagnosticArray, Float64MultiArray, JointState,
    JointTrajectory, StringMsg, Trigger, TriggerResponse, WrenchStamped,
};
use ros2_infra::node::RosNode;
use ros2_infra::params::{value, ParamDef, ParamTable, ParamValues, Range};
use ros2_infra::shutdown::shutdown_signal;
use ros2_infra::{qos, warn_rate_limited};
use smcspo_core::control::{
    estimator::EstimatorKind, ControlParams, Controller, Decoupling, Mode, EPS0_RANGE, EPS_RANGE,
    LAMBDA_D_RANGE,
};
use smcspo_core::detect::{Detection, DetectionParams, EventKind, Level, Reaction};
use smcspo_core::joints::{joint_order, JointInput, LockedInput};
use smcspo_core::params::ParamError;
use smcspo_core::scenario;
use smcspo_core::supervise::health::ControllerHealth;
use smcspo_core::supervise::{
    Answer, SafeCommand, Supervisor, SupervisorParams, STATE_TIMEOUT_RANGE,
};
use std::time::{Duration, Instant};

pub const NODE_NAME: &str = "smcspo_controller";

/// How often the node checks for stale input (and sends the safe command while stale).
const TICK: Duration = Duration::from_millis(10);

/// How often the detection topics repeat their state (so that a late subscriber sees it).
const DETECTION_REPEAT: Duration = Duration::from_millis(100);

/// The sections of the control parameter file.
const CONTROL_FILE_SECTIONS: [&str; 2] = ["control", "detection"];

/// Everything the controller node is configured by: its parameters, typed.
#[derive(Clone, Debug)]
pub struct ControllerConfig {
    /// The robot, whose reference to follow (the paper's cases), the real-time request.
    pub common: NodeCommon,
    /// The `control:` YAML the core parameters come from.
    pub control_params_file: String,
    /// The core's parameters: the file's, with the ROS parameters bound to them applied.
    pub control: ControlParams,
    /// A `control:` YAML whose `friction:` and `payload:` replace the control file's (what
    /// `smcspo identify` writes); empty: the control file's.
    pub compensation_file: String,
    /// Contact and collision detection: the file's `detection:` section, the reaction from
    /// the ROS parameter `collision_reaction`.
    pub detection: DetectionParams,
    pub supervisor: SupervisorParams,
}

crate::has_common!(ControllerConfig);

impl ControllerConfig {
    /// The defaults: the package's robot, and the core parameters of `control_params_file`
    /// (which therefore must be known first: it is read from the command line before the
    /// node's parameters are declared).
    pub fn defaults(control_params_file: String) -> Result<ControllerConfig, String> {
        let path = std::path::Path::new(&control_params_file);
        let name = path.display().to_string();
        let text = std::fs::read_to_string(path)
            .map_err(|e| smcspo_core::params::cannot_read(path, &name, &e).to_string())?;
        let [c, d] = CONTROL_FILE_SECTIONS;
        let control: ControlParams =
            smcspo_core::params::section_among(&name, &text, c, &[d]).map_err(|e| e.to_string())?;
        let detection: DetectionParams =
            smcspo_core::params::section_among(&name, &text, d, &[c]).map_err(|e| e.to_string())?;
        Ok(ControllerConfig {
            common: NodeCommon::package_default(),
            control_params_file,
            control,
            compensation_file: String::new(),
            detection,
            supervisor: SupervisorParams::default(),
        })
    }

    fn validate(&self) -> Result<(), String> {
        use smcspo_core::params::Validate;
        self.control
            .validate_at("control")
            .map_err(|e: ParamError| e.to_string())?;
        self.detection
            .validate_at("detection")
            .map_err(|e: ParamError| e.to_string())?;
        self.supervisor
            .validate("")
            .map_err(|e: ParamError| e.to_string())
    }
}

const fn range((min, max): (f64, f64)) -> Option<Range> {
    Some(Range::Double { min, max })
}

/// The controller's parameters. Rows marked `from_file` take their default from
/// `control_params_file`; a ROS value given for them (`-p`, a params file) overrides the file's,
/// and `ros2 param get` shows the value in use.
static COMMON: &[ParamDef<ControllerConfig>] = &node_common::rows::<ControllerConfig>();

type Row = ParamDef<ControllerConfig>;

static OWN: &[Row] = &[
    Row::new(
        "control_params_file",
        "the control: YAML (defaults of the rows marked so)",
        |c| ParameterValue::String(c.control_params_file.clone()),
        |c, v| {
            c.control_params_file = value::string(v)?;
            Ok(())
        },
    ),
    Row::new(
        "compensation_file",
        "a control: YAML whose friction: and payload: replace the control file's (smcspo identify writes one); empty: the file's",
        |c| ParameterValue::String(c.compensation_file.clone()),
        |c, v| {
            let path = value::string(v)?;
            if !path.is_empty() {
                let cp: ControlParams =
                    smcspo_core::params::load_section(std::path::Path::new(&path), "control")
                        .map_err(|e| e.to_string())?;
                c.control.friction = cp.friction;
                c.control.payload = cp.payload;
            }
            c.compensation_file = path;
            Ok(())
        },
    )
    .live(),
    Row::new(
        "mode",
        "control (SMCSPO drives) | observe (estimates only, from joint_states efforts)",
        |c| ParameterValue::String(c.control.mode.as_str().into()),
        |c, v| {
            c.control.mode = value::parsed::<Mode>(v)?;
            Ok(())
        },
    )
    .from_file(),
    Row::new(
        "decoupling",
        "model (τ = M α3 ū + h from the URDF) | paper (the paper's τ = A α3 ū)",
        |c| ParameterValue::String(c.control.decoupling.as_str().into()),
        |c, v| {
            c.control.decoupling = value::parsed::<Decoupling>(v)?;
            Ok(())
        },
    )
    .from_file(),
    Row::new(
        "estimator",
        "spo (τ̂_ext = M ψ̂, the paper's) | momentum (generalized momentum observer)",
        |c| ParameterValue::String(c.control.estimator.as_str().into()),
        |c, v| {
            c.control.estimator = value::parsed::<EstimatorKind>(v)?;
            Ok(())
        },
    )
    .live()
    .from_file(),
    Row::new(
        "lambda_d",
        "observer bandwidth λd (rad/s), all joints; the gains follow eq 27",
        |c| ParameterValue::Double(c.control.design.lambda_d),
        |c, v| {
            c.control.design.lambda_d = value::f64(v)?;
            Ok(())
        },
    )
    .live()
    .range(range(LAMBDA_D_RANGE))
    .from_file(),
    Row::new(
        "eps0",
        "observer boundary layer ε0 (rad), all joints",
        |c| ParameterValue::Double(c.control.design.eps0),
        |c, v| {
            c.control.design.eps0 = value::f64(v)?;
            Ok(())
        },
    )
    .live()
    .range(range(EPS0_RANGE))
    .from_file(),
    Row::new(
        "eps",
        "controller boundary layer ε (rad/s), all joints",
        |c| ParameterValue::Double(c.control.design.eps),
        |c, v| {
            c.control.design.eps = value::f64(v)?;
            Ok(())
        },
    )
    .live()
    .range(range(EPS_RANGE))
    .from_file(),
    Row::new(
        "collision_reaction",
        "on a collision: none | hold | zero_effort",
        |c| ParameterValue::String(c.detection.reaction.as_str().into()),
        |c, v| {
            c.detection.reaction = value::parsed::<Reaction>(v)?;
            Ok(())
        },
    )
    .live()
    .from_file(),
    Row::new(
        "jump_rejection",
        "take steps of the measured positions out before the observers (docs/noise.md)",
        |c| ParameterValue::Boolean(c.control.jump_rejection.enabled),
        |c, v| {
            c.control.jump_rejection.enabled = value::bool(v)?;
            Ok(())
        },
    )
    .from_file(),
    Row::new(
        "state_timeout",
        "no valid joint_states for this long (s, wall clock): the safe command",
        |c| ParameterValue::Double(c.supervisor.state_timeout_s),
        |c, v| {
            c.supervisor.state_timeout_s = value::f64(v)?;
            Ok(())
        },
    )
    .range(range(STATE_TIMEOUT_RANGE)),
    Row::new(
        "safe_command",
        "while stale: gravity (compensation at the last position) | zero",
        |c| ParameterValue::String(c.supervisor.safe_command.as_str().into()),
        |c, v| {
            c.supervisor.safe_command = value::parsed::<SafeCommand>(v)?;
            Ok(())
        },
    ),
];

pub static PARAMS: ParamTable<ControllerConfig> = ParamTable {
    groups: &[COMMON, OWN],
    validate: ControllerConfig::validate,
};

/// Run the node until SIGINT/SIGTERM. Errors name the parameter, file or topic.
pub async fn run(args: RosArgs) -> Result<(), String> {
    let fqn = args
        .resolver(NODE_NAME, "/")
        .map_err(|e| e.to_string())?
        .fully_qualified_node_name();
    let file = args
        .string_override(&fqn, "control_params_file")?
        .unwrap_or_else(|| scenario::default_control_params().display().to_string());
    let defaults = ControllerConfig::defaults(file)?;
    let (mut node, cfg) = RosNode::from_table(&args, NODE_NAME, "/", &PARAMS, defaults)?;
    // Whatever `serve` returns, leave the graph in order: a participant dropped right after it
    // was created (a bad URDF or `joints`) otherwise races its own discovery thread and prints
    // middleware errors after ours.
    let result = serve(&mut node, cfg).await;
    node.shutdown();
    result
}

/// The node's life once it exists: the model, the endpoints, the loop until SIGINT/SIGTERM.
async fn serve(node: &mut RosNode, mut cfg: ControllerConfig) -> Result<(), String> {
    let desc_sub = node
        .create_subscription::<StringMsg>("/robot_description", qos::LATCHED_SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let preset = node_common::load_preset(&cfg.common.scenario)?;
    let robot = cfg.common.robot.resolve(&preset)?;
    let mut model = robot_description::load_model(&robot, &desc_sub).await?;
    drop(desc_sub);
    node_common::apply_locked(&mut model, &cfg.common.locked_joints)?;
    let model_joints = model.joint_names();
    let joints = match cfg.common.robot.joints.as_slice() {
        [] => model_joints.clone(),
        j => j.to_vec(),
    };
    let order =
        joint_order(&joints, &model_joints).map_err(|e| format!("parameter 'joints': {e}"))?;
    let mut cp = cfg.control.clone();
    if !preset.scenario.reference.is_empty() {
        cp.reference = preset.scenario.reference.clone();
    }
    // Joints without a reference hold where the first joint_states finds them.
    let ctl = Controller::new(model.clone(), cp).map_err(|e| e.to_string())?;
    let mut sup = Supervisor::new(ctl, cfg.supervisor);

    let e = |e: ros2_infra::node::RosError| e.to_string();
    let observe = cfg.control.mode == Mode::Observe;
    let out_qos = cfg.common.qos.profile();
    // Observe mode commands nothing: no effort publisher in the graph, no trajectory input.
    let effort_pub = (!observe)
        .then(|| node.create_publisher::<Float64MultiArray>("joint_effort", out_qos.clone()))
        .transpose()
        .map_err(e)?;
    let traj_sub = (!observe)
        .then(|| {
            node.create_subscription::<JointTrajectory>("~/joint_trajectory", qos::SUBSCRIPTION)
        })
        .transpose()
        .map_err(e)?;
    // Per arm: the wrench in the end-effector frame, and in the base frame (the URDF's root
    // link), both at and about the end-effector origin.
    let mut wrench_pubs = Vec::new();
    let mut base_pubs = Vec::new();
    for c in &model.chains {
        wrench_pubs.push(
            node.create_publisher::<WrenchStamped>(
                &format!("{}_arm/reaction_wrench", c.name),
                out_qos.clone(),
            )
            .map_err(e)?,
        );
        base_pubs.push(
            node.create_publisher::<WrenchStamped>(
                &format!("{}_arm/reaction_wrench_in_base", c.name),
                out_qos.clone(),
            )
            .map_err(e)?,
        );
    }
    let ext_pub = node
        .create_publisher::<JointState>("external_torque", out_qos.clone())
        .map_err(e)?;
    let des_pub = (!observe)
        .then(|| node.create_publisher::<JointState>("desired_joint_states", out_qos.clone()))
        .transpose()
        .map_err(e)?;
    let est_pub = node
        .create_publisher::<JointState>("~/estimated_joint_states", out_qos.clone())
        .map_err(e)?;
    let js_sub = node
        .create_subscription::<JointState>("joint_states", qos::SUBSCRIPTION)
        .map_err(e)?;
    let reset_srv = node.create_service::<Trigger>("~/reset").map_err(e)?;
    let tare_srv = node.create_service::<Trigger>("~/tare").map_err(e)?;
    let clear_tare_srv = node.create_service::<Trigger>("~/clear_tare").map_err(e)?;
    // Detection: a Bool per level and arm, on every change and every DETECTION_REPEAT.
    let mut det =
        Detection::new(&model, &cfg.detection, cfg.control.mode).map_err(|e| e.to_string())?;
    let mut level_pubs = Vec::new();
    for c in &model.chains {
        let mut p = Vec::new();
        for l in Level::ALL {
            p.push(
                node.create_publisher::<BoolMsg>(
                    &format!("{}_arm/{}_detected", c.name, l.as_str()),
                    out_qos.clone(),
                )
                .map_err(e)?,
            );
        }
        level_pubs.push(p);
    }
    let mut level_sent: Vec<[Option<bool>; 2]> = vec![[None; 2]; model.chains.len()];
    let clear_srv = node
        .create_service::<Trigger>("~/clear_collision")
        .map_err(e)?;
    let diag_pub = node
        .create_publisher::<DiagnosticArray>("/diagnostics", qos::PUBLISHER)
        .map_err(e)?;
    node.start_spinner().map_err(e)?;
    // Held from here (start-up checks passed) until the node exits.
    let _latency = ros2_infra::latency::hold(cfg.common.cpu_dma_latency_us);
    log::info!(
        "{} ready on domain {}: {} mode, scenario {}, {} decoupling, {} estimator, joints [{}]",
        node.names().fully_qualified_node_name(),
        node.domain_id(),
        cfg.control.mode.as_str(),
        cfg.common.scenario,
        cfg.control.decoupling.as_str(),
        cfg.control.estimator.as_str(),
        joints.join(", ")
    );
    if observe && cfg.detection.reaction != Reaction::None {
        log::warn!(
            "collision_reaction {} has no effect in observe mode (nothing is commanded): collisions are only reported",
            cfg.detection.reaction.as_str()
        );
    }

    let live = node.live_params().clone();
    let mut seen_gen = live.generation();
    let mut input = JointInput::new(model_joints.clone());
    // Locked joints (fingers) that joint_states reports: the model follows them.
    let mut locked_in = LockedInput::new(&model);
    let mut q = vec![0.0; model_joints.len()];
    let mut qd = vec![0.0; model_joints.len()];
    let mut eff = vec![0.0; model_joints.len()];
    let mut effort_buf = vec![0.0; order.len()];
    let mut limiter = RateLimited::new(Duration::from_secs(2));
    // Refused trajectories: each kind of mistake reported (a flood of one kind is not).
    let mut traj_limiter = RateLimited::new(Duration::from_secs(2));
    let started = Instant::now();
    let now = || started.elapsed().as_secs_f64();
    let mut ticker = tokio::time::interval(TICK);
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut det_ticker = tokio::time::interval(DETECTION_REPEAT);
    det_ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let mut diag_ticker = tokio::time::interval(Duration::from_secs(1));
    diag_ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let fqn = node.names().fully_qualified_node_name();
    let mut health = ControllerHealth::new(fqn.trim_start_matches('/'), &model);
    let tips: Vec<String> = model.chains.iter().map(|c| c.tip_link.clone()).collect();
    let base = model
        .chains
        .first()
        .map_or_else(String::new, |c| c.root_link.clone());
    let safe = cfg.supervisor.safe_command.describe();

    {
        let js = js_sub.async_stream();
        let mut js = std::pin::pin!(js);
        let reqs = reset_srv.receive_request_stream();
        let mut reqs = std::pin::pin!(reqs);
        let tares = tare_srv.receive_request_stream();
        let mut tares = std::pin::pin!(tares);
        let clear_tares = clear_tare_srv.receive_request_stream();
        let mut clear_tares = std::pin::pin!(clear_tares);
        let clears = clear_srv.receive_request_stream();
        let mut clears = std::pin::pin!(clears);
        // Observe mode has no trajectory input: a stream that never yields.
        let trajs = match &traj_sub {
            Some(s) => futures::future::Either::Left(s.async_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        };
        let mut trajs = std::pin::pin!(trajs);
        let shutdown = shutdown_signal();
        let mut shutdown = std::pin::pin!(shutdown);
        loop {
            tokio::select! {
                sig = &mut shutdown => {
                    log::info!("{}: shutting down", sig.map_or_else(|e| e.to_string(), |s| format!("{s:?}")));
                    break;
                }
                Some(msg) = js.next() => {
                    let msg = match msg {
                        Ok((m, _)) => m,
                        Err(e) => {
                            warn_rate_limited!(limiter, "read", "joint_states: cannot read a message: {e:?}");
                            continue;
                        }
                    };
                    if live.generation() != seen_gen {
                        seen_gen = live.generation();
                        apply_live(&mut sup, &mut det, &mut cfg, &live.snapshot());
                    }
                    let sample = named_sample(&msg);
                    if let Err(e) = input.positions(&sample, &mut q) {
                        warn_rate_limited!(limiter, e.kind(), "joint_states refused: {e}");
                        continue;
                    }
                    let has_v = input.velocities(&sample, &mut qd);
                    let has_e = input.efforts(&sample, &mut eff);
                    if observe && !has_e {
                        warn_rate_limited!(limiter, "effort", "joint_states without efforts for the model's joints (field 'effort'): observe mode estimates from the measured efforts; nothing published");
                        continue;
                    }
                    locked_in.read(&sample, |i, q| {
                        sup.controller_mut().set_locked(i, q);
                    });
                    let stamp = msg.header.stamp;
                    let t_in = now();
                    let step = match sup.on_joint_state(now(), time_to_secs_f64(stamp), &q, has_v.then_some(&qd[..]), has_e.then_some(&eff[..])) {
                        Ok(s) => s,
                        Err(e) => {
                            warn_rate_limited!(limiter, e.kind(), "joint_states refused: {e}");
                            continue;
                        }
                    };
                    if let Some((t, prev)) = step.source_restarted {
                        log::warn!("joint_states stamps restarted at {t} s (was {prev} s): resetting the controller");
                        det.restart();
                    }
                    if step.resumed {
                        log::info!("joint_states are back: control resumes");
                    }
                    if let Answer::Cycle(out) = &step.answer {
                        let was_latched = det.latched().is_some();
                        det.update(out);
                        for ev in det.events() {
                            let line = det.describe(ev);
                            match (ev.level, ev.kind) {
                                (Level::Collision, EventKind::Raised) => log::warn!("{line}"),
                                _ => log::info!("{line}"),
                            }
                        }
                        if let (false, Some(l)) = (was_latched, det.latched()) {
                            log::warn!("collision reaction: {} from now on, until ~/clear_collision or ~/reset", match l.reaction {
                                Reaction::Hold => "holding position",
                                _ => "zero effort",
                            });
                        }
                    }
                    let mut ok = effort_pub.as_ref().is_none_or(|p| p.publish(effort_command(det.effort(step.answer.effort()), &order, &mut effort_buf)).is_ok());
                    if let Answer::Cycle(out) = step.answer {
                        health.on_cycle(time_to_secs_f64(stamp), now() - t_in, out);
                        if let Some(p) = &des_pub {
                            ok &= p.publish(JointState::new(stamp, &model_joints, &out.q_des, &out.qd_des, &[])).is_ok();
                        }
                        ok &= est_pub.publish(JointState::new(stamp, &model_joints, &out.q_hat, &out.qd_hat, &[])).is_ok();
                        if out.estimate_valid {
                            ok &= ext_pub.publish(JointState::new(stamp, &model_joints, &[], &[], &out.tau_ext)).is_ok();
                            for ((p, w), tip) in wrench_pubs.iter().zip(&out.wrench).zip(&tips) {
                                ok &= p.publish(wrench_stamped(stamp, tip, w)).is_ok();
                            }
                            for (p, w) in base_pubs.iter().zip(&out.wrench_base) {
                                ok &= p.publish(wrench_stamped(stamp, &base, w)).is_ok();
                            }
                        }
                    }
                    ok &= publish_levels(&det, &level_pubs, &mut level_sent, false);
                    if let Err(e) = det.apply(sup.controller_mut()) {
                        warn_rate_limited!(limiter, "reaction", "collision reaction: the hold was refused: {e}");
                    }
                    if !ok {
                        warn_rate_limited!(limiter, "publish", "a publish failed (a subscriber too slow?)");
                    }
                }
                _ = det_ticker.tick() => {
                    publish_levels(&det, &level_pubs, &mut level_sent, true);
                }
                _ = ticker.tick() => {
                    let tick = sup.on_tick(now());
                    if tick.went_stale {
                        log::warn!(
                            "no valid joint_states for {:.0} ms: holding the safe command ({safe}), estimate invalid",
                            cfg.supervisor.state_timeout_s * 1e3,
                        );
                    }
                    if let (Some(e), Some(p)) = (tick.safe_effort, &effort_pub) {
                        let _ = p.publish(effort_command(det.effort(e), &order, &mut effort_buf));
                    }
                }
                _ = diag_ticker.tick() => {
                    let t = now();
                    let report = health.report(t, &sup);
                    let _ = diag_pub.publish(diagnostics(wall_stamp(), &fqn, &report));
                }
                Some(msg) = trajs.next() => {
                    let msg = match msg {
                        Ok((m, _)) => m,
                        Err(e) => {
                            warn_rate_limited!(limiter, "read", "joint_trajectory: cannot read a message: {e:?}");
                            continue;
                        }
                    };
                    if det.blocks_trajectories() {
                        let why = "a collision reaction is latched: call ~/clear_collision first";
                        node_common::report_trajectory(&mut traj_limiter, &msg, Err(("collision", why.into())));
                        continue;
                    }
                    let outcome = sup.controller_mut().set_trajectory(&trajectory(&msg));
                    node_common::report_trajectory(&mut traj_limiter, &msg, outcome.map_err(|e| (e.kind(), e.to_string())));
                }
                Some(req) = tares.next() => {
                    if let Ok((id, _)) = req {
                        let r = match sup.controller_mut().tare() {
                            Ok(()) => {
                                let z = sup.controller().tare_offsets();
                                let msg = format!("tared: offsets [{}] N m subtracted from every estimate", node_common::fmt_list(z));
                                log::info!("{msg}");
                                TriggerResponse { success: true, message: msg }
                            }
                            Err(e) => {
                                log::warn!("tare refused: {e}");
                                TriggerResponse { success: false, message: e.to_string() }
                            }
                        };
                        if let Err(e) = tare_srv.async_send_response(id, r).await {
                            log::warn!("tare response failed: {e:?}");
                        }
                    }
                }
                Some(req) = clear_tares.next() => {
                    if let Ok((id, _)) = req {
                        sup.controller_mut().clear_tare();
                        log::info!("tare cleared: the estimators' own estimates again");
                        let r = TriggerResponse { success: true, message: "tare cleared".into() };
                        if let Err(e) = clear_tare_srv.async_send_response(id, r).await {
                            log::warn!("clear_tare response failed: {e:?}");
                        }
                    }
                }
                Some(req) = reqs.next() => {
                    if let Ok((id, _)) = req {
                        sup.reset();
                        det.reset();
                        publish_levels(&det, &level_pubs, &mut level_sent, false);
                        log::info!("reset: observers and reference start again at the next joint_states; detection and any collision reaction cleared");
                        let r = TriggerResponse { success: true, message: "controller reset".into() };
                        if let Err(e) = reset_srv.async_send_response(id, r).await {
                            log::warn!("reset response failed: {e:?}");
                        }
                    }
                }
                Some(req) = clears.next() => {
                    if let Ok((id, _)) = req {
                        let q_hat = sup.controller().output().q_hat.clone();
                        let r = match det.clear(&q_hat) {
                            Ok(reaction) => {
                                // After zero effort: hold where the arm is now, from the next cycle.
                                if let Err(e) = det.apply(sup.controller_mut()) {
                                    log::warn!("clear_collision: the hold was refused: {e}");
                                }
                                let m = format!("collision reaction {} cleared", reaction.as_str());
                                log::info!("{m}");
                                TriggerResponse { success: true, message: m }
                            }
                            Err(e) => {
                                log::info!("clear_collision refused: {e}");
                                TriggerResponse { success: false, message: e.to_string() }
                            }
                        };
                        if let Err(e) = clear_srv.async_send_response(id, r).await {
                            log::warn!("clear_collision response failed: {e:?}");
                        }
                    }
                }
            }
        }
    }
    // The endpoints drop here, before the node shuts down (they keep the participant alive).
    Ok(())
}

/// Publish each arm's detection levels that changed since last sent (all of them with
/// `repeat`); false if a publish failed.
fn publish_levels(
    det: &Detection,
    pubs: &[Vec<ros2_client::Publisher<BoolMsg>>],
    sent: &mut [[Option<bool>; 2]],
    repeat: bool,
) -> bool {
    let mut ok = true;
    for (a, (p, s)) in pubs.iter().zip(sent.iter_mut()).enumerate() {
        for (k, l) in Level::ALL.iter().enumerate() {
            let now = det.is_raised(a, *l);
            if repeat || s[k] != Some(now) {
                s[k] = Some(now);
                ok &= p[k].publish(BoolMsg { data: now }).is_ok();
            }
        }
    }
    ok
}

/// Apply live parameter changes (the services checked them against the whole configuration):
/// the design rule is re-run, the estimator swapped, the collision reaction set.
fn apply_live(
    sup: &mut Supervisor,
    det: &mut Detection,
    cfg: &mut ControllerConfig,
    p: &ParamValues,
) {
    for e in PARAMS.apply_live(p, cfg) {
        log::warn!("{e}");
    }
    let r = cfg.detection.reaction;
    if r != det.reaction() {
        det.set_reaction(r);
        log::info!(
            "collision_reaction changed to {} (a latched reaction stays until cleared)",
            r.as_str()
        );
    }
    let ctl: &mut Controller = sup.controller_mut();
    let d = cfg.control.design.clone();
    if d != ctl.params().design {
        match ctl.set_design(None, d.clone()) {
            Ok(()) => log::info!(
                "design changed: λd = {}, ε0 = {}, ε = {}; gains re-derived (eq 27)",
                d.lambda_d,
                d.eps0,
                d.eps
            ),
            Err(e) => log::warn!("design change refused: {e}"),
        }
    }
    let k = cfg.control.estimator;
    if k != ctl.params().estimator {
        ctl.set_estimator(k);
        log::info!("estimator changed to {}", k.as_str());
    }
    let (f, p) = (&cfg.control.friction, &cfg.control.payload);
    if *f != ctl.params().friction || *p != ctl.params().payload {
        match ctl.set_compensation(f.clone(), p.clone()) {
            Ok(()) => log::info!(
                "compensation changed ({}): friction {}, {} payload(s) [{}]",
                if cfg.compensation_file.is_empty() {
                    "the control file's"
                } else {
                    &cfg.compensation_file
                },
                if f.is_zero() { "none" } else { "on" },
                p.len(),
                p.iter()
                    .map(|x| format!("{} kg on {}", x.mass, x.link))
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
            Err(e) => log::warn!("compensation change refused: {e}"),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn configure(args: &[&str]) -> Result<ControllerConfig, String> {
        let args = RosArgs::parse(std::iter::once("--ros-args").chain(args.iter().copied()))
            .map_err(|e| e.to_string())?;
        let ov = args
            .parameter_overrides("/smcspo_controller")
            .map_err(|e| e.to_string())?;
        let defaults =
            ControllerConfig::defaults(scenario::default_control_params().display().to_string())?;
        let values = PARAMS
            .decls(&defaults)
            .resolve(&ov)
            .map_err(|e| e.to_string())?;
        PARAMS.configure(defaults, &values, &ov)
    }

    #[test]
    fn values_reach_the_typed_configuration() {
        let c = configure(&[
            "-p",
            "lambda_d:=150.0",
            "-p",
            "estimator:=momentum",
            "-p",
            "safe_command:=zero",
            "-p",
            "scenario:=II",
            "-p",
            "collision_reaction:=hold",
        ])
        .unwrap();
        assert_eq!(c.detection.reaction, Reaction::Hold);
        assert_eq!(c.control.design.lambda_d, 150.0);
        assert_eq!(c.control.estimator, EstimatorKind::Momentum);
        assert_eq!(c.supervisor.safe_command, SafeCommand::Zero);
        assert_eq!(c.common.scenario, "II");
        // Rows bound to the core's file default to its values.
        let d = configure(&[]).unwrap();
        assert_eq!(
            d.control,
            ControllerConfig::defaults(d.control_params_file.clone())
                .unwrap()
                .control
        );
    }

    #[test]
    fn bad_values_name_the_parameter_and_where_it_came_from() {
        for (arg, needle) in [
            (
                "scenario:= ",
                "parameter 'scenario' from command line (-p): must name a preset or a file",
            ),
            (
                "safe_command:=brake",
                "parameter 'safe_command' from command line (-p): 'brake' is not zero or gravity",
            ),
            (
                "estimator:=kalman",
                "parameter 'estimator' from command line (-p): unknown estimator 'kalman'",
            ),
            (
                "lambda_d:=0.5",
                "parameter 'lambda_d' from command line (-p): value 0.5 is outside [1, 10000]",
            ),
            (
                "state_timeout:=fast",
                "parameter 'state_timeout' from command line (-p): expected double",
            ),
            (
                "collision_reaction:=brake",
                "parameter 'collision_reaction' from command line (-p): 'brake' is not none, hold or zero_effort",
            ),
            ("lamda_d:=150.0", "unknown parameter 'lamda_d'"),
        ] {
            let e = configure(&["-p", arg]).unwrap_err();
            assert!(e.contains(needle), "{arg}: {e}");
        }
    }

    /// The control file's detection: section is read beside control:, checked, its errors
    /// naming the file and the key; a file with only control: takes the detection defaults.
    #[test]
    fn the_detection_section_of_the_control_file() {
        let shipped = std::fs::read_to_string(scenario::default_control_params()).unwrap();
        let dir = std::env::temp_dir().join(format!("smcspo-detect-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let write = |name: &str, text: &str| {
            let f = dir.join(name);
            std::fs::write(&f, text).unwrap();
            f.display().to_string()
        };
        let bad = write(
            "bad.yaml",
            &shipped.replace(
                "    release_ratio: 0.5\n    # The noise",
                "    release_ratio: 1.5\n    # The noise",
            ),
        );
        let e = ControllerConfig::defaults(bad.clone()).unwrap_err();
        assert_eq!(
            e,
            format!("{bad}: detection.collision.release_ratio: must be in (0, 1], got 1.5")
        );
        let control_only = &shipped[..shipped.find("\ndetection:").unwrap()];
        let f = write("control_only.yaml", control_only);
        let c = ControllerConfig::defaults(f).unwrap();
        assert_eq!(c.detection, DetectionParams::default());
        let other = write("other.yaml", &format!("{shipped}\nsim: {{}}\n"));
        let e = ControllerConfig::defaults(other).unwrap_err();
        assert!(e.contains("unknown top-level key `sim`"), "{e}");
        std::fs::remove_dir_all(&dir).ok();
    }
}
