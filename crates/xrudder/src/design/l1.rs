//! L1 adaptive design on top of the LQR (paper section 3.2, eqs. 14–21; math.md 3, 4).
//!
//! From the plane model (A, B), the LQR gain K and the output c (ζ or ψ):
//! A_m = A − B K; B_um; e^{A_m Ts}; Φ(Ts) from the block exponential (no A_m⁻¹);
//! the adaptation gain −[B_m B_um]⁻¹ Φ⁻¹ e^{A_m Ts}; K_g = −(c A_m⁻¹ B_m)⁻¹; the filter
//! C(s) = K_a D(s)/(1 + K_a D(s)); and the whole u2 law
//! `u2 = −C(s)[σ̂1 + H_m⁻¹H_um σ̂2 − K_g r]` as one state-space filter, ZOH-discretised at
//! Ts. A non-minimum-phase H_m (the vertical plane with output ζ) is detected; the static
//! variant C(s) H_m(0)⁻¹H_um(0) is then used by default (`docs/l1ac.md`).

use nalgebra::{Complex, DMatrix, DVector, SMatrix, SVector};
use serde::{Deserialize, Serialize};
use xrudder_core::l1::{DiscreteFilter, L1Gains, FILTER_MAX_INPUTS, FILTER_MAX_STATES};

use crate::design::lqr::PlaneDesign;
use crate::linalg::{poly, zoh, StateSpace};

/// Choice of the unmatched input matrix B_um (math.md 3.1).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum BumChoice {
    /// Orthonormal basis of the complement of B_m (B_mᵀ B_um = 0): (b2, −b1, 0…)/‖b‖ and the
    /// unit vectors of the states B_m does not act on.
    #[default]
    Orthogonal,
    /// The paper's columns: every unit vector but the moment state's (e1, e3, e4 vertical;
    /// e1, e3 horizontal).
    Paper,
}

/// What to do when H_m has right-half-plane zeros (math.md 3.4).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum NmpPolicy {
    /// F_j → C(s) H_m(0)⁻¹ H_um,j(0): exact at DC.
    #[default]
    Static,
    /// H_m with its right-half-plane zeros mirrored into the left half-plane, same DC gain.
    Mirror,
}

/// The predictor's model of the loop (docs/l1ac.md).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize, Default)]
#[serde(rename_all = "kebab-case")]
pub enum Predictor {
    /// The paper's eq. 18: the continuous closed loop A_m = A − B_m K stepped exactly over Ts.
    /// The vehicle gets −Kx through a zero-order hold, so the difference shows up in σ̂.
    #[default]
    Continuous,
    /// The exact sampled-data loop: A_d − B_d K with (A_d, B_d) the ZOH of (A, B) over Ts,
    /// disturbances entering through Φ_A(Ts) [B_m B_um]. On the nominal plant the prediction
    /// error is then zero and σ̂ stays zero. Needs Ts = T.
    Sampled,
}

/// Which realisation of C(s) H_m⁻¹ H_um the design used.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum FilterVariant {
    /// The full dynamic F_j (H_m minimum phase).
    Dynamic,
    /// Static DC gains.
    Static,
    /// Mirrored zeros.
    Mirrored,
}

/// L1 design parameters.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct L1Config {
    /// Adaptation period Ts, s (the controller is called every Ts; the command refreshes
    /// every controller period T, a whole multiple of Ts).
    pub ts_s: f64,
    /// Filter bandwidth ω = K_a, rad/s (paper: C(s) = 1/(0.5 s + 1), ω = 2), within
    /// [[`BANDWIDTH_MIN_RADPS`], [`BANDWIDTH_MAX_RADPS`]].
    pub bandwidth_radps: f64,
    /// Filter order: 1 (D(s) = 1/s) or 2 (C(s) = ω²/(s² + 2ζω s + ω²)).
    pub filter_order: u8,
    /// Damping ratio ζ of the second-order filter.
    pub filter_damping: f64,
    /// B_um choice.
    pub bum: BumChoice,
    /// Non-minimum-phase handling.
    pub nmp: NmpPolicy,
    /// Bound on each σ̂ component.
    pub sigma_max: f64,
    /// The predictor's model of the loop.
    pub predictor: Predictor,
}

impl Default for L1Config {
    fn default() -> Self {
        L1Config {
            ts_s: 0.1,
            bandwidth_radps: 2.0,
            filter_order: 1,
            filter_damping: std::f64::consts::FRAC_1_SQRT_2,
            bum: BumChoice::Orthogonal,
            nmp: NmpPolicy::Static,
            sigma_max: 100.0,
            predictor: Predictor::Continuous,
        }
    }
}

/// One plane's L1 design.
#[derive(Debug, Clone, Serialize)]
pub struct L1PlaneDesign {
    /// A_m = A − B K.
    pub a_m: DMatrix<f64>,
    /// B_m = B.
    pub b_m: DMatrix<f64>,
    /// B_um, n×(n−1).
    pub b_um: DMatrix<f64>,
    /// e^{A_m Ts}.
    pub exp_am: DMatrix<f64>,
    /// Φ(Ts).
    pub phi: DMatrix<f64>,
    /// Adaptation gain −[B_m B_um]⁻¹ Φ⁻¹ e^{A_m Ts}.
    pub adapt: DMatrix<f64>,
    /// K_g = −(c A_m⁻¹ B_m)⁻¹.
    pub k_g: f64,
    /// Output index (ζ or ψ).
    pub output: usize,
    /// Zeros of H_m (re, im).
    pub zeros: Vec<[f64; 2]>,
    /// Whether H_m is minimum phase.
    pub minimum_phase: bool,
    /// The realisation used.
    pub variant: FilterVariant,
    /// Why.
    pub variant_reason: String,
    /// H_m(0)⁻¹ H_um,j(0), j = 1…n−1.
    pub f0: Vec<f64>,
    /// Continuous u2 filter (A, B, C, D), inputs [σ̂1, σ̂2…, r].
    pub filter_a: DMatrix<f64>,
    /// B of the continuous filter.
    pub filter_b: DMatrix<f64>,
    /// C of the continuous filter.
    pub filter_c: DMatrix<f64>,
    /// D of the continuous filter.
    pub filter_d: DMatrix<f64>,
    /// Discretised A (ZOH at Ts).
    pub filter_ad: DMatrix<f64>,
    /// Discretised B.
    pub filter_bd: DMatrix<f64>,
    /// Filter state per unit reference in steady state.
    pub state_per_unit_reference: DVector<f64>,
    /// Controller calls per command refresh (T / Ts).
    pub hold: u32,
    /// Configuration used.
    pub config: L1Config,
    /// The online predictor step `x̂ ← P_a x̂ + P_b (P_m u2 + P_full σ̂)`: P_a.
    pub pred_a: DMatrix<f64>,
    /// P_b.
    pub pred_b: DMatrix<f64>,
    /// P_m (n×1).
    pub pred_m: DMatrix<f64>,
    /// P_full (n×n): the first column P_m, then the unmatched directions.
    pub pred_full: DMatrix<f64>,
}

/// Why an L1 design failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum L1DesignError {
    /// A parameter is out of range.
    #[error("L1 design: {0}")]
    Parameter(String),
    /// A matrix that must be invertible is not.
    #[error("L1 design: {0} is singular")]
    Singular(&'static str),
    /// The filter would be improper or too large.
    #[error("L1 design: {0}")]
    Filter(String),
}

fn unit(n: usize, j: usize) -> DVector<f64> {
    let mut v = DVector::zeros(n);
    v[j] = 1.0;
    v
}

/// B_um for `b` (n×1).
pub fn b_um(b: &DMatrix<f64>, choice: BumChoice) -> DMatrix<f64> {
    let n = b.nrows();
    let mut cols: Vec<DVector<f64>> = Vec::new();
    match choice {
        BumChoice::Paper => {
            for j in 0..n {
                if j != 1 {
                    cols.push(unit(n, j));
                }
            }
        }
        BumChoice::Orthogonal => {
            let scale = b.amax().max(1e-300);
            let active: Vec<usize> = (0..n)
                .filter(|&i| b[(i, 0)].abs() > 1e-12 * scale)
                .collect();
            // Gram–Schmidt of the active unit vectors against b and each other.
            let bv = b.column(0).into_owned();
            let mut basis: Vec<DVector<f64>> = vec![bv.normalize()];
            if active.len() == 2 {
                let (i, j) = (active[0], active[1]);
                let mut v = DVector::zeros(n);
                v[i] = b[(j, 0)];
                v[j] = -b[(i, 0)];
                cols.push(v.normalize());
            } else {
                for &i in &active {
                    let mut v = unit(n, i);
                    for q in &basis {
                        let d = q.dot(&v);
                        v -= q * d;
                    }
                    if v.norm() > 1e-9 {
                        let v = v.normalize();
                        basis.push(v.clone());
                        cols.push(v);
                    }
                }
            }
            for j in 0..n {
                if !active.contains(&j) {
                    cols.push(unit(n, j));
                }
            }
        }
    }
    let mut m = DMatrix::zeros(n, cols.len());
    for (j, c) in cols.iter().enumerate() {
        m.set_column(j, c);
    }
    m
}

/// Smallest filter bandwidth ω the design accepts, rad/s (the scenario file's bound too).
pub const BANDWIDTH_MIN_RADPS: f64 = 1e-3;
/// Largest filter bandwidth ω the design accepts, rad/s: far above any controller rate, and
/// below the values for which the matrix exponential of the filter no longer converges
/// (ω = 1e40 ran for ever) or overflows to NaN fin commands (ω = 1e80).
pub const BANDWIDTH_MAX_RADPS: f64 = 1e3;

/// Design one plane's L1 augmentation on top of its LQR design.
///
/// # Errors
///
/// [`L1DesignError::Parameter`] for a bad period, a filter bandwidth outside
/// [[`BANDWIDTH_MIN_RADPS`], [`BANDWIDTH_MAX_RADPS`]] or not finite, or a filter order other
/// than 1 or 2; [`L1DesignError::Singular`] and [`L1DesignError::Filter`] as named.
pub fn design_l1_plane(
    lqr: &PlaneDesign,
    output: usize,
    cfg: &L1Config,
    control_dt_s: f64,
) -> Result<L1PlaneDesign, L1DesignError> {
    let a = &lqr.model.a;
    let b = &lqr.model.b;
    let n = a.nrows();
    let calls = crate::timing::check_adaptation(control_dt_s, cfg.ts_s)
        .map_err(|e| L1DesignError::Parameter(e.to_string()))?;
    if !(BANDWIDTH_MIN_RADPS..=BANDWIDTH_MAX_RADPS).contains(&cfg.bandwidth_radps) {
        return Err(L1DesignError::Parameter(format!(
            "filter bandwidth must be within [{BANDWIDTH_MIN_RADPS}, {BANDWIDTH_MAX_RADPS}] rad/s, got {}",
            cfg.bandwidth_radps
        )));
    }
    if cfg.filter_order != 1 && cfg.filter_order != 2 {
        return Err(L1DesignError::Parameter(format!(
            "filter order must be 1 or 2, got {}",
            cfg.filter_order
        )));
    }
    let a_m = a - b * &lqr.lqr.k;
    let bum = b_um(b, cfg.bum);
    let mut b_full = DMatrix::zeros(n, n);
    b_full.set_column(0, &b.column(0));
    for j in 0..n - 1 {
        b_full.set_column(j + 1, &bum.column(j));
    }
    let b_full_inv = b_full
        .clone()
        .try_inverse()
        .ok_or(L1DesignError::Singular("[B_m B_um]"))?;
    let (exp_am, phi) = zoh(&a_m, &DMatrix::identity(n, n), cfg.ts_s);
    let phi_inv = phi
        .clone()
        .try_inverse()
        .ok_or(L1DesignError::Singular("Φ(Ts)"))?;
    // The predictor: continuous A_m (eq. 18) or the exact sampled-data loop.
    let (pred_a, pred_b, pred_m, pred_full, adapt) = match cfg.predictor {
        Predictor::Continuous => (
            exp_am.clone(),
            phi.clone(),
            b.clone(),
            b_full.clone(),
            -(&b_full_inv * phi_inv * &exp_am),
        ),
        Predictor::Sampled => {
            if calls != 1 {
                return Err(L1DesignError::Parameter(format!(
                    "the sampled-data predictor needs Ts = T (got Ts = {} s, T = {control_dt_s} s)",
                    cfg.ts_s
                )));
            }
            let (ea, phia) = zoh(a, &DMatrix::identity(n, n), cfg.ts_s);
            let bd = &phia * b;
            let ad_cl = ea - &bd * &lqr.lqr.k;
            let full_d = &phia * &b_full;
            let inv = full_d
                .clone()
                .try_inverse()
                .ok_or(L1DesignError::Singular("Φ_A(Ts) [B_m B_um]"))?;
            let adapt = -(inv * &ad_cl);
            (ad_cl, DMatrix::identity(n, n), bd, full_d, adapt)
        }
    };
    let mut c = DMatrix::zeros(1, n);
    c[(0, output)] = 1.0;
    let am_inv = a_m
        .clone()
        .try_inverse()
        .ok_or(L1DesignError::Singular("A_m"))?;
    let cab = (&c * &am_inv * b)[(0, 0)];
    if cab.abs() < 1e-12 {
        return Err(L1DesignError::Singular("c A_m⁻¹ B_m"));
    }
    let k_g = -1.0 / cab;

    let n_m = poly::tf_numerator(&a_m, b, &c);
    let zeros = poly::roots(&n_m);
    let minimum_phase = zeros.iter().all(|z| z.re < -1e-9);
    let n_j: Vec<Vec<f64>> = (0..n - 1)
        .map(|j| poly::tf_numerator(&a_m, &bum.columns(j, 1).into_owned(), &c))
        .collect();
    let nm0 = poly::eval(&n_m, 0.0);
    if nm0.abs() < 1e-12 {
        return Err(L1DesignError::Singular("H_m(0)"));
    }
    let f0: Vec<f64> = n_j.iter().map(|nj| poly::eval(nj, 0.0) / nm0).collect();
    let zeros_text = poly::format_roots(&zeros);
    let (variant, reason, n_den) = if minimum_phase {
        (
            FilterVariant::Dynamic,
            format!("H_m is minimum phase (zeros {zeros_text}): full C(s) H_m⁻¹ H_um"),
            Some(n_m.clone()),
        )
    } else {
        match cfg.nmp {
            NmpPolicy::Static => (
                FilterVariant::Static,
                format!("H_m is non-minimum-phase (zeros {zeros_text}): H_m⁻¹ would be unstable, so C(s) H_m(0)⁻¹ H_um(0) (exact at DC) is used"),
                None,
            ),
            NmpPolicy::Mirror => {
                let mirrored: Vec<Complex<f64>> = zeros.iter().map(|z| Complex::new(-z.re.abs(), z.im)).collect();
                let monic = poly::from_roots(&mirrored);
                let k = nm0 / poly::eval(&monic, 0.0);
                (
                    FilterVariant::Mirrored,
                    format!("H_m is non-minimum-phase (zeros {zeros_text}): its right-half-plane zeros are mirrored into the left half-plane, same DC gain"),
                    Some(poly::scale(&monic, k)),
                )
            }
        }
    };

    // C(s).
    let w = cfg.bandwidth_radps;
    let (c_num, c_den) = if cfg.filter_order == 1 {
        (vec![w], vec![w, 1.0])
    } else {
        (vec![w * w], vec![w * w, 2.0 * cfg.filter_damping * w, 1.0])
    };
    let n_in = n + 1;
    let StateSpace {
        a: ac,
        b: bc1,
        c: cc,
        ..
    } = poly::observable_realisation(std::slice::from_ref(&c_num), &c_den)
        .ok_or_else(|| L1DesignError::Filter("C(s) is improper".into()))?;
    // Weights of the C-block's scalar input: σ̂1 + F0·σ̂2 (static only) − K_g r.
    let mut wv = DMatrix::zeros(1, n_in);
    wv[(0, 0)] = 1.0;
    if variant == FilterVariant::Static {
        for j in 0..n - 1 {
            wv[(0, j + 1)] = f0[j];
        }
    }
    wv[(0, n)] = -k_g;
    let b_c = &bc1 * &wv;
    let StateSpace {
        a: af,
        b: bf,
        c: cf,
        d: df,
    } = match &n_den {
        Some(den_m) => {
            let den = poly::mul(&c_den, den_m);
            let mut nums = vec![vec![0.0]];
            for nj in &n_j {
                nums.push(poly::mul(&c_num, nj));
            }
            nums.push(vec![0.0]);
            poly::observable_realisation(&nums, &den).ok_or_else(|| {
                L1DesignError::Filter("C(s) H_m⁻¹ H_um is improper: raise the filter order".into())
            })?
        }
        None => StateSpace::gain(DMatrix::zeros(1, n_in)),
    };
    let mc = ac.nrows();
    let mf = af.nrows();
    let m = mc + mf;
    if m > FILTER_MAX_STATES || n_in > FILTER_MAX_INPUTS {
        return Err(L1DesignError::Filter(format!(
            "the u2 filter needs {m} states and {n_in} inputs; at most {FILTER_MAX_STATES} and {FILTER_MAX_INPUTS} fit the online step"
        )));
    }
    let mut fa = DMatrix::zeros(m, m);
    fa.view_mut((0, 0), (mc, mc)).copy_from(&ac);
    fa.view_mut((mc, mc), (mf, mf)).copy_from(&af);
    let mut fb = DMatrix::zeros(m, n_in);
    fb.view_mut((0, 0), (mc, n_in)).copy_from(&b_c);
    fb.view_mut((mc, 0), (mf, n_in)).copy_from(&bf);
    let mut fc = DMatrix::zeros(1, m);
    fc.view_mut((0, 0), (1, mc)).copy_from(&(-&cc));
    fc.view_mut((0, mc), (1, mf)).copy_from(&(-&cf));
    let filter = StateSpace {
        a: fa,
        b: fb,
        c: fc,
        d: -df,
    };
    let StateSpace { a: fad, b: fbd, .. } = filter.zoh(cfg.ts_s);
    let er = DVector::from_fn(n_in, |i, _| if i == n { 1.0 } else { 0.0 });
    let ss = (DMatrix::identity(m, m) - &fad)
        .try_inverse()
        .ok_or(L1DesignError::Singular("I − A_f (filter has a pole at 1)"))?
        * (&fbd * er);
    Ok(L1PlaneDesign {
        a_m,
        b_m: b.clone(),
        b_um: bum,
        exp_am,
        phi,
        adapt,
        k_g,
        output,
        zeros: zeros.iter().map(|z| [z.re, z.im]).collect(),
        minimum_phase,
        variant,
        variant_reason: reason,
        f0,
        filter_a: filter.a,
        filter_b: filter.b,
        filter_c: filter.c,
        filter_d: filter.d,
        filter_ad: fad,
        filter_bd: fbd,
        state_per_unit_reference: ss,
        hold: calls as u32,
        config: *cfg,
        pred_a,
        pred_b,
        pred_m,
        pred_full,
    })
}

impl L1PlaneDesign {
    /// The online gains, for a plane of `N` states, with the LQR design it augments.
    pub fn gains<const N: usize>(&self, lqr: &PlaneDesign) -> L1Gains<N> {
        let sm = |m: &DMatrix<f64>| SMatrix::<f64, N, N>::from_fn(|i, j| m[(i, j)]);
        let b_full = sm(&self.pred_full);
        let m = self.filter_ad.nrows();
        let k = self.filter_bd.ncols();
        let filter = DiscreteFilter {
            a: SMatrix::from_fn(|i, j| {
                if i < m && j < m {
                    self.filter_ad[(i, j)]
                } else {
                    0.0
                }
            }),
            b: SMatrix::from_fn(|i, j| {
                if i < m && j < k {
                    self.filter_bd[(i, j)]
                } else {
                    0.0
                }
            }),
            c: SMatrix::from_fn(|_, j| if j < m { self.filter_c[(0, j)] } else { 0.0 }),
            d: SMatrix::from_fn(|_, j| if j < k { self.filter_d[(0, j)] } else { 0.0 }),
            state_per_unit_reference: SVector::from_fn(|i, _| {
                if i < m {
                    self.state_per_unit_reference[i]
                } else {
                    0.0
                }
            }),
        };
        L1Gains {
            k: SVector::from_fn(|i, _| lqr.lqr.k[(0, i)]),
            x_trim: SVector::from_fn(|i, _| lqr.x_trim[i]),
            u_trim: lqr.u_trim,
            u_max: lqr.u_max,
            output: self.output,
            exp_am: sm(&self.pred_a),
            phi: sm(&self.pred_b),
            b_m: SVector::from_fn(|i, _| self.pred_m[(i, 0)]),
            b_full,
            adapt: sm(&self.adapt),
            filter,
            hold: self.hold,
            sigma_max: self.config.sigma_max,
        }
    }
}
