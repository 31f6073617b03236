//! `smcspo_monitor`: watch the controller and the simulator over DDS; live line and metrics.
fn main() {
    std::process::exit(ros2_infra::main_with("smcspo_monitor", |args| {
        Box::pin(smcspo::monitor::run(args))
    }));
}
