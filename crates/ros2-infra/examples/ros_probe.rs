//! Interop probe for the `ros2-infra` layer (exercised by tests/ros2/test_probe_interop.py).
//!
//! Node `ros_probe` publishes, at `rate_hz`:
//! - `wrench` (geometry_msgs/WrenchStamped), force = (1, 2, 3) * gain,
//! - `effort` (std_msgs/Float64MultiArray), data = [0.5, -1.5, 2.5] * gain,
//! - `joint_states_out` (sensor_msgs/JointState), names from `joints`,
//! - `/clock` (rosgraph_msgs/Clock), counting ticks from 0 by 0.01 s.
//!
//! It subscribes `joint_states` and echoes each message on `echo` with
//! `effort = position * gain` and the same stamp, and serves `~/trigger`
//! (std_srvs/Trigger) answering with its tick count.
//!
//! Usage: `ros_probe [--ros-args ...]`; stops cleanly on SIGINT/SIGTERM.

use std::time::Duration;

use futures::StreamExt;
use ros2_infra::warn_rate_limited;
use ros2_infra::{
    args::RosArgs,
    msgs::{
        time_from_secs_f64, Clock, Float64MultiArray, Header, JointState, Time, Trigger,
        TriggerResponse, Vector3, Wrench, WrenchStamped,
    },
    node::RosNode,
    params::ParamDecls,
    qos,
    shutdown::shutdown_signal,
};

fn decls() -> ParamDecls {
    ParamDecls::new()
        .double("rate_hz", 20.0, "publish rate")
        .live()
        .range_f64(0.1, 1000.0)
        .double("gain", 1.0, "scale of published values")
        .live()
        .string("frame_id", "probe_frame", "frame of the wrench")
        .string_array("joints", &["j1", "j2", "j3"], "joint names")
        .string("label", "probe", "a read-only parameter")
        .read_only()
}

fn main() {
    let code = match run() {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("ros_probe: {e}");
            2
        }
    };
    std::process::exit(code);
}

fn run() -> Result<(), Box<dyn std::error::Error>> {
    let args = RosArgs::from_env()?;
    let rt = tokio::runtime::Builder::new_current_thread()
        .enable_all()
        .build()?;
    rt.block_on(async_main(args))
}

async fn async_main(args: RosArgs) -> Result<(), Box<dyn std::error::Error>> {
    let mut node = RosNode::new(&args, "ros_probe", "/", decls(), None)?;
    let frame_id = node.params().str("frame_id")?.to_string();
    let joints = node.params().string_array("joints")?.to_vec();

    let wrench_pub = node.create_publisher::<WrenchStamped>("wrench", qos::PUBLISHER)?;
    let effort_pub = node.create_publisher::<Float64MultiArray>("effort", qos::PUBLISHER)?;
    let js_pub = node.create_publisher::<JointState>("joint_states_out", qos::PUBLISHER)?;
    let echo_pub = node.create_publisher::<JointState>("echo", qos::PUBLISHER)?;
    let clock_pub = node.create_publisher::<Clock>("/clock", qos::CLOCK_PUBLISHER)?;
    let js_sub = node.create_subscription::<JointState>("joint_states", qos::SUBSCRIPTION)?;
    let trigger = node.create_service::<Trigger>("~/trigger")?;
    node.start_spinner()?;

    let live = node.live_params().clone();
    let mut seen_generation = live.generation();
    let mut rate_hz = node.params().f64("rate_hz")?;
    let mut gain = node.params().f64("gain")?;
    let mut ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz));
    let mut limiter = ros2_infra::logging::RateLimited::new(Duration::from_secs(5));
    let mut ticks: u64 = 0;
    log::info!(
        "ros_probe ready as {} on domain {}",
        node.names().fully_qualified_node_name(),
        node.domain_id()
    );

    // Streams borrow their endpoints: scope them so they end before shutdown.
    {
        let js_stream = js_sub.async_stream();
        let mut js_stream = std::pin::pin!(js_stream);
        let requests = trigger.receive_request_stream();
        let mut requests = std::pin::pin!(requests);
        let shutdown = shutdown_signal();
        let mut shutdown = std::pin::pin!(shutdown);

        loop {
            tokio::select! {
                sig = &mut shutdown => {
                    log::info!("ros_probe: {:?}, shutting down", sig?);
                    break;
                }
                _ = ticker.tick() => {
                    if live.generation() != seen_generation {
                        seen_generation = live.generation();
                        let p = live.snapshot();
                        gain = p.f64("gain")?;
                        let r = p.f64("rate_hz")?;
                        if r != rate_hz {
                            rate_hz = r;
                            ticker = tokio::time::interval(Duration::from_secs_f64(1.0 / rate_hz));
                        }
                        log::info!("parameters changed: gain={gain} rate_hz={rate_hz}");
                    }
                    ticks += 1;
                    let header = Header { stamp: Time::now(), frame_id: frame_id.clone() };
                    let w = WrenchStamped {
                        header: header.clone(),
                        wrench: Wrench {
                            force: Vector3::new(gain, 2.0 * gain, 3.0 * gain),
                            torque: Vector3::new(-gain, 0.0, gain),
                        },
                    };
                    let results = [
                        wrench_pub.publish(w).is_ok(),
                        effort_pub
                            .publish(Float64MultiArray::from_vec(vec![0.5 * gain, -1.5 * gain, 2.5 * gain]))
                            .is_ok(),
                        js_pub
                            .publish(JointState {
                                header,
                                name: joints.clone(),
                                position: (0..joints.len()).map(|i| i as f64 * gain).collect(),
                                velocity: vec![],
                                effort: vec![],
                            })
                            .is_ok(),
                        clock_pub
                            .publish(Clock { clock: time_from_secs_f64(ticks as f64 * 0.01)? })
                            .is_ok(),
                    ];
                    if results.contains(&false) {
                        warn_rate_limited!(limiter, "publish", "a publish failed (send window full?)");
                    }
                }
                Some(msg) = js_stream.next() => match msg {
                    Ok((js, _info)) => {
                        let effort = js.position.iter().map(|p| p * gain).collect();
                        let echo = JointState { effort, ..js };
                        if echo_pub.publish(echo).is_err() {
                            warn_rate_limited!(limiter, "echo", "echo publish failed");
                        }
                    }
                    Err(e) => warn_rate_limited!(limiter, "js_read", "joint_states read error: {e:?}"),
                },
                Some(req) = requests.next() => match req {
                    Ok((id, _req)) => {
                        let resp = TriggerResponse { success: true, message: format!("ticks={ticks}") };
                        if let Err(e) = trigger.async_send_response(id, resp).await {
                            log::warn!("trigger response failed: {e:?}");
                        }
                    }
                    Err(e) => log::warn!("trigger request error: {e:?}"),
                },
            }
        }
    }

    // Endpoints hold the participant: drop them, then leave the graph.
    drop((
        wrench_pub, effort_pub, js_pub, echo_pub, clock_pub, js_sub, trigger,
    ));
    node.shutdown();
    Ok(())
}
