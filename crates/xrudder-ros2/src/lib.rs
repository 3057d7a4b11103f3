//! ROS 2 bridges for xrudder over DDS, with no ROS installation: RustDDS (a pure-Rust
//! RTPS implementation) carries samples whose CDR this crate writes and reads by hand.
//!
//! - [`sil`]: xrudder is the vehicle simulator of a ROS 2 controller, in lockstep
//!   (`xrudder-ros2 sil`).
//! - [`autopilot`]: the core's flight controller as a ROS 2 node (`xrudder-ros2 autopilot`).
//! - [`frames`]: NED/FRD ↔ ENU/FLU (REP 103/105), in one place.
//! - [`msgs`] and [`cdr`]: the message types and their CDR.
//! - [`node`]: the participant, topic names, QoS and the counts of dropped samples.
//!
//! docs/ros2.md documents every topic (name, type, QoS, frame, units, direction), the
//! lockstep contract and the time-outs.

#![deny(missing_docs)]

pub mod autopilot;
pub mod cdr;
pub mod frames;
pub mod msgs;
pub mod node;
pub mod sil;
