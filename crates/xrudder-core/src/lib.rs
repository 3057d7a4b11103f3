//! xrudder-core: the online part of xrudder, `no_std` and allocation-free.
//!
//! Controllers are pure step functions (`update`, `reset`, `status`); gains come from the
//! offline design in the `xrudder` crate as plain structs.
#![no_std]
#![deny(missing_docs)]

/// The linear-algebra crate of the core's types (for code that builds them, such as the
/// `const` gains of `xrudder design --emit rust`).
pub use nalgebra;

pub mod allocation;
pub mod autopilot;
pub mod flight;
pub mod gains;
pub mod guidance;
pub mod l1;
pub mod mrac;
pub mod pid;
pub mod plane;
pub mod smc;
