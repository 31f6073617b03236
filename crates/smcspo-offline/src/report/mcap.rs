//! `run.mcap`: a run's record as the topics the DDS pair would publish for it, in rosbag2's
//! MCAP format ([`smcspo_mcap`]), so that one viewer (Foxglove, PlotJuggler) serves offline
//! runs and recordings of the nodes (`smcspo_monitor --record`) alike.
//!
//! Per sample at time `t` (the stamp of every message, its log and publish time):
//! - `/joint_states` (the simulator): the measured positions, the true velocities and the
//!   effort applied over the step that ended at `t` (the previous cycle's command; zero at the
//!   first), the locked joints after the arms' at their positions;
//! - `/joint_effort` (the controller, `std_msgs/Float64MultiArray`): the command for `t`;
//! - `/desired_joint_states`, `/smcspo_controller/estimated_joint_states`: the reference and the
//!   observer's estimate (positions, velocities);
//! - `/external_torque` (efforts) and `/<arm>_arm/reaction_wrench` (frame: the arm's tip link):
//!   the estimates;
//! - `/clock`, `/sim/true_joint_states` (true positions, velocities, applied effort),
//!   `/sim/external_torque` and `/sim/<arm>_arm/contact_wrench`: the ground truth.
//!
//! The channels are [`PairChannels`]' (the DDS monitor's recording has the same). In observe
//! mode the controller commands nothing: no `/joint_effort` and no `/desired_joint_states`.
//! As the controller node does, `/external_torque` and the reaction wrenches are left out while
//! the estimate is not valid (`Sample::estimate_valid`: `warmup_s` after a start or an
//! observer restart; `docs/recording.md`).

use std::path::Path;

use ros2_infra::msgs::{stamp_from_secs, Clock, Float64MultiArray, JointState, WrenchStamped};
use smcspo_core::model::{LinkFrame, Model, Wrench};
use smcspo_core::record::Run;
use smcspo_core::scenario;
use smcspo_mcap::{time_ns, FileRecorder, McapError, PairChannels};

use super::error::ReportError;

/// What a run's record does not carry and the topics need: the frame of each arm's wrench and
/// the locked joints `joint_states` lists after the arms'.
#[derive(Debug, Clone, PartialEq)]
pub struct McapFrames {
    /// The tip link per arm, in the order of [`Run::arm_names`].
    pub tip_links: Vec<String>,
    /// Locked joints (fingers) and their positions.
    pub locked: Vec<(String, f64)>,
}

impl McapFrames {
    /// The frames of the model the run was made with.
    pub fn of_model(model: &Model) -> McapFrames {
        McapFrames {
            tip_links: model.chains.iter().map(|c| c.tip_link.clone()).collect(),
            locked: model
                .locked
                .iter()
                .map(|l| (l.name.clone(), l.position))
                .collect(),
        }
    }

    /// The frames of the preset the run names (`meta.scenario`), if its robot is the run's
    /// (the same arms and joints).
    pub fn of_preset(run: &Run) -> Option<McapFrames> {
        let preset = scenario::load_preset(&scenario::preset_file(&run.meta.scenario)).ok()?;
        let robot = scenario::robot_of(&preset, None, None).ok()?;
        let model = scenario::load_model(&robot.urdf_path(), &robot.arm_specs()).ok()?;
        let arms: Vec<&str> = model.chains.iter().map(|c| c.name.as_str()).collect();
        (arms == run.arm_names && model.joint_names() == run.joint_names)
            .then(|| McapFrames::of_model(&model))
    }

    /// [`McapFrames::of_preset`], or no frame (`frame_id` empty) and no locked joints.
    pub fn of_run(run: &Run) -> McapFrames {
        McapFrames::of_preset(run).unwrap_or_else(|| McapFrames {
            tip_links: vec![String::new(); run.n_arms()],
            locked: Vec::new(),
        })
    }
}

fn report_err(path: &Path, e: McapError) -> ReportError {
    let source = match e {
        McapError::Io { source, .. } => source,
        McapError::Mcap { source, .. } => std::io::Error::other(source),
        other => std::io::Error::other(other.to_string()),
    };
    ReportError::io(path, source)
}

/// Messages written per topic.
pub type TopicCounts = Vec<(String, u64)>;

/// Writes `run` to `path` as the pair's topics (see the module documentation); returns the
/// number of messages per topic.
pub fn write_run_mcap(
    run: &Run,
    frames: &McapFrames,
    path: &Path,
) -> Result<TopicCounts, ReportError> {
    run.validate()?;
    let e = |e| report_err(path, e);
    let mut rec = FileRecorder::create(path).map_err(e)?;
    let control = run.meta.mode == "control";
    // In observe mode the controller publishes no command and no reference.
    let mut t = PairChannels::create(&mut rec, &run.arm_names, control).map_err(e)?;
    let names = &run.joint_names;
    let n = names.len();
    let js_names: Vec<String> = names
        .iter()
        .cloned()
        .chain(frames.locked.iter().map(|(name, _)| name.clone()))
        .collect();
    let locked = frames.locked.len();
    let mut js_pos = vec![0.0; n + locked];
    let mut js_vel = vec![0.0; n + locked];
    let mut js_eff = vec![0.0; n + locked];
    let mut applied = vec![0.0; n];
    let tip = |i: usize| frames.tip_links.get(i).map_or("", String::as_str);
    let wrench = |st, i: usize, w: &Wrench<LinkFrame>| {
        WrenchStamped::new(st, tip(i), w.force.into(), w.torque.into())
    };
    for s in &run.samples {
        let st = stamp_from_secs(s.t);
        let ns = time_ns(st);
        // The effort applied over the step that ended now: the previous command (control);
        // observing, the efforts the robot reports with its state.
        if !control {
            applied.copy_from_slice(&s.effort);
        }
        js_pos[..n].copy_from_slice(&s.q_meas);
        js_vel[..n].copy_from_slice(&s.qd_true);
        js_eff[..n].copy_from_slice(&applied);
        for (p, (_, q)) in js_pos[n..].iter_mut().zip(&frames.locked) {
            *p = *q;
        }
        let m = JointState::new(st, &js_names, &js_pos, &js_vel, &js_eff);
        rec.write(&mut t.joint_states, &m, ns).map_err(e)?;
        if let Some(c) = &mut t.effort {
            rec.write(c, &Float64MultiArray::from_vec(s.effort.clone()), ns)
                .map_err(e)?;
        }
        if let Some(c) = &mut t.desired {
            let m = JointState::new(st, names, &s.q_ref, &s.qd_ref, &[]);
            rec.write(c, &m, ns).map_err(e)?;
        }
        let m = JointState::new(st, names, &s.q_est, &s.qd_est, &[]);
        rec.write(&mut t.estimated, &m, ns).map_err(e)?;
        // As the controller node: no estimated torques or wrenches while not valid.
        if s.estimate_valid {
            let m = JointState::new(st, names, &[], &[], &s.tau_ext_est);
            rec.write(&mut t.tau_est, &m, ns).map_err(e)?;
            for (i, (c, w)) in t.wrench_est.iter_mut().zip(&s.wrench_est).enumerate() {
                rec.write(c, &wrench(st, i, w), ns).map_err(e)?;
            }
        }
        rec.write(&mut t.clock, &Clock { clock: st }, ns)
            .map_err(e)?;
        let m = JointState::new(st, names, &s.q_true, &s.qd_true, &applied);
        rec.write(&mut t.truth, &m, ns).map_err(e)?;
        let m = JointState::new(st, names, &[], &[], &s.tau_ext_true);
        rec.write(&mut t.tau_true, &m, ns).map_err(e)?;
        for (i, (c, w)) in t.wrench_true.iter_mut().zip(&s.wrench_true).enumerate() {
            rec.write(c, &wrench(st, i, w), ns).map_err(e)?;
        }
        if control {
            applied.copy_from_slice(&s.effort);
        }
    }
    let counts: TopicCounts = t.counts();
    rec.finish().map_err(e)?;
    Ok(counts)
}

#[cfg(test)]
mod tests {
    use super::*;
    use ros2_infra::msgs::decode_cdr;
    use smcspo_core::record::testing::synthetic_run;

    fn frames() -> McapFrames {
        McapFrames {
            tip_links: vec!["arm0_tip".into()],
            locked: vec![("finger".into(), 0.25)],
        }
    }

    #[test]
    fn every_topic_has_a_message_per_sample_with_the_pairs_fields() {
        let run = synthetic_run(4, 1e-3, 2, 1, |t, s| {
            s.q_meas = vec![t, -t];
            s.qd_true = vec![1.0, 2.0];
            s.effort = vec![10.0 * t, 3.0];
            s.tau_ext_est = vec![0.5, 0.25];
            s.wrench_est = vec![Wrench::from_arrays([1.0, 2.0, 3.0], [4.0, 5.0, 6.0])];
        });
        let dir = std::env::temp_dir().join(format!("smcspo-run-mcap-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let path = dir.join("run.mcap");
        let counts = write_run_mcap(&run, &frames(), &path).unwrap();
        assert_eq!(counts.len(), 10, "{counts:?}");
        assert!(counts.iter().all(|(_, c)| *c == 4), "{counts:?}");
        let bytes = std::fs::read(&path).unwrap();
        let mut js = Vec::new();
        let mut wrenches = Vec::new();
        let mut efforts = Vec::new();
        for m in smcspo_mcap::mcap::MessageStream::new(&bytes).unwrap() {
            let m = m.unwrap();
            match m.channel.topic.as_str() {
                "/joint_states" => {
                    js.push((m.log_time, decode_cdr::<JointState>(&m.data).unwrap()))
                }
                "/arm0_arm/reaction_wrench" => {
                    wrenches.push(decode_cdr::<WrenchStamped>(&m.data).unwrap())
                }
                "/joint_effort" => {
                    efforts.push(decode_cdr::<Float64MultiArray>(&m.data).unwrap().data)
                }
                _ => {}
            }
        }
        let (log, m) = &js[2];
        assert_eq!(*log, 2_000_000);
        assert_eq!(time_ns(m.header.stamp), 2_000_000);
        assert_eq!(m.name, ["arm0_joint0", "arm0_joint1", "finger"]);
        assert_eq!(m.position, [2e-3, -2e-3, 0.25]);
        assert_eq!(m.velocity, [1.0, 2.0, 0.0]);
        // The applied effort is the previous cycle's command.
        assert_eq!(m.effort, [10.0 * 1e-3, 3.0, 0.0]);
        assert_eq!(js[0].1.effort, [0.0; 3]);
        assert_eq!(efforts[2], [10.0 * 2e-3, 3.0]);
        assert_eq!(wrenches[1].header.frame_id, "arm0_tip");
        assert_eq!(wrenches[1].wrench.torque.z, 6.0);
        std::fs::remove_dir_all(&dir).unwrap();
    }

    #[test]
    fn observe_runs_have_no_command_topics_and_errors_name_the_file() {
        let mut run = synthetic_run(2, 1e-3, 2, 1, |_, _| {});
        run.meta.mode = "observe/pd_gravity 5 Hz".into();
        let dir = std::env::temp_dir().join(format!("smcspo-run-mcap-o-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let counts = write_run_mcap(&run, &frames(), &dir.join("run.mcap")).unwrap();
        let topics: Vec<&str> = counts.iter().map(|(t, _)| t.as_str()).collect();
        assert!(!topics.contains(&"/joint_effort") && !topics.contains(&"/desired_joint_states"));
        std::fs::remove_dir_all(&dir).unwrap();
        let p = Path::new("/nonexistent-dir-smcspo/run.mcap");
        let err = write_run_mcap(&run, &frames(), p).unwrap_err();
        assert!(
            err.to_string().contains("/nonexistent-dir-smcspo/run.mcap"),
            "{err}"
        );
    }

    #[test]
    fn no_estimates_while_not_valid_as_the_node() {
        // Valid from the third of five samples on.
        let run = synthetic_run(5, 1e-3, 2, 1, |t, s| s.estimate_valid = t > 1.5e-3);
        let dir = std::env::temp_dir().join(format!("smcspo-run-mcap-v-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let counts = write_run_mcap(&run, &frames(), &dir.join("run.mcap")).unwrap();
        std::fs::remove_dir_all(&dir).unwrap();
        for (topic, c) in &counts {
            let estimate = topic == "/external_torque" || topic.ends_with("/reaction_wrench");
            let want = if estimate && !topic.starts_with("/sim/") {
                3
            } else {
                5
            };
            assert_eq!(*c, want, "{topic}: {counts:?}");
        }
    }

    #[test]
    fn frames_of_the_preset_the_run_names() {
        let f = McapFrames::of_preset(&synthetic_run(1, 1e-3, 2, 1, |_, _| {}));
        assert!(f.is_none(), "a synthetic run names no preset");
        let setup = scenario::setup("IV", None, None).unwrap();
        let mut run = synthetic_run(1, 1e-3, 1, 1, |_, _| {});
        run.meta.scenario = setup.name.clone();
        run.joint_names = setup.model.joint_names();
        run.arm_names = setup.model.chains.iter().map(|c| c.name.clone()).collect();
        let f = McapFrames::of_run(&run);
        assert_eq!(f, McapFrames::of_model(&setup.model));
        assert!(f.tip_links.iter().all(|t| !t.is_empty()), "{f:?}");
        // Another robot's names: no frames rather than wrong ones.
        run.joint_names[0] = "other".into();
        assert_eq!(
            McapFrames::of_run(&run).tip_links,
            vec![String::new(); run.n_arms()]
        );
    }
}
