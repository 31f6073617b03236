//! A real robot's preset in closed loop: Baxter's two 7-joint arms (`params/scenarios/baxter.yaml`,
//! fingers and head locked), exact model, no noise, held to issue 11's targets: torque and
//! wrench NRMSE ≤ 0.05, lag ≤ 30 ms, and in free motion no force estimate beyond 2 % of the
//! applied wrench's peak (after the release, two observer lags are left out: the estimate's
//! decay is lag, which the lag metric counts).

use smcspo_core::closed_loop::{self, LoopOptions};
use smcspo_core::metrics::compute_metrics;
use smcspo_core::scenario;

#[test]
fn baxter_meets_the_targets() {
    let setup = scenario::setup("baxter", None, None).unwrap();
    assert_eq!(setup.model.nv(), 14);
    let locked: Vec<&str> = setup.model.locked.iter().map(|l| l.name.as_str()).collect();
    assert!(locked.contains(&"l_gripper_r_finger_joint") && locked.contains(&"head_pan"));
    let run = closed_loop::run(
        &setup,
        &LoopOptions {
            noise: Some(false),
            ..Default::default()
        },
    )
    .unwrap();
    let m = compute_metrics(&run).unwrap();
    eprintln!("{}", serde_json::to_string(&m).unwrap());
    assert!(m.torque_nrmse.unwrap() <= 0.05, "{m:?}");
    assert!(m.wrench_nrmse.unwrap() <= 0.05, "{m:?}");
    assert!(m.lag_s.unwrap() <= 0.03, "{m:?}");
    let norm = |w: &smcspo_core::model::Wrench<smcspo_core::model::LinkFrame>| w.force.norm();
    let peak = run
        .samples
        .iter()
        .map(|s| norm(&s.wrench_true[0]))
        .fold(0.0f64, f64::max);
    assert!(
        (peak - 116f64.sqrt()).abs() < 1e-9,
        "the preset's 10.8 N: {peak}"
    );
    // The release ends at 4.8 s; 2 lags later the estimate must be back to free motion.
    let mut free_peak = 0.0f64;
    for s in &run.samples {
        let loaded = s
            .wrench_true
            .iter()
            .any(|w| w.force.norm() > 0.0 || w.torque.norm() > 0.0);
        if s.t < 1.0 || loaded || (4.8..4.85).contains(&s.t) {
            continue;
        }
        for w in &s.wrench_est {
            free_peak = free_peak.max(norm(w));
        }
    }
    assert!(
        free_peak <= 0.02 * peak,
        "free-motion estimate {free_peak} N"
    );
}

/// Any URDF with the robot-independent preset `hold` and the user's forces in a params file:
/// a prismatic–continuous–revolute arm from tests/data, a force pushed on its tool and
/// released, its joint torques estimated within the targets. (Three joints feel only the
/// projection `Jᵀ w` of a 6-D wrench: the wrench itself is not identifiable on this arm, and
/// its NRMSE is not a target here.)
#[test]
fn any_urdf_runs_the_hold_preset_with_the_users_forces() {
    let dir = std::env::temp_dir().join(format!("smcspo-hold-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let params = dir.join("push.yaml");
    std::fs::write(
        &params,
        "sim:\n  initial_positions: {wrist: 0.6, spin: 0.3}\n  external:\n    - {link: tool, \
         frame: world, force: [1.5, -0.5, -3.0], start: {time_s: 1.5}, ramp_s: 0.2, \
         duration_s: 1.5}\n",
    )
    .unwrap();
    let robot = scenario::RobotParams {
        urdf: smcspo_core::data::source_dir().join("tests/data/prismatic_arm.urdf"),
        arms: vec![scenario::ArmParam {
            name: "arm".into(),
            tip: "tool".into(),
        }],
    };
    let setup = scenario::setup("hold", Some(&robot), Some(&params)).unwrap();
    assert_eq!(setup.name, "hold");
    assert_eq!(setup.model.nv(), 3);
    let run = closed_loop::run(&setup, &LoopOptions::default()).unwrap();
    let m = compute_metrics(&run).unwrap();
    eprintln!("{}", serde_json::to_string(&m).unwrap());
    assert!(!m.noise, "hold has no noise");
    assert!(m.torque_nrmse.unwrap() <= 0.05, "{m:?}");
    assert!(m.lag_s.unwrap() <= 0.03, "{m:?}");
    // A preset for another robot says why its names do not fit.
    let e = scenario::setup("I", Some(&robot), None).unwrap_err();
    assert!(
        e.contains("no arm or joint 'left'") && e.contains("such as `hold`"),
        "{e}"
    );
    std::fs::remove_dir_all(&dir).ok();
}
