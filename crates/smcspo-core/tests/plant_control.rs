//! The simulated robot's own controller ([`PlantController`]) driving the simulator's loop on
//! the paper's arm (preset IV: the reference rises into the contact and backs off at 7 s):
//! both kinds track the reference, the truth does not depend on who drives, the effort in
//! `joint_states` is the torque applied over the interval that led to it, trajectories are
//! followed or refused whole, outside commands are refused, reset and loop restarts start the
//! references again, and a tick allocates nothing.

use smcspo_core::model::{self, ChainData};
use smcspo_core::reference::{Desired, Trajectory, TrajectoryError, TrajectoryPoint};
use smcspo_core::scenario::{self, Setup};
use smcspo_core::sim::{PlantControlKind, PlantControlParams, PlantController, World};
use smcspo_core::supervise::{SimEvent, SimLoop, SimLoopError, SimLoopParams, SimSink};
use std::alloc::{GlobalAlloc, Layout, System};
use std::cell::Cell;

struct Counting;

thread_local! {
    static ALLOCS: Cell<usize> = const { Cell::new(0) };
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCS.with(|c| c.set(c.get() + 1));
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn allocations() -> usize {
    ALLOCS.with(|c| c.get())
}

const PERIOD: f64 = 0.001;

fn setup() -> Setup {
    scenario::setup("IV", None, None).unwrap()
}

fn params(kind: PlantControlKind) -> PlantControlParams {
    PlantControlParams {
        kind,
        ..Default::default()
    }
}

/// The default bandwidth (Hz): `sim.plant_controller.bandwidth_hz`.
const BW: f64 = 5.0;

/// What a published state carries, and its truth.
#[derive(Clone, Debug, PartialEq)]
struct State {
    t: f64,
    q_meas: Vec<f64>,
    q_true: Vec<f64>,
    qd: Vec<f64>,
    effort: Vec<f64>,
    tau_ext: Vec<f64>,
    contact: bool,
}

#[derive(Default)]
struct Rec {
    states: Vec<State>,
    /// `(t, applied effort, external torque)` of every truth sent.
    truths: Vec<(f64, Vec<f64>, Vec<f64>)>,
    events: Vec<String>,
}

impl SimSink for Rec {
    fn state(&mut self, w: &World) {
        let truth = w.truth();
        self.states.push(State {
            t: w.time(),
            q_meas: w.measured_positions().to_vec(),
            q_true: w.positions().to_vec(),
            qd: w.velocities().to_vec(),
            effort: truth.applied_effort.clone(),
            tau_ext: truth.external_torque.clone(),
            contact: truth.arms.iter().any(|a| a.contact_active),
        });
    }
    fn truth(&mut self, w: &World) {
        let t = w.truth();
        self.truths.push((
            w.time(),
            t.applied_effort.clone(),
            t.external_torque.clone(),
        ));
    }
    fn event(&mut self, e: SimEvent<'_>) {
        self.events.push(format!("{e:?}"));
    }
}

fn sim_loop(s: &Setup, kind: PlantControlKind, noise: bool, loop_period_s: f64) -> SimLoop {
    sim_loop_bw(s, kind, BW, noise, loop_period_s)
}

fn sim_loop_bw(
    s: &Setup,
    kind: PlantControlKind,
    bandwidth_hz: f64,
    noise: bool,
    loop_period_s: f64,
) -> SimLoop {
    let mut p = s.sim.clone();
    p.noise.enabled = noise;
    let world = World::new(s.model.clone(), p).unwrap();
    let mut sim = SimLoop::new(
        world,
        SimLoopParams {
            lockstep: false,
            steps_per_publish: 1,
            loop_period_s,
            ..Default::default()
        },
    );
    let p = PlantControlParams {
        bandwidth_hz,
        ..params(kind)
    };
    let pc = PlantController::new(&s.model, &p, &s.control.reference).unwrap();
    sim.set_plant_controller(Some(pc)).unwrap();
    sim
}

/// Ticks the loop (1 ms of its clock each) until the world's time reaches `until`.
fn run_until(sim: &mut SimLoop, rec: &mut Rec, now: &mut f64, until: f64) {
    while sim.world().time() < until - 0.5 * PERIOD {
        *now += PERIOD;
        sim.on_tick(*now, rec);
    }
}

fn rms(x: &[f64]) -> f64 {
    (x.iter().map(|e| e * e).sum::<f64>() / x.len().max(1) as f64).sqrt()
}

/// Tracking errors `q_d − q_true` of every joint (rad): before the contact, in it, from 1 s
/// after its end, and all.
struct Tracking {
    free: Vec<f64>,
    contact: Vec<f64>,
    after: Vec<f64>,
    all: Vec<f64>,
}

fn tracking(sim: &SimLoop, states: &[State]) -> Tracking {
    let pc = sim.plant_controller().unwrap();
    let n = states[0].q_true.len();
    let mut d = vec![Desired::default(); n];
    let first_contact = states.iter().position(|s| s.contact).unwrap();
    let last_contact = states.iter().rposition(|s| s.contact).unwrap();
    let mut tr = Tracking {
        free: Vec::new(),
        contact: Vec::new(),
        after: Vec::new(),
        all: Vec::new(),
    };
    for (k, s) in states.iter().enumerate() {
        pc.desired(s.t, &mut d);
        for (dj, qj) in d.iter().zip(&s.q_true) {
            let e = dj.q - qj;
            tr.all.push(e);
            if k < first_contact {
                tr.free.push(e);
            } else if s.contact {
                tr.contact.push(e);
            } else if s.t > states[last_contact].t + 1.0 {
                tr.after.push(e);
            }
        }
    }
    tr
}

fn run_iv(kind: PlantControlKind, bandwidth_hz: f64, noise: bool) -> (SimLoop, Rec) {
    let s = setup();
    let mut sim = sim_loop_bw(&s, kind, bandwidth_hz, noise, 0.0);
    let mut rec = Rec::default();
    let mut now = 0.0;
    sim.start(now, &mut rec);
    run_until(&mut sim, &mut rec, &mut now, s.scenario.duration_s);
    (sim, rec)
}

fn max_abs(x: &[f64]) -> f64 {
    x.iter().fold(0.0, |m, e| m.max(e.abs()))
}

/// `−M(q)⁻¹ τ_ext / ω²` per joint: the error computed torque leaves at rest under `τ_ext`.
fn static_deflection(s: &Setup, st: &State, omega: f64) -> Vec<f64> {
    let mut out = Vec::new();
    let mut o = 0;
    for c in &s.model.chains {
        let r = o..o + c.nv();
        let mut data = ChainData::new(c);
        let m = model::crba(c, &mut data, &st.q_true[r.clone()]).clone();
        let tau = nalgebra::DVector::from_column_slice(&st.tau_ext[r]);
        let x = m.lu().solve(&tau).unwrap();
        out.extend(x.iter().map(|v| -v / (omega * omega)));
        o += c.nv();
    }
    out
}

/// Both kinds follow case IV's reference: to a few µrad (computed torque, exact model) or tens
/// of µrad (PD) in free motion, and again after the contact. In it the arms give way to the
/// contact as their stiffness says: computed torque by `−M⁻¹ τ_ext / ω²` (the reference
/// presses 31 mm into the other arm; a 5 Hz loop on this light arm yields ~20 mrad).
#[test]
fn both_kinds_track_case_iv_with_the_contact() {
    let s = setup();
    let omega = 2.0 * std::f64::consts::PI * BW;
    // (kind, noise, free RMS, after-contact RMS, contact RMS, max), rad.
    for (kind, noise, free_rms, after_rms, contact_rms, all_max) in [
        (
            PlantControlKind::ComputedTorque,
            false,
            5e-5,
            1e-3,
            30e-3,
            80e-3,
        ),
        (PlantControlKind::PdGravity, false, 5e-4, 2e-3, 20e-3, 50e-3),
        (
            PlantControlKind::ComputedTorque,
            true,
            2e-3,
            3e-3,
            30e-3,
            80e-3,
        ),
    ] {
        let (sim, rec) = run_iv(kind, BW, noise);
        assert_eq!(rec.states.len(), 10_001, "{kind}");
        assert!(rec.events.is_empty(), "{kind}: {:?}", rec.events);
        let tr = tracking(&sim, &rec.states[1..]);
        let peak = rec
            .states
            .iter()
            .map(|s| max_abs(&s.tau_ext))
            .fold(0.0, f64::max);
        eprintln!(
            "{kind} {BW} Hz (noise {noise}): tracking RMS free {:.4} mrad, in contact {:.2} mrad, \
             from 1 s after it {:.4} mrad, max {:.2} mrad; {:.2} s in contact, peak |τ_ext| {peak:.3} N·m",
            rms(&tr.free) * 1e3,
            rms(&tr.contact) * 1e3,
            rms(&tr.after) * 1e3,
            max_abs(&tr.all) * 1e3,
            rec.states.iter().filter(|s| s.contact).count() as f64 * PERIOD,
        );
        assert!(rms(&tr.free) < free_rms, "{kind}: {}", rms(&tr.free));
        assert!(rms(&tr.after) < after_rms, "{kind}: {}", rms(&tr.after));
        assert!(
            rms(&tr.contact) < contact_rms,
            "{kind}: {}",
            rms(&tr.contact)
        );
        assert!(max_abs(&tr.all) < all_max, "{kind}: {}", max_abs(&tr.all));
        // The contact is case IV's: it comes, presses and goes.
        assert!(peak > 0.1, "{kind}: peak {peak}");
        assert!(!rec.states.last().unwrap().contact, "{kind}");
        if kind == PlantControlKind::ComputedTorque && !noise {
            // In the contact the error is the law's own: −M⁻¹ τ_ext / ω² (up to ë, ė).
            let pc = sim.plant_controller().unwrap();
            let mut d = vec![Desired::default(); s.model.nv()];
            let (mut e, mut res) = (Vec::new(), Vec::new());
            for st in rec.states.iter().filter(|st| st.contact) {
                pc.desired(st.t, &mut d);
                let pred = static_deflection(&s, st, omega);
                for ((dj, qj), pj) in d.iter().zip(&st.q_true).zip(&pred) {
                    e.push(dj.q - qj);
                    res.push(dj.q - qj - pj);
                }
            }
            let ratio = rms(&res) / rms(&e);
            eprintln!(
                "  in contact: error − (−M⁻¹ τ_ext / ω²) RMS {:.3} mrad ({ratio:.3} of the error)",
                rms(&res) * 1e3
            );
            assert!(ratio < 0.2, "{ratio}");
        }
    }
}

/// The true external torque is the world's: at one state it is the same whatever torque is
/// applied, and the contact torque that case IV's motion produces is the same under either
/// built-in controller at one bandwidth, and under ours (SMCSPO, λd = 120 rad/s, closed loop)
/// and computed torque as stiff (20 Hz), to the difference of their tracking. (At 5 Hz this
/// light arm gives way more and the contact presses less: reported, not judged.)
#[test]
fn the_true_external_torque_does_not_depend_on_who_drives() {
    let (_, ct) = run_iv(PlantControlKind::ComputedTorque, BW, false);
    let (_, pd) = run_iv(PlantControlKind::PdGravity, BW, false);
    let (_, stiff) = run_iv(PlantControlKind::ComputedTorque, 20.0, false);
    // The same state, another torque: the same truth, bit for bit.
    let s = setup();
    let mut p = s.sim.clone();
    p.noise.enabled = false;
    let mut w = World::new(s.model.clone(), p).unwrap();
    let k = ct
        .states
        .iter()
        .position(|s| s.contact && max_abs(&s.tau_ext) > 0.2)
        .unwrap();
    // Contact triggers and envelopes depend on time: step there first.
    while w.time() < ct.states[k].t - 0.5 * PERIOD {
        w.step().unwrap();
    }
    w.set_command(&vec![1.0; ct.states[k].q_true.len()])
        .unwrap();
    w.set_state(&ct.states[k].q_true, &ct.states[k].qd).unwrap();
    assert_eq!(w.truth().external_torque, ct.states[k].tau_ext);
    assert_ne!(w.truth().applied_effort, ct.states[k].effort);
    // The motion's contact torque under three controllers.
    let ours = smcspo_core::closed_loop::run(
        &s,
        &smcspo_core::closed_loop::LoopOptions {
            noise: Some(false),
            ..Default::default()
        },
    )
    .unwrap();
    let ours: Vec<Vec<f64>> = ours.samples.into_iter().map(|x| x.tau_ext_true).collect();
    let taus = |r: &Rec| {
        r.states
            .iter()
            .map(|s| s.tau_ext.clone())
            .collect::<Vec<_>>()
    };
    let peak = |x: &[Vec<f64>]| x.iter().map(|t| max_abs(t)).fold(0.0, f64::max);
    // Our closed loop samples the state at t before its command: the same stamps.
    let (ct, pd, stiff) = (taus(&ct), taus(&pd), taus(&stiff));
    let nrmse = |a: &[Vec<f64>], b: &[Vec<f64>]| {
        assert_eq!(a.len(), b.len());
        let d: Vec<f64> = a
            .iter()
            .zip(b)
            .flat_map(|(x, y)| x.iter().zip(y).map(|(p, q)| p - q))
            .collect();
        rms(&d) / peak(a).max(peak(b))
    };
    let (vs_pd, vs_ours, stiff_vs_ours) =
        (nrmse(&ct, &pd), nrmse(&ct, &ours), nrmse(&stiff, &ours));
    eprintln!(
        "true τ_ext peaks: SMCSPO {:.3}, computed torque {BW} Hz {:.3}, PD {BW} Hz {:.3}, computed torque 20 Hz {:.3} N·m; \
         NRMSE computed torque vs PD {vs_pd:.4}, {BW} Hz vs SMCSPO {vs_ours:.4}, 20 Hz vs SMCSPO {stiff_vs_ours:.4}",
        peak(&ours),
        peak(&ct),
        peak(&pd),
        peak(&stiff)
    );
    assert!(vs_pd < 0.03, "{vs_pd}");
    assert!(stiff_vs_ours < 0.04, "{stiff_vs_ours}");
    // Nothing before the contact, under any.
    for r in [&ct, &pd, &stiff, &ours] {
        let first = r.iter().position(|t| max_abs(t) > 0.0).unwrap();
        assert!(first > 4000, "{first}");
    }
}

/// The effort in the state stamped `t_{k+1}` is the torque computed at `t_k` from the state
/// published at `t_k` (applied over `[t_k, t_{k+1}]`), in `joint_states` and in its truth; the
/// same with the efforts from outside.
#[test]
fn the_effort_of_a_state_is_the_torque_applied_over_the_interval_before_it() {
    let s = setup();
    for kind in [
        PlantControlKind::ComputedTorque,
        PlantControlKind::PdGravity,
    ] {
        let mut sim = sim_loop(&s, kind, true, 0.0);
        let mut rec = Rec::default();
        let mut now = 0.0;
        sim.start(now, &mut rec);
        run_until(&mut sim, &mut rec, &mut now, 6.0);
        let mut twin = PlantController::new(&s.model, &params(kind), &s.control.reference).unwrap();
        assert!(rec.states[0].effort.iter().all(|x| *x == 0.0));
        let mut changes = 0;
        for w in rec.states.windows(2) {
            let (a, b) = (&w[0], &w[1]);
            assert!((b.t - a.t - PERIOD).abs() < 1e-12);
            let tau = twin.command(a.t, &a.q_meas, &a.qd);
            assert_eq!(b.effort, tau, "{kind} at t = {}", b.t);
            changes += usize::from(a.effort != b.effort);
        }
        assert!(changes > 5000, "{kind}: the effort must change as it moves");
        // The truth of every state follows it and carries the same effort.
        assert_eq!(rec.truths.len(), rec.states.len());
        for (st, (t, eff, ext)) in rec.states.iter().zip(&rec.truths) {
            assert_eq!((st.t, &st.effort, &st.tau_ext), (*t, eff, ext));
        }
    }
    // From outside: the command sent after the state at t_k is in the state at t_{k+1}.
    let mut p = s.sim.clone();
    p.noise.enabled = false;
    let mut sim = SimLoop::new(
        World::new(s.model.clone(), p).unwrap(),
        SimLoopParams::default(),
    );
    let mut rec = Rec::default();
    sim.start(0.0, &mut rec);
    let n = s.model.nv();
    let mut now = 0.0;
    for k in 0..200 {
        let c: Vec<f64> = (0..n).map(|j| 0.01 * ((k + j) % 7) as f64).collect();
        sim.on_command(now + 1e-4, &c, &mut rec).unwrap();
        now += PERIOD;
        sim.on_tick(now, &mut rec);
        assert_eq!(rec.states.last().unwrap().effort, c, "cycle {k}");
    }
}

fn point(t: f64, q: &[f64]) -> TrajectoryPoint {
    TrajectoryPoint {
        time_from_start: t,
        positions: q.to_vec(),
        ..Default::default()
    }
}

/// A trajectory sent to the loop is followed; a bad one is refused with its reason and the
/// motion goes on exactly as without it.
#[test]
fn trajectories_through_the_loop_are_followed_or_refused_whole() {
    let s = setup();
    let joint = "left_joint_3";
    let j = s
        .model
        .joint_names()
        .iter()
        .position(|n| n == joint)
        .unwrap();
    let run = |bad: bool| {
        let mut sim = sim_loop(&s, PlantControlKind::ComputedTorque, false, 0.0);
        let mut rec = Rec::default();
        let mut now = 0.0;
        sim.start(now, &mut rec);
        // Before the first tick where the joints are is not known.
        let early = Trajectory {
            start: None,
            joint_names: vec![joint.into()],
            points: vec![point(1.0, &[-0.5])],
        };
        assert_eq!(
            sim.set_trajectory(&early),
            Err(SimLoopError::Trajectory(TrajectoryError::NotStarted))
        );
        run_until(&mut sim, &mut rec, &mut now, 1.0);
        let tr = Trajectory {
            start: None,
            joint_names: vec![joint.into()],
            points: vec![point(0.5, &[-0.6]), point(1.5, &[-0.4])],
        };
        let from = sim.set_trajectory(&tr).unwrap();
        assert!((from - 1.0).abs() < 1e-9, "{from}");
        run_until(&mut sim, &mut rec, &mut now, 2.0);
        if bad {
            for (tr, needle) in [
                (
                    Trajectory {
                        start: None,
                        joint_names: vec![joint.into()],
                        points: vec![point(1.0, &[9.0])],
                    },
                    "9 rad is beyond its limits",
                ),
                (
                    Trajectory {
                        start: None,
                        joint_names: vec!["elbow".into()],
                        points: vec![point(1.0, &[0.0])],
                    },
                    "joint 'elbow' is not a joint of the arms",
                ),
            ] {
                let e = sim.set_trajectory(&tr).unwrap_err();
                assert!(matches!(e, SimLoopError::Trajectory(_)));
                assert!(e.to_string().contains(needle), "{e}");
            }
        }
        run_until(&mut sim, &mut rec, &mut now, 4.0);
        (sim, rec)
    };
    let (sim, rec) = run(false);
    let (_, rec_bad) = run(true);
    assert_eq!(
        rec.states, rec_bad.states,
        "a refused trajectory changed the motion"
    );
    let pc = sim.plant_controller().unwrap();
    assert!(pc.references().follows_trajectory(j, 2.0));
    let mut d = vec![Desired::default(); s.model.nv()];
    let mut err = Vec::new();
    for st in &rec.states {
        pc.desired(st.t, &mut d);
        if st.t > 1.0 {
            err.push(d[j].q - st.q_true[j]);
        }
        if (st.t - 1.5).abs() < 1e-9 {
            assert!((d[j].q + 0.6).abs() < 1e-12, "{}", d[j].q);
        }
    }
    let last = rec.states.last().unwrap();
    eprintln!(
        "{joint} on a received trajectory: tracking RMS {:.3} mrad, max {:.3} mrad, at the end {:.4} rad (target -0.4)",
        rms(&err) * 1e3,
        max_abs(&err) * 1e3,
        last.q_true[j]
    );
    assert!((last.q_true[j] + 0.4).abs() < 1e-3, "{}", last.q_true[j]);
    // Linear segments: the velocity steps at the knots leave a few mrad.
    assert!(max_abs(&err) < 10e-3, "{}", max_abs(&err));
}

/// With the built-in controller driving, an outside command is refused and changes nothing;
/// without one a trajectory is refused; lockstep takes no built-in controller.
#[test]
fn outside_commands_are_refused_while_the_built_in_controller_drives() {
    let s = setup();
    let run = |poke: bool| {
        let mut sim = sim_loop(&s, PlantControlKind::PdGravity, false, 0.0);
        let mut rec = Rec::default();
        let mut now = 0.0;
        sim.start(now, &mut rec);
        for _ in 0..500 {
            now += PERIOD;
            sim.on_tick(now, &mut rec);
            if poke {
                let e = sim
                    .on_command(now, &vec![5.0; s.model.nv()], &mut rec)
                    .unwrap_err();
                assert_eq!(e, SimLoopError::BuiltInDrives("pd_gravity"));
                assert!(
                    e.to_string()
                        .contains("built-in controller (pd_gravity) drives the arms"),
                    "{e}"
                );
            }
        }
        let stats = sim.stats(now);
        (rec.states, rec.truths, stats)
    };
    let (a, ta, stats) = run(false);
    let (b, tb, _) = run(true);
    assert_eq!(a, b);
    assert_eq!(ta, tb);
    // No waiting for a first command: the world moved from the first tick.
    assert_eq!(a.len(), 501);
    assert!((a[500].t - 0.5).abs() < 1e-12);
    assert_eq!(
        (stats.cycles, stats.commands, stats.missed_cycles),
        (500, 0, 0)
    );
    // Without a built-in controller: no trajectory; lockstep: no built-in controller.
    let mut p = s.sim.clone();
    p.noise.enabled = false;
    let mut plain = SimLoop::new(
        World::new(s.model.clone(), p.clone()).unwrap(),
        SimLoopParams::default(),
    );
    let tr = Trajectory::default();
    let e = plain.set_trajectory(&tr).unwrap_err();
    assert_eq!(e, SimLoopError::NoPlantController);
    assert!(e.to_string().contains("no built-in controller"), "{e}");
    let mut lockstep = SimLoop::new(
        World::new(s.model.clone(), p).unwrap(),
        SimLoopParams {
            lockstep: true,
            ..Default::default()
        },
    );
    let pc = PlantController::new(
        &s.model,
        &params(PlantControlKind::ComputedTorque),
        &s.control.reference,
    )
    .unwrap();
    let e = lockstep.set_plant_controller(Some(pc)).unwrap_err();
    assert_eq!(e, SimLoopError::Lockstep);
    assert!(e.to_string().contains("needs real time"), "{e}");
    assert!(lockstep.plant_controller().is_none());
    // The scenario glue: none gives none.
    assert!(
        PlantController::from_sim(&s.model, &s.sim, &s.control.reference)
            .unwrap()
            .is_none()
    );
}

/// A reset, and a loop restart (`loop_period_s`), start the world and the built-in
/// controller's references again: the run after it is the first run, bit for bit, received
/// trajectories forgotten.
#[test]
fn reset_and_loop_restart_start_the_references_again() {
    let s = setup();
    let mut sim = sim_loop(&s, PlantControlKind::ComputedTorque, true, 0.0);
    let mut rec = Rec::default();
    let mut now = 0.0;
    sim.start(now, &mut rec);
    run_until(&mut sim, &mut rec, &mut now, 0.8);
    let tr = Trajectory {
        start: None,
        joint_names: vec!["right_joint_3".into()],
        points: vec![point(0.2, &[-0.3])],
    };
    sim.set_trajectory(&tr).unwrap();
    run_until(&mut sim, &mut rec, &mut now, 1.5);
    let first = rec.states.clone();
    rec.states.clear();
    sim.reset(now, &mut rec);
    assert!(!sim.plant_controller().unwrap().references().is_started());
    run_until(&mut sim, &mut rec, &mut now, 1.5);
    // Up to the trajectory the runs agree; after it the second follows the configured one.
    let k = first.iter().position(|x| x.t > 0.8 + 1e-9).unwrap();
    assert_eq!(rec.states[..k], first[..k]);
    assert_ne!(rec.states.last(), first.last());
    let j = s
        .model
        .joint_names()
        .iter()
        .position(|n| n == "right_joint_3")
        .unwrap();
    assert!(!sim
        .plant_controller()
        .unwrap()
        .references()
        .follows_trajectory(j, 1.5));
    // A restart every 0.5 s of simulated time: each period is the first one again.
    let mut sim = sim_loop(&s, PlantControlKind::PdGravity, true, 0.5);
    let mut rec = Rec::default();
    let mut now = 0.0;
    sim.start(now, &mut rec);
    // 500 ticks of motion, one of restart, three times, then the third restart.
    for _ in 0..1503 {
        now += PERIOD;
        sim.on_tick(now, &mut rec);
    }
    let restarts = rec
        .events
        .iter()
        .filter(|e| e.contains("LoopRestart"))
        .count();
    assert_eq!(restarts, 3);
    let starts: Vec<usize> = (0..rec.states.len())
        .filter(|&i| rec.states[i].t == 0.0)
        .collect();
    assert_eq!(starts.len(), 4, "{starts:?}");
    let period = &rec.states[starts[0]..starts[1]];
    assert_eq!(period.len(), 501);
    for w in starts.windows(2).skip(1) {
        assert_eq!(&rec.states[w[0]..w[1]], period);
    }
}

/// A sink that records nothing but whether a contact came.
#[derive(Default)]
struct Quiet {
    contact: bool,
}

impl SimSink for Quiet {
    fn state(&mut self, w: &World) {
        self.contact |= w.truth().arms.iter().any(|a| a.contact_force_n > 0.0);
    }
    fn truth(&mut self, _: &World) {}
    fn event(&mut self, _: SimEvent<'_>) {}
}

/// A tick with the built-in controller (its command, the physics, the publish calls)
/// allocates nothing, in and out of the contact, with a trajectory received.
#[test]
fn a_tick_with_the_built_in_controller_allocates_nothing() {
    let s = setup();
    for kind in [
        PlantControlKind::ComputedTorque,
        PlantControlKind::PdGravity,
    ] {
        let mut sim = sim_loop(&s, kind, true, 0.0);
        let mut now = 0.0;
        let mut out = Quiet::default();
        sim.start(now, &mut out);
        now += PERIOD;
        sim.on_tick(now, &mut out);
        let tr = Trajectory {
            start: None,
            joint_names: vec!["left_joint_3".into()],
            points: vec![point(3.0, &[-0.6]), point(6.0, &[-0.7])],
        };
        sim.set_trajectory(&tr).unwrap();
        let before = allocations();
        for _ in 0..7000 {
            now += PERIOD;
            sim.on_tick(now, &mut out);
        }
        assert_eq!(allocations() - before, 0, "{kind}");
        assert!(out.contact, "{kind}: no contact came");
    }
}
