//! Judging designs and runs: metrics, comparisons, Monte Carlo, frequency analysis.

pub mod analysis;
pub mod campaign;
pub mod compare;
pub mod faultgrid;
pub mod identify;
pub mod manoeuvre;
pub mod metrics;
pub mod montecarlo;
