//! What a ROS 2 node written in Rust needs beyond `ros2-client`, following rcl's and rclcpp's
//! conventions so that the node behaves like any other in a ROS 2 graph:
//!
//! - [`args`]: `--ros-args` (`-p`, `--params-file`, `-r`, `__node`, `__ns`, `--log-level`) and
//!   name resolution, as rcl does them;
//! - [`params`]: typed parameter declarations and tables (name, type, default, range, live or
//!   not, description), startup validation, live changes through the standard services;
//! - [`node`]: one call from the command line to a running node with its parameters, rosout
//!   and an orderly shutdown;
//! - [`context`]: the DDS participant per `ROS_DOMAIN_ID` and the discovery range;
//! - [`qos`], [`msgs`]: QoS profiles that match rclcpp/rclpy tools, messages as CDR;
//! - [`logging`]: rcl's console format, `/rosout`, rate-limited warnings;
//! - [`shutdown`], [`ticker`], [`latency`]: SIGINT/SIGTERM, a sub-millisecond periodic tick, a
//!   CPU wake-up latency request for real-time loops.
//!
//! It knows nothing of the nodes built on it.

pub mod args;
pub mod context;
pub mod latency;
pub mod logging;
pub mod msgs;
pub mod node;
pub mod params;
pub mod qos;
pub mod shutdown;
pub mod ticker;

#[doc(hidden)]
pub use log as __log;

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
