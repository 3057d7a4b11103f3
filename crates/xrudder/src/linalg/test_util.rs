//! Assertions shared by the unit tests of the solvers.

use nalgebra::linalg::Cholesky;
use nalgebra::{Complex, DMatrix};

use super::dense::max_abs;

/// A `rows x cols` matrix from row-major data.
pub(super) fn m(rows: usize, cols: usize, data: &[f64]) -> DMatrix<f64> {
    DMatrix::from_row_slice(rows, cols, data)
}

pub(super) fn assert_close(actual: f64, expected: f64, tol: f64, what: &str) {
    assert!(
        (actual - expected).abs() <= tol,
        "{what}: got {actual}, expected {expected} (tol {tol})"
    );
}

/// Symmetric to rounding and positive definite.
pub(super) fn assert_spd(s: &DMatrix<f64>) {
    // measured 0 (exactly symmetric) in every caller
    assert!(max_abs(&(s - s.transpose())) <= 4.0 * f64::EPSILON * max_abs(s));
    assert!(
        Cholesky::new(s.clone()).is_some(),
        "S not positive definite: {s}"
    );
}

/// Eigenvalues equal to `expected` (as `(re, im)`, same order) within `tol`.
pub(super) fn assert_eigs(actual: &[Complex<f64>], expected: &[(f64, f64)], tol: f64) {
    assert_eq!(actual.len(), expected.len());
    for (a, &(re, im)) in actual.iter().zip(expected) {
        assert_close(a.re, re, tol, "eigenvalue real part");
        assert_close(a.im, im, tol, "eigenvalue imaginary part");
    }
}
