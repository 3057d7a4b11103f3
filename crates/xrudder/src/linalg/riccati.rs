//! Algebraic Riccati equations.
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
//! for their stabilising solutions `S` and the gains `K` that go with them (`A - B K` is
//! the closed loop; the LQR design of `crate::design::lqr` is `u = -K x`).
//!
//! * CARE: matrix sign function of the Hamiltonian matrix by the
//!   determinant-scaled Newton iteration (Roberts, "Linear model reduction and
//!   solution of the algebraic Riccati equation by use of the sign function",
//!   *Int. J. Control* 32, 1980; Byers, "Solving the algebraic Riccati equation
//!   with the matrix sign function", *Linear Algebra Appl.* 85, 1987); `S` from
//!   the stable invariant subspace (null space of `sign(H) + I`); then
//!   Newton–Kleinman polishing steps while the residual decreases (Kleinman, "On
//!   an iterative technique for Riccati equation computations", *IEEE TAC* 13,
//!   1968).
//! * DARE: structure-preserving doubling algorithm (SDA; Chu, Fan, Lin & Wang,
//!   "Structure-preserving algorithms for periodic discrete-time algebraic
//!   Riccati equations", *Int. J. Control* 77, 2004), followed by Newton (Hewer,
//!   "An iterative technique for the computation of the steady state gains for
//!   the discrete optimal regulator", *IEEE TAC* 16, 1971) polishing steps. If
//!   `(A, Q)` is not detectable (but has no unobservable mode on the unit
//!   circle) the doubling iteration is restarted from a slightly regularised `Q`
//!   and Newton steps converge back to the true stabilising solution.
//!
//! Both solvers validate their inputs first (dimensions, finiteness,
//! symmetry, `R > 0`, `Q >= 0`, controllability of `(A, B)`) and verify that
//! the resulting closed loop is asymptotically stable. The Hamiltonian's
//! eigenvalues come from [`eigenvalues`], the Newton
//! corrections from the Lyapunov and Stein solvers of [`super::lyapunov`](mod@super::lyapunov).

use nalgebra::linalg::{Cholesky, SymmetricEigen, SVD};
use nalgebra::{Complex, DMatrix, Dyn};

use super::controllability::controllability_rank;
use super::dense::{
    all_finite, decomposition_budget, is_symmetric, norm1, shape, solve_dense, symmetrise, Pivoting,
};
use super::eigen::{eigenvalues, is_schur_stable};
use super::lyapunov::{lyap_solve, stein_solve};
use super::DesignError;

/// The stabilising solution of a Riccati equation with its gain, python-control style
/// (`S`, `K`, `E`).
#[derive(Debug, Clone)]
pub struct RiccatiSolution {
    /// Gain (`m x n`): `K = R^-1 B' S` ([`solve_care`]) or `K = (R + B'SB)^-1 B'SA`
    /// ([`solve_dare`]); `A - B K` is the closed loop.
    pub k: DMatrix<f64>,
    /// Stabilising solution of the Riccati equation (`n x n`, symmetric).
    pub s: DMatrix<f64>,
    /// Eigenvalues of `A - B K`, sorted by real part descending, then by
    /// imaginary part descending.
    pub closed_loop_eigenvalues: Vec<Complex<f64>>,
    /// Normalised Riccati residual `||Res(S)||_F / max(1, ||Q||_F)`, where
    /// `Res` is the CARE (for [`solve_care`]) or the DARE (for [`solve_dare`]) left-hand side.
    pub residual: f64,
}

// ---------------------------------------------------------------------------
// Tuning constants
// ---------------------------------------------------------------------------

/// Relative tolerance for the smallest eigenvalue of Q.
const PSD_TOL: f64 = 1e-12;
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
/// Equivalent to `solve_care(a, b, q, r).map(|sol| sol.s)`; see [`solve_care`] for the
/// requirements and errors.
pub fn care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<DMatrix<f64>, DesignError> {
    solve_care(a, b, q, r).map(|sol| sol.s)
}

/// Stabilising solution of the CARE `A'S + SA - S B R^-1 B' S + Q = 0` with the gain
/// `K = R^-1 B' S` (the LQR gain of `x' = A x + B u`, cost `integral(x'Qx + u'Ru) dt`).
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
pub fn solve_care(
    a: &DMatrix<f64>,
    b: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, DesignError> {
    let p = validate(a, b, q, r)?;
    let s = care_solve(a, b, &p)?;
    let (res, k) = care_residual_and_gain(a, b, &p.r_chol, &p.q, &s);
    let closed_loop_eigenvalues = eigenvalues(&(a - b * &k));
    if !closed_loop_eigenvalues.iter().all(|l| l.re < 0.0) {
        return Err(DesignError::NotStabilising);
    }
    let residual = res.norm() / p.q.norm().max(1.0);
    Ok(RiccatiSolution {
        k,
        s,
        closed_loop_eigenvalues,
        residual,
    })
}

/// Stabilising solution of the DARE `A'SA - S - A'SB (R + B'SB)^-1 B'SA + Q = 0` with the
/// gain `K = (R + B'SB)^-1 B'SA` (the LQR gain of `x[k+1] = A_d x[k] + B_d u[k]`, cost
/// `sum(x'Qx + u'Ru)`).
///
/// The DARE is solved by the structure-preserving doubling algorithm and
/// polished with Newton (Hewer) steps. `closed_loop_eigenvalues` are those of
/// `A_d - B_d K` and `residual` is the normalised DARE residual
/// (see [`dare_residual`]).
///
/// # Errors
///
/// The same validation errors as [`solve_care`];
/// [`DesignError::UnitCircleEigenvalue`] if `A_d` has a mode on the unit
/// circle that `Q` does not observe (no stabilising solution exists);
/// [`DesignError::NotConverged`] or [`DesignError::Singular`] on numerical
/// failure; [`DesignError::NotStabilising`] if `A_d - B_d K` is not Schur
/// stable.
pub fn solve_dare(
    a_d: &DMatrix<f64>,
    b_d: &DMatrix<f64>,
    q: &DMatrix<f64>,
    r: &DMatrix<f64>,
) -> Result<RiccatiSolution, DesignError> {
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
    Ok(RiccatiSolution {
        k,
        s,
        closed_loop_eigenvalues,
        residual,
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::dense::max_abs;
    use crate::linalg::eigen::is_hurwitz;
    use crate::linalg::test_util::{assert_close, assert_eigs, assert_spd, m};
    use nalgebra::linalg::Cholesky;
    use proptest::prelude::*;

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
            let sol = solve_care(
                &m(1, 1, &[a]),
                &m(1, 1, &[b]),
                &m(1, 1, &[q]),
                &m(1, 1, &[r]),
            )
            .unwrap();
            let s = r * (a + (a * a + b * b * q / r).sqrt()) / (b * b);
            let k = b * s / r;
            // Relative errors measured ≤ 1.1e-16 (S, K), ≤ 1.6e-16 (pole); residual ≤ 8.5e-15.
            assert_close(sol.s[(0, 0)], s, 1e-15 * s.abs().max(1.0), "S");
            assert_close(sol.k[(0, 0)], k, 1e-15 * k.abs().max(1.0), "K");
            let pole = a - b * k;
            assert_close(
                sol.closed_loop_eigenvalues[0].re,
                pole,
                1e-15 * pole.abs().max(1.0),
                "pole",
            );
            assert!(pole < 0.0);
            assert!(sol.residual < 4e-14, "residual {}", sol.residual);
        }
    }

    // 2. Double integrator.
    #[test]
    fn double_integrator() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        let s3 = 3.0_f64.sqrt();
        // measured 0 (K1), 2.2e-16 (K2, S), 1.1e-16 (eigenvalues), 3.1e-16 (residual)
        assert_close(sol.k[(0, 0)], 1.0, 1e-15, "K1");
        assert_close(sol.k[(0, 1)], s3, 1e-15, "K2");
        let s_exp = m(2, 2, &[s3, 1.0, 1.0, s3]);
        assert!(max_abs(&(&sol.s - &s_exp)) < 1e-15, "S = {}", sol.s);
        // Closed loop s^2 + sqrt3 s + 1: -sqrt3/2 ± j/2.
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &[(-s3 / 2.0, 0.5), (-s3 / 2.0, -0.5)],
            5e-16,
        );
        assert!(sol.residual < 1.5e-15);
        let s_care = care(&a, &b, &q, &r).unwrap();
        assert!(max_abs(&(&s_care - &s_exp)) < 1e-15);
        assert!(care_residual(&a, &b, &q, &r, &s_exp) < 1e-15);
    }

    // 6. Error cases.
    #[test]
    fn uncontrollable_is_refused() {
        let a = m(2, 2, &[1.0, 0.0, 0.0, 2.0]);
        let b = m(2, 1, &[1.0, 0.0]);
        let q = DMatrix::identity(2, 2);
        let r = m(1, 1, &[1.0]);
        assert_eq!(controllability_rank(&a, &b), 1);
        let err = solve_care(&a, &b, &q, &r).unwrap_err();
        assert_eq!(err, DesignError::Uncontrollable { rank: 1, n: 2 });
        assert_eq!(
            err.to_string(),
            "the pair (A, B) is not controllable: controllability matrix has rank 1 of 2"
        );
        assert_eq!(
            solve_dare(&a, &b, &q, &r).unwrap_err(),
            DesignError::Uncontrollable { rank: 1, n: 2 }
        );
    }

    #[test]
    fn invalid_weights_are_refused() {
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        let q = DMatrix::identity(2, 2);
        assert_eq!(
            solve_care(&a, &b, &q, &m(1, 1, &[0.0])).unwrap_err(),
            DesignError::NotPositiveDefinite("R")
        );
        assert_eq!(
            solve_care(&a, &b, &q, &m(1, 1, &[-1.0])).unwrap_err(),
            DesignError::NotPositiveDefinite("R")
        );
        assert_eq!(
            solve_care(&a, &b, &m(2, 2, &[1.0, 0.0, 0.0, -0.5]), &m(1, 1, &[1.0])).unwrap_err(),
            DesignError::NotPositiveSemidefinite("Q")
        );
        assert_eq!(
            solve_care(&a, &b, &m(2, 2, &[1.0, 0.3, 0.0, 1.0]), &m(1, 1, &[1.0])).unwrap_err(),
            DesignError::NotSymmetric("Q")
        );
        assert_eq!(
            solve_care(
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
            solve_care(&a, &m(3, 1, &[0.0, 1.0, 0.0]), &q, &r),
            solve_care(&a, &b, &DMatrix::identity(3, 3), &r),
            solve_care(&a, &b, &q, &DMatrix::identity(2, 2)),
            solve_care(&m(2, 3, &[0.0; 6]), &b, &q, &r),
            solve_dare(&a, &b, &q, &DMatrix::identity(2, 2)),
        ];
        for c in cases {
            assert!(matches!(c, Err(DesignError::DimensionMismatch(_))), "{c:?}");
        }
        assert!(care_residual(&a, &b, &q, &DMatrix::identity(2, 2), &q).is_infinite());
    }

    #[test]
    fn undetectable_mode_is_refused() {
        // Integrator with zero state weight: the Hamiltonian has eigenvalue 0.
        let err = solve_care(
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
        )
        .unwrap_err();
        assert_eq!(err, DesignError::ImaginaryAxisEigenvalue);
        // Undamped oscillator with zero state weight: eigenvalues ±j.
        let err = solve_care(
            &m(2, 2, &[0.0, 1.0, -1.0, 0.0]),
            &m(2, 1, &[0.0, 1.0]),
            &DMatrix::zeros(2, 2),
            &m(1, 1, &[1.0]),
        )
        .unwrap_err();
        assert_eq!(err, DesignError::ImaginaryAxisEigenvalue);
        // Stable plant with zero weight is fine: S = 0, K = 0.
        let sol = solve_care(
            &m(1, 1, &[-2.0]),
            &m(1, 1, &[1.0]),
            &m(1, 1, &[0.0]),
            &m(1, 1, &[1.0]),
        )
        .unwrap();
        // measured 0, 0
        assert!(
            sol.s[(0, 0)].abs() <= 4.0 * f64::EPSILON && sol.k[(0, 0)].abs() <= 4.0 * f64::EPSILON
        );
    }

    #[test]
    fn discrete_undetectable_modes() {
        let r = m(1, 1, &[1.0]);
        // x[k+1] = x[k] + u[k] with zero state weight: the mode at 1 is not
        // detectable, so no stabilising solution exists.
        let err = solve_dare(&m(1, 1, &[1.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap_err();
        assert_eq!(err, DesignError::UnitCircleEigenvalue);
        // ZOH double integrator weighting only the velocity: position (mode 1) unobserved.
        let h = 0.1;
        let ad = m(2, 2, &[1.0, h, 0.0, 1.0]);
        let bd = m(2, 1, &[h * h / 2.0, h]);
        let q_vel = m(2, 2, &[0.0, 0.0, 0.0, 1.0]);
        assert_eq!(
            solve_dare(&ad, &bd, &q_vel, &r).unwrap_err(),
            DesignError::UnitCircleEigenvalue
        );
        assert_eq!(
            solve_dare(&ad, &bd, &DMatrix::zeros(2, 2), &r).unwrap_err(),
            DesignError::UnitCircleEigenvalue
        );
        // An unstable but unweighted mode is still stabilised (pole mirrored
        // to 1/a): S = r (a^2 - 1) / b^2 = 3 for a = 2, b = r = 1.
        let sol = solve_dare(&m(1, 1, &[2.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap();
        // All measured 0 (exact); 4 ulp.
        let ulp4 = |x: f64| 4.0 * f64::EPSILON * x;
        assert_close(sol.s[(0, 0)], 3.0, ulp4(3.0), "S");
        assert_close(sol.k[(0, 0)], 1.5, ulp4(1.5), "K = a b S / (r + b^2 S)");
        assert_close(
            sol.closed_loop_eigenvalues[0].re,
            0.5,
            ulp4(0.5),
            "mirrored pole",
        );
        assert!(sol.residual <= 4.0 * f64::EPSILON);
        // Same in continuous time: pole mirrored from +2 to -2, S = 2 a r / b^2 = 4.
        let sol = solve_care(&m(1, 1, &[2.0]), &m(1, 1, &[1.0]), &m(1, 1, &[0.0]), &r).unwrap();
        assert_close(sol.s[(0, 0)], 4.0, ulp4(4.0), "continuous S");
        assert_close(
            sol.closed_loop_eigenvalues[0].re,
            -2.0,
            ulp4(2.0),
            "continuous mirrored pole",
        );
        // Continuous double integrator weighting only the velocity.
        let a = m(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = m(2, 1, &[0.0, 1.0]);
        assert_eq!(
            solve_care(&a, &b, &q_vel, &r).unwrap_err(),
            DesignError::ImaginaryAxisEigenvalue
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
            assert!(mirror < 2e-14, "no partner for {l}"); // measured 4.5e-15
                                                           // Each eigenvalue makes H - lambda I singular.
            let shifted = h.map(|x| Complex::new(x, 0.0)) - DMatrix::identity(4, 4) * *l;
            let smin = shifted.singular_values().min();
            // measured 0
            assert!(
                smin <= 4.0 * f64::EPSILON * h.norm(),
                "sigma_min {smin} for {l}"
            );
        }
        let det: Complex<f64> = e.iter().product();
        assert_close(
            det.re,
            h.determinant(),
            2.5e-15 * h.determinant().abs(), // measured 6.2e-16 relative
            "det",
        );
        // And the corresponding design succeeds.
        let a = h.view((0, 0), (2, 2)).into_owned();
        let g = -h.view((0, 2), (2, 2)).into_owned();
        let q = -h.view((2, 0), (2, 2)).into_owned();
        let chol = Cholesky::new(g.clone());
        assert!(chol.is_some());
        let b = chol.unwrap().l(); // G = L L', so B = L with R = I
        let sol = solve_care(&a, &b, &q, &DMatrix::identity(2, 2)).unwrap();
        assert!(sol.residual < 1e-15, "residual {}", sol.residual); // measured 2.0e-16
        let stable: Vec<Complex<f64>> = e.iter().copied().filter(|l| l.re < 0.0).collect();
        assert_eigs(
            &sol.closed_loop_eigenvalues,
            &stable.iter().map(|l| (l.re, l.im)).collect::<Vec<_>>(),
            8e-15, // measured 1.8e-15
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
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        assert!(sol.residual < 5e-10, "residual {}", sol.residual); // measured 1.1e-10
        let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
        assert!(scaled < 2e-15, "scaled residual {scaled}"); // measured 4.0e-16
        assert!(sol.s.norm() > 1e5);
        // measured 7.8e-11; the reference is quoted to 9 decimals (rounding 5e-10).
        assert_close(sol.k[(0, 1)], 547.852023864, 1e-9, "K2");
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
        let sol = solve_care(&a, &b, &q, &r).unwrap();
        assert!(sol.s.norm() > 1e10);
        let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
        assert!(scaled < 1e-10, "scaled residual {scaled}"); // measured 7.5e-12
                                                             // The barely controllable unstable mode (+2.53) is mirrored to -2.53 (measured
                                                             // 4.5e-7 away).
        assert!(sol
            .closed_loop_eigenvalues
            .iter()
            .any(|l| (l.re + 2.5329165015119655).abs() < 2e-6 && l.im == 0.0));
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
        let sol = solve_dare(&a, &b, &q, &r).unwrap();
        assert!(sol.s.norm() > 1e7);
        let scale = q.norm() + (1.0 + a.norm().powi(2)) * sol.s.norm();
        assert!(
            sol.residual * q.norm().max(1.0) / scale < 5e-12, // measured 1.0e-12
            "residual {}",
            sol.residual
        );
        assert!(is_schur_stable(&(&a - &b * &sol.k)));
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
            let sol = solve_dare(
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
            // Relative errors measured ≤ 1.4e-16 (S), ≤ 1.3e-16 (K); pole ≤ 1.1e-16.
            assert_close(sol.s[(0, 0)], s, 1e-15 * s.max(1.0), "DARE S");
            assert_close(sol.k[(0, 0)], k, 1e-15 * k.abs().max(1.0), "DARE K");
            assert_close(
                sol.closed_loop_eigenvalues[0].re,
                a - b * k,
                1e-15,
                "DARE pole",
            );
            assert!((a - b * k).abs() < 1.0);
            assert!(sol.residual < 2e-13, "residual {}", sol.residual); // measured 5.7e-14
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
        let sol = solve_dare(&a, &b, &q, &r).unwrap();

        let mut p = q.clone();
        for _ in 0..20_000 {
            let bp = b.transpose() * &p;
            let gain = (&r + &bp * &b).try_inverse().unwrap() * &bp * &a;
            p = a.transpose() * &p * &a - a.transpose() * &p * &b * &gain + &q;
            p = (&p + p.transpose()) * 0.5;
        }
        let bp = b.transpose() * &p;
        let k_ref = (&r + &bp * &b).try_inverse().unwrap() * &bp * &a;

        // measured 8.0e-16 (S, relative), 5.6e-16 (K), 1.3e-15 (residuals)
        assert!(
            max_abs(&(&sol.s - &p)) < 4e-15 * max_abs(&p),
            "S = {}, recursion = {p}",
            sol.s
        );
        assert!(
            max_abs(&(&sol.k - &k_ref)) < 2.5e-15,
            "K = {}, ref {k_ref}",
            sol.k
        );
        assert!(sol.residual < 6e-15, "residual {}", sol.residual);
        assert!(dare_residual(&a, &b, &q, &r, &sol.s) < 6e-15);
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
    fn care_scale(
        a: &DMatrix<f64>,
        q: &DMatrix<f64>,
        r: &DMatrix<f64>,
        sol: &RiccatiSolution,
    ) -> f64 {
        q.norm() + 2.0 * a.norm() * sol.s.norm() + (sol.k.transpose() * r * &sol.k).norm()
    }

    /// `||S||_F` above which a random design counts as numerically
    /// ill-conditioned (a barely controllable unstable mode). There the
    /// rounding error of the residual itself (~ eps ||S|| ||B|| ||K||) can
    /// exceed 1e-8, so only the scale-aware bound is asserted. About 3 % of
    /// the controllable random CARE cases (1 % DARE) are above it.
    const WELL_CONDITIONED_S: f64 = 1e4;

    proptest! {
        // Fixed seed: repeatable runs. The tolerances have about 10x headroom over the worst
        // case measured over 38 x 512 unseeded cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0001),
            ..ProptestConfig::with_cases(512)
        })]

        // 5. Random controllable systems.
        #[test]
        fn random_controllable_systems((n, mm, av, bv, cv) in system_strategy()) {
            let a = DMatrix::from_row_slice(n, n, &av);
            let b = DMatrix::from_row_slice(n, mm, &bv);
            let c = DMatrix::from_row_slice(n, n, &cv);
            let q = c.transpose() * &c + DMatrix::identity(n, n) * 1e-3;
            let r = DMatrix::identity(mm, mm);
            let result = solve_care(&a, &b, &q, &r);
            prop_assume!(!matches!(result, Err(DesignError::Uncontrollable { .. })));
            // Controllable and Q > 0: a stabilising solution must be found.
            let sol = result.unwrap();
            prop_assert!(is_hurwitz(&(&a - &b * &sol.k)));
            prop_assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.re < 0.0));
            prop_assert_eq!(sol.closed_loop_eigenvalues.len(), n);
            prop_assert!(max_abs(&(&sol.s - sol.s.transpose())) == 0.0);
            let k_check = &b.transpose() * &sol.s; // R = I
            // Worst values over 38 runs of 512 random (unseeded) cases: K check and the
            // residual recomputation 0 (bit-identical), scaled residual 6.0e-13, residual of
            // the well-conditioned cases 5.2e-11.
            prop_assert!(max_abs(&(&k_check - &sol.k)) <= 4.0 * f64::EPSILON * max_abs(&k_check).max(1.0));
            // Scale-aware (backward-error style) residual, for every case.
            let scaled = sol.residual * q.norm().max(1.0) / care_scale(&a, &q, &r, &sol);
            prop_assert!(scaled < 5e-12, "scaled residual {}", scaled);
            let cres = care_residual(&a, &b, &q, &r, &sol.s);
            prop_assert_eq!(cres, sol.residual);
            if sol.s.norm() <= WELL_CONDITIONED_S {
                prop_assert!(sol.residual < 5e-10, "residual {}", sol.residual);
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
            let result = solve_dare(&a, &b, &q, &r);
            prop_assume!(!matches!(result, Err(DesignError::Uncontrollable { .. })));
            let sol = result.unwrap();
            prop_assert!(is_schur_stable(&(&a - &b * &sol.k)));
            prop_assert!(sol.closed_loop_eigenvalues.iter().all(|l| l.norm() < 1.0));
            // Worst values over 38 runs of 512 random (unseeded) cases: residual of the
            // well-conditioned cases 1.5e-11, scaled residual 3.4e-11.
            if sol.s.norm() <= WELL_CONDITIONED_S {
                prop_assert!(sol.residual < 1.5e-10, "residual {}", sol.residual);
                prop_assert!(Cholesky::new(sol.s.clone()).is_some(), "S not positive definite");
            }
            let scale = q.norm() + (1.0 + a.norm().powi(2)) * sol.s.norm();
            prop_assert!(sol.residual * q.norm().max(1.0) / scale < 3e-10);
        }
    }
}
