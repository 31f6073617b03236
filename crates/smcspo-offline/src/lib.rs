//! The offline tool `smcspo`: the paper's cases in one process over the same `control`, `sim`
//! and `supervise` code as the nodes ([`smcspo_core::closed_loop`]), their CSV, plots, metrics
//! and the comparison table ([`report`]), model inspection and benchmarks ([`bench`]), and the
//! command line ([`cli`]).

pub mod bench;
pub mod cli;
pub mod frontier;
pub mod identify_cmd;
pub mod report;
