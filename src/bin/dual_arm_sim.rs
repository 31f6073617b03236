//! `dual_arm_sim`: the dual-arm simulator node (`dual_arm_sim`).
fn main() {
    std::process::exit(ros2_infra::main_with("dual_arm_sim", |args| {
        Box::pin(smcspo::sim_node::run(args))
    }));
}
