//! Supervision: the state machines a transport drives around the controller and the simulated
//! world. Each takes time as an argument (a measurement's stamp, the caller's monotonic clock),
//! so that every case a running node meets is a plain unit test, and the controller node, the
//! simulator node and the offline closed loop run the same code.

pub mod controller;
pub mod health;
pub mod sim_loop;

pub use controller::{
    Answer, Counters, Refusal, SafeCommand, Step, Supervisor, SupervisorParams, Tick,
    STATE_TIMEOUT_RANGE,
};
pub use sim_loop::{
    CommandOutcome, Histogram, LoopStats, SimEvent, SimLoop, SimLoopError, SimLoopParams, SimSink,
};
