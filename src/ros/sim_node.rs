//! The simulator node `dual_arm_sim`: `joint_effort` in → [`World::step`] → `joint_states`,
//! `/clock` and the ground truth out. Real time at `rate_hz`, or `lockstep`: one publish per
//! received command, deterministic and as fast as the loop goes.

use super::args::RosArgs;
use super::controller_node::{joint_state, stamp, wrench_stamped};
use super::joint_input::{command_to_model, joint_order};
use super::logging::RateLimited;
use super::msgs::{
    Clock, Float64MultiArray, JointState, StringMsg, Trigger, TriggerResponse, WrenchStamped,
};
use super::node::RosNode;
use super::params::ParamDecls;
use super::qos;
use super::shutdown::shutdown_signal;
use super::ticker::Ticker;
use crate::params::Case;
use crate::scenario;
use crate::sim::World;
use crate::warn_rate_limited;
use futures::StreamExt;
use ros2_client::Publisher;
use serde::Serialize;
use std::time::{Duration, Instant};

pub const NODE_NAME: &str = "dual_arm_sim";

fn decls() -> ParamDecls {
    super::latency::declare(ParamDecls::new())
        .string(
            "robot_description_file",
            &scenario::default_urdf().display().to_string(),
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
            "sim_params_file",
            &scenario::default_sim_params().display().to_string(),
            "YAML with the sim: section",
        )
        .string(
            "scenario",
            "IV",
            "paper case I..IV (contact, external force)",
        )
        .string("mode", "realtime", "realtime | lockstep")
        .double("rate_hz", 1000.0, "joint_states rate in real time (Hz)")
        .range_f64(1.0, 10000.0)
        .double(
            "command_timeout",
            0.1,
            "hold the last effort this long (s), then zero",
        )
        .range_f64(1e-3, 60.0)
        .bool(
            "noise",
            true,
            "encoder noise on joint_states (the sim file's amplitude, hold, seed)",
        )
        .string(
            "stats_file",
            "",
            "write round-trip statistics (JSON) here every 5 s and at shutdown",
        )
        .double(
            "loop_period",
            0.0,
            "real time: start the world again at t = 0 every this many s of sim time, waiting for the controller as at start (0: never)",
        )
        .range_f64(0.0, 1e6)
        .int(
            "lockstep_subscribers",
            1,
            "lockstep: wait for this many joint_states subscribers (and an effort publisher) before the first step",
        )
        .range_i64(0, 100)
}

/// How often a running simulator rewrites `stats_file` (a soak reads it as it goes).
const STATS_EVERY: Duration = Duration::from_secs(5);

/// Round trip from publishing `joint_states` to receiving the effort command.
#[derive(Serialize, Debug, Default)]
pub struct LoopStats {
    pub mode: String,
    pub cycles: u64,
    pub commands: u64,
    pub missed_cycles: u64,
    pub round_trip_p50_us: f64,
    pub round_trip_p99_us: f64,
    pub round_trip_max_us: f64,
    pub wall_s: f64,
    pub sim_time_s: f64,
    pub steps_per_s: f64,
    /// Times the world started again at t = 0 (`loop_period`).
    pub scenario_loops: u64,
}

impl LoopStats {
    /// Fill in the derived figures; the statistics as one JSON line.
    fn snapshot(&mut self, hist: &Histogram, started: Instant, sim_time_s: f64) -> String {
        self.wall_s = started.elapsed().as_secs_f64();
        self.sim_time_s = sim_time_s;
        self.steps_per_s = self.cycles as f64 / self.wall_s.max(1e-9);
        self.round_trip_p50_us = hist.quantile(0.5);
        self.round_trip_p99_us = hist.quantile(0.99);
        self.round_trip_max_us = hist.max_us;
        serde_json::to_string(self).unwrap_or_default()
    }
}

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

/// Latency histogram in 1 µs bins, preallocated (no allocation per sample).
struct Histogram {
    bins: Vec<u32>,
    max_us: f64,
    n: u64,
}

impl Histogram {
    fn new() -> Self {
        Histogram {
            bins: vec![0; 100_000],
            max_us: 0.0,
            n: 0,
        }
    }
    fn add(&mut self, d: Duration) {
        let us = d.as_secs_f64() * 1e6;
        let i = (us as usize).min(self.bins.len() - 1);
        self.bins[i] += 1;
        self.max_us = self.max_us.max(us);
        self.n += 1;
    }
    fn quantile(&self, q: f64) -> f64 {
        if self.n == 0 {
            return f64::NAN;
        }
        let target = (q * self.n as f64).ceil().max(1.0) as u64;
        let mut acc = 0u64;
        for (i, b) in self.bins.iter().enumerate() {
            acc += *b as u64;
            if acc >= target {
                return i as f64 + 0.5;
            }
        }
        self.max_us
    }
}

struct Publishers {
    js: Publisher<JointState>,
    truth_js: Publisher<JointState>,
    clock: Publisher<Clock>,
    wrench: Vec<Publisher<WrenchStamped>>,
    ext: Publisher<JointState>,
}

impl Publishers {
    /// Publish the world's state and truth; false if a publish failed.
    fn publish(&self, w: &World, names: &[String], tips: &[String]) -> bool {
        self.publish_state(w, names) & self.publish_truth(w, names, tips)
    }

    /// What the loop waits for: `joint_states`, alone on the critical path.
    fn publish_state(&self, w: &World, names: &[String]) -> bool {
        let st = stamp(w.time());
        let truth = w.truth();
        self.js
            .publish(joint_state(
                st,
                names,
                w.measured_positions(),
                w.velocities(),
                &truth.applied_effort,
            ))
            .is_ok()
    }

    /// `/clock` and the ground truth of the current state. Published off the loop's critical
    /// path (once the command for this state is in): a `/clock` sent with `joint_states` reaches
    /// the controller's process as it computes (ros2-client's spinner subscribes to it) and
    /// cost the round trip tens of µs; subscribers of the truth join by stamp.
    fn publish_truth(&self, w: &World, names: &[String], tips: &[String]) -> bool {
        let st = stamp(w.time());
        let truth = w.truth();
        let mut ok = self.clock.publish(Clock { clock: st }).is_ok();
        ok &= self
            .truth_js
            .publish(joint_state(
                st,
                names,
                w.positions(),
                w.velocities(),
                &truth.applied_effort,
            ))
            .is_ok();
        ok &= self
            .ext
            .publish(joint_state(st, names, &[], &[], &truth.external_torque))
            .is_ok();
        for ((p, a), tip) in self.wrench.iter().zip(&truth.arms).zip(tips) {
            ok &= p
                .publish(wrench_stamped(
                    st,
                    tip,
                    a.wrench_ee.force.into(),
                    a.wrench_ee.torque.into(),
                ))
                .is_ok();
        }
        ok
    }
}

/// Run the node until SIGINT/SIGTERM.
pub async fn run(args: RosArgs) -> Result<(), String> {
    let mut node = RosNode::new(&args, NODE_NAME, "/", decls(), None).map_err(|e| e.to_string())?;
    // Whatever `serve` returns, leave the graph in order (see the controller node).
    let result = serve(&mut node).await;
    node.shutdown();
    result
}

/// The node's life once it exists: the world, the endpoints, the loop until SIGINT/SIGTERM.
async fn serve(node: &mut RosNode) -> Result<(), String> {
    let p = node.params().clone();
    let s = |n: &str| p.str(n).map(str::to_string).map_err(|e| e.to_string());
    let f = |n: &str| p.f64(n).map_err(|e| e.to_string());
    let case: Case = s("scenario")?
        .parse()
        .map_err(|e: crate::params::ParamError| format!("parameter 'scenario': {}", e.reason))?;
    let lockstep = match s("mode")?.as_str() {
        "lockstep" => true,
        "realtime" => false,
        other => {
            return Err(format!(
                "parameter 'mode': '{other}' is not realtime or lockstep"
            ))
        }
    };
    let rate_hz = f("rate_hz")?;
    let command_timeout = Duration::from_secs_f64(f("command_timeout")?);
    let stats_out = StatsFile::new(s("stats_file")?)?;
    let loop_period = f("loop_period")?;

    let desc_sub = node
        .create_subscription::<StringMsg>("/robot_description", qos::LATCHED_SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let model = super::robot_description::load_model(&p, &desc_sub).await?;
    drop(desc_sub);
    let names = model.joint_names();
    let joints = match p.string_array("joints").map_err(|e| e.to_string())? {
        [] => names.clone(),
        j => j.to_vec(),
    };
    let order = joint_order(&joints, &names).map_err(|e| format!("parameter 'joints': {e}"))?;
    let mut sp = scenario::sim_params(case, std::path::Path::new(&s("sim_params_file")?))?;
    sp.noise.enabled = p.bool("noise").map_err(|e| e.to_string())?;
    let mut world = World::new(model.clone(), sp).map_err(|e| e.to_string())?;
    let steps_per_publish = ((1.0 / (rate_hz * world.dt())).round() as u64).max(1);
    let tips: Vec<String> = model.chains.iter().map(|c| c.tip_link.clone()).collect();

    let mut wrench = Vec::new();
    for c in &model.chains {
        wrench.push(
            node.create_publisher::<WrenchStamped>(
                &format!("sim/{}_arm/contact_wrench", c.name),
                qos::PUBLISHER,
            )
            .map_err(|e| e.to_string())?,
        );
    }
    let pubs = Publishers {
        js: node
            .create_publisher("joint_states", qos::PUBLISHER)
            .map_err(|e| e.to_string())?,
        truth_js: node
            .create_publisher("sim/true_joint_states", qos::PUBLISHER)
            .map_err(|e| e.to_string())?,
        clock: node
            .create_publisher("/clock", qos::CLOCK_PUBLISHER)
            .map_err(|e| e.to_string())?,
        wrench,
        ext: node
            .create_publisher("sim/external_torque", qos::PUBLISHER)
            .map_err(|e| e.to_string())?,
    };
    let cmd_sub = node
        .create_subscription::<Float64MultiArray>("joint_effort", qos::SUBSCRIPTION)
        .map_err(|e| e.to_string())?;
    let reset_srv = node
        .create_service::<Trigger>("~/reset")
        .map_err(|e| e.to_string())?;
    node.start_spinner().map_err(|e| e.to_string())?;
    // Held from here (start-up checks passed) until the node exits.
    let _latency = super::latency::hold(&p)?;
    log::info!(
        "{} ready on domain {}: case {case}, {} at {rate_hz} Hz ({} physics steps of {} s per publish)",
        node.names().fully_qualified_node_name(),
        node.domain_id(),
        if lockstep { "lockstep" } else { "real time" },
        steps_per_publish,
        world.dt()
    );

    let mut hist = Histogram::new();
    let mut stats = LoopStats {
        mode: if lockstep { "lockstep" } else { "realtime" }.into(),
        ..Default::default()
    };
    let mut cmd = vec![0.0; names.len()];
    let zero = vec![0.0; names.len()];
    let mut limiter = RateLimited::new(Duration::from_secs(2));
    let mut last_cmd: Option<Instant> = None;
    let mut holding_zero = false;
    let mut last_pub = Instant::now();
    let mut answered = true;
    let mut frozen = false;
    // The ground truth of the last published state is still to be sent.
    let mut truth_pending = false;
    let period = Duration::from_secs_f64(1.0 / rate_hz);
    let mut ticker = Ticker::start(if lockstep {
        Duration::from_millis(100)
    } else {
        period
    })
    .map_err(|e| format!("cannot start the real-time ticker thread: {e}"))?;
    if lockstep {
        // One command per published state: start only once the loop's peers are matched, so
        // that no state goes unanswered and no command is answered twice.
        let want = p.i64("lockstep_subscribers").map_err(|e| e.to_string())? as usize;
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
    let mut last_stats = started;
    pubs.publish(&world, &names, &tips);

    {
        let cmds = cmd_sub.async_stream();
        let mut cmds = std::pin::pin!(cmds);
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
                    if truth_pending {
                        // The state's ground truth, now that the loop's critical path is done.
                        pubs.publish_truth(&world, &names, &tips);
                        truth_pending = false;
                    }
                    if let Err(e) = world.set_command(&cmd) {
                        warn_rate_limited!(limiter, "cmd", "joint_effort refused: {e}");
                        continue;
                    }
                    if holding_zero {
                        log::info!("effort commands are back");
                        holding_zero = false;
                    }
                    stats.commands += 1;
                    last_cmd = Some(Instant::now());
                    if !answered {
                        hist.add(last_pub.elapsed());
                        answered = true;
                        // The idle part of the cycle: the figures here, the file elsewhere.
                        if !lockstep && stats_out.enabled() && last_stats.elapsed() >= STATS_EVERY {
                            last_stats = Instant::now();
                            stats_out.send(stats.snapshot(&hist, started, world.time()));
                        }
                    }
                    if lockstep && !frozen {
                        frozen = !step(&mut world, steps_per_publish);
                        if !frozen {
                            stats.cycles += 1;
                            last_pub = Instant::now();
                            answered = false;
                            if !pubs.publish_state(&world, &names) {
                                warn_rate_limited!(limiter, "publish", "a publish failed");
                            }
                            truth_pending = true;
                        }
                    }
                }
                _ = ticker.tick() => {
                    if lockstep {
                        // Re-announce the state after a silence, so that a controller that
                        // (re)joins late starts. Long against a round trip, so no command is
                        // ever answered twice in a running loop.
                        if last_pub.elapsed() >= Duration::from_secs(1) && !frozen {
                            pubs.publish_state(&world, &names);
                            last_pub = Instant::now();
                            answered = false;
                        }
                        continue;
                    }
                    if last_cmd.is_none() {
                        // No controller yet: hold the world at its initial state instead of
                        // letting the arms fall under gravity while discovery runs (0.1-1 s),
                        // and keep announcing it so that the controller starts from it.
                        pubs.publish(&world, &names, &tips);
                        last_pub = Instant::now();
                        continue;
                    }
                    if last_cmd.is_some_and(|t| t.elapsed() > command_timeout) && !holding_zero {
                        log::warn!(
                            "no effort command for {:.0} ms: applying zero effort",
                            command_timeout.as_secs_f64() * 1e3
                        );
                        let _ = world.set_command(&zero);
                        holding_zero = true;
                    }
                    if loop_period > 0.0 && world.time() >= loop_period - 0.5 * world.dt() {
                        // The scenario again from its start, as at start-up: the world holds its
                        // initial state until the controller (which sees the stamps restart)
                        // commands it.
                        if truth_pending {
                            pubs.publish_truth(&world, &names, &tips);
                            truth_pending = false;
                        }
                        world.reset();
                        frozen = false;
                        last_cmd = None;
                        holding_zero = false;
                        answered = true;
                        stats.scenario_loops += 1;
                        log::info!(
                            "loop_period: {loop_period} s done ({} times): the world starts again at t = 0",
                            stats.scenario_loops
                        );
                        pubs.publish(&world, &names, &tips);
                        last_pub = Instant::now();
                        continue;
                    }
                    if frozen {
                        continue;
                    }
                    if stats.commands > 0 && !answered && !holding_zero {
                        stats.missed_cycles += 1;
                    }
                    if truth_pending {
                        pubs.publish_truth(&world, &names, &tips);
                        truth_pending = false;
                    }
                    frozen = !step(&mut world, steps_per_publish);
                    if frozen {
                        continue;
                    }
                    stats.cycles += 1;
                    last_pub = Instant::now();
                    answered = false;
                    if !pubs.publish_state(&world, &names) {
                        warn_rate_limited!(limiter, "publish", "a publish failed");
                    }
                    truth_pending = true;
                }
                Some(req) = reqs.next() => {
                    if let Ok((id, _)) = req {
                        world.reset();
                        frozen = false;
                        truth_pending = false;
                        log::info!("reset: the world is back at its initial state, t = 0");
                        pubs.publish(&world, &names, &tips);
                        last_pub = Instant::now();
                        answered = false;
                        let r = TriggerResponse { success: true, message: "simulation reset".into() };
                        if let Err(e) = reset_srv.async_send_response(id, r).await {
                            log::warn!("reset response failed: {e:?}");
                        }
                    }
                }
            }
        }
    }
    if truth_pending {
        pubs.publish_truth(&world, &names, &tips);
    }
    let json = stats.snapshot(&hist, started, world.time());
    stats_out.finish(&json);
    log::info!("loop statistics: {json}");
    // The endpoints drop here, before the node shuts down (they keep the participant alive).
    Ok(())
}

/// Advance the world; false (with one error logged) once its state stops being finite.
fn step(world: &mut World, n: u64) -> bool {
    for _ in 0..n {
        if let Err(e) = world.step() {
            log::error!("simulation stopped: {e}; call ~/reset to start again");
            return false;
        }
    }
    true
}
