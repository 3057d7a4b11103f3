//! A linear Kalman filter for one plane, [`PlaneFilter`]: the continuous model
//! `ẋ = A x + B u + w` sampled with a zero-order hold (`A_d`, `B_d` from
//! [`crate::linalg::zoh`]) and the process noise discretised exactly by Van Loan's
//! method (C. F. Van Loan, "Computing integrals involving the matrix exponential", IEEE
//! Trans. Automatic Control 23(3), 1978), then measured one scalar at a time with the
//! Joseph-form covariance update `P⁺ = (I − KH) P (I − KH)ᵀ + K R Kᵀ`, which stays positive
//! semi-definite under rounding; `P` is re-symmetrised after every step.

use nalgebra::{DMatrix, SMatrix, SVector};
use xrudder_core::autopilot::wrap_pi;

use crate::linalg::zoh;

/// A linear Kalman filter with `N` states and one scalar input:
/// `x⁺ = A_d x + B_d u + w`, `w ~ N(0, Q_d)`, measured one state at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFilter<const N: usize> {
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    a_d: SMatrix<f64, N, N>,
    b_d: SVector<f64, N>,
    q_d: SMatrix<f64, N, N>,
}

impl<const N: usize> PlaneFilter<N> {
    /// A filter at estimate `x0` with covariance `p0` and the discrete model `(A_d, B_d, Q_d)`.
    pub fn new(
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
        a_d: SMatrix<f64, N, N>,
        b_d: SVector<f64, N>,
        q_d: SMatrix<f64, N, N>,
    ) -> Self {
        PlaneFilter {
            x: x0,
            p: symmetric(&p0),
            a_d,
            b_d,
            q_d: symmetric(&q_d),
        }
    }

    /// The filter of the continuous model `ẋ = A x + B u + w`, `E[w wᵀ] = diag(qc) δ(t−τ)`,
    /// sampled with a zero-order hold over `dt` (Van Loan for `Q_d`). `None` when the shapes
    /// do not match `N` or the discretisation is not finite.
    pub fn from_continuous(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        qc: &SVector<f64, N>,
        dt: f64,
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
    ) -> Option<Self> {
        if a.shape() != (N, N) || b.shape() != (N, 1) {
            return None;
        }
        let (ad, bd) = zoh(a, b, dt);
        let qd = van_loan(a, qc, dt);
        let a_d = SMatrix::<f64, N, N>::from_fn(|r, c| ad[(r, c)]);
        let b_d = SVector::<f64, N>::from_fn(|r, _| bd[(r, 0)]);
        let q_d = SMatrix::<f64, N, N>::from_fn(|r, c| qd[(r, c)]);
        let finite = a_d
            .iter()
            .chain(b_d.iter())
            .chain(q_d.iter())
            .all(|v| v.is_finite());
        finite.then(|| Self::new(x0, p0, a_d, b_d, q_d))
    }

    /// Time update with input `u` held over the period.
    pub fn predict(&mut self, u: f64) {
        self.x = self.a_d * self.x + self.b_d * u;
        self.p = symmetric(&(self.a_d * self.p * self.a_d.transpose() + self.q_d));
    }

    /// Measurement update with a direct reading `z` of state `index`, noise variance `r_var`;
    /// with `wrap` the innovation is wrapped to (−π, π]. Joseph-form covariance update.
    ///
    /// Returns the normalised innovation squared ν²/S, or `None` (and no update) when `index`
    /// is out of range, `z` or `r_var` is not finite or negative, or the innovation variance
    /// S is not positive (an exact estimate read by an exact sensor).
    pub fn update_scalar(&mut self, index: usize, z: f64, r_var: f64, wrap: bool) -> Option<f64> {
        if index >= N || !z.is_finite() || !r_var.is_finite() || r_var < 0.0 {
            return None;
        }
        let raw = z - self.x[index];
        let nu = if wrap { wrap_pi(raw) } else { raw };
        let s = self.p[(index, index)] + r_var;
        if !s.is_finite() || s <= 0.0 {
            return None;
        }
        let k: SVector<f64, N> = self.p.column(index) / s;
        self.x += k * nu;
        // I − K H with H = e_indexᵀ, and K R Kᵀ.
        let ikh = SMatrix::<f64, N, N>::from_fn(|r, c| {
            let id = if r == c { 1.0 } else { 0.0 };
            if c == index {
                id - k[r]
            } else {
                id
            }
        });
        let krk = SMatrix::<f64, N, N>::from_fn(|r, c| k[r] * k[c] * r_var);
        let p = ikh * self.p * ikh.transpose() + krk;
        self.p = symmetric(&p);
        Some(nu * nu / s)
    }

    /// One scalar update with a general measurement row: z = h·x + noise (variance `r_var`).
    /// Joseph form; returns the normalised innovation squared ν²/S, or `None` for bad input.
    pub fn update_row(&mut self, h: &SVector<f64, N>, z: f64, r_var: f64) -> Option<f64> {
        if !z.is_finite() || !r_var.is_finite() || r_var < 0.0 || !h.iter().all(|v| v.is_finite()) {
            return None;
        }
        let nu = z - h.dot(&self.x);
        let ph = self.p * h;
        let s = h.dot(&ph) + r_var;
        if !s.is_finite() || s <= 0.0 {
            return None;
        }
        let k = ph / s;
        self.x += k * nu;
        let ikh = SMatrix::<f64, N, N>::identity() - k * h.transpose();
        let p = ikh * self.p * ikh.transpose() + k * k.transpose() * r_var;
        self.p = symmetric(&p);
        Some(nu * nu / s)
    }

    /// Replace state `index` by `value` (no covariance change); ignored out of range.
    pub fn set_state(&mut self, index: usize, value: f64) {
        if index < N {
            self.x[index] = value;
        }
    }

    /// The estimate.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Its covariance.
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// The discrete model `(A_d, B_d, Q_d)`.
    pub fn model(&self) -> (&SMatrix<f64, N, N>, &SVector<f64, N>, &SMatrix<f64, N, N>) {
        (&self.a_d, &self.b_d, &self.q_d)
    }
}

/// `(M + Mᵀ)/2`.
fn symmetric<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (m + m.transpose()) * 0.5
}

/// Van Loan: with `M = [[−A, Q_c], [0, Aᵀ]] T`, `e^M = [[·, E₁₂], [0, E₂₂]]`,
/// `A_d = E₂₂ᵀ` and `Q_d = A_d E₁₂`.
fn van_loan<const N: usize>(a: &DMatrix<f64>, qc: &SVector<f64, N>, dt: f64) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(2 * N, 2 * N);
    m.view_mut((0, 0), (N, N)).copy_from(&(-a * dt));
    for i in 0..N {
        m[(i, N + i)] = qc[i] * dt;
    }
    m.view_mut((N, N), (N, N)).copy_from(&(a.transpose() * dt));
    let e = m.exp();
    let ad = e.view((N, N), (N, N)).transpose();
    let q = &ad * e.view((0, N), (N, N));
    (&q + q.transpose()) * 0.5
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    fn integrator_filter(q: f64, r0: f64) -> PlaneFilter<2> {
        // ẋ1 = x2, ẋ2 = u + w.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        PlaneFilter::from_continuous(
            &a,
            &b,
            &Vector2::new(0.0, q),
            0.1,
            Vector2::zeros(),
            Matrix2::identity() * r0,
        )
        .unwrap()
    }

    #[test]
    fn van_loan_matches_the_double_integrator_formula() {
        // Q_d = q [[T³/3, T²/2], [T²/2, T]].
        let f = integrator_filter(2.0, 1.0);
        let (ad, bd, qd) = f.model();
        let t = 0.1;
        assert!((ad[(0, 1)] - t).abs() < 1e-14 && (bd[0] - t * t / 2.0).abs() < 1e-14);
        assert!((qd[(0, 0)] - 2.0 * t.powi(3) / 3.0).abs() < 1e-14);
        assert!((qd[(0, 1)] - 2.0 * t * t / 2.0).abs() < 1e-14);
        assert!((qd[(1, 0)] - qd[(0, 1)]).abs() == 0.0);
        assert!((qd[(1, 1)] - 2.0 * t).abs() < 1e-14);
    }

    #[test]
    fn scalar_update_matches_the_textbook_gain() {
        let mut f = integrator_filter(1.0, 1.0);
        f.predict(0.5);
        let p = *f.covariance();
        let x = *f.state();
        let r = 0.25;
        let nis = f.update_scalar(0, 1.0, r, false).unwrap();
        let s = p[(0, 0)] + r;
        let k = p.column(0) / s;
        let nu = 1.0 - x[0];
        assert!((nis - nu * nu / s).abs() < 1e-15);
        assert!((f.state() - (x + k * nu)).norm() < 1e-15);
        let p_std = p - k * p.row(0);
        assert!((f.covariance() - p_std).norm() < 1e-14);
        assert_eq!(f.covariance(), &f.covariance().transpose());
    }

    #[test]
    fn wrapped_update_uses_the_short_way_round() {
        let mut f = integrator_filter(1.0, 1.0);
        f.set_state(0, 3.1);
        let nis = f.update_scalar(0, -3.1, 1.0, true).unwrap();
        // Innovation 2π − 6.2 = 0.0832, not −6.2.
        let nu = 2.0 * core::f64::consts::PI - 6.2;
        assert!((nis - nu * nu / 2.0).abs() < 1e-12);
        assert!(f.state()[0] > 3.1);
    }

    #[test]
    fn bad_inputs_are_ignored() {
        let mut f = integrator_filter(1.0, 0.0);
        assert_eq!(f.update_scalar(2, 1.0, 1.0, false), None);
        assert_eq!(f.update_scalar(0, f64::NAN, 1.0, false), None);
        assert_eq!(f.update_scalar(0, 1.0, -1.0, false), None);
        // P = 0 and R = 0: S = 0, no update.
        assert_eq!(f.update_scalar(0, 1.0, 0.0, false), None);
        assert_eq!(f.state()[0], 0.0);
    }
}
