//! The L1 norm (induced ∞→∞, peak-to-peak gain) of a stable [`StateSpace`] system,
//! `‖G‖_L1 = max_i Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)` (Dahleh & Diaz-Bobillo, *Control of
//! Uncertain Systems: A Linear Programming Approach*, 1995; Hovakimyan & Cao, *L1 Adaptive
//! Control Theory*, SIAM, 2010).
//!
//! The impulse response is propagated exactly (`e^{Ah}` once, then products), interpolated on
//! each step by the cubic Hermite polynomial through its values and exact derivatives, and
//! `|·|` of that cubic is integrated exactly: the step is cut at the cubic's critical points
//! and roots. The rule is O(h⁴) and keeps its order across the sign changes of the response.

use nalgebra::DMatrix;

use super::{StateSpace, StateSpaceError};

/// Step of the impulse-response quadrature, as a fraction of `1/max|λ(A)|`.
const STEP_FRACTION: f64 = 0.05;
/// The quadrature stops once `‖e^{At}‖_F < DECAY_TOL · max_t ‖e^{At}‖_F`.
const DECAY_TOL: f64 = 1e-12;
/// Hard cap on the duration: `CAP_TIME_CONSTANTS / min(−Re λ(A))`.
const CAP_TIME_CONSTANTS: f64 = 60.0;
/// Hard cap on the number of quadrature steps (the step grows beyond it).
const MAX_STEPS: usize = 4_000_000;
/// Steps between two checks of the decay of `e^{At}`.
const CHECK_EVERY: usize = 64;

impl StateSpace {
    /// L1 norm (induced ∞→∞ norm) `‖G‖_L1 = max_i Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)`.
    ///
    /// The impulse response is sampled on a fixed step `h = 0.05 / max|λ(A)|` with the exact
    /// propagator `e^{Ah}`; on each step `C_i e^{At} B_j` is interpolated by the cubic Hermite
    /// polynomial through its values and exact derivatives (`C_i A e^{At} B_j`), and `|·|`
    /// of that cubic is integrated exactly (zero crossings located inside the step), an
    /// O(h⁴) rule that keeps its order across sign changes. Integration stops when
    /// `‖e^{At}‖_F < 1e−12 · max_t ‖e^{At}‖_F`, or at `t = 60 / min(−Re λ(A))`; beyond
    /// 4·10⁶ steps the step is lengthened. `Err(Unstable)` when A is not Hurwitz.
    pub fn l1_norm(&self) -> Result<f64, StateSpaceError> {
        Ok(self
            .l1_norms_per_output()?
            .into_iter()
            .fold(0.0f64, f64::max))
    }

    /// L1 norm of output `i` alone: `Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)` (see
    /// [`StateSpace::l1_norm`]).
    pub fn l1_norm_output(&self, i: usize) -> Result<f64, StateSpaceError> {
        self.check()?;
        if i >= self.n_outputs() {
            return Err(StateSpaceError::Dimension(format!(
                "output {i} of a system with {} outputs",
                self.n_outputs()
            )));
        }
        let row = self.abs_impulse_integrals(&[i])?;
        Ok((0..self.n_inputs())
            .map(|j| row[(0, j)] + self.d[(i, j)].abs())
            .sum())
    }

    /// The L1 norm of every output row: `Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)`, i = 1…p.
    pub fn l1_norms_per_output(&self) -> Result<Vec<f64>, StateSpaceError> {
        self.check()?;
        let rows: Vec<usize> = (0..self.n_outputs()).collect();
        let ints = self.abs_impulse_integrals(&rows)?;
        Ok(rows
            .iter()
            .enumerate()
            .map(|(k, &i)| {
                (0..self.n_inputs())
                    .map(|j| ints[(k, j)] + self.d[(i, j)].abs())
                    .sum()
            })
            .collect())
    }

    /// `∫₀^∞ |C_i e^{At} B_j| dt` for the selected rows i (matrix rows × inputs).
    fn abs_impulse_integrals(&self, rows: &[usize]) -> Result<DMatrix<f64>, StateSpaceError> {
        let n = self.n_states();
        let m = self.n_inputs();
        let p = rows.len();
        let mut acc = DMatrix::<f64>::zeros(p, m);
        let (rho, alpha) = self.stability_margins()?;
        if n == 0 || m == 0 || p == 0 {
            return Ok(acc);
        }
        let t_cap = CAP_TIME_CONSTANTS / alpha;
        let mut h = STEP_FRACTION / rho;
        if t_cap / h > MAX_STEPS as f64 {
            h = t_cap / MAX_STEPS as f64;
        }
        let n_max = (t_cap / h).ceil() as usize;
        let csel = DMatrix::from_fn(p, n, |k, j| self.c[(rows[k], j)]);
        let ca = &csel * &self.a;
        let e = (&self.a * h).exp();
        let mut e_check = DMatrix::<f64>::identity(n, n);
        for _ in 0..CHECK_EVERY {
            e_check = &e * e_check;
        }
        // X_k = e^{A t_k} B, Φ at checkpoints only.
        let mut x = self.b.clone();
        let mut x_next = DMatrix::<f64>::zeros(n, m);
        let mut phi = DMatrix::<f64>::identity(n, n);
        let mut peak = phi.norm().max(1.0);
        let mut y0 = &csel * &x;
        let mut dy0 = &ca * &x;
        let mut y1 = DMatrix::<f64>::zeros(p, m);
        let mut dy1 = DMatrix::<f64>::zeros(p, m);
        for k in 1..=n_max {
            e.mul_to(&x, &mut x_next);
            std::mem::swap(&mut x, &mut x_next);
            csel.mul_to(&x, &mut y1);
            ca.mul_to(&x, &mut dy1);
            for i in 0..p {
                for j in 0..m {
                    acc[(i, j)] += h * hermite_abs_integral(
                        y0[(i, j)],
                        y1[(i, j)],
                        h * dy0[(i, j)],
                        h * dy1[(i, j)],
                    );
                }
            }
            std::mem::swap(&mut y0, &mut y1);
            std::mem::swap(&mut dy0, &mut dy1);
            if k % CHECK_EVERY == 0 {
                phi = &e_check * phi;
                let nrm = phi.norm();
                if !nrm.is_finite() {
                    return Err(StateSpaceError::Unstable(
                        "the impulse response did not stay finite".into(),
                    ));
                }
                if nrm < DECAY_TOL * peak {
                    break;
                }
                peak = peak.max(nrm);
            }
        }
        Ok(acc)
    }
}

/// `∫₀¹ |q(x)| dx` for the cubic Hermite interpolant `q` with `q(0) = y0`, `q(1) = y1`,
/// `q'(0) = d0`, `q'(1) = d1`: `q(x) = y0 + d0 x + c2 x² + c3 x³` with
/// `c2 = 3(y1 − y0) − 2 d0 − d1`, `c3 = 2(y0 − y1) + d0 + d1`. The interval is cut at the
/// critical points and the roots of q, and `|Q(b) − Q(a)|` (Q the antiderivative) summed.
fn hermite_abs_integral(y0: f64, y1: f64, d0: f64, d1: f64) -> f64 {
    let c1 = d0;
    let c2 = 3.0 * (y1 - y0) - 2.0 * d0 - d1;
    let c3 = 2.0 * (y0 - y1) + d0 + d1;
    let q = |x: f64| y0 + x * (c1 + x * (c2 + x * c3));
    let big_q = |x: f64| x * (y0 + x * (c1 / 2.0 + x * (c2 / 3.0 + x * c3 / 4.0)));
    // Fast path: no sign change possible if the cubic is monotone-free of roots. A cheap
    // sufficient test: all of y0, y1 and the Bernstein control values have one sign.
    let b1 = y0 + d0 / 3.0;
    let b2 = y1 - d1 / 3.0;
    if (y0 > 0.0 && y1 > 0.0 && b1 > 0.0 && b2 > 0.0)
        || (y0 < 0.0 && y1 < 0.0 && b1 < 0.0 && b2 < 0.0)
    {
        return (big_q(1.0)).abs();
    }
    // Critical points in (0, 1): c1 + 2 c2 x + 3 c3 x² = 0.
    let mut pts: Vec<f64> = vec![0.0, 1.0];
    let (qa, qb, qc) = (3.0 * c3, 2.0 * c2, c1);
    let scale = qa.abs().max(qb.abs()).max(qc.abs());
    if scale > 0.0 {
        if qa.abs() <= 1e-12 * scale {
            if qb != 0.0 {
                pts.push(-qc / qb);
            }
        } else {
            let disc = qb * qb - 4.0 * qa * qc;
            if disc >= 0.0 {
                let sq = disc.sqrt();
                let t = -0.5 * (qb + qb.signum() * sq);
                if t != 0.0 {
                    pts.push(qc / t);
                    pts.push(t / qa);
                } else {
                    pts.push(0.0);
                }
            }
        }
    }
    let mut pts: Vec<f64> = pts
        .into_iter()
        .filter(|x| x.is_finite() && *x >= 0.0 && *x <= 1.0)
        .collect();
    pts.sort_by(f64::total_cmp);
    // Roots on each monotone piece.
    let mut cuts: Vec<f64> = Vec::with_capacity(8);
    for w in pts.windows(2) {
        let (mut a, mut b) = (w[0], w[1]);
        cuts.push(a);
        let (mut fa, fb) = (q(a), q(b));
        if fa * fb < 0.0 {
            for _ in 0..100 {
                let mid = 0.5 * (a + b);
                if mid <= a || mid >= b {
                    break;
                }
                let fm = q(mid);
                if (fm < 0.0) == (fa < 0.0) {
                    a = mid;
                    fa = fm;
                } else {
                    b = mid;
                }
            }
            cuts.push(0.5 * (a + b));
        }
    }
    cuts.push(1.0);
    cuts.windows(2)
        .map(|w| (big_q(w[1]) - big_q(w[0])).abs())
        .sum()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn hermite_abs_integral_of_exact_cubics() {
        // q(x) = x − 0.5 on [0, 1]: ∫|q| = 1/4.
        let v = hermite_abs_integral(-0.5, 0.5, 1.0, 1.0);
        assert!((v - 0.25).abs() <= 4.0 * f64::EPSILON, "{v}"); // measured 0
                                                                // q(x) = (x − 0.2)(x − 0.7) = x² − 0.9x + 0.14: ∫|q| by hand.
        let q = |x: f64| x * x - 0.9 * x + 0.14;
        let big = |x: f64| x * x * x / 3.0 - 0.45 * x * x + 0.14 * x;
        let want =
            (big(0.2) - big(0.0)).abs() + (big(0.7) - big(0.2)).abs() + (big(1.0) - big(0.7)).abs();
        let v = hermite_abs_integral(q(0.0), q(1.0), -0.9, 2.0 - 0.9);
        assert!((v - want).abs() < 1.5e-16, "{v} vs {want}"); // measured 2.8e-17
                                                              // A positive constant.
                                                              // measured 0
        assert!((hermite_abs_integral(2.0, 2.0, 0.0, 0.0) - 2.0).abs() <= 4.0 * f64::EPSILON);
    }

    #[test]
    fn l1_norm_of_a_first_order_system_and_of_a_gain() {
        // ‖k/(s + a)‖_L1 = |k|/a (a positive impulse response); D adds |D|.
        let g = StateSpace::new(
            DMatrix::from_element(1, 1, -2.0),
            DMatrix::from_element(1, 1, 3.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, -0.5),
        )
        .unwrap();
        assert!((g.l1_norm().unwrap() - 2.0).abs() < 5e-8); // measured −1.3e-8
        assert_eq!(
            StateSpace::gain(DMatrix::from_row_slice(1, 2, &[-1.5, 0.5]))
                .l1_norm()
                .unwrap(),
            2.0
        );
        let unstable = StateSpace::new(
            DMatrix::from_element(1, 1, 0.1),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::from_element(1, 1, 1.0),
            DMatrix::zeros(1, 1),
        )
        .unwrap();
        assert!(matches!(
            unstable.l1_norm(),
            Err(StateSpaceError::Unstable(_))
        ));
    }
}
