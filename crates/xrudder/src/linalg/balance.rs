//! Balancing of a square matrix before the eigenvalue iteration.
//!
//! A diagonal similarity `D⁻¹ A D` with `D` a power of the radix (so the scaling is exact and
//! leaves the eigenvalues unchanged) is chosen so that, for every `i`, the off-diagonal 1-norms
//! of row `i` and column `i` are within a factor of the radix of each other. A pair is only
//! rescaled when that reduces `c + r` by more than 5 %; sweeps repeat until one changes nothing
//! (at most 100). This is the algorithm of
//! Parlett & Reinsch, "Balancing a matrix for calculation of eigenvalues and eigenvectors",
//! *Numer. Math.* 13 (1969), as in EISPACK `balanc` (without the permutation step that isolates
//! eigenvalues).
//!
//! nalgebra 0.35 has `nalgebra::linalg::balancing::balance_parlett_reinsch`, a variant with
//! the 2-norm of the whole row and column (diagonal included), no sweep cap and the criterion
//! on `‖c‖² + ‖r‖²`. It was tried in place of this function: it picks other scalings, so the
//! eigenvalues differ in the last bits (e.g. a closed-loop pole −1.1459944151543158 becomes
//! −1.1459944151543175), which changes the `design --json` output of two designs and the L1
//! analysis files (6 of the 239 files of `scripts/golden.sh`). The outputs must stay
//! bit-identical, so this hand-written EISPACK variant stays.

use nalgebra::DMatrix;

/// Radix of the floating-point format, used by [`balance`] so that the
/// scaling is exact.
const BALANCE_RADIX: f64 = 2.0;

/// Balances a square matrix in place by an exact diagonal similarity
/// (Parlett–Reinsch / EISPACK `balanc`), which improves the accuracy of the
/// computed eigenvalues for badly scaled matrices.
pub(super) fn balance(a: &mut DMatrix<f64>) {
    let n = a.nrows();
    let sqrdx = BALANCE_RADIX * BALANCE_RADIX;
    let mut done = false;
    let mut sweeps = 0;
    while !done && sweeps < 100 {
        done = true;
        sweeps += 1;
        for i in 0..n {
            let mut c = 0.0;
            let mut r = 0.0;
            for j in 0..n {
                if j != i {
                    c += a[(j, i)].abs();
                    r += a[(i, j)].abs();
                }
            }
            if c != 0.0 && r != 0.0 {
                let mut g = r / BALANCE_RADIX;
                let mut f = 1.0;
                let s = c + r;
                while c < g {
                    f *= BALANCE_RADIX;
                    c *= sqrdx;
                }
                g = r * BALANCE_RADIX;
                while c > g {
                    f /= BALANCE_RADIX;
                    c /= sqrdx;
                }
                if (c + r) / f < 0.95 * s {
                    done = false;
                    let ginv = 1.0 / f;
                    for j in 0..n {
                        a[(i, j)] *= ginv;
                    }
                    for j in 0..n {
                        a[(j, i)] *= f;
                    }
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn balancing_is_an_exact_power_of_two_similarity() {
        // Badly scaled: the off-diagonal entries differ by 12 orders of magnitude.
        let a = DMatrix::from_row_slice(3, 3, &[1.0, 1e6, 0.0, 1e-6, 2.0, 1e3, 0.0, 1e-3, 3.0]);
        let mut b = a.clone();
        balance(&mut b);
        // Diagonal unchanged, off-diagonal entries scaled by d_j / d_i, powers of two.
        for i in 0..3 {
            assert_eq!(b[(i, i)], a[(i, i)]);
            for j in 0..3 {
                if a[(i, j)] != 0.0 {
                    let ratio = b[(i, j)] / a[(i, j)];
                    assert_eq!(ratio, 2f64.powi(ratio.log2().round() as i32), "({i}, {j})");
                }
            }
        }
        // Row and column off-diagonal sums now within a factor of the radix squared.
        for i in 0..3 {
            let (mut c, mut r) = (0.0, 0.0);
            for j in (0..3).filter(|&j| j != i) {
                c += b[(j, i)].abs();
                r += b[(i, j)].abs();
            }
            assert!(c / r < 4.0 && r / c < 4.0, "row {i}: c {c}, r {r}");
        }
        // A similarity: the products of symmetric off-diagonal pairs are kept exactly.
        assert_eq!(b[(0, 1)] * b[(1, 0)], a[(0, 1)] * a[(1, 0)]);
        assert_eq!(b[(1, 2)] * b[(2, 1)], a[(1, 2)] * a[(2, 1)]);
    }

    #[test]
    fn a_zero_row_or_column_is_left_alone() {
        let a = DMatrix::from_row_slice(2, 2, &[1.0, 0.0, 5.0, 2.0]);
        let mut b = a.clone();
        balance(&mut b);
        assert_eq!(a, b);
    }
}
