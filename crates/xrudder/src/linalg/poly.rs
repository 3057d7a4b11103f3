//! Small polynomial helpers for the filter design: characteristic polynomial
//! (Faddeev–LeVerrier), roots by the companion matrix, transfer-function numerators and the
//! observable canonical realisation of a transfer-function row. Polynomials are
//! coefficient vectors in ascending powers: `p[k]` multiplies sᵏ.

use nalgebra::{Complex, DMatrix};

use super::{eigenvalues, StateSpace};

/// Characteristic polynomial det(sI − A), by Faddeev–LeVerrier (fine for n ≤ ~8).
pub fn charpoly(a: &DMatrix<f64>) -> Vec<f64> {
    let n = a.nrows();
    let mut c = vec![0.0; n + 1];
    c[n] = 1.0;
    let mut m = DMatrix::<f64>::zeros(n, n);
    let id = DMatrix::<f64>::identity(n, n);
    for k in 1..=n {
        m = a * &m + &id * c[n - k + 1];
        c[n - k] = -(a * &m).trace() / k as f64;
    }
    c
}

/// Remove leading coefficients below `tol · max|p|` (numerical cancellation).
pub fn trim(mut p: Vec<f64>, tol: f64) -> Vec<f64> {
    let scale = p.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    while p.len() > 1 && p.last().is_some_and(|v| v.abs() <= tol * scale) {
        p.pop();
    }
    p
}

/// Degree (after trimming exact zeros).
pub fn degree(p: &[f64]) -> usize {
    p.len().saturating_sub(1)
}

/// Product of two polynomials.
pub fn mul(a: &[f64], b: &[f64]) -> Vec<f64> {
    let mut r = vec![0.0; a.len() + b.len() - 1];
    for (i, x) in a.iter().enumerate() {
        for (j, y) in b.iter().enumerate() {
            r[i + j] += x * y;
        }
    }
    r
}

/// p · k.
pub fn scale(p: &[f64], k: f64) -> Vec<f64> {
    p.iter().map(|v| v * k).collect()
}

/// Value at a real point.
pub fn eval(p: &[f64], s: f64) -> f64 {
    p.iter().rev().fold(0.0, |acc, c| acc * s + c)
}

/// Roots, as eigenvalues of the companion matrix.
pub fn roots(p: &[f64]) -> Vec<Complex<f64>> {
    let n = degree(p);
    if n == 0 {
        return Vec::new();
    }
    let lead = p[n];
    let mut c = DMatrix::<f64>::zeros(n, n);
    for j in 0..n {
        c[(0, j)] = -p[n - 1 - j] / lead;
    }
    for i in 1..n {
        c[(i, i - 1)] = 1.0;
    }
    eigenvalues(&c)
}

/// Roots as text: `-0.5148, 0.0980+0.6570j, …` (4 decimals).
pub fn format_roots(r: &[Complex<f64>]) -> String {
    r.iter()
        .map(|z| {
            if z.im.abs() < 1e-9 {
                format!("{:.4}", z.re)
            } else {
                format!("{:.4}{:+.4}j", z.re, z.im)
            }
        })
        .collect::<Vec<_>>()
        .join(", ")
}

/// The monic polynomial with the given roots (complex ones must come in conjugate pairs).
pub fn from_roots(r: &[Complex<f64>]) -> Vec<f64> {
    let mut p = vec![1.0];
    let mut used = vec![false; r.len()];
    for i in 0..r.len() {
        if used[i] {
            continue;
        }
        used[i] = true;
        let z = r[i];
        if z.im.abs() < 1e-12 * z.norm().max(1.0) {
            p = mul(&p, &[-z.re, 1.0]);
        } else {
            // Find the conjugate.
            if let Some(j) = (i + 1..r.len())
                .find(|&j| !used[j] && (r[j] - z.conj()).norm() < 1e-6 * z.norm().max(1.0))
            {
                used[j] = true;
            }
            p = mul(&p, &[z.norm_sqr(), -2.0 * z.re, 1.0]);
        }
    }
    p
}

/// Numerator of c (sI − A)⁻¹ b for a single output: det(sI − A + b c) − det(sI − A)
/// (math.md 3.4), trimmed.
pub fn tf_numerator(a: &DMatrix<f64>, b: &DMatrix<f64>, c: &DMatrix<f64>) -> Vec<f64> {
    let p0 = charpoly(a);
    let p1 = charpoly(&(a - b * c));
    let d: Vec<f64> = p1.iter().zip(p0.iter()).map(|(x, y)| x - y).collect();
    trim(d, 1e-10)
}

/// A single-output transfer-function row with a common denominator, realised in observable
/// canonical form: `y = Σ_j num_j(s)/den(s) · v_j`.
///
/// Returns the system with A m×m (m = deg den), B m×k, C 1×m, D 1×k, or `None` when a
/// numerator has a higher degree than the denominator (improper).
pub fn observable_realisation(nums: &[Vec<f64>], den: &[f64]) -> Option<StateSpace> {
    let m = degree(den);
    let lead = den[m];
    let a_coef: Vec<f64> = den.iter().map(|v| v / lead).collect();
    let k = nums.len();
    let mut a = DMatrix::zeros(m, m);
    for i in 0..m {
        a[(i, 0)] = -a_coef[m - 1 - i];
        if i + 1 < m {
            a[(i, i + 1)] = 1.0;
        }
    }
    let mut b = DMatrix::zeros(m, k);
    let mut d = DMatrix::zeros(1, k);
    for (j, num) in nums.iter().enumerate() {
        let num = trim(num.clone(), 1e-12);
        if degree(&num) > m && num.iter().skip(m + 1).any(|v| *v != 0.0) {
            return None;
        }
        let mut nn: Vec<f64> = (0..=m)
            .map(|i| num.get(i).copied().unwrap_or(0.0) / lead)
            .collect();
        let dj = nn[m];
        d[(0, j)] = dj;
        for i in 0..=m {
            nn[i] -= dj * a_coef[i];
        }
        // Strictly proper remainder β_{m−1} s^{m−1} + … + β_0: B column [β_{m−1}, …, β_0].
        for i in 0..m {
            b[(i, j)] = nn[m - 1 - i];
        }
    }
    let mut c = DMatrix::zeros(1, m);
    if m > 0 {
        c[(0, 0)] = 1.0;
    }
    Some(StateSpace { a, b, c, d })
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn charpoly_and_numerator_of_a_known_system() {
        // A = [[0, 1], [−2, −3]]: det(sI − A) = s² + 3 s + 2; c = [1, 0], b = [0, 1] → 1.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -2.0, -3.0]);
        assert_eq!(charpoly(&a), vec![2.0, 3.0, 1.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        let c = DMatrix::from_row_slice(1, 2, &[1.0, 0.0]);
        let n = tf_numerator(&a, &b, &c);
        assert_eq!(n.len(), 1);
        assert!((n[0] - 1.0).abs() <= 4.0 * f64::EPSILON); // measured 0
                                                           // b = [1, 0]: numerator s + 3.
        let b2 = DMatrix::from_row_slice(2, 1, &[1.0, 0.0]);
        let n2 = tf_numerator(&a, &b2, &c);
        // measured 0, 0
        assert_eq!(n2.len(), 2);
        assert!(
            (n2[0] - 3.0).abs() <= 4.0 * f64::EPSILON && (n2[1] - 1.0).abs() <= 4.0 * f64::EPSILON
        );
    }

    #[test]
    fn observable_realisation_reproduces_the_transfer_function() {
        // (2 s + 5)/(s² + 3 s + 2) and a biproper (s² + 1)/(s² + 3 s + 2).
        let den = vec![2.0, 3.0, 1.0];
        let g = observable_realisation(&[vec![5.0, 2.0], vec![1.0, 0.0, 1.0]], &den).unwrap();
        assert!(g.check().is_ok());
        for w in [0.0, 0.3, 1.0, 7.0] {
            let r = g.freq_response(w);
            let h = [r[(0, 0)], r[(0, 1)]];
            let s = Complex::new(0.0, w);
            let dd = s * s + s * 3.0 + 2.0;
            let h0 = (s * 2.0 + 5.0) / dd;
            let h1 = (s * s + 1.0) / dd;
            // measured ≤ 4.6e-16, ≤ 6.2e-17
            assert!((h[0] - h0).norm() < 2e-15 && (h[1] - h1).norm() < 2.5e-16);
        }
        assert!(observable_realisation(&[vec![0.0, 0.0, 0.0, 1.0]], &den).is_none());
    }

    #[test]
    fn roots_round_trip() {
        let p = from_roots(&[
            Complex::new(-1.0, 2.0),
            Complex::new(-1.0, -2.0),
            Complex::new(3.0, 0.0),
        ]);
        let r = roots(&p);
        // measured 4.4e-15 (root 3), 8.9e-16 (root −1 + 2j)
        assert!(r
            .iter()
            .any(|z| (z - Complex::new(3.0, 0.0)).norm() < 2e-14));
        assert!(r
            .iter()
            .any(|z| (z - Complex::new(-1.0, 2.0)).norm() < 4e-15));
        // measured 0; 4 ulp of 15
        assert!(
            (eval(&p, 0.0) + 15.0).abs() <= 4.0 * f64::EPSILON * 15.0,
            "(s − 3)(s² + 2s + 5) at 0"
        );
    }
}
