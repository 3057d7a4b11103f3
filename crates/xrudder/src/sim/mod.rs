//! Simulation: the scenario file, the controllers designed for it, the runner (RK4 plant,
//! environment, sensors, autopilot), its typed records and the sinks they go to.

pub mod controllers;
pub mod gains;
pub mod integrate;
pub mod log;
pub mod log_format;
#[cfg(feature = "mcap")]
pub mod mcap_log;
pub mod openloop;
pub mod plant;
pub mod record;
pub mod runner;
pub mod scenario;
pub mod sensor_log;
