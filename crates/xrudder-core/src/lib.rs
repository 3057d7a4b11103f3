//! xrudder-core: the online part of xrudder, `no_std` and allocation-free.
#![no_std]
#![deny(missing_docs)]

pub mod allocation;
