//! Fin saturation: what happens when the method's solution passes a fin's bounds and the
//! demand cannot be met exactly. [`SaturationMode`] chooses between the direction-preserving
//! uniform scaling here ([`SaturationMode::Scale`]: the largest multiple `s ≤ 1` of the free
//! fins' share that fits, so the delivered command is `λ d`, `0 < λ ≤ 1`) and the axis-by-axis
//! priority of `priority.rs` ([`SaturationMode::Priority`], the default). Both step along a
//! direction up to the first fin bound ([`max_step`]), computed on normalised demands so that
//! huge finite demands cannot overflow.

use nalgebra::{SMatrix, SVector};

use super::{fabs, Allocator, N_FINS};

/// How fin saturation is handled when `max_i |(T⁺ d)_i| > δ_max`.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
#[cfg_attr(feature = "serde", derive(serde::Deserialize, serde::Serialize))]
#[cfg_attr(feature = "serde", serde(rename_all = "kebab-case"))]
pub enum SaturationMode {
    /// Direction-preserving uniform scaling:
    /// `δ = T⁺ d · δ_max / max_i |(T⁺ d)_i|`, so the delivered command is
    /// `λ d` with `0 < λ < 1` (same direction, smaller magnitude).
    Scale,
    /// Axis-by-axis priority: starting from `δ = 0`, for each axis `k` in the
    /// priority order add `α_k T⁺ e_k d_k` with the largest `α_k ∈ [0, 1]` that
    /// keeps every fin within `±δ_max`. The first axis gets as much as it can
    /// alone, later axes get what is left.
    #[default]
    Priority,
    /// Both planes kept alive (after PX4's desaturation, which scales before it
    /// prioritises): each axis' demand is first limited to what that axis could get alone,
    /// the limited demand is scaled uniformly to the largest multiple that fits (every axis
    /// gets the same fraction λ of it), and what is left, `(1 − λ)` of it, is served in the
    /// priority order with the room that remains. A depth demand beyond the fins' reach can
    /// no longer take all authority from the rudder.
    Balanced,
}

impl Allocator {
    /// Returns the allocator with saturation handling `mode`.
    pub fn with_mode(mut self, mode: SaturationMode) -> Self {
        self.mode = mode;
        self
    }

    /// Current saturation handling mode.
    pub fn mode(&self) -> SaturationMode {
        self.mode
    }
}

/// Largest absolute entry `max_i |x_i|`, or `None` if any entry is not finite.
fn max_abs_finite<const N: usize>(x: &SVector<f64, N>) -> Option<f64> {
    let mut m = 0.0_f64;
    for &xi in x.iter() {
        if !xi.is_finite() {
            return None;
        }
        let a = fabs(xi);
        if a > m {
            m = a;
        }
    }
    Some(m)
}

/// Direction-preserving scaling of the free fins' share: `δ = base + s P r`, with the
/// largest `s ≤ 1` that keeps every fin within its bounds (computed on `r / max|r|` so
/// huge finite demands cannot overflow).
pub(super) fn scale(
    r: &SVector<f64, 3>,
    base: &SVector<f64, N_FINS>,
    p: &SMatrix<f64, 4, 3>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> SVector<f64, N_FINS> {
    let r_max = match max_abs_finite(r) {
        Some(x) if x > 0.0 => x,
        _ => return *base,
    };
    let u = p * (r / r_max);
    let s = max_step(&u, base, lo, hi, r_max);
    if s.is_nan() || s <= 0.0 {
        return *base;
    }
    base + u * s
}

/// [`SaturationMode::Balanced`]: each axis' demand limited to what it could get alone from
/// `base`, then uniform scaling of the limited demand, then the rest by priority.
pub(super) fn balanced(
    order: [super::Axis; 3],
    r: &SVector<f64, 3>,
    base: &SVector<f64, N_FINS>,
    p: &SMatrix<f64, 4, 3>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
) -> SVector<f64, N_FINS> {
    let mut limited = SVector::<f64, 3>::zeros();
    for k in 0..3 {
        if let Some((_, beta)) = super::priority::axis_reach(k, r[k], p, base, lo, hi) {
            limited[k] = beta.copysign(r[k]);
        }
    }
    let r_max = match max_abs_finite(&limited) {
        Some(x) if x > 0.0 => x,
        _ => return *base,
    };
    let u = p * (limited / r_max);
    let s = max_step(&u, base, lo, hi, r_max);
    let (from, lambda) = if s.is_finite() && s > 0.0 {
        (base + u * s, s / r_max)
    } else {
        (*base, 0.0)
    };
    let rest = limited * (1.0 - lambda);
    super::priority::prioritize(order, &rest, &from, p, lo, hi)
}

/// The largest step `s ≤ cap` along `dir` from `from` that keeps every fin within
/// `[lo, hi]` (fins that do not move along `dir` impose nothing).
pub(super) fn max_step(
    dir: &SVector<f64, N_FINS>,
    from: &SVector<f64, N_FINS>,
    lo: &[f64; N_FINS],
    hi: &[f64; N_FINS],
    cap: f64,
) -> f64 {
    let mut s = cap;
    for i in 0..N_FINS {
        let d = dir[i];
        let bound = if d > 0.0 {
            (hi[i] - from[i]) / d
        } else if d < 0.0 {
            (lo[i] - from[i]) / d
        } else {
            continue;
        };
        if bound < s {
            s = bound;
        }
    }
    s
}

#[cfg(test)]
mod tests {
    use super::super::test_util::*;
    use super::super::*;
    use proptest::prelude::*;

    #[test]
    fn balanced_mode_keeps_the_rudder_alive_under_a_huge_depth_demand() {
        let m = 0.4;
        let a = Allocator::x_rudder(m)
            .expect("valid")
            .with_mode(SaturationMode::Balanced);
        // Equal demands of 0.8 m: scaled together to 1/1.6 (fins 1 and 3 at +m), nothing
        // left for the priority pass: (0.5 m, 0.5 m), where the priority mode gives the
        // rudder 0.2 m and the stern 0.8 m.
        let d = Virtual::new(0.8 * m, 0.8 * m, 0.0);
        let out = a.allocate(d);
        assert!(out.saturated);
        assert_virtual_close(out.delivered, Virtual::new(0.5 * m, 0.5 * m, 0.0), TOL);
        check_invariants(&a, d, &out);
        // A stern demand 25 times what the fins can give: limited to m alone, then scaled
        // with the rudder's 0.3 m by 1/1.3; the rudder keeps 0.3/1.3 m (the priority mode
        // gives it nothing).
        let d = Virtual::new(0.3 * m, 25.0 * m, 0.0);
        let out = a.allocate(d);
        assert_virtual_close(
            out.delivered,
            Virtual::new(0.3 * m / 1.3, m / 1.3, 0.0),
            TOL,
        );
        let prio = Allocator::x_rudder(m).expect("valid").allocate(d);
        assert!(prio.delivered.rudder.abs() < TOL, "{:?}", prio.delivered);
        // Within reach it is the plain solution.
        let d = Virtual::new(0.1 * m, 0.2 * m, 0.05 * m);
        let out = a.allocate(d);
        assert!(!out.saturated);
        assert_virtual_close(out.delivered, d, TOL);
    }

    #[test]
    fn scale_mode_exact_numbers() {
        let m = 0.4;
        let a = Allocator::x_rudder(m)
            .expect("valid")
            .with_mode(SaturationMode::Scale);
        let out = a.allocate(Virtual::new(0.8 * m, 0.8 * m, 0.0));
        assert!(out.saturated);
        let expected = [m, 0.0, m, 0.0];
        for (f, e) in out.fins.iter().zip(expected) {
            assert!(close(*f, e, TOL), "{:?}", out.fins);
        }
        assert_virtual_close(out.delivered, Virtual::new(0.5 * m, 0.5 * m, 0.0), TOL);
        assert_virtual_close(out.undelivered, Virtual::new(0.3 * m, 0.3 * m, 0.0), TOL);
    }

    proptest! {
        #[test]
        fn scale_preserves_direction(
            m in 0.05f64..1.0,
            a in -5.0f64..5.0, b in -5.0f64..5.0, c in -5.0f64..5.0,
        ) {
            let alloc = Allocator::x_rudder(m).expect("valid").with_mode(SaturationMode::Scale);
            let d = Virtual::new(a * m, b * m, c * m);
            let dv = d.to_vector();
            prop_assume!(dv.norm_squared() > 1e-6);
            let out = alloc.allocate(d);
            let v = out.delivered.to_vector();
            let lambda = v.dot(&dv) / dv.norm_squared();
            prop_assert!(lambda > 0.0 && lambda <= 1.0 + TOL, "lambda {}", lambda);
            let resid = v - dv * lambda;
            prop_assert!(resid.iter().all(|x| fabs(*x) <= TOL * (1.0 + m)), "{:?}", resid);
            if out.saturated {
                let peak = out.fins.iter().fold(0.0f64, |acc, f| acc.max(fabs(*f)));
                prop_assert!(close(peak, m, TOL));
            }
        }
    }
}
