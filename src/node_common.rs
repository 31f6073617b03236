//! What both nodes are configured by alike (the robot, the preset, the real-time
//! request) and the rows of their parameter tables for it, written once.

use crate::robot_description::RobotSource;
use ros2_client::ParameterValue;
use ros2_infra::params::{value, ParamDef};
use ros2_infra::qos::OutputQos;

/// The configuration both nodes share.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeCommon {
    pub robot: RobotSource,
    /// The preset (a name in params/scenarios/ or a path): the robot unless given, the
    /// controller's reference, the simulator's initial positions, contacts and forces.
    pub scenario: String,
    /// Positions of locked joints (moving joints on no arm's path) as `NAME=VALUE`.
    pub locked_joints: Vec<String>,
    pub cpu_dma_latency_us: i64,
    /// QoS of the node's outputs (not `/clock`).
    pub qos: ros2_infra::qos::OutputQos,
}

impl NodeCommon {
    pub fn package_default() -> NodeCommon {
        NodeCommon {
            robot: RobotSource::package_default(),
            scenario: "IV".into(),
            locked_joints: Vec::new(),
            cpu_dma_latency_us: 0,
            qos: ros2_infra::qos::OutputQos::default(),
        }
    }
}

/// A node configuration that holds a [`NodeCommon`].
pub trait HasCommon: 'static {
    fn common(&self) -> &NodeCommon;
    fn common_mut(&mut self) -> &mut NodeCommon;
}

/// `impl HasCommon` for a configuration whose field `common` holds it.
#[macro_export]
macro_rules! has_common {
    ($t:ty) => {
        impl $crate::node_common::HasCommon for $t {
            fn common(&self) -> &$crate::node_common::NodeCommon {
                &self.common
            }
            fn common_mut(&mut self) -> &mut $crate::node_common::NodeCommon {
                &mut self.common
            }
        }
    };
}

/// The shared rows of a node's parameter table.
pub const fn rows<C: HasCommon>() -> [ParamDef<C>; 9] {
    [
        ParamDef::<C>::new(
            "robot_description_file",
            "URDF; empty: the scenario's (with arms empty) or /robot_description",
            |c| ParameterValue::String(c.common().robot.file.clone()),
            |c, v| {
                c.common_mut().robot.file = value::string(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "arms",
            "NAME:TIP_LINK (topics NAME_arm/..., wrench frame TIP_LINK); empty: the scenario's",
            |c| ParameterValue::StringArray(c.common().robot.arms.clone()),
            |c, v| {
                c.common_mut().robot.arms = value::strings(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "joints",
            "order of joint_effort (empty: the model's)",
            |c| ParameterValue::StringArray(c.common().robot.joints.clone()),
            |c, v| {
                c.common_mut().robot.joints = value::strings(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "scenario",
            "preset (params/scenarios/: I..IV, baxter, hold) or a YAML path",
            |c| ParameterValue::String(c.common().scenario.clone()),
            |c, v| {
                let s = value::string(v)?;
                if s.trim().is_empty() {
                    return Err("must name a preset or a file".into());
                }
                c.common_mut().scenario = s;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "locked_joints",
            "NAME=VALUE of locked joints (fingers: on no arm's path; default 0)",
            |c| ParameterValue::StringArray(c.common().locked_joints.clone()),
            |c, v| {
                let l = value::strings(v)?;
                parse_locked(&l)?;
                c.common_mut().locked_joints = l;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            ros2_infra::latency::PARAM,
            ros2_infra::latency::DESCRIPTION,
            |c| ParameterValue::Integer(c.common().cpu_dma_latency_us),
            |c, v| {
                c.common_mut().cpu_dma_latency_us = value::i64(v)?;
                Ok(())
            },
        )
        .range(ros2_infra::latency::RANGE),
        ParamDef::<C>::new(
            "qos_reliability",
            "outputs: reliable | best_effort",
            |c| ParameterValue::String(c.common().qos.reliability_str().into()),
            |c, v| {
                c.common_mut().qos.reliable = OutputQos::parse_reliability(&value::string(v)?)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "qos_durability",
            "outputs: volatile | transient_local",
            |c| ParameterValue::String(c.common().qos.durability_str().into()),
            |c, v| {
                c.common_mut().qos.transient_local =
                    OutputQos::parse_durability(&value::string(v)?)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "qos_depth",
            "outputs: keep-last depth",
            |c| ParameterValue::Integer(c.common().qos.depth as i64),
            |c, v| {
                let d = value::i64(v)?;
                c.common_mut().qos.depth =
                    usize::try_from(d).map_err(|_| format!("depth {d} is not positive"))?;
                Ok(())
            },
        )
        .range(Some(ros2_infra::params::Range::Integer {
            min: ros2_infra::qos::DEPTH_RANGE.0,
            max: ros2_infra::qos::DEPTH_RANGE.1,
        })),
    ]
}

/// The preset named by `scenario`, for a node: read, and refused if it carries a `control:`
/// section (a node's control parameters come from `control_params_file` and ROS parameters).
pub fn load_preset(scenario: &str) -> Result<smcspo_core::scenario::Preset, String> {
    let file = smcspo_core::scenario::preset_file(scenario);
    let p = smcspo_core::scenario::load_preset(&file)
        .map_err(|e| format!("parameter 'scenario': {e}"))?;
    if p.control.is_some() {
        return Err(format!(
            "parameter 'scenario': {}: a preset for the nodes has no control: section (use control_params_file)",
            p.file
        ));
    }
    Ok(p)
}

/// `NAME=VALUE` entries of `locked_joints`: each a name and a finite number.
pub fn parse_locked(entries: &[String]) -> Result<Vec<(String, f64)>, String> {
    smcspo_core::params::parse_name_values(entries.iter().map(String::as_str))
}

/// Apply `locked_joints` to `model`; an unknown name is an error naming the parameter.
pub fn apply_locked(
    model: &mut smcspo_core::model::Model,
    entries: &[String],
) -> Result<(), String> {
    for (name, q) in parse_locked(entries).map_err(|e| format!("parameter 'locked_joints': {e}"))? {
        model
            .set_locked(&name, q)
            .map_err(|e| format!("parameter 'locked_joints': {e}"))?;
    }
    Ok(())
}

/// Log what became of a `~/joint_trajectory` message: accepted from the takeover time, or
/// refused with the reason, each kind of refusal rate-limited on its own (`kind`).
pub fn report_trajectory(
    limiter: &mut ros2_infra::logging::RateLimited,
    msg: &ros2_infra::msgs::JointTrajectory,
    outcome: Result<f64, (&'static str, String)>,
) {
    match outcome {
        Ok(t) => log::info!(
            "joint_trajectory accepted: {} points for [{}], from t = {t} s",
            msg.points.len(),
            msg.joint_names.join(", ")
        ),
        Err((kind, e)) => ros2_infra::warn_rate_limited!(
            limiter,
            kind,
            "joint_trajectory refused ({e}): the motion in progress goes on"
        ),
    }
}

/// Numbers for a log line: `0.0123, -0.4`, four significant digits.
pub fn fmt_list(v: &[f64]) -> String {
    v.iter()
        .map(|x| format!("{x:.4}"))
        .collect::<Vec<_>>()
        .join(", ")
}
