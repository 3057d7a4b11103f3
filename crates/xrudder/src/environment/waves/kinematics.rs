//! The wave field at a point: the surface elevation η and the water particle velocity and
//! (local) acceleration below it, sums over the components of linear deep-water (Airy) wave
//! theory, decaying as e^{−k d} with depth d (DNV-RP-C205 (2010) §3.2; Fossen (2011) §8.2).

use super::WaveField;

impl WaveField {
    /// Horizontal distance ξ along the travel direction of the point (north, east).
    fn xi(&self, north_m: f64, east_m: f64) -> f64 {
        north_m * self.cos_dir + east_m * self.sin_dir
    }

    /// Surface elevation η above the mean surface (positive **up**), m, at horizontal
    /// position (`north_m`, `east_m`) and time `t` (s):
    ///
    /// ```text
    /// η = Σᵢ aᵢ cos(θᵢ),      θᵢ = kᵢ ξ − ωᵢ t + φᵢ,      ξ = north cos β + east sin β
    /// ```
    pub fn elevation(&self, north_m: f64, east_m: f64, t: f64) -> f64 {
        let xi = self.xi(north_m, east_m);
        self.components
            .iter()
            .map(|c| c.amplitude * (c.k * xi - c.omega * t + c.phase).cos())
            .sum()
    }

    /// Water particle velocity in the NED frame, m/s, at (`north_m`, `east_m`), depth
    /// `depth_m` (positive down) and time `t`, from linear deep-water (Airy) theory
    /// (DNV-RP-C205 §3.2; Fossen 2011 §8.2):
    ///
    /// ```text
    /// u_ξ    = Σᵢ ωᵢ aᵢ e^{−kᵢ d} cos θᵢ          (horizontal, along the travel direction β)
    /// w_up   = Σᵢ ωᵢ aᵢ e^{−kᵢ d} sin θᵢ          (vertical, positive up)
    /// v_NED  = [u_ξ cos β, u_ξ sin β, −w_up]
    /// ```
    ///
    /// At the surface w_up = ∂η/∂t (kinematic condition), so under a crest (θ = 0) the
    /// vertical velocity is zero and the horizontal one is largest along β, and under a
    /// rising surface the water moves up (negative NED z). Above the mean surface
    /// (`depth_m < 0`) the depth is clamped to d = 0 (no exponential growth).
    pub fn orbital_velocity_ned(
        &self,
        north_m: f64,
        east_m: f64,
        depth_m: f64,
        t: f64,
    ) -> [f64; 3] {
        let xi = self.xi(north_m, east_m);
        let d = depth_m.max(0.0);
        let (mut u, mut w_up) = (0.0, 0.0);
        for c in &self.components {
            let theta = c.k * xi - c.omega * t + c.phase;
            let (s, co) = theta.sin_cos();
            let amp = c.omega * c.amplitude * (-c.k * d).exp();
            u += amp * co;
            w_up += amp * s;
        }
        [u * self.cos_dir, u * self.sin_dir, -w_up]
    }

    /// Local (∂/∂t, fixed point) water particle acceleration in the NED frame, m/s², the time
    /// derivative of [`WaveField::orbital_velocity_ned`]:
    ///
    /// ```text
    /// ∂u_ξ/∂t  = Σᵢ ωᵢ² aᵢ e^{−kᵢ d} sin θᵢ
    /// ∂w_up/∂t = −Σᵢ ωᵢ² aᵢ e^{−kᵢ d} cos θᵢ
    /// a_NED    = [∂u_ξ/∂t cos β, ∂u_ξ/∂t sin β, −∂w_up/∂t]
    /// ```
    ///
    /// `depth_m < 0` is clamped to 0 as for the velocity.
    pub fn orbital_acceleration_ned(
        &self,
        north_m: f64,
        east_m: f64,
        depth_m: f64,
        t: f64,
    ) -> [f64; 3] {
        let xi = self.xi(north_m, east_m);
        let d = depth_m.max(0.0);
        let (mut du, mut dw_up) = (0.0, 0.0);
        for c in &self.components {
            let theta = c.k * xi - c.omega * t + c.phase;
            let (s, co) = theta.sin_cos();
            let amp = c.omega * c.omega * c.amplitude * (-c.k * d).exp();
            du += amp * s;
            dw_up -= amp * co;
        }
        [du * self.cos_dir, du * self.sin_dir, -dw_up]
    }
}

#[cfg(test)]
mod tests {
    use super::super::test_util::{sea, G};
    use super::super::*;
    use std::f64::consts::PI;

    #[test]
    fn orbital_velocity_decays_exponentially() {
        let (a, w, phase) = (0.4, 1.1, 0.7);
        let dir = 0.9;
        let f = WaveField::from_components(&[(a, w, phase)], dir, G);
        let k = w * w / G;
        // Speed amplitude: at any (x, t), |v| = ω a e^{−k d} (circular orbits).
        let speed = |d: f64, t: f64| {
            let v = f.orbital_velocity_ned(3.0, 4.0, d, t);
            (v[0] * v[0] + v[1] * v[1] + v[2] * v[2]).sqrt()
        };
        let s0 = speed(0.0, 1.3);
        // Rounding: measured 5.6e-17 and 1.1e-16.
        assert!((s0 - w * a).abs() < 2.5e-16);
        for d in [0.5, 2.0, 5.0] {
            let ratio = speed(d, 1.3) / s0;
            assert!((ratio - (-k * d).exp()).abs() < 5e-16, "d {d}: {ratio}");
        }
        // Above the mean surface the depth is clamped to 0.
        assert_eq!(
            f.orbital_velocity_ned(3.0, 4.0, -0.3, 1.3),
            f.orbital_velocity_ned(3.0, 4.0, 0.0, 1.3)
        );
        // The horizontal velocity is along the travel direction.
        let v = f.orbital_velocity_ned(3.0, 4.0, 1.0, 0.2);
        assert!((v[0] * dir.sin() - v[1] * dir.cos()).abs() < 1e-15);
    }

    #[test]
    fn vertical_velocity_sign() {
        // Waves travelling east; a single component with crest at the origin at t = 0.
        let (a, w) = (0.5, 0.8);
        let f = WaveField::from_components(&[(a, w, 0.0)], PI / 2.0, G);
        let period = 2.0 * PI / w;
        // Crest passing: η is maximum, w = 0, horizontal velocity along the travel direction.
        assert!((f.elevation(0.0, 0.0, 0.0) - a).abs() < 1e-15);
        let v = f.orbital_velocity_ned(0.0, 0.0, 1.0, 0.0);
        assert!(v[2].abs() < 1e-15);
        assert!(v[1] > 0.0 && v[0].abs() < 1e-15);
        // A quarter period before the crest the surface is rising (η from 0 to a):
        // the water moves up, i.e. negative NED z.
        let t = -period / 4.0;
        let eta_rate = (f.elevation(0.0, 0.0, t + 1e-4) - f.elevation(0.0, 0.0, t - 1e-4)) / 2e-4;
        assert!(eta_rate > 0.0);
        let v = f.orbital_velocity_ned(0.0, 0.0, 0.0, t);
        assert!(v[2] < 0.0);
        // At the surface −w_down equals ∂η/∂t (kinematic condition), here ω a.
        // The central difference over ±1e-4 s is measured 4.3e-10 off; −w_down is ω a exactly.
        assert!((-v[2] - eta_rate).abs() < 2e-9);
        assert!((-v[2] - w * a).abs() < 4.0 * f64::EPSILON);
        // And under a falling surface it moves down.
        let v = f.orbital_velocity_ned(0.0, 0.0, 2.0, period / 4.0);
        assert!(v[2] > 0.0);
    }

    #[test]
    fn acceleration_is_the_time_derivative_of_velocity() {
        let f = WaveField::new(&sea(1.0, 7.0, Spectrum::Jonswap { gamma: 3.3 }, 9), G).unwrap();
        let dt = 1e-5;
        for &(n, e, d, t) in &[
            (0.0, 0.0, 0.0, 0.0),
            (10.0, -3.0, 2.0, 17.3),
            (-40.0, 25.0, 8.0, 400.1),
        ] {
            let a = f.orbital_acceleration_ned(n, e, d, t);
            let vp = f.orbital_velocity_ned(n, e, d, t + dt);
            let vm = f.orbital_velocity_ned(n, e, d, t - dt);
            for i in 0..3 {
                let fd = (vp[i] - vm[i]) / (2.0 * dt);
                // Central difference over ±1e-5 s: measured 3.0e-10 off at most.
                assert!((a[i] - fd).abs() < 1.5e-9, "axis {i}: {} vs {fd}", a[i]);
            }
        }
    }
}
