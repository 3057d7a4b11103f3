//! Robustness campaigns (docs/campaigns.md): base scenarios × sampled perturbations of the
//! vehicle and the scenario × seeds × controllers × allocators, judged by success criteria.
//!
//! The controllers are designed once per base scenario on the nominal vehicle; a sample's
//! vehicle perturbations apply to the built plant (after calibration and trim, through
//! [`crate::vehicle::perturb`]) and the run flies that plant with the nominal designs,
//! estimator and shaping limits (`redesign = true` designs on the perturbed vehicle too).
//!
//! A run is a pure function of its index, the campaign file, the files it references and
//! the xrudder version: the index gives the sample, the base scenario, the seed, the
//! controller and the allocator; the sample's values come from the sampling method and seed
//! alone. So any slice of the runs (a shard) can be flown anywhere and merged.
//!
//! Modules: [`mod@file`] (schema), `sampling` (distributions, Latin hypercube, Cholesky),
//! [`plan`] (the checked campaign, samples and the scenario of a run), [`execute`] (cells
//! on threads, streamed rows, resume, shards), [`results`] (rows, `runs.csv`,
//! `summary.json`, manifests, merge), [`search`] (envelope search by bisection).

pub mod execute;
pub mod file;
pub mod plan;
pub mod results;
pub mod sampling;
pub mod search;

pub use file::{Knowledge, Perturbation};
pub use plan::Campaign;
