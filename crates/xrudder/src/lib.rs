//! xrudder: AUV X-rudder modelling, controller design and simulation (std side).
//!
//! Data flow, in module order: [`params`] (vehicle files) → [`model`] (6-DOF ẋ = f) →
//! [`trim`] and [`linearise`] (plane models; [`calibrate`] builds the paper's vehicle from its
//! Table 1) → [`design`] (LQR, plain gain structs) → [`sim`] (RK4 plant from
//! [`integrate`], controllers from `xrudder-core`, allocation) → [`log`] (CSV).
#![deny(missing_docs)]

pub mod calibrate;
pub mod compare;
pub mod controllers;
pub mod design;
pub mod environment;
pub mod error;
pub mod estimation;
pub mod integrate;
pub mod linearise;
pub mod log;
pub mod metrics;
pub mod model;
pub mod montecarlo;
pub mod params;
pub mod report;
pub mod scenario;
pub mod sensors;
pub mod sim;
pub mod trim;

pub use error::{Error, InputError, Result};
