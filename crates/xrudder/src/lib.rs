//! xrudder: AUV X-rudder modelling, controller design and simulation (std side).
//!
//! The modules, in data-flow order (a module uses only those before it, checked by
//! `tests/layering.rs`):
//!
//! 1. [`linalg`]: eigenvalues, Riccati and Lyapunov solvers, polynomials, state space.
//! 2. [`vehicle`]: the vehicle file, the 6-DOF model ẋ = f, trim, linearisation, calibration.
//! 3. [`design`]: LQR, L1 and MRAC designs → plain gain structs for `xrudder-core`.
//! 4. [`environment`]: ocean current and waves.
//! 5. [`navigation`]: sensors and Kalman filters.
//! 6. [`sim`]: scenario files, the runner (RK4 plant + autopilot) and its log.
//! 7. [`evaluate`]: metrics, comparisons, Monte Carlo, frequency analysis.
//! 8. [`report`]: figures, analysis outputs, the paper reproduction.
#![deny(missing_docs)]

pub mod error;
pub mod input;
pub mod output;
pub mod random;
pub mod timing;

pub mod linalg;

pub mod vehicle;

pub mod design;

pub mod environment;

pub mod navigation;

pub mod sim;

pub mod evaluate;

pub mod report;

pub use error::{Error, InputError, Result};
