//! The channels of a recording of the smcspo pair (the controller node and the simulator),
//! created in one place for the two writers of such files: the DDS monitor
//! (`smcspo_monitor --record`) and the offline tool (`run.mcap`), so that both list the same
//! topics, types and offered QoS, in the same order.
//!
//! `<arm>` below is each arm's name (`left`, `right` for the dual arm):
//!
//! | topic | type | offered QoS |
//! |---|---|---|
//! | `/<arm>_arm/reaction_wrench` (each arm), then `/sim/<arm>_arm/contact_wrench` (each arm) | WrenchStamped | reliable |
//! | `/joint_states` | JointState | reliable |
//! | `/joint_effort`, `/desired_joint_states` (only with `commands`) | Float64MultiArray, JointState | reliable |
//! | `/smcspo_controller/estimated_joint_states`, `/external_torque` | JointState | reliable |
//! | `/clock` | Clock | [`Offered::CLOCK`] |
//! | `/sim/true_joint_states`, `/sim/external_torque` | JointState | reliable |
//!
//! The order is that of the channels (and so of their ids and of the schemas' ids) in the file.

use std::io::{Seek, Write};

use ros2_infra::msgs::{Clock, Float64MultiArray, JointState, WrenchStamped};

use crate::{Channel, McapError, Offered, Recorder};

/// The pair's topic names, absolute (the controller at `/smcspo_controller`, both nodes in
/// the root namespace).
pub mod topics {
    pub const JOINT_STATES: &str = "/joint_states";
    pub const JOINT_EFFORT: &str = "/joint_effort";
    pub const DESIRED: &str = "/desired_joint_states";
    pub const ESTIMATED: &str = "/smcspo_controller/estimated_joint_states";
    pub const EXTERNAL_TORQUE: &str = "/external_torque";
    pub const CLOCK: &str = "/clock";
    pub const TRUE_JOINT_STATES: &str = "/sim/true_joint_states";
    pub const TRUE_EXTERNAL_TORQUE: &str = "/sim/external_torque";

    /// The controller's wrench estimate of arm `arm`.
    pub fn reaction_wrench(arm: &str) -> String {
        format!("/{arm}_arm/reaction_wrench")
    }

    /// The simulator's true wrench on arm `arm`'s end effector.
    pub fn contact_wrench(arm: &str) -> String {
        format!("/sim/{arm}_arm/contact_wrench")
    }
}

/// A channel per topic of the pair (see the module documentation).
#[derive(Debug)]
pub struct PairChannels {
    pub joint_states: Channel<JointState>,
    /// The controller's command (`None` without `commands`: observe mode).
    pub effort: Option<Channel<Float64MultiArray>>,
    /// The controller's reference (`None` without `commands`: observe mode).
    pub desired: Option<Channel<JointState>>,
    pub estimated: Channel<JointState>,
    pub tau_est: Channel<JointState>,
    /// Per arm, in the order of the names given.
    pub wrench_est: Vec<Channel<WrenchStamped>>,
    pub clock: Channel<Clock>,
    pub truth: Channel<JointState>,
    pub tau_true: Channel<JointState>,
    /// Per arm, in the order of the names given.
    pub wrench_true: Vec<Channel<WrenchStamped>>,
}

impl PairChannels {
    /// The channels of the pair's topics for arms `arm_names` in `rec`; with `commands`, also
    /// those of the controller's command and reference (which it does not publish in observe
    /// mode).
    pub fn create<W: Write + Seek>(
        rec: &mut Recorder<W>,
        arm_names: &[String],
        commands: bool,
    ) -> Result<PairChannels, McapError> {
        let r = Offered::RELIABLE;
        let wrench_est = arm_names
            .iter()
            .map(|a| rec.channel(&topics::reaction_wrench(a), &r))
            .collect::<Result<Vec<_>, _>>()?;
        let wrench_true = arm_names
            .iter()
            .map(|a| rec.channel(&topics::contact_wrench(a), &r))
            .collect::<Result<Vec<_>, _>>()?;
        let joint_states = rec.channel(topics::JOINT_STATES, &r)?;
        let (effort, desired) = if commands {
            (
                Some(rec.channel(topics::JOINT_EFFORT, &r)?),
                Some(rec.channel(topics::DESIRED, &r)?),
            )
        } else {
            (None, None)
        };
        Ok(PairChannels {
            joint_states,
            effort,
            desired,
            estimated: rec.channel(topics::ESTIMATED, &r)?,
            tau_est: rec.channel(topics::EXTERNAL_TORQUE, &r)?,
            wrench_est,
            clock: rec.channel(topics::CLOCK, &Offered::CLOCK)?,
            truth: rec.channel(topics::TRUE_JOINT_STATES, &r)?,
            tau_true: rec.channel(topics::TRUE_EXTERNAL_TORQUE, &r)?,
            wrench_true,
        })
    }

    /// Messages written per topic: `/joint_states`, the command topics (if any), the
    /// estimates' and the truth's joint states, the wrenches (estimates, then truth), `/clock`.
    pub fn counts(&self) -> Vec<(String, u64)> {
        let mut out = vec![(
            self.joint_states.topic().to_string(),
            self.joint_states.count(),
        )];
        let mut add = |topic: &str, count: u64| out.push((topic.to_string(), count));
        if let Some(c) = &self.effort {
            add(c.topic(), c.count());
        }
        if let Some(c) = &self.desired {
            add(c.topic(), c.count());
        }
        for c in [&self.estimated, &self.tau_est, &self.truth, &self.tau_true] {
            add(c.topic(), c.count());
        }
        for c in self.wrench_est.iter().chain(&self.wrench_true) {
            add(c.topic(), c.count());
        }
        add(self.clock.topic(), self.clock.count());
        out
    }
}
