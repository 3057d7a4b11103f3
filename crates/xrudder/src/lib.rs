//! xrudder: AUV X-rudder modelling, controller design and simulation (std side).
#![deny(missing_docs)]

pub mod design;
