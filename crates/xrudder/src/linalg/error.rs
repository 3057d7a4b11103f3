//! Errors of the linear-algebra module. [`DesignError`] is returned by the matrix-equation
//! solvers (Riccati, Lyapunov) and the design functions built on them;
//! [`StateSpaceError`] by the state-space systems. Nothing here depends on the rest of the
//! crate: `crate::error::Error::Design` and the analysis errors wrap or convert them.

/// Errors of the matrix-equation solvers and of the design functions built on them.
#[derive(Debug, thiserror::Error, Clone, PartialEq)]
pub enum DesignError {
    /// Matrix dimensions are inconsistent (the message says which ones).
    #[error("dimension mismatch: {0}")]
    DimensionMismatch(String),
    /// A matrix contains NaN or infinite entries.
    #[error("matrix {0} contains NaN or infinite entries")]
    NonFinite(&'static str),
    /// A matrix that must be symmetric is not (the payload names it).
    #[error("matrix {0} must be symmetric but is not")]
    NotSymmetric(&'static str),
    /// A matrix that must be positive definite is not (the payload names it).
    #[error("matrix {0} must be positive definite but is not (its Cholesky factorisation failed)")]
    NotPositiveDefinite(&'static str),
    /// A matrix that must be positive semidefinite has a negative eigenvalue.
    #[error("matrix {0} must be positive semidefinite but has a negative eigenvalue")]
    NotPositiveSemidefinite(&'static str),
    /// The pair `(A, B)` is not controllable.
    #[error("the pair (A, B) is not controllable: controllability matrix has rank {rank} of {n}")]
    Uncontrollable {
        /// Numerical rank of the controllability matrix `[B AB ... A^(n-1) B]`.
        rank: usize,
        /// State dimension (the rank required for controllability).
        n: usize,
    },
    /// The Hamiltonian matrix has eigenvalues on (or numerically on) the
    /// imaginary axis, so no stabilising Riccati solution exists.
    #[error(
        "the Hamiltonian matrix has eigenvalues on (or numerically too close to) the imaginary \
         axis, so the Riccati equation has no stabilising solution: the pair (A, Q) is not \
         detectable or the pair (A, B) is not stabilisable"
    )]
    ImaginaryAxisEigenvalue,
    /// The discrete-time analogue of [`DesignError::ImaginaryAxisEigenvalue`]:
    /// `A` has a mode on the unit circle that `Q` does not observe.
    #[error(
        "the symplectic pencil has eigenvalues on (or numerically too close to) the unit circle, \
         so the discrete Riccati equation has no stabilising solution: the pair (A, Q) has an \
         unobservable mode on the unit circle (not detectable)"
    )]
    UnitCircleEigenvalue,
    /// An iterative algorithm did not converge (the payload names it).
    #[error("the {0} did not converge")]
    NotConverged(&'static str),
    /// A matrix that had to be inverted is (numerically) singular.
    #[error("a required matrix is singular: {0}")]
    Singular(&'static str),
    /// The computed Riccati solution does not stabilise the closed loop.
    #[error(
        "the computed Riccati solution does not stabilise the closed loop: A - B K still has \
         eigenvalues with non-negative real part (continuous time) or of modulus at least one \
         (discrete time)"
    )]
    NotStabilising,
    /// A Bryson maximum is not a finite, strictly positive number.
    #[error(
        "Bryson maximum number {index} is {value}, but every maximum must be a finite, strictly \
         positive number"
    )]
    InvalidMaximum {
        /// Zero-based position of the offending entry.
        index: usize,
        /// The offending value.
        value: f64,
    },
}

/// Errors of a [`StateSpace`](super::StateSpace) system.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum StateSpaceError {
    /// The matrices of a system do not fit together.
    #[error("inconsistent dimensions: {0}")]
    Dimension(String),
    /// The system has a pole with Re λ ≥ 0 (so, e.g., its L1 norm is infinite).
    #[error("unstable system: {0}")]
    Unstable(String),
}
