//! Controllability of a pair `(A, B)`: the numerical rank of the Kalman controllability
//! matrix `[B AB … A^(n−1) B]` by singular values, after scaling `A` and the columns of `B`
//! (Kailath, *Linear Systems*, 1980, §2.3; the rank decision by SVD as in Golub & Van Loan,
//! *Matrix Computations*, 4th ed., §5.4.1). Fine for the small state dimensions of the vehicle
//! plane models; for large `n` the staircase form is the robust choice.

use nalgebra::linalg::SVD;
use nalgebra::DMatrix;

use super::dense::{all_finite, decomposition_budget};

/// Relative tolerance for the controllability rank (times `n`).
const RANK_TOL: f64 = 1e-9;

/// Numerical rank of the controllability matrix `[B AB ... A^(n-1) B]`.
///
/// To make the rank decision insensitive to scaling, `A` is divided by its
/// Frobenius norm and every column of `B` is normalised to unit length
/// (neither changes the rank in exact arithmetic). The rank is the number of
/// singular values above `1e-9 * n * sigma_max`.
///
/// Returns 0 if the dimensions are inconsistent, the matrices contain
/// non-finite entries, or the SVD fails.
pub fn controllability_rank(a: &DMatrix<f64>, b: &DMatrix<f64>) -> usize {
    let n = a.nrows();
    let m = b.ncols();
    if n == 0 || a.ncols() != n || b.nrows() != n || m == 0 {
        return 0;
    }
    if !all_finite(a) || !all_finite(b) {
        return 0;
    }
    let a_norm = a.norm();
    let a_s = if a_norm > 0.0 { a / a_norm } else { a.clone() };
    let mut b_s = b.clone();
    for mut col in b_s.column_iter_mut() {
        let c = col.norm();
        if c > 0.0 {
            col /= c;
        }
    }
    let mut ctrb = DMatrix::<f64>::zeros(n, n * m);
    let mut block = b_s;
    for k in 0..n {
        ctrb.view_mut((0, k * m), (n, m)).copy_from(&block);
        if k + 1 < n {
            block = &a_s * block;
        }
    }
    let Some(svd) = SVD::try_new(
        ctrb,
        false,
        false,
        f64::EPSILON,
        decomposition_budget(n * (m + 1)),
    ) else {
        return 0;
    };
    let s_max = svd.singular_values.iter().copied().fold(0.0, f64::max);
    // `s_max` is a max-fold from 0, so it is never NaN.
    if s_max <= 0.0 {
        return 0;
    }
    let tol = RANK_TOL * s_max * n as f64;
    svd.singular_values.iter().filter(|&&s| s > tol).count()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn m(rows: usize, cols: usize, data: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, data)
    }

    #[test]
    fn rank_of_controllable_and_uncontrollable_pairs() {
        // Double integrator driven through the velocity: controllable.
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(controllability_rank(&a, &m(2, 1, &[0.0, 1.0])), 2);
        // Driven through the position only: the velocity is unreachable.
        assert_eq!(controllability_rank(&a, &m(2, 1, &[1.0, 0.0])), 1);
        // Decoupled modes, one actuated.
        let a = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        assert_eq!(controllability_rank(&a, &m(2, 1, &[1.0, 0.0])), 1);
        assert_eq!(controllability_rank(&a, &m(2, 1, &[1.0, 1.0])), 2);
        // The rank decision does not depend on the scaling of A or B.
        assert_eq!(
            controllability_rank(&(&a * 1e8), &m(2, 1, &[1e-8, 1e-8])),
            2
        );
        assert_eq!(
            controllability_rank(&m(2, 2, &[0.0; 4]), &m(2, 1, &[0.0, 0.0])),
            0
        );
    }

    #[test]
    fn inconsistent_or_non_finite_input_has_rank_zero() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        assert_eq!(controllability_rank(&a, &m(3, 1, &[0.0, 1.0, 0.0])), 0);
        assert_eq!(controllability_rank(&a, &DMatrix::zeros(2, 0)), 0);
        assert_eq!(
            controllability_rank(&m(2, 2, &[f64::NAN, 1.0, 0.0, 0.0]), &m(2, 1, &[0.0, 1.0])),
            0
        );
    }
}
