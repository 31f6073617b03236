//! Simulator parameters: the shipped YAML equals the defaults, bad keys and values are rejected
//! with the full key path, scenario presets, and checks against the model.

use smcspo_core::model::{self, Model};
use smcspo_core::params::{Case, ParamError};
use smcspo_core::sim::{ExternalForce, PerJoint, SimError, SimParams, Start, World, HOME};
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
    assert_eq!(p.initial_positions["left"], HOME.to_vec());
    p.validate().unwrap();
    // An empty section, or none at all, gives the defaults too.
    assert_eq!(parse("sim: {}\n").unwrap(), SimParams::default());
    assert_eq!(parse("").unwrap(), SimParams::default());
}

#[test]
fn the_sim_starts_where_the_scenarios_references_start() {
    let p = SimParams::default();
    for case in Case::ALL {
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
            assert_eq!(p.initial_positions[arm][i - 1], q0, "{case}: {joint}");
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
        "sim:\n  external:\n    - arm: left\n      start: {time_s: 1.0, joint: left_joint_1}\n",
    );
    assert!(e.contains("time_s") && e.contains("joint"), "{e}");
    let e = err("sim:\n  external:\n    - start: {after_s: 1.0}\n");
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
            "sim:\n  contact: {radius: {left: 0}}\n",
            "test.yaml: sim.contact.radius.left: must be positive, got 0",
        ),
        (
            "sim:\n  initial_positions: {left: [0, .inf, 0]}\n",
            "test.yaml: sim.initial_positions.left[1]: must be finite, got inf",
        ),
        (
            "sim:\n  external: [{force: [0, .nan, 0]}]\n",
            "test.yaml: sim.external[0].force[1]: must be finite, got NaN",
        ),
        (
            "sim:\n  external: [{}, {ramp_s: -0.1}]\n",
            "test.yaml: sim.external[1].ramp_s: must be non-negative, got -0.1",
        ),
        (
            "sim:\n  external: [{start: {time_s: -1}}]\n",
            "test.yaml: sim.external[0].start.time_s: must be non-negative, got -1",
        ),
        (
            "sim:\n  external: [{duration_s: -1}]\n",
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
        ("iii", Case::III),
        (" IV ", Case::IV),
    ] {
        assert_eq!(s.parse::<Case>().unwrap(), c);
        assert_eq!(c.to_string().parse::<Case>().unwrap(), c);
    }
    let e = "V".parse::<Case>().unwrap_err();
    assert_eq!(
        e.to_string(),
        "case: must be one of I, II, III, IV, got 'V'"
    );
    let c: Case = serde_yaml_ng::from_str("III").unwrap();
    assert_eq!(c, Case::III);
    assert!(serde_yaml_ng::from_str::<Case>("5").is_err());

    let i = SimParams::for_case(Case::I);
    assert!(!i.contact.enabled && i.external.is_empty());
    let ii = SimParams::for_case(Case::II);
    assert!(!ii.contact.enabled);
    assert_eq!(ii.external, vec![ExternalForce::default()]);
    let f = &ii.external[0];
    assert_eq!(f.arm, "both");
    assert_eq!(f.force, [0.0, 0.0, -2.0]);
    assert_eq!(f.ramp_s, 0.2);
    assert_eq!(
        f.start,
        Start::Joint {
            joint: "{arm}_joint_1".into(),
            above_rad: 36.5f64.to_radians()
        }
    );
    for c in [Case::III, Case::IV] {
        let p = SimParams::for_case(c);
        assert!(p.contact.enabled && p.external.is_empty());
    }
    // with_case keeps everything else.
    let mut base = SimParams {
        dt: 0.0005,
        ..SimParams::default()
    };
    base.external.push(ExternalForce::default());
    let p = base.clone().with_case(Case::III);
    assert_eq!(p.dt, 0.0005);
    assert!(p.external.is_empty());
    // All four build a world.
    for c in Case::ALL {
        World::new(dual_arm(), SimParams::for_case(c)).unwrap();
    }
}

fn world_err(p: SimParams) -> String {
    match World::new(dual_arm(), p) {
        Err(SimError::Param(e)) => e.to_string(),
        Err(e) => panic!("not a parameter error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn names_and_lengths_are_checked_against_the_model() {
    let mut p = SimParams::default();
    p.initial_positions.insert("middle".into(), vec![0.0; 3]);
    assert_eq!(
        world_err(p),
        "sim.initial_positions.middle: no arm 'middle' in the model (arms: left, right)"
    );
    let mut p = SimParams::default();
    p.initial_positions.insert("left".into(), vec![0.0; 2]);
    assert_eq!(
        world_err(p),
        "sim.initial_positions.left: expected 3 values, got 2"
    );
    let mut p = SimParams::default();
    p.friction.viscous = PerJoint::List(vec![0.1; 4]);
    assert_eq!(
        world_err(p),
        "sim.friction.viscous: expected a scalar, 6 values (all joints) or 3 per arm, got 4"
    );
    let mut p = SimParams::for_case(Case::III);
    p.contact.radius.insert("third".into(), 0.01);
    assert!(world_err(p).starts_with("sim.contact.radius.third: no arm 'third'"));
    let mut p = SimParams::default();
    p.external.push(ExternalForce {
        arm: "lft".into(),
        ..ExternalForce::default()
    });
    assert!(world_err(p).starts_with("sim.external[0].arm: no arm 'lft'"));
    let mut p = SimParams::default();
    p.external.push(ExternalForce {
        start: Start::Joint {
            joint: "{arm}_joint_9".into(),
            above_rad: 0.1,
        },
        ..ExternalForce::default()
    });
    assert_eq!(
        world_err(p),
        "sim.external[0].start.joint: no joint 'left_joint_9' in the model"
    );
    // Per-arm and per-model lists are both accepted; a missing arm starts at home.
    let mut p = SimParams::default();
    p.friction.viscous = PerJoint::List(vec![0.1, 0.2, 0.3]);
    p.friction.coulomb = PerJoint::List(vec![0.0; 6]);
    p.initial_positions.remove("right");
    let w = World::new(dual_arm(), p).unwrap();
    assert_eq!(&w.positions()[3..], &HOME);
    // Friction given in YAML as a scalar or a list.
    let p = parse("sim:\n  friction: {viscous: 0.1, coulomb: [0.01, 0.02, 0.03]}\n").unwrap();
    assert_eq!(p.friction.viscous, PerJoint::Scalar(0.1));
    assert_eq!(p.friction.coulomb, PerJoint::List(vec![0.01, 0.02, 0.03]));
}
