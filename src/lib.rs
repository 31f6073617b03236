//! The ROS 2 package `smcspo`: the controller node, the simulator node and the monitor, as
//! thin adapters between ROS 2 messages and [`smcspo_core`] on [`ros2_infra`]. A node reads
//! messages, calls the core's state machines ([`smcspo_core::supervise`]) and writes messages;
//! its parameters are one table over a typed configuration ([`controller_node::PARAMS`],
//! [`sim_node::PARAMS`]).

pub mod controller_node;
pub mod messages;
pub mod monitor;
pub mod node_common;
pub mod param_docs;
pub mod robot_description;
pub mod sim_node;
