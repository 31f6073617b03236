//! Criterion benchmarks of the hot paths: the rigid-body algorithms on one arm, a physics step
//! of the dual-arm world with each integrator, and one controller cycle.
//!
//! `cargo bench --bench dynamics` (add `-- --quick` for a short run).

use std::hint::black_box;
use std::time::{Duration, Instant};

use criterion::{criterion_group, criterion_main, Criterion};
use smcspo_core::model::{self, ChainData};
use smcspo_core::params::Case;
use smcspo_core::scenario::{self, Setup};
use smcspo_core::sim::{Integrator, World};

const Q: [f64; 3] = [0.3, -0.5, 0.7];
const V: [f64; 3] = [0.2, -0.1, 0.4];
const TAU: [f64; 3] = [0.5, 0.2, 0.1];

fn setup() -> Setup {
    scenario::setup(Case::IV.as_str(), None, None).expect("case IV setup")
}

fn bench_model(c: &mut Criterion) {
    let setup = setup();
    let i = setup.model.chain_index("left").expect("left arm");
    let chain = &setup.model.chains[i];
    let mut data = ChainData::new(chain);
    let mut g = c.benchmark_group("model/left");
    g.bench_function("aba", |b| {
        b.iter(|| {
            model::aba(
                chain,
                &mut data,
                black_box(&Q),
                black_box(&V),
                black_box(&TAU),
                None,
            )[0]
        })
    });
    g.bench_function("rnea", |b| {
        b.iter(|| {
            model::rnea(
                chain,
                &mut data,
                black_box(&Q),
                black_box(&V),
                black_box(&TAU),
                None,
            )[0]
        })
    });
    g.bench_function("crba", |b| {
        b.iter(|| model::crba(chain, &mut data, black_box(&Q))[(0, 0)])
    });
    g.bench_function("jacobian", |b| {
        b.iter(|| model::jacobian(chain, &mut data, black_box(&Q))[(0, 0)])
    });
    g.finish();
}

/// `World::step` with the command holding the initial pose against gravity. The world is reset
/// (outside the timed region) every `CHUNK` steps so that every sample sees the same regime.
fn bench_world(c: &mut Criterion) {
    const CHUNK: u64 = 2000;
    let setup = setup();
    let mut g = c.benchmark_group("sim/world_step");
    for (name, integrator) in [
        ("rk4", Integrator::Rk4),
        ("semi_implicit", Integrator::SemiImplicit),
    ] {
        let mut params = setup.sim.clone();
        params.integrator = integrator;
        let mut world = World::new(setup.model.clone(), params).expect("world");
        // Gravity compensation at the initial positions, arm after arm.
        let q0 = world.initial_positions().to_vec();
        let mut hold = Vec::with_capacity(q0.len());
        let mut o = 0;
        for chain in &setup.model.chains {
            let n = chain.nv();
            let mut d = ChainData::new(chain);
            hold.extend(model::gravity(chain, &mut d, &q0[o..o + n]).iter());
            o += n;
        }
        g.bench_function(name, |b| {
            b.iter_custom(|iters| {
                let mut total = Duration::ZERO;
                let mut done = 0;
                while done < iters {
                    world.reset();
                    world.set_command(&hold).expect("command");
                    let chunk = (iters - done).min(CHUNK);
                    let start = Instant::now();
                    for _ in 0..chunk {
                        black_box(world.step()).expect("step");
                    }
                    total += start.elapsed();
                    done += chunk;
                }
                total
            })
        });
    }
    g.finish();
}

/// One `Controller::update` on slowly varying positions with 1 ms stamps.
fn bench_controller(c: &mut Criterion) {
    let setup = setup();
    let mut ctl = smcspo_core::control::Controller::new(setup.model.clone(), setup.control.clone())
        .expect("controller");
    let world = World::new(setup.model.clone(), setup.sim.clone()).expect("world");
    let q0 = world.initial_positions().to_vec();
    let mut q = q0.clone();
    let mut k: u64 = 0;
    c.bench_function("control/update", |b| {
        b.iter(|| {
            k += 1;
            let t = k as f64 * 1e-3;
            for (j, (qj, q0j)) in q.iter_mut().zip(&q0).enumerate() {
                *qj = q0j + 0.1 * (0.5 * t + 0.3 * j as f64).sin();
            }
            ctl.update(black_box(t), black_box(&q))
                .expect("update")
                .effort[0]
        })
    });
}

criterion_group!(benches, bench_model, bench_world, bench_controller);
criterion_main!(benches);
