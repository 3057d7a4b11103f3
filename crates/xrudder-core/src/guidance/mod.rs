//! Guidance: what the plane laws are asked to follow. `los` turns waypoints into a heading
//! and depth command (integral line of sight); `reference` shapes a step command into a
//! smooth reference with bounded rate and acceleration, and `shaping` applies it to both
//! planes for the autopilot; `feedforward` gives the plane states and deflections that go
//! with the shaped reference; `envelope` checks the flight envelope and the loss-of-control
//! criteria.

pub mod envelope;
pub mod feedforward;
pub mod los;
pub mod reference;
pub mod shaping;
