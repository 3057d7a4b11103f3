//! Continuous linear systems in state-space form, `ẋ = A x + B u`, `y = C x + D u`, with
//! transfer matrix `G(s) = C (sI − A)⁻¹ B + D`.
//!
//! - Interconnections: series, parallel, output scaling, the diagonal bank
//!   `G(s) I_k`, by the usual block formulas (Zhou, Doyle & Glover, *Robust and Optimal
//!   Control*, 1996, ch. 3).
//! - Frequency response `G(jω)`: one complex LU solve of `(jωI − A) X = B` per frequency.
//!   At a pole (`jωI − A` singular) every entry is NaN, so a Bode table shows a gap there
//!   instead of a finite value that is not the response.
//! - Zero-order-hold discretisation: the block exponential
//!   `exp([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]]`, which needs no `A⁻¹` (Van Loan,
//!   "Computing integrals involving the matrix exponential", *IEEE TAC* 23, 1978).
//! - Poles and internal stability from [`eigenvalues`].
//!
//! The L1 norm of a system (impulse-response quadrature) is in [`super::l1_norm`].

use nalgebra::{Complex, DMatrix};
use serde::Serialize;

use super::eigenvalues;
use super::StateSpaceError;

/// A continuous linear system `ẋ = A x + B u`, `y = C x + D u`, transfer matrix
/// `G(s) = C (sI − A)⁻¹ B + D`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StateSpace {
    /// A, n×n.
    pub a: DMatrix<f64>,
    /// B, n×m.
    pub b: DMatrix<f64>,
    /// C, p×n.
    pub c: DMatrix<f64>,
    /// D, p×m.
    pub d: DMatrix<f64>,
}

impl StateSpace {
    /// A system from its four matrices, checked: `A` n×n, `B` n×m, `C` p×n, `D` p×m.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
    ) -> Result<StateSpace, StateSpaceError> {
        let s = StateSpace { a, b, c, d };
        s.check()?;
        Ok(s)
    }

    /// The static gain `y = D u` (no states).
    pub fn gain(d: DMatrix<f64>) -> StateSpace {
        let (p, m) = d.shape();
        StateSpace {
            a: DMatrix::zeros(0, 0),
            b: DMatrix::zeros(0, m),
            c: DMatrix::zeros(p, 0),
            d,
        }
    }

    /// Number of states n.
    pub fn n_states(&self) -> usize {
        self.a.nrows()
    }

    /// Number of inputs m.
    pub fn n_inputs(&self) -> usize {
        self.b.ncols()
    }

    /// Number of outputs p.
    pub fn n_outputs(&self) -> usize {
        self.c.nrows()
    }

    /// `Ok` when `A` is n×n, `B` n×m, `C` p×n and `D` p×m.
    pub fn check(&self) -> Result<(), StateSpaceError> {
        let n = self.a.nrows();
        let (m, p) = (self.b.ncols(), self.c.nrows());
        if self.a.ncols() != n
            || self.b.nrows() != n
            || self.c.ncols() != n
            || self.d.shape() != (p, m)
        {
            return Err(StateSpaceError::Dimension(format!(
                "A {:?}, B {:?}, C {:?}, D {:?}",
                self.a.shape(),
                self.b.shape(),
                self.c.shape(),
                self.d.shape()
            )));
        }
        Ok(())
    }

    /// Series connection, `self` then `other`: `y = G_other(s) G_self(s) u`. With
    /// `x = [x_self; x_other]`:
    /// `A = [[A1, 0], [B2 C1, A2]]`, `B = [B1; B2 D1]`, `C = [D2 C1, C2]`, `D = D2 D1`.
    /// Needs `other`'s input count to equal `self`'s output count.
    pub fn series(&self, other: &StateSpace) -> Result<StateSpace, StateSpaceError> {
        self.check()?;
        other.check()?;
        if other.n_inputs() != self.n_outputs() {
            return Err(StateSpaceError::Dimension(format!(
                "series: {} outputs feed {} inputs",
                self.n_outputs(),
                other.n_inputs()
            )));
        }
        let (n1, n2) = (self.n_states(), other.n_states());
        let m = self.n_inputs();
        let p = other.n_outputs();
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, 0), (n2, n1))
            .copy_from(&(&other.b * &self.c));
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DMatrix::zeros(n1 + n2, m);
        b.view_mut((0, 0), (n1, m)).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, m))
            .copy_from(&(&other.b * &self.d));
        let mut c = DMatrix::zeros(p, n1 + n2);
        c.view_mut((0, 0), (p, n1)).copy_from(&(&other.d * &self.c));
        c.view_mut((0, n1), (p, n2)).copy_from(&other.c);
        let d = &other.d * &self.d;
        Ok(StateSpace { a, b, c, d })
    }

    /// Parallel connection with the outputs added: `y = (G_self(s) + G_other(s)) u`, i.e.
    /// `A = diag(A1, A2)`, `B = [B1; B2]`, `C = [C1, C2]`, `D = D1 + D2`.
    pub fn parallel(&self, other: &StateSpace) -> Result<StateSpace, StateSpaceError> {
        self.check()?;
        other.check()?;
        if self.n_inputs() != other.n_inputs() || self.n_outputs() != other.n_outputs() {
            return Err(StateSpaceError::Dimension(format!(
                "parallel: {}×{} and {}×{} systems",
                self.n_outputs(),
                self.n_inputs(),
                other.n_outputs(),
                other.n_inputs()
            )));
        }
        let (n1, n2) = (self.n_states(), other.n_states());
        let (p, m) = (self.n_outputs(), self.n_inputs());
        let mut a = DMatrix::zeros(n1 + n2, n1 + n2);
        a.view_mut((0, 0), (n1, n1)).copy_from(&self.a);
        a.view_mut((n1, n1), (n2, n2)).copy_from(&other.a);
        let mut b = DMatrix::zeros(n1 + n2, m);
        b.view_mut((0, 0), (n1, m)).copy_from(&self.b);
        b.view_mut((n1, 0), (n2, m)).copy_from(&other.b);
        let mut c = DMatrix::zeros(p, n1 + n2);
        c.view_mut((0, 0), (p, n1)).copy_from(&self.c);
        c.view_mut((0, n1), (p, n2)).copy_from(&other.c);
        Ok(StateSpace {
            a,
            b,
            c,
            d: &self.d + &other.d,
        })
    }

    /// The output scaled by `k`: `k G(s)` (`C → k C`, `D → k D`).
    pub fn scaled(&self, k: f64) -> StateSpace {
        StateSpace {
            a: self.a.clone(),
            b: self.b.clone(),
            c: &self.c * k,
            d: &self.d * k,
        }
    }

    /// Frequency response `G(jω) = C (jωI − A)⁻¹ B + D`, p×m. Entries are NaN when jω is a
    /// pole (jωI − A singular) or the matrices do not fit together.
    pub fn freq_response(&self, w: f64) -> DMatrix<Complex<f64>> {
        let (p, m) = (self.c.nrows(), self.b.ncols());
        let nan = || DMatrix::from_element(p, m, Complex::new(f64::NAN, f64::NAN));
        if self.check().is_err() {
            return nan();
        }
        let n = self.n_states();
        let mut jw_a =
            DMatrix::<Complex<f64>>::from_fn(n, n, |i, j| Complex::new(-self.a[(i, j)], 0.0));
        for i in 0..n {
            jw_a[(i, i)] += Complex::new(0.0, w);
        }
        let bc = self.b.map(|v| Complex::new(v, 0.0));
        let x = if n == 0 {
            DMatrix::zeros(0, m)
        } else {
            match jw_a.lu().solve(&bc) {
                Some(x) => x,
                None => return nan(),
            }
        };
        let cc = self.c.map(|v| Complex::new(v, 0.0));
        cc * x + self.d.map(|v| Complex::new(v, 0.0))
    }

    /// The zero-order-hold discretisation over `dt`: `x[k+1] = A_d x[k] + B_d u[k]`,
    /// `y[k] = C x[k] + D u[k]`, with `(A_d, B_d)` = [`zoh`]`(A, B, dt)` and the same C, D.
    pub fn zoh(&self, dt: f64) -> StateSpace {
        let (a, b) = zoh(&self.a, &self.b, dt);
        StateSpace {
            a,
            b,
            c: self.c.clone(),
            d: self.d.clone(),
        }
    }

    /// `k` independent copies of a SISO system acting channel by channel: `G(s) I_k`
    /// (block-diagonal A, B, C; `D I_k`).
    pub fn diagonal_bank(&self, k: usize) -> Result<StateSpace, StateSpaceError> {
        self.check()?;
        if self.n_inputs() != 1 || self.n_outputs() != 1 {
            return Err(StateSpaceError::Dimension(
                "diagonal_bank needs a SISO system".into(),
            ));
        }
        let n = self.n_states();
        let mut a = DMatrix::zeros(n * k, n * k);
        let mut b = DMatrix::zeros(n * k, k);
        let mut c = DMatrix::zeros(k, n * k);
        for i in 0..k {
            a.view_mut((i * n, i * n), (n, n)).copy_from(&self.a);
            b.view_mut((i * n, i), (n, 1)).copy_from(&self.b);
            c.view_mut((i, i * n), (1, n)).copy_from(&self.c);
        }
        Ok(StateSpace {
            a,
            b,
            c,
            d: DMatrix::identity(k, k) * self.d[(0, 0)],
        })
    }

    /// Eigenvalues of A (the poles of every realised mode).
    pub fn poles(&self) -> Vec<Complex<f64>> {
        eigenvalues(&self.a)
    }

    /// Internal stability: every eigenvalue of A has `Re λ < −1e−9 · max(1, max|λ|)`. A
    /// system without states is stable; inconsistent or non-finite matrices are not.
    pub fn is_stable(&self) -> bool {
        self.check().is_ok() && self.stability_margins().is_ok()
    }

    /// `(max|λ|, min(−Re λ))` of A, or `Unstable` when some `Re λ ≥ −1e−9 · max(1, max|λ|)`.
    pub(super) fn stability_margins(&self) -> Result<(f64, f64), StateSpaceError> {
        if self.n_states() == 0 {
            return Ok((0.0, f64::INFINITY));
        }
        let eig = self.poles();
        if eig.len() != self.n_states()
            || eig.iter().any(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(StateSpaceError::Unstable(
                "the eigenvalues of A are not finite".into(),
            ));
        }
        let rho = eig.iter().fold(0.0f64, |m, z| m.max(z.norm()));
        let alpha = eig.iter().fold(f64::INFINITY, |m, z| m.min(-z.re));
        if alpha <= 1e-9 * rho.max(1.0) {
            let worst = eig
                .iter()
                .fold(eig[0], |w, z| if z.re > w.re { *z } else { w });
            return Err(StateSpaceError::Unstable(format!(
                "pole at {:.6}{:+.6}j",
                worst.re, worst.im
            )));
        }
        Ok((rho, alpha))
    }
}

/// Zero-order-hold discretisation of (A, B) over `dt`, via the block exponential
/// exp([[A, B], [0, 0]] dt) = [[A_d, B_d], [0, I]].
pub fn zoh(a: &DMatrix<f64>, b: &DMatrix<f64>, dt: f64) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let k = b.ncols();
    let mut m = DMatrix::zeros(n + k, n + k);
    m.view_mut((0, 0), (n, n)).copy_from(&(a * dt));
    m.view_mut((0, n), (n, k)).copy_from(&(b * dt));
    let e = m.exp();
    (
        e.view((0, 0), (n, n)).into_owned(),
        e.view((0, n), (n, k)).into_owned(),
    )
}

#[cfg(test)]
mod tests {
    use super::*;

    fn first_order(k: f64, a: f64) -> StateSpace {
        StateSpace::new(
            DMatrix::from_element(1, 1, -a),
            DMatrix::from_element(1, 1, k),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap()
    }

    #[test]
    fn series_parallel_and_scaling_compose_transfer_functions() {
        let g = first_order(3.0, 2.0);
        let h = first_order(1.0, 5.0);
        let s = g.series(&h).unwrap();
        let p = g.parallel(&h.scaled(-2.0)).unwrap();
        for w in [0.0, 0.5, 3.0] {
            let jw = Complex::new(0.0, w);
            let gg = Complex::new(3.0, 0.0) / (jw + 2.0);
            let hh = Complex::new(1.0, 0.0) / (jw + 5.0);
            // measured ≤ 5.6e-17 (series), 0 (parallel)
            assert!((s.freq_response(w)[(0, 0)] - gg * hh).norm() < 2.5e-16);
            assert!((p.freq_response(w)[(0, 0)] - (gg - hh * 2.0)).norm() <= 4.0 * f64::EPSILON);
        }
        assert!(g.series(&h.diagonal_bank(2).unwrap()).is_err());
    }

    #[test]
    fn frequency_response_is_nan_at_a_pole_and_d_without_states() {
        // An integrator 1/s: finite off the pole, NaN at ω = 0.
        let integrator = StateSpace::new(
            DMatrix::zeros(1, 1),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 0.5),
        )
        .unwrap();
        let g = integrator.freq_response(2.0)[(0, 0)];
        assert!((g - Complex::new(0.5, -0.5)).norm() < 1e-15);
        assert!(integrator
            .freq_response(0.0)
            .iter()
            .all(|z| z.re.is_nan() && z.im.is_nan()));
        // A static gain is its D at every frequency.
        let d = DMatrix::from_row_slice(1, 2, &[-1.5, 0.5]);
        let g = StateSpace::gain(d.clone()).freq_response(3.0);
        assert_eq!(g, d.map(|v| Complex::new(v, 0.0)));
        // Inconsistent matrices: NaN.
        let bad = StateSpace {
            a: DMatrix::zeros(2, 2),
            b: DMatrix::zeros(1, 1),
            c: DMatrix::zeros(1, 2),
            d: DMatrix::zeros(1, 1),
        };
        assert!(bad.check().is_err() && bad.freq_response(1.0)[(0, 0)].re.is_nan());
    }

    #[test]
    fn zoh_of_an_integrator_and_of_a_system() {
        let (ad, bd) = zoh(
            &DMatrix::from_element(1, 1, 0.0),
            &DMatrix::from_element(1, 1, 2.0),
            0.1,
        );
        assert!((ad[(0, 0)] - 1.0).abs() < 1e-15 && (bd[(0, 0)] - 0.2).abs() < 1e-15);
        // First order k/(s + a): A_d = e^{−a dt}, B_d = k (1 − e^{−a dt})/a; C, D kept.
        let (k, a, dt) = (3.0, 2.0, 0.05);
        let g = first_order(k, a).zoh(dt);
        assert!((g.a[(0, 0)] - (-a * dt).exp()).abs() < 1e-15);
        assert!((g.b[(0, 0)] - k * (1.0 - (-a * dt).exp()) / a).abs() < 1e-15);
        assert_eq!((g.c[(0, 0)], g.d[(0, 0)]), (1.0, 0.0));
    }
}
