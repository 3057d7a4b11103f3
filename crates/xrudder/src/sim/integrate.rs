//! Fixed-step integration. The model stays a pure function; this module owns the stepping.

use nalgebra::SVector;

/// One classical Runge–Kutta (RK4) step of `ẋ = f(x)` over `dt`, with the input held
/// constant over the step (the caller's zero-order hold).
#[inline]
pub fn rk4_step<const N: usize, F>(f: F, x: &SVector<f64, N>, dt: f64) -> SVector<f64, N>
where
    F: Fn(&SVector<f64, N>) -> SVector<f64, N>,
{
    let k1 = f(x);
    let k2 = f(&(x + k1 * (0.5 * dt)));
    let k3 = f(&(x + k2 * (0.5 * dt)));
    let k4 = f(&(x + k3 * dt));
    x + (k1 + (k2 + k3) * 2.0 + k4) * (dt / 6.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector2;

    #[test]
    fn rk4_matches_exponential_decay_to_fourth_order() {
        // ẋ = −x, x(1) = e^{-1}. RK4 error per unit time scales as dt^4.
        let run = |dt: f64| {
            let mut x = SVector::<f64, 1>::new(1.0);
            let n = (1.0 / dt).round() as usize;
            for _ in 0..n {
                x = rk4_step(|y| -y, &x, dt);
            }
            (x[0] - (-1.0f64).exp()).abs()
        };
        let e1 = run(0.1);
        let e2 = run(0.05);
        assert!(e1 < 1e-6, "error {e1}");
        let order = (e1 / e2).log2();
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }

    #[test]
    fn rk4_harmonic_oscillator_keeps_energy() {
        // ẍ = −x: energy x² + ẋ² is conserved; RK4 drifts by O(dt^4) per period.
        let mut x = Vector2::new(1.0, 0.0);
        let dt = 0.01;
        for _ in 0..(2.0 * std::f64::consts::PI / dt) as usize * 10 {
            x = rk4_step(|y| Vector2::new(y[1], -y[0]), &x, dt);
        }
        let energy = x[0] * x[0] + x[1] * x[1];
        // measured −8.7e-11
        assert!((energy - 1.0).abs() < 4e-10, "energy {energy}");
    }
}
