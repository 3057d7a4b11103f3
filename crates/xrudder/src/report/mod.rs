//! Results for people: metrics, figures, frequency analysis, reports.

pub mod analysis;
pub mod analyze;
pub mod plot;
pub mod reproduce;
