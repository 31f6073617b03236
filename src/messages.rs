//! Between the core's types and ROS 2 messages.

use ros2_infra::msgs::{
    time_to_secs_f64, DiagnosticArray, DiagnosticStatus, Float64MultiArray, Header, JointState,
    JointTrajectory, KeyValue, Time, WrenchStamped,
};
use smcspo_core::joints::NamedSample;
use smcspo_core::model::Wrench;
use smcspo_core::reference::{Trajectory, TrajectoryPoint};
use smcspo_core::supervise::health::Status;

/// A `joint_states` message as the core's named joint sample (borrowed, no copy).
pub fn named_sample(m: &JointState) -> NamedSample<'_> {
    NamedSample {
        names: &m.name,
        position: &m.position,
        velocity: &m.velocity,
        effort: &m.effort,
    }
}

/// A wrench as `geometry_msgs/WrenchStamped` in frame `frame_id` (the frame `F` of the wrench
/// must be the one `frame_id` names: the caller's to match).
pub fn wrench_stamped<F>(stamp: Time, frame_id: &str, w: &Wrench<F>) -> WrenchStamped {
    WrenchStamped::new(stamp, frame_id, w.force.into(), w.torque.into())
}

/// The effort command in the order of the `joints` parameter (`order[k]` is the model index of
/// its k-th joint), as ros2_control's effort group controller takes it.
pub fn effort_command(effort: &[f64], order: &[usize], buf: &mut [f64]) -> Float64MultiArray {
    for (m, &k) in buf.iter_mut().zip(order) {
        *m = effort[k];
    }
    Float64MultiArray::from_vec(buf.to_vec())
}

/// A `trajectory_msgs/JointTrajectory` as the core's [`Trajectory`]: a zero `header.stamp`
/// starts on reception, as the joint trajectory controller reads it. Points' `effort` is not
/// used (feed-forward torque is the controller's own).
pub fn trajectory(m: &JointTrajectory) -> Trajectory {
    Trajectory {
        start: (m.header.stamp != Time::ZERO).then(|| time_to_secs_f64(m.header.stamp)),
        joint_names: m.joint_names.clone(),
        points: m
            .points
            .iter()
            .map(|p| TrajectoryPoint {
                time_from_start: p.time_from_start.as_secs_f64(),
                positions: p.positions.clone(),
                velocities: p.velocities.clone(),
                accelerations: p.accelerations.clone(),
            })
            .collect(),
    }
}

/// A health report as `diagnostic_msgs/DiagnosticArray`, `hardware_id` the node's name.
pub fn diagnostics(stamp: Time, hardware_id: &str, report: &[Status]) -> DiagnosticArray {
    DiagnosticArray {
        header: Header {
            stamp,
            frame_id: String::new(),
        },
        status: report
            .iter()
            .map(|s| DiagnosticStatus {
                level: s.level as u8,
                name: s.name.clone(),
                message: s.message.clone(),
                hardware_id: hardware_id.to_string(),
                values: s
                    .values
                    .iter()
                    .map(|(k, v)| KeyValue {
                        key: k.clone(),
                        value: v.clone(),
                    })
                    .collect(),
            })
            .collect(),
    }
}
