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
use crate::linalg::poly;
use crate::linalg::{StateSpace, StateSpaceError};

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

impl From<StateSpaceError> for AnalysisError {
    fn from(e: StateSpaceError) -> Self {
        match e {
            StateSpaceError::Dimension(s) => AnalysisError::Dimension(s),
            StateSpaceError::Unstable(s) => AnalysisError::Unstable(s),
        }
    }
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
    Ok(StateSpace::new(
        a.clone(),
        b.clone(),
        DMatrix::identity(n, n),
        DMatrix::zeros(n, b.ncols()),
    )?)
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
    let realisation = poly::observable_realisation(&nums, &den).ok_or_else(|| {
        AnalysisError::Improper("C(s) H_m⁻¹ H_um (raise the filter order)".into())
    })?;
    realisation.check()?;
    Ok(realisation)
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
    let g2 = omc.diagonal_bank(k)?.series(&h_xum)?;
    let gd = cf.scaled(d.k_g).series(&h_xm)?;

    // Numerators over the common denominator det(sI − A_m) (math.md 3.4).
    let mut c_row = DMatrix::zeros(1, n);
    c_row[(0, d.output)] = 1.0;
    let n_m = poly::tf_numerator(&d.a_m, &d.b_m, &c_row);
    let n_j: Vec<Vec<f64>> = (0..k)
        .map(|j| poly::tf_numerator(&d.a_m, &d.b_um.columns(j, 1).into_owned(), &c_row))
        .collect();
    let unmatched = |f: &StateSpace| -> Result<StateSpace, AnalysisError> {
        Ok(h_xum.parallel(&f.series(&h_xm)?.scaled(-1.0))?)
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
    fn filters_and_unstable_systems() {
        let cfg = L1Config::default();
        let c = filter_ss(&cfg).unwrap();
        let omc = one_minus_filter_ss(&cfg).unwrap();
        // Default first-order filter, ω = 2: C(s) = 2/(s + 2), 1 − C(s) = s/(s + 2).
        for w in [0.01, 1.0, 10.0] {
            let jw = Complex::new(0.0, w);
            let c_want = Complex::new(2.0, 0.0) / (jw + 2.0);
            let omc_want = jw / (jw + 2.0);
            // measured 0 (C), ≤ 8.1e-17 (1 − C)
            assert!((c.freq_response(w)[(0, 0)] - c_want).norm() < 5e-16);
            assert!((omc.freq_response(w)[(0, 0)] - omc_want).norm() < 5e-16);
        }
        // ‖ω/(s + ω)‖_L1 = 1, ‖s/(s + ω)‖_L1 = 1 + 1 = 2.
        assert!((c.l1_norm().unwrap() - 1.0).abs() < 1e-8);
        assert!((omc.l1_norm().unwrap() - 2.0).abs() < 1e-8);
        let unstable = first_order(1.0, -0.1);
        assert!(!unstable.is_stable());
        assert!(matches!(
            unstable.l1_norm(),
            Err(StateSpaceError::Unstable(_))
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
        // At ω = 1000: −3·atan(1000) = −269.83°; measured 5.7e-14.
        let want = -3.0 * 1000f64.atan().to_degrees();
        assert!(
            (b.phase_deg[99] - want).abs() < 1.5e-13,
            "{}",
            b.phase_deg[99]
        );
        // Strictly decreasing: the largest step measured is −2.1e-2°.
        assert!(b.phase_deg.windows(2).all(|p| p[1] < p[0]));
    }
}
