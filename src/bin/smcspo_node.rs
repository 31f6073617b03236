//! `smcspo_node`: the SMCSPO controller node (`smcspo_controller`).
fn main() {
    std::process::exit(smcspo::ros::main_with("smcspo_node", |args| {
        Box::pin(smcspo::ros::controller_node::run(args))
    }));
}
