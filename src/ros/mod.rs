//! ROS 2 infrastructure layer: messages, `--ros-args`, parameters, context/QoS,
//! logging, clock and shutdown helpers on top of `ros2-client`.
//!
//! This layer knows nothing of the control or simulation equations. Node
//! adapters are built from these pieces: parse [`args::RosArgs`], declare
//! [`params::ParamDecls`], create a [`node::RosNode`], make publishers and
//! subscriptions with the [`qos`] profiles, run, then [`node::RosNode::shutdown`].

pub mod args;
pub mod clock;
pub mod context;
pub mod logging;
pub mod msgs;
pub mod node;
pub mod params;
pub mod qos;
pub mod shutdown;
