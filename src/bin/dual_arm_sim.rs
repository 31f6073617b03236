//! `dual_arm_sim`: the dual-arm simulator node (`dual_arm_sim`).
fn main() {
    std::process::exit(smcspo::ros::main_with("dual_arm_sim", |args| {
        Box::pin(smcspo::ros::sim_node::run(args))
    }));
}
