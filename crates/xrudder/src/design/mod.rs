//! Offline design (std): the LQR autopilot gains, the L1 and MRAC design matrices, built from
//! a vehicle's plane models. Everything here runs once; the online steps live in
//! `xrudder-core` and only apply the plain gain structs these functions return.

pub mod l1;
pub mod lqr;
pub mod margins;
pub mod mrac;
pub mod pid;
pub mod smc;
