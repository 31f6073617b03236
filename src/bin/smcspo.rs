//! `smcspo`: the offline tool (model inspection, the paper's cases, metrics table, benchmarks).
fn main() {
    std::process::exit(smcspo_offline::cli::main());
}
