//! What both nodes are configured by alike (the robot, the paper's case, the real-time
//! request) and the rows of their parameter tables for it, written once.

use crate::robot_description::RobotSource;
use ros2_client::ParameterValue;
use ros2_infra::params::{value, ParamDef};
use smcspo_core::params::{Case, ParamError};

/// The configuration both nodes share.
#[derive(Clone, Debug, PartialEq)]
pub struct NodeCommon {
    pub robot: RobotSource,
    /// The paper's case: the controller's reference, the simulator's contact and forces.
    pub scenario: Case,
    pub cpu_dma_latency_us: i64,
}

impl NodeCommon {
    pub fn package_default() -> NodeCommon {
        NodeCommon {
            robot: RobotSource::package_default(),
            scenario: Case::IV,
            cpu_dma_latency_us: 0,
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
pub const fn rows<C: HasCommon>() -> [ParamDef<C>; 5] {
    [
        ParamDef::<C>::new(
            "robot_description_file",
            "URDF file; empty: take /robot_description",
            |c| ParameterValue::String(c.common().robot.file.clone()),
            |c, v| {
                c.common_mut().robot.file = value::string(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "arms",
            "arms as NAME:TIP_LINK (topics NAME_arm/..., wrench frame TIP_LINK)",
            |c| ParameterValue::StringArray(c.common().robot.arms.clone()),
            |c, v| {
                c.common_mut().robot.arms = value::strings(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "joints",
            "order of joint_effort (empty: the model's joint order)",
            |c| ParameterValue::StringArray(c.common().robot.joints.clone()),
            |c, v| {
                c.common_mut().robot.joints = value::strings(v)?;
                Ok(())
            },
        ),
        ParamDef::<C>::new(
            "scenario",
            "paper case I..IV (the reference; contact and external force)",
            |c| ParameterValue::String(c.common().scenario.as_str().into()),
            |c, v| {
                c.common_mut().scenario = value::string(v)?
                    .parse()
                    .map_err(|e: ParamError| e.reason)?;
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
    ]
}
