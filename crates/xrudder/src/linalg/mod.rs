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
//!   determinant-scaled Newton iteration; `S` from the stable invariant
//!   subspace (null space of `sign(H) + I`); then Newton–Kleinman polishing
//!   steps while the residual decreases.
//! * DARE: structure-preserving doubling algorithm (SDA), followed by
//!   Newton (Hewer) polishing steps. If `(A, Q)` is not detectable (but has no
//!   unobservable mode on the unit circle) the doubling iteration is restarted
//!   from a slightly regularised `Q` and Newton steps converge back to the
//!   true stabilising solution.
//! * Eigenvalues: balancing, Hessenberg reduction and the Francis
//!   double-shift QR algorithm with exceptional shifts.
//!
//! Both solvers validate their inputs first (dimensions, finiteness,
//! symmetry, `R > 0`, `Q >= 0`, controllability of `(A, B)`) and verify that
//! the resulting closed loop is asymptotically stable.
//!
//! The dense Lyapunov/Stein solvers use the Kronecker-product formulation and
//! are intended for the small state dimensions of vehicle models
//! (`n` up to about 12).

pub mod poly;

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
/// Largest ratio between the `(n+1)`-th and `n`-th singular value of
/// `sign(H) + I` for the null space to count as `n`-dimensional.
const SUBSPACE_GAP_TOL: f64 = 1e-6;
/// Maximum number of doubling steps for the DARE.
const MAX_SDA_ITER: usize = 100;
/// Convergence tolerance of the doubling iteration (relative, 1-norm).
const SDA_TOL: f64 = 1e-13;
/// Maximum number of Newton polishing steps. Usually one to three are taken:
/// polishing stops as soon as a step fails to reduce the residual by the
/// factor [`POLISH_STALL_RATIO`]; more are only needed when the initial
/// solution is poor (large `||S||`, where the sign-function solution loses
/// accuracy).
const MAX_POLISH_STEPS: usize = 10;
/// A polishing step that leaves more than this fraction of the residual
/// ends the polishing.
const POLISH_STALL_RATIO: f64 = 0.9;
/// Relative regularisation `Q + eps max(1, ||Q||) I` used to restart the
/// doubling iteration when `(A, Q)` is not detectable.
const DARE_REGULARISATION: f64 = 1e-6;
/// Newton steps allowed after a regularised doubling start.
const MAX_REGULARISED_POLISH_STEPS: usize = 20;
/// Relative residual (against the size of the DARE terms) required after a
/// regularised doubling start.
const REGULARISED_RESIDUAL_TOL: f64 = 1e-10;
/// Relative tolerance of the unit-circle / unobservability test of the
/// discrete design (loose, because eigenvalues of Jordan blocks are only
/// accurate to a fractional power of the machine precision).
const UNIT_CIRCLE_TOL: f64 = 1e-6;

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
// Index loops mirror the classical (EISPACK) formulation on purpose.
#[allow(clippy::needless_range_loop)]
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

/// Riccati solution from the matrix sign `W = sign(H)`.
///
/// The stable invariant subspace of `H`, spanned by `[I; S]`, is the null
/// space of `W + I`; it is taken from the `n` smallest right singular vectors
/// `[X1; X2]` of `W + I`, and `S = X2 X1^-1`. (This is better conditioned than
/// the least-squares form `[W12; W22 + I] S = -[W11 + I; W21]`, whose error
/// grows like `||S||^2`.)
fn stable_subspace_solution(w: &DMatrix<f64>, n: usize) -> Result<DMatrix<f64>, DesignError> {
    let wi = w + DMatrix::<f64>::identity(2 * n, 2 * n);
    let svd = SVD::try_new(wi, false, true, f64::EPSILON, decomposition_budget(4 * n)).ok_or(
        DesignError::NotConverged("singular value decomposition of sign(H) + I"),
    )?;
    let sv = &svd.singular_values;
    // sign(H) + I = 2 P (P the spectral projector on the unstable subspace):
    // exactly n singular values must be (numerically) zero.
    let big = sv[n - 1];
    let small = sv[n];
    if !(big.is_finite() && small.is_finite()) || small > SUBSPACE_GAP_TOL * big {
        return Err(DesignError::ImaginaryAxisEigenvalue);
    }
    let v_t = svd
        .v_t
        .ok_or(DesignError::NotConverged("singular vectors of sign(H) + I"))?;
    // Rows n..2n of V' are the null-space basis vectors (as rows).
    let basis = v_t.rows(n, n).transpose();
    let x1 = basis.rows(0, n).into_owned();
    let x2 = basis.rows(n, n).into_owned();
    // S = X2 X1^-1  <=>  X1' S' = X2'.
    let st = solve_dense(
        x1.transpose(),
        &x2.transpose(),
        Pivoting::Strict,
        "upper block of the stable invariant subspace of the Hamiltonian",
    )
    .map_err(|_| DesignError::ImaginaryAxisEigenvalue)?;
    let s = symmetrise(&st.transpose());
    if all_finite(&s) {
        Ok(s)
    } else {
        Err(DesignError::ImaginaryAxisEigenvalue)
    }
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
    let mut s = stable_subspace_solution(&w, n)?;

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
            let stalled = res_new_norm > POLISH_STALL_RATIO * res_norm;
            s = s_new;
            k = k_new;
            res = res_new;
            res_norm = res_new_norm;
            if stalled {
                // Rounding level reached.
                break;
            }
        } else {
            break;
        }
    }
    Ok(s)
}

/// `true` if `A` has an eigenvalue on (or within [`UNIT_CIRCLE_TOL`] of) the
/// unit circle whose eigenvector `Q` does not see (PBH test on
/// `[A - lambda I; Q]`).
fn has_unobservable_unit_circle_mode(a: &DMatrix<f64>, q: &DMatrix<f64>) -> bool {
    let n = a.nrows();
    let scale = a.norm().max(q.norm()).max(1.0);
    for lambda in eigenvalues(a) {
        let distance = (lambda.norm() - 1.0).abs();
        if distance.is_nan() || distance > UNIT_CIRCLE_TOL {
            continue;
        }
        let mut pbh = DMatrix::<Complex<f64>>::zeros(2 * n, n);
        for j in 0..n {
            for i in 0..n {
                let shift = if i == j {
                    lambda
                } else {
                    Complex::new(0.0, 0.0)
                };
                pbh[(i, j)] = Complex::new(a[(i, j)], 0.0) - shift;
                pbh[(n + i, j)] = Complex::new(q[(i, j)], 0.0);
            }
        }
        let Some(svd) = SVD::try_new(pbh, false, false, f64::EPSILON, decomposition_budget(3 * n))
        else {
            return true;
        };
        let s_min = svd
            .singular_values
            .iter()
            .copied()
            .fold(f64::INFINITY, f64::min);
        if s_min <= UNIT_CIRCLE_TOL * scale {
            return true;
        }
    }
    false
}

/// Solves the DARE for validated data by the structure-preserving doubling
/// algorithm started from the state weight `q_start`, then polishes with at
/// most `polish_steps` Newton steps on the true equation (weight `p.q`).
/// Returns the solution (stabilising if the doubling iteration found it).
fn dare_solve(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    p: &Problem,
    q_start: &DMatrix<f64>,
    polish_steps: usize,
) -> Result<DMatrix<f64>, DesignError> {
    let n = a.nrows();
    let eye = DMatrix::<f64>::identity(n, n);
    let mut ak = a.clone();
    let mut gk = p.g.clone();
    let mut hk = q_start.clone();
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
                "doubling iteration for the discrete Riccati equation (its iterates overflowed)",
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
            "doubling iteration for the discrete Riccati equation within 100 steps (the \
             symplectic pencil probably has eigenvalues on or near the unit circle: (A, Q) not \
             detectable)",
        ));
    }
    let mut s = hk;

    // Newton (Hewer) polishing: Ac' D Ac - D + Res(S) = 0.
    let (mut res, mut k) = dare_residual_matrix(a, b, &p.q, &p.r, &s)?;
    let mut res_norm = res.norm();
    for _ in 0..polish_steps {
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
            let stalled = res_new_norm > POLISH_STALL_RATIO * res_norm;
            s = s_new;
            k = k_new;
            res = res_new;
            res_norm = res_new_norm;
            if stalled {
                // Rounding level reached.
                break;
            }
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
/// Balances the matrix, reduces it to Hessenberg form (Householder) and runs
/// the Francis double-shift QR algorithm with exceptional shifts (EISPACK
/// `hqr`); nalgebra's own Schur iteration has no exceptional shifts and
/// stalls on some Hamiltonian matrices, so it is only a fallback here.
/// A non-square or empty matrix yields an empty vector; if no eigenvalue
/// algorithm converges (in practice only for non-finite input) every entry
/// is NaN.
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
    // `s_max` is a max-fold from 0, so it is never NaN.
    if s_max <= 0.0 {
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
/// for invalid input; [`DesignError::ImaginaryAxisEigenvalue`] if the
/// Hamiltonian has eigenvalues on the imaginary axis (a mode of `A` on the
/// imaginary axis that `Q` does not observe, e.g. an unweighted integrator);
/// [`DesignError::NotConverged`] or [`DesignError::Singular`] on numerical
/// failure; [`DesignError::NotStabilising`] if `A - B K` is not Hurwitz.
pub fn lqr(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrSolution, DesignError> {
    let p = validate(a, b, q, r)?;
    let s = care_solve(a, b, &p)?;
    let (res, k) = care_residual_and_gain(a, b, &p.r_chol, &p.q, &s);
    let closed_loop_eigenvalues = eigenvalues(&(a - b * &k));
    if !closed_loop_eigenvalues.iter().all(|l| l.re < 0.0) {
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
/// The same validation errors as [`lqr`];
/// [`DesignError::UnitCircleEigenvalue`] if `A_d` has a mode on the unit
/// circle that `Q` does not observe (no stabilising solution exists);
/// [`DesignError::NotConverged`] or [`DesignError::Singular`] on numerical
/// failure; [`DesignError::NotStabilising`] if `A_d - B_d K` is not Schur
/// stable.
pub fn dlqr(
    a_d: &DMatrix<f64>,
    b_d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<LqrSolution, DesignError> {
    let p = validate(a_d, b_d, q, r)?;
    let mut s = dare_solve(a_d, b_d, &p, &p.q, MAX_POLISH_STEPS)?;
    let (mut res, mut k) = dare_residual_matrix(a_d, b_d, &p.q, &p.r, &s)?;
    let mut ac = a_d - b_d * &k;
    if !is_schur_stable(&ac) {
        // The doubling iteration started from Q converges to the stabilising
        // solution only if (A, Q) is detectable. Otherwise start it from a
        // slightly regularised weight (which makes it detectable) and let
        // Newton steps, which stay stabilising, converge to the true solution.
        if has_unobservable_unit_circle_mode(a_d, &p.q) {
            return Err(DesignError::UnitCircleEigenvalue);
        }
        let n = a_d.nrows();
        let q_reg =
            &p.q + DMatrix::<f64>::identity(n, n) * (DARE_REGULARISATION * p.q.norm().max(1.0));
        s = dare_solve(a_d, b_d, &p, &q_reg, MAX_REGULARISED_POLISH_STEPS)?;
        (res, k) = dare_residual_matrix(a_d, b_d, &p.q, &p.r, &s)?;
        ac = a_d - b_d * &k;
        if !is_schur_stable(&ac) {
            return Err(DesignError::NotStabilising);
        }
        // Newton converges quadratically to a stabilising solution; demand a
        // residual at the rounding level of the Riccati terms.
        let rbsb = &p.r + b_d.transpose() * &s * b_d;
        let scale =
            p.q.norm() + (1.0 + a_d.norm().powi(2)) * s.norm() + (k.transpose() * rbsb * &k).norm();
        let res_norm = res.norm();
        if res_norm.is_nan() || res_norm > REGULARISED_RESIDUAL_TOL * scale {
            return Err(DesignError::NotConverged(
                "Newton iteration for the discrete Riccati equation after a regularised start",
            ));
        }
    }
    let closed_loop_eigenvalues = eigenvalues(&ac);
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
    fn discrete_undetectable_modes() {
        let r = m(1, 1, &[1.0]);
        // x[k+1] = x[k] + u[k] with zero state weight: the mode at 1 is not
        // detectable, so no stabilising solution exists.
        let err = dlqr(&m(1, 1, &[1.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap_err();
        assert_eq!(err, DesignError::UnitCircleEigenvalue);
        // ZOH double integrator weighting only the velocity: position (mode 1) unobserved.
        let h = 0.1;
        let ad = m(2, 2, &[1.0, h, 0.0, 1.0]);
        let bd = m(2, 1, &[h * h / 2.0, h]);
        let q_vel = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!(
            dlqr(&ad, &bd, &q_vel, &r).unwrap_err(),
            DesignError::UnitCircleEigenvalue
        );
        assert_eq!(
            dlqr(&ad, &bd, &DMatrix::zeros(2, 2), &r).unwrap_err(),
            DesignError::UnitCircleEigenvalue
        );
        // An unstable but unweighted mode is still stabilised (pole mirrored
        // to 1/a): S = r (a^2 - 1) / b^2 = 3 for a = 2, b = r = 1.
        let sol = dlqr(&m(1, 1, &[2.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap();
        assert_close(sol.s[(0, 0)], 3.0, 1e-12, "S");
        assert_close(sol.k[(0, 0)], 1.5, 1e-12, "K = a b S / (r + b^2 S)");
        assert_close(
            sol.closed_loop_eigenvalues[0].re,
            0.5,
            1e-12,
            "mirrored pole",
        );
        assert!(sol.residual < 1e-14);
        // Same in continuous time: pole mirrored from +2 to -2, S = 2 a r / b^2 = 4.
        let sol = lqr(&m(1, 1, &[2.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap();
        assert_close(sol.s[(0, 0)], 4.0, 1e-12, "continuous S");
        assert_close(
            sol.closed_loop_eigenvalues[0].re,
            -2.0,
            1e-12,
            "continuous mirrored pole",
        );
        // Continuous double integrator weighting only the velocity.
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        assert_eq!(
            lqr(&a, &b, &q_vel, &r).unwrap_err(),
            DesignError::ImaginaryAxisEigenvalue
        );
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

    #[test]
    fn eigenvalues_of_companion_matrix() {
        // Roots -1, -2, -3, -0.5 ± 2j.
        let roots = [
            Complex::new(-1.0, 0.0),
            Complex::new(-2.0, 0.0),
            Complex::new(-3.0, 0.0),
            Complex::new(-0.5, 2.0),
            Complex::new(-0.5, -2.0),
        ];
        // Monic polynomial coefficients, highest power first.
        let mut coeffs = vec![Complex::new(1.0, 0.0)];
        for r in &roots {
            let mut next = coeffs.clone();
            next.push(Complex::new(0.0, 0.0));
            for (i, c) in coeffs.iter().enumerate() {
                next[i + 1] -= c * r;
            }
            coeffs = next;
        }
        let n = roots.len();
        let mut a = DMatrix::<f64>::zeros(n, n);
        for j in 0..n {
            a[(0, j)] = -coeffs[j + 1].re;
        }
        for i in 1..n {
            a[(i, i - 1)] = 1.0;
        }
        assert_eigs(
            &eigenvalues(&a),
            &[
                (-0.5, 2.0),
                (-0.5, -2.0),
                (-1.0, 0.0),
                (-2.0, 0.0),
                (-3.0, 0.0),
            ],
            1e-10,
        );
    }

    #[test]
    fn eigenvalues_of_hamiltonian_where_plain_francis_qr_stalls() {
        // A 4x4 Hamiltonian from a random CARE on which nalgebra's Schur
        // decomposition (no exceptional shifts) does not converge.
        let h = m(
            4,
            4,
            &[
                1.8703473756714093,
                1.7933671087683294,
                -3.0412058941783298,
                -1.1246549862767228,
                -0.629858972601991,
                1.5280769614125052,
                -1.1246549862767228,
                -3.8828675963540484,
                -4.188955937615963,
                0.5945096976001281,
                -1.8703473756714093,
                0.629858972601991,
                0.5945096976001281,
                -4.652368350545915,
                -1.7933671087683294,
                -1.5280769614125052,
            ],
        );
        let e = eigenvalues(&h);
        assert_eq!(e.len(), 4);
        // Hamiltonian spectrum: symmetric about the imaginary axis.
        for l in &e {
            assert!(l.re.abs() > 0.1, "{l}");
            let mirror = e
                .iter()
                .map(|x| (x + l).norm())
                .fold(f64::INFINITY, f64::min);
            assert!(mirror < 1e-10, "no partner for {l}");
            // Each eigenvalue makes H - lambda I singular.
            let shifted = h.map(|x| Complex::new(x, 0.0)) - DMatrix::identity(4, 4) * *l;
            let smin = shifted.singular_values().min();
            assert!(smin < 1e-12 * h.norm(), "sigma_min {smin} for {l}");
        }
        let det: Complex<f64> = e.iter().product();
        assert_close(
            det.re,
            h.determinant(),
            1e-10 * h.determinant().abs(),
            "det",
        );
        // And the corresponding design succeeds.
        let a = h.view((0, 0), (2, 2)).into_owned();
        let g = -h.view((0, 2), (2, 2)).into_owned();
        let q = -h.view((2, 0), (2, 2)).into_owned();
        let chol = Cholesky::new(g.clone());
        assert!(chol.is_some());
        let b = chol.unwrap().l(); // G = L L', so B = L with R = I
        let sol = lqr(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap();
        assert!(sol.residual < 1e-12, "residual {}", sol.residual);
        let stable: Vec<Complex<f64>> = e.iter().copied().filter(|l| l.re < 0.0).collect();
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &stable.iter().map(|l| (l.re, l.im)).collect::<Vec<_>>(),
            1e-9,
        );
    }

    /// Barely controllable random systems (found by the property tests):
    /// the designs must still succeed and stabilise, with a residual at the
    /// floating-point level of the Riccati terms.
    #[test]
    fn barely_controllable_designs_still_stabilise() {
        // CARE, ||S|| ~ 1.4e5.
        let a = m(
            3,
            3,
            &[
                -0.5887426104635363,
                0.0,
                -0.6184721945552231, //
                0.36712565519065926,
                1.625183328250222,
                -0.2826905382200051, //
                -1.3563498302191372,
                -1.726776006737174,
                1.7794512449051558,
            ],
        );
        let b = m(
            3,
            1,
            &[
                1.8220045183534437,
                0.17425976749752844,
                -0.28387714965336175,
            ],
        );
        let c = m(
            3,
            3,
            &[
                -0.5470132057772434,
                0.0,
                1.4746591029129528, //
                -1.8636202863372402,
                0.0,
                0.0, //
                -0.5664587319900763,
                0.3469693421352856,
                -0.7350704397184238,
            ],
        );
        let q = c.transpose() * &c + DMatrix::identity(3, 3) * 1e-3;
        let r = DMatrix::identity(1, 1);
        let sol = lqr(&a, &b, &q, &r).unwrap();
        assert!(sol.residual < 1e-8, "residual {}", sol.residual);
        let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
        assert!(scaled < 1e-14, "scaled residual {scaled}");
        assert!(sol.s.norm() > 1e5);
        assert_close(sol.k[(0, 1)], 547.852023864, 1e-6, "K2");
        assert!(is_hurwitz(&(&a - &b * &sol.k)));

        // CARE, ||S|| ~ 8e10 (smallest normalised controllability singular value 2e-6).
        let a = m(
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
        let b = m(
            4,
            1,
            &[
                0.7501092525277722,
                0.2922186644770277,
                -0.9860018657795453,
                1.5017389940538863,
            ],
        );
        let q = m(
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
        let sol = lqr(&a, &b, &q, &r).unwrap();
        assert!(sol.s.norm() > 1e10);
        let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
        assert!(scaled < 1e-10, "scaled residual {scaled}");
        // The barely controllable unstable mode (+2.53) is mirrored to -2.53.
        assert!(sol
            .closed_loop_eigenvalues
            .iter()
            .any(|l| (l.re + 2.5329165015119655).abs() < 1e-4 && l.im == 0.0));
        assert!(is_hurwitz(&(&a - &b * &sol.k)));

        // DARE, ||S|| ~ 1.7e7.
        let a = m(
            4,
            4,
            &[
                -1.3963347502889054,
                -0.88648772777058,
                0.223658586402362,
                -0.18970456444796496,
                -1.9610900934429034,
                1.8340944937990191,
                -0.4955453438295145,
                0.19104703878625162,
                1.2022957006429362,
                0.0,
                -0.43841451438461837,
                1.4823374855909166,
                1.728992983296117,
                0.0,
                1.338272185944185,
                0.7416964095210378,
            ],
        ) * 0.5;
        let b = m(
            4,
            1,
            &[
                0.6355736912530463,
                0.28840440246210536,
                -0.255496429789473,
                -1.3388537325269625,
            ],
        );
        let q = DMatrix::identity(4, 4) * 1e-3;
        let sol = dlqr(&a, &b, &q, &r).unwrap();
        assert!(sol.s.norm() > 1e7);
        let scale = q.norm() + (1.0 + a.norm().powi(2)) * sol.s.norm();
        assert!(
            sol.residual * q.norm().max(1.0) / scale < 1e-10,
            "residual {}",
            sol.residual
        );
        assert!(is_schur_stable(&(&a - &b * &sol.k)));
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

    /// Frobenius norm of the CARE terms, the natural scale of the residual
    /// in floating point: `||Q|| + 2 ||A|| ||S|| + ||K' R K||`.
    fn care_scale(a: &DMatrix<f64>, q: &DMatrix<f64>, r: &DMatrix<f64>, sol: &LqrSolution) -> f64 {
        q.norm() + 2.0 * a.norm() * sol.s.norm() + (sol.k.transpose() * r * &sol.k).norm()
    }

    /// `||S||_F` above which a random design counts as numerically
    /// ill-conditioned (a barely controllable unstable mode). There the
    /// rounding error of the residual itself (~ eps ||S|| ||B|| ||K||) can
    /// exceed 1e-8, so only the scale-aware bound is asserted. About 3 % of
    /// the controllable random CARE cases (1 % DARE) are above it.
    const WELL_CONDITIONED_S: f64 = 1e4;

    proptest! {
        #![proptest_config(ProptestConfig::with_cases(512))]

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
            // Controllable and Q > 0: a stabilising solution must be found.
            let sol = result.unwrap();
            prop_assert!(is_hurwitz(&(&a - &b * &sol.k)));
            prop_assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
            prop_assert_eq!(sol.closed_loop_eigenvalues.len(), n);
            prop_assert!(max_abs(&(&sol.s - sol.s.transpose())) == 0.0);
            let k_check = &b.transpose() * &sol.s; // R = I
            prop_assert!(max_abs(&(&k_check - &sol.k)) <= 1e-12 * max_abs(&k_check).max(1.0));
            // Scale-aware (backward-error style) residual, for every case.
            let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
            prop_assert!(scaled < 1e-8, "scaled residual {}", scaled);
            let cres = care_residual(&a, &b, &q, &r, &sol.s);
            prop_assert!((cres - sol.residual).abs() <= 1e-3 * sol.residual.max(1e-16) + 1e-15);
            if sol.s.norm() <= WELL_CONDITIONED_S {
                prop_assert!(sol.residual < 1e-8, "residual {}", sol.residual);
                // Q > 0  =>  S > 0.
                prop_assert!(Cholesky::new(sol.s.clone()).is_some(), "S not positive definite");
            }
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
            prop_assert!(is_schur_stable(&(&a - &b * &sol.k)));
            prop_assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.norm() < 1.0));
            if sol.s.norm() <= WELL_CONDITIONED_S {
                prop_assert!(sol.residual < 1e-8, "residual {}", sol.residual);
                prop_assert!(Cholesky::new(sol.s.clone()).is_some(), "S not positive definite");
            }
            let scale = q.norm() + (1.0 + a.norm().powi(2)) * sol.s.norm();
            prop_assert!(sol.residual * q.norm().max(1.0) / scale < 1e-8);
        }

        // Eigenvalues agree with nalgebra's Schur decomposition whenever
        // the latter converges.
        #[test]
        fn eigenvalues_match_nalgebra_schur(
            (n, mv) in (1usize..=8).prop_flat_map(|n| (
                Just(n),
                proptest::collection::vec(-2.0f64..2.0, n * n),
            ))
        ) {
            let a = DMatrix::from_row_slice(n, n, &mv);
            let ours = eigenvalues(&a);
            prop_assert_eq!(ours.len(), n);
            for w in ours.windows(2) {
                prop_assert!(w[0].re > w[1].re || (w[0].re == w[1].re && w[0].im >= w[1].im));
            }
            let trace: f64 = ours.iter().map(|l| l.re).sum();
            prop_assert!((trace - a.trace()).abs() <= 1e-10 * a.norm().max(1.0));
            if let Some(schur) = Schur::try_new(a.clone(), f64::EPSILON, 10_000) {
                let mut theirs: Vec<Complex<f64>> =
                    schur.complex_eigenvalues().iter().copied().collect();
                for l in &ours {
                    let (idx, dist) = theirs
                        .iter()
                        .enumerate()
                        .map(|(i, t)| (i, (t - l).norm()))
                        .min_by(|x, y| x.1.total_cmp(&y.1))
                        .unwrap();
                    prop_assert!(dist <= 1e-7 * a.norm().max(1.0), "{l} vs {}", theirs[idx]);
                    theirs.swap_remove(idx);
                }
            }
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
