//! The continuous Lyapunov equation `A' X + X A + Q = 0` and the Stein (discrete Lyapunov)
//! equation `A' X A − X + Q = 0`, solved densely in Kronecker form:
//! `(I ⊗ A' + A' ⊗ I) vec(X) = −vec(Q)` and `(A' ⊗ A' − I) vec(X) = −vec(Q)`, an `n² × n²`
//! system solved by full-pivot LU (Golub & Van Loan, *Matrix Computations*, 4th ed., §7.6.3).
//! O(n⁶), meant for the small `n` (up to about 12) of vehicle models; Bartels–Stewart would be
//! the choice for larger ones. The solutions are unique when no two eigenvalues of `A` sum to
//! zero (Lyapunov) or multiply to one (Stein).

use nalgebra::DMatrix;

use super::dense::{
    all_finite, is_symmetric, shape, solve_dense, symmetrise, unvec, vec_of, Pivoting,
};
use super::DesignError;

/// Solves `A' X + X A + Q = 0` (no validation; dimensions must agree).
pub(super) fn lyap_solve(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    pivoting: Pivoting,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let nn = n * n;
    let mut m = DMatrix::<f64>::zeros(nn, nn);
    // (A'X + XA)_{ij} = sum_k A_{ki} X_{kj} + sum_k X_{ik} A_{kj};
    // X_{kl} sits at position k + l n of vec(X).
    for j in 0..n {
        for i in 0..n {
            let row = i + j * n;
            for k in 0..n {
                m[(row, k + j * n)] += a[(k, i)];
                m[(row, i + k * n)] += a[(k, j)];
            }
        }
    }
    let rhs = -vec_of(q);
    let x = solve_dense(
        m,
        &rhs,
        pivoting,
        "Lyapunov operator (A has two eigenvalues summing to zero)",
    )?;
    Ok(symmetrise(&unvec(&x, n)))
}

/// Solves the Stein (discrete Lyapunov) equation `A' X A - X + Q = 0`.
pub(super) fn stein_solve(
    a: &DMatrix<f64>,
    q: &DMatrix<f64>,
    pivoting: Pivoting,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let nn = n * n;
    let mut m = DMatrix::<f64>::zeros(nn, nn);
    // (A'XA)_{ij} = sum_{k,l} A_{ki} X_{kl} A_{lj}.
    for j in 0..n {
        for i in 0..n {
            let row = i + j * n;
            for l in 0..n {
                for k in 0..n {
                    m[(row, k + l * n)] += a[(k, i)] * a[(l, j)];
                }
            }
            m[(row, row)] -= 1.0;
        }
    }
    let rhs = -vec_of(q);
    let x = solve_dense(
        m,
        &rhs,
        pivoting,
        "Stein operator (A has two eigenvalues whose product is one)",
    )?;
    Ok(symmetrise(&unvec(&x, n)))
}

/// Solves the continuous Lyapunov equation `A' X + X A + Q = 0`.
///
/// Uses the Kronecker-sum formulation `(I ⊗ A' + A' ⊗ I) vec(X) = -vec(Q)`
/// (an `n² x n²` dense system, fine for `n` up to about 12) and returns the
/// symmetrised solution. `Q` must be symmetric.
///
/// # Errors
///
/// [`DesignError::DimensionMismatch`], [`DesignError::NonFinite`],
/// [`DesignError::NotSymmetric`] for invalid input;
/// [`DesignError::Singular`] if `A` has eigenvalues `λi + λj = 0`
/// (no unique solution).
pub fn lyapunov(a: &DMatrix<f64>, q: &DMatrix<f64>) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(DesignError::DimensionMismatch(format!(
            "A must be a non-empty square matrix, but it is {}",
            shape(a)
        )));
    }
    if q.nrows() != n || q.ncols() != n {
        return Err(DesignError::DimensionMismatch(format!(
            "Q must be {n}x{n} (like A), but it is {}",
            shape(q)
        )));
    }
    if !all_finite(a) {
        return Err(DesignError::NonFinite("A"));
    }
    if !all_finite(q) {
        return Err(DesignError::NonFinite("Q"));
    }
    if !is_symmetric(q) {
        return Err(DesignError::NotSymmetric("Q"));
    }
    lyap_solve(a, &symmetrise(q), Pivoting::Strict)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::dense::max_abs;
    use crate::linalg::eigen::{eigenvalues, is_hurwitz};
    use crate::linalg::test_util::{assert_close, m};
    use proptest::prelude::*;

    // 7. Lyapunov.
    #[test]
    fn lyapunov_hand_solved_2x2() {
        // A = [[0, 1], [-2, -3]], Q = I  =>  X = [[5/4, 1/4], [1/4, 1/4]].
        let a = m(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let x = lyapunov(&a, &DMatrix::identity(2, 2)).unwrap();
        let x_exp = m(2, 2, &[1.25, 0.25, 0.25, 0.25]);
        assert!(max_abs(&(&x - &x_exp)) <= 4.0 * f64::EPSILON, "X = {x}"); // measured 0
                                                                           // Diagonal: X = diag(1/2, 1/4) * q.
        let x = lyapunov(
            &m(2, 2, &[-1.0, 0.0, 0.0, -2.0]),
            &m(2, 2, &[2.0, 0.0, 0.0, 4.0]),
        )
        .unwrap();
        assert!(max_abs(&(&x - DMatrix::identity(2, 2))) <= 4.0 * f64::EPSILON); // measured 0
                                                                                 // Singular operator: eigenvalues 1 and -1 sum to zero.
        assert!(matches!(
            lyapunov(&m(2, 2, &[1.0, 0.0, 0.0, -1.0]), &DMatrix::identity(2, 2)),
            Err(DesignError::Singular(_))
        ));
    }

    #[test]
    fn dimension_mismatch_is_refused() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        assert!(matches!(
            lyapunov(&a, &DMatrix::identity(3, 3)),
            Err(DesignError::DimensionMismatch(_))
        ));
        assert!(matches!(
            lyapunov(&m(2, 3, &[0.0; 6]), &DMatrix::identity(2, 2)),
            Err(DesignError::DimensionMismatch(_))
        ));
    }

    #[test]
    fn stein_hand_solved_scalar() {
        // a^2 x - x + q = 0  =>  x = q / (1 - a^2).
        let x = stein_solve(&m(1, 1, &[0.5]), &m(1, 1, &[3.0]), Pivoting::Strict).unwrap();
        assert_close(x[(0, 0)], 4.0, 4e-15, "Stein"); // measured 0; 4.5 ulp
    }

    proptest! {
        // Fixed seed: repeatable runs. The tolerances have about 10x headroom over the worst
        // case measured over 38 x 512 unseeded cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0001),
            ..ProptestConfig::with_cases(512)
        })]

        // 7. Lyapunov residual on random Hurwitz matrices.
        #[test]
        fn lyapunov_random_hurwitz(
            (n, mv, cv) in (1usize..=6).prop_flat_map(|n| (
                Just(n),
                proptest::collection::vec(-2.0f64..2.0, n * n),
                proptest::collection::vec(-2.0f64..2.0, n * n),
            ))
        ) {
            let mut a = DMatrix::from_row_slice(n, n, &mv);
            let shift = eigenvalues(&a)[0].re + 0.5;
            for i in 0..n {
                a[(i, i)] -= shift;
            }
            prop_assert!(is_hurwitz(&a));
            let c = DMatrix::from_row_slice(n, n, &cv);
            let q = c.transpose() * &c;
            let x = lyapunov(&a, &q).unwrap();
            let res = a.transpose() * &x + &x * &a + &q;
            // Worst relative value over 38 runs of 512 random (unseeded) cases: 6.0e-16.
            prop_assert!(res.norm() <= 5e-15 * q.norm().max(1.0) * x.norm().max(1.0),
                "residual {}", res.norm());
            // Q >= 0 and A Hurwitz  =>  X >= 0.
            let min_eig = x.clone().symmetric_eigenvalues().min();
            prop_assert!(min_eig >= -1e-10 * x.norm().max(1.0));
        }
    }
}
