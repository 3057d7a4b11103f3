//! The vehicle: its file, the 6-DOF model, trim, linearisation and (for the paper's vehicle)
//! calibration of the model to the paper's Table 1.

pub mod build;
pub mod calibrate;
pub mod estimate;
pub mod file;
pub mod hull_waves;
pub mod linearise;
pub mod model;
pub mod params;
pub mod perturb;
pub mod propeller;
pub mod surface;
pub mod trim;
