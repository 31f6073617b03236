//! The controller evaluates arms with as many joints two at a time (`model::pair`): when a
//! locked joint moves or a payload is set, the pairs' inertias must follow the model's, so that
//! the controller gives what one built on the changed model gives, to the bit.

use smcspo_core::control::Controller;
use smcspo_core::model::{Model, Payload};
use smcspo_core::scenario::{self, Setup};

/// The efforts and estimates of `cycles` control cycles on the same measurements for every
/// controller (the initial pose with a slow sine on every joint).
fn run(c: &mut Controller, q0: &[f64], cycles: usize) -> Vec<(Vec<f64>, Vec<f64>)> {
    (0..cycles)
        .map(|k| {
            let t = k as f64 * 1e-3;
            let q: Vec<f64> = q0
                .iter()
                .enumerate()
                .map(|(j, q)| q + 0.05 * (20.0 * t + 0.3 * j as f64).sin())
                .collect();
            let o = c.update(t, &q).unwrap();
            (o.effort.clone(), o.tau_ext.clone())
        })
        .collect()
}

fn baxter() -> (Setup, Vec<f64>) {
    let setup = scenario::setup("baxter", None, None).unwrap();
    let q0 =
        smcspo_core::sim::initial_positions(&setup.model, &setup.sim.initial_positions).unwrap();
    (setup, q0)
}

#[test]
fn paired_arms_follow_a_locked_joint_that_moves() {
    let (setup, q0) = baxter();
    let model: &Model = &setup.model;
    // A finger (a leader, carried by an arm) moved from where the model holds it.
    let (i, l) = model
        .locked
        .iter()
        .enumerate()
        .find(|(_, l)| l.arm.is_some() && l.mimic.is_none() && l.limits.upper > l.limits.lower)
        .expect("Baxter's grippers have locked finger joints");
    let q1 = l.position + 0.5 * (l.limits.upper - l.position);
    let mut moved = Controller::new(model.clone(), setup.control.clone()).unwrap();
    assert!(moved.set_locked(i, q1), "{} to {q1}", l.name);
    let mut m1 = model.clone();
    m1.set_locked_at(i, q1).unwrap();
    let mut built = Controller::new(m1, setup.control.clone()).unwrap();
    let out = run(&mut moved, &q0, 300);
    assert!(
        out == run(&mut built, &q0, 300),
        "{} moved: not the built model's",
        l.name
    );
    // The change is seen at all: a controller left at the old position differs.
    let mut stale = Controller::new(model.clone(), setup.control.clone()).unwrap();
    assert!(
        out != run(&mut stale, &q0, 300),
        "moving {} changes M",
        l.name
    );
}

#[test]
fn paired_arms_follow_a_payload_set_while_running() {
    let (setup, q0) = baxter();
    let payload: Vec<Payload> = setup
        .model
        .chains
        .iter()
        .map(|c| Payload {
            link: c.tip_link.clone(),
            mass: 0.4,
            com: [0.0, 0.0, 0.05],
            inertia: [1e-4, 0.0, 0.0, 1e-4, 0.0, 1e-4],
        })
        .collect();
    let mut set = Controller::new(setup.model.clone(), setup.control.clone()).unwrap();
    set.set_compensation(setup.control.friction.clone(), payload.clone())
        .unwrap();
    let mut params = setup.control.clone();
    params.payload = payload;
    let mut built = Controller::new(setup.model.clone(), params).unwrap();
    let out = run(&mut set, &q0, 300);
    assert!(out == run(&mut built, &q0, 300));
    let mut without = Controller::new(setup.model.clone(), setup.control.clone()).unwrap();
    assert!(out != run(&mut without, &q0, 300));
}
