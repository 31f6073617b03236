//! `smcspo bench`: wall-clock benchmarks on one core (best of several repeats, so that a
//! momentary disturbance of the machine does not count). criterion benches in `benches/` give
//! the same figures with statistics.

use serde::Serialize;
use smcspo_core::control::Controller;
use smcspo_core::model::pair::{self, Pairs};
use smcspo_core::model::{self, ChainData};
use smcspo_core::scenario::{self, RobotParams};
use smcspo_core::sim::{Integrator, World};
use std::hint::black_box;
use std::time::Instant;

/// Per-arm dynamics, one call each.
#[derive(Serialize, Debug)]
pub struct ArmBench {
    pub name: String,
    pub joints: usize,
    pub aba_ns: f64,
    pub rnea_ns: f64,
    pub crba_ns: f64,
    pub jacobian_ns: f64,
}

/// Two arms evaluated together (`model::pair`), against the same two one after the other:
/// forward kinematics and the ABA (the simulator), forward kinematics and M, h, J (the
/// controller), one call each for both arms.
#[derive(Serialize, Debug)]
pub struct PairBench {
    pub arms: [String; 2],
    pub joints: usize,
    pub fk_aba_ns: f64,
    pub fk_aba_two_arms_ns: f64,
    pub fk_mass_bias_jacobian_ns: f64,
    pub fk_mass_bias_jacobian_two_arms_ns: f64,
}

/// Whole-robot figures: the simulator step and the control cycle of every arm.
#[derive(Serialize, Debug)]
pub struct BenchResult {
    pub robot: String,
    pub scenario: String,
    pub joints: usize,
    pub arms: Vec<ArmBench>,
    pub pairs: Vec<PairBench>,
    pub sim_rk4_steps_per_s: f64,
    pub sim_semi_implicit_steps_per_s: f64,
    pub control_update_ns: f64,
    pub control_update_momentum_ns: f64,
    pub cpu: String,
    pub profile: &'static str,
}

/// Best time per call (ns) of `f` over `repeats` batches of `n` calls.
fn best_ns(n: usize, repeats: usize, mut f: impl FnMut(usize)) -> f64 {
    let mut best = f64::INFINITY;
    for _ in 0..repeats {
        let t = Instant::now();
        for i in 0..n {
            f(i);
        }
        best = best.min(t.elapsed().as_nanos() as f64 / n as f64);
    }
    best
}

fn cpu_name() -> String {
    std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .and_then(|l| l.split(':').nth(1))
                .map(|s| s.trim().to_string())
        })
        .unwrap_or_else(|| "unknown".into())
}

/// 64 configurations of `len` positions spread over the joints' ranges, and a velocity and a
/// torque for `k` joints (deterministic).
fn inputs(len: usize, k: usize) -> (Vec<Vec<f64>>, Vec<f64>, Vec<f64>) {
    let qs = (0..64)
        .map(|i| {
            (0..len)
                .map(|j| ((i * (j + 3)) as f64 * 0.37 + j as f64).sin() * 1.5)
                .collect()
        })
        .collect();
    let v = (0..k).map(|j| 0.3 - 0.1 * j as f64).collect();
    let tau = (0..k).map(|j| 0.1 * (j as f64 - 1.0)).collect();
    (qs, v, tau)
}

/// Benchmarks of preset `scenario`'s robot (or `robot`): the dynamics per arm, the simulator
/// step and the control cycle of the whole robot.
pub fn run_all(scenario_name: &str, robot: Option<&RobotParams>) -> Result<BenchResult, String> {
    let setup = scenario::setup(scenario_name, robot, None)?;
    let n = 200_000;
    let mut arms = Vec::new();
    for chain in &setup.model.chains {
        let k = chain.nv();
        let mut d = ChainData::new(chain);
        let (qs, v, tau) = inputs(k, k);
        arms.push(ArmBench {
            name: chain.name.clone(),
            joints: k,
            aba_ns: best_ns(n, 5, |i| {
                black_box(model::aba(chain, &mut d, &qs[i % 64], &v, &tau, None));
            }),
            rnea_ns: best_ns(n, 5, |i| {
                black_box(model::rnea(chain, &mut d, &qs[i % 64], &v, &tau, None));
            }),
            crba_ns: best_ns(n, 5, |i| {
                black_box(model::crba(chain, &mut d, &qs[i % 64]));
            }),
            jacobian_ns: best_ns(n, 5, |i| {
                black_box(model::jacobian(chain, &mut d, &qs[i % 64]));
            }),
        });
    }

    let mut pairs = Vec::new();
    for (pr, pd) in &mut Pairs::new(&setup.model.chains).pairs {
        let [a, b] = pr.arms;
        let (ca, cb) = (&setup.model.chains[a], &setup.model.chains[b]);
        let k = pr.nv();
        let (mut da, mut db) = (ChainData::new(ca), ChainData::new(cb));
        // Both arms' positions in one configuration.
        let (qs, v, tau) = inputs(2 * k, k);
        let (mut oa, mut ob) = (vec![0.0; k], vec![0.0; k]);
        let split = |i: usize| {
            let q = &qs[i % 64];
            [&q[..k], &q[k..]]
        };
        pairs.push(PairBench {
            arms: [ca.name.clone(), cb.name.clone()],
            joints: k,
            fk_aba_ns: best_ns(n, 5, |i| {
                pair::forward_kinematics_pair(pr, pd, split(i));
                pair::aba_pair(
                    pr,
                    pd,
                    [&v, &v],
                    [&tau, &tau],
                    [None, None],
                    [&mut oa, &mut ob],
                );
                black_box(&oa);
            }),
            fk_aba_two_arms_ns: best_ns(n, 5, |i| {
                let [qa, qb] = split(i);
                black_box(model::aba(ca, &mut da, qa, &v, &tau, None));
                black_box(model::aba(cb, &mut db, qb, &v, &tau, None));
            }),
            fk_mass_bias_jacobian_ns: best_ns(n, 5, |i| {
                pair::forward_kinematics_pair(pr, pd, split(i));
                pair::write_poses(pr, pd, 0, &mut da);
                pair::write_poses(pr, pd, 1, &mut db);
                pair::mass_bias_jacobian_pair(pr, pd, [&v, &v], [&mut da, &mut db]);
                black_box(&da.mass);
            }),
            fk_mass_bias_jacobian_two_arms_ns: best_ns(n, 5, |i| {
                let [qa, qb] = split(i);
                model::forward_kinematics(ca, &mut da, qa);
                model::mass_bias_jacobian_after_fk(ca, &mut da, &v);
                model::forward_kinematics(cb, &mut db, qb);
                model::mass_bias_jacobian_after_fk(cb, &mut db, &v);
                black_box(&db.mass);
            }),
        });
    }

    let steps_per_s = |integrator: Integrator| -> Result<f64, String> {
        let mut sim = setup.sim.clone();
        sim.integrator = integrator;
        let mut w = World::new(setup.model.clone(), sim).map_err(|e| e.to_string())?;
        // Hold the arms against gravity so the run stays in a realistic state.
        let mut g = Vec::new();
        for c in &setup.model.chains {
            let mut cd = ChainData::new(c);
            let o = g.len();
            g.extend(model::gravity(c, &mut cd, &w.positions()[o..o + c.nv()]).iter());
        }
        w.set_command(&g).map_err(|e| e.to_string())?;
        // Held by a constant torque the arms drift off their pose and, left long enough, some
        // robots swing into a divergence that freezes the world (whose steps then cost
        // nothing): start again every 2 s of simulated time, and count any failed step.
        let mut failed = 0u64;
        let ns = best_ns(100_000, 5, |i| {
            if i % 2000 == 0 {
                w.reset();
                let _ = w.set_command(&g);
            }
            failed += black_box(w.step()).is_err() as u64;
        });
        if failed > 0 {
            return Err(format!("bench: {failed} simulator steps failed"));
        }
        Ok(1e9 / ns)
    };
    let sim_rk4_steps_per_s = steps_per_s(Integrator::Rk4)?;
    let sim_semi_implicit_steps_per_s = steps_per_s(Integrator::SemiImplicit)?;

    // Measurements of a real run, replayed into the controller.
    let (mut world, _) = smcspo_core::closed_loop::build(&setup, &Default::default())?;
    let mut meas = Vec::new();
    let mut ctl =
        Controller::new(setup.model.clone(), setup.control.clone()).map_err(|e| e.to_string())?;
    for _ in 0..10_000 {
        let q = world.measured_positions().to_vec();
        let out = ctl.update(world.time(), &q).map_err(|e| e.to_string())?;
        world.set_command(&out.effort).map_err(|e| e.to_string())?;
        meas.push((world.time(), q));
        world.step().map_err(|e| e.to_string())?;
    }
    let time_updates = |ctl: &mut Controller| {
        best_ns(meas.len(), 5, |i| {
            // The replay restarts at i = 0; a backwards stamp re-initialises, which is rare.
            let (t, q) = &meas[i];
            let _ = black_box(ctl.update(*t, q));
        })
    };
    let control_update_ns = time_updates(&mut ctl);
    let mut mom = setup.control.clone();
    mom.estimator = smcspo_core::control::estimator::EstimatorKind::Momentum;
    let mut ctl_m = Controller::new(setup.model.clone(), mom).map_err(|e| e.to_string())?;
    let control_update_momentum_ns = time_updates(&mut ctl_m);

    Ok(BenchResult {
        robot: setup.model.robot_name.clone(),
        scenario: setup.name.clone(),
        joints: setup.model.nv(),
        arms,
        pairs,
        sim_rk4_steps_per_s,
        sim_semi_implicit_steps_per_s,
        control_update_ns,
        control_update_momentum_ns,
        cpu: cpu_name(),
        profile: if cfg!(debug_assertions) {
            "debug"
        } else {
            "release"
        },
    })
}
