//! Eigenvalues of a real square matrix, and the stability tests built on them.
//!
//! The matrix is balanced (`balance`, Parlett–Reinsch), reduced to upper Hessenberg form by
//! Householder reflections (nalgebra's `Hessenberg`), and its eigenvalues are computed by the
//! Francis double-shift QR algorithm with deflation on small subdiagonal entries and
//! exceptional shifts every ten sweeps: EISPACK `hqr` (Martin, Peters & Wilkinson, "The QR
//! algorithm for real Hessenberg matrices", *Numer. Math.* 14 (1970); Golub & Van Loan,
//! *Matrix Computations*, 4th ed., §7.5). nalgebra's own Schur iteration has no exceptional
//! shifts and stalls on some Hamiltonian matrices of the Riccati solver, so it is only the
//! fallback.

use nalgebra::linalg::{Hessenberg, Schur};
use nalgebra::{Complex, DMatrix};

use super::balance::balance;
use super::dense::{all_finite, decomposition_budget};

/// Maximum number of QR sweeps per eigenvalue in [`hessenberg_qr_eigenvalues`].
const MAX_QR_SWEEPS: usize = 60;

/// Sorts by real part descending, then imaginary part descending.
fn sort_eigenvalues(v: &mut [Complex<f64>]) {
    v.sort_by(|x, y| y.re.total_cmp(&x.re).then(y.im.total_cmp(&x.im)));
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

/// The largest |λ| of `eigs` (0 for none); NaN if any is NaN (a failed solve), which
/// `f64::max` would drop.
pub fn spectral_radius(eigs: &[Complex<f64>]) -> f64 {
    eigs.iter().map(|z| z.norm()).fold(0.0, |m, r| {
        if m.is_nan() || r.is_nan() {
            f64::NAN
        } else {
            m.max(r)
        }
    })
}

/// `true` if every eigenvalue of `a` lies strictly inside the unit circle
/// (discrete-time asymptotic stability).
///
/// Returns `false` for non-square, empty or non-finite matrices.
pub fn is_schur_stable(a: &DMatrix<f64>) -> bool {
    let eig = eigenvalues(a);
    !eig.is_empty() && eig.iter().all(|l| l.norm() < 1.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::linalg::test_util::{assert_eigs, m};
    use proptest::prelude::*;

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
            1e-15, // measured 0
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
            8e-14, // measured 1.6e-14
        );
    }

    proptest! {
        // Fixed seed: repeatable runs. The tolerances have about 10x headroom over the worst
        // case measured over 38 x 512 unseeded cases.
        #![proptest_config(ProptestConfig {
            rng_seed: proptest::test_runner::RngSeed::Fixed(0x5EED_0001),
            ..ProptestConfig::with_cases(512)
        })]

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
            // Worst relative value over 38 runs of 512 random (unseeded) cases: 3.2e-15.
            prop_assert!((trace - a.trace()).abs() <= 2e-14 * a.norm().max(1.0));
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
                    // Worst relative value over 38 runs of 512 random cases: 3.7e-14.
                    prop_assert!(dist <= 4e-13 * a.norm().max(1.0), "{l} vs {}", theirs[idx]);
                    theirs.swap_remove(idx);
                }
            }
        }
    }
}
