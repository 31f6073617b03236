//! SMCSPO without ROS: sensorless reaction-force estimation for robot arms with sliding mode
//! control and a sliding perturbation observer (Kallu, Jie, Lee).
//!
//! Layers, bottom up:
//! - [`model`]: URDF → immutable [`model::Model`], a [`model::ChainData`] workspace per arm,
//!   rigid-body algorithms (FK, Jacobian, RNEA, CRBA, ABA) as free functions, and the one
//!   wrench type, [`model::Wrench`], with its frame in its type;
//! - [`control`]: the per-joint observer and control law, decoupling, estimators, the wrench
//!   estimate, references;
//! - [`reference`]: what each joint follows: configured references (the paper's cases) and
//!   trajectories received while running, shared by the controller and the simulator;
//! - [`sim`]: the simulated world with its ground truth;
//! - [`supervise`]: the state machines around them that a transport drives (what a stamp
//!   means, stale input, the simulator's loop), time given as arguments;
//! - [`joints`]: named joint samples and commands mapped onto the model's joint order;
//! - [`detect`]: contact and collision detection from the estimate, and the reaction;
//! - [`params`], [`scenario`]: parameter files and the paper's cases as presets;
//! - [`record`], [`perturbation`], [`metrics`], [`closed_loop`]: a run recorded (with its true
//!   perturbation), judged against the ground truth, and the closed loop in one process.
//!
//! Nothing here knows of ROS, DDS, an async runtime, plots or a command line.

pub mod closed_loop;
pub mod control;
pub mod data;
pub mod detect;
pub mod friction;
pub mod identify;
pub mod joints;
pub mod metrics;
pub mod model;
pub mod params;
pub mod perturbation;
pub mod record;
pub mod reference;
pub mod scenario;
pub mod sim;
pub mod supervise;
