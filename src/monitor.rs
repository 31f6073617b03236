//! Watches a running pair of nodes over DDS and rebuilds the offline tool's record from the
//! topics, joined by stamp: the estimates of the controller against the simulator's ground
//! truth. Used by the demo (a live line every 0.5 s, the metrics at the end) and by the tests
//! that hold the DDS loop to the offline loop. With `--record FILE.mcap` it also records every
//! topic of the pair it receives, as rosbag2 writes MCAP ([`Recording`]). A run is labelled
//! with what the nodes report of themselves ([`Reported`]): the controller's configuration on
//! `/diagnostics`, and in observe mode the simulator's plant controller ([`plant_label`]).

use futures::StreamExt;
use ros2_client::qos::{Durability, History, QosProfile, Reliability};
use ros2_client::Subscription;
use ros2_infra::msgs::{
    time_to_secs_f64, Clock, DiagnosticArray, Float64MultiArray, JointState, Time, WrenchStamped,
};
use ros2_infra::node::RosNode;

use smcspo_core::closed_loop::force_acts;
use smcspo_core::model::{LinkFrame, Wrench};
use smcspo_core::record::{Axes, Run, RunMeta, Sample};
use smcspo_mcap::pair::topics;
use smcspo_mcap::{Channel, FileRecorder, PairChannels, Recordable};
use std::cell::RefCell;
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant, SystemTime};

#[derive(Default, Clone)]
struct Partial {
    desired: Option<JointState>,
    estimated: Option<JointState>,
    tau_est: Option<Vec<f64>>,
    wrench_est: Vec<Option<Wrench<LinkFrame>>>,
    measured: Option<Vec<f64>>,
    truth: Option<JointState>,
    tau_true: Option<Vec<f64>>,
    wrench_true: Vec<Option<Wrench<LinkFrame>>>,
}

impl Partial {
    fn new(arms: usize) -> Self {
        Partial {
            wrench_est: vec![None; arms],
            wrench_true: vec![None; arms],
            ..Default::default()
        }
    }

    /// Everything but the estimates, which the controller withholds while it warms up, and,
    /// `observing` (the controller in observe mode), the reference, which it does not publish.
    fn complete(&self, observing: bool) -> bool {
        (observing || self.desired.is_some())
            && self.estimated.is_some()
            && self.measured.is_some()
            && self.truth.is_some()
            && self.tau_true.is_some()
            && self.wrench_true.iter().all(Option::is_some)
    }

    fn estimates_in(&self) -> bool {
        self.tau_est.is_some() && self.wrench_est.iter().all(Option::is_some)
    }

    fn into_sample(self, t: f64, n: usize) -> Sample {
        // The controller publishes its estimates only while they are valid.
        let estimate_valid = self.estimates_in();
        // Observing, the reference the robot's own controller follows is on no topic: unknown
        // (NaN; the tracking metrics come out NaN, `null` in JSON, and the plots skip it).
        let (q_ref, qd_ref) = match self.desired {
            Some(d) => (d.position, d.velocity),
            None => (vec![f64::NAN; n], vec![f64::NAN; n]),
        };
        let e = self.estimated.unwrap_or_default();
        let tr = self.truth.unwrap_or_default();
        let wrench_true: Vec<Wrench<LinkFrame>> = self
            .wrench_true
            .into_iter()
            .map(Option::unwrap_or_default)
            .collect();
        Sample {
            t,
            q_ref,
            qd_ref,
            // The simulator lists the arms' joints first, then the locked ones (fingers).
            q_meas: {
                let mut q = self.measured.unwrap_or_default();
                q.truncate(n);
                q
            },
            q_true: tr.position,
            qd_true: tr.velocity,
            q_est: e.position,
            qd_est: e.velocity,
            external_active: force_acts(&wrench_true, self.tau_true.as_deref().unwrap_or(&[])),
            tau_ext_true: self.tau_true.unwrap_or_default(),
            tau_ext_est: self.tau_est.unwrap_or_else(|| vec![0.0; n]),
            effort: tr.effort,
            wrench_true,
            wrench_est: self
                .wrench_est
                .into_iter()
                .map(Option::unwrap_or_default)
                .collect(),
            // No topic carries the perturbation: not recorded.
            psi_est: Vec::new(),
            psi_true: Vec::new(),
            estimate_valid,
        }
    }
}

/// A stamp this much older than the newest one, and this close to 0, means the simulation started
/// again (s).
const RESTART_S: f64 = 0.5;

fn key(t: Time) -> i64 {
    (time_to_secs_f64(t) * 1e9).round() as i64
}

/// The message's wrench; its frame is the end effector's (the topic's `frame_id`).
fn wrench_of(w: &WrenchStamped) -> Wrench<LinkFrame> {
    let (f, t) = (&w.wrench.force, &w.wrench.torque);
    Wrench::from_arrays([f.x, f.y, f.z], [t.x, t.y, t.z])
}

/// The controller the monitor watches: the node that publishes
/// [`topics::ESTIMATED`] (`/smcspo_controller/estimated_joint_states`).
pub const CONTROLLER_NODE: &str = "/smcspo_controller";

/// What the controller reports of its configuration on `/diagnostics`, in the values of its
/// `<node>: estimator` status (`crates/smcspo-core/src/supervise/health.rs`): the labels of a
/// run over DDS, as the offline tool takes them from its parameters.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ControllerLabels {
    /// `control` or `observe`.
    pub mode: String,
    /// `spo` or `momentum`.
    pub estimator: String,
    /// `model` or `paper`.
    pub decoupling: String,
    /// `None` from a controller that does not report it.
    pub jump_rejection: Option<bool>,
}

/// The labels in `msg`'s `estimator` status of the controller `node` (fully qualified), if
/// the message has one; an error naming the value that is missing or not one the
/// controller takes.
pub fn controller_labels(
    msg: &DiagnosticArray,
    node: &str,
) -> Option<Result<ControllerLabels, String>> {
    use smcspo_core::control::{estimator::EstimatorKind, Decoupling, Mode};
    let name = format!("{}: estimator", node.trim_start_matches('/'));
    let st = msg.status.iter().find(|s| s.name == name)?;
    let value = |key: &str| {
        st.values
            .iter()
            .find(|kv| kv.key == key)
            .map(|kv| kv.value.as_str())
    };
    let parsed = |key: &str, check: &dyn Fn(&str) -> Result<&'static str, String>| {
        let v = value(key).ok_or_else(|| format!("status '{name}' has no value '{key}'"))?;
        check(v).map_err(|e| format!("status '{name}', value '{key}': {e}"))
    };
    let labels = (|| {
        Ok(ControllerLabels {
            mode: parsed("mode", &|v| v.parse::<Mode>().map(|m| m.as_str()))?.into(),
            estimator: parsed("estimator", &|v| {
                v.parse::<EstimatorKind>().map(|k| k.as_str())
            })?
            .into(),
            decoupling: parsed("decoupling", &|v| {
                v.parse::<Decoupling>().map(|d| d.as_str())
            })?
            .into(),
            jump_rejection: match value("jump_rejection") {
                None => None,
                Some("true") => Some(true),
                Some("false") => Some(false),
                Some(v) => {
                    return Err(format!(
                        "status '{name}', value 'jump_rejection': '{v}' is not true or false"
                    ))
                }
            },
        })
    })();
    Some(labels)
}

/// The fully qualified name of the simulator whose `<node>: loop` status `msg` carries
/// (`SimHealth` in `health.rs`; the name is its `hardware_id`).
pub fn simulator_node(msg: &DiagnosticArray) -> Option<&str> {
    msg.status
        .iter()
        .find(|s| {
            s.hardware_id.starts_with('/')
                && s.name
                    .strip_suffix(": loop")
                    .is_some_and(|n| n == s.hardware_id.trim_start_matches('/'))
                && s.values.iter().any(|kv| kv.key == "sim_time_s")
        })
        .map(|s| s.hardware_id.as_str())
}

/// The parameters of the simulator that say who drives it in observe mode.
pub const PLANT_PARAMETERS: [&str; 2] = ["plant_controller", "plant_bandwidth_hz"];

/// The plant controller as an observe run's mode names it, from the simulator's
/// [`PLANT_PARAMETERS`] (in that order): `<kind> <bandwidth> Hz`, formed as the offline tool
/// forms `observe/<kind> <bandwidth> Hz` (`smcspo_core::closed_loop`); `none` (the simulator
/// applies `joint_effort` from another node) alone.
pub fn plant_label(values: &[ros2_client::ParameterValue]) -> Result<String, String> {
    use ros2_client::ParameterValue as V;
    use smcspo_core::sim::PlantControlKind;
    let [kind, bandwidth] = values else {
        return Err(format!(
            "{} values for the {} parameters {PLANT_PARAMETERS:?}",
            values.len(),
            PLANT_PARAMETERS.len()
        ));
    };
    let kind = match kind {
        V::String(k) => k
            .parse::<PlantControlKind>()
            .map_err(|e| format!("parameter 'plant_controller': {e}"))?,
        V::NotSet => return Err("the simulator has no parameter 'plant_controller'".into()),
        other => {
            return Err(format!(
                "parameter 'plant_controller' is {other:?}, not a string"
            ))
        }
    };
    if kind == PlantControlKind::None {
        return Ok(kind.as_str().into());
    }
    match bandwidth {
        V::Double(b) if b.is_finite() && *b > 0.0 => Ok(format!("{} {b} Hz", kind.as_str())),
        other => Err(format!(
            "parameter 'plant_bandwidth_hz' is {other:?}, not a positive number"
        )),
    }
}

/// What the nodes reported on `/diagnostics` so far.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Reported {
    /// The controller's labels, as it last reported them.
    pub controller: Option<ControllerLabels>,
    /// Why a status of the controller could not be read, the last time one could not.
    pub controller_error: Option<String>,
    /// Labels the controller reported during the last run before those it ended with (a
    /// live `estimator` change).
    pub changed_from: Option<ControllerLabels>,
    /// The simulator's fully qualified node name.
    pub simulator: Option<String>,
}

impl Reported {
    /// Take what `msg` says of the controller `node` and of the simulator.
    pub fn update(&mut self, msg: &DiagnosticArray, node: &str) {
        match controller_labels(msg, node) {
            Some(Ok(l)) => {
                if let Some(old) = self.controller.as_ref().filter(|old| **old != l) {
                    if self.changed_from.is_none() {
                        self.changed_from = Some(old.clone());
                    }
                }
                self.controller = Some(l);
            }
            Some(Err(e)) => self.controller_error = Some(e),
            None => {}
        }
        if let Some(sim) = simulator_node(msg) {
            if self.simulator.as_deref() != Some(sim) {
                self.simulator = Some(sim.to_string());
            }
        }
    }

    /// Whether the controller said it observes (commands nothing, publishes no reference).
    pub fn observing(&self) -> bool {
        self.controller
            .as_ref()
            .is_some_and(|c| c.mode == "observe")
    }

    /// `meta` with the labels the controller reported (mode `observe` without the plant
    /// controller, which only the simulator knows); unchanged if it reported none.
    pub fn label(&self, mut meta: RunMeta) -> RunMeta {
        if let Some(c) = &self.controller {
            meta.mode = c.mode.clone();
            meta.estimator = c.estimator.clone();
            meta.decoupling = c.decoupling.clone();
            if let Some(j) = c.jump_rejection {
                meta.jump_rejection = j;
            }
        }
        meta
    }
}

/// Topics of the controller (`controller_ns`, usually `/`) and simulator.
pub struct Monitor {
    desired: Subscription<JointState>,
    estimated: Subscription<JointState>,
    tau_est: Subscription<JointState>,
    wrench_est: Vec<Subscription<WrenchStamped>>,
    measured: Subscription<JointState>,
    truth: Subscription<JointState>,
    tau_true: Subscription<JointState>,
    wrench_true: Vec<Subscription<WrenchStamped>>,
    /// Only read to be recorded (`--record`): the command and `/clock`.
    effort: Option<Subscription<Float64MultiArray>>,
    clock: Option<Subscription<Clock>>,
    /// The nodes' `/diagnostics`: the labels of a run ([`Reported`]).
    diagnostics: Subscription<DiagnosticArray>,
    reported: RefCell<Reported>,
    pub joint_names: Vec<String>,
    pub arm_names: Vec<String>,
    pub arm_axes: Vec<Axes>,
}

/// When to stop collecting.
pub struct Until {
    /// Stop at the first sample at or after this simulated time (s).
    pub sim_time_s: f64,
    /// Give up after this much wall time.
    pub wall_timeout: Duration,
    /// Print a live line this often (None: quiet).
    pub live_every: Option<Duration>,
}

/// The monitor's subscriptions: best-effort as [`ros2_infra::qos::SUBSCRIPTION`] (a slow monitor must not
/// hold the pair's reliable writers back), with a deeper history so that a burst waiting for
/// the monitor's turn is not cut to the last 10 (a lockstep run outpaces real time threefold:
/// with depth 10, 9 % of the samples were lost on a loaded 2-core machine).
const MONITOR_SUBSCRIPTION: QosProfile = QosProfile::subscription_default()
    .reliability(Reliability::BestEffort)
    .durability(Durability::Volatile)
    .history(History::KeepLast { depth: 1000 });

impl Monitor {
    /// The monitor's subscriptions.
    pub fn new(
        node: &mut RosNode,
        joint_names: Vec<String>,
        arm_names: Vec<String>,
        arm_axes: Vec<Axes>,
    ) -> Result<Monitor, String> {
        Monitor::with_recording(node, joint_names, arm_names, arm_axes, false)
    }

    /// [`Monitor::new`]; with `record`, also subscribed to `/joint_effort` and `/clock` (which
    /// only a recording needs), with a deeper history.
    pub fn with_recording(
        node: &mut RosNode,
        joint_names: Vec<String>,
        arm_names: Vec<String>,
        arm_axes: Vec<Axes>,
        record: bool,
    ) -> Result<Monitor, String> {
        let e = |e: ros2_infra::node::RosError| e.to_string();
        let q = MONITOR_SUBSCRIPTION;
        let mut wrench_est = Vec::new();
        let mut wrench_true = Vec::new();
        for a in &arm_names {
            wrench_est.push(
                node.create_subscription(&topics::reaction_wrench(a), q.clone())
                    .map_err(e)?,
            );
            wrench_true.push(
                node.create_subscription(&topics::contact_wrench(a), q.clone())
                    .map_err(e)?,
            );
        }
        Ok(Monitor {
            desired: node
                .create_subscription(topics::DESIRED, q.clone())
                .map_err(e)?,
            estimated: node
                .create_subscription(topics::ESTIMATED, q.clone())
                .map_err(e)?,
            tau_est: node
                .create_subscription(topics::EXTERNAL_TORQUE, q.clone())
                .map_err(e)?,
            wrench_est,
            measured: node
                .create_subscription(topics::JOINT_STATES, q.clone())
                .map_err(e)?,
            truth: node
                .create_subscription(topics::TRUE_JOINT_STATES, q.clone())
                .map_err(e)?,
            tau_true: node
                .create_subscription(topics::TRUE_EXTERNAL_TORQUE, q.clone())
                .map_err(e)?,
            wrench_true,
            effort: record
                .then(|| node.create_subscription(topics::JOINT_EFFORT, q.clone()))
                .transpose()
                .map_err(e)?,
            clock: record
                .then(|| node.create_subscription(topics::CLOCK, q.clone()))
                .transpose()
                .map_err(e)?,
            diagnostics: node.create_subscription("/diagnostics", q).map_err(e)?,
            reported: RefCell::new(Reported::default()),
            joint_names,
            arm_names,
            arm_axes,
        })
    }

    /// What the nodes reported on `/diagnostics` so far (the last run's labels).
    pub fn reported(&self) -> Reported {
        self.reported.borrow().clone()
    }

    /// Collect samples until `until`; each sample once all its topics have arrived. The run's
    /// labels are those the controller reports on `/diagnostics` ([`Reported::label`]); `meta`
    /// gives the rest, and the labels if it reports none.
    pub async fn collect(&self, until: &Until, meta: RunMeta) -> Run {
        self.collect_recording(until, meta, None).await
    }

    /// [`Monitor::collect`], every message received going to `rec` too (a monitor made
    /// [`Monitor::with_recording`]).
    pub async fn collect_recording(
        &self,
        until: &Until,
        meta: RunMeta,
        mut rec: Option<&mut Recording>,
    ) -> Run {
        let arms = self.arm_names.len();
        let n = self.joint_names.len();
        let mut partial: BTreeMap<i64, Partial> = BTreeMap::new();
        let mut samples: Vec<Sample> = Vec::new();
        let started = Instant::now();
        let mut last_live = Instant::now();

        let mut des = std::pin::pin!(self.desired.async_stream());
        let mut est = std::pin::pin!(self.estimated.async_stream());
        let mut tau_e = std::pin::pin!(self.tau_est.async_stream());
        let mut meas = std::pin::pin!(self.measured.async_stream());
        let mut tru = std::pin::pin!(self.truth.async_stream());
        let mut tau_t = std::pin::pin!(self.tau_true.async_stream());
        let mut w_est: Vec<_> = self
            .wrench_est
            .iter()
            .map(|s| Box::pin(s.async_stream()))
            .collect();
        let mut w_true: Vec<_> = self
            .wrench_true
            .iter()
            .map(|s| Box::pin(s.async_stream()))
            .collect();
        // Streams of the subscriptions a monitor that does not record lacks never yield.
        let eff = match &self.effort {
            Some(s) => futures::future::Either::Left(s.async_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        };
        let mut eff = std::pin::pin!(eff);
        let clk = match &self.clock {
            Some(s) => futures::future::Either::Left(s.async_stream()),
            None => futures::future::Either::Right(futures::stream::pending()),
        };
        let mut clk = std::pin::pin!(clk);
        let mut diag = std::pin::pin!(self.diagnostics.async_stream());
        self.reported.borrow_mut().changed_from = None;
        // In observe mode no sample has a reference (the controller publishes none).
        let mut observing = self.reported.borrow().observing();
        // Record a message on a channel of `rec` (if recording), before the record takes it.
        macro_rules! record {
            ($m:expr, ?$ch:ident) => {
                if let Some(r) = rec.as_deref_mut() {
                    if let Some(c) = r.ch.$ch.as_mut() {
                        put(&mut r.rec, &mut r.error, c, &$m);
                    }
                }
            };
            ($m:expr, $($ch:tt)+) => {
                if let Some(r) = rec.as_deref_mut() {
                    put(&mut r.rec, &mut r.error, &mut r.ch.$($ch)+, &$m);
                }
            };
        }
        let deadline = tokio::time::sleep(until.wall_timeout);
        let mut deadline = std::pin::pin!(deadline);
        let mut tick = tokio::time::interval(Duration::from_millis(50));
        // Newest stamp (ns) that arrived in this run.
        let mut newest: Option<i64> = None;

        loop {
            // One message from whichever topic has one.
            let arrived: Option<i64> = tokio::select! {
                _ = &mut deadline => break,
                _ = tick.tick() => None,
                Some(Ok((m, _))) = des.next() => { record!(m, ?desired); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).desired = Some(m); Some(k) }
                Some(Ok((m, _))) = est.next() => { record!(m, estimated); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).estimated = Some(m); Some(k) }
                Some(Ok((m, _))) = tau_e.next() => { record!(m, tau_est); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).tau_est = Some(m.effort); Some(k) }
                Some(Ok((m, _))) = meas.next() => { record!(m, joint_states); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).measured = Some(m.position); Some(k) }
                Some(Ok((m, _))) = tru.next() => { record!(m, truth); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).truth = Some(m); Some(k) }
                Some(Ok((m, _))) = tau_t.next() => { record!(m, tau_true); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).tau_true = Some(m.effort); Some(k) }
                Some((i, m)) = next_wrench(&mut w_est) => { record!(m, wrench_est[i]); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).wrench_est[i] = Some(wrench_of(&m)); Some(k) }
                Some((i, m)) = next_wrench(&mut w_true) => { record!(m, wrench_true[i]); let k = key(m.header.stamp); partial.entry(k).or_insert_with(|| Partial::new(arms)).wrench_true[i] = Some(wrench_of(&m)); Some(k) }
                Some(Ok((m, _))) = eff.next() => { record!(m, ?effort); continue }
                Some(Ok((m, _))) = clk.next() => { record!(m, clock); continue }
                Some(Ok((m, _))) = diag.next() => {
                    let mut r = self.reported.borrow_mut();
                    r.update(&m, CONTROLLER_NODE);
                    observing = r.observing();
                    continue
                }
            };
            // The simulator started again at t = 0 (~/reset, loop_period, a new process): so
            // does the record, without what is left of the old run. Told by the stamps of what
            // arrives, before anything is dropped as old below.
            if let Some(k) = arrived {
                let restart_ns = (RESTART_S * 1e9) as i64;
                // A run starts again at 0: a message only delayed (a stall of one topic in a
                // lockstep run going several times real time) is late, not a restart.
                if k < restart_ns && newest.is_some_and(|n| k < n - restart_ns) {
                    samples.clear();
                    partial.retain(|k2, _| *k2 <= k + restart_ns);
                    newest = Some(k);
                } else {
                    newest = Some(newest.map_or(k, |n| n.max(k)));
                }
            }
            // A sample is final when it is complete and either has its estimates or a later
            // sample already does (the controller withheld them).
            let newest_with_estimates = partial
                .iter()
                .rev()
                .find(|(_, p)| p.estimates_in())
                .map(|(k, _)| *k);
            let ready: Vec<i64> = partial
                .iter()
                .filter(|(k, p)| {
                    p.complete(observing)
                        && (p.estimates_in() || newest_with_estimates.is_some_and(|n| n > **k))
                })
                .map(|(k, _)| *k)
                .collect();
            let mut done = false;
            for k in ready {
                if let Some(p) = partial.remove(&k) {
                    let t = k as f64 * 1e-9;
                    if samples.last().is_some_and(|s| s.t >= t) {
                        continue; // a re-announced state
                    }
                    samples.push(p.into_sample(t, n));
                    // A run ends at sim_time_s, once it has begun before it: the tail of the
                    // previous run (the simulator goes past sim_time_s before it starts again)
                    // is not a run.
                    done |= t >= until.sim_time_s && samples[0].t < until.sim_time_s;
                }
            }
            // Old fragments (a lost message) must not pile up, also while no sample has
            // completed yet (a topic not matched): the map, scanned per message, stays ~2 s.
            if let Some(newest) = newest {
                let cutoff = newest - 2_000_000_000;
                if partial.first_key_value().is_some_and(|(k, _)| *k <= cutoff) {
                    partial.retain(|k, _| *k > cutoff);
                }
            }
            if let (Some(every), Some(s)) = (until.live_every, samples.last()) {
                if last_live.elapsed() >= every {
                    last_live = Instant::now();
                    println!("{}", live_line(s, &self.arm_names));
                }
            }
            // Checked on every message too: a saturated loop never yields to the runtime, so
            // neither the deadline's timer nor the tick would ever fire.
            if done || started.elapsed() > until.wall_timeout {
                break;
            }
        }
        Run {
            joint_names: self.joint_names.clone(),
            arm_names: self.arm_names.clone(),
            arm_axes: self.arm_axes.clone(),
            samples,
            meta: self.reported.borrow().label(meta),
        }
    }
}

/// A recording of the pair's topics (`--record FILE.mcap`): every message the monitor
/// receives, as rosbag2 writes MCAP ([`smcspo_mcap`]), log time = when it arrived (system
/// time), publish time = its stamp.
pub struct Recording {
    rec: FileRecorder,
    path: PathBuf,
    /// A channel per topic the monitor subscribes to, as the offline `run.mcap` has them.
    ch: PairChannels,
    /// The first write that failed: the recording stops there, the monitor goes on.
    error: Option<String>,
}

impl Recording {
    /// Create `path` with a channel per topic the monitor subscribes to ([`PairChannels`];
    /// the command topics too: what the controller publishes is known only once it runs).
    pub fn create(path: &Path, arm_names: &[String]) -> Result<Recording, String> {
        let e = |e: smcspo_mcap::McapError| format!("--record: {e}");
        let mut rec = FileRecorder::create(path).map_err(e)?;
        let ch = PairChannels::create(&mut rec, arm_names, true).map_err(e)?;
        Ok(Recording {
            rec,
            ch,
            path: path.to_path_buf(),
            error: None,
        })
    }

    /// Messages recorded per topic.
    pub fn counts(&self) -> Vec<(String, u64)> {
        self.ch.counts()
    }

    /// Write the file's summary and close it; the messages recorded per topic, or the error
    /// that stopped the recording.
    pub fn finish(self) -> Result<Vec<(String, u64)>, String> {
        let counts = self.counts();
        let written = self.rec.finish().map_err(|e| format!("--record: {e}"));
        match (self.error, written) {
            (Some(e), _) => Err(format!(
                "--record: {} is incomplete: {e}",
                self.path.display()
            )),
            (None, Err(e)) => Err(e),
            (None, Ok(_)) => Ok(counts),
        }
    }
}

/// Record `m` on `ch`, received now (the fields of a [`Recording`], borrowed apart).
fn put<M: Recordable>(
    rec: &mut FileRecorder,
    error: &mut Option<String>,
    ch: &mut Channel<M>,
    m: &M,
) {
    if error.is_some() {
        return;
    }
    let now = SystemTime::now()
        .duration_since(SystemTime::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos() as u64);
    if let Err(e) = rec.write(ch, m, now) {
        log::error!("--record: {e}; the recording stops here (the monitor goes on)");
        *error = Some(e.to_string());
    }
}

/// What a run's labels could not be taken from (one line each, for stderr).
fn label_notes(r: &Reported, meta: &RunMeta) -> Vec<String> {
    let mut notes = Vec::new();
    match &r.controller {
        None => notes.push(format!(
            "no diagnostics from {CONTROLLER_NODE} (its 'estimator' status on /diagnostics){}: \
             the run is labelled with the defaults: mode {}, estimator {}, decoupling {}, \
             jump_rejection {}",
            r.controller_error
                .as_ref()
                .map_or(String::new(), |e| format!(" that could be read ({e})")),
            meta.mode,
            meta.estimator,
            meta.decoupling,
            meta.jump_rejection
        )),
        Some(c) => {
            if c.jump_rejection.is_none() {
                notes.push(format!(
                    "{CONTROLLER_NODE} does not report jump_rejection: the run is labelled {}",
                    meta.jump_rejection
                ));
            }
            if let Some(old) = &r.changed_from {
                notes.push(format!(
                    "{CONTROLLER_NODE} changed during the run (from {old:?} to {c:?}): the run \
                     is labelled with the last"
                ));
            }
        }
    }
    notes
}

/// Ask the simulator `sim` (fully qualified) its [`PLANT_PARAMETERS`] through its
/// `~/get_parameters` service (what `ros2 param get` does): [`plant_label`].
async fn ask_plant(node: &mut RosNode, sim: &str) -> Result<String, String> {
    use ros2_client::rcl_interfaces::{GetParametersRequest, GetParametersResponse};
    use ros2_client::{Name, ServiceMapping, ServiceTypeName};
    const WAIT: Duration = Duration::from_secs(5);
    let service = format!("{sim}/get_parameters");
    let name = Name::parse(&service).map_err(|e| format!("{service}: {e:?}"))?;
    let q = ros2_infra::qos::reliable_waiting(10, Duration::from_millis(100));
    let client = node
        .node_mut()
        .create_client::<GetParametersRequest, GetParametersResponse>(
            ServiceMapping::Enhanced,
            &name,
            &ServiceTypeName::new("rcl_interfaces", "GetParameters"),
            q.clone(),
            q,
        )
        .map_err(|e| format!("client of {service}: {e}"))?;
    let request = GetParametersRequest {
        names: PLANT_PARAMETERS.iter().map(|p| p.to_string()).collect(),
    };
    let call = async {
        client.wait_for_service(node.node()).await;
        client.async_call_service(request).await
    };
    let response = tokio::time::timeout(WAIT, call)
        .await
        .map_err(|_| format!("{service}: no answer within {} s", WAIT.as_secs()))?
        .map_err(|e| format!("{service}: {e:?}"))?;
    let values: Vec<ros2_client::ParameterValue> =
        response.values.into_iter().map(Into::into).collect();
    plant_label(&values)
}

async fn next_wrench<S>(streams: &mut [std::pin::Pin<Box<S>>]) -> Option<(usize, WrenchStamped)>
where
    S: futures::Stream<
        Item = Result<(WrenchStamped, ros2_client::MessageInfo), ros2_client::ReadError>,
    >,
{
    if streams.is_empty() {
        return futures::future::pending().await;
    }
    let futs = streams
        .iter_mut()
        .enumerate()
        .map(|(i, s)| Box::pin(async move { (i, s.next().await) }));
    let ((i, m), _, _) = futures::future::select_all(futs).await;
    match m {
        Some(Ok((w, _))) => Some((i, w)),
        _ => None,
    }
}

/// `t = 5.500 s | left: true 1.23 N, est 1.20 N | right: ...` (force norms).
pub fn live_line(s: &Sample, arms: &[String]) -> String {
    let mut line = format!("t = {:6.3} s", s.t);
    for (i, a) in arms.iter().enumerate() {
        let t = s.wrench_true.get(i).map_or(f64::NAN, |w| w.force.norm());
        let e = s.wrench_est.get(i).map_or(f64::NAN, |w| w.force.norm());
        line.push_str(&format!(" | {a}: true {t:5.2} N, est {e:5.2} N"));
    }
    line
}

/// `smcspo_monitor --help`.
pub const HELP: &str = "\
smcspo_monitor: watch the controller and the simulator over DDS, rebuild the offline record
from their topics, print a live line every 0.5 s and the metrics of each run as one JSON line.
The run's mode, estimator, decoupling and jump rejection are what /smcspo_controller reports
on /diagnostics; in observe mode, the plant controller is the simulator's parameters
(docs/recording.md).

Usage: smcspo_monitor [OPTIONS] [--ros-args ...]

Options:
  --duration S       a run ends at this simulated time, s (default 10)
  --runs N           runs to measure one after the other, each from the simulator's t = 0
                     (it starts again after ~/reset or with loop_period); 0: until SIGINT
                     (default 1)
  --noise on|off     the simulator's noise setting, recorded in the metrics (default: the
                     preset's)
  --quiet            no live line
  --out DIR          write the run's report there (run.csv, run.mcap, metrics.json, plots;
                     with --runs 1)
  --scenario NAME    the simulator's preset or a YAML path (default IV)
  --record FILE      record every topic of the pair as it arrives into FILE, an MCAP file as
                     rosbag2 writes (ros2msg schemas, CDR; log time = receive time, publish
                     time = header stamp), from start until the last run or SIGINT; opens in
                     Foxglove, PlotJuggler, `ros2 bag`; see docs/recording.md
  -h, --help         this text
";

/// `smcspo_monitor [OPTIONS] [--ros-args ...]` ([`HELP`]): watch
/// the pair, print a live line every 0.5 s, and at the end the metrics as one JSON line (the
/// offline tool's). `--runs N` records N runs one after the other (0: until SIGINT), each from
/// the simulator's t = 0 (it starts again after ~/reset or with `loop_period`) to `--duration`,
/// and prints one line of metrics per run (`{"error": ...}` for a run without samples).
/// `--noise` only records the simulator's setting in the metrics (default: the preset's).
/// `--record FILE` records every message received into an MCAP file ([`Recording`]).
pub async fn run(args: ros2_infra::args::RosArgs) -> Result<(), String> {
    let mut duration = 10.0;
    let mut runs: u64 = 1;
    let mut noise: Option<bool> = None;
    let mut quiet = false;
    let mut out: Option<std::path::PathBuf> = None;
    let mut scenario_name = String::from("IV");
    let mut record: Option<PathBuf> = None;
    let mut it = args.program_args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "--duration" => {
                duration = it
                    .next()
                    .and_then(|v| v.parse::<f64>().ok())
                    .filter(|d| d.is_finite() && *d > 0.0)
                    .ok_or("--duration: expected a positive number of seconds")?
            }
            "--runs" => {
                runs = it
                    .next()
                    .and_then(|v| v.parse::<u64>().ok())
                    .ok_or("--runs: expected a number of runs (0: until SIGINT)")?
            }
            "--noise" => {
                noise = Some(match it.next().map(String::as_str) {
                    Some("on") => true,
                    Some("off") => false,
                    _ => return Err("--noise: expected on or off (the simulator's)".into()),
                })
            }
            "--quiet" => quiet = true,
            "--scenario" => {
                scenario_name = it
                    .next()
                    .ok_or("--scenario: expected a preset name or a YAML path")?
                    .clone()
            }
            "--out" => out = Some(it.next().ok_or("--out: expected a directory")?.into()),
            "--record" => {
                record = Some(
                    it.next()
                        .ok_or("--record: expected a file (FILE.mcap)")?
                        .into(),
                )
            }
            "-h" | "--help" => {
                print!("{HELP}");
                return Ok(());
            }
            other => {
                return Err(format!(
                    "unknown argument '{other}' (expected --duration S, --runs N, --noise on|off, --quiet, --out DIR, --scenario NAME, --record FILE; --help)"
                ))
            }
        }
    }
    if runs != 1 && out.is_some() {
        return Err("--out writes one run: use it with --runs 1".into());
    }
    use smcspo_core::scenario;
    // The robot and its world as the simulator builds them (for arm axes and names).
    let preset = crate::node_common::load_preset(&scenario_name)?;
    let robot = scenario::robot_of(&preset, None, None)?;
    let model = scenario::load_model(&robot.urdf_path(), &robot.arm_specs())?;
    let sim = scenario::sim_params(&preset, &scenario::default_sim_params(), None)?;
    let noise = noise.unwrap_or(sim.noise.enabled);
    let world = smcspo_core::sim::World::new(model.clone(), sim).map_err(|e| e.to_string())?;
    let axes = smcspo_core::closed_loop::arm_axes(&world);
    let mut node = RosNode::new(
        &args,
        "smcspo_monitor",
        "/",
        ros2_infra::params::ParamDecls::new(),
        None,
    )
    .map_err(|e| e.to_string())?;
    let arms: Vec<String> = model.chains.iter().map(|c| c.name.clone()).collect();
    // Created before the subscriptions: a file that cannot be written stops us at once.
    let mut recording = record
        .as_deref()
        .map(|p| Recording::create(p, &arms))
        .transpose()?;
    let mon = Monitor::with_recording(
        &mut node,
        model.joint_names(),
        arms,
        axes,
        recording.is_some(),
    )?;
    node.start_spinner().map_err(|e| e.to_string())?;
    let until = Until {
        sim_time_s: duration,
        wall_timeout: Duration::from_secs_f64(duration * 3.0 + 30.0),
        live_every: if quiet {
            None
        } else {
            Some(Duration::from_millis(500))
        },
    };
    // One signal future for all the runs: a SIGINT between two of them is not lost.
    let shutdown = ros2_infra::shutdown::shutdown_signal();
    let mut shutdown = std::pin::pin!(shutdown);
    let mut result = Ok(());
    let mut i = 0;
    // The plant controller per simulator (fully qualified name), once asked.
    let mut plants: BTreeMap<String, String> = BTreeMap::new();
    while runs == 0 || i < runs {
        i += 1;
        // The labels are what the controller reports; these defaults if it reports nothing.
        let defaults = RunMeta::new("dds", "spo", "model", noise);
        let mut run = tokio::select! {
            r = mon.collect_recording(&until, defaults, recording.as_mut()) => r,
            _ = &mut shutdown => break,
        };
        let reported = mon.reported();
        for note in label_notes(&reported, &run.meta) {
            eprintln!("smcspo_monitor: {note}");
        }
        if run.meta.mode == "observe" {
            // Who drives is the simulator's configuration (`plant_controller`), asked once.
            let plant = match &reported.simulator {
                None => Err("no diagnostics from a simulator (its '<node>: loop' status)".into()),
                Some(sim) => match plants.get(sim) {
                    Some(p) => Ok(p.clone()),
                    None => {
                        let asked = tokio::select! {
                            r = ask_plant(&mut node, sim) => r,
                            _ = &mut shutdown => break,
                        };
                        asked
                            .inspect(|p| {
                                plants.insert(sim.clone(), p.clone());
                            })
                            .map_err(|e| format!("{sim}: {e}"))
                    }
                },
            };
            match plant {
                Ok(p) => run.meta.mode = format!("observe/{p}"),
                Err(e) => eprintln!(
                    "smcspo_monitor: the plant controller is unknown ({e}): the run is labelled mode 'observe'"
                ),
            }
        }
        let metrics = if run.samples.len() < 2 {
            Err(format!(
                "received {} complete samples: are both nodes running on this domain?",
                run.samples.len()
            ))
        } else {
            smcspo_core::metrics::compute_metrics(&run).map_err(|e| e.to_string())
        };
        let written = match (&metrics, &out) {
            (Ok(_), Some(dir)) => smcspo_offline::report::write_run_report_with(
                &run,
                dir,
                Some(&smcspo_offline::report::McapFrames::of_model(&model)),
            )
            .map(|_| ())
            .map_err(|e| e.to_string()),
            _ => Ok(()),
        };
        match metrics.and_then(|m| written.map(|()| m)) {
            Ok(m) => println!("{}", serde_json::to_string(&m).unwrap_or_default()),
            Err(e) if runs == 1 => result = Err(e),
            Err(e) => println!("{}", serde_json::json!({ "error": e })),
        }
    }
    drop(mon);
    node.shutdown();
    if let (Some(r), Some(path)) = (recording, &record) {
        let counts = r.finish()?;
        let total: u64 = counts.iter().map(|(_, c)| c).sum();
        let per_topic: serde_json::Map<String, serde_json::Value> =
            counts.into_iter().map(|(t, c)| (t, c.into())).collect();
        eprintln!(
            "smcspo_monitor: recorded {total} messages to {}: {}",
            path.display(),
            serde_json::Value::Object(per_topic)
        );
    }
    result
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::diagnostics;
    use ros2_client::ParameterValue as V;
    use ros2_infra::msgs::KeyValue;
    use smcspo_core::control::{estimator::EstimatorKind, Controller, Decoupling, Mode};
    use smcspo_core::supervise::health::{ControllerHealth, SimHealth};
    use smcspo_core::supervise::{LoopStats, Supervisor, SupervisorParams};

    /// `/diagnostics` as the controller node publishes it (its health report), configured so.
    fn controller_diagnostics(
        node: &str,
        configure: impl FnOnce(&mut smcspo_core::control::ControlParams),
    ) -> DiagnosticArray {
        let mut s = smcspo_core::scenario::setup("IV", None, None).unwrap();
        configure(&mut s.control);
        let sup = Supervisor::new(
            Controller::new(s.model.clone(), s.control).unwrap(),
            SupervisorParams::default(),
        );
        let mut health = ControllerHealth::new(node.trim_start_matches('/'), &s.model);
        diagnostics(Time::ZERO, node, &health.report(0.0, &sup))
    }

    #[test]
    fn the_labels_are_those_the_controller_reports() {
        let msg = controller_diagnostics(CONTROLLER_NODE, |c| {
            c.mode = Mode::Observe;
            c.estimator = EstimatorKind::Momentum;
            c.decoupling = Decoupling::Paper;
            c.jump_rejection.enabled = true;
        });
        let labels = controller_labels(&msg, CONTROLLER_NODE).unwrap().unwrap();
        assert_eq!(
            labels,
            ControllerLabels {
                mode: "observe".into(),
                estimator: "momentum".into(),
                decoupling: "paper".into(),
                jump_rejection: Some(true),
            }
        );
        let mut r = Reported::default();
        r.update(&msg, CONTROLLER_NODE);
        assert!(r.observing());
        let meta = r.label(RunMeta::new("dds", "spo", "model", false));
        assert_eq!(
            (
                meta.mode.as_str(),
                meta.estimator.as_str(),
                meta.decoupling.as_str(),
                meta.jump_rejection,
                meta.scenario.as_str()
            ),
            ("observe", "momentum", "paper", true, "dds")
        );
        assert!(label_notes(&r, &meta).is_empty());
        // The defaults, as a controller left to them reports.
        let msg = controller_diagnostics(CONTROLLER_NODE, |_| {});
        let l = controller_labels(&msg, CONTROLLER_NODE).unwrap().unwrap();
        assert_eq!(
            (l.mode.as_str(), l.estimator.as_str(), l.decoupling.as_str()),
            ("control", "spo", "model")
        );
        assert_eq!(l.jump_rejection, Some(false));
    }

    #[test]
    fn another_nodes_status_and_bad_values_are_not_labels() {
        // Another controller on the domain: not the one whose topics the monitor reads.
        let other = controller_diagnostics("/left/smcspo_controller", |c| c.mode = Mode::Observe);
        assert_eq!(controller_labels(&other, CONTROLLER_NODE), None);
        let mut r = Reported::default();
        r.update(&other, CONTROLLER_NODE);
        assert_eq!(r, Reported::default());
        let meta = r.label(RunMeta::new("dds", "spo", "model", false));
        assert_eq!(meta.mode, "control");
        let notes = label_notes(&r, &meta);
        assert!(
            notes.len() == 1 && notes[0].contains("no diagnostics from /smcspo_controller"),
            "{notes:?}"
        );
        assert!(notes[0].contains("mode control, estimator spo, decoupling model"));

        let edit = |key: &str, value: Option<&str>| {
            let mut m = controller_diagnostics(CONTROLLER_NODE, |_| {});
            let values = &mut m.status[1].values;
            values.retain(|kv| kv.key != key);
            if let Some(v) = value {
                values.push(KeyValue {
                    key: key.into(),
                    value: v.into(),
                });
            }
            controller_labels(&m, CONTROLLER_NODE).unwrap()
        };
        let err = edit("estimator", None).unwrap_err();
        assert_eq!(
            err,
            "status 'smcspo_controller: estimator' has no value 'estimator'"
        );
        let err = edit("mode", Some("drive")).unwrap_err();
        assert!(
            err.contains("value 'mode'") && err.contains("drive"),
            "{err}"
        );
        let err = edit("jump_rejection", Some("yes")).unwrap_err();
        assert!(err.contains("'yes' is not true or false"), "{err}");
        // An older controller, without jump_rejection: the default, and a note saying so.
        let l = edit("jump_rejection", None).unwrap();
        assert_eq!(l.jump_rejection, None);
        let r = Reported {
            controller: Some(l),
            ..Default::default()
        };
        let meta = r.label(RunMeta::new("dds", "spo", "model", false));
        assert!(!meta.jump_rejection);
        assert!(label_notes(&r, &meta)[0].contains("does not report jump_rejection"));
    }

    #[test]
    fn a_live_change_during_the_run_is_told() {
        let mut r = Reported::default();
        r.update(
            &controller_diagnostics(CONTROLLER_NODE, |_| {}),
            CONTROLLER_NODE,
        );
        r.update(
            &controller_diagnostics(CONTROLLER_NODE, |c| c.estimator = EstimatorKind::Momentum),
            CONTROLLER_NODE,
        );
        let meta = r.label(RunMeta::new("dds", "spo", "model", false));
        assert_eq!(meta.estimator, "momentum");
        assert_eq!(r.changed_from.as_ref().unwrap().estimator, "spo");
        let notes = label_notes(&r, &meta);
        assert!(notes[0].contains("changed during the run"), "{notes:?}");
    }

    #[test]
    fn the_simulator_is_found_by_its_loop_status() {
        let stats = LoopStats {
            mode: "realtime".into(),
            ..Default::default()
        };
        let report = SimHealth::default().report("sim/dual_arm_sim", 1.0, &stats, false, false);
        let msg = diagnostics(Time::ZERO, "/sim/dual_arm_sim", &report);
        assert_eq!(simulator_node(&msg), Some("/sim/dual_arm_sim"));
        let mut r = Reported::default();
        r.update(&msg, CONTROLLER_NODE);
        assert_eq!(r.simulator.as_deref(), Some("/sim/dual_arm_sim"));
        assert_eq!(r.controller, None);
        // The controller's statuses name no simulator.
        let ctl = controller_diagnostics(CONTROLLER_NODE, |_| {});
        assert_eq!(simulator_node(&ctl), None);
    }

    #[test]
    fn the_plant_controller_is_labelled_as_offline() {
        // As `smcspo scenario IV --mode observe --plant-controller ...` labels its runs
        // (crates/smcspo-core/tests/observe.rs: "observe/computed_torque 20 Hz").
        let label = |k: &str, b: f64| plant_label(&[V::String(k.into()), V::Double(b)]);
        assert_eq!(
            label("computed_torque", 20.0).unwrap(),
            "computed_torque 20 Hz"
        );
        assert_eq!(label("pd_gravity", 5.0).unwrap(), "pd_gravity 5 Hz");
        assert_eq!(label("pd_gravity", 2.5).unwrap(), "pd_gravity 2.5 Hz");
        assert_eq!(label("none", 5.0).unwrap(), "none");
        let err = label("pid", 5.0).unwrap_err();
        assert!(
            err.contains("'plant_controller'") && err.contains("pid"),
            "{err}"
        );
        let err = label("pd_gravity", f64::NAN).unwrap_err();
        assert!(err.contains("'plant_bandwidth_hz'"), "{err}");
        let err = plant_label(&[V::NotSet, V::NotSet]).unwrap_err();
        assert_eq!(err, "the simulator has no parameter 'plant_controller'");
        assert!(plant_label(&[]).is_err());
    }

    #[test]
    fn observing_a_sample_is_complete_without_a_reference() {
        let js = |n: usize| {
            JointState::new(
                Time::ZERO,
                &vec![String::new(); n],
                &[0.0; 2],
                &[0.0; 2],
                &[],
            )
        };
        let mut p = Partial::new(1);
        p.estimated = Some(js(2));
        p.measured = Some(vec![0.0; 2]);
        p.truth = Some(js(2));
        p.tau_true = Some(vec![0.0; 2]);
        p.wrench_true = vec![Some(Wrench::ZERO)];
        assert!(!p.complete(false), "controlling, the reference is awaited");
        assert!(p.complete(true));
        let s = p.into_sample(1.0, 2);
        assert!(s.q_ref.len() == 2 && s.q_ref.iter().chain(&s.qd_ref).all(|x| x.is_nan()));
    }
}
