//! `smcspo_monitor`: watch the controller and the simulator over DDS; live line and metrics.
fn main() {
    std::process::exit(smcspo::ros::main_with("smcspo_monitor", |args| {
        Box::pin(smcspo::ros::monitor::run(args))
    }));
}
