//! SMCSPO: sensorless reaction-force estimation for robot arms with sliding mode control and a
//! sliding perturbation observer (Kallu, Jie, Lee), as a ROS 2 package.
//!
//! Layers, bottom up: [`model`] (URDF, rigid-body dynamics), [`control`] (observer, controller,
//! estimators), [`sim`] (the dual-arm world), [`params`] (YAML), [`offline`] (scenarios, metrics,
//! plots, benchmarks in one process) and [`ros`] (the thin ROS 2 adapters). Only `ros` knows ROS.

pub mod control;
pub mod model;
pub mod offline;
pub mod params;
pub mod ros;
pub mod scenario;
pub mod sim;
