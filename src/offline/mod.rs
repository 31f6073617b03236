pub mod bench;
pub mod cli;
pub mod closed_loop;
pub mod report;
