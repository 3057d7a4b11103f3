//! Simulation: the scenario file, the controllers designed for it, the runner (RK4 plant,
//! environment, sensors, autopilot) and its log.

pub mod controllers;
pub mod integrate;
pub mod log;
pub mod runner;
pub mod scenario;
