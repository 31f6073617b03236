//! Runs N control cycles on recorded measurements of a preset (default case IV), for
//! instruction counting (callgrind, `perf stat -e instructions`) independent of machine load:
//! `control_cycles [N] [PRESET]`.
use smcspo_core::closed_loop;
use smcspo_core::control::Controller;
use smcspo_core::params::Case;
use smcspo_core::scenario;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let preset = std::env::args()
        .nth(2)
        .unwrap_or_else(|| Case::IV.as_str().into());
    let setup = scenario::setup(&preset, None, None).expect("setup");
    let (mut world, mut ctl) = closed_loop::build(&setup, &Default::default()).expect("build");
    let mut meas = Vec::with_capacity(8000);
    for _ in 0..8000 {
        let q = world.measured_positions().to_vec();
        let out = ctl.update(world.time(), &q).expect("update");
        world.set_command(&out.effort).expect("command");
        meas.push((world.time(), q));
        world.step().expect("step");
    }
    let mut ctl = Controller::new(setup.model.clone(), setup.control.clone()).expect("controller");
    for i in 0..n {
        let (t, q) = &meas[i % meas.len()];
        let t = t + (i / meas.len()) as f64 * 10.0;
        std::hint::black_box(ctl.update(t, q).expect("update"));
    }
}
