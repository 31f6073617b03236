pub mod report;
pub mod closed_loop;
pub mod bench;
pub mod cli;
