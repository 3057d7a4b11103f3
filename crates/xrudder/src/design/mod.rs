//! Offline design (std): Riccati / LQR, the L1 and MRAC design matrices and the autopilot
//! gains built from a vehicle. Everything here runs once; the online steps live in
//! `xrudder-core` and only apply the plain gain structs these functions return.

pub mod autopilot;
pub mod l1;
pub mod lqr;
pub mod mrac;
pub mod poly;
