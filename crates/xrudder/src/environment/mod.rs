//! The water around the vehicle: ocean current and waves (seeded, reproducible).

pub mod current;
pub mod waves;
