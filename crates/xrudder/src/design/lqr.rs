//! Linear-quadratic regulator design.
//!
//! This module solves the continuous-time algebraic Riccati equation (CARE)
//!
//! ```text
//! A' S + S A - S B R^-1 B' S + Q = 0
//! ```
//!
//! and the discrete-time algebraic Riccati equation (DARE)
//!
//! ```text
//! A' S A - S - A' S B (R + B' S B)^-1 B' S A + Q = 0
//! ```
//!
//! for their stabilising solutions and returns LQR gains in the
//! python-control convention `u = -K x`.
//!
//! * CARE: matrix sign function of the Hamiltonian matrix by the
//!   determinant-scaled Newton iteration, followed by Newton–Kleinman
//!   polishing steps.
//! * DARE: structure-preserving doubling algorithm (SDA), followed by
//!   Newton (Hewer) polishing steps.
//!
//! Both solvers validate their inputs first (dimensions, finiteness,
//! symmetry, `R > 0`, `Q >= 0`, controllability of `(A, B)`) and verify that
//! the resulting closed loop is asymptotically stable.
//!
//! The dense Lyapunov/Stein solvers use the Kronecker-product formulation and
//! are intended for the small state dimensions of vehicle models
//! (`n` up to about 12).

use nalgebra::linalg::{Cholesky, FullPivLU, Hessenberg, Schur, SymmetricEigen, SVD};
use nalgebra::{Complex, DMatrix, Dyn};

/// Errors of the design functions.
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

/// Result of an LQR design, python-control style (K, S, E).
#[derive(Debug, Clone)]
pub struct LqrSolution {
    /// State-feedback gain (`m x n`); the control law is `u = -K x`.
    pub k: DMatrix<f64>,
    /// Stabilising solution of the Riccati equation (`n x n`, symmetric).
    pub s: DMatrix<f64>,
    /// Eigenvalues of `A - B K`, sorted by real part descending, then by
    /// imaginary part descending.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// Normalised Riccati residual `||Res(S)||_F / max(1, ||Q||_F)`, where
    /// `Res` is the CARE (for [`lqr`]) or the DARE (for [`dlqr`]) left-hand side.
    pub residual: f64,
}

// ---------------------------------------------------------------------------
// Tuning constants
// ---------------------------------------------------------------------------

/// Relative tolerance of the symmetry checks (on the max-abs norm).
const SYMMETRY_TOL: f64 = 1e-9;
/// Relative tolerance for the smallest eigenvalue of Q.
const PSD_TOL: f64 = 1e-12;
/// Relative tolerance for the controllability rank (times `n`).
const RANK_TOL: f64 = 1e-9;
/// Relative distance of Hamiltonian eigenvalues to the imaginary axis below
/// which the problem is refused.
const IMAG_AXIS_TOL: f64 = 1e-9;
/// Maximum number of Newton iterations for the matrix sign function.
const MAX_SIGN_ITER: usize = 100;
/// Convergence tolerance of the sign iteration (relative, 1-norm).
const SIGN_TOL: f64 = 1e-12;
/// Maximum number of doubling steps for the DARE.
const MAX_SDA_ITER: usize = 100;
/// Convergence tolerance of the doubling iteration (relative, 1-norm).
const SDA_TOL: f64 = 1e-13;
/// Maximum number of Newton polishing steps.
const MAX_POLISH_STEPS: usize = 3;

// ---------------------------------------------------------------------------
// Small helpers
// ---------------------------------------------------------------------------

/// Induced 1-norm (maximum absolute column sum).
fn norm1(m: &DMatrix<f64>) -> f64 {
    m.column_iter()
        .map(|c| c.iter().map(|x| x.abs()).sum::<f64>())
        .fold(0.0, f64::max)
}

/// Largest absolute entry.
fn max_abs(m: &DMatrix<f64>) -> f64 {
    m.iter().fold(0.0, |acc: f64, x| acc.max(x.abs()))
}

fn all_finite(m: &DMatrix<f64>) -> bool {
    m.iter().all(|x| x.is_finite())
}

fn symmetrise(m: &DMatrix<f64>) -> DMatrix<f64> {
    (m + m.transpose()) * 0.5
}

fn is_symmetric(m: &DMatrix<f64>) -> bool {
    let asym = max_abs(&(m - m.transpose()));
    asym <= SYMMETRY_TOL * max_abs(m)
}

fn shape(m: &DMatrix<f64>) -> String {
    format!("{}x{}", m.nrows(), m.ncols())
}

/// Generous iteration budget for nalgebra's iterative decompositions.
fn decomposition_budget(dim: usize) -> usize {
    1000 + 200 * dim
}

fn sort_eigenvalues(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
}

/// Checks the dimensions of an `(A, B, Q, R)` quadruple; returns `(n, m)`.
fn check_dimensions(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<(usize, usize), DesignError> {
    let n = a.nrows();
    if n == 0 || a.ncols() != n {
        return Err(DesignError::DimensionMismatch(format!(
            "A must be a non-empty square matrix, but it is {}",
            shape(a)
        )));
    }
    let m = b.ncols();
    if b.nrows() != n || m == 0 {
        return Err(DesignError::DimensionMismatch(format!(
            "B must have {n} rows (like A) and at least one column, but it is {}",
            shape(b)
        )));
    }
    if q.nrows() != n || q.ncols() != n {
        return Err(DesignError::DimensionMismatch(format!(
            "Q must be {n}x{n} (like A), but it is {}",
            shape(q)
        )));
    }
    if r.nrows() != m || r.ncols() != m {
        return Err(DesignError::DimensionMismatch(format!(
            "R must be {m}x{m} (B has {m} columns), but it is {}",
            shape(r)
        )));
    }
    Ok((n, m))
}

/// Validated problem data shared by the continuous and discrete designs.
struct Problem {
    /// Symmetrised Q.
    q: DMatrix<f64>,
    /// Symmetrised R.
    r: DMatrix<f64>,
    /// Cholesky factor of R.
    r_chol: Cholesky<f64, Dyn>,
    /// `G = B R^-1 B'` (symmetrised).
    g: DMatrix<f64>,
}

fn validate(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<Problem, DesignError> {
    let (n, _m) = check_dimensions(a, b, q, r)?;
    for (mat, name) in [(a, "A"), (b, "B"), (q, "Q"), (r, "R")] {
        if !all_finite(mat) {
            return Err(DesignError::NonFinite(name));
        }
    }
    if !is_symmetric(q) {
        return Err(DesignError::NotSymmetric("Q"));
    }
    if !is_symmetric(r) {
        return Err(DesignError::NotSymmetric("R"));
    }
    let q = symmetrise(q);
    let r = symmetrise(r);
    let r_chol = Cholesky::new(r.clone()).ok_or(DesignError::NotPositiveDefinite("R"))?;

    let q_norm = q.norm();
    if q_norm > 0.0 {
        let eig = SymmetricEigen::try_new(q.clone(), f64::EPSILON, decomposition_budget(n)).ok_or(
            DesignError::NotConverged("symmetric eigenvalue decomposition of Q"),
        )?;
        let min_eig = eig
            .eigenvalues
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if min_eig < -PSD_TOL * q_norm {
            return Err(DesignError::NotPositiveSemidefinite("Q"));
        }
    }

    let rank = controllability_rank(a, b);
    if rank < n {
        return Err(DesignError::Uncontrollable { rank, n });
    }

    let g = symmetrise(&(b * r_chol.solve(&b.transpose())));
    Ok(Problem { q, r, r_chol, g })
}

/// CARE residual matrix `A'S + SA - S B R^-1 B' S + Q` (not symmetrised)
/// and the gain `K = R^-1 B' S`.
///
/// The quadratic term is evaluated as `(S B) K`, which avoids the
/// cancellation of `(S G) S` when `||K||` is much smaller than `||S|| ||B||`.
fn care_residual_and_gain(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    r_chol: &Cholesky<f64, Dyn>,
    q: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> (DMatrix<f64>, DMatrix<f64>) {
    let k = r_chol.solve(&(b.transpose() * s));
    let sa = s * a;
    let res = sa.transpose() + sa - (s * b) * &k + q;
    (res, k)
}

/// DARE residual matrix `A'SA - S - A'SB (R + B'SB)^-1 B'SA + Q`, together
/// with the gain `K = (R + B'SB)^-1 B'SA`.
fn dare_residual_matrix(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> Result<(DMatrix<f64>, DMatrix<f64>), DesignError> {
    let bts = b.transpose() * s;
    let rbsb = symmetrise(&(r + &bts * b));
    let chol =
        Cholesky::new(rbsb).ok_or(DesignError::Singular("R + B' S B is not positive definite"))?;
    let bt_s_a = bts * a;
    let k = chol.solve(&bt_s_a);
    let res = a.transpose() * s * a - s - bt_s_a.transpose() * &k + q;
    Ok((symmetrise(&res), k))
}

/// Pivot-ratio tolerance of [`solve_dense`].
#[derive(Clone, Copy)]
enum Pivoting {
    /// Refuse numerically singular systems (smallest/largest full-pivot LU
    /// pivot below `eps * dim`).
    Strict,
    /// Only refuse exactly singular systems; used for Newton corrections,
    /// which are accepted only if they reduce the residual.
    Permissive,
}

/// Solves the dense linear system `M x = rhs` by full-pivot LU, refusing
/// singular `M` (see [`Pivoting`]).
fn solve_dense(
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
fn unvec(x: &DMatrix<f64>, n: usize) -> DMatrix<f64> {
    DMatrix::from_iterator(n, n, x.iter().copied())
}

/// Column-major vectorisation as an `n*n x 1` matrix.
fn vec_of(m: &DMatrix<f64>) -> DMatrix<f64> {
    DMatrix::from_iterator(m.len(), 1, m.iter().copied())
}

/// Solves `A' X + X A + Q = 0` (no validation; dimensions must agree).
fn lyap_solve(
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
fn stein_solve(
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

/// Radix of the floating-point format, used by [`balance`] so that the
/// scaling is exact.
const BALANCE_RADIX: f64 = 2.0;
/// Maximum number of QR sweeps per eigenvalue in [`hessenberg_qr_eigenvalues`].
const MAX_QR_SWEEPS: usize = 60;

/// Balances a square matrix in place by an exact diagonal similarity
/// (Parlett–Reinsch / EISPACK `balanc`), which improves the accuracy of the
/// computed eigenvalues for badly scaled matrices.
fn balance(a: &mut DMatrix<f64>) {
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

/// Eigenvalues of an upper Hessenberg matrix by the Francis double-shift QR
/// algorithm with exceptional shifts (EISPACK `hqr`). Entries below the first
/// subdiagonal are ignored. Returns `None` if some eigenvalue needs more than
/// [`MAX_QR_SWEEPS`] sweeps or the result is not finite.
#[allow(clippy::many_single_char_names)]
fn hessenberg_qr_eigenvalues(h: &DMatrix<f64>) -> Option<Vec<Complex<f64>>> {
    let n = h.nrows();
    if n == 0 {
        return Some(Vec::new());
    }
    // One-based working copy (index 0 unused) to keep the classical indexing.
    let mut a = vec![vec![0.0_f64; n + 1]; n + 1];
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            a[i][j] = h[(i - 1, j - 1)];
        }
    }
    let mut wr = vec![0.0_f64; n + 1];
    let mut wi = vec![0.0_f64; n + 1];
    let mut anorm = 0.0;
    for i in 1..=n {
        for j in i.saturating_sub(1).max(1)..=n {
            anorm += a[i][j].abs();
        }
    }
    let mut nn = n;
    let mut t = 0.0;
    while nn >= 1 {
        let mut its = 0;
        loop {
            // Look for a single small subdiagonal element.
            let mut l = nn;
            while l >= 2 {
                let mut s = a[l - 1][l - 1].abs() + a[l][l].abs();
                if s == 0.0 {
                    s = anorm;
                }
                if a[l][l - 1].abs() + s == s {
                    a[l][l - 1] = 0.0;
                    break;
                }
                l -= 1;
            }
            let mut x = a[nn][nn];
            if l == nn {
                // One root found.
                wr[nn] = x + t;
                wi[nn] = 0.0;
                nn -= 1;
            } else {
                let mut y = a[nn - 1][nn - 1];
                let mut w = a[nn][nn - 1] * a[nn - 1][nn];
                if l == nn - 1 {
                    // Two roots found.
                    let p = 0.5 * (y - x);
                    let q = p * p + w;
                    let mut z = q.abs().sqrt();
                    x += t;
                    if q >= 0.0 {
                        z = p + if p >= 0.0 { z } else { -z };
                        wr[nn - 1] = x + z;
                        wr[nn] = x + z;
                        if z != 0.0 {
                            wr[nn] = x - w / z;
                        }
                        wi[nn - 1] = 0.0;
                        wi[nn] = 0.0;
                    } else {
                        wr[nn - 1] = x + p;
                        wr[nn] = x + p;
                        wi[nn - 1] = z;
                        wi[nn] = -z;
                    }
                    nn -= 2;
                } else {
                    if its >= MAX_QR_SWEEPS {
                        return None;
                    }
                    if its > 0 && its % 10 == 0 {
                        // Exceptional shift.
                        t += x;
                        for (i, row) in a.iter_mut().enumerate().take(nn + 1).skip(1) {
                            row[i] -= x;
                        }
                        let s = a[nn][nn - 1].abs() + a[nn - 1][nn - 2].abs();
                        x = 0.75 * s;
                        y = x;
                        w = -0.4375 * s * s;
                    }
                    its += 1;
                    // Look for two consecutive small subdiagonal elements.
                    let mut m = nn - 2;
                    let mut p;
                    let mut q;
                    let mut r;
                    loop {
                        let z = a[m][m];
                        r = x - z;
                        let s = y - z;
                        p = (r * s - w) / a[m + 1][m] + a[m][m + 1];
                        q = a[m + 1][m + 1] - z - r - s;
                        r = a[m + 2][m + 1];
                        let s = p.abs() + q.abs() + r.abs();
                        p /= s;
                        q /= s;
                        r /= s;
                        if m == l {
                            break;
                        }
                        let u = a[m][m - 1].abs() * (q.abs() + r.abs());
                        let v = p.abs() * (a[m - 1][m - 1].abs() + z.abs() + a[m + 1][m + 1].abs());
                        if u + v == v {
                            break;
                        }
                        m -= 1;
                    }
                    for i in (m + 2)..=nn {
                        a[i][i - 2] = 0.0;
                        if i != m + 2 {
                            a[i][i - 3] = 0.0;
                        }
                    }
                    // Double QR step on rows l..nn and columns m..nn.
                    for k in m..nn {
                        if k != m {
                            p = a[k][k - 1];
                            q = a[k + 1][k - 1];
                            r = 0.0;
                            if k != nn - 1 {
                                r = a[k + 2][k - 1];
                            }
                            x = p.abs() + q.abs() + r.abs();
                            if x != 0.0 {
                                p /= x;
                                q /= x;
                                r /= x;
                            }
                        }
                        let norm = (p * p + q * q + r * r).sqrt();
                        let s = if p >= 0.0 { norm } else { -norm };
                        if s != 0.0 {
                            if k == m {
                                if l != m {
                                    a[k][k - 1] = -a[k][k - 1];
                                }
                            } else {
                                a[k][k - 1] = -s * x;
                            }
                            p += s;
                            x = p / s;
                            y = q / s;
                            let z = r / s;
                            q /= p;
                            r /= p;
                            for j in k..=nn {
                                let mut pp = a[k][j] + q * a[k + 1][j];
                                if k != nn - 1 {
                                    pp += r * a[k + 2][j];
                                    a[k + 2][j] -= pp * z;
                                }
                                a[k + 1][j] -= pp * y;
                                a[k][j] -= pp * x;
                            }
                            let mmin = if nn < k + 3 { nn } else { k + 3 };
                            for row in a.iter_mut().take(mmin + 1).skip(l) {
                                let mut pp = x * row[k] + y * row[k + 1];
                                if k != nn - 1 {
                                    pp += z * row[k + 2];
                                    row[k + 2] -= pp * r;
                                }
                                row[k + 1] -= pp * q;
                                row[k] -= pp;
                            }
                        }
                    }
                }
            }
            if l + 1 >= nn {
                break;
            }
        }
    }
    let out: Vec<Complex<f64>> = (1..=n).map(|i| Complex::new(wr[i], wi[i])).collect();
    if out.iter().all(|z| z.re.is_finite() && z.im.is_finite()) {
        Some(out)
    } else {
        None
    }
}

/// Matrix sign function by the determinant-scaled Newton iteration.
fn matrix_sign(h: &DMatrix<f64>) -> Result<DMatrix<f64>, DesignError> {
    let dim = h.nrows();
    let mut z = h.clone();
    let mut scaling = true;
    let mut prev_diff = f64::INFINITY;
    for _ in 0..MAX_SIGN_ITER {
        let lu = z.clone().lu();
        let u = lu.u();
        let mut log_det = 0.0;
        for i in 0..dim {
            let d = u[(i, i)].abs();
            if d == 0.0 || !d.is_finite() {
                return Err(DesignError::ImaginaryAxisEigenvalue);
            }
            log_det += d.ln();
        }
        let z_inv = lu
            .try_inverse()
            .ok_or(DesignError::ImaginaryAxisEigenvalue)?;
        if !all_finite(&z_inv) {
            return Err(DesignError::ImaginaryAxisEigenvalue);
        }
        let c = if scaling {
            (log_det / dim as f64).exp()
        } else {
            1.0
        };
        let z_new = (&z / c + z_inv * c) * 0.5;
        if !all_finite(&z_new) {
            return Err(DesignError::ImaginaryAxisEigenvalue);
        }
        let diff = norm1(&(&z_new - &z));
        let z_norm = norm1(&z);
        z = z_new;
        if diff <= SIGN_TOL * z_norm {
            return Ok(z);
        }
        // Near convergence, stop scaling to recover quadratic convergence.
        if diff <= 1e-2 * z_norm {
            if !scaling && diff <= 1e-8 * z_norm && diff >= prev_diff {
                // Stagnation at rounding level; polishing will clean up.
                return Ok(z);
            }
            scaling = false;
        }
        prev_diff = diff;
    }
    Err(DesignError::NotConverged(
        "Newton iteration for the matrix sign function of the Hamiltonian",
    ))
}

/// Solves the CARE for validated data; returns the stabilising `S`.
fn care_solve(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: &Problem,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let mut h = DMatrix::<f64>::zeros(2 * n, 2 * n);
    h.view_mut((0, 0), (n, n)).copy_from(a);
    h.view_mut((0, n), (n, n)).copy_from(&(-&p.g));
    h.view_mut((n, 0), (n, n)).copy_from(&(-&p.q));
    h.view_mut((n, n), (n, n)).copy_from(&(-a.transpose()));

    let h_norm = h.norm();
    let h_eig = eigenvalues(&h);
    if h_eig.len() != 2 * n
        || h_eig
            .iter()
            .any(|l| !l.re.is_finite() || l.re.abs() <= IMAG_AXIS_TOL * h_norm)
    {
        return Err(DesignError::ImaginaryAxisEigenvalue);
    }

    let w = matrix_sign(&h)?;
    let eye = DMatrix::<f64>::identity(n, n);
    let mut lhs = DMatrix::<f64>::zeros(2 * n, n);
    lhs.view_mut((0, 0), (n, n))
        .copy_from(&w.view((0, n), (n, n)));
    lhs.view_mut((n, 0), (n, n))
        .copy_from(&(w.view((n, n), (n, n)) + &eye));
    let mut rhs = DMatrix::<f64>::zeros(2 * n, n);
    rhs.view_mut((0, 0), (n, n))
        .copy_from(&(-(w.view((0, 0), (n, n)) + &eye)));
    rhs.view_mut((n, 0), (n, n))
        .copy_from(&(-w.view((n, 0), (n, n))));

    let svd = SVD::try_new(lhs, true, true, f64::EPSILON, decomposition_budget(3 * n)).ok_or(
        DesignError::NotConverged("singular value decomposition of the sign-function system"),
    )?;
    let s_max = svd.singular_values.iter().copied().fold(0.0, f64::max);
    let s_min = svd
        .singular_values
        .iter()
        .copied()
        .fold(f64::INFINITY, f64::min);
    if !(s_max > 0.0) || s_min <= 1e-12 * s_max {
        return Err(DesignError::ImaginaryAxisEigenvalue);
    }
    let s = svd
        .solve(&rhs, 0.0)
        .map_err(|_| DesignError::Singular("stacked sign-function system [W12; W22 + I]"))?;
    let mut s = symmetrise(&s);
    if !all_finite(&s) {
        return Err(DesignError::ImaginaryAxisEigenvalue);
    }

    // Newton–Kleinman polishing: (A - B K)' D + D (A - B K) + Res(S) = 0.
    let (res, mut k) = care_residual_and_gain(a, b, &p.r_chol, &p.q, &s);
    let mut res = symmetrise(&res);
    let mut res_norm = res.norm();
    for _ in 0..MAX_POLISH_STEPS {
        if res_norm == 0.0 {
            break;
        }
        let ac = a - b * &k;
        let Ok(delta) = lyap_solve(&ac, &res, Pivoting::Permissive) else {
            break;
        };
        let s_new = symmetrise(&(&s + delta));
        let (res_new, k_new) = care_residual_and_gain(a, b, &p.r_chol, &p.q, &s_new);
        let res_new = symmetrise(&res_new);
        let res_new_norm = res_new.norm();

        if res_new_norm.is_finite() && res_new_norm < res_norm {
            s = s_new;
            k = k_new;
            res = res_new;
            res_norm = res_new_norm;
        } else {
            break;
        }
    }
    Ok(s)
}

/// Solves the DARE for validated data by the structure-preserving doubling
/// algorithm; returns the stabilising `S`.
fn dare_solve(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: &Problem,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = p.g.clone();
    let mut hk = p.q.clone();
    let mut converged = false;
    let mut prev_diff = f64::INFINITY;
    for _ in 0..MAX_SDA_ITER {
        let w = &eye + &gk * &hk;
        let lu = w.lu();
        let w_inv_a = lu
            .solve(&ak)
            .ok_or(DesignError::Singular("I + G H in the doubling iteration"))?;
        let w_inv_g = lu
            .solve(&gk)
            .ok_or(DesignError::Singular("I + G H in the doubling iteration"))?;
        let a_next = &ak * &w_inv_a;
        let g_next = symmetrise(&(&gk + &ak * w_inv_g * ak.transpose()));
        let h_next = symmetrise(&(&hk + ak.transpose() * &hk * &w_inv_a));
        if !(all_finite(&a_next) && all_finite(&g_next) && all_finite(&h_next)) {
            return Err(DesignError::NotConverged(
                "doubling iteration for the discrete Riccati equation (it diverged)",
            ));
        }
        let diff = norm1(&(&h_next - &hk));
        let h_norm = norm1(&h_next);
        ak = a_next;
        gk = g_next;
        hk = h_next;
        if diff <= SDA_TOL * h_norm {
            converged = true;
            break;
        }
        if diff <= 1e-8 * h_norm && diff >= prev_diff {
            // Stagnation at rounding level; polishing will clean up.
            converged = true;
            break;
        }
        prev_diff = diff;
    }
    if !converged {
        return Err(DesignError::NotConverged(
            "doubling iteration for the discrete Riccati equation (the symplectic pencil may \
             have eigenvalues on the unit circle)",
        ));
    }
    let mut s = hk;

    // Newton (Hewer) polishing: Ac' D Ac - D + Res(S) = 0.
    let (mut res, mut k) = dare_residual_matrix(a, b, &p.q, &p.r, &s)?;
    let mut res_norm = res.norm();
    for _ in 0..MAX_POLISH_STEPS {
        if res_norm == 0.0 {
            break;
        }
        let ac = a - b * &k;
        let Ok(delta) = stein_solve(&ac, &res, Pivoting::Permissive) else {
            break;
        };
        let s_new = symmetrise(&(&s + delta));
        let Ok((res_new, k_new)) = dare_residual_matrix(a, b, &p.q, &p.r, &s_new) else {
            break;
        };
        let res_new_norm = res_new.norm();
        if res_new_norm.is_finite() && res_new_norm < res_norm {
            s = s_new;
            res = res_new;
            k = k_new;
            res_norm = res_new_norm;
        } else {
            break;
        }
    }
    Ok(s)
}

// ---------------------------------------------------------------------------
// Public API
// ---------------------------------------------------------------------------

/// Eigenvalues of a square matrix, sorted by real part descending, then by
/// imaginary part descending (so a conjugate pair appears as `+j` first).
///
/// Uses nalgebra's real Schur decomposition. A non-square matrix yields an
/// empty vector; if the QR algorithm fails to converge (in practice only for
/// non-finite input) every entry is NaN.
pub fn eigenvalues(a: &DMatrix<f64>) -> Vec<Complex<f64>> {
    let n = a.nrows();
    if a.ncols() != n {
        return Vec::new();
    }
    if n == 0 {
        return Vec::new();
    }
    if !all_finite(a) {
        return vec![Complex::new(f64::NAN, f64::NAN); n];
    }
    let mut balanced = a.clone();
    balance(&mut balanced);
    let hess = Hessenberg::new(balanced).unpack_h();
    let mut v = match hessenberg_qr_eigenvalues(&hess) {
        Some(v) => v,
        // Fall back to nalgebra's Schur decomposition (no exceptional shifts).
        None => match Schur::try_new(a.clone(), f64::EPSILON, decomposition_budget(n)) {
            Some(schur) => schur.complex_eigenvalues().iter().copied().collect(),
            None => return vec![Complex::new(f64::NAN, f64::NAN); n],
        },
    };
    sort_eigenvalues(&mut v);
    v
}

/// `true` if every eigenvalue of `a` has a strictly negative real part.
///
/// Returns `false` for non-square, empty or non-finite matrices.
pub fn is_hurwitz(a: &DMatrix<f64>) -> bool {
    let eig = eigenvalues(a);
    !eig.is_empty() && eig.iter().all(|l| l.re < 0.0)
}

/// `true` if every eigenvalue of `a` lies strictly inside the unit circle
/// (discrete-time asymptotic stability).
///
/// Returns `false` for non-square, empty or non-finite matrices.
pub fn is_schur_stable(a: &DMatrix<f64>) -> bool {
    let eig = eigenvalues(a);
    !eig.is_empty() && eig.iter().all(|l| l.norm() < 1.0)
}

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
    if !(s_max > 0.0) {
        return 0;
    }
    let tol = RANK_TOL * s_max * n as f64;
    svd.singular_values.iter().filter(|&&s| s > tol).count()
}

/// Normalised CARE residual
/// `||A'S + SA - S B R^-1 B' S + Q||_F / max(1, ||Q||_F)`.
///
/// Returns `f64::INFINITY` if the dimensions are inconsistent or `R` is not
/// positive definite (NaN entries propagate to a NaN result).
pub fn care_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> f64 {
    let Ok((n, _)) = check_dimensions(a, b, q, r) else {
        return f64::INFINITY;
    };
    if s.nrows() != n || s.ncols() != n {
        return f64::INFINITY;
    }
    let Some(chol) = Cholesky::new(symmetrise(r)) else {
        return f64::INFINITY;
    };
    // Not symmetrised: an asymmetric S must show up in the residual.
    let (res, _) = care_residual_and_gain(a, b, &chol, q, s);
    res.norm() / q.norm().max(1.0)
}

/// Normalised DARE residual
/// `||A'SA - S - A'SB (R + B'SB)^-1 B'SA + Q||_F / max(1, ||Q||_F)`.
///
/// Returns `f64::INFINITY` if the dimensions are inconsistent or
/// `R + B'SB` is not positive definite.
pub fn dare_residual(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
    s: &DMatrix<f64>,
) -> f64 {
    let Ok((n, _)) = check_dimensions(a, b, q, r) else {
        return f64::INFINITY;
    };
    if s.nrows() != n || s.ncols() != n {
        return f64::INFINITY;
    }
    match dare_residual_matrix(a, b, q, r, s) {
        Ok((res, _)) => res.norm() / q.norm().max(1.0),
        Err(_) => f64::INFINITY,
    }
}

/// Stabilising solution `S` of the continuous-time algebraic Riccati equation
/// `A'S + SA - S B R^-1 B' S + Q = 0`.
///
/// Equivalent to `lqr(a, b, q, r).map(|sol| sol.s)`; see [`lqr`] for the
/// requirements and errors.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, DesignError> {
    lqr(a, b, q, r).map(|sol| sol.s)
}

/// Continuous-time LQR design for `x' = A x + B u`, minimising
/// `integral(x'Qx + u'Ru) dt`; the optimal control is `u = -K x` with
/// `K = R^-1 B' S`.
///
/// Requirements: `A` is `n x n`, `B` is `n x m`, `Q` is `n x n` symmetric
/// positive semidefinite, `R` is `m x m` symmetric positive definite, and
/// `(A, B)` is controllable (see [`controllability_rank`]).
///
/// # Errors
///
/// [`DesignError::DimensionMismatch`], [`DesignError::NonFinite`],
/// [`DesignError::NotSymmetric`], [`DesignError::NotPositiveDefinite`],
/// [`DesignError::NotPositiveSemidefinite`], [`DesignError::Uncontrollable`]
/// for invalid input; [`DesignError::ImaginaryAxisEigenvalue`] if `(A, Q)` is
/// not detectable; [`DesignError::NotConverged`] or [`DesignError::Singular`]
/// on numerical failure; [`DesignError::NotStabilising`] if `A - B K` is not
/// Hurwitz.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrSolution, DesignError> {
    let p = validate(a, b, q, r)?;
    let s = care_solve(a, b, &p)?;
    let (res, k) = care_residual_and_gain(a, b, &p.r_chol, &p.q, &s);
    let ac = a - b * &k;
    let closed_loop_eigenvalues = eigenvalues(&ac);
    if !is_hurwitz(&ac) {
        return Err(DesignError::NotStabilising);
    }
    let residual = res.norm() / p.q.norm().max(1.0);
    Ok(LqrSolution {
        k,
        s,
        closed_loop_eigenvalues,
        residual,
    })
}

/// Discrete-time LQR design for `x[k+1] = A_d x[k] + B_d u[k]`, minimising
/// `sum(x'Qx + u'Ru)`; the optimal control is `u = -K x` with
/// `K = (R + B'SB)^-1 B'SA`.
///
/// The DARE is solved by the structure-preserving doubling algorithm and
/// polished with Newton (Hewer) steps. `closed_loop_eigenvalues` are those of
/// `A_d - B_d K` and `residual` is the normalised DARE residual
/// (see [`dare_residual`]).
///
/// # Errors
///
/// The same validation errors as [`lqr`]; [`DesignError::NotConverged`] if
/// the doubling iteration fails (typically `(A_d, Q)` not detectable);
/// [`DesignError::NotStabilising`] if `A_d - B_d K` is not Schur stable.
pub fn dlqr(
    a_d: &DMatrix<f64>,
    b_d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrSolution, DesignError> {
    let p = validate(a_d, b_d, q, r)?;
    let s = dare_solve(a_d, b_d, &p)?;
    let (res, k) = dare_residual_matrix(a_d, b_d, &p.q, &p.r, &s)?;
    let ac = a_d - b_d * &k;
    let closed_loop_eigenvalues = eigenvalues(&ac);
    if !is_schur_stable(&ac) {
        return Err(DesignError::NotStabilising);
    }
    let residual = res.norm() / p.q.norm().max(1.0);
    Ok(LqrSolution {
        k,
        s,
        closed_loop_eigenvalues,
        residual,
    })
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

/// Bryson's rule weight matrix `diag(1 / x_max²)`.
///
/// # Errors
///
/// [`DesignError::DimensionMismatch`] if `maxima` is empty;
/// [`DesignError::InvalidMaximum`] if an entry is not finite or not strictly
/// positive.
pub fn bryson(maxima: &[f64]) -> Result<DMatrix<f64>, DesignError> {
    if maxima.is_empty() {
        return Err(DesignError::DimensionMismatch(
            "Bryson's rule needs at least one maximum".to_string(),
        ));
    }
    let mut diag = Vec::with_capacity(maxima.len());
    for (index, &value) in maxima.iter().enumerate() {
        let w = 1.0 / (value * value);
        if !(value.is_finite() && value > 0.0 && w.is_finite()) {
            return Err(DesignError::InvalidMaximum { index, value });
        }
        diag.push(w);
    }
    Ok(DMatrix::from_diagonal(&nalgebra::DVector::from_vec(diag)))
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    fn m(rows: usize, cols: usize, data: &[f64]) -> DMatrix<f64> {
        DMatrix::from_row_slice(rows, cols, data)
    }

    fn deg(x: f64) -> f64 {
        x.to_radians()
    }

    fn assert_close(actual: f64, expected: f64, tol: f64, what: &str) {
        assert!(
            (actual - expected).abs() <= tol,
            "{what}: got {actual}, expected {expected} (tol {tol})"
        );
    }

    fn assert_spd(s: &DMatrix<f64>) {
        assert!(max_abs(&(s - s.transpose())) <= 1e-12 * max_abs(s));
        assert!(
            Cholesky::new(s.clone()).is_some(),
            "S not positive definite: {s}"
        );
    }

    fn assert_eigs(actual: &[Complex<f64>], expected: &[(f64, f64)], tol: f64) {
        assert_eq!(actual.len(), expected.len());
        for (a, &(re, im)) in actual.iter().zip(expected) {
            assert_close(a.re, re, tol, "eigenvalue real part");
            assert_close(a.im, im, tol, "eigenvalue imaginary part");
        }
    }

    // 1. Scalar analytic CARE.
    #[test]
    fn scalar_care_matches_closed_form() {
        for &(a, b, q, r) in &[
            (-1.0, 1.0, 1.0, 1.0),
            (0.0, 1.0, 1.0, 1.0),
            (2.0, 0.5, 3.0, 0.25),
            (5.0, -2.0, 0.1, 4.0),
            (-3.0, 0.7, 10.0, 0.01),
            (0.3, 1.5, 0.0, 2.0),
        ] {
            let sol = lqr(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
            )
            .unwrap();
            let s = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            let k = b * s / r;
            assert_close(sol.s[(0, 0)], s, 1e-12 * s.abs().max(1.0), "S");
            assert_close(sol.k[(0, 0)], k, 1e-12 * k.abs().max(1.0), "K");
            let pole = a - b * k;
            assert_close(
                sol.closed_loop_eigenvalues[0].re,
                pole,
                1e-12 * pole.abs().max(1.0),
                "pole",
            );
            assert!(pole < 0.0);
            assert!(sol.residual < 1e-12, "residual {}", sol.residual);
        }
    }

    // 2. Double integrator.
    #[test]
    fn double_integrator() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = lqr(&a, &b, &q, &r).unwrap();
        let s3 = 3.0_f64.sqrt();
        assert_close(sol.k[(0, 0)], 1.0, 1e-12, "K1");
        assert_close(sol.k[(0, 1)], s3, 1e-12, "K2");
        let s_exp = m(2, 2, &[s3, 1.0, 1.0, s3]);
        assert!(max_abs(&(&sol.s - &s_exp)) < 1e-12, "S = {}", sol.s);
        // Closed loop s^2 + sqrt3 s + 1: -sqrt3/2 ± j/2.
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &[(-s3 / 2.0, 0.5), (-s3 / 2.0, -0.5)],
            1e-12,
        );
        assert!(sol.residual < 1e-13);
        let s_care = care(&a, &b, &q, &r).unwrap();
        assert!(max_abs(&(&s_care - &s_exp)) < 1e-12);
        assert!(care_residual(&a, &b, &q, &r, &s_exp) < 1e-15);
    }

    fn vertical() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let a = m(
            4,
            4,
            &[
                -0.4726, 0.3474, 0.0482, 0.0, //
                0.5906, -0.4762, -1.7362, 0.0, //
                0.0, 1.0, 0.0, 0.0, //
                1.0, 0.0, -1.543, 0.0,
            ],
        );
        let b = m(4, 1, &[-0.2032, -0.1143, 0.0, 0.0]);
        let q = bryson(&[1.0, 1.0, deg(20.0), 0.5]).unwrap();
        let r = bryson(&[deg(25.0)]).unwrap();
        (a, b, q, r)
    }

    fn horizontal() -> (DMatrix<f64>, DMatrix<f64>, DMatrix<f64>, DMatrix<f64>) {
        let a = m(
            3,
            3,
            &[
                -0.4726, -0.3642, 0.0, //
                0.5906, -0.4818, 0.0, //
                0.0, 1.0, 0.0,
            ],
        );
        let b = m(3, 1, &[-0.3374, -4.7209, 0.0]);
        let q = bryson(&[0.2, 0.2, deg(30.0)]).unwrap();
        let r = bryson(&[deg(25.0)]).unwrap();
        (a, b, q, r)
    }

    // 3. + 4. Table 1 vertical model.
    #[test]
    fn table1_vertical() {
        let (a, b, q, r) = vertical();
        let sol = lqr(&a, &b, &q, &r).unwrap();
        let k_exp = [-0.994972, 0.473876, 0.738647, -0.872665];
        for (j, &k) in k_exp.iter().enumerate() {
            assert_close(sol.k[(0, j)], k, 1e-5, "vertical K");
        }
        // Integrator gain: -sqrt(q_z / r) = -(25 deg) / 0.5.
        assert_close(
            sol.k[(0, 3)],
            -deg(25.0) / 0.5,
            1e-9,
            "vertical integrator gain",
        );
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &[
                (-0.0966, 0.0),
                (-0.2396, 1.2242),
                (-0.2396, -1.2242),
                (-0.5210, 0.0),
            ],
            1e-3,
        );
        assert!(sol.residual < 1e-10, "residual {}", sol.residual);
        assert!(care_residual(&a, &b, &q, &r, &sol.s) < 1e-10);
        assert_spd(&sol.s);
        assert!(is_hurwitz(&(&a - &b * &sol.k)));
    }

    // 3. + 4. Table 1 horizontal model.
    #[test]
    fn table1_horizontal() {
        let (a, b, q, r) = horizontal();
        let sol = lqr(&a, &b, &q, &r).unwrap();
        let k_exp = [0.210865, -2.197568, -0.833333];
        for (j, &k) in k_exp.iter().enumerate() {
            assert_close(sol.k[(0, j)], k, 1e-5, "horizontal K");
        }
        // Integrator gain: -sqrt(q_psi / r) = -(25 deg) / (30 deg).
        assert_close(
            sol.k[(0, 2)],
            -25.0 / 30.0,
            1e-9,
            "horizontal integrator gain",
        );
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &[(-0.2994, 0.0), (-0.6568, 0.0), (-10.3016, 0.0)],
            1e-3,
        );
        assert!(sol.residual < 1e-10, "residual {}", sol.residual);
        assert_spd(&sol.s);
        assert!(is_hurwitz(&(&a - &b * &sol.k)));
    }

    #[test]
    fn controllability_of_table1_models() {
        let (a, b, _, _) = vertical();
        assert_eq!(controllability_rank(&a, &b), 4);
        let (a, b, _, _) = horizontal();
        assert_eq!(controllability_rank(&a, &b), 3);
    }

    // 6. Error cases.
    #[test]
    fn uncontrollable_is_refused() {
        let a = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let b = m(2, 1, &[1.0, 0.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        assert_eq!(controllability_rank(&a, &b), 1);
        let err = lqr(&a, &b, &q, &r).unwrap_err();
        assert_eq!(err, DesignError::Uncontrollable { rank: 1, n: 2 });
        assert_eq!(
            err.to_string(),
            "the pair (A, B) is not controllable: controllability matrix has rank 1 of 2"
        );
        assert_eq!(
            dlqr(&a, &b, &q, &r).unwrap_err(),
            DesignError::Uncontrollable { rank: 1, n: 2 }
        );
    }

    #[test]
    fn invalid_weights_are_refused() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert_eq!(
            lqr(&a, &b, &q, &m(1, 1, &[0.0])).unwrap_err(),
            DesignError::NotPositiveDefinite("R")
        );
        assert_eq!(
            lqr(&a, &b, &q, &m(1, 1, &[-1.0])).unwrap_err(),
            DesignError::NotPositiveDefinite("R")
        );
        assert_eq!(
            lqr(&a, &b, &m(2, 2, &[1.0, 0.0, 0.0, -0.5]), &m(1, 1, &[1.0])).unwrap_err(),
            DesignError::NotPositiveSemidefinite("Q")
        );
        assert_eq!(
            lqr(&a, &b, &m(2, 2, &[1.0, 0.3, 0.0, 1.0]), &m(1, 1, &[1.0])).unwrap_err(),
            DesignError::NotSymmetric("Q")
        );
        assert_eq!(
            lqr(
                &a,
                &b,
                &m(2, 2, &[f64::NAN, 0.0, 0.0, 1.0]),
                &m(1, 1, &[1.0])
            )
            .unwrap_err(),
            DesignError::NonFinite("Q")
        );
    }

    #[test]
    fn dimension_mismatch_is_refused() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let cases = [
            lqr(&a, &m(3, 1, &[0.0, 1.0, 0.0]), &q, &r),
            lqr(&a, &b, &DMatrix::identity(3, 3), &r),
            lqr(&a, &b, &q, &DMatrix::identity(2, 2)),
            lqr(&m(2, 3, &[0.0; 6]), &b, &q, &r),
            dlqr(&a, &b, &q, &DMatrix::identity(2, 2)),
        ];
        for c in cases {
            assert!(matches!(c, Err(DesignError::DimensionMismatch(_))), "{c:?}");
        }
        assert!(matches!(
            lyapunov(&a, &DMatrix::identity(3, 3)),
            Err(DesignError::DimensionMismatch(_))
        ));
        assert!(care_residual(&a, &b, &q, &DMatrix::identity(2, 2), &q).is_infinite());
    }

    #[test]
    fn undetectable_mode_is_refused() {
        // Integrator with zero state weight: the Hamiltonian has eigenvalue 0.
        let err = lqr(
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
        )
        .unwrap_err();
        assert_eq!(err, DesignError::ImaginaryAxisEigenvalue);
        // Undamped oscillator with zero state weight: eigenvalues ±j.
        let err = lqr(
            &m(2, 2, &[0.0, 1.0, -1.0, 0.0]),
            &m(2, 1, &[0.0, 1.0]),
            &DMatrix::zeros(2, 2),
            &m(1, 1, &[1.0]),
        )
        .unwrap_err();
        assert_eq!(err, DesignError::ImaginaryAxisEigenvalue);
        // Stable plant with zero weight is fine: S = 0, K = 0.
        let sol = lqr(
            &m(1, 1, &[-2.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
        )
        .unwrap();
        assert!(sol.s[(0, 0)].abs() < 1e-14 && sol.k[(0, 0)].abs() < 1e-14);
    }

    #[test]
    fn bryson_rule() {
        let w = bryson(&[0.5, 2.0, deg(20.0)]).unwrap();
        assert_close(w[(0, 0)], 4.0, 1e-15, "1/0.5^2");
        assert_close(w[(1, 1)], 0.25, 1e-15, "1/2^2");
        assert_close(
            w[(2, 2)],
            1.0 / (deg(20.0) * deg(20.0)),
            1e-12,
            "1/(20 deg)^2",
        );
        assert_eq!(w[(0, 1)], 0.0);
        assert_eq!(
            bryson(&[1.0, 0.0]).unwrap_err(),
            DesignError::InvalidMaximum {
                index: 1,
                value: 0.0
            }
        );
        assert_eq!(
            bryson(&[-1.0]).unwrap_err(),
            DesignError::InvalidMaximum {
                index: 0,
                value: -1.0
            }
        );
        assert!(matches!(
            bryson(&[f64::INFINITY]),
            Err(DesignError::InvalidMaximum { index: 0, .. })
        ));
        assert!(matches!(
            bryson(&[f64::NAN]),
            Err(DesignError::InvalidMaximum { .. })
        ));
        assert!(matches!(
            bryson(&[]),
            Err(DesignError::DimensionMismatch(_))
        ));
    }

    #[test]
    fn eigenvalues_sorted_and_hurwitz() {
        // Block diagonal: -1, -1 ± 2j, 3.
        let a = m(
            4,
            4,
            &[
                -1.0, 0.0, 0.0, 0.0, //
                0.0, -1.0, 2.0, 0.0, //
                0.0, -2.0, -1.0, 0.0, //
                0.0, 0.0, 0.0, 3.0,
            ],
        );
        let e = eigenvalues(&a);
        assert_eigs(
            &e,
            &[(3.0, 0.0), (-1.0, 2.0), (-1.0, 0.0), (-1.0, -2.0)],
            1e-12,
        );
        assert!(!is_hurwitz(&a));
        let mut stable = a.clone();
        stable[(3, 3)] = -3.0;
        assert!(is_hurwitz(&stable));
        assert!(!is_hurwitz(&m(1, 1, &[0.0])));
        assert!(!is_hurwitz(&m(1, 2, &[-1.0, -1.0])));
        assert!(eigenvalues(&m(1, 2, &[-1.0, -1.0])).is_empty());
    }

    // 7. Lyapunov.
    #[test]
    fn lyapunov_hand_solved_2x2() {
        // A = [[0, 1], [-2, -3]], Q = I  =>  X = [[5/4, 1/4], [1/4, 1/4]].
        let a = m(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        let x = lyapunov(&a, &DMatrix::identity(2, 2)).unwrap();
        let x_exp = m(2, 2, &[1.25, 0.25, 0.25, 0.25]);
        assert!(max_abs(&(&x - &x_exp)) < 1e-14, "X = {x}");
        // Diagonal: X = diag(1/2, 1/4) * q.
        let x = lyapunov(
            &m(2, 2, &[-1.0, 0.0, 0.0, -2.0]),
            &m(2, 2, &[2.0, 0.0, 0.0, 4.0]),
        )
        .unwrap();
        assert!(max_abs(&(&x - DMatrix::identity(2, 2))) < 1e-14);
        // Singular operator: eigenvalues 1 and -1 sum to zero.
        assert!(matches!(
            lyapunov(&m(2, 2, &[1.0, 0.0, 0.0, -1.0]), &DMatrix::identity(2, 2)),
            Err(DesignError::Singular(_))
        ));
    }

    #[test]
    fn stein_hand_solved_scalar() {
        // a^2 x - x + q = 0  =>  x = q / (1 - a^2).
        let x = stein_solve(&m(1, 1, &[0.5]), &m(1, 1, &[3.0]), Pivoting::Strict).unwrap();
        assert_close(x[(0, 0)], 4.0, 1e-14, "Stein");
    }

    // 8. Discrete LQR, scalar closed form.
    #[test]
    fn scalar_dare_matches_closed_form() {
        for &(a, b, q, r) in &[
            (0.9, 1.0, 1.0, 1.0),
            (1.0, 0.5, 2.0, 0.1),
            (1.5, 1.0, 1.0, 1.0),
            (-2.0, 0.3, 0.5, 3.0),
            (0.0, 1.0, 1.0, 1.0),
        ] {
            let sol = dlqr(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
            )
            .unwrap();
            // b^2 s^2 + (r - a^2 r - q b^2) s - q r = 0, positive root.
            let c1 = r - a * a * r - q * b * b;
            let s = (-c1 + (c1 * c1 + 4.0 * b * b * q * r).sqrt()) / (2.0 * b * b);
            let k = a * b * s / (r + b * b * s);
            assert_close(sol.s[(0, 0)], s, 1e-12 * s.max(1.0), "DARE S");
            assert_close(sol.k[(0, 0)], k, 1e-12 * k.abs().max(1.0), "DARE K");
            assert_close(
                sol.closed_loop_eigenvalues[0].re,
                a - b * k,
                1e-12,
                "DARE pole",
            );
            assert!((a - b * k).abs() < 1.0);
            assert!(sol.residual < 1e-12, "residual {}", sol.residual);
        }
    }

    // 8. Discrete LQR, ZOH double integrator vs. Riccati difference equation.
    #[test]
    fn zoh_double_integrator_matches_riccati_recursion() {
        let h = 0.1;
        let a = m(2, 2, &[1.0, h, 0.0, 1.0]);
        let b = m(2, 1, &[h * h / 2.0, h]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = dlqr(&a, &b, &q, &r).unwrap();

        let mut p = q.clone();
        for _ in 0..20_000 {
            let bp = b.transpose() * &p;
            let gain = (&r + &bp * &b).try_inverse().unwrap() * &bp * &a;
            p = a.transpose() * &p * &a - a.transpose() * &p * &b * &gain + &q;
            p = (&p + p.transpose()) * 0.5;
        }
        let bp = b.transpose() * &p;
        let k_ref = (&r + &bp * &b).try_inverse().unwrap() * &bp * &a;

        assert!(
            max_abs(&(&sol.s - &p)) < 1e-9 * max_abs(&p),
            "S = {}, recursion = {p}",
            sol.s
        );
        assert!(
            max_abs(&(&sol.k - &k_ref)) < 1e-9,
            "K = {}, ref {k_ref}",
            sol.k
        );
        assert!(sol.residual < 1e-10, "residual {}", sol.residual);
        assert!(dare_residual(&a, &b, &q, &r, &sol.s) < 1e-10);
        assert_spd(&sol.s);
        assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.norm() < 1.0));
        // Sanity: for small h the discrete gain approaches the continuous one [1, sqrt3].
        assert_close(sol.k[(0, 0)], 1.0, 0.1, "K1 ~ continuous");
        assert_close(sol.k[(0, 1)], 3.0_f64.sqrt(), 0.1, "K2 ~ continuous");
    }

    fn system_strategy() -> impl Strategy<Value = (usize, usize, Vec<f64>, Vec<f64>, Vec<f64>)> {
        (1usize..=5, 1usize..=2).prop_flat_map(|(n, m)| {
            (
                Just(n),
                Just(m),
                proptest::collection::vec(-2.0f64..2.0, n * n),
                proptest::collection::vec(-2.0f64..2.0, n * m),
                proptest::collection::vec(-2.0f64..2.0, n * n),
            )
        })
    }

    proptest! {
        // 5. Random controllable systems.
        #[test]
        fn random_controllable_systems((n, mm, av, bv, cv) in system_strategy()) {
            let a = DMatrix::from_row_slice(n, n, &av);
            let b = DMatrix::from_row_slice(n, mm, &bv);
            let c = DMatrix::from_row_slice(n, n, &cv);
            let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
            let r = DMatrix::identity(mm, mm);
            let result = lqr(&a, &b, &q, &r);
            prop_assume!(!matches!(result, Err(DesignError::Uncontrollable { .. })));
            let sol = result.unwrap();
            prop_assert!(sol.residual < 1e-8, "residual {}", sol.residual);
            prop_assert!(care_residual(&a, &b, &q, &r, &sol.s) < 1e-8);
            prop_assert!(is_hurwitz(&(&a - &b * &sol.k)));
            prop_assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
            prop_assert!(Cholesky::new(sol.s.clone()).is_some(), "S not positive definite");
        }

        #[test]
        fn random_controllable_systems_discrete((n, mm, av, bv, cv) in system_strategy()) {
            let a = DMatrix::from_row_slice(n, n, &av) * 0.5;
            let b = DMatrix::from_row_slice(n, mm, &bv);
            let c = DMatrix::from_row_slice(n, n, &cv);
            let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
            let r = DMatrix::identity(mm, mm);
            let result = dlqr(&a, &b, &q, &r);
            prop_assume!(!matches!(result, Err(DesignError::Uncontrollable { .. })));
            let sol = result.unwrap();
            prop_assert!(sol.residual < 1e-8, "residual {}", sol.residual);
            prop_assert!(is_schur_stable(&(&a - &b * &sol.k)));
        }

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
            prop_assert!(res.norm() <= 1e-10 * q.norm().max(1.0) * x.norm().max(1.0),
                "residual {}", res.norm());
            // Q >= 0 and A Hurwitz  =>  X >= 0.
            let min_eig = x.clone().symmetric_eigenvalues().min();
            prop_assert!(min_eig >= -1e-10 * x.norm().max(1.0));
        }
    }
}
#[cfg(test)]
mod scratch {
    use super::*;
    pub struct Lcg(pub u64);
    impl Lcg {
        pub fn next(&mut self) -> f64 {
            self.0 = self
                .0
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((self.0 >> 11) as f64 / (1u64 << 53) as f64) * 4.0 - 2.0
        }
    }
    #[test]
    fn dbg_stats() {
        let disc = std::env::var("DISC").is_ok();
        let mut rng = Lcg(12345);
        let mut worst_ratio = 0.0f64;
        let mut fails = 0;
        let mut big = 0;
        let mut unc = 0;
        let mut errs = std::collections::BTreeMap::new();
        let mut worst_small = 0.0f64;
        let total = 20000;
        for it in 0..total {
            let n = 1 + (it % 5);
            let mm = 1 + (it / 5) % 2;
            let mut a = DMatrix::from_fn(n, n, |_, _| rng.next());
            if disc {
                a *= 0.5;
            }
            let b = DMatrix::from_fn(n, mm, |_, _| rng.next());
            let c = DMatrix::from_fn(n, n, |_, _| rng.next());
            let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
            let r = DMatrix::identity(mm, mm);
            let res = if disc {
                dlqr(&a, &b, &q, &r)
            } else {
                lqr(&a, &b, &q, &r)
            };
            match res {
                Ok(sol) => {
                    let sn = sol.s.norm();
                    let terms = if disc {
                        a.norm().powi(2) * sn
                            + sn
                            + (sol.k.transpose() * (&r + b.transpose() * &sol.s * &b) * &sol.k)
                                .norm()
                            + q.norm()
                    } else {
                        2.0 * a.norm() * sn + (sol.k.transpose() * &sol.k).norm() + q.norm()
                    };
                    let ratio = sol.residual * q.norm().max(1.0) / (f64::EPSILON * terms);
                    if ratio > 1e6 {
                        println!(
                            "OUTLIER a={:?} b={:?} q={:?}",
                            a.transpose().as_slice(),
                            b.transpose().as_slice(),
                            q.transpose().as_slice()
                        );
                    }
                    if ratio > 1e2 {
                        println!(
                            "BAD ratio {ratio:e} S {sn:e} res {:e} n {n} m {mm}",
                            sol.residual
                        );
                    }
                    worst_ratio = worst_ratio.max(ratio);
                    println!("ROW {sn:e} {:e} {ratio:e}", sol.residual);
                    if sn <= 1e3 {
                        worst_small = worst_small.max(sol.residual);
                    }
                    if sol.residual >= 1e-8 {
                        fails += 1;
                    }
                    if sn > 1e3 {
                        big += 1;
                    }
                }
                Err(DesignError::Uncontrollable { .. }) => unc += 1,
                Err(e) => {
                    *errs.entry(format!("{e:?}")).or_insert(0) += 1;
                }
            }
        }
        println!("worst ratio {worst_ratio:e} fails(res>=1e-8) {fails} bigS {big} unc {unc} worst_small {worst_small:e} errs {errs:?}");
    }
}
#[cfg(test)]
mod scratch2 {
    use super::*;
    #[test]
    fn dbg_outlier() {
        let a = DMatrix::from_row_slice(
            4,
            4,
            &[
                0.35937069607570926,
                1.3778441868794773,
                0.37214326046624135,
                -1.1222447313845563,
                1.7620346020741207,
                1.5132974986984893,
                0.46609884078463004,
                -0.8482798555041553,
                1.2017697972163388,
                -1.1264278342569694,
                -1.9897520601589407,
                -0.37874138495039933,
                0.007214451995328108,
                -0.06078800623920211,
                -1.4865464385213363,
                -1.9291321460697564,
            ],
        );
        let b = DMatrix::from_row_slice(
            4,
            1,
            &[
                0.7501092525277722,
                0.2922186644770277,
                -0.9860018657795453,
                1.5017389940538863,
            ],
        );
        let q = DMatrix::from_row_slice(
            4,
            4,
            &[
                4.202170927954267,
                0.19045045131796456,
                -3.626785812078076,
                -2.4480135008615553,
                0.19045045131796456,
                3.220409699053451,
                -0.1608222375014532,
                -0.39059712907388533,
                -3.626785812078076,
                -0.1608222375014532,
                3.785012821561892,
                2.140971284125546,
                -2.4480135008615553,
                -0.39059712907388533,
                2.140971284125546,
                3.205686695755215,
            ],
        );
        let r = DMatrix::identity(1, 1);
        println!("eigA {:?}", eigenvalues(&a));
        let sol = lqr(&a, &b, &q, &r).unwrap();
        println!(
            "K {} eig {:?} res {:e}",
            sol.k, sol.closed_loop_eigenvalues, sol.residual
        );
        let a_n = a.norm();
        let mut ctrb = DMatrix::<f64>::zeros(4, 4);
        let mut blk = b.clone() / b.norm();
        for k in 0..4 {
            ctrb.set_column(k, &blk.column(0));
            blk = (&a / a_n) * blk;
        }
        println!("ctrb sv {}", ctrb.singular_values());
    }
}
