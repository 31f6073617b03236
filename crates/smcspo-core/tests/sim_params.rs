//! Simulator parameters: the shipped YAML equals the defaults, bad keys and values are rejected
//! with the full key path, scenario presets, and checks against the model.

use smcspo_core::model::{self, Model};
use smcspo_core::params::{Case, ParamError};
use smcspo_core::sim::{ExternalForce, ForceFrame, PerJoint, SimError, SimParams, Start, World};

/// The paper's arm at home (params/scenarios/*.yaml).
const HOME: [f64; 3] = [
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
];

use std::path::PathBuf;

fn root() -> PathBuf {
    smcspo_core::data::source_dir()
}

fn dual_arm() -> Model {
    let path = root().join("urdf/dual_arm.urdf");
    model::load_file(
        &path,
        &[("left", "left_ee"), ("right", "right_ee")],
        model::GRAVITY,
    )
    .unwrap()
}

fn parse(text: &str) -> Result<SimParams, ParamError> {
    SimParams::from_yaml_str("test.yaml", text)
}

fn err(text: &str) -> String {
    parse(text).unwrap_err().to_string()
}

#[test]
fn shipped_yaml_is_the_defaults() {
    let p = SimParams::load(&root().join("params/sim.yaml")).unwrap();
    assert_eq!(p, SimParams::default());
    assert_eq!(p.dt, 0.001);
    assert_eq!(p.noise.amplitude_rad, 0.0013962634);
    assert!((p.noise.amplitude_rad - 0.08f64.to_radians()).abs() < 1e-11);
    assert!(
        p.initial_positions.is_empty(),
        "no robot's names in the defaults"
    );
    p.validate().unwrap();
    // An empty section, or none at all, gives the defaults too.
    assert_eq!(parse("sim: {}\n").unwrap(), SimParams::default());
    assert_eq!(parse("").unwrap(), SimParams::default());
}

#[test]
fn the_sim_starts_where_the_scenarios_references_start() {
    for case in Case::ALL {
        let p = smcspo_core::scenario::preset_sim(case).unwrap();
        let path = root().join(format!("params/scenarios/{case}.yaml"));
        let Ok(text) = std::fs::read_to_string(&path) else {
            continue;
        };
        let v: serde_yaml_ng::Value = serde_yaml_ng::from_str(&text).unwrap();
        let Some(refs) = v["scenario"]["reference"].as_mapping() else {
            continue;
        };
        for (joint, r) in refs {
            let joint = joint.as_str().unwrap();
            let Some(q0) = r["initial_rad"].as_f64() else {
                continue;
            };
            let (arm, idx) = joint.rsplit_once("_joint_").unwrap();
            let i: usize = idx.parse().unwrap();
            assert_eq!(
                p.initial_positions[arm].values()[i - 1],
                q0,
                "{case}: {joint}"
            );
            assert_eq!(p.initial_positions[arm].values(), HOME, "{case}: {arm}");
        }
    }
}

#[test]
fn unknown_keys_are_errors_naming_the_key_and_line() {
    let e = err("sim:\n  contact:\n    stifness: 3\n");
    assert!(e.starts_with("test.yaml: "), "{e}");
    assert!(e.contains("stifness") && e.contains("sim.contact"), "{e}");
    assert!(e.contains("line 3"), "{e}");
    let e = err("sim:\n  dt: 0.001\n  noize: {}\n");
    assert!(e.contains("noize") && e.contains("line 3"), "{e}");
    let e = err("simulation:\n  dt: 0.001\n");
    assert!(e.contains("unknown top-level key `simulation`"), "{e}");
    let e = err(
        "sim:\n  external:\n    - link: left_ee\n      start: {time_s: 1.0, joint: left_joint_1}\n",
    );
    assert!(e.contains("time_s") && e.contains("joint"), "{e}");
    let e = err("sim:\n  external:\n    - link: left_ee\n      start: {after_s: 1.0}\n");
    assert!(e.contains("after_s"), "{e}");
    let e = err("sim:\n  integrator: euler\n");
    assert!(e.contains("euler") && e.contains("rk4"), "{e}");
}

#[test]
fn out_of_range_values_name_the_full_key() {
    let cases = [
        (
            "sim:\n  contact:\n    stiffness: -3\n",
            "test.yaml: sim.contact.stiffness: must be positive, got -3",
        ),
        (
            "sim:\n  dt: 0.02\n",
            "test.yaml: sim.dt: must be at most 0.01 s, got 0.02",
        ),
        (
            "sim:\n  dt: 0\n",
            "test.yaml: sim.dt: must be positive, got 0",
        ),
        (
            "sim:\n  dt: .nan\n",
            "test.yaml: sim.dt: must be finite, got NaN",
        ),
        (
            "sim:\n  noise: {hold_s: 0}\n",
            "test.yaml: sim.noise.hold_s: must be positive, got 0",
        ),
        (
            "sim:\n  noise: {amplitude_rad: -1}\n",
            "test.yaml: sim.noise.amplitude_rad: must be non-negative, got -1",
        ),
        (
            "sim:\n  friction: {viscous: [0.1, -0.2, 0.0]}\n",
            "test.yaml: sim.friction.viscous[1]: must be non-negative, got -0.2",
        ),
        (
            "sim:\n  friction: {coulomb: -1}\n",
            "test.yaml: sim.friction.coulomb: must be non-negative, got -1",
        ),
        (
            "sim:\n  friction: {velocity_scale: 0}\n",
            "test.yaml: sim.friction.velocity_scale: must be positive, got 0",
        ),
        (
            "sim:\n  contact: {exponent: 5}\n",
            "test.yaml: sim.contact.exponent: must be in [1, 3], got 5",
        ),
        (
            "sim:\n  contact: {damping: -1}\n",
            "test.yaml: sim.contact.damping: must be non-negative, got -1",
        ),
        (
            "sim:\n  contact: {pairs: [{a: l, b: r, radius_a: 0, radius_b: 1}]}\n",
            "test.yaml: sim.contact.pairs[0].radius_a: must be positive, got 0",
        ),
        (
            "sim:\n  initial_positions: {left: [0, .inf, 0]}\n",
            "test.yaml: sim.initial_positions.left[1]: must be finite, got inf",
        ),
        (
            "sim:\n  external: [{link: l, force: [0, .nan, 0]}]\n",
            "test.yaml: sim.external[0].force[1]: must be finite, got NaN",
        ),
        (
            "sim:\n  external: [{link: l}, {link: l, ramp_s: -0.1}]\n",
            "test.yaml: sim.external[1].ramp_s: must be non-negative, got -0.1",
        ),
        (
            "sim:\n  external: [{link: l, start: {time_s: -1}}]\n",
            "test.yaml: sim.external[0].start.time_s: must be non-negative, got -1",
        ),
        (
            "sim:\n  external: [{link: l, duration_s: -1}]\n",
            "test.yaml: sim.external[0].duration_s: must be non-negative, got -1",
        ),
    ];
    for (yaml, want) in cases {
        assert_eq!(err(yaml), want, "{yaml}");
    }
    // validate() directly, without a file.
    let mut p = SimParams::default();
    p.contact.stiffness = -3.0;
    assert_eq!(
        p.validate().unwrap_err().to_string(),
        "sim.contact.stiffness: must be positive, got -3"
    );
}

#[test]
fn load_errors_name_the_file() {
    let dir = std::env::temp_dir().join(format!("smcspo_sim_params_{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let f = dir.join("bad.yaml");
    std::fs::write(&f, "sim:\n  contact:\n    stiffness: -3\n").unwrap();
    let e = SimParams::load(&f).unwrap_err().to_string();
    assert!(
        e.starts_with(&f.display().to_string())
            && e.ends_with("sim.contact.stiffness: must be positive, got -3"),
        "{e}"
    );
    let e = SimParams::load(&dir.join("missing.yaml"))
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("missing.yaml") && e.contains("cannot read"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn cases_parse_and_presets_apply() {
    for (s, c) in [
        ("I", Case::I),
        ("II", Case::II),
        ("ii_FORCE", Case::IIForce),
        ("iii", Case::III),
        (" IV ", Case::IV),
    ] {
        assert_eq!(s.parse::<Case>().unwrap(), c);
        assert_eq!(c.to_string().parse::<Case>().unwrap(), c);
    }
    let e = "V".parse::<Case>().unwrap_err();
    assert_eq!(
        e.to_string(),
        "case: must be one of I, II, II_force, III, IV, got 'V'"
    );
    let c: Case = serde_yaml_ng::from_str("III").unwrap();
    assert_eq!(c, Case::III);
    assert!(serde_yaml_ng::from_str::<Case>("5").is_err());

    let i = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    assert!(!i.contact.enabled && i.external.is_empty());
    // II: the paper's torque at each joint 3, from when the reference of joint 1 has moved
    // 36.5°: r(t) = 45°(1 − (1 + x + x²/2)e^{−x}), x = t/1.12 s, is 36.5° at 4.8930 s.
    let ii = smcspo_core::scenario::preset_sim(Case::II).unwrap();
    assert!(!ii.contact.enabled && ii.external.is_empty());
    assert_eq!(ii.joint_torques.len(), 2);
    for (d, arm) in ii.joint_torques.iter().zip(["left", "right"]) {
        assert_eq!(d.joint, format!("{arm}_joint_3"));
        assert_eq!(d.torque, -0.4);
        assert_eq!(d.ramp_s, 0.2);
        let Start::Time { time_s } = d.start else {
            panic!("{:?}", d.start)
        };
        let x = time_s / 1.12;
        let r = 45f64.to_radians() * (1.0 - (1.0 + x + 0.5 * x * x) * (-x).exp());
        assert!((r - 36.5f64.to_radians()).abs() < 1e-9, "{time_s}: {r}");
        assert!((time_s - 4.893).abs() < 5e-4, "{time_s}");
    }
    let ii = smcspo_core::scenario::preset_sim(Case::IIForce).unwrap();
    assert!(!ii.contact.enabled && ii.joint_torques.is_empty());
    assert_eq!(ii.external.len(), 2);
    for (f, arm) in ii.external.iter().zip(["left", "right"]) {
        assert_eq!(f.link, format!("{arm}_ee"));
        assert_eq!(f.frame, ForceFrame::Link);
        assert_eq!(f.force, [0.0, 0.0, -2.0]);
        assert_eq!(f.ramp_s, 0.2);
        assert_eq!(
            f.start,
            Start::Joint {
                joint: format!("{arm}_joint_1"),
                above_rad: 36.5f64.to_radians()
            }
        );
    }
    for c in [Case::III, Case::IV] {
        let p = smcspo_core::scenario::preset_sim(c).unwrap();
        assert!(p.contact.enabled && p.external.is_empty());
        assert_eq!(p.contact.pairs.len(), 1);
    }
    // All of them build a world.
    for c in Case::ALL {
        World::new(dual_arm(), smcspo_core::scenario::preset_sim(c).unwrap()).unwrap();
    }
}

fn world_err(p: SimParams) -> String {
    match World::new(dual_arm(), p) {
        Err(SimError::Param(e)) => e.to_string(),
        Err(e) => panic!("not a parameter error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

fn ext(link: &str) -> ExternalForce {
    ExternalForce {
        link: link.into(),
        frame: ForceFrame::Link,
        point: [0.0; 3],
        force: [0.0, 0.0, -2.0],
        torque: [0.0; 3],
        start: Start::Time { time_s: 0.0 },
        ramp_s: 0.0,
        duration_s: None,
    }
}

#[test]
fn names_and_lengths_are_checked_against_the_model() {
    let mut p = SimParams::default();
    p.initial_positions
        .insert("middle".into(), PerJoint::List(vec![0.0; 3]));
    assert_eq!(
        world_err(p),
        "sim.initial_positions.middle: no arm or joint 'middle' in the model (arms: left, right)"
    );
    let mut p = SimParams::default();
    p.initial_positions
        .insert("left".into(), PerJoint::List(vec![0.0; 2]));
    assert_eq!(
        world_err(p),
        "sim.initial_positions.left: arm 'left' has 3 joints, got 2 values"
    );
    let mut p = SimParams::default();
    p.initial_positions
        .insert("left_joint_2".into(), PerJoint::List(vec![0.0; 2]));
    assert_eq!(
        world_err(p),
        "sim.initial_positions.left_joint_2: a joint takes one value, not a list"
    );
    let mut p = SimParams::default();
    p.locked_joints.insert("left_joint_2".into(), 0.1);
    assert!(world_err(p)
        .starts_with("sim.locked_joints.left_joint_2: 'left_joint_2' is not a locked joint"),);
    let mut p = SimParams::default();
    p.friction.viscous = PerJoint::List(vec![0.1; 4]);
    assert_eq!(
        world_err(p),
        "sim.friction.viscous: expected a scalar, 6 values (all joints) or 3 per arm, got 4"
    );
    let mut p = smcspo_core::scenario::preset_sim(Case::III).unwrap();
    p.contact.pairs[0].b = "third_ee".into();
    assert_eq!(
        world_err(p),
        "sim.contact.pairs[0].b: no link 'third_ee' in the model"
    );
    let mut p = smcspo_core::scenario::preset_sim(Case::III).unwrap();
    p.contact.pairs[0].b = "left_link_3".into();
    assert!(world_err(p).contains("carried by the same body"));
    let mut p = SimParams::default();
    p.external.push(ext("lft_ee"));
    assert_eq!(
        world_err(p),
        "sim.external[0].link: no link 'lft_ee' in the model"
    );
    let mut p = SimParams::default();
    p.external.push(ext("world"));
    assert!(world_err(p).contains("is fixed to the world"));
    let mut p = SimParams::default();
    p.external.push(ExternalForce {
        start: Start::Joint {
            joint: "left_joint_9".into(),
            above_rad: 0.1,
        },
        ..ext("left_ee")
    });
    assert_eq!(
        world_err(p),
        "sim.external[0].start.joint: no joint 'left_joint_9' in the model's arms"
    );
    let mut p = SimParams::default();
    p.joint_torques.push(smcspo_core::sim::JointTorque {
        joint: "left_joint_4".into(),
        torque: 0.1,
        start: Start::Time { time_s: 0.0 },
        ramp_s: 0.0,
        duration_s: None,
    });
    assert_eq!(
        world_err(p),
        "sim.joint_torques[0].joint: no joint 'left_joint_4' in the model's arms"
    );
    // Per-arm and per-model lists are both accepted; joints not given start at 0 clamped into
    // their limits, joints given by name at their value.
    let mut p = SimParams::default();
    p.friction.viscous = PerJoint::List(vec![0.1, 0.2, 0.3]);
    p.friction.coulomb = PerJoint::List(vec![0.0; 6]);
    p.initial_positions
        .insert("left".into(), PerJoint::List(HOME.to_vec()));
    p.initial_positions
        .insert("right_joint_2".into(), PerJoint::Scalar(0.5));
    let w = World::new(dual_arm(), p).unwrap();
    assert_eq!(&w.positions()[..3], &HOME);
    let m = dual_arm();
    let expect: Vec<f64> = m.chains[1]
        .joints
        .iter()
        .map(|j| {
            if j.name == "right_joint_2" {
                0.5
            } else {
                0.0f64.clamp(j.limits.lower, j.limits.upper)
            }
        })
        .collect();
    assert_eq!(&w.positions()[3..], expect.as_slice());
    // Friction given in YAML as a scalar or a list.
    let p = parse("sim:\n  friction: {viscous: 0.1, coulomb: [0.01, 0.02, 0.03]}\n").unwrap();
    assert_eq!(p.friction.viscous, PerJoint::Scalar(0.1));
    assert_eq!(p.friction.coulomb, PerJoint::List(vec![0.01, 0.02, 0.03]));
}
