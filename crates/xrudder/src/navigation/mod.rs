//! What the controllers see: sensors and the per-plane Kalman filters.

pub mod estimation;
pub mod sensors;
