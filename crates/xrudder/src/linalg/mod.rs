//! Dense linear algebra for the offline design and the analysis: eigenvalues, Riccati,
//! Lyapunov and Stein equations, controllability, polynomials and state-space systems.
//!
//! One file per algorithm, each with its method and references in the module docs:
//!
//! | module | what |
//! |---|---|
//! | `balance` (private) | Parlett–Reinsch balancing before the eigenvalue iteration |
//! | [`eigen`] | eigenvalues by Hessenberg reduction and Francis double-shift QR; Hurwitz / Schur stability |
//! | [`riccati`] | CARE (matrix sign function + Newton–Kleinman) and DARE (doubling + Hewer), residuals |
//! | [`lyapunov`](mod@lyapunov) | Lyapunov and Stein equations in Kronecker form |
//! | [`controllability`] | numerical rank of `[B AB … A^(n−1) B]` |
//! | [`poly`] | polynomials, characteristic polynomial, transfer-function numerators and realisation |
//! | [`state_space`] | the [`StateSpace`] system: interconnections, frequency response, ZOH, poles |
//! | [`l1_norm`] | the L1 (peak-to-peak) norm of a stable system by impulse-response quadrature |
//! | `dense` (private) | norms, symmetry checks, the pivot-checked LU solve, `vec`/`unvec` |
//!
//! The main items are re-exported here (`crate::linalg::eigenvalues`, ...). This module uses
//! no other module of the crate; its errors ([`DesignError`], [`StateSpaceError`]) are
//! wrapped or converted by `crate::error::Error` and the analysis errors. The LQR design on
//! top of the Riccati solvers lives in `crate::design::lqr`.

mod balance;
pub mod controllability;
mod dense;
pub mod eigen;
mod error;
pub mod l1_norm;
pub mod lyapunov;
pub mod poly;
pub mod riccati;
pub mod state_space;
#[cfg(test)]
mod test_util;

pub use controllability::controllability_rank;
pub use eigen::{eigenvalues, is_hurwitz, is_schur_stable, spectral_radius};
pub use error::{DesignError, StateSpaceError};
pub use lyapunov::lyapunov;
pub use riccati::{care, care_residual, dare_residual, solve_care, solve_dare, RiccatiSolution};
pub use state_space::{zoh, StateSpace};
