//! Contact and collision detection (crate::detect) in the closed loop of the paper's cases,
//! offline: the collision of case III raised on both arms, no false detection over long runs of
//! case I's free motion with the paper's noise (several seeds), the reactions, and the
//! refusals of bad parameters. `docs/detection.md` has the figures; the trade-off table comes
//! from `cargo test --release -p smcspo-core --test detection -- --ignored --nocapture`.

use smcspo_core::closed_loop::{build, LoopOptions};
use smcspo_core::control::{estimator::EstimatorKind, Mode};
use smcspo_core::detect::{
    Detection, DetectionParams, EventKind, JointThresholds, Level, LevelParams, Reaction,
};
use smcspo_core::params::{section_among, section_from_str, ParamError};
use smcspo_core::scenario;
use smcspo_core::sim::World;
use smcspo_core::supervise::{
    Answer, SimEvent, SimLoop, SimLoopParams, SimSink, Supervisor, SupervisorParams,
};

const SPO: EstimatorKind = EstimatorKind::Spo;
const MOMENTUM: EstimatorKind = EstimatorKind::Momentum;

/// The measured state the simulator's loop hands over.
struct Meas {
    t: f64,
    q: Vec<f64>,
    qd: Vec<f64>,
    error: Option<String>,
}

impl SimSink for Meas {
    fn state(&mut self, world: &World) {
        self.t = world.time();
        self.q.copy_from_slice(world.measured_positions());
        self.qd.copy_from_slice(world.velocities());
    }
    fn truth(&mut self, _world: &World) {}
    fn event(&mut self, event: SimEvent<'_>) {
        if let SimEvent::Stopped(e) = event {
            self.error = Some(e.to_string());
        }
    }
}

/// What a run gives, per arm: the true contact's start, the raise times of each level, and
/// per joint the estimate where no force acts (its peak and its longest stretch above each
/// level of `grid`), and the first time the estimate exceeds each level of `grid` after the
/// contact starts.
#[derive(Debug, Default)]
struct Outcome {
    contact_start: Vec<Option<f64>>,
    /// `[arm][level]`: stamps of the raises.
    raised: Vec<[Vec<f64>; 2]>,
    released: Vec<[Vec<f64>; 2]>,
    /// Per joint: peak |τ̂| while no force acts (after the warm-up).
    free_peak: Vec<f64>,
    /// `[joint][grid]`: longest continuous time above the level while no force acts (s).
    free_longest: Vec<Vec<f64>>,
    /// `[joint][grid]`: first time after the arm's contact start that |τ̂| exceeds the level.
    first_above: Vec<Vec<Option<f64>>>,
    /// Max over the run of |q_true − hold| after a hold latched, and efforts seen while latched.
    hold_drift: f64,
    max_effort_latched: f64,
    latched_at: Option<f64>,
}

const GRID: [f64; 10] = [0.02, 0.03, 0.05, 0.075, 0.1, 0.15, 0.2, 0.25, 0.3, 0.5];

struct RunSpec<'a> {
    case: &'a str,
    estimator: EstimatorKind,
    noise: bool,
    seed: u64,
    duration_s: Option<f64>,
    params: DetectionParams,
}

/// The closed loop of `closed_loop::run` (the simulator in lockstep, the supervised
/// controller, 1 kHz) with detection and its reaction between the controller and the plant, as
/// the controller node runs them.
fn run(spec: &RunSpec) -> Outcome {
    let mut setup = scenario::setup(spec.case, None, None).unwrap();
    setup.sim.noise.seed = spec.seed;
    let opts = LoopOptions {
        estimator: Some(spec.estimator),
        noise: Some(spec.noise),
        duration_s: spec.duration_s,
        ..Default::default()
    };
    let (world, ctl) = build(&setup, &opts).unwrap();
    let model = setup.model.clone();
    let n = world.positions().len();
    let n_arms = model.chains.len();
    let steps = ((1e-3 / world.dt()).round() as u64).max(1);
    let cycles = (spec.duration_s.unwrap_or(setup.scenario.duration_s) / 1e-3).round() as usize;
    let mut sim = SimLoop::new(
        world,
        SimLoopParams {
            lockstep: true,
            steps_per_publish: steps,
            ..Default::default()
        },
    );
    let mut det = Detection::new(&model, &spec.params, Mode::Control).unwrap();
    let mut sup = Supervisor::new(ctl, SupervisorParams::default());
    let mut m = Meas {
        t: 0.0,
        q: vec![0.0; n],
        qd: vec![0.0; n],
        error: None,
    };
    let mut o = Outcome {
        contact_start: vec![None; n_arms],
        raised: (0..n_arms).map(|_| Default::default()).collect(),
        released: (0..n_arms).map(|_| Default::default()).collect(),
        free_peak: vec![0.0; n],
        free_longest: vec![vec![0.0; GRID.len()]; n],
        first_above: vec![vec![None; GRID.len()]; n],
        ..Default::default()
    };
    let mut above_since = vec![vec![None::<f64>; GRID.len()]; n];
    let mut effort = vec![0.0; n];
    let mut hold_q: Option<Vec<f64>> = None;
    sim.start(0.0, &mut m);
    for _ in 0..=cycles {
        let step = sup.on_measurement(m.t, m.t, &m.q, Some(&m.qd)).unwrap();
        let Answer::Cycle(out) = step.answer else {
            panic!("repeated state at {}", m.t);
        };
        let truth = sim.world().truth();
        let force_acts = truth
            .arms
            .iter()
            .any(|a| a.contact_active || a.external_active);
        for (a, at) in truth.arms.iter().enumerate() {
            if at.contact_active && o.contact_start[a].is_none() {
                o.contact_start[a] = Some(out.t);
            }
        }
        if out.estimate_valid {
            for j in 0..n {
                let x = out.tau_ext[j].abs();
                let arm = model.chains.iter().scan(0, |s, c| {
                    *s += c.nv();
                    Some(*s)
                });
                let a = arm.take_while(|&end| end <= j).count();
                for (g, &lvl) in GRID.iter().enumerate() {
                    if !force_acts {
                        if x > lvl {
                            let s = *above_since[j][g].get_or_insert(out.t);
                            o.free_longest[j][g] = o.free_longest[j][g].max(out.t - s + 1e-3);
                        } else {
                            above_since[j][g] = None;
                        }
                    }
                    if o.contact_start[a].is_some() && o.first_above[j][g].is_none() && x > lvl {
                        o.first_above[j][g] = Some(out.t - o.contact_start[a].unwrap());
                    }
                }
                if !force_acts {
                    o.free_peak[j] = o.free_peak[j].max(x);
                }
            }
        }
        for e in det.update(out) {
            let v = match e.kind {
                EventKind::Raised => &mut o.raised[e.arm][e.level as usize],
                EventKind::Released => &mut o.released[e.arm][e.level as usize],
            };
            v.push(e.t);
        }
        effort.copy_from_slice(det.effort(&out.effort));
        if let Some(l) = det.latched() {
            o.latched_at.get_or_insert(l.t);
            let peak = effort.iter().fold(0.0f64, |a, x| a.max(x.abs()));
            o.max_effort_latched = o.max_effort_latched.max(peak);
            if l.reaction == Reaction::Hold {
                let h = hold_q.get_or_insert_with(|| out.q_hat.clone());
                // From 0.3 s after the latch: the arm has come to rest at the hold.
                if m.t > l.t + 0.3 {
                    let d = sim
                        .world()
                        .positions()
                        .iter()
                        .zip(h.iter())
                        .fold(0.0f64, |a, (q, h)| a.max((q - h).abs()));
                    o.hold_drift = o.hold_drift.max(d);
                }
            }
        }
        det.apply(sup.controller_mut()).unwrap();
        sim.on_command(m.t, &effort, &mut m).unwrap();
        assert!(m.error.is_none(), "{:?}", m.error);
    }
    o
}

fn spec(case: &str, estimator: EstimatorKind, noise: bool) -> RunSpec<'_> {
    RunSpec {
        case,
        estimator,
        noise,
        seed: 0,
        duration_s: None,
        params: DetectionParams::default(),
    }
}

/// The shipped thresholds raise the collision of case III on both arms, once, with noise and
/// without, both estimators, and release it after the contact ends; the delay from the true
/// contact's start is what docs/detection.md reports (printed here).
#[test]
fn case_iii_collision_is_raised_on_both_arms() {
    for est in [SPO, MOMENTUM] {
        for noise in [false, true] {
            let o = run(&spec("III", est, noise));
            for a in 0..2 {
                let start = o.contact_start[a].expect("case III has contact on both arms");
                let col = &o.raised[a][Level::Collision as usize];
                let con = &o.raised[a][Level::Contact as usize];
                assert_eq!(
                    col.len(),
                    1,
                    "{est:?} noise {noise} arm {a}: collision raises {col:?}"
                );
                assert!(
                    con.len() == 1,
                    "{est:?} noise {noise} arm {a}: contact raises {con:?}"
                );
                let delay = col[0] - start;
                let contact_delay = con[0] - start;
                eprintln!(
                    "III {est:?} noise {noise} arm {a}: contact from {start:.3} s, contact raised +{contact_delay:.3} s, collision +{delay:.3} s, released at {:?}",
                    o.released[a]
                );
                assert!(delay > 0.0, "raised before the contact: {delay}");
                // The shipped thresholds: the contact force of case III rises slowly (docs):
                // the estimate reaches them 0.35-0.55 s after the first touch.
                assert!(
                    delay <= DELAY_BOUND_S,
                    "{est:?} noise {noise} arm {a}: {delay} s"
                );
                assert!(contact_delay <= delay);
                // Released after the return home (the contact ends before 10 s).
                let rel = &o.released[a][Level::Collision as usize];
                assert_eq!(rel.len(), 1, "{rel:?}");
                assert!(rel[0] > 9.0 && rel[0] < 11.0, "{rel:?}");
            }
        }
    }
}

/// The delay bound the shipped thresholds are held to (s, from the true contact's start).
const DELAY_BOUND_S: f64 = 0.6;

/// Free motion (case I) with the paper's noise, 10 minutes of simulated time per seed (the
/// scenario's 12 s motion, then the arms held at its end), both estimators: no level raised.
#[test]
fn free_motion_with_noise_raises_nothing_in_ten_minutes() {
    for est in [SPO, MOMENTUM] {
        for seed in [0, 1, 2] {
            let mut s = spec("I", est, true);
            s.seed = seed;
            s.duration_s = Some(600.0);
            let o = run(&s);
            eprintln!("I {est:?} seed {seed}: free peaks {:.3?}", o.free_peak);
            for a in 0..2 {
                for l in Level::ALL {
                    assert!(
                        o.raised[a][l as usize].is_empty(),
                        "{est:?} seed {seed} arm {a} {l}: raised at {:?}",
                        o.raised[a][l as usize]
                    );
                }
            }
        }
    }
}

/// The reactions in the loop: `hold` stops the arms where the collision found them (they stay
/// there, within the tracking error, though the reference goes on); `zero_effort` sends zero
/// on every joint from the detecting cycle on, and the estimate stays valid enough that the
/// collision is still the one raised (the observers are told the torque applied).
#[test]
fn reactions_hold_and_zero_effort_latch() {
    let mut s = spec("III", SPO, false);
    s.params.reaction = Reaction::Hold;
    let o = run(&s);
    let t = o.latched_at.expect("hold latched");
    assert!(t > 5.4 && t < 6.5, "{t}");
    // The reference pressed on and returned home at 9 s: held, the joints did not follow it.
    assert!(
        o.hold_drift < 0.01,
        "drift from the hold {} rad",
        o.hold_drift
    );

    let mut s = spec("III", SPO, false);
    s.params.reaction = Reaction::ZeroEffort;
    let o = run(&s);
    assert!(o.latched_at.is_some());
    assert_eq!(o.max_effort_latched, 0.0);
}

/// Without a reaction nothing is latched; in observe mode none is possible.
#[test]
fn no_reaction_no_latch_and_observe_mode_never_latches() {
    let o = run(&spec("III", SPO, false));
    assert!(o.latched_at.is_none());
    let setup = scenario::setup("III", None, None).unwrap();
    let p = DetectionParams {
        reaction: Reaction::Hold,
        ..Default::default()
    };
    let d = Detection::new(&setup.model, &p, Mode::Observe).unwrap();
    assert_eq!(d.latched(), None);
}

// --- the parameters -----------------------------------------------------------------------

fn parse(text: &str) -> Result<DetectionParams, ParamError> {
    section_from_str("test.yaml", text, "detection")
}

#[test]
fn shipped_yaml_is_the_defaults() {
    let path = smcspo_core::data::source_dir().join("params/control.yaml");
    let text = std::fs::read_to_string(&path).unwrap();
    let p: DetectionParams =
        section_among("control.yaml", &text, "detection", &["control"]).unwrap();
    assert_eq!(p, DetectionParams::default());
    let setup = scenario::setup("III", None, None).unwrap();
    p.validate(&setup.model).unwrap();
}

#[test]
fn bad_values_are_refused_naming_the_key() {
    for (text, needle) in [
        (
            "detection: {collision: {joint_torque: [0.5, 0.3, -0.1]}}",
            "detection.collision.joint_torque[2]: must be positive, got -0.1",
        ),
        (
            "detection: {contact: {joint_torque: 0}}",
            "detection.contact.joint_torque: must be positive, got 0",
        ),
        (
            "detection: {contact: {joint_torque: []}}",
            "detection.contact.joint_torque: is an empty list",
        ),
        (
            "detection: {contact: {joint_torque: {left_joint_1: .nan}}}",
            "detection.contact.joint_torque.left_joint_1: must be positive",
        ),
        (
            "detection: {collision: {wrench: {fz: -1.0}}}",
            "detection.collision.wrench.fz: must be non-negative, got -1",
        ),
        (
            "detection: {collision: {release_ratio: 0}}",
            "detection.collision.release_ratio: must be in (0, 1], got 0",
        ),
        (
            "detection: {collision: {release_ratio: 1.5}}",
            "detection.collision.release_ratio: must be in (0, 1], got 1.5",
        ),
        (
            "detection: {contact: {raise_s: -0.01}}",
            "detection.contact.raise_s: must be in [0, 10], got -0.01",
        ),
        (
            "detection: {contact: {release_s: -1}}",
            "detection.contact.release_s: must be in [0, 10], got -1",
        ),
        ("detection: {reaction: brake}", "unknown variant `brake`"),
        (
            "detection: {collision: {wrench: {fw: 1.0}}}",
            "unknown field `fw`",
        ),
        ("detection: {colision: {}}", "unknown field `colision`"),
    ] {
        let e = parse(text).unwrap_err().to_string();
        assert!(e.contains(needle), "{text}: {e}");
    }
}

#[test]
fn thresholds_are_checked_against_the_model() {
    let model = scenario::setup("III", None, None).unwrap().model;
    let with = |jt: JointThresholds| DetectionParams {
        collision: LevelParams {
            joint_torque: Some(jt),
            ..Default::default()
        },
        ..Default::default()
    };
    let e = Detection::new(
        &model,
        &with(JointThresholds::ByName(
            [("left_joint_9".to_string(), 1.0)].into(),
        )),
        Mode::Control,
    )
    .err()
    .unwrap()
    .to_string();
    assert_eq!(
        e,
        "detection.collision.joint_torque.left_joint_9: is not a joint of the model"
    );
    let e = Detection::new(
        &model,
        &with(JointThresholds::List(vec![1.0, 2.0])),
        Mode::Control,
    )
    .err()
    .unwrap()
    .to_string();
    assert!(
        e.starts_with("detection.collision.joint_torque: expected a scalar, 6 values"),
        "{e}"
    );
    // Six values (every joint) and three (one arm's, for every arm) are both accepted.
    for v in [vec![1.0; 6], vec![1.0, 2.0, 3.0]] {
        Detection::new(&model, &with(JointThresholds::List(v)), Mode::Control).unwrap();
    }
    Detection::new(
        &model,
        &with(JointThresholds::ByName(
            [("right_joint_2".to_string(), 1.0)].into(),
        )),
        Mode::Control,
    )
    .unwrap();
}

// --- the trade-off (a measurement, not a check) --------------------------------------------

/// The distributions the thresholds were chosen from: per joint, case I with noise (10 min,
/// three seeds): the peak of |τ̂| and its longest stretch above each level; case III: the first
/// time |τ̂| exceeds each level after the contact's start.
#[test]
#[ignore]
fn trade_off_table() {
    for est in [SPO, MOMENTUM] {
        let mut longest = vec![vec![0.0f64; GRID.len()]; 6];
        let mut peak = vec![0.0f64; 6];
        for seed in [0, 1, 2] {
            let mut s = spec("I", est, true);
            s.seed = seed;
            s.duration_s = Some(600.0);
            let o = run(&s);
            for j in 0..6 {
                peak[j] = peak[j].max(o.free_peak[j]);
                for g in 0..GRID.len() {
                    longest[j][g] = longest[j][g].max(o.free_longest[j][g]);
                }
            }
        }
        println!("{est:?} case I, noise, 3 x 600 s: peak |τ̂| per joint {peak:.3?}");
        for j in 0..6 {
            println!("  joint {j}: longest above {GRID:?}: {:.3?}", longest[j]);
        }
        for noise in [false, true] {
            let o = run(&spec("III", est, noise));
            println!(
                "{est:?} case III noise {noise}: contact start {:?}",
                o.contact_start
            );
            for j in 0..6 {
                println!(
                    "  joint {j}: first above {GRID:?} after the start: {:.3?}",
                    o.first_above[j]
                );
            }
        }
    }
}
