//! Plants that are not the model (issue 13): the plant's own URDF, joint friction with its
//! Stribeck term, actuator dynamics (lag, ripple) and encoder models (quantization, white
//! noise); each input's refusals with the message it gives, and the ground truth unaffected.

use smcspo_core::friction::FrictionModel;
use smcspo_core::model::{self, Model};
use smcspo_core::params::ParamError;
use smcspo_core::sim::{plant_model, Case, PerJoint, SimError, SimParams, World};
use smcspo_core::supervise::{SimEvent, SimLoop, SimLoopParams, SimSink};
use std::path::PathBuf;

const HOME: [f64; 3] = [
    -std::f64::consts::FRAC_PI_2,
    std::f64::consts::FRAC_PI_2,
    -std::f64::consts::FRAC_PI_4,
];

fn root() -> PathBuf {
    smcspo_core::data::source_dir()
}

fn load(file: &str) -> Model {
    model::load_file(
        &root().join(file),
        &[("left", "left_ee"), ("right", "right_ee")],
        model::GRAVITY,
    )
    .unwrap()
}

fn dual_arm() -> Model {
    load("urdf/dual_arm.urdf")
}

/// Case I's world (home, no contact), noise off.
fn quiet() -> SimParams {
    let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
    p.noise.enabled = false;
    p
}

fn yaml_err(text: &str) -> String {
    SimParams::from_yaml_str("test.yaml", text)
        .unwrap_err()
        .to_string()
}

fn world_err(model: Model, p: SimParams) -> String {
    match World::new(model, p) {
        Err(SimError::Param(e)) => e.to_string(),
        Err(e) => panic!("not a parameter error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

fn plant_err(p: &SimParams) -> String {
    match plant_model(&dual_arm(), p) {
        Err(SimError::Param(ParamError { key, reason })) => format!("{key}: {reason}"),
        Err(e) => panic!("not a parameter error: {e}"),
        Ok(_) => panic!("accepted"),
    }
}

#[test]
fn range_refusals_name_the_key() {
    let cases = [
        (
            "sim:\n  actuator: {time_constant_s: [0.005, 0.005, -0.001]}\n",
            "test.yaml: sim.actuator.time_constant_s[2]: must be non-negative, got -0.001",
        ),
        (
            "sim:\n  actuator: {time_constant_s: -1}\n",
            "test.yaml: sim.actuator.time_constant_s: must be non-negative, got -1",
        ),
        (
            "sim:\n  actuator: {time_constant_s: .nan}\n",
            "test.yaml: sim.actuator.time_constant_s: must be finite, got NaN",
        ),
        (
            "sim:\n  actuator: {ripple: {amplitude: [0.0, -0.01, 0.0]}}\n",
            "test.yaml: sim.actuator.ripple.amplitude[1]: must be non-negative, got -0.01",
        ),
        (
            "sim:\n  actuator: {ripple: {per_turn: 0}}\n",
            "test.yaml: sim.actuator.ripple.per_turn: must be positive, got 0",
        ),
        (
            "sim:\n  encoder: {counts_per_turn: 1}\n",
            "test.yaml: sim.encoder.counts_per_turn: must be at least 2 (or null: no quantization), got 1",
        ),
        (
            "sim:\n  encoder: {counts_per_turn: 0}\n",
            "test.yaml: sim.encoder.counts_per_turn: must be at least 2 (or null: no quantization), got 0",
        ),
        (
            "sim:\n  encoder: {resolution_m: 0.0}\n",
            "test.yaml: sim.encoder.resolution_m: must be positive, got 0",
        ),
        (
            "sim:\n  encoder: {white_noise_rad: -1e-5}\n",
            "test.yaml: sim.encoder.white_noise_rad: must be non-negative, got -0.00001",
        ),
        (
            "sim:\n  plant_urdf: ''\n",
            "test.yaml: sim.plant_urdf: must name a URDF file (leave it out, or null, for a plant equal to the model)",
        ),
    ];
    for (yaml, want) in cases {
        assert_eq!(yaml_err(yaml), want, "{yaml}");
    }
    // Misspelt keys and a count that is not a whole number are parse errors naming the key.
    let e = yaml_err("sim:\n  actuator: {time_constant: 0.005}\n");
    assert!(e.contains("unknown field `time_constant`"), "{e}");
    let e = yaml_err("sim:\n  encoder: {counts_per_turn: -4}\n");
    assert!(e.contains("sim.encoder.counts_per_turn"), "{e}");
    let e = yaml_err("sim:\n  actuator: {ripple: {amplitud: 0.1}}\n");
    assert!(e.contains("unknown field `amplitud`"), "{e}");
    // The issue's values parse, and a time constant below dt is accepted.
    let p = SimParams::from_yaml_str(
        "t.yaml",
        "sim:\n  actuator: {time_constant_s: 0.0001, ripple: {amplitude: 0.01, per_turn: 6}}\n  encoder: {counts_per_turn: 131072, white_noise_rad: 1e-5}\n",
    )
    .unwrap();
    assert_eq!(p.actuator.time_constant_s, PerJoint::Scalar(1e-4));
    assert_eq!(p.encoder.counts_per_turn, Some(1 << 17));
    World::new(dual_arm(), p).unwrap();
}

/// One revolute and one prismatic joint (a slider on a swinging link).
const SLIDER: &str = r#"<robot name="slider">
  <link name="world"/>
  <link name="l1"><inertial><mass value="1"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <link name="l2"><inertial><mass value="0.5"/><inertia ixx="0.01" ixy="0" ixz="0" iyy="0.01" iyz="0" izz="0.01"/></inertial></link>
  <joint name="j1" type="revolute"><parent link="world"/><child link="l1"/><axis xyz="0 1 0"/>
    <limit lower="-3" upper="3" effort="10" velocity="5"/></joint>
  <joint name="j2" type="prismatic"><parent link="l1"/><child link="l2"/><origin xyz="0.2 0 0"/><axis xyz="1 0 0"/>
    <limit lower="-0.1" upper="0.1" effort="10" velocity="1"/></joint>
</robot>"#;

#[test]
fn refusals_against_the_model() {
    let mut p = SimParams::default();
    p.actuator.time_constant_s = PerJoint::List(vec![0.005; 4]);
    assert_eq!(
        world_err(dual_arm(), p),
        "sim.actuator.time_constant_s: expected a scalar, 6 values (all joints) or 3 per arm, got 4"
    );
    let mut p = SimParams::default();
    p.actuator.ripple.amplitude = PerJoint::List(vec![0.0; 5]);
    assert_eq!(
        world_err(dual_arm(), p),
        "sim.actuator.ripple.amplitude: expected a scalar, 6 values (all joints) or 3 per arm, got 5"
    );
    let slider = || model::build("slider.urdf", SLIDER, &[("a", "l2")], model::GRAVITY).unwrap();
    let mut p = SimParams::default();
    p.actuator.ripple.amplitude = PerJoint::List(vec![0.01, 0.01]);
    assert_eq!(
        world_err(slider(), p),
        "sim.actuator.ripple.amplitude: joint 'j2' is prismatic: ripple is per revolution, give it 0"
    );
    let mut p = SimParams::default();
    p.encoder.counts_per_turn = Some(4096);
    assert_eq!(
        world_err(slider(), p.clone()),
        "sim.encoder.counts_per_turn: joint 'j2' is prismatic: give its resolution in sim.encoder.resolution_m (m)"
    );
    // With a resolution in m both joints are quantized, each to its own step.
    p.encoder.resolution_m = Some(1e-3);
    p.noise.enabled = false;
    let mut w = World::new(slider(), p).unwrap();
    w.set_state(&[0.3001, 0.01234], &[0.0, 0.0]).unwrap();
    let d = std::f64::consts::TAU / 4096.0;
    assert_eq!(w.measured_positions()[0], (0.3001 / d).round() * d);
    assert_eq!(w.measured_positions()[1], 0.012);
    assert_eq!(w.positions(), &[0.3001, 0.01234]);
}

fn tmp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("smcspo_plants_{tag}_{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

#[test]
fn plant_urdf_refusals() {
    // A relative name that no data directory has: every place looked is named.
    let mut p = SimParams {
        plant_urdf: Some("urdf/no_such_plant.urdf".into()),
        ..SimParams::default()
    };
    let e = plant_err(&p);
    assert!(
        e.starts_with("sim.plant_urdf: urdf/no_such_plant.urdf: not found in ")
            && e.contains(&format!(
                "{} (source tree)",
                root().canonicalize().unwrap().display()
            )),
        "{e}"
    );
    // An absolute path that does not exist.
    let dir = tmp_dir("refuse");
    let missing = dir.join("missing.urdf");
    p.plant_urdf = Some(missing.clone());
    let e = plant_err(&p);
    assert!(
        e.starts_with(&format!(
            "sim.plant_urdf: {}: cannot read: ",
            missing.display()
        )),
        "{e}"
    );
    // Joints that differ: a renamed joint, a missing tip link, a joint of another kind.
    let text = std::fs::read_to_string(root().join("urdf/dual_arm.urdf")).unwrap();
    let renamed = dir.join("renamed.urdf");
    std::fs::write(&renamed, text.replace("right_joint_2", "right_elbow")).unwrap();
    p.plant_urdf = Some(renamed.clone());
    assert_eq!(
        plant_err(&p),
        format!(
            "sim.plant_urdf: {}: arm 'right' joint 2 (from the root) is 'right_elbow' (Revolute) \
             in the plant but 'right_joint_2' (Revolute) in the model ({}): the plant must have \
             the model's joints, in the same order",
            renamed.display(),
            dual_arm().source
        )
    );
    let no_tip = dir.join("no_tip.urdf");
    std::fs::write(&no_tip, text.replace("\"left_ee\"", "\"left_hand\"")).unwrap();
    p.plant_urdf = Some(no_tip);
    let e = plant_err(&p);
    assert!(
        e.starts_with("sim.plant_urdf: ") && e.contains("left_ee"),
        "{e}"
    );
    let kind = dir.join("kind.urdf");
    let i = text
        .find("<joint name=\"left_joint_3\" type=\"revolute\">")
        .unwrap();
    let mut k = text.clone();
    k.replace_range(
        i..i + 44,
        "<joint name=\"left_joint_3\" type=\"prismatic\">",
    );
    std::fs::write(&kind, k).unwrap();
    p.plant_urdf = Some(kind);
    let e = plant_err(&p);
    assert!(
        e.contains("arm 'left' joint 3 (from the root) is 'left_joint_3' (Prismatic) in the plant but 'left_joint_3' (Revolute)"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}

#[test]
fn the_plant_urdf_is_the_models_joints_with_heavier_hands() {
    let model = dual_arm();
    // Unset: the model itself.
    let same = plant_model(&model, &SimParams::default()).unwrap();
    assert_eq!(
        same.chains[0].bodies[2].mass,
        model.chains[0].bodies[2].mass
    );
    let p = SimParams {
        plant_urdf: Some("urdf/dual_arm_plant_error.urdf".into()),
        ..quiet()
    };
    let plant = plant_model(&model, &p).unwrap();
    assert_eq!(plant.joint_names(), model.joint_names());
    for (c, m) in plant.chains.iter().zip(&model.chains) {
        assert_eq!(c.tip_link, m.tip_link);
        // Links 1, 2 the same; link 3 10 % heavier plus the 0.1 kg payload merged into it.
        for b in 0..2 {
            assert_eq!(c.bodies[b].mass, m.bodies[b].mass);
        }
        assert!((c.bodies[2].mass - (1.1 * 0.343085 + 0.1)).abs() < 1e-9);
    }
    // The world integrates the plant: at home the model's gravity torques do not hold it, yet
    // the true external torque stays zero (the environment applies nothing).
    let mut w = World::new(plant, p).unwrap();
    let mut d = model::ChainData::new(&model.chains[0]);
    let g = model::gravity(&model.chains[0], &mut d, &HOME)
        .as_slice()
        .to_vec();
    w.set_command(&[g.clone(), g].concat()).unwrap();
    for _ in 0..200 {
        w.step().unwrap();
        assert!(w.truth().external_torque.iter().all(|&t| t == 0.0));
    }
    let sag = w.positions()[2] - HOME[2];
    assert!(
        sag < -1e-3,
        "the heavier hand sags under the model's gravity torque: {sag}"
    );
}

/// Energy of the free arm under friction alone changes by the work friction does,
/// `ΔE = ∫ τ_f · q̇ dt`; with a Stribeck term only, that is the Stribeck term's work.
#[test]
fn the_stribeck_term_acts_in_the_world() {
    let run = |stribeck: f64| {
        let mut p = quiet();
        p.friction.stribeck = PerJoint::Scalar(stribeck);
        p.friction.stribeck_velocity = 0.5;
        p.friction.velocity_scale = 0.05;
        let fm: FrictionModel = p.friction.resolve("f", &[3, 3]).unwrap();
        let mut w = World::new(dual_arm(), p).unwrap();
        let q = [HOME, HOME].concat();
        w.set_state(&q, &[0.3, -0.2, 0.4, -0.3, 0.2, 0.1]).unwrap();
        let e0 = w.energy();
        let power = |w: &World| -> f64 {
            let t = &w.truth().friction_torque;
            for (j, (&tj, &v)) in t.iter().zip(w.velocities()).enumerate() {
                assert_eq!(tj, fm.torque(j, v), "the truth's friction is the model's");
            }
            t.iter().zip(w.velocities()).map(|(t, v)| t * v).sum()
        };
        let (mut work, mut p0) = (0.0, power(&w));
        for _ in 0..300 {
            w.step().unwrap();
            let p1 = power(&w);
            work += 0.5 * (p0 + p1) * w.dt();
            p0 = p1;
        }
        (w.energy() - e0, work)
    };
    let (de, work) = run(0.05);
    assert!(work < -1e-3, "Stribeck friction dissipates: {work} J");
    assert!(
        (de - work).abs() < 1e-3 * work.abs(),
        "ΔE {de} J vs friction work {work} J"
    );
    let (de0, work0) = run(0.0);
    assert_eq!(work0, 0.0);
    assert!(de0.abs() < 1e-3 * work.abs(), "without it: ΔE {de0} J");
}

#[test]
fn a_lagged_actuator_follows_the_command_exactly_and_resets() {
    let tc = 0.005;
    let mut p = quiet();
    p.actuator.time_constant_s = PerJoint::List(vec![tc, 0.0, tc]);
    let mut w = World::new(dual_arm(), p).unwrap();
    let cmd = [0.5, -0.3, 0.2, -0.4, 0.1, 0.3];
    w.set_command(&cmd).unwrap();
    // Nothing acts yet on the lagged joints; the ideal ones apply the command at once.
    assert_eq!(
        w.truth().applied_effort,
        vec![0.0, -0.3, 0.0, 0.0, 0.1, 0.0]
    );
    for k in 1..=20 {
        w.step().unwrap();
        let s = 1.0 - (-(k as f64) * w.dt() / tc).exp();
        for (j, (&a, &c)) in w.truth().applied_effort.iter().zip(&cmd).enumerate() {
            let want = if j % 3 == 1 { c } else { c * s };
            assert!(
                (a - want).abs() < 1e-14,
                "step {k} joint {j}: {a} vs {want}"
            );
        }
        assert_eq!(w.actuator_torque(), w.truth().applied_effort.as_slice());
        assert_eq!(w.command(), &cmd);
    }
    // set_state keeps the actuator's output (it is not part of (q, v)); reset zeroes it.
    let held = w.actuator_torque().to_vec();
    let q = w.positions().to_vec();
    w.set_state(&q, &[0.0; 6]).unwrap();
    assert_eq!(w.actuator_torque(), held.as_slice());
    w.reset();
    assert!(w.actuator_torque().iter().all(|&a| a == 0.0));
    assert!(w.truth().applied_effort.iter().all(|&a| a == 0.0));
}

/// Final state after `duration` with a step command, for a time constant and a step.
fn lag_run(tc: f64, dt: f64, duration: f64) -> Vec<f64> {
    let mut p = quiet();
    p.dt = dt;
    p.actuator.time_constant_s = PerJoint::Scalar(tc);
    let mut w = World::new(dual_arm(), p).unwrap();
    w.set_command(&[0.6, -0.4, 0.3, 0.2, 0.5, -0.3]).unwrap();
    let n = (duration / dt).round() as usize;
    for _ in 0..n {
        w.step().unwrap();
    }
    [w.positions(), w.velocities()].concat()
}

fn max_diff(a: &[f64], b: &[f64]) -> f64 {
    a.iter()
        .zip(b)
        .map(|(a, b)| (a - b).abs())
        .fold(0.0, f64::max)
}

#[test]
fn the_lag_is_integrated_consistently_with_rk4() {
    // At T = 5 ms the stages see the lag's exact output: halving dt shrinks the error about 16
    // times (against dt/8 as the reference): RK4 stays fourth order.
    let reference = lag_run(0.005, 1.25e-4, 0.3);
    let e = |dt: f64| max_diff(&lag_run(0.005, dt, 0.3), &reference);
    let (e1, e2) = (e(1e-3), e(5e-4));
    let order = (e1 / e2).log2();
    assert!(order > 3.5, "order {order} ({e1} → {e2})");
    // For any time constant, also far below dt (where sampling τ_a at the step's start would
    // lose a sixth of each step's torque change), the error at dt = 1 ms is of the size of the
    // ideal actuator's own, and small against what the lag changes in the motion.
    let ideal_err = max_diff(&lag_run(0.0, 1e-3, 0.3), &lag_run(0.0, 1.25e-5, 0.3));
    let ideal = lag_run(0.0, 1.25e-5, 0.3);
    for tc in [1e-5, 1e-4, 5e-4, 1e-3, 5e-3] {
        let fine = lag_run(tc, 1.25e-5, 0.3);
        let err = max_diff(&lag_run(tc, 1e-3, 0.3), &fine);
        let effect = max_diff(&fine, &ideal);
        assert!(
            err < 4.0 * ideal_err && err < 0.01 * effect,
            "T = {tc}: error {err} (ideal actuator's {ideal_err}), lag's effect {effect}"
        );
    }
    // Semi-implicit Euler takes the lag's mean over the step: first order, and for T far
    // below dt as good as with the ideal actuator.
    let semi = |tc: f64, dt: f64| {
        let mut p = quiet();
        p.dt = dt;
        p.integrator = smcspo_core::sim::Integrator::SemiImplicit;
        p.actuator.time_constant_s = PerJoint::Scalar(tc);
        let mut w = World::new(dual_arm(), p).unwrap();
        w.set_command(&[0.6, -0.4, 0.3, 0.2, 0.5, -0.3]).unwrap();
        for _ in 0..(0.3 / dt).round() as usize {
            w.step().unwrap();
        }
        [w.positions(), w.velocities()].concat()
    };
    let d = max_diff(&semi(1e-6, 1e-3), &semi(0.0, 1e-3));
    assert!(d < 1e-4, "{d}");
}

#[test]
fn ripple_adds_to_the_applied_torque_and_not_to_the_truths_external_torque() {
    let mut p = quiet();
    p.actuator.ripple.amplitude = PerJoint::List(vec![0.02, 0.0, 0.01]);
    p.actuator.ripple.per_turn = 6.0;
    let mut w = World::new(dual_arm(), p).unwrap();
    let cmd = [0.1, 0.2, 0.3, 0.0, 0.0, 0.0];
    w.set_command(&cmd).unwrap();
    for _ in 0..100 {
        w.step().unwrap();
        let q = w.positions();
        let amp = [0.02, 0.0, 0.01, 0.02, 0.0, 0.01];
        for j in 0..6 {
            let want = cmd[j] + amp[j] * (6.0 * q[j]).sin();
            assert_eq!(w.truth().applied_effort[j], want, "joint {j}");
        }
        assert!(w.truth().external_torque.iter().all(|&t| t == 0.0));
    }
    // At home, sin(6 q) of joint 1 (−π/2) is 0 and of joint 3 (−π/4) is 1: after a reset the
    // applied torque is the ripple alone.
    w.reset();
    let a = &w.truth().applied_effort;
    assert!(a[0].abs() < 1e-15 && (a[2] - 0.01).abs() < 1e-15, "{a:?}");
}

/// Records what the simulator's loop publishes (the nodes' `joint_states.effort`).
#[derive(Default)]
struct Effort(Vec<(f64, Vec<f64>)>);

impl SimSink for Effort {
    fn state(&mut self, w: &World) {
        self.0.push((w.time(), w.truth().applied_effort.clone()));
    }
    fn truth(&mut self, _: &World) {}
    fn event(&mut self, _: SimEvent<'_>) {}
}

#[test]
fn joint_states_effort_is_the_actuators_output() {
    let tc = 0.005;
    let mut p = quiet();
    p.actuator.time_constant_s = PerJoint::Scalar(tc);
    let w = World::new(dual_arm(), p).unwrap();
    let mut sim = SimLoop::new(
        w,
        SimLoopParams {
            lockstep: true,
            steps_per_publish: 2,
            ..Default::default()
        },
    );
    let mut sink = Effort::default();
    sim.start(0.0, &mut sink);
    let cmd = [0.5; 6];
    for k in 0..5 {
        sim.on_command(k as f64, &cmd, &mut sink).unwrap();
    }
    // Each state: the torque that acts at its time, not the command.
    assert_eq!(sink.0.len(), 6);
    for (t, e) in &sink.0 {
        let want = 0.5 * (1.0 - (-t / tc).exp());
        assert!(e.iter().all(|x| (x - want).abs() < 1e-14), "t {t}: {e:?}");
    }
    assert!(sink.0[5].1[0] < 0.5 * 0.9);
}

#[test]
fn encoders_quantize_and_add_white_noise_to_the_measured_positions_only() {
    let counts = 1u64 << 17;
    let d = std::f64::consts::TAU / counts as f64;
    let mut p = quiet();
    p.encoder.counts_per_turn = Some(counts);
    let mut w = World::new(dual_arm(), p).unwrap();
    w.set_command(&[0.3, -0.2, 0.1, 0.0, 0.2, -0.1]).unwrap();
    for _ in 0..500 {
        w.step().unwrap();
        for (&m, &q) in w.measured_positions().iter().zip(w.positions()) {
            assert_eq!(m, (q / d).round() * d);
            assert!((m - q).abs() <= 0.5 * d + 1e-15);
        }
    }
    // White noise: independent of the held noise (its own stream), of the given spread,
    // reproducible, not re-drawn by set_state.
    let sigma = 2e-5;
    let make = |white: f64| {
        let mut p = smcspo_core::scenario::preset_sim(Case::I).unwrap();
        assert!(p.noise.enabled);
        p.encoder.white_noise_rad = white;
        World::new(dual_arm(), p).unwrap()
    };
    let (mut a, mut b, mut c) = (make(0.0), make(sigma), make(sigma));
    let (mut sum, mut sq, mut n) = (0.0, 0.0, 0.0);
    for _ in 0..2000 {
        for w in [&mut a, &mut b, &mut c] {
            w.step().unwrap();
        }
        assert_eq!(a.positions(), b.positions(), "the truth is unaffected");
        assert_eq!(b.measured_positions(), c.measured_positions());
        for (mb, ma) in b.measured_positions().iter().zip(a.measured_positions()) {
            let x = mb - ma;
            assert!(x.abs() < 6.0 * sigma, "{x}: the held noise differs");
            sum += x;
            sq += x * x;
            n += 1.0;
        }
    }
    let mean = sum / n;
    let sd = (sq / n - mean * mean).sqrt();
    assert!(mean.abs() < 4.0 * sigma / n.sqrt(), "mean {mean}");
    assert!((sd / sigma - 1.0).abs() < 0.05, "std dev {sd}");
    let before = b.measured_positions().to_vec();
    let (q, v) = (b.positions().to_vec(), b.velocities().to_vec());
    b.set_state(&q, &v).unwrap();
    assert_eq!(b.measured_positions(), before.as_slice());
}

/// The overlay params/plants/plant_error.yaml on case I: the world integrates the plant's
/// URDF with friction while the controller keeps the model; the true external torque stays
/// zero (nothing touches the arms) and the estimate shows the plant error, far above what the
/// same run on the exact plant shows.
#[test]
fn the_plant_error_overlay_shows_in_the_estimate_not_in_the_truth() {
    use smcspo_core::closed_loop::{build, run, LoopOptions};
    let overlay = root().join("params/plants/plant_error.yaml");
    let exact = smcspo_core::scenario::setup("I", None, None).unwrap();
    let setup = smcspo_core::scenario::setup("I", None, Some(&overlay)).unwrap();
    assert_eq!(
        setup.sim.plant_urdf.as_deref(),
        Some(std::path::Path::new("urdf/dual_arm_plant_error.urdf"))
    );
    assert_eq!(setup.sim.friction.viscous, PerJoint::Scalar(0.05));
    let opts = LoopOptions {
        noise: Some(false),
        duration_s: Some(3.0),
        ..Default::default()
    };
    let (world, ctl) = build(&setup, &opts).unwrap();
    let hand = |m: &Model| m.chains[0].bodies[2].mass;
    assert!((hand(world.model()) - (1.1 * 0.343085 + 0.1)).abs() < 1e-9);
    assert_eq!(hand(ctl.model()), 0.343085);
    let peak = |s: &smcspo_core::scenario::Setup| {
        let r = run(s, &opts).unwrap();
        let mut peak = 0.0f64;
        for x in r.samples.iter().filter(|x| x.t >= 1.0) {
            assert!(x.tau_ext_true.iter().all(|&t| t == 0.0));
            peak = x.tau_ext_est.iter().fold(peak, |p, t| p.max(t.abs()));
        }
        peak
    };
    let (p_exact, p_plant) = (peak(&exact), peak(&setup));
    assert!(
        p_plant > 0.05 && p_plant > 5.0 * p_exact,
        "peak |τ̂_ext| after 1 s: {p_plant} N m on the plant, {p_exact} N m on the model"
    );
}
