//! Runs N RK4 steps of a preset's world (default case IV) held by the gravity torques of its
//! initial pose, started again every 2000 steps, as `smcspo bench` times it; for instruction
//! counting (callgrind) independent of machine load: `sim_steps [N] [PRESET]`.
use smcspo_core::model::{self, ChainData};
use smcspo_core::scenario;
use smcspo_core::sim::World;

fn main() {
    let n: usize = std::env::args()
        .nth(1)
        .and_then(|s| s.parse().ok())
        .unwrap_or(0);
    let preset = std::env::args().nth(2).unwrap_or_else(|| "IV".into());
    let setup = scenario::setup(&preset, None, None).expect("setup");
    let mut w = World::new(setup.model.clone(), setup.sim.clone()).expect("world");
    let mut g = Vec::new();
    for c in &setup.model.chains {
        let mut d = ChainData::new(c);
        let o = g.len();
        g.extend(model::gravity(c, &mut d, &w.positions()[o..o + c.nv()]).iter());
    }
    for i in 0..n {
        if i % 2000 == 0 {
            w.reset();
            w.set_command(&g).expect("command");
        }
        std::hint::black_box(w.step()).expect("step");
    }
}
