//! `smcspo_node`: the SMCSPO controller node (`smcspo_controller`).
fn main() {
    std::process::exit(ros2_infra::main_with("smcspo_node", |args| {
        Box::pin(smcspo::controller_node::run(args))
    }));
}
