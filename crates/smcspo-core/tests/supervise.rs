//! The supervision state machines on their own, time given explicitly: every behaviour that
//! `tests/ros2/test_faults.py` checks over DDS against rclpy, here without a transport.
//!
//! The controller's side drives a [`Supervisor`] as the controller node does (a sample mapped
//! by [`JointInput`], then `on_measurement`; `on_tick` every 10 ms of the node's clock); the
//! simulator's side drives a [`SimLoop`] with a sink that records what would be published.
//! Streams are lockstep, as rclpy's peer sends them in the DDS tests: stamps every 4 ms from
//! T0 = 1000 s, the arms held at the home pose while the reference rises (a blocked arm, so
//! that ψ̂ and the commands change from message to message).

use smcspo_core::control::Controller;
use smcspo_core::joints::{command_to_model, joint_order, JointInput, OwnedSample};
use smcspo_core::model::{self, ChainData};
use smcspo_core::params::Case;
use smcspo_core::scenario;
use smcspo_core::sim::World;

/// The paper's arm at home (params/scenarios/*.yaml).
const HOME: [f64; 3] = [
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
];

use smcspo_core::supervise::{
    Answer, SafeCommand, SimEvent, SimLoop, SimLoopParams, SimSink, Supervisor, SupervisorParams,
};

const T0: f64 = 1000.0;
const STEP: f64 = 0.004;
const TICK: f64 = 0.01;
const TIMEOUT: f64 = 0.05;
const WARMUP: f64 = 0.1;
const OTHER: &str = "other_robot_joint_1";

fn setup() -> scenario::Setup {
    scenario::setup(Case::IV.as_str(), None, None).unwrap()
}

fn supervisor(safe: SafeCommand, ramp_s: f64) -> Supervisor {
    let s = setup();
    let mut c = s.control;
    c.resume_ramp_s = ramp_s;
    Supervisor::new(
        Controller::new(s.model, c).unwrap(),
        SupervisorParams {
            state_timeout_s: TIMEOUT,
            safe_command: safe,
        },
    )
}

fn joints() -> Vec<String> {
    setup().model.joint_names()
}

/// The home pose of both arms, model order.
fn home() -> Vec<f64> {
    [HOME, HOME].concat()
}

fn gravity_at_home() -> Vec<f64> {
    let s = setup();
    let q = home();
    let mut out = Vec::new();
    for (i, c) in s.model.chains.iter().enumerate() {
        let mut d = ChainData::new(c);
        out.extend(model::gravity(c, &mut d, &q[3 * i..3 * i + 3]).iter());
    }
    out
}

/// A `joint_states` message as a peer sends it: the sample and its stamp.
#[derive(Clone, Debug, Default)]
struct Msg {
    sample: OwnedSample,
    stamp: f64,
}

impl Msg {
    fn new(names: &[String], position: &[f64], stamp: f64) -> Msg {
        Msg {
            sample: OwnedSample::new(names, position),
            stamp,
        }
    }
}

/// What the controller node does with one message: map it, supervise it, answer.
struct Node {
    sup: Supervisor,
    input: JointInput,
    q: Vec<f64>,
    qd: Vec<f64>,
    /// Every command sent, with `now`.
    sent: Vec<(f64, Vec<f64>)>,
    /// Stamps whose estimate (wrench, external torque) would be published.
    estimates: Vec<(f64, Vec<f64>)>,
    restarts: usize,
    resumes: usize,
}

impl Node {
    fn new(sup: Supervisor) -> Node {
        let names = joints();
        let n = names.len();
        Node {
            sup,
            input: JointInput::new(names),
            q: vec![0.0; n],
            qd: vec![0.0; n],
            sent: Vec::new(),
            estimates: Vec::new(),
            restarts: 0,
            resumes: 0,
        }
    }

    /// One message at `now`: `Ok(answer)` when a command goes out, `Err(reason)` when refused.
    fn message(&mut self, now: f64, m: &Msg) -> Result<Vec<f64>, String> {
        let v = m.sample.view();
        self.input
            .positions(&v, &mut self.q)
            .map_err(|e| e.to_string())?;
        let has_v = self.input.velocities(&v, &mut self.qd);
        let step = self
            .sup
            .on_measurement(now, m.stamp, &self.q, has_v.then_some(&self.qd[..]))
            .map_err(|e| e.to_string())?;
        self.restarts += step.source_restarted.is_some() as usize;
        self.resumes += step.resumed as usize;
        let e = step.answer.effort().to_vec();
        if let Answer::Cycle(out) = step.answer {
            if out.estimate_valid {
                self.estimates.push((m.stamp, out.tau_ext.clone()));
            }
        }
        self.sent.push((now, e.clone()));
        Ok(e)
    }

    /// Ticks every 10 ms from `from` to `to` (the node's clock); the safe commands sent.
    fn ticks(&mut self, from: f64, to: f64) -> Vec<(f64, Vec<f64>)> {
        let mut out = Vec::new();
        let mut now = from;
        while now <= to {
            if let Some(e) = self.sup.on_tick(now).safe_effort {
                out.push((now, e.to_vec()));
                self.sent.push((now, e.to_vec()));
            }
            now += TICK;
        }
        out
    }
}

/// The valid stream: message k at stamp T0 + k STEP, the home pose, received at `now` = k STEP
/// (plus `shift` after the silence), ticked in between.
fn valid(k: usize, names: &[String], pos: &[f64], stamp_shift: f64) -> Msg {
    Msg::new(names, pos, T0 + k as f64 * STEP + stamp_shift)
}

/// The model's joints shuffled, plus a joint of another robot (position 0.3).
fn shuffled_names() -> (Vec<String>, Vec<f64>) {
    let mut names = joints();
    names.push(OTHER.into());
    // A fixed permutation (the DDS test shuffles with a seeded RNG).
    let perm = [4, 6, 1, 3, 0, 5, 2];
    let names: Vec<String> = perm.iter().map(|&i| names[i].clone()).collect();
    let home = home();
    let all = joints();
    let pos = names
        .iter()
        .map(|n| all.iter().position(|j| j == n).map_or(0.3, |i| home[i]))
        .collect();
    (names, pos)
}

/// Every way a joint_states can be wrong (the list of test_faults.py), for a message between
/// the valid ones at `last` and `last + STEP`; `(kind, message, what the refusal must say)`.
fn malformed(names: &[String], pos: &[f64], last: f64) -> Vec<(&'static str, Msg, &'static str)> {
    let mid = last + STEP / 2.0;
    let far: Vec<f64> = pos.iter().map(|p| p + 0.3).collect();
    let at = |n: &str| names.iter().position(|x| x == n).unwrap();
    let with = |f: &dyn Fn(&mut Msg)| {
        let mut m = Msg::new(names, &far, mid);
        f(&mut m);
        m
    };
    let n = names.len();
    let missing: Vec<String> = names
        .iter()
        .filter(|x| *x != "right_joint_3")
        .cloned()
        .collect();
    let missing_pos: Vec<f64> = missing.iter().map(|x| far[at(x)]).collect();
    vec![
        (
            "NaN position",
            with(&|m| m.sample.position[at("left_joint_1")] = f64::NAN),
            "position of joint 'left_joint_1' is not finite (NaN)",
        ),
        (
            "inf position",
            with(&|m| m.sample.position[at("right_joint_3")] = f64::INFINITY),
            "position of joint 'right_joint_3' is not finite (inf)",
        ),
        (
            "-inf velocity",
            with(&|m| {
                m.sample.velocity = vec![0.0; n];
                m.sample.velocity[at("left_joint_1")] = f64::NEG_INFINITY;
            }),
            "velocity of joint 'left_joint_1' is not finite (-inf)",
        ),
        (
            "NaN effort",
            with(&|m| {
                m.sample.effort = vec![0.0; n];
                m.sample.effort[at("right_joint_3")] = f64::NAN;
            }),
            "effort of joint 'right_joint_3' is not finite (NaN)",
        ),
        (
            "short position",
            with(&|m| {
                m.sample.position.pop();
            }),
            "position has 6 values for 7 names",
        ),
        (
            "long velocity",
            with(&|m| m.sample.velocity = vec![0.0; n + 1]),
            "velocity has 8 values for 7 names",
        ),
        (
            "short effort",
            with(&|m| m.sample.effort = vec![0.0; 2]),
            "effort has 2 values for 7 names",
        ),
        (
            "missing joint",
            Msg::new(&missing, &missing_pos, mid),
            "joint 'right_joint_3' of the model is missing",
        ),
        (
            "unknown joints only",
            Msg::new(
                &[OTHER.into(), "other_robot_joint_2".into()],
                &[0.1, 0.2],
                mid,
            ),
            "of the model is missing",
        ),
        (
            "duplicate name",
            with(&|m| m.sample.names[at(OTHER)] = "left_joint_2".into()),
            "joint 'left_joint_2' appears more than once",
        ),
        (
            "empty message",
            Msg::new(&[], &[], mid),
            "empty message (no joint names)",
        ),
        (
            "old stamp",
            with(&|m| m.stamp = last - 100.0 * STEP),
            "is before the previous",
        ),
        // Answered with the last command, nothing recomputed.
        ("repeated stamp", with(&|m| m.stamp = last), ""),
    ]
}

/// test_faults.py::test_malformed_joint_states_change_nothing.
#[test]
fn malformed_joint_states_change_nothing() {
    let (names, pos) = shuffled_names();
    let n = 70;
    let mut node = Node::new(supervisor(SafeCommand::Gravity, 0.05));
    let clean: Vec<Vec<f64>> = (0..n)
        .map(|k| {
            node.message(k as f64 * STEP, &valid(k, &names, &pos, 0.0))
                .unwrap()
        })
        .collect();
    let clean_est = node.estimates.clone();
    // The first command: the model's gravity torque at the pose (reference and observer start
    // at the measurement).
    let g = gravity_at_home();
    for (a, b) in clean[0].iter().zip(&g) {
        assert!((a - b).abs() < 1e-9, "{:?} vs {g:?}", clean[0]);
    }
    // Estimates withheld for warmup_s of stamps.
    assert!(clean_est.iter().all(|(s, _)| *s >= T0 + WARMUP - 1e-9));
    assert!(clean_est.len() >= n - 26, "{}", clean_est.len());

    // The same stream after a reset, with a faulty message after every valid one from the
    // 5th on, the kinds in turn.
    node.sup.reset();
    node.estimates.clear();
    let mut mixed = Vec::new();
    let mut kinds = std::collections::BTreeSet::new();
    for k in 0..n {
        let now = 100.0 + k as f64 * STEP;
        mixed.push(node.message(now, &valid(k, &names, &pos, 0.0)).unwrap());
        if k < 5 {
            continue;
        }
        let bad = malformed(&names, &pos, T0 + k as f64 * STEP);
        let (kind, msg, needle) = &bad[(k - 5) % bad.len()];
        kinds.insert(*kind);
        match node.message(now + STEP / 2.0, msg) {
            Ok(again) => {
                assert_eq!(*kind, "repeated stamp", "{kind} was taken");
                assert_eq!(
                    &again,
                    mixed.last().unwrap(),
                    "a repeat answers the last command"
                );
            }
            Err(e) => assert!(e.contains(needle), "{kind}: {e} (wanted {needle})"),
        }
    }
    assert_eq!(kinds.len(), 13);
    assert_eq!(
        mixed, clean,
        "the answers to the valid messages, to the bit"
    );
    assert_eq!(node.estimates, clean_est, "the estimates, to the bit");
    let c = node.sup.counters();
    assert_eq!(c.repeats, 5, "{c:?}");
    // Refused by the supervisor (not by the joint mapping): the old stamps.
    assert_eq!(c.refused, 5, "{c:?}");
}

/// Stale runs: the stream with a silence of `silence` s after message `k_stop`; a live source's
/// stamps jump by the silence, a paused source's go on where they stopped.
struct StaleRun {
    answers: Vec<Vec<f64>>,
    safe: Vec<(f64, Vec<f64>)>,
    node: Node,
    /// `now` of the last message before the silence.
    t_stop: f64,
}

const N_STALE: usize = 100;
const K_STOP: usize = 60;
const SILENCE: f64 = 0.4;

fn stale_run(safe: SafeCommand, ramp_s: f64, silence: bool, live: bool) -> StaleRun {
    let names = joints();
    let pos = home();
    let mut node = Node::new(supervisor(safe, ramp_s));
    let mut answers = Vec::new();
    let mut safe_sent = Vec::new();
    let mut now = 0.0;
    let mut t_stop = 0.0;
    for k in 0..N_STALE {
        let after = silence && k > K_STOP;
        let shift = if after && live { SILENCE } else { 0.0 };
        answers.push(node.message(now, &valid(k, &names, &pos, shift)).unwrap());
        // Ticks between messages (nothing stale while the stream runs).
        assert!(node.ticks(now + 0.001, now + STEP - 0.001).is_empty());
        if silence && k == K_STOP {
            t_stop = now;
            safe_sent = node.ticks(now + TICK, now + SILENCE);
            now += SILENCE;
        }
        now += STEP;
    }
    StaleRun {
        answers,
        safe: safe_sent,
        node,
        t_stop,
    }
}

/// test_faults.py::test_stale_input_gives_the_safe_command_then_resumes[gravity], [zero]: a
/// paused source.
#[test]
fn stale_input_gives_the_safe_command_then_resumes_where_it_stopped() {
    for safe in [SafeCommand::Gravity, SafeCommand::Zero] {
        let clean = stale_run(safe, 0.05, false, false);
        let run = stale_run(safe, 0.05, true, false);
        let want = match safe {
            SafeCommand::Gravity => gravity_at_home(),
            SafeCommand::Zero => vec![0.0; 6],
        };
        // Before the silence the same commands.
        assert_eq!(run.answers[..=K_STOP], clean.answers[..=K_STOP], "{safe:?}");
        // The safe command, exactly, on every tick from state_timeout after the last message.
        let first = run.safe.first().expect("no safe command").0;
        let after = first - run.t_stop;
        assert!(
            after > TIMEOUT - 1e-9 && after <= TIMEOUT + TICK + 1e-9,
            "{after}"
        );
        assert!(run.safe.len() >= 30, "{}", run.safe.len());
        for (t, e) in &run.safe {
            for (a, b) in e.iter().zip(&want) {
                assert!((a - b).abs() < 1e-9, "{safe:?} at {t}: {e:?} vs {want:?}");
            }
        }
        // Exactly once stale during the run, once back.
        assert_eq!(run.node.sup.counters().stale_periods, 1);
        assert_eq!(run.node.resumes, 1);
        // The paused source never applied the safe command: control goes on where it stopped,
        // the commands those of the run without the silence, to the bit.
        assert_eq!(
            run.answers[K_STOP + 1..],
            clean.answers[K_STOP + 1..],
            "{safe:?}"
        );
        // The estimate: withheld from the silence until warmup_s after the first message after
        // it, then the clean run's to the bit.
        let stop = T0 + K_STOP as f64 * STEP;
        let resume = T0 + (K_STOP + 1) as f64 * STEP;
        let clean_est: std::collections::BTreeMap<u64, &Vec<f64>> = clean
            .node
            .estimates
            .iter()
            .map(|(s, e)| (s.to_bits(), e))
            .collect();
        assert!(run.node.estimates.iter().any(|(s, _)| *s <= stop));
        assert!(!run
            .node
            .estimates
            .iter()
            .any(|(s, _)| *s > stop && *s < resume + WARMUP - 1e-9));
        let after: Vec<_> = run
            .node
            .estimates
            .iter()
            .filter(|(s, _)| *s > stop)
            .collect();
        assert!(after.len() >= 5);
        for (s, e) in after {
            assert_eq!(Some(&e), clean_est.get(&s.to_bits()), "estimate at {s}");
        }
    }
}

fn max_step(cmds: &[Vec<f64>]) -> f64 {
    cmds.windows(2)
        .flat_map(|w| w[0].iter().zip(&w[1]).map(|(a, b)| (a - b).abs()))
        .fold(0.0, f64::max)
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

/// test_faults.py::test_stale_input_from_a_live_source_ramps_from_the_safe_command.
#[test]
fn stale_input_from_a_live_source_ramps_from_the_safe_command() {
    let ramp = stale_run(SafeCommand::Gravity, 0.05, true, true);
    let jump = stale_run(SafeCommand::Gravity, 0.0, true, true);
    assert_eq!(ramp.answers[..=K_STOP], jump.answers[..=K_STOP]);
    let held = gravity_at_home();
    let (r, j) = (&ramp.answers[K_STOP + 1..], &jump.answers[K_STOP + 1..]);
    let jump0 = max_diff(&j[0], &held);
    assert!(jump0 > 1.0, "without the ramp the restart jumps: {jump0}");
    // The held command, to the bit, then no step larger than an eighth of that jump.
    assert_eq!(
        r[0],
        ramp.safe.last().unwrap().1,
        "the first answer is the held command"
    );
    let step = max_step(r);
    assert!(step <= jump0 / 8.0, "{step} vs {jump0}");
    // After the ramp (0.05 s, 12 messages) the law is in command, far from the held one.
    let n_ramp = (0.05 / STEP) as usize;
    assert!(max_diff(&r[n_ramp], &held) >= jump0 / 2.0);
    assert_eq!(ramp.node.resumes, 1);
}

/// test_faults.py::test_sim_killed_and_restarted_the_controller_closes_the_loop_again: after
/// a silence the stamps start again near 0 (a new simulator); the controller starts over and
/// answers as a fresh controller would, to the bit.
#[test]
fn a_restarted_source_starts_the_controller_over() {
    let names = joints();
    let pos = home();
    let mut node = Node::new(supervisor(SafeCommand::Gravity, 0.05));
    for k in 0..50 {
        node.message(k as f64 * STEP, &valid(k, &names, &pos, 0.0))
            .unwrap();
    }
    let t = 50.0 * STEP;
    let safe = node.ticks(t, t + 0.6);
    assert!(
        safe.len() > 40 && safe.iter().all(|(_, e)| *e == safe[0].1),
        "the same safe command"
    );
    // The new source at t = 0.
    let mut fresh = Node::new(supervisor(SafeCommand::Gravity, 0.05));
    for k in 0..30 {
        let m = Msg::new(&names, &pos, k as f64 * STEP);
        let a = node.message(t + 0.7 + k as f64 * STEP, &m).unwrap();
        let b = fresh.message(k as f64 * STEP, &m).unwrap();
        assert_eq!(a, b, "message {k} of the new source");
    }
    assert_eq!(node.restarts, 1);
    assert_eq!(node.sup.counters().source_restarts, 1);
    // An older stamp while the input is fresh is refused, not a restart.
    let e = node
        .message(t + 1.0, &Msg::new(&names, &pos, 0.0))
        .unwrap_err();
    assert!(e.contains("is before the previous"), "{e}");
    assert_eq!(node.restarts, 1);
}

/// Nothing is stale before the first message, and nothing is held.
#[test]
fn nothing_is_held_before_the_first_measurement() {
    let mut node = Node::new(supervisor(SafeCommand::Gravity, 0.05));
    assert!(node.ticks(0.0, 5.0).is_empty());
    assert!(node.sup.is_stale());
}

// ---------------------------------------------------------------------------------------------
// The simulator's loop

/// What the simulator node would publish.
#[derive(Default)]
struct Sink {
    /// (time, measured positions, applied effort) of every published state.
    states: Vec<(f64, Vec<f64>, Vec<f64>)>,
    /// Time of every published truth.
    truths: Vec<f64>,
    events: Vec<String>,
}

impl SimSink for Sink {
    fn state(&mut self, w: &World) {
        self.states.push((
            w.time(),
            w.measured_positions().to_vec(),
            w.truth().applied_effort.clone(),
        ));
    }
    fn truth(&mut self, w: &World) {
        self.truths.push(w.time());
    }
    fn event(&mut self, e: SimEvent<'_>) {
        self.events.push(format!("{e:?}"));
    }
}

fn sim(lockstep: bool, loop_period_s: f64) -> SimLoop {
    let s = setup();
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.noise.enabled = false;
    SimLoop::new(
        World::new(s.model, p).unwrap(),
        SimLoopParams {
            lockstep,
            steps_per_publish: 1,
            command_timeout_s: 0.1,
            loop_period_s,
        },
    )
}

/// test_faults.py::test_controller_killed_the_sim_falls_to_zero_effort_then_resumes (the
/// simulator's side): commands stop; the last one is held for command_timeout, then exactly
/// zero, once, with an event; the next command is applied at once.
#[test]
fn no_command_for_the_timeout_gives_zero_effort_then_resumes() {
    let mut s = sim(false, 0.0);
    let mut out = Sink::default();
    let period = 0.001;
    s.start(0.0, &mut out);
    let c = vec![1.5, 1.2, 0.25, 1.5, 1.2, 0.25];
    let mut now = 0.0;
    for _ in 0..300 {
        now += period;
        s.on_tick(now, &mut out);
        s.on_command(now + 1e-4, &c, &mut out).unwrap();
    }
    let last_cmd = now + 1e-4;
    let n_before = out.states.len();
    while now < last_cmd + 0.3 {
        now += period;
        s.on_tick(now, &mut out);
    }
    let applied: Vec<&Vec<f64>> = out.states[n_before..].iter().map(|(_, _, e)| e).collect();
    let first_zero = applied
        .iter()
        .position(|e| e.iter().all(|x| *x == 0.0))
        .unwrap();
    // Held exactly while within the timeout (by the loop's clock), zero after.
    assert!(applied[..first_zero].iter().all(|e| **e == c));
    assert!(applied[first_zero..]
        .iter()
        .all(|e| e.iter().all(|x| *x == 0.0)));
    let t_zero = last_cmd + (first_zero as f64 + 1.0) * period;
    assert!(
        t_zero - last_cmd > 0.1 && t_zero - last_cmd <= 0.1 + 2.0 * period,
        "{t_zero}"
    );
    assert_eq!(
        out.events
            .iter()
            .filter(|e| e.contains("ZeroEffort"))
            .count(),
        1
    );
    // The arms fall, finite.
    let (_, q_end, _) = out.states.last().unwrap();
    assert!(q_end.iter().all(|x| x.is_finite()));
    // A new controller: applied at once.
    let w = vec![0.5, 0.4, 0.3, -0.5, -0.4, -0.3];
    s.on_command(now, &w, &mut out).unwrap();
    s.on_tick(now + period, &mut out);
    assert_eq!(out.states.last().unwrap().2, w);
    assert_eq!(out.events.last().unwrap(), "CommandsBack");
}

/// test_faults.py::test_sim_refuses_bad_effort_commands_holds_the_last_then_zero: a bad command
/// is refused whole (by the mapping or the world); the last valid one is held for the timeout
/// after it came, then zero; the next valid one applies.
#[test]
fn bad_commands_are_refused_and_the_last_held_then_zero() {
    let mut s = sim(false, 0.0);
    let mut out = Sink::default();
    let names = joints();
    let order = joint_order(&names, &names).unwrap();
    let mut cmd = vec![0.0; 6];
    let v = vec![0.5, 0.4, 0.3, -0.5, -0.4, -0.3];
    s.start(0.0, &mut out);
    let mut now = 0.0;
    let period = 0.001;
    // before any command: the initial state held and announced, time does not move
    for _ in 0..20 {
        now += period;
        s.on_tick(now, &mut out);
    }
    assert!(out
        .states
        .iter()
        .all(|(t, _, e)| *t == 0.0 && e.iter().all(|x| *x == 0.0)));
    command_to_model(&v, &order, &names, &mut cmd).unwrap();
    s.on_command(now, &cmd, &mut out).unwrap();
    let t_v = now;
    let bad: [&[f64]; 4] = [
        &[2.0; 5],
        &[2.0, f64::NAN, 2.0, 2.0, 2.0, 2.0],
        &[2.0; 7],
        &[2.0, 2.0, 2.0, 2.0, f64::INFINITY, 2.0],
    ];
    for k in 0..200 {
        now += period;
        s.on_tick(now, &mut out);
        let b = bad[k % bad.len()];
        let e = command_to_model(b, &order, &names, &mut cmd).unwrap_err();
        assert!(matches!(k % 4, 0 | 2) == e.to_string().contains("values, expected 6"));
        // the world refuses them too, as a second line
        assert!(s.on_command(now, b, &mut out).is_err());
    }
    assert_eq!(cmd, v, "a refused command never applies in part");
    let applied: Vec<(f64, &Vec<f64>)> = out.states.iter().map(|(t, _, e)| (*t, e)).collect();
    let runs: Vec<&Vec<f64>> = applied
        .iter()
        .enumerate()
        .filter(|(i, (_, e))| *i == 0 || *e != applied[i - 1].1)
        .map(|(_, (_, e))| *e)
        .collect();
    assert_eq!(runs, [&vec![0.0; 6], &v, &vec![0.0; 6]]);
    let zero_from = out
        .states
        .iter()
        .rposition(|(_, _, e)| *e == v)
        .map(|i| out.states[i + 1].0)
        .unwrap();
    // the world's time advanced 1 ms per tick from the first command
    assert!(
        (zero_from - (0.1 + 0.001)).abs() < 2.5e-3,
        "zero from sim t = {zero_from} (cmd at {t_v})"
    );
}

/// Missed cycles: a state whose command has not come by the next tick is counted; round trips
/// are measured from the publish to the command.
#[test]
fn missed_cycles_and_round_trips_are_counted() {
    let mut s = sim(false, 0.0);
    let mut out = Sink::default();
    s.start(0.0, &mut out);
    let c = vec![0.0; 6];
    let mut now = 0.0;
    for k in 0..100 {
        now += 0.001;
        s.on_tick(now, &mut out);
        if k % 10 != 9 {
            s.on_command(now + 2e-4, &c, &mut out).unwrap();
        }
    }
    let st = s.stats(now);
    // the first tick announced the initial state (no controller yet): not a cycle
    assert_eq!(st.cycles, 99);
    assert_eq!(st.commands, 90);
    // the states of k = 9, 19, ... 89 went unanswered before the next tick (99 is the last)
    assert_eq!(st.missed_cycles, 9);
    // 200 µs, in the 1 µs bin below or at it (the sum of the two clocks rounds)
    assert!(
        (199.0..=201.0).contains(&st.round_trip_p50_us),
        "{}",
        st.round_trip_p50_us
    );
}

/// `loop_period`: at that simulated time the world starts again at t = 0 and waits for the
/// controller as at start.
#[test]
fn loop_period_starts_the_world_again() {
    let mut s = sim(false, 0.05);
    let mut out = Sink::default();
    s.start(0.0, &mut out);
    let c = vec![0.0; 6];
    let mut now = 0.0;
    for _ in 0..80 {
        now += 0.001;
        s.on_tick(now, &mut out);
        s.on_command(now, &c, &mut out).unwrap();
    }
    assert_eq!(
        out.events
            .iter()
            .filter(|e| e.starts_with("LoopRestart"))
            .count(),
        1
    );
    let times: Vec<f64> = out.states.iter().map(|(t, _, _)| *t).collect();
    let back = times.windows(2).position(|w| w[1] < w[0]).unwrap();
    assert!(
        (times[back] - 0.05).abs() < 1.5e-3 && times[back + 1] == 0.0,
        "{times:?}"
    );
    assert_eq!(s.stats(now).scenario_loops, 1);
}

/// Lockstep: one step and one state per command; a tick only re-announces the state after a
/// second of silence; the truth of a state goes out once its command is in.
#[test]
fn lockstep_steps_once_per_command() {
    let mut s = sim(true, 0.0);
    let mut out = Sink::default();
    s.start(0.0, &mut out);
    assert_eq!(out.states.len(), 1);
    let c = vec![0.0; 6];
    for k in 0..10 {
        s.on_tick(0.01 * k as f64, &mut out);
        s.on_command(0.01 * k as f64, &c, &mut out).unwrap();
    }
    assert_eq!(out.states.len(), 11);
    assert!((s.world().time() - 0.010).abs() < 1e-12);
    // truths: the initial one, then one per answered state
    assert_eq!(out.truths.len(), 10);
    s.on_tick(0.5, &mut out);
    assert_eq!(out.states.len(), 11, "no re-announce within a second");
    s.on_tick(1.2, &mut out);
    assert_eq!(
        out.states.len(),
        12,
        "re-announced after a second of silence"
    );
    assert_eq!(out.states[11].0, out.states[10].0, "the same state");
    // reset: back to t = 0, announced with its truth
    s.reset(1.3, &mut out);
    assert_eq!(out.states.last().unwrap().0, 0.0);
    assert_eq!(out.events.last().unwrap(), "Reset");
}
