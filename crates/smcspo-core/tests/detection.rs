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
    /// Per arm: when the true external torque on one of its joints first exceeds the shipped
    /// collision threshold.
    true_collision: Vec<Option<f64>>,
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
    /// `control.jump_rejection.enabled` (docs/noise.md).
    jump: bool,
    /// `control.design.lambda_d`, if not the file's.
    lambda_d: Option<f64>,
}

/// The closed loop of `closed_loop::run` (the simulator in lockstep, the supervised
/// controller, 1 kHz) with detection and its reaction between the controller and the plant, as
/// the controller node runs them.
fn run(spec: &RunSpec) -> Outcome {
    let mut setup = scenario::setup(spec.case, None, None).unwrap();
    setup.sim.noise.seed = spec.seed;
    setup.control.jump_rejection.enabled = spec.jump;
    if let Some(l) = spec.lambda_d {
        setup.control.design.lambda_d = l;
    }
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
        true_collision: vec![None; n_arms],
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
        let mut first = 0;
        for (a, (at, chain)) in truth.arms.iter().zip(&model.chains).enumerate() {
            if at.contact_active && o.contact_start[a].is_none() {
                o.contact_start[a] = Some(out.t);
            }
            let tau = &truth.external_torque[first..first + chain.nv()];
            if o.true_collision[a].is_none() && tau.iter().any(|x| x.abs() > COLLISION_TORQUE) {
                o.true_collision[a] = Some(out.t);
            }
            first += chain.nv();
        }
        if out.estimate_valid {
            for (j, tau) in out.tau_ext.iter().enumerate().take(n) {
                let x = tau.abs();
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
        jump: false,
        lambda_d: None,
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
                let true_col = o.true_collision[a].expect("case III's torque passes 0.1 N m");
                eprintln!(
                    "III {est:?} noise {noise} arm {a}: contact from {start:.3} s, contact raised +{contact_delay:.3} s, collision +{delay:.3} s; the true torque passes {COLLISION_TORQUE} N m at +{:.3} s, the collision is raised {:.3} s after; released at {:?}",
                    true_col - start,
                    col[0] - true_col,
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

/// How far a collision has moved the joints `after_s` after its first touch: the true positions
/// of `case` against the same run without its contact (no noise), the largest difference over
/// the joints (rad), and the true joint-1 torque then; also the first touch's stamp.
fn trace_of_contact(case: &str, after_s: f64) -> (f64, f64, f64) {
    let setup = scenario::setup(case, None, None).unwrap();
    let opts = LoopOptions {
        noise: Some(false),
        ..Default::default()
    };
    let with = smcspo_core::closed_loop::run(&setup, &opts).unwrap();
    let mut free = setup.clone();
    free.sim.contact.enabled = false;
    let without = smcspo_core::closed_loop::run(&free, &opts).unwrap();
    let i0 = with
        .samples
        .iter()
        .position(|s| s.tau_ext_true.iter().any(|x| *x != 0.0))
        .expect("a contact");
    let t0 = with.samples[i0].t;
    let (a, b) = with
        .samples
        .iter()
        .zip(&without.samples)
        .find(|(a, _)| a.t >= t0 + after_s - 1e-9)
        .unwrap();
    assert_eq!(a.t, b.t);
    let dq = a
        .q_true
        .iter()
        .zip(&b.q_true)
        .fold(0.0f64, |m, (x, y)| m.max((x - y).abs()));
    (t0, dq, a.tau_ext_true[0])
}

/// Why case III cannot be detected within 20 ms of its first touch: by then the contact has
/// moved no joint by as much as one count of a 17-bit encoder (2π/2¹⁷ = 48 µrad), a hundredth
/// of the paper's noise amplitude (±1.4 mrad). No estimator of any kind can tell it from the
/// noise before the joints have moved. Printed with `paper_III` and the `impact` preset for
/// comparison (docs/detection.md).
#[test]
fn case_iii_leaves_no_trace_in_the_encoders_for_20_ms() {
    let count_17_bit = std::f64::consts::TAU / 131_072.0;
    let noise = scenario::setup("III", None, None)
        .unwrap()
        .sim
        .noise
        .amplitude_rad;
    for case in ["III", "paper_III", "impact"] {
        for after in [0.01, 0.02, 0.04] {
            let (t0, dq, tau) = trace_of_contact(case, after);
            eprintln!(
                "{case}: first touch at {t0:.3} s; {:.0} ms later the joints are {dq:.2e} rad from where they would be without the contact ({:.2} counts of a 17-bit encoder, {:.4} of the paper's noise amplitude); true joint-1 torque {tau:.4} N m",
                after * 1e3,
                dq / count_17_bit,
                dq / noise
            );
            if case == "III" && after == 0.02 {
                assert!(dq < count_17_bit && dq < noise / 100.0, "{dq}");
            }
        }
    }
}

/// A hard hit (the `impact` preset: case III's arms and pads meeting at 0.21 rad/s, 40 times
/// case III's speed, on a contact 20 times stiffer): the shipped collision level raises it on
/// both arms, once, with noise and without, both estimators, 0.10–0.12 s after the first
/// touch: the estimate's rise to 0.1 N·m (about 40 ms) plus `raise_s` (60 ms). Printed for
/// docs/detection.md.
#[test]
fn an_impact_is_raised_on_both_arms_within_0_15_s() {
    for est in [SPO, MOMENTUM] {
        for noise in [false, true] {
            let o = run(&spec("impact", est, noise));
            for a in 0..2 {
                let start = o.contact_start[a].expect("the pads meet");
                let col = &o.raised[a][Level::Collision as usize];
                assert_eq!(col.len(), 1, "{est:?} noise {noise} arm {a}: {col:?}");
                let delay = col[0] - start;
                let true_col = o.true_collision[a].expect("the torque passes 0.1 N m");
                eprintln!(
                    "impact {est:?} noise {noise} arm {a}: first touch {start:.3} s, collision raised +{delay:.3} s; the true torque passes {COLLISION_TORQUE} N m at +{:.3} s; contact raised {:?}",
                    true_col - start,
                    o.raised[a][Level::Contact as usize].first().map(|t| t - start)
                );
                assert!(delay > 0.0 && delay <= 0.15, "{delay}");
            }
        }
    }
    // With jump rejection the noise stays above 0.1 N·m for at most 4 ms (docs/detection.md),
    // so the collision level can raise after 6 ms (1.5×) instead of 60.
    let mut s = spec("impact", SPO, true);
    s.jump = true;
    s.params.collision.raise_s = 0.006;
    let o = run(&s);
    for a in 0..2 {
        let start = o.contact_start[a].unwrap();
        let col = &o.raised[a][Level::Collision as usize];
        assert_eq!(col.len(), 1, "jump rejection, arm {a}: {col:?}");
        let delay = col[0] - start;
        eprintln!("impact, jump rejection, collision raise_s 6 ms, arm {a}: raised +{delay:.3} s");
        assert!(delay > 0.0 && delay <= 0.06, "{delay}");
    }
}

/// The shipped collision threshold on every joint (N·m; `shipped_yaml_is_the_defaults`).
const COLLISION_TORQUE: f64 = 0.1;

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
    let t = o.latched_at.expect("zero effort latched");
    assert_eq!(o.max_effort_latched, 0.0);
    // Unpowered, the arms fall away from each other and the contact ends; the observers know
    // the torque is zero, so the estimate follows and the collision is released (were they fed
    // the law's command, the missing gravity torque would read as a collision that stays).
    eprintln!(
        "zero effort from {t}: collision released at {:?}",
        o.released
    );
    for a in 0..2 {
        let rel = &o.released[a][Level::Collision as usize];
        assert!(
            rel.first().is_some_and(|r| *r > t && *r < t + 1.0),
            "arm {a}: {rel:?}"
        );
    }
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
    assert_eq!(
        p.collision.joint_torque,
        Some(smcspo_core::detect::JointThresholds::Scalar(
            COLLISION_TORQUE
        ))
    );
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

/// Case I with the paper's noise, 3 seeds x 600 s: per joint the peak |τ̂| and its longest
/// stretch above each level of [`GRID`], printed under `label`.
fn print_noise_stretches(label: &str, est: EstimatorKind, jump: bool, lambda_d: Option<f64>) {
    let mut longest = vec![vec![0.0f64; GRID.len()]; 6];
    let mut peak = vec![0.0f64; 6];
    for seed in [0, 1, 2] {
        let mut s = spec("I", est, true);
        s.seed = seed;
        s.jump = jump;
        s.lambda_d = lambda_d;
        s.duration_s = Some(600.0);
        let o = run(&s);
        for (j, (pk, lg)) in peak.iter_mut().zip(&mut longest).enumerate() {
            *pk = pk.max(o.free_peak[j]);
            for (l, f) in lg.iter_mut().zip(&o.free_longest[j]) {
                *l = l.max(*f);
            }
        }
    }
    println!("{label} case I, noise, 3 x 600 s: peak |τ̂| per joint {peak:.3?}");
    for (j, l) in longest.iter().enumerate() {
        println!("  joint {j}: longest above {GRID:?}: {l:.3?}");
    }
}

/// The distributions the thresholds were chosen from: per joint, case I with noise (10 min,
/// three seeds): the peak of |τ̂| and its longest stretch above each level; case III: the first
/// time |τ̂| exceeds each level after the contact's start.
#[test]
#[ignore]
fn trade_off_table() {
    for est in [SPO, MOMENTUM] {
        print_noise_stretches(&format!("{est:?}"), est, false, None);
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

/// The same measurements with jump rejection on: case I's noise (3 seeds x 600 s) and the
/// delays of case III and of paper_III (its stiff contact: the force rises in milliseconds).
#[test]
#[ignore]
fn trade_off_table_with_jump_rejection() {
    print_noise_stretches("jump rejection", SPO, true, None);
    for case in ["III", "paper_III"] {
        for noise in [false, true] {
            let mut s = spec(case, SPO, noise);
            s.jump = true;
            let o = run(&s);
            println!("{case} noise {noise}: contact start {:?}", o.contact_start);
            for j in [0, 3] {
                println!(
                    "  joint {j}: first above {GRID:?}: {:.3?}",
                    o.first_above[j]
                );
            }
        }
    }
}

/// Jump rejection with a higher observer bandwidth: per λd, case I's noise (3 seeds x 600 s)
/// and the impact's first times above each level after the touch.
#[test]
#[ignore]
fn bandwidth_for_impacts() {
    for l in [120.0, 240.0, 360.0] {
        print_noise_stretches(&format!("λd {l}, jump rejection"), SPO, true, Some(l));
        let mut s = spec("impact", SPO, true);
        s.jump = true;
        s.lambda_d = Some(l);
        let o = run(&s);
        println!("λd {l} impact: contact start {:?}", o.contact_start);
        for j in [0, 1, 2, 3] {
            println!(
                "  joint {j}: first above {GRID:?}: {:.3?}",
                o.first_above[j]
            );
        }
    }
}

// --- the state machine on synthetic estimates -----------------------------------------------

use smcspo_core::detect::{Axis, AxisThresholds, Channel, ClearRefusal};
use smcspo_core::model::{WorldFrame, Wrench};

fn dual_arm() -> smcspo_core::model::Model {
    scenario::setup("III", None, None).unwrap().model
}

/// A cycle at `t` with `tau` on left_joint_1 and `fz` on the left arm's base-frame force.
fn cycle(t: f64, tau: f64, fz: f64, valid: bool) -> smcspo_core::control::ControlOutput {
    let mut w = Wrench::<WorldFrame>::ZERO;
    w.force.z = fz;
    smcspo_core::control::ControlOutput {
        t,
        effort: vec![1.0; 6],
        q_hat: vec![0.1; 6],
        tau_ext: vec![tau, 0.0, 0.0, 0.0, 0.0, 0.0],
        wrench_base: vec![w, Wrench::ZERO],
        estimate_valid: valid,
        ..Default::default()
    }
}

fn level(thr: f64, raise_s: f64, release_s: f64) -> LevelParams {
    LevelParams {
        joint_torque: Some(JointThresholds::Scalar(thr)),
        wrench: AxisThresholds::default(),
        release_ratio: 0.5,
        raise_s,
        release_s,
    }
}

/// Raised after `raise_s` continuously above; a dip below starts the wait again; held between
/// the release level and the threshold (hysteresis); released after `release_s` below.
#[test]
fn raise_and_release_follow_durations_and_hysteresis() {
    let p = DetectionParams {
        reaction: Reaction::None,
        contact: level(1.0, 0.010, 0.005),
        collision: level(5.0, 0.0, 0.0),
    };
    let mut d = Detection::new(&dual_arm(), &p, Mode::Control).unwrap();
    let mut t = 0.0;
    let mut step = |d: &mut Detection, tau: f64| {
        t += 0.001;
        d.update(&cycle(t, tau, 0.0, true)).to_vec()
    };
    // 8 ms above, a dip, then above again: raised 10 ms after the second rise, not before.
    for _ in 0..8 {
        assert!(step(&mut d, 1.5).is_empty());
    }
    assert!(step(&mut d, 0.9).is_empty());
    for _ in 0..10 {
        assert!(step(&mut d, -1.5).is_empty(), "raised early");
    }
    let ev = step(&mut d, -1.5);
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(
        (ev[0].level, ev[0].kind, ev[0].arm),
        (Level::Contact, EventKind::Raised, 0)
    );
    assert_eq!(ev[0].peak.channel, Channel::Joint(0));
    assert_eq!((ev[0].peak.value, ev[0].peak.threshold), (-1.5, 1.0));
    assert!(d.is_raised(0, Level::Contact) && !d.is_raised(1, Level::Contact));
    assert!(!d.is_raised(0, Level::Collision));
    // Between 0.5 and 1: stays raised however long; the peak of the episode is kept.
    step(&mut d, 3.0);
    for _ in 0..100 {
        assert!(step(&mut d, 0.6).is_empty());
    }
    // Below 0.5 for 5 ms releases, reporting the episode's peak.
    for _ in 0..5 {
        assert!(step(&mut d, 0.2).is_empty());
    }
    let ev = step(&mut d, 0.2);
    assert_eq!(ev.len(), 1, "{ev:?}");
    assert_eq!(ev[0].kind, EventKind::Released);
    assert_eq!(ev[0].peak.value, 3.0);
    assert!(!d.is_raised(0, Level::Contact));
}

/// While the estimate is invalid nothing is judged and no wait runs on.
#[test]
fn an_invalid_estimate_is_not_judged() {
    let p = DetectionParams {
        reaction: Reaction::None,
        contact: level(1.0, 0.005, 0.0),
        collision: level(5.0, 0.0, 0.0),
    };
    let mut d = Detection::new(&dual_arm(), &p, Mode::Control).unwrap();
    for k in 0..100 {
        assert!(d
            .update(&cycle(k as f64 * 1e-3, 10.0, 0.0, false))
            .is_empty());
    }
    assert!(!d.is_raised(0, Level::Contact) && !d.is_raised(0, Level::Collision));
    // Valid again: the wait starts from here (not from the invalid cycles).
    for k in 100..105 {
        let ev = d.update(&cycle(k as f64 * 1e-3, 2.0, 0.0, true)).to_vec();
        assert!(ev.is_empty(), "{k}: {ev:?}");
    }
    assert_eq!(d.update(&cycle(0.105, 2.0, 0.0, true)).len(), 1);
}

/// A base-frame axis threshold raises on its own (joints unused), and the event names it.
#[test]
fn a_wrench_axis_threshold_raises_naming_the_axis() {
    let p = DetectionParams {
        reaction: Reaction::None,
        contact: LevelParams {
            joint_torque: None,
            wrench: AxisThresholds {
                fz: 2.0,
                ..Default::default()
            },
            ..Default::default()
        },
        collision: LevelParams::default(),
    };
    let mut d = Detection::new(&dual_arm(), &p, Mode::Control).unwrap();
    // A large joint torque does not raise: no joint channel.
    assert!(d.update(&cycle(0.001, 100.0, 1.9, true)).is_empty());
    let ev = d.update(&cycle(0.002, 0.0, -2.5, true)).to_vec();
    assert_eq!(ev.len(), 1);
    assert_eq!(ev[0].peak.channel, Channel::Axis(Axis::Fz));
    let line = d.describe(&ev[0]);
    assert!(
        line.contains("contact detected on arm 'left'")
            && line.contains("base-frame fz = -2.500 N (threshold 2)"),
        "{line}"
    );
    // A level with no channel never raises.
    assert!(!d.is_raised(0, Level::Collision));
}

/// Zero effort latches on the collision, is what is sent from then on, and holds until
/// cleared; clearing is refused while the collision is raised and when nothing is latched;
/// reset clears it.
#[test]
fn the_reaction_latches_until_cleared() {
    let p = DetectionParams {
        reaction: Reaction::ZeroEffort,
        contact: level(1.0, 0.0, 0.0),
        collision: level(2.0, 0.0, 0.0),
    };
    let mut d = Detection::new(&dual_arm(), &p, Mode::Control).unwrap();
    let effort = [1.0; 6];
    d.update(&cycle(0.001, 1.5, 0.0, true));
    assert!(d.latched().is_none(), "a contact does not react");
    assert_eq!(d.effort(&effort), &effort);
    assert_eq!(d.clear(&[0.0; 6]), Err(ClearRefusal::NotLatched));
    d.update(&cycle(0.002, 2.5, 0.0, true));
    let l = d.latched().expect("latched");
    assert_eq!((l.reaction, l.arm, l.t), (Reaction::ZeroEffort, 0, 0.002));
    assert_eq!(d.effort(&effort), &[0.0; 6]);
    assert!(d.blocks_trajectories());
    assert_eq!(
        d.clear(&[0.0; 6]),
        Err(ClearRefusal::StillDetected("left".into()))
    );
    d.update(&cycle(0.003, 0.1, 0.0, true));
    assert!(!d.is_raised(0, Level::Collision));
    // Still latched after the release, until cleared.
    assert_eq!(d.effort(&effort), &[0.0; 6]);
    assert_eq!(d.clear(&[0.0; 6]), Ok(Reaction::ZeroEffort));
    assert_eq!(d.effort(&effort), &effort);
    // Again, then reset.
    d.update(&cycle(0.004, 2.5, 0.0, true));
    assert!(d.latched().is_some());
    d.reset();
    assert!(d.latched().is_none() && !d.is_raised(0, Level::Collision));
    // A reaction changed live applies to the next collision.
    d.set_reaction(Reaction::None);
    d.update(&cycle(0.005, 2.5, 0.0, true));
    assert!(d.latched().is_none());
}
