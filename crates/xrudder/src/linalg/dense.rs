//! Small dense helpers shared by the solvers: norms, symmetry and finiteness checks, the
//! full-pivot LU solve with a pivot-ratio test, and the column-major vectorisation used by the
//! Kronecker form of the Lyapunov and Stein operators (`vec(A X B) = (Bᵀ ⊗ A) vec(X)`).

use nalgebra::linalg::FullPivLU;
use nalgebra::DMatrix;

use super::DesignError;

/// Relative tolerance of the symmetry checks (on the max-abs norm).
pub(super) const SYMMETRY_TOL: f64 = 1e-9;

/// Induced 1-norm (maximum absolute column sum).
pub(super) fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Largest absolute entry.
pub(super) fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |acc: f64, x| acc.max(x.abs()))
}

pub(super) fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

pub(super) fn symmetrise(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

pub(super) fn is_symmetric(m: &DMatrix<f64>) -> bool {
    let asym = max_abs(&(m - m.transpose()));
    asym <= SYMMETRY_TOL * max_abs(m)
}

pub(super) fn shape(m: &DMatrix<f64>) -> String {
    format!("{}x{}", m.nrows(), m.ncols())
}

/// Generous iteration budget for nalgebra's iterative decompositions.
pub(super) fn decomposition_budget(dim: usize) -> usize {
    1000 + 200 * dim
}

/// Pivot-ratio tolerance of [`solve_dense`].
#[derive(Clone, Copy)]
pub(super) enum Pivoting {
    /// Refuse numerically singular systems (smallest/largest full-pivot LU
    /// pivot below `eps * dim`).
    Strict,
    /// Only refuse exactly singular systems; used for Newton corrections,
    /// which are accepted only if they reduce the residual.
    Permissive,
}

/// Solves the dense linear system `M x = rhs` by full-pivot LU, refusing
/// singular `M` (see [`Pivoting`]).
pub(super) fn solve_dense(
    m: DMatrix<f64>,
    rhs: &DMatrix<f64>,
    pivoting: Pivoting,
    what: &'static str,
) -> Result<DMatrix<f64>, DesignError> {
    let dim = m.nrows();
    let pivot_tol = match pivoting {
        Pivoting::Strict => f64::EPSILON * dim as f64,
        Pivoting::Permissive => 0.0,
    };
    let lu = FullPivLU::new(m);
    let u = lu.u();
    let mut max_pivot = 0.0_f64;
    let mut min_pivot = f64::INFINITY;
    for i in 0..dim {
        let p = u[(i, i)].abs();
        max_pivot = max_pivot.max(p);
        min_pivot = min_pivot.min(p);
    }
    if !(max_pivot.is_finite() && max_pivot > 0.0) || min_pivot <= pivot_tol * max_pivot {
        return Err(DesignError::Singular(what));
    }
    let x = lu.solve(rhs).ok_or(DesignError::Singular(what))?;
    if all_finite(&x) {
        Ok(x)
    } else {
        Err(DesignError::Singular(what))
    }
}

/// Reshapes a column-major `n*n` vector into an `n x n` matrix.
pub(super) fn unvec(x: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    DMatrix::from_iterator(n, n, x.iter().copied())
}

/// Column-major vectorisation as an `n*n x 1` matrix.
pub(super) fn vec_of(m: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_iterator(m.len(), 1, m.iter().copied())
}
