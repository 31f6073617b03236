//! Identification against a plant whose truth is known: the paper's arm with the issue's
//! friction, link-3 masses 10 % heavier and 0.1 kg at each end effector (all merged into the
//! plant's own model; the controller and the fit keep the URDF's). The fit must find the
//! friction and the payload that explain the torques, and the controller given them must
//! estimate as on a plant equal to its model.

mod common;

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::control::estimator::EstimatorKind;
use smcspo_core::identify::{self, Excitation, IdentifyOptions};
use smcspo_core::metrics::{compute_metrics, Metrics};
use smcspo_core::model::{Model, Payload};
use smcspo_core::scenario;
use smcspo_core::sim::World;

/// The plant's extra bodies: per arm, 10 % of link 3 (its own centre of mass and inertia) and
/// 0.1 kg 1 cm beyond the end effector.
fn plant_bodies(model: &Model) -> Vec<Payload> {
    let mut out = Vec::new();
    for c in &model.chains {
        let mut tenth = *c.bodies.last().unwrap();
        tenth.mass *= 0.1;
        tenth.inertia_com *= 0.1;
        let link3 = model
            .link_names()
            .find(|l| l.ends_with("link_3") && l.starts_with(&c.name))
            .unwrap()
            .to_string();
        out.push(Payload::from_inertia(link3, &tenth));
        out.push(Payload {
            link: c.tip_link.clone(),
            mass: 0.1,
            com: [0.01, 0.0, 0.0],
            inertia: [1e-5, 0.0, 0.0, 1e-5, 0.0, 1e-5],
        });
    }
    out
}

use common::issue_friction as friction;

#[test]
fn identification_finds_the_friction_and_the_payload() {
    let setup = scenario::setup("I", None, None).unwrap();
    let mut sim = setup.sim.clone();
    sim.noise.enabled = false;
    sim.friction = friction();
    let mut plant = setup.model.clone();
    plant
        .set_payloads(&plant_bodies(&setup.model), "plant")
        .unwrap();
    let mut world = World::new(plant, sim).unwrap();
    let mut control = setup.control.clone();
    control.reference.clear();
    let mut ctl = smcspo_core::control::Controller::new(setup.model.clone(), control).unwrap();
    let q0 = world.positions().to_vec();
    let traj = identify::excitation(&setup.model, &q0, 20.0, 0.5);
    let rec = identify::record(&mut world, &mut ctl, &traj, 20.0, 1).unwrap();
    let fit = identify::identify(&setup.model, &rec, &IdentifyOptions::default()).unwrap();
    println!("{}", fit.to_yaml("test"));
    for j in 0..6 {
        assert!(
            fit.residual_after[j] < 0.1 * fit.residual_before[j],
            "{fit:?}"
        );
    }
    assert_eq!(fit.friction.velocity_scale, 0.05);
    for (v, c) in fit
        .friction
        .viscous
        .values()
        .iter()
        .zip(fit.friction.coulomb.values())
    {
        assert!((v - 0.05).abs() < 0.005, "viscous {v}");
        assert!((c - 0.1).abs() < 0.01, "coulomb {c}");
    }
    assert_eq!(fit.payload.len(), 2);
}

/// The paper's arm on the shipped plant-error overlay (`params/plants/plant_error.yaml`: its own
/// URDF with link 3 10 % heavier and 0.1 kg at each tip, and the issue's friction), no noise.
fn plant_error(case: &str) -> scenario::Setup {
    let overlay = smcspo_core::data::package_dir().join("params/plants/plant_error.yaml");
    scenario::setup(case, None, Some(&overlay)).unwrap()
}

fn figures(setup: &scenario::Setup, estimator: EstimatorKind) -> Metrics {
    let opts = LoopOptions {
        estimator: Some(estimator),
        noise: Some(false),
        ..LoopOptions::default()
    };
    compute_metrics(&closed_loop::run(setup, &opts).unwrap()).unwrap()
}

/// What `smcspo identify --scenario I --params params/plants/plant_error.yaml` and then
/// `smcspo scenario {I,IV} --compensation` do: before the fit, case IV's estimate is far off and
/// free motion shows a false force; with the fitted friction and payload, case IV's torque and
/// wrench NRMSE are within 0.10 and the free-motion force within 0.2 N, both estimators.
#[test]
fn identified_compensation_meets_the_targets_on_the_plant_error_overlay() {
    let ex = Excitation {
        duration_s: 20.0,
        amplitude_rad: 0.5,
        noise: Some(false),
    };
    let (rec, _) = identify::excite(&plant_error("I"), &ex).unwrap();
    let fit =
        identify::identify(&plant_error("I").model, &rec, &IdentifyOptions::default()).unwrap();
    for est in [EstimatorKind::Spo, EstimatorKind::Momentum] {
        let (mut iv, mut i) = (plant_error("IV"), plant_error("I"));
        let before = (figures(&iv, est), figures(&i, est));
        for s in [&mut iv, &mut i] {
            s.control.friction = fit.friction.clone();
            s.control.payload = fit.payload.clone();
        }
        let after = (figures(&iv, est), figures(&i, est));
        let show = |m: &(Metrics, Metrics)| {
            (
                m.0.torque_nrmse.unwrap(),
                m.0.wrench_nrmse.unwrap(),
                m.1.free_peak_wrench_n.unwrap(),
            )
        };
        let (b, a) = (show(&before), show(&after));
        println!("{est:?}: IV torque, wrench NRMSE, I free peak (N): before {b:?}, after {a:?}");
        assert!(b.0 > 0.3 && b.1 > 0.3 && b.2 > 1.0, "{est:?}: before {b:?}");
        assert!(
            a.0 <= 0.10 && a.1 <= 0.10 && a.2 <= 0.2,
            "{est:?}: after {a:?}"
        );
    }
}

/// A recording in which the arm did not move (an excitation never run) says so per joint, and
/// the excitation's does not.
#[test]
fn a_recording_at_rest_is_said_not_to_excite_the_joints() {
    let setup = plant_error("I");
    for (amplitude, expect) in [(0.0, true), (0.5, false)] {
        let ex = Excitation {
            duration_s: 5.0,
            amplitude_rad: amplitude,
            noise: Some(false),
        };
        let (rec, _) = identify::excite(&setup, &ex).unwrap();
        let fit = identify::identify(&setup.model, &rec, &IdentifyOptions::default()).unwrap();
        for j in setup.model.joint_names() {
            let said = fit
                .notes
                .iter()
                .any(|n| n.starts_with(&format!("{j}: hardly moved")));
            assert_eq!(said, expect, "amplitude {amplitude}, {j}: {:?}", fit.notes);
        }
    }
}
