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
pub mod controller_node;
pub mod joint_input;
pub mod latency;
pub mod logging;
pub mod msgs;
pub mod node;
pub mod params;
pub mod qos;
pub mod robot_description;
pub mod shutdown;
pub mod sim_node;
pub mod ticker;

/// The body of a node binary: parse `--ros-args`, run `node` on a single-threaded tokio
/// runtime, and turn any error into one line on stderr and exit code 2 (never a panic trace).
pub fn main_with<F>(program: &str, node: F) -> i32
where
    F: FnOnce(
        args::RosArgs,
    ) -> std::pin::Pin<Box<dyn std::future::Future<Output = Result<(), String>>>>,
{
    let result = args::RosArgs::from_env()
        .map_err(|e| e.to_string())
        .and_then(|args| {
            tokio::runtime::Builder::new_current_thread()
                .enable_all()
                .build()
                .map_err(|e| format!("cannot start the runtime: {e}"))?
                .block_on(node(args))
        });
    match result {
        Ok(()) => 0,
        Err(e) => {
            eprintln!("{program}: {e}");
            2
        }
    }
}
pub mod monitor;
