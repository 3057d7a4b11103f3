//! Offline design (std): Riccati / LQR, and later L1 and MRAC design matrices.

pub mod lqr;
