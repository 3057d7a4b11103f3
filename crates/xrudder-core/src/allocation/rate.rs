//! The rate window of [`Allocator::allocate_within`](super::Allocator::allocate_within):
//! the bounds each fin may take this step, its position limit `±δ_max` intersected with
//! `[δ_prev − Δ, δ_prev + Δ]` for a per-step travel `Δ` (the actuator rate limit times the
//! control period). The previous angle is clamped to the limit first, so the window never
//! empties; an invalid step (negative or not finite) leaves only the position limit, and a
//! non-finite previous angle counts as 0.

use super::{clamp_sym, N_FINS};

/// The per-fin bounds `(lo, hi)` for the fin limit `m` and the optional window
/// `(previous fins, max step)`; `lo ≤ hi` always.
pub(super) fn bounds(
    m: f64,
    window: Option<(&[f64; N_FINS], f64)>,
) -> ([f64; N_FINS], [f64; N_FINS]) {
    let mut lo = [-m; N_FINS];
    let mut hi = [m; N_FINS];
    if let Some((prev, step)) = window {
        if step.is_finite() && step >= 0.0 {
            for i in 0..N_FINS {
                let p = if prev[i].is_finite() {
                    clamp_sym(prev[i], m)
                } else {
                    0.0
                };
                lo[i] = lo[i].max(p - step);
                hi[i] = hi[i].min(p + step);
            }
        }
    }
    (lo, hi)
}

#[cfg(test)]
mod tests {
    use super::super::N_FINS;
    use super::bounds;

    #[test]
    fn no_window_is_the_position_limit() {
        assert_eq!(bounds(0.4, None), ([-0.4; N_FINS], [0.4; N_FINS]));
    }

    #[test]
    fn window_narrows_around_the_previous_angles() {
        let prev = [0.0, 0.35, -1.0, f64::NAN];
        let (lo, hi) = bounds(0.4, Some((&prev, 0.1)));
        assert_eq!(lo, [-0.1, 0.35 - 0.1, -0.4, -0.1]);
        assert_eq!(hi, [0.1, 0.4, -0.4 + 0.1, 0.1]);
        for i in 0..N_FINS {
            assert!(lo[i] <= hi[i]);
        }
    }

    #[test]
    fn invalid_step_is_ignored() {
        let prev = [0.1; N_FINS];
        for step in [-0.1, f64::NAN, f64::INFINITY] {
            assert_eq!(bounds(0.4, Some((&prev, step))), bounds(0.4, None));
        }
    }
}
