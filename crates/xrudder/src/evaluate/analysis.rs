//! Frequency-domain and L1-norm analysis (paper section 3.4, Fig. 5; math.md 4).
//!
//! Every map of the analysis is one [`StateSpace`] system (A, B, C, D), so its frequency
//! response `C (jωI − A)⁻¹ B + D` and its impulse response `C e^{At} B + D δ(t)` (hence its
//! L1 norm) come from the same object. Per plane, with `H_xm = (sI − A_m)⁻¹ B_m`,
//! `H_xum = (sI − A_m)⁻¹ B_um`, `H_m = c H_xm`, `H_um = c H_xum` and C(s) the L1 filter
//! (`ω/(s + ω)` or `ω²/(s² + 2ζωs + ω²)`):
//!
//! - `G1 = H_xm (1 − C)`: matched disturbance σ1 → state (the book's `G_m`);
//! - `G2 = H_xum (1 − C)`: the paper's unmatched map, right only at the output;
//! - `Gd = H_xm C K_g`: reference → state;
//! - `G_um = (I − H_xm C H_m⁻¹ c) H_xum = H_xum − H_xm C H_m⁻¹ H_um`: the book's
//!   state-level unmatched map, defined only for a minimum-phase `H_m`; at the output
//!   `c G_um = (1 − C) H_um = c G2`;
//! - `H_m (1 − C) = c G1`: the output-level matched map.
//!
//! The sufficient stability condition for linearly bounded uncertainty (Lipschitz constants
//! L1 on σ1, L2 on σ2) is `‖G_m‖_L1 L1 + ‖G_um‖_L1 L2 < 1`.

use nalgebra::{Complex, DMatrix};
use serde::Serialize;

use crate::design::l1::{FilterVariant, L1Config, L1PlaneDesign};
use crate::linalg::eigenvalues;
use crate::linalg::poly;

/// Why an analysis could not be done.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum AnalysisError {
    /// The system has a pole with Re λ ≥ 0, so its L1 norm is infinite.
    #[error("unstable system: {0}")]
    Unstable(String),
    /// The matrices of a system do not fit together.
    #[error("inconsistent dimensions: {0}")]
    Dimension(String),
    /// The L1 filter configuration is out of range.
    #[error("filter configuration: {0}")]
    Config(String),
    /// A transfer function that must be proper is not.
    #[error("improper transfer function: {0}")]
    Improper(String),
}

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
    /// A system from its four matrices, checked: `A` n×n, `B` n×m, `C` p×n, `D` p×m.
    pub fn new(
        a: DMatrix<f64>,
        b: DMatrix<f64>,
        c: DMatrix<f64>,
        d: DMatrix<f64>,
    ) -> Result<StateSpace, AnalysisError> {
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
    pub fn check(&self) -> Result<(), AnalysisError> {
        let n = self.a.nrows();
        let (m, p) = (self.b.ncols(), self.c.nrows());
        if self.a.ncols() != n
            || self.b.nrows() != n
            || self.c.ncols() != n
            || self.d.shape() != (p, m)
        {
            return Err(AnalysisError::Dimension(format!(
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
    pub fn series(&self, other: &StateSpace) -> Result<StateSpace, AnalysisError> {
        self.check()?;
        other.check()?;
        if other.n_inputs() != self.n_outputs() {
            return Err(AnalysisError::Dimension(format!(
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
    pub fn parallel(&self, other: &StateSpace) -> Result<StateSpace, AnalysisError> {
        self.check()?;
        other.check()?;
        if self.n_inputs() != other.n_inputs() || self.n_outputs() != other.n_outputs() {
            return Err(AnalysisError::Dimension(format!(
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

    /// The single output `i`: `e_iᵀ G(s)` (rows i of C and D), or `None` out of range.
    pub fn output(&self, i: usize) -> Option<StateSpace> {
        if i >= self.n_outputs() || self.d.nrows() != self.n_outputs() {
            return None;
        }
        Some(StateSpace {
            a: self.a.clone(),
            b: self.b.clone(),
            c: self.c.rows(i, 1).into_owned(),
            d: self.d.rows(i, 1).into_owned(),
        })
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
    fn stability_margins(&self) -> Result<(f64, f64), AnalysisError> {
        if self.n_states() == 0 {
            return Ok((0.0, f64::INFINITY));
        }
        let eig = self.poles();
        if eig.len() != self.n_states()
            || eig.iter().any(|z| !(z.re.is_finite() && z.im.is_finite()))
        {
            return Err(AnalysisError::Unstable(
                "the eigenvalues of A are not finite".into(),
            ));
        }
        let rho = eig.iter().fold(0.0f64, |m, z| m.max(z.norm()));
        let alpha = eig.iter().fold(f64::INFINITY, |m, z| m.min(-z.re));
        if alpha <= 1e-9 * rho.max(1.0) {
            let worst = eig
                .iter()
                .fold(eig[0], |w, z| if z.re > w.re { *z } else { w });
            return Err(AnalysisError::Unstable(format!(
                "pole at {:.6}{:+.6}j",
                worst.re, worst.im
            )));
        }
        Ok((rho, alpha))
    }

    /// L1 norm (induced ∞→∞ norm) `‖G‖_L1 = max_i Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)`.
    ///
    /// The impulse response is sampled on a fixed step `h = 0.05 / max|λ(A)|` with the exact
    /// propagator `e^{Ah}`; on each step `C_i e^{At} B_j` is interpolated by the cubic Hermite
    /// polynomial through its values and exact derivatives (`C_i A e^{At} B_j`), and `|·|`
    /// of that cubic is integrated exactly (zero crossings located inside the step), an
    /// O(h⁴) rule that keeps its order across sign changes. Integration stops when
    /// `‖e^{At}‖_F < 1e−12 · max_t ‖e^{At}‖_F`, or at `t = 60 / min(−Re λ(A))`; beyond
    /// 4·10⁶ steps the step is lengthened. `Err(Unstable)` when A is not Hurwitz.
    pub fn l1_norm(&self) -> Result<f64, AnalysisError> {
        Ok(self
            .l1_norms_per_output()?
            .into_iter()
            .fold(0.0f64, f64::max))
    }

    /// L1 norm of output `i` alone: `Σ_j (|D_ij| + ∫₀^∞ |C_i e^{At} B_j| dt)` (see
    /// [`StateSpace::l1_norm`]).
    pub fn l1_norm_output(&self, i: usize) -> Result<f64, AnalysisError> {
        self.check()?;
        if i >= self.n_outputs() {
            return Err(AnalysisError::Dimension(format!(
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
    pub fn l1_norms_per_output(&self) -> Result<Vec<f64>, AnalysisError> {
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
    fn abs_impulse_integrals(&self, rows: &[usize]) -> Result<DMatrix<f64>, AnalysisError> {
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
                    return Err(AnalysisError::Unstable(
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

/// A Bode table of one input–output pair: `|G_ij(jω)|` in dB and the unwrapped phase.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Bode {
    /// Frequencies ω, rad/s.
    pub w: Vec<f64>,
    /// `20 log10 |G_ij(jω)|`, dB.
    pub magnitude_db: Vec<f64>,
    /// `arg G_ij(jω)`, degrees, unwrapped along ω (the first value in (−180°, 180°]).
    pub phase_deg: Vec<f64>,
}

/// The Bode table of output `output`, input `input` of `sys` at the frequencies `w`:
/// `20 log10 |G_ij(jω)|` and `arg G_ij(jω)` unwrapped (jumps of more than 180° between
/// neighbouring frequencies are taken as 360° wraps). Indices out of range give NaN.
pub fn bode(sys: &StateSpace, output: usize, input: usize, w: &[f64]) -> Bode {
    let mut magnitude_db = Vec::with_capacity(w.len());
    let mut phase_deg = Vec::with_capacity(w.len());
    let mut prev: Option<f64> = None;
    for &wk in w {
        let g = sys.freq_response(wk);
        let z = if output < g.nrows() && input < g.ncols() {
            g[(output, input)]
        } else {
            Complex::new(f64::NAN, f64::NAN)
        };
        magnitude_db.push(20.0 * z.norm().log10());
        let mut ph = z.arg().to_degrees();
        if let Some(p) = prev {
            if ph.is_finite() && p.is_finite() {
                ph += 360.0 * ((p - ph) / 360.0).round();
            }
        }
        if ph.is_finite() {
            prev = Some(ph);
        }
        phase_deg.push(ph);
    }
    Bode {
        w: w.to_vec(),
        magnitude_db,
        phase_deg,
    }
}

/// `n` frequencies evenly spaced in log10 from `lo` to `hi` inclusive:
/// `ω_k = 10^(log10 lo + k (log10 hi − log10 lo)/(n − 1))`. Empty when `lo` or `hi` is not
/// positive and finite; `[lo]` for n = 1.
pub fn logspace(lo: f64, hi: f64, n: usize) -> Vec<f64> {
    if !(lo > 0.0 && hi > 0.0 && lo.is_finite() && hi.is_finite()) {
        return Vec::new();
    }
    if n == 1 {
        return vec![lo];
    }
    let (a, b) = (lo.log10(), hi.log10());
    (0..n)
        .map(|k| {
            if k + 1 == n {
                hi
            } else {
                10f64.powf(a + (b - a) * k as f64 / (n - 1) as f64)
            }
        })
        .collect()
}

fn check_filter(cfg: &L1Config) -> Result<(), AnalysisError> {
    let w = cfg.bandwidth_radps;
    if !(w > 0.0 && w.is_finite()) {
        return Err(AnalysisError::Config(format!(
            "bandwidth must be positive, got {w}"
        )));
    }
    match cfg.filter_order {
        1 => Ok(()),
        2 if cfg.filter_damping > 0.0 && cfg.filter_damping.is_finite() => Ok(()),
        2 => Err(AnalysisError::Config(format!(
            "damping must be positive, got {}",
            cfg.filter_damping
        ))),
        o => Err(AnalysisError::Config(format!(
            "filter order must be 1 or 2, got {o}"
        ))),
    }
}

/// The L1 filter `C(s)` as a SISO system: first order `ω/(s + ω)` (A = −ω, B = ω, C = 1,
/// D = 0) or second order `ω²/(s² + 2ζωs + ω²)` (controllable form A = [[0, 1], [−ω², −2ζω]],
/// B = [0; 1], C = [ω², 0], D = 0).
pub fn filter_ss(cfg: &L1Config) -> Result<StateSpace, AnalysisError> {
    filter_pair(cfg, false)
}

/// `1 − C(s)`: first order `s/(s + ω)` (C = −1, D = 1 on the realisation of
/// [`filter_ss`]), second order `(s² + 2ζωs)/(s² + 2ζωs + ω²)` (C = [−ω², 0], D = 1).
pub fn one_minus_filter_ss(cfg: &L1Config) -> Result<StateSpace, AnalysisError> {
    filter_pair(cfg, true)
}

fn filter_pair(cfg: &L1Config, complement: bool) -> Result<StateSpace, AnalysisError> {
    check_filter(cfg)?;
    let w = cfg.bandwidth_radps;
    let sign = if complement { -1.0 } else { 1.0 };
    let d = DMatrix::from_element(1, 1, if complement { 1.0 } else { 0.0 });
    if cfg.filter_order == 1 {
        Ok(StateSpace {
            a: DMatrix::from_element(1, 1, -w),
            b: DMatrix::from_element(1, 1, w),
            c: DMatrix::from_element(1, 1, sign),
            d,
        })
    } else {
        let z = cfg.filter_damping;
        Ok(StateSpace {
            a: DMatrix::from_row_slice(2, 2, &[0.0, 1.0, -w * w, -2.0 * z * w]),
            b: DMatrix::from_row_slice(2, 1, &[0.0, 1.0]),
            c: DMatrix::from_row_slice(1, 2, &[sign * w * w, 0.0]),
            d,
        })
    }
}

/// `k` independent copies of a SISO system acting channel by channel: `G(s) I_k`
/// (block-diagonal A, B, C; `D I_k`).
pub fn diagonal_bank(siso: &StateSpace, k: usize) -> Result<StateSpace, AnalysisError> {
    siso.check()?;
    if siso.n_inputs() != 1 || siso.n_outputs() != 1 {
        return Err(AnalysisError::Dimension(
            "diagonal_bank needs a SISO system".into(),
        ));
    }
    let n = siso.n_states();
    let mut a = DMatrix::zeros(n * k, n * k);
    let mut b = DMatrix::zeros(n * k, k);
    let mut c = DMatrix::zeros(k, n * k);
    for i in 0..k {
        a.view_mut((i * n, i * n), (n, n)).copy_from(&siso.a);
        b.view_mut((i * n, i), (n, 1)).copy_from(&siso.b);
        c.view_mut((i, i * n), (1, n)).copy_from(&siso.c);
    }
    Ok(StateSpace {
        a,
        b,
        c,
        d: DMatrix::identity(k, k) * siso.d[(0, 0)],
    })
}

/// `20 log10 |1 − C(jω)|`, the attenuation of a matched disturbance relative to the LQR
/// (math.md 4): first order `ω/√(ω² + ω_c²)`, second order
/// `|−ω² + 2jζω_cω| / |ω_c² − ω² + 2jζω_cω|`. NaN for an invalid configuration.
pub fn attenuation_db(cfg: &L1Config, w: f64) -> f64 {
    if check_filter(cfg).is_err() {
        return f64::NAN;
    }
    let wc = cfg.bandwidth_radps;
    let s = Complex::new(0.0, w);
    let one_minus_c = if cfg.filter_order == 1 {
        s / (s + wc)
    } else {
        let z = cfg.filter_damping;
        let num = s * s + s * (2.0 * z * wc);
        num / (num + wc * wc)
    };
    20.0 * one_minus_c.norm().log10()
}

/// The transfer functions of one plane's L1 design (math.md 4), all as state space.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlaneMaps {
    /// `H_xm = (sI − A_m)⁻¹ B_m` (n states out, 1 in).
    pub h_xm: StateSpace,
    /// `H_xum = (sI − A_m)⁻¹ B_um` (n out, n − 1 in).
    pub h_xum: StateSpace,
    /// `G1 = H_xm (1 − C)`: matched σ1 → state (the book's `G_m`).
    pub g1: StateSpace,
    /// `G2 = H_xum (1 − C)`: the paper's unmatched σ2 → state.
    pub g2: StateSpace,
    /// `Gd = H_xm C K_g`: reference → state.
    pub gd: StateSpace,
    /// The book's `G_um = H_xum − H_xm C H_m⁻¹ H_um`; `None` when H_m is
    /// non-minimum-phase (H_m⁻¹ unstable) or `C H_m⁻¹ H_um` is improper.
    pub g_um: Option<StateSpace>,
    /// The unmatched map of the filter the design actually realises,
    /// `H_xum − H_xm C F̃` with `F̃ = H_m⁻¹ H_um` (dynamic), `H_m(0)⁻¹ H_um(0)` (static) or
    /// `H̃_m⁻¹ H_um` with mirrored zeros (mirrored).
    pub g_um_implemented: StateSpace,
    /// Why `g_um` is or is not available, and what `g_um_implemented` is.
    pub g_um_note: String,
}

/// `(sI − A)⁻¹ B` with all states as outputs: `(A, B, I, 0)`.
fn state_map(a: &DMatrix<f64>, b: &DMatrix<f64>) -> Result<StateSpace, AnalysisError> {
    let n = a.nrows();
    StateSpace::new(
        a.clone(),
        b.clone(),
        DMatrix::identity(n, n),
        DMatrix::zeros(n, b.ncols()),
    )
}

/// The polynomial pair (num, den) of C(s) in ascending powers.
fn filter_poly(cfg: &L1Config) -> (Vec<f64>, Vec<f64>) {
    let w = cfg.bandwidth_radps;
    if cfg.filter_order == 1 {
        (vec![w], vec![w, 1.0])
    } else {
        (vec![w * w], vec![w * w, 2.0 * cfg.filter_damping * w, 1.0])
    }
}

/// `C(s) N_j(s)/den_m(s)`, j = 1…n−1, as one 1×(n−1) system.
fn filter_over(
    cfg: &L1Config,
    n_j: &[Vec<f64>],
    den_m: &[f64],
) -> Result<StateSpace, AnalysisError> {
    let (c_num, c_den) = filter_poly(cfg);
    let den = poly::mul(&c_den, den_m);
    let nums: Vec<Vec<f64>> = n_j.iter().map(|nj| poly::mul(&c_num, nj)).collect();
    let (a, b, c, d) = poly::observable_realisation(&nums, &den).ok_or_else(|| {
        AnalysisError::Improper("C(s) H_m⁻¹ H_um (raise the filter order)".into())
    })?;
    StateSpace::new(a, b, c, d)
}

/// Build every map of math.md 4 for one plane's L1 design.
pub fn plane_maps(d: &L1PlaneDesign) -> Result<PlaneMaps, AnalysisError> {
    let n = d.a_m.nrows();
    if d.output >= n || d.b_m.shape() != (n, 1) || d.b_um.nrows() != n {
        return Err(AnalysisError::Dimension(format!(
            "design with A_m {:?}, B_m {:?}, B_um {:?}, output {}",
            d.a_m.shape(),
            d.b_m.shape(),
            d.b_um.shape(),
            d.output
        )));
    }
    let k = d.b_um.ncols();
    let h_xm = state_map(&d.a_m, &d.b_m)?;
    let h_xum = state_map(&d.a_m, &d.b_um)?;
    let omc = one_minus_filter_ss(&d.config)?;
    let cf = filter_ss(&d.config)?;
    let g1 = omc.series(&h_xm)?;
    let g2 = diagonal_bank(&omc, k)?.series(&h_xum)?;
    let gd = cf.scaled(d.k_g).series(&h_xm)?;

    // Numerators over the common denominator det(sI − A_m) (math.md 3.4).
    let mut c_row = DMatrix::zeros(1, n);
    c_row[(0, d.output)] = 1.0;
    let n_m = poly::tf_numerator(&d.a_m, &d.b_m, &c_row);
    let n_j: Vec<Vec<f64>> = (0..k)
        .map(|j| poly::tf_numerator(&d.a_m, &d.b_um.columns(j, 1).into_owned(), &c_row))
        .collect();
    let unmatched = |f: &StateSpace| -> Result<StateSpace, AnalysisError> {
        h_xum.parallel(&f.series(&h_xm)?.scaled(-1.0))
    };
    let zeros = poly::roots(&n_m);
    let minimum_phase = d.minimum_phase && zeros.iter().all(|z| z.re < -1e-9);
    let zeros_text = poly::format_roots(&zeros);
    let (g_um, mut note) = if minimum_phase {
        match filter_over(&d.config, &n_j, &n_m).and_then(|f| unmatched(&f)) {
            Ok(g) => (
                Some(g),
                format!(
                    "H_m is minimum phase (zeros {zeros_text}): G_um = H_xum − H_xm C H_m⁻¹ H_um"
                ),
            ),
            Err(e) => (None, format!("G_um not available: {e}")),
        }
    } else {
        (
            None,
            format!("H_m is non-minimum-phase (zeros {zeros_text}): H_m⁻¹ is unstable, so the book's G_um is not defined"),
        )
    };
    let nm0 = poly::eval(&n_m, 0.0);
    let g_um_implemented = match d.variant {
        FilterVariant::Dynamic => match &g_um {
            Some(g) => g.clone(),
            None => unmatched(&filter_over(&d.config, &n_j, &n_m)?)?,
        },
        FilterVariant::Static => {
            let f0 = DMatrix::from_fn(1, k, |_, j| d.f0.get(j).copied().unwrap_or(f64::NAN));
            let f = StateSpace::gain(f0).series(&cf)?;
            note.push_str("; the design uses the static variant C(s) H_m(0)⁻¹ H_um(0), whose unmatched map H_xum − H_xm C H_m(0)⁻¹ H_um(0) is reported as g_um_implemented");
            unmatched(&f)?
        }
        FilterVariant::Mirrored => {
            let mirrored: Vec<Complex<f64>> = zeros
                .iter()
                .map(|z| Complex::new(-z.re.abs(), z.im))
                .collect();
            let monic = poly::from_roots(&mirrored);
            let m0 = poly::eval(&monic, 0.0);
            if m0.abs() < 1e-300 || nm0.abs() < 1e-300 {
                return Err(AnalysisError::Improper("H_m(0) = 0".into()));
            }
            let den = poly::scale(&monic, nm0 / m0);
            note.push_str("; the design uses the mirrored variant (right-half-plane zeros of H_m mirrored, same DC gain), whose unmatched map is reported as g_um_implemented");
            unmatched(&filter_over(&d.config, &n_j, &den)?)?
        }
    };
    Ok(PlaneMaps {
        h_xm,
        h_xum,
        g1,
        g2,
        gd,
        g_um,
        g_um_implemented,
        g_um_note: note,
    })
}

/// The sufficient stability condition of math.md 4 for linearly bounded uncertainty:
/// `lhs = ‖G_m‖_L1 L1 + ‖G_um‖_L1 L2 < 1`.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StabilityCheck {
    /// L1, the Lipschitz constant of the matched uncertainty σ1 in x.
    pub lipschitz_matched: f64,
    /// L2, the Lipschitz constant of the unmatched uncertainty σ2 in x.
    pub lipschitz_unmatched: f64,
    /// `‖G_m‖_L1 L1 + ‖G_um‖_L1 L2` (terms with a zero constant count as 0).
    pub lhs: f64,
    /// `lhs < 1`.
    pub satisfied: bool,
    /// Which norms were used (G2 stands in for G_um when G_um is not defined).
    pub note: String,
}

/// The analysis of one plane (paper Fig. 5, math.md 4).
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct PlaneAnalysis {
    /// Plane name.
    pub plane: String,
    /// Output state index (ζ = 3 vertical, ψ = 2 horizontal).
    pub output_index: usize,
    /// The filter C(s), in words.
    pub filter: String,
    /// `‖G1‖_L1 = ‖H_xm (1 − C)‖_L1`, state level, all outputs (the book's `‖G_m‖_L1`).
    pub l1_norm_g_m: f64,
    /// `‖G_um‖_L1` of the book's `G_um = H_xum − H_xm C H_m⁻¹ H_um`, state level; `None`
    /// when H_m is non-minimum-phase.
    pub l1_norm_g_um: Option<f64>,
    /// `‖H_xum − H_xm C F̃‖_L1` with the design's realisation F̃ of H_m⁻¹ H_um (dynamic,
    /// static or mirrored).
    pub l1_norm_g_um_implemented: f64,
    /// Why G_um is or is not defined and what the implemented map is.
    pub g_um_note: String,
    /// `‖G2‖_L1 = ‖H_xum (1 − C)‖_L1`, state level (the paper's unmatched map).
    pub l1_norm_g2: f64,
    /// `‖H_m (1 − C)‖_L1 = ‖c G1‖_L1`, output level.
    pub l1_norm_hm_1_minus_c: f64,
    /// `‖H_um (1 − C)‖_L1 = ‖c G_um‖_L1 = ‖c G2‖_L1`, output level.
    pub l1_norm_hum_1_minus_c: f64,
    /// `‖Gd‖_L1 = ‖H_xm C K_g‖_L1`, state level.
    pub l1_norm_gd: f64,
    /// `‖c Gd‖_L1 = ‖H_m C K_g‖_L1`, output level (≥ 1, its DC gain being 1).
    pub l1_norm_gd_output: f64,
    /// `c Gd(0) = H_m(0) K_g` (1 by construction of K_g).
    pub gd_dc_gain: f64,
    /// The stability condition.
    pub stability: StabilityCheck,
    /// Names of the Bode table columns.
    pub bode_csv_columns: Vec<String>,
}

/// Evaluate `‖G_m‖_L1 L1 + ‖G_u‖_L1 L2 < 1` (a zero Lipschitz constant contributes 0 even
/// with an infinite norm).
pub fn stability_check(g_m: f64, g_u: f64, lipschitz: (f64, f64), note: String) -> StabilityCheck {
    let term = |n: f64, l: f64| if l == 0.0 { 0.0 } else { n * l };
    let lhs = term(g_m, lipschitz.0) + term(g_u, lipschitz.1);
    StabilityCheck {
        lipschitz_matched: lipschitz.0,
        lipschitz_unmatched: lipschitz.1,
        lhs,
        satisfied: lhs < 1.0,
        note,
    }
}

/// A Bode table as named columns `(name, values)`, the first `w_radps`.
pub type BodeTable = Vec<(String, Vec<f64>)>;

/// Analyse one plane: the L1 norms of G1, G_um, G2, H_m(1 − C), Gd, the stability condition
/// with the Lipschitz constants `lipschitz = (L1, L2)`, and the Bode table over
/// `logspace(1e−3, 1e2, 200)` rad/s at the plane's output: columns `w_radps`, then
/// `g1_mag_db`, `g1_phase_deg`, `g2_<j>_mag_db`, `g2_<j>_phase_deg` (j = 1…n−1),
/// `gd_mag_db`, `gd_phase_deg`.
pub fn analyze_plane(
    d: &L1PlaneDesign,
    name: &str,
    lipschitz: (f64, f64),
) -> Result<(PlaneAnalysis, BodeTable), AnalysisError> {
    let maps = plane_maps(d)?;
    let out = d.output;
    // One quadrature per system gives both the state-level norm (max over rows) and the
    // output row.
    let rows = |g: &StateSpace| -> Result<(f64, f64), AnalysisError> {
        let r = g.l1_norms_per_output()?;
        let row = r
            .get(out)
            .copied()
            .ok_or_else(|| AnalysisError::Dimension(format!("output {out} of {} rows", r.len())))?;
        Ok((r.into_iter().fold(0.0f64, f64::max), row))
    };
    let (l1_g_m, l1_hm) = rows(&maps.g1)?;
    let l1_g_um = match &maps.g_um {
        Some(g) => Some(g.l1_norm()?),
        None => None,
    };
    let l1_g_um_impl = match (&maps.g_um, l1_g_um) {
        (Some(g), Some(v)) if *g == maps.g_um_implemented => v,
        _ => maps.g_um_implemented.l1_norm()?,
    };
    let (l1_g2, l1_hum) = rows(&maps.g2)?;
    let (l1_gd, l1_gd_out) = rows(&maps.gd)?;
    let gd_dc = maps.gd.freq_response(0.0)[(out, 0)].re;
    let (g_u, note) = match l1_g_um {
        Some(v) => (v, "‖G_m‖ = ‖G1‖, ‖G_um‖ of the book's state-level G_um".to_string()),
        None => (
            l1_g2,
            format!(
                "‖G_m‖ = ‖G1‖; G_um is not defined (non-minimum-phase H_m), so the paper's G2 ({l1_g2:.6}) stands in for it (‖G_um‖ of the implemented {:?} variant: {l1_g_um_impl:.6})",
                d.variant
            ),
        ),
    };
    let stability = stability_check(l1_g_m, g_u, lipschitz, note);

    let w = logspace(1e-3, 1e2, 200);
    let mut cols: BodeTable = vec![("w_radps".into(), w.clone())];
    let mut push = |label: String, b: Bode| {
        cols.push((format!("{label}_mag_db"), b.magnitude_db));
        cols.push((format!("{label}_phase_deg"), b.phase_deg));
    };
    push("g1".into(), bode(&maps.g1, out, 0, &w));
    for j in 0..maps.g2.n_inputs() {
        push(format!("g2_{}", j + 1), bode(&maps.g2, out, j, &w));
    }
    push("gd".into(), bode(&maps.gd, out, 0, &w));
    let filter = if d.config.filter_order == 1 {
        format!("C(s) = {0}/(s + {0})", d.config.bandwidth_radps)
    } else {
        format!(
            "C(s) = ω²/(s² + 2ζωs + ω²), ω = {}, ζ = {}",
            d.config.bandwidth_radps, d.config.filter_damping
        )
    };
    let analysis = PlaneAnalysis {
        plane: name.to_string(),
        output_index: out,
        filter,
        l1_norm_g_m: l1_g_m,
        l1_norm_g_um: l1_g_um,
        l1_norm_g_um_implemented: l1_g_um_impl,
        g_um_note: maps.g_um_note,
        l1_norm_g2: l1_g2,
        l1_norm_hm_1_minus_c: l1_hm,
        l1_norm_hum_1_minus_c: l1_hum,
        l1_norm_gd: l1_gd,
        l1_norm_gd_output: l1_gd_out,
        gd_dc_gain: gd_dc,
        stability,
        bode_csv_columns: cols.iter().map(|(n, _)| n.clone()).collect(),
    };
    Ok((analysis, cols))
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
    fn hermite_abs_integral_of_exact_cubics() {
        // q(x) = x − 0.5 on [0, 1]: ∫|q| = 1/4.
        let v = hermite_abs_integral(-0.5, 0.5, 1.0, 1.0);
        assert!((v - 0.25).abs() < 1e-14, "{v}");
        // q(x) = (x − 0.2)(x − 0.7) = x² − 0.9x + 0.14: ∫|q| by hand.
        let q = |x: f64| x * x - 0.9 * x + 0.14;
        let big = |x: f64| x * x * x / 3.0 - 0.45 * x * x + 0.14 * x;
        let want =
            (big(0.2) - big(0.0)).abs() + (big(0.7) - big(0.2)).abs() + (big(1.0) - big(0.7)).abs();
        let v = hermite_abs_integral(q(0.0), q(1.0), -0.9, 2.0 - 0.9);
        assert!((v - want).abs() < 1e-13, "{v} vs {want}");
        // A positive constant.
        assert!((hermite_abs_integral(2.0, 2.0, 0.0, 0.0) - 2.0).abs() < 1e-15);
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
            assert!((s.freq_response(w)[(0, 0)] - gg * hh).norm() < 1e-14);
            assert!((p.freq_response(w)[(0, 0)] - (gg - hh * 2.0)).norm() < 1e-14);
        }
        assert!(g.series(&diagonal_bank(&h, 2).unwrap()).is_err());
    }

    #[test]
    fn filters_and_unstable_systems() {
        let cfg = L1Config::default();
        let c = filter_ss(&cfg).unwrap();
        let omc = one_minus_filter_ss(&cfg).unwrap();
        for w in [0.01, 1.0, 10.0] {
            let sum = c.freq_response(w)[(0, 0)] + omc.freq_response(w)[(0, 0)];
            assert!((sum - Complex::new(1.0, 0.0)).norm() < 1e-14);
        }
        // ‖ω/(s + ω)‖_L1 = 1, ‖s/(s + ω)‖_L1 = 1 + 1 = 2.
        assert!((c.l1_norm().unwrap() - 1.0).abs() < 1e-8);
        assert!((omc.l1_norm().unwrap() - 2.0).abs() < 1e-8);
        let unstable = first_order(1.0, -0.1);
        assert!(!unstable.is_stable());
        assert!(matches!(
            unstable.l1_norm(),
            Err(AnalysisError::Unstable(_))
        ));
        assert!(StateSpace::gain(DMatrix::from_element(1, 2, -1.5)).is_stable());
        assert_eq!(
            StateSpace::gain(DMatrix::from_row_slice(1, 2, &[-1.5, 0.5]))
                .l1_norm()
                .unwrap(),
            2.0
        );
    }

    #[test]
    fn logspace_and_phase_unwrapping() {
        let w = logspace(1e-3, 1e2, 200);
        assert_eq!(w.len(), 200);
        assert!((w[0] - 1e-3).abs() < 1e-18 && w[199] == 1e2);
        assert!(logspace(0.0, 1.0, 5).is_empty());
        // Three poles at −1: phase goes to −270° without a jump.
        let g = first_order(1.0, 1.0);
        let g3 = g.series(&g).unwrap().series(&g).unwrap();
        let b = bode(&g3, 0, 0, &logspace(1e-2, 1e3, 100));
        assert!((b.phase_deg[99] + 270.0).abs() < 0.5, "{}", b.phase_deg[99]);
        assert!(b.phase_deg.windows(2).all(|p| p[1] <= p[0] + 1e-9));
    }
}
