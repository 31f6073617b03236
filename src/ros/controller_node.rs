//! The controller node `smcspo_controller`: `joint_states` in → [`Controller::update`] →
//! `joint_effort`, the reaction-force estimates and the desired state out. A thin adapter: it
//! validates and reorders messages, keeps time from their stamps, watches for stale input and
//! maps parameters; the equations live in `control`.

use super::args::RosArgs;
use super::joint_input::{joint_order, JointInput};
use super::logging::RateLimited;
use super::msgs::{
    time_from_secs_f64, time_to_secs_f64, Float64MultiArray, Header, JointState, StringMsg, Time,
    Trigger, TriggerResponse, Vector3, Wrench, WrenchStamped,
};
use super::node::RosNode;
use super::params::{ParamDecls, ParamValues};
use super::qos;
use super::shutdown::shutdown_signal;
use crate::control::{estimator::EstimatorKind, spo::JointDesign, Controller, Decoupling};
use crate::params::Case;
use crate::scenario;
use crate::warn_rate_limited;
use futures::StreamExt;
use ros2_client::parameters::ParameterValue;
use std::time::{Duration, Instant};

pub const NODE_NAME: &str = "smcspo_controller";

/// Parameters that can be read before the node exists (they decide the others' defaults).
fn pre_param(args: &RosArgs, fqn: &str, name: &str, default: &str) -> Result<String, String> {
    let ov = args.parameter_overrides(fqn).map_err(|e| e.to_string())?;
    Ok(ov
        .iter()
        .rev()
        .find(|o| o.name == name)
        .and_then(|o| match &o.value {
            ParameterValue::String(s) => Some(s.clone()),
            _ => None,
        })
        .unwrap_or_else(|| default.to_string()))
}

fn decls(design: &JointDesign, control: &crate::control::ControlParams) -> ParamDecls {
    let urdf = scenario::default_urdf().display().to_string();
    let ctl = scenario::default_control_params().display().to_string();
    super::latency::declare(ParamDecls::new())
        .string(
            "robot_description_file",
            &urdf,
            "URDF file; empty: take /robot_description",
        )
        .string_array(
            "arms",
            &["left:left_ee", "right:right_ee"],
            "arms as NAME:TIP_LINK",
        )
        .string_array(
            "joints",
            &[],
            "order of joint_effort (default: model order)",
        )
        .string(
            "control_params_file",
            &ctl,
            "YAML with the control: section",
        )
        .string(
            "scenario",
            "IV",
            "paper case I..IV whose reference to follow",
        )
        .string("decoupling", control.decoupling.as_str(), "model | paper")
        .string("estimator", control.estimator.as_str(), "spo | momentum")
        .live()
        .double(
            "lambda_d",
            design.lambda_d,
            "observer bandwidth λd (rad/s), all joints",
        )
        .live()
        .range_f64(1.0, 1e4)
        .double("eps0", design.eps0, "observer boundary layer ε0 (rad)")
        .live()
        .range_f64(1e-6, 10.0)
        .double("eps", design.eps, "controller boundary layer ε (rad/s)")
        .live()
        .range_f64(1e-6, 1e3)
        .double(
            "state_timeout",
            0.05,
            "no valid joint_states for this long (s): safe command",
        )
        .range_f64(1e-3, 10.0)
        .string("safe_command", "gravity", "while stale: zero | gravity")
}

/// Run the node until SIGINT/SIGTERM. Errors name the parameter, file or topic.
pub async fn run(args: RosArgs) -> Result<(), String> {
    let names = args.resolver(NODE_NAME, "/").map_err(|e| e.to_string())?;
    let fqn = names.fully_qualified_node_name();
    let ctl_file = pre_param(
        &args,
        &fqn,
        "control_params_file",
        &scenario::default_control_params().display().to_string(),
    )?;
    let base: crate::control::ControlParams =
        crate::params::load_section(std::path::Path::new(&ctl_file), "control")
            .map_err(|e| e.to_string())?;
    let hook = Box::new(|name: &str, v: &ParameterValue| -> Result<(), String> {
        match (name, v) {
            ("estimator", ParameterValue::String(s)) => s.parse::<EstimatorKind>().map(|_| ()),
            _ => Ok(()),
        }
    });
    let mut node = RosNode::new(
        &args,
        NODE_NAME,
        "/",
        decls(&base.design, &base),
        Some(hook),
    )
    .map_err(|e| e.to_string())?;
    // Whatever `serve` returns, leave the graph in order: a participant dropped right after it
    // was created (a bad URDF or `joints`) otherwise races its own discovery thread and prints
    // middleware errors after ours.
    let result = serve(&mut node, &fqn, &ctl_file).await;
    node.shutdown();
    result
}

/// The node's life once it exists: the model, the endpoints, the loop until SIGINT/SIGTERM.
async fn serve(node: &mut RosNode, fqn: &str, ctl_file: &str) -> Result<(), String> {
    let p = node.params().clone();
    let get_s = |n: &str| p.str(n).map(str::to_string).map_err(|e| e.to_string());
    let case: Case = get_s("scenario")?
        .parse()
        .map_err(|e: crate::params::ParamError| format!("parameter 'scenario': {}", e.reason))?;
    let decoupling: Decoupling = get_s("decoupling")?
        .parse()
        .map_err(|e| format!("parameter 'decoupling': {e}"))?;
    let estimator: EstimatorKind = get_s("estimator")?
        .parse()
        .map_err(|e| format!("parameter 'estimator': {e}"))?;
    let safe_gravity = match get_s("safe_command")?.as_str() {
        "gravity" => true,
        "zero" => false,
        other => {
            return Err(format!(
                "parameter 'safe_command': '{other}' is not zero or gravity"
            ))
        }
    };
    let state_timeout = Duration::from_secs_f64(p.f64("state_timeout").map_err(|e| e.to_string())?);

    let desc_sub = node
        .create_subscription::<StringMsg>("/robot_description", qos::LATCHED_SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let model = super::robot_description::load_model(&p, &desc_sub).await?;
    drop(desc_sub);
    let model_joints = model.joint_names();
    let joints = match p.string_array("joints").map_err(|e| e.to_string())? {
        [] => model_joints.clone(),
        j => j.to_vec(),
    };
    let order =
        joint_order(&joints, &model_joints).map_err(|e| format!("parameter 'joints': {e}"))?;
    let scen =
        scenario::load_scenario(&scenario::scenario_file(case)).map_err(|e| e.to_string())?;
    let mut cp = scenario::control_params(&model, std::path::Path::new(ctl_file), &scen)?;
    cp.decoupling = decoupling;
    cp.estimator = estimator;
    cp.design.lambda_d = p.f64("lambda_d").map_err(|e| e.to_string())?;
    cp.design.eps0 = p.f64("eps0").map_err(|e| e.to_string())?;
    cp.design.eps = p.f64("eps").map_err(|e| e.to_string())?;
    let mut ctl = Controller::new(model.clone(), cp).map_err(|e| e.to_string())?;

    let effort_pub = node
        .create_publisher::<Float64MultiArray>("joint_effort", qos::PUBLISHER)
        .map_err(|e| e.to_string())?;
    let mut wrench_pubs = Vec::new();
    for c in &model.chains {
        wrench_pubs.push(
            node.create_publisher::<WrenchStamped>(
                &format!("{}_arm/reaction_wrench", c.name),
                qos::PUBLISHER,
            )
            .map_err(|e| e.to_string())?,
        );
    }
    let ext_pub = node
        .create_publisher::<JointState>("external_torque", qos::PUBLISHER)
        .map_err(|e| e.to_string())?;
    let des_pub = node
        .create_publisher::<JointState>("desired_joint_states", qos::PUBLISHER)
        .map_err(|e| e.to_string())?;
    let est_pub = node
        .create_publisher::<JointState>("~/estimated_joint_states", qos::PUBLISHER)
        .map_err(|e| e.to_string())?;
    let js_sub = node
        .create_subscription::<JointState>("joint_states", qos::SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let reset_srv = node
        .create_service::<Trigger>("~/reset")
        .map_err(|e| e.to_string())?;
    node.start_spinner().map_err(|e| e.to_string())?;
    // Held from here (start-up checks passed) until the node exits.
    let _latency = super::latency::hold(&p)?;
    log::info!(
        "{fqn} ready on domain {}: case {case}, {} decoupling, {} estimator, joints [{}]",
        node.domain_id(),
        decoupling.as_str(),
        estimator.as_str(),
        joints.join(", ")
    );

    let live = node.live_params().clone();
    let mut seen_gen = live.generation();
    let mut input = JointInput::new(model_joints.clone());
    let mut q = vec![0.0; model_joints.len()];
    let mut qd = vec![0.0; model_joints.len()];
    let mut effort_msg = vec![0.0; order.len()];
    let mut limiter = RateLimited::new(Duration::from_secs(2));
    let mut last_valid = Instant::now();
    let mut stale = true; // until the first message
    let mut received_any = false;
    let mut last_stamp: Option<f64> = None; // of the last message taken
    let mut ticker = tokio::time::interval(Duration::from_millis(10));
    ticker.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Skip);
    let tips: Vec<String> = model.chains.iter().map(|c| c.tip_link.clone()).collect();

    {
        let js = js_sub.async_stream();
        let mut js = std::pin::pin!(js);
        let reqs = reset_srv.receive_request_stream();
        let mut reqs = std::pin::pin!(reqs);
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
                        apply_live(&mut ctl, &live.snapshot());
                    }
                    if let Err(e) = input.positions(&msg, &mut q) {
                        warn_rate_limited!(limiter, e.kind(), "joint_states refused: {e}");
                        continue;
                    }
                    let t = time_to_secs_f64(msg.header.stamp);
                    if let Some(prev) = ctl.last_time() {
                        if t == prev {
                            // A repeated message (the simulator re-announcing its state): answer
                            // with the last command, change nothing.
                            for (m, &k) in effort_msg.iter_mut().zip(&order) {
                                *m = ctl.output().effort[k];
                            }
                            let _ = effort_pub.publish(Float64MultiArray::from_vec(effort_msg.clone()));
                            continue;
                        }
                        if t < prev && !stale {
                            warn_rate_limited!(limiter, "stamp", "joint_states refused: stamp {t} s is before the previous {prev} s");
                            continue;
                        }
                    }
                    // Time went back after a silence: the source restarted (e.g. the
                    // simulator's ~/reset). Start over, reference included. Our own record of
                    // the last stamp: the controller forgets its own once stale.
                    if let Some(prev) = last_stamp.filter(|&p| t < p) {
                        log::warn!("joint_states stamps restarted at {t} s (was {prev} s): resetting the controller");
                        ctl.reset();
                    }
                    if stale && received_any {
                        log::info!("joint_states are back: control resumes");
                    }
                    let has_v = input.velocities(&msg, &mut qd);
                    let out = match ctl.update_measured(t, &q, has_v.then_some(&qd[..])) {
                        Ok(o) => o,
                        Err(e) => {
                            warn_rate_limited!(limiter, "update", "joint_states refused: {e}");
                            continue;
                        }
                    };
                    stale = false;
                    received_any = true;
                    last_stamp = Some(t);
                    last_valid = Instant::now();
                    for (m, &k) in effort_msg.iter_mut().zip(&order) {
                        *m = out.effort[k];
                    }
                    let stamp = msg.header.stamp;
                    let mut ok = effort_pub.publish(Float64MultiArray::from_vec(effort_msg.clone())).is_ok();
                    ok &= des_pub.publish(joint_state(stamp, &model_joints, &out.q_des, &out.qd_des, &[])).is_ok();
                    ok &= est_pub.publish(joint_state(stamp, &model_joints, &out.q_hat, &out.qd_hat, &[])).is_ok();
                    if out.estimate_valid {
                        ok &= ext_pub.publish(joint_state(stamp, &model_joints, &[], &[], &out.tau_ext)).is_ok();
                        for ((p, w), tip) in wrench_pubs.iter().zip(&out.wrench).zip(&tips) {
                            ok &= p.publish(wrench_stamped(stamp, tip, w.force, w.torque)).is_ok();
                        }
                    }
                    if !ok {
                        warn_rate_limited!(limiter, "publish", "a publish failed (a subscriber too slow?)");
                    }
                }
                _ = ticker.tick() => {
                    if received_any && last_valid.elapsed() > state_timeout {
                        if !stale {
                            log::warn!(
                                "no valid joint_states for {:.0} ms: holding the safe command ({}), estimate invalid",
                                state_timeout.as_secs_f64() * 1e3,
                                if safe_gravity { "gravity compensation" } else { "zero effort" }
                            );
                            ctl.restart_observers();
                            stale = true;
                        }
                        let e = ctl.safe_effort(safe_gravity);
                        for (m, &k) in effort_msg.iter_mut().zip(&order) {
                            *m = e[k];
                        }
                        let _ = effort_pub.publish(Float64MultiArray::from_vec(effort_msg.clone()));
                    }
                }
                Some(req) = reqs.next() => {
                    if let Ok((id, _)) = req {
                        ctl.reset();
                        last_stamp = None;
                        log::info!("reset: observers and reference start again at the next joint_states");
                        let r = TriggerResponse { success: true, message: "controller reset".into() };
                        if let Err(e) = reset_srv.async_send_response(id, r).await {
                            log::warn!("reset response failed: {e:?}");
                        }
                    }
                }
            }
        }
    }
    // The endpoints drop here, before the node shuts down (they keep the participant alive).
    Ok(())
}

/// Apply live parameter changes: the design rule is re-run, the estimator swapped.
fn apply_live(ctl: &mut Controller, p: &ParamValues) {
    let mut d = ctl.params().design.clone();
    if let (Ok(l), Ok(e0), Ok(e)) = (p.f64("lambda_d"), p.f64("eps0"), p.f64("eps")) {
        d.lambda_d = l;
        d.eps0 = e0;
        d.eps = e;
        if d != ctl.params().design {
            match ctl.set_design(None, d) {
                Ok(()) => log::info!(
                    "design changed: λd = {l}, ε0 = {e0}, ε = {e}; gains re-derived (eq 27)"
                ),
                Err(e) => log::warn!("design change refused: {e}"),
            }
        }
    }
    if let Ok(Ok(k)) = p.str("estimator").map(|s| s.parse::<EstimatorKind>()) {
        if k != ctl.params().estimator {
            ctl.set_estimator(k);
            log::info!("estimator changed to {}", k.as_str());
        }
    }
}

/// A JointState with the given fields (an empty slice leaves a field empty).
pub fn joint_state(
    stamp: Time,
    names: &[String],
    position: &[f64],
    velocity: &[f64],
    effort: &[f64],
) -> JointState {
    JointState {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        name: names.to_vec(),
        position: position.to_vec(),
        velocity: velocity.to_vec(),
        effort: effort.to_vec(),
    }
}

pub fn wrench_stamped(
    stamp: Time,
    frame: &str,
    force: [f64; 3],
    torque: [f64; 3],
) -> WrenchStamped {
    WrenchStamped {
        header: Header {
            stamp,
            frame_id: frame.to_string(),
        },
        wrench: Wrench {
            force: Vector3::new(force[0], force[1], force[2]),
            torque: Vector3::new(torque[0], torque[1], torque[2]),
        },
    }
}

/// Stamp for `t` seconds (clamped into the representable range).
pub fn stamp(t: f64) -> Time {
    time_from_secs_f64(t).unwrap_or(Time::ZERO)
}
