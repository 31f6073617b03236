//! The supervised controller after stale input and at a start on a moving arm, in closed loop
//! with the simulator (offline, noise off, 1 kHz), driven as the controller node drives it
//! (measurements, and ticks of its own clock while none come): a paused source resumes with
//! the uninterrupted commands, a plant that ran on the safe command gets no torque jump, and
//! an arm still swinging is caught.

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::Controller;
use smcspo_core::params::Case;
use smcspo_core::scenario;
use smcspo_core::sim::World;
use smcspo_core::supervise::{Supervisor, SupervisorParams};

const PERIOD: f64 = 1e-3;

/// The world, the supervised controller, and the node's clock `now` (s).
struct Loop {
    w: World,
    c: Supervisor,
    now: f64,
}

fn setup(case: Case, ramp_s: f64, friction: f64) -> Loop {
    let (w, c) = controller_setup(case, ramp_s, friction);
    Loop {
        w,
        c: Supervisor::new(c, SupervisorParams::default()),
        now: 0.0,
    }
}

fn controller_setup(case: Case, ramp_s: f64, friction: f64) -> (World, Controller) {
    let mut s = scenario::setup(case.as_str(), None, None).unwrap();
    s.control.resume_ramp_s = ramp_s;
    s.sim.friction.viscous = smcspo_core::sim::PerJoint::Scalar(friction);
    s.sim.friction.coulomb = smcspo_core::sim::PerJoint::Scalar(0.0);
    closed_loop::build(
        &s,
        &LoopOptions {
            noise: Some(false),
            ..Default::default()
        },
    )
    .unwrap()
}

/// Steps of the world per control period.
fn steps(w: &World) -> usize {
    (PERIOD / w.dt()).round() as usize
}

impl Loop {
    /// One control cycle: measure, command, advance the world one period. Returns the command.
    fn cycle(&mut self) -> Vec<f64> {
        let q = self.w.measured_positions().to_vec();
        let e = self
            .c
            .on_measurement(self.now, self.w.time(), &q, Some(self.w.velocities()))
            .unwrap()
            .answer
            .effort()
            .to_vec();
        self.w.set_command(&e).unwrap();
        self.run(1);
        e
    }

    /// `periods` of the world on whatever it was last commanded, the node's clock with it.
    fn run(&mut self, periods: usize) {
        for _ in 0..periods {
            for _ in 0..steps(&self.w) {
                self.w.step().unwrap();
            }
            self.now += PERIOD;
        }
    }

    /// No measurement for `cycles` periods while the world runs on: the node ticks every
    /// 10 ms and sends the safe command once the input is stale. The last command sent.
    fn silence(&mut self, cycles: usize) -> Vec<f64> {
        let mut held = Vec::new();
        for k in 0..cycles {
            if k % 10 == 9 {
                if let Some(e) = self.c.on_tick(self.now).safe_effort {
                    held = e.to_vec();
                    self.w.set_command(&held).unwrap();
                }
            }
            self.run(1);
        }
        held
    }

    /// The node's clock goes on without the world (a paused source): ticks only.
    fn pause(&mut self, seconds: f64) {
        let end = self.now + seconds;
        while self.now < end {
            self.now += 0.01;
            let _ = self.c.on_tick(self.now);
        }
    }

    fn tracking_error(&self) -> f64 {
        max_abs_diff(self.w.positions(), &self.c.controller().output().q_des)
    }
}

fn max_abs_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max)
}

#[test]
fn a_paused_source_resumes_with_the_uninterrupted_commands() {
    let mut a = setup(Case::IV, 0.05, 0.0);
    let mut b = setup(Case::IV, 0.05, 0.0);
    for k in 0..1500 {
        let ea = a.cycle();
        if k == 800 {
            // The source stops (its clock with it): the node holds the safe command, which
            // this plant never applies, then the next stamp follows the last one.
            b.pause(0.4);
            assert!(b.c.is_stale());
            assert!(!b.c.controller().output().estimate_valid);
        }
        let eb = b.cycle();
        assert_eq!(ea, eb, "cycle {k}");
        if k > 800 && k != 900 {
            // withheld for warmup_s = 0.1 s after the silence, as after a restart
            assert_eq!(
                b.c.controller().output().estimate_valid,
                k > 900,
                "cycle {k}"
            );
        }
    }
}

/// Largest change of the command from one cycle to the next over `cmds`.
fn max_step(cmds: &[Vec<f64>]) -> f64 {
    cmds.windows(2)
        .map(|p| max_abs_diff(&p[0], &p[1]))
        .fold(0.0, f64::max)
}

/// (commands before, held command, commands after, final tracking error)
type Resume = (Vec<Vec<f64>>, Vec<f64>, Vec<Vec<f64>>, f64);

/// Case IV run to 1.2 s, 0.2 s on the safe command, then 0.8 s of control again: the commands
/// of the 100 cycles before the silence and after it, the held command, the tracking error
/// at the end.
fn resume_run(ramp_s: f64) -> Resume {
    let mut l = setup(Case::IV, ramp_s, 0.0);
    let mut before = Vec::new();
    for _ in 0..1200 {
        before.push(l.cycle());
    }
    let held = l.silence(200);
    let mut after = Vec::new();
    for _ in 0..800 {
        after.push(l.cycle());
        assert!(l
            .c
            .controller()
            .output()
            .effort
            .iter()
            .all(|x| x.is_finite()));
    }
    let err = l.tracking_error();
    before.drain(..1100);
    (before, held, after, err)
}

#[test]
fn a_plant_that_ran_on_resumes_from_the_held_command_without_a_jump() {
    let (before, held, after, err) = resume_run(0.05);
    let (_, _, after0, err0) = resume_run(0.0);
    let normal = max_step(&before);
    let jump0 = max_abs_diff(&after0[0], &held);
    let step = max_step(&after[..100]);
    eprintln!("per-cycle change before the silence {normal:.2e} N m; first command after it, without the ramp: {jump0:.3} N m off the held one; with the ramp: the held one, then at most {step:.3} N m per cycle; tracking at the end {err:.2e} / {err0:.2e} rad");
    // Without the ramp the restart puts a jump of a third of the effort limit on the arm, far
    // beyond the command's ordinary change from one cycle to the next.
    assert!(jump0 > 2.0, "{jump0}");
    assert!(normal < jump0 / 100.0, "{normal} vs {jump0}");
    // With it: the held command first, then no step larger than an eighth of that jump.
    assert_eq!(after[0], held);
    assert!(step <= 0.12 * jump0, "{step} vs {jump0}");
    // Control resumed: tracking as before the silence.
    assert!(err < 1e-3 && err0 < 1e-3, "{err} {err0}");
}

/// Case IV to 1.2 s, 0.1 s (> max_dt_s = 0.05 s) of the plant alone on the last command, then
/// measurements again: that last command and the 101 commands after the gap.
fn gap_run(ramp_s: f64) -> (Vec<f64>, Vec<Vec<f64>>, f64) {
    let mut l = setup(Case::IV, ramp_s, 0.0);
    let mut last = Vec::new();
    for _ in 0..1200 {
        last = l.cycle();
    }
    // 0.1 s of stamps, but no tick of the node in between: never stale
    for _ in 0..100 * steps(&l.w) {
        l.w.step().unwrap();
    }
    let mut after = vec![l.cycle()];
    assert!(l.c.controller().output().reinitialised);
    for _ in 0..100 {
        after.push(l.cycle());
    }
    (last, after, l.tracking_error())
}

/// A gap longer than `max_dt_s` with no stale period in between (a caller that polls slowly,
/// a lost burst): the plant ran on the last control command, and the restart ramps from it.
#[test]
fn a_gap_the_plant_ran_through_ramps_from_the_last_command() {
    let (last, after, err) = gap_run(0.05);
    let (_, after0, _) = gap_run(0.0);
    let jump0 = max_abs_diff(&after0[0], &last);
    let step = max_step(&after);
    eprintln!("after a 0.1 s gap: without the ramp a jump of {jump0:.3} N m, with it the last command, then at most {step:.3} N m per cycle");
    assert!(jump0 > 0.1, "{jump0}");
    assert_eq!(after[0], last);
    assert!(step <= jump0 / 8.0, "{step} vs {jump0}");
    assert!(err < 1e-3, "{err}");
}

/// Case I's arms thrown at `v0` rad/s on every joint, 0.3 s without torque (frictionless),
/// then a new controller, with or without the measured velocity: the worst tracking error in
/// the last of 8 s, and the fastest joint velocity met.
fn catch(v0: f64, seeded: bool) -> (f64, f64) {
    let (mut w, mut c) = controller_setup(Case::I, 0.05, 0.0);
    let q0 = w.positions().to_vec();
    w.set_state(&q0, &vec![v0; q0.len()]).unwrap();
    w.set_command(&vec![0.0; q0.len()]).unwrap();
    for _ in 0..300 * steps(&w) {
        w.step().unwrap();
    }
    let (mut worst, mut fastest) = (0.0f64, 0.0f64);
    for k in 0..8000 {
        let q = w.measured_positions().to_vec();
        let v = w.velocities().to_vec();
        let e = c
            .update_measured(w.time(), &q, seeded.then_some(&v[..]))
            .unwrap()
            .effort
            .clone();
        w.set_command(&e).unwrap();
        for _ in 0..steps(&w) {
            w.step().unwrap();
        }
        fastest = fastest.max(w.velocities().iter().fold(0.0, |a, x| a.max(x.abs())));
        if k >= 7000 {
            worst = worst.max(max_abs_diff(w.positions(), &c.output().q_des));
        }
    }
    (worst, fastest)
}

#[test]
fn a_controller_started_on_a_swinging_arm_catches_it() {
    for v0 in [-8.0, 4.0, 8.0] {
        let (worst, fastest) = catch(v0, true);
        eprintln!("thrown at {v0} rad/s: worst tracking in the last second {worst:.2e} rad, fastest joint {fastest:.1} rad/s");
        assert!(worst < 1e-3, "thrown at {v0} rad/s: {worst} rad");
    }
    // Without the measured velocity θ̂2 starts at 0 and the same arm is lost (it spins).
    let (worst, fastest) = catch(8.0, false);
    eprintln!(
        "thrown at 8 rad/s, no velocity given: worst {worst:.1} rad, fastest {fastest:.1} rad/s"
    );
    assert!(worst > 1.0, "{worst}");
}
