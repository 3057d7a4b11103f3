//! Results for people: figures, the frequency-analysis outputs, the paper reproduction,
//! the campaign report.

pub mod analyze;
pub mod campaign;
pub mod compare;
pub mod design;
pub mod manoeuvre;
pub mod plot;
pub mod reproduce;
