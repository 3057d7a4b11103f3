//! Offline design (std): Riccati / LQR and the autopilot gains built from a vehicle.

pub mod autopilot;
pub mod lqr;
