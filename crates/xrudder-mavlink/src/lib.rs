//! MAVLink 2 bridges for xrudder, over UDP (the `mavlink` crate's common dialect):
//!
//! - [`sil`]: xrudder is the vehicle simulator of an external autopilot, in lockstep
//!   (`xrudder sil`).
//! - [`autopilot`]: the core's flight controller flies a MAVLink vehicle
//!   (`xrudder autopilot`).
//! - [`link`]: the endpoints, a checking frame decoder that counts what it drops, sending.
//! - [`replay`]: the autopilot bridge fed recorded f32 state messages without a socket (the
//!   expected commands of a test peer).
//!
//! docs/deploy.md § MAVLink documents the messages, frames, units, scaling, the lockstep
//! contract, the time-outs and the rate cap.

#![deny(missing_docs)]

pub mod autopilot;
pub mod link;
pub mod replay;
pub mod sil;
