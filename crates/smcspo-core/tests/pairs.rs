//! Arms with as many joints evaluated two at a time (`model::pair`). The simulator: a paired
//! arm moves as it does alone, to the bit. The controller: when a locked joint moves or a
//! payload is set, the pairs' inertias follow the model's, so that the controller gives what
//! one built on the changed model gives, to the bit.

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

/// Three arms on one base: `a` and `c` have three joints (one of `c`'s prismatic where `a` has a
/// revolute one), `b` two; so `a` and `c` are paired across `b`, which runs alone.
const THREE_ARMS: &str = r#"<robot name="three">
  <link name="base"/>
  <link name="a1"><inertial><origin xyz="0.1 0.02 -0.03" rpy="0.3 0.2 0.1"/><mass value="1.2"/>
    <inertia ixx="0.02" ixy="0.001" ixz="-0.002" iyy="0.03" iyz="0.0015" izz="0.025"/></inertial></link>
  <link name="a2"><inertial><origin xyz="0.05 -0.1 0.2"/><mass value="0.8"/>
    <inertia ixx="0.01" ixy="0" ixz="0.001" iyy="0.015" iyz="0" izz="0.012"/></inertial></link>
  <link name="a3"><inertial><origin xyz="0 0.1 0.05"/><mass value="0.5"/>
    <inertia ixx="0.004" ixy="0" ixz="0" iyy="0.005" iyz="0" izz="0.006"/></inertial></link>
  <link name="b1"><inertial><origin xyz="0 0.1 0"/><mass value="2.0"/>
    <inertia ixx="0.05" ixy="0" ixz="0" iyy="0.04" iyz="0" izz="0.03"/></inertial></link>
  <link name="b2"><inertial><origin xyz="0.2 0 0"/><mass value="1.0"/>
    <inertia ixx="0.01" ixy="0.002" ixz="0" iyy="0.02" iyz="0" izz="0.02"/></inertial></link>
  <link name="c1"><inertial><origin xyz="0 0 0.1" rpy="0.1 0 0"/><mass value="1.5"/>
    <inertia ixx="0.03" ixy="0" ixz="0" iyy="0.03" iyz="0" izz="0.01"/></inertial></link>
  <link name="c2"><inertial><origin xyz="0.1 0 0.1"/><mass value="0.7"/>
    <inertia ixx="0.003" ixy="0" ixz="0" iyy="0.004" iyz="0.0005" izz="0.005"/></inertial></link>
  <link name="c3"><inertial><origin xyz="0 0 0.05" rpy="0 0.3 0"/><mass value="0.4"/>
    <inertia ixx="0.001" ixy="0" ixz="0" iyy="0.001" iyz="0" izz="0.002"/></inertial></link>
  <link name="c_tip"/>
  <joint name="ja1" type="revolute"><parent link="base"/><child link="a1"/>
    <origin xyz="0.1 0.2 0.3" rpy="0.2 -0.3 0.4"/><axis xyz="0 0 1"/><limit effort="50" velocity="5"/></joint>
  <joint name="ja2" type="revolute"><parent link="a1"/><child link="a2"/>
    <origin xyz="0.3 0 0.05" rpy="1.2 0 0"/><axis xyz="1 1 0"/><limit effort="50" velocity="5"/></joint>
  <joint name="ja3" type="revolute"><parent link="a2"/><child link="a3"/>
    <origin xyz="0 0.25 0" rpy="0 0.6 0"/><axis xyz="0 0.6 0.8"/><limit effort="50" velocity="5"/></joint>
  <joint name="jb1" type="revolute"><parent link="base"/><child link="b1"/>
    <origin xyz="-0.1 -0.2 0.3"/><axis xyz="0 1 0"/><limit effort="50" velocity="5"/></joint>
  <joint name="jb2" type="revolute"><parent link="b1"/><child link="b2"/>
    <origin xyz="0 0 0.3" rpy="0.3 0 0"/><axis xyz="0 0 1"/><limit effort="50" velocity="5"/></joint>
  <joint name="jc1" type="revolute"><parent link="base"/><child link="c1"/>
    <origin xyz="0.5 0 0.5" rpy="0 0.2 0"/><axis xyz="1 0 0"/><limit effort="50" velocity="5"/></joint>
  <joint name="jc2" type="prismatic"><parent link="c1"/><child link="c2"/>
    <origin xyz="0 0 0.3"/><axis xyz="0 0.6 0.8"/><limit lower="-0.2" upper="0.2" effort="50" velocity="5"/></joint>
  <joint name="jc3" type="revolute"><parent link="c2"/><child link="c3"/>
    <origin xyz="0.1 0.1 0" rpy="0 0 0.7"/><axis xyz="0 0 1"/><limit effort="50" velocity="5"/></joint>
  <joint name="jct" type="fixed"><parent link="c3"/><child link="c_tip"/><origin xyz="0 0 0.1"/></joint>
</robot>"#;

/// Arms on one base move independently: arm `c` simulated with the other two (paired with `a`
/// across `b`) follows, to the bit, arm `c` simulated alone (the scalar code), with wrenches on
/// its tip and on an inner link (the per-arm poses written when they are read).
#[test]
fn a_paired_arm_moves_as_it_does_alone() {
    use smcspo_core::model::{build, GRAVITY};
    use smcspo_core::sim::{ExternalForce, ForceFrame, SimParams, Start, World};
    let three = build(
        "three.urdf",
        THREE_ARMS,
        &[("a", "a3"), ("b", "b2"), ("c", "c_tip")],
        GRAVITY,
    )
    .unwrap();
    let alone = build("three.urdf", THREE_ARMS, &[("c", "c_tip")], GRAVITY).unwrap();
    let mut p = SimParams::default();
    p.noise.enabled = false;
    for (link, frame, force, start) in [
        ("c_tip", ForceFrame::World, [1.0, -2.0, 3.0], 0.1),
        ("c2", ForceFrame::Link, [0.5, 0.5, -1.0], 0.2),
    ] {
        p.external.push(ExternalForce {
            link: link.into(),
            frame,
            point: [0.01, 0.02, 0.0],
            force,
            torque: [0.1, 0.0, -0.2],
            start: Start::Time { time_s: start },
            ramp_s: 0.05,
            duration_s: Some(0.3),
        });
    }
    let mut w3 = World::new(three, p.clone()).unwrap();
    let mut w1 = World::new(alone, p).unwrap();
    let off = 5; // a's 3 joints and b's 2 come first.
    assert_eq!(w1.positions(), &w3.positions()[off..]);
    for k in 0..800 {
        w3.step().unwrap();
        w1.step().unwrap();
        assert_eq!(w1.positions(), &w3.positions()[off..], "step {k}: q");
        assert_eq!(w1.velocities(), &w3.velocities()[off..], "step {k}: v");
        assert_eq!(
            w1.truth().external_torque,
            &w3.truth().external_torque[off..],
            "step {k}: true external torque"
        );
    }
}
