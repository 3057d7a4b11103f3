//! Long-crested irregular waves from a standard spectrum.
//!
//! The sea surface is a sum of `N` regular deep-water (Airy) waves that all travel in one
//! direction (long-crested sea):
//!
//! ```text
//! η(x, t) = Σᵢ aᵢ cos(kᵢ ξ − ωᵢ t + φᵢ),      ξ = x_N cos β + x_E sin β,      kᵢ = ωᵢ² / g
//! ```
//!
//! where η is the surface elevation (positive **up**), β the direction the waves travel
//! towards (from north, clockwise) and ξ the horizontal distance along it. The amplitudes
//! come from the one-sided wave spectrum S(ω) ([`spectral_density`]): Pierson–Moskowitz or
//! JONSWAP, in the Hs/Tp form of DNV-RP-C205 (2010) §3.5.5 and Fossen (2011), *Handbook of
//! Marine Craft Hydrodynamics and Motion Control*, §8.2 (wind-generated waves, wave
//! spectra). The water particle kinematics below the surface follow linear deep-water theory
//! (DNV-RP-C205 §3.2, linear (Airy) wave theory): they decay as e^{−k d} with depth d.
//!
//! # Discretisation
//!
//! The band `[ω_min, ω_max] = [0.5 ω_p, 5 ω_p]` (ω_p = 2π/Tp) holds > 99.8 % of the
//! energy m₀ = ∫ S dω of both spectra (for PM the fraction outside is
//! `exp(−20) + 1 − exp(−1.25/625) ≈ 0.2 %`; for JONSWAP it is smaller; a test checks both).
//! The band is cut into `N` **equal-energy** bins: bin `i` spans the frequencies whose
//! cumulative energy lies in `[i, i + 1) · m₀,band / N`, so bins are narrow at the peak and
//! wide in the tails. Each component carries exactly its bin's energy,
//!
//! ```text
//! aᵢ²/2 = ∫_binᵢ S(ω) dω = m₀,band / N      (≈ S(ωᵢ) Δωᵢ, i.e. aᵢ = √(2 S(ωᵢ) Δωᵢ))
//! ```
//!
//! so the generated significant height is `4 √m₀,band` whatever `N` and the seed.
//! The component frequency ωᵢ is placed at a **random position within its bin** (seeded
//! jitter, uniform in cumulative energy, i.e. drawn from S restricted to the bin): with
//! frequencies on a regular grid the sum would repeat with period 2π/Δω (e.g. ≈ 3.5 min
//! for Tp = 6 s, N = 128 equal-Δω bins); with jittered, incommensurate frequencies it does
//! not repeat, and the expected spectrum of the generated record equals S exactly.
//! The phases φᵢ are uniform in [0, 2π).
//!
//! # Reproducibility
//!
//! All randomness comes from [`rand_chacha::ChaCha8Rng`] seeded with
//! [`SeaState::seed`] (via `SeedableRng::seed_from_u64`, on ChaCha stream [`RNG_STREAM`]),
//! drawn in a fixed order: for each component in order of increasing frequency, first the
//! jitter, then the phase. The uniform numbers are built from the raw 64-bit output (53 bits
//! → f64), so the random numbers are bit-identical on every machine; the wave field is then
//! bit-identical wherever the platform's `exp`/`cos`/`ln` give identical results.

use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::f64::consts::PI;

/// ChaCha stream used for the waves, so that a wave field and another seeded model (e.g.
/// [`super::current::Current`]) built from the same seed use independent random numbers.
pub const RNG_STREAM: u64 = 0x5741_5645; // "WAVE"

/// Default number of wave components ([`SeaState::components`]).
pub const DEFAULT_COMPONENTS: usize = 128;

/// Largest JONSWAP peak-enhancement factor accepted: the normalisation
/// `A_γ = 1 − 0.287 ln γ` keeps m₀ within 2 % of Hs²/16 for 1 ≤ γ ≤ 7 (it is 7 % low at
/// γ = 10 and turns negative at γ ≈ 32.6).
pub const GAMMA_MAX: f64 = 7.0;

/// Lower edge of the discretised band, as a multiple of ω_p.
const OMEGA_MIN_FACTOR: f64 = 0.5;
/// Upper edge of the discretised band, as a multiple of ω_p.
const OMEGA_MAX_FACTOR: f64 = 5.0;
/// Intervals of the trapezoidal table of the cumulative energy over the band.
const CDF_INTERVALS: usize = 8192;

/// A one-sided wave spectrum shape, parameterised by Hs and Tp (see [`spectral_density`]).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Spectrum {
    /// Pierson–Moskowitz (fully developed sea), in the Hs/Tp (modified PM, ITTC/ISSC) form.
    PiersonMoskowitz,
    /// JONSWAP (fetch-limited sea): PM times the peak enhancement `γ^r`.
    Jonswap {
        /// Peak-enhancement factor γ, 1 ≤ γ ≤ [`GAMMA_MAX`] (3.3 is the JONSWAP mean;
        /// γ = 1 is PM).
        gamma: f64,
    },
}

/// A long-crested irregular sea.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SeaState {
    /// Significant wave height Hs = 4 √m₀, m (≥ 0; 0 is a calm sea).
    pub hs_m: f64,
    /// Spectral peak period Tp = 2π/ω_p, s (> 0).
    pub tp_s: f64,
    /// Spectrum shape.
    pub spectrum: Spectrum,
    /// Direction the waves travel **towards**, from north, clockwise, rad (0: waves travel
    /// north, π/2: waves travel east).
    pub direction_rad: f64,
    /// Number of regular components N (≥ 1; [`DEFAULT_COMPONENTS`] = 128 by default).
    pub components: usize,
    /// Seed of the phases and frequency jitter.
    pub seed: u64,
}

impl SeaState {
    /// A sea state with [`DEFAULT_COMPONENTS`] components.
    pub fn new(hs_m: f64, tp_s: f64, spectrum: Spectrum, direction_rad: f64, seed: u64) -> Self {
        SeaState {
            hs_m,
            tp_s,
            spectrum,
            direction_rad,
            components: DEFAULT_COMPONENTS,
            seed,
        }
    }
}

/// A bad sea-state parameter. The message names the parameter, the requirement and the value.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum WaveError {
    /// A parameter is NaN or infinite.
    #[error("{parameter} must be finite, got {value}")]
    NotFinite {
        /// The parameter (`hs_m`, `tp_s`, `gamma`, `direction_rad`, `g`).
        parameter: &'static str,
        /// Its value.
        value: f64,
    },
    /// A parameter is out of its range.
    #[error("{parameter} must be {requirement}, got {value}")]
    OutOfRange {
        /// The parameter (`hs_m`, `tp_s`, `gamma`, `g`).
        parameter: &'static str,
        /// The requirement, e.g. `>= 0`.
        requirement: &'static str,
        /// Its value.
        value: f64,
    },
    /// No wave components were asked for.
    #[error("components must be >= 1, got {0}")]
    NoComponents(usize),
}

/// One-sided wave spectrum S(ω), m²·s/rad, at wave frequency `omega` (rad/s) for
/// significant height `hs_m` (m) and peak period `tp_s` (s).
///
/// Pierson–Moskowitz in the Hs/Tp form (DNV-RP-C205 §3.5.5; Fossen 2011 §8.2, the
/// modified PM / ITTC spectrum):
///
/// ```text
/// S_PM(ω) = (5/16) Hs² ω_p⁴ ω⁻⁵ exp(−(5/4) (ω_p/ω)⁴),      ω_p = 2π/Tp
/// ```
///
/// with ∫₀^∞ S_PM dω = Hs²/16 exactly. JONSWAP (DNV-RP-C205 §3.5.5; Fossen 2011 §8.2):
///
/// ```text
/// S_J(ω) = A_γ S_PM(ω) γ^exp(−(ω − ω_p)² / (2 σ² ω_p²)),
/// σ = 0.07 (ω ≤ ω_p), 0.09 (ω > ω_p),      A_γ = 1 − 0.287 ln γ
/// ```
///
/// The normalisation A_γ is approximate (DNV): ∫ S_J dω is within ≈ 0.3 % of Hs²/16 for
/// γ = 3.3 and within 2 % for γ ≤ 7; [`WaveField::significant_height_m`] reports the value
/// actually generated.
///
/// Returns 0 for `omega <= 0` (and NaN `omega`). The parameters are not validated here
/// ([`WaveField::new`] does): e.g. `tp_s <= 0` gives a meaningless value.
pub fn spectral_density(spectrum: Spectrum, hs_m: f64, tp_s: f64, omega: f64) -> f64 {
    if omega.is_nan() || omega <= 0.0 {
        return 0.0;
    }
    let wp = 2.0 * PI / tp_s;
    let r = wp / omega;
    let r4 = (r * r) * (r * r);
    let pm = 5.0 / 16.0 * hs_m * hs_m * r4 / omega * (-1.25 * r4).exp();
    match spectrum {
        Spectrum::PiersonMoskowitz => pm,
        Spectrum::Jonswap { gamma } => {
            let sigma = if omega <= wp { 0.07 } else { 0.09 };
            let x = (omega - wp) / (sigma * wp);
            let a_gamma = 1.0 - 0.287 * gamma.ln();
            a_gamma * pm * gamma.powf((-0.5 * x * x).exp())
        }
    }
}

/// One regular wave component.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Component {
    /// Amplitude aᵢ, m.
    amplitude: f64,
    /// Frequency ωᵢ, rad/s.
    omega: f64,
    /// Wavenumber kᵢ = ωᵢ²/g, rad/m.
    k: f64,
    /// Phase φᵢ, rad.
    phase: f64,
}

/// A generated long-crested wave field: the surface elevation and the water particle
/// velocity and acceleration (linear deep-water theory) anywhere, at any time.
#[derive(Debug, Clone, PartialEq)]
pub struct WaveField {
    /// Components in order of increasing frequency.
    components: Vec<Component>,
    /// cos β of the travel direction β.
    cos_dir: f64,
    /// sin β of the travel direction β.
    sin_dir: f64,
}

/// Uniform number in [0, 1) from the top 53 bits of one 64-bit output.
fn uniform_01(rng: &mut ChaCha8Rng) -> f64 {
    (rng.next_u64() >> 11) as f64 * (1.0 / (1u64 << 53) as f64)
}

fn check_finite(parameter: &'static str, value: f64) -> Result<(), WaveError> {
    if value.is_finite() {
        Ok(())
    } else {
        Err(WaveError::NotFinite { parameter, value })
    }
}

impl WaveField {
    /// Generates the wave field of `sea` with gravity `g` (m/s², > 0) as described in the
    /// [module documentation](self): N equal-energy bins over [0.5 ω_p, 5 ω_p], one
    /// component per bin at a seeded random frequency within it, kᵢ = ωᵢ²/g (deep-water
    /// dispersion), phases uniform in [0, 2π).
    ///
    /// `hs_m = 0` gives a calm field ([`WaveField::calm`], no components); the other
    /// parameters are still checked.
    ///
    /// # Errors
    ///
    /// [`WaveError`] naming the parameter if `hs_m < 0`, `tp_s <= 0`, `gamma < 1` or
    /// `gamma > GAMMA_MAX`, `g <= 0`, `components == 0`, or any of them (or
    /// `direction_rad`) is not finite.
    pub fn new(sea: &SeaState, g: f64) -> Result<Self, WaveError> {
        check_finite("hs_m", sea.hs_m)?;
        if sea.hs_m < 0.0 {
            return Err(WaveError::OutOfRange {
                parameter: "hs_m",
                requirement: ">= 0",
                value: sea.hs_m,
            });
        }
        check_finite("tp_s", sea.tp_s)?;
        if sea.tp_s <= 0.0 {
            return Err(WaveError::OutOfRange {
                parameter: "tp_s",
                requirement: "> 0",
                value: sea.tp_s,
            });
        }
        if let Spectrum::Jonswap { gamma } = sea.spectrum {
            check_finite("gamma", gamma)?;
            if gamma < 1.0 {
                return Err(WaveError::OutOfRange {
                    parameter: "gamma",
                    requirement: ">= 1",
                    value: gamma,
                });
            }
            if gamma > GAMMA_MAX {
                return Err(WaveError::OutOfRange {
                    parameter: "gamma",
                    requirement: "<= 7 (range of the JONSWAP normalisation)",
                    value: gamma,
                });
            }
        }
        check_finite("direction_rad", sea.direction_rad)?;
        check_finite("g", g)?;
        if g <= 0.0 {
            return Err(WaveError::OutOfRange {
                parameter: "g",
                requirement: "> 0",
                value: g,
            });
        }
        if sea.components == 0 {
            return Err(WaveError::NoComponents(sea.components));
        }
        if sea.hs_m == 0.0 {
            return Ok(WaveField::calm());
        }

        // Cumulative energy table over the band (trapezoidal rule).
        let wp = 2.0 * PI / sea.tp_s;
        let w_min = OMEGA_MIN_FACTOR * wp;
        let h = (OMEGA_MAX_FACTOR - OMEGA_MIN_FACTOR) * wp / CDF_INTERVALS as f64;
        let omega_at = |j: usize| w_min + j as f64 * h;
        let mut cdf = Vec::with_capacity(CDF_INTERVALS + 1);
        cdf.push(0.0);
        let mut s_prev = spectral_density(sea.spectrum, sea.hs_m, sea.tp_s, w_min);
        let mut acc = 0.0;
        for j in 1..=CDF_INTERVALS {
            let s = spectral_density(sea.spectrum, sea.hs_m, sea.tp_s, omega_at(j));
            acc += 0.5 * h * (s_prev + s);
            cdf.push(acc);
            s_prev = s;
        }
        let m0_band = acc;
        let n = sea.components;
        let amplitude = (2.0 * m0_band / n as f64).sqrt();

        // Inverse of the piecewise-linear cumulative energy.
        let omega_of_energy = |e: f64| -> f64 {
            // First node with cdf > e (the table is non-decreasing).
            let j = cdf.partition_point(|&c| c <= e).clamp(1, CDF_INTERVALS);
            let (c0, c1) = (cdf[j - 1], cdf[j]);
            let frac = if c1 > c0 { (e - c0) / (c1 - c0) } else { 0.0 };
            omega_at(j - 1) + frac.clamp(0.0, 1.0) * h
        };

        let mut rng = ChaCha8Rng::seed_from_u64(sea.seed);
        rng.set_stream(RNG_STREAM);
        let components = (0..n)
            .map(|i| {
                let jitter = uniform_01(&mut rng);
                let phase = 2.0 * PI * uniform_01(&mut rng);
                let omega = omega_of_energy((i as f64 + jitter) / n as f64 * m0_band);
                Component {
                    amplitude,
                    omega,
                    k: omega * omega / g,
                    phase,
                }
            })
            .collect();
        Ok(WaveField {
            components,
            cos_dir: sea.direction_rad.cos(),
            sin_dir: sea.direction_rad.sin(),
        })
    }

    /// A calm sea: no components; elevation, velocity and acceleration are zero everywhere.
    pub fn calm() -> Self {
        WaveField {
            components: Vec::new(),
            cos_dir: 1.0,
            sin_dir: 0.0,
        }
    }

    /// A field from explicit components `(amplitude m, ω rad/s, phase rad)`, k = ω²/g.
    #[cfg(test)]
    fn from_components(components: &[(f64, f64, f64)], direction_rad: f64, g: f64) -> Self {
        WaveField {
            components: components
                .iter()
                .map(|&(amplitude, omega, phase)| Component {
                    amplitude,
                    omega,
                    k: omega * omega / g,
                    phase,
                })
                .collect(),
            cos_dir: direction_rad.cos(),
            sin_dir: direction_rad.sin(),
        }
    }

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

    /// Significant wave height of the generated components, m:
    /// `Hs = 4 √m₀`, `m₀ = Σᵢ aᵢ²/2` (the variance of η). It differs from
    /// [`SeaState::hs_m`] by the energy outside the band (≈ 0.1 % for PM) and, for JONSWAP,
    /// by the error of the approximate normalisation A_γ.
    pub fn significant_height_m(&self) -> f64 {
        let m0: f64 = self
            .components
            .iter()
            .map(|c| 0.5 * c.amplitude * c.amplitude)
            .sum();
        4.0 * m0.sqrt()
    }

    /// Number of regular components (0 for a calm sea).
    pub fn components(&self) -> usize {
        self.components.len()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    const G: f64 = 9.81;

    fn sea(hs: f64, tp: f64, spectrum: Spectrum, seed: u64) -> SeaState {
        SeaState::new(hs, tp, spectrum, 0.3, seed)
    }

    /// ∫ S dω over (0, ∞) by composite Simpson over [0.02 ω_p, 60 ω_p] (S is ≈ 0 below and
    /// the tail above holds a fraction 1.25/60⁴ ≈ 1e-7).
    fn m0_numeric(spectrum: Spectrum, hs: f64, tp: f64) -> f64 {
        let wp = 2.0 * PI / tp;
        simpson(
            |w| spectral_density(spectrum, hs, tp, w),
            0.02 * wp,
            60.0 * wp,
            200_000,
        )
    }

    fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
        let h = (b - a) / n as f64;
        let mut s = f(a) + f(b);
        for i in 1..n {
            s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
        }
        s * h / 3.0
    }

    #[test]
    fn pm_integral_is_hs2_over_16() {
        for (hs, tp) in [(0.5, 6.0), (2.0, 10.0), (4.0, 12.0)] {
            let m0 = m0_numeric(Spectrum::PiersonMoskowitz, hs, tp);
            let exact = hs * hs / 16.0;
            // The band [0.02, 60] ω_p misses 1.25/60⁴ ≈ 1e-7 of the energy (measured 9.6e-8).
            assert!(
                (m0 / exact - 1.0).abs() < 3e-7,
                "hs {hs} tp {tp}: {m0} vs {exact}"
            );
        }
    }

    #[test]
    fn jonswap_integral_is_hs2_over_16() {
        for (hs, tp) in [(0.5, 6.0), (2.0, 10.0)] {
            let m0 = m0_numeric(Spectrum::Jonswap { gamma: 3.3 }, hs, tp);
            let exact = hs * hs / 16.0;
            assert!(
                (m0 / exact - 1.0).abs() < 0.02,
                "hs {hs} tp {tp}: {m0} vs {exact}"
            );
        }
        // γ = 1 is PM exactly.
        for w in [0.3, 0.9, 1.047, 1.5, 4.0] {
            let pm = spectral_density(Spectrum::PiersonMoskowitz, 1.0, 6.0, w);
            let j1 = spectral_density(Spectrum::Jonswap { gamma: 1.0 }, 1.0, 6.0, w);
            assert!((pm - j1).abs() <= 1e-15 * pm.abs());
        }
        // Up to GAMMA_MAX the normalisation stays within 2 %.
        for gamma in [2.0, 5.0, GAMMA_MAX] {
            let m0 = m0_numeric(Spectrum::Jonswap { gamma }, 1.0, 8.0);
            assert!(
                (m0 * 16.0 - 1.0).abs() < 0.02,
                "gamma {gamma}: {}",
                m0 * 16.0
            );
        }
    }

    #[test]
    fn spectra_peak_at_omega_p_and_vanish_at_zero() {
        let tp = 6.0;
        let wp = 2.0 * PI / tp;
        for spectrum in [Spectrum::PiersonMoskowitz, Spectrum::Jonswap { gamma: 3.3 }] {
            let sp = spectral_density(spectrum, 1.0, tp, wp);
            assert!(spectral_density(spectrum, 1.0, tp, 0.98 * wp) < sp);
            assert!(spectral_density(spectrum, 1.0, tp, 1.02 * wp) < sp);
            assert_eq!(spectral_density(spectrum, 1.0, tp, 0.0), 0.0);
            assert_eq!(spectral_density(spectrum, 1.0, tp, -1.0), 0.0);
            assert_eq!(spectral_density(spectrum, 1.0, tp, f64::NAN), 0.0);
        }
        // PM peak value: (5/16) Hs² ω_p⁻¹ e^{−5/4}.
        let sp = spectral_density(Spectrum::PiersonMoskowitz, 2.0, tp, wp);
        let expected = 5.0 / 16.0 * 4.0 / wp * (-1.25f64).exp();
        assert!((sp / expected - 1.0).abs() < 1e-14);
        // JONSWAP peak = A_γ γ × PM peak.
        let sj = spectral_density(Spectrum::Jonswap { gamma: 3.3 }, 2.0, tp, wp);
        let a = 1.0 - 0.287 * 3.3f64.ln();
        assert!((sj / (a * 3.3 * sp) - 1.0).abs() < 1e-14);
    }

    #[test]
    fn band_holds_more_than_99_5_percent() {
        for spectrum in [
            Spectrum::PiersonMoskowitz,
            Spectrum::Jonswap { gamma: 1.0 },
            Spectrum::Jonswap { gamma: 3.3 },
            Spectrum::Jonswap { gamma: GAMMA_MAX },
        ] {
            let (hs, tp) = (1.0, 7.0);
            let wp = 2.0 * PI / tp;
            let total = m0_numeric(spectrum, hs, tp);
            let band = simpson(
                |w| spectral_density(spectrum, hs, tp, w),
                OMEGA_MIN_FACTOR * wp,
                OMEGA_MAX_FACTOR * wp,
                100_000,
            );
            assert!(band / total > 0.995, "{spectrum:?}: {}", band / total);
            // The generated Hs is 4 √(band energy), whatever N.
            for n in [1, 7, 128] {
                let mut s = sea(hs, tp, spectrum, 11);
                s.components = n;
                let f = WaveField::new(&s, G).unwrap();
                assert_eq!(f.components(), n);
                let hs_band = 4.0 * band.sqrt();
                // Measured 4.6e-10 (the Simpson quadrature of the band).
                let e = f.significant_height_m() / hs_band - 1.0;
                assert!(e.abs() < 2e-9, "{spectrum:?}, {n} components: {e:e}");
            }
        }
    }

    /// 4·std(η) at a fixed point over 3 h sampled every 0.25 s.
    fn four_std_3h(field: &WaveField) -> f64 {
        let n = (3.0 * 3600.0 / 0.25) as usize;
        let (mut s1, mut s2) = (0.0, 0.0);
        for i in 0..n {
            let eta = field.elevation(12.0, -7.0, i as f64 * 0.25);
            s1 += eta;
            s2 += eta * eta;
        }
        let mean = s1 / n as f64;
        4.0 * (s2 / n as f64 - mean * mean).sqrt()
    }

    #[test]
    fn generated_elevation_has_the_significant_height() {
        for spectrum in [Spectrum::PiersonMoskowitz, Spectrum::Jonswap { gamma: 3.3 }] {
            for seed in [1, 2, 3] {
                let f = WaveField::new(&sea(0.5, 6.0, spectrum, seed), G).unwrap();
                let h = four_std_3h(&f);
                assert!(
                    (h / 0.5 - 1.0).abs() < 0.05,
                    "{spectrum:?} seed {seed}: {h}"
                );
                assert!((f.significant_height_m() / 0.5 - 1.0).abs() < 0.01);
            }
        }
    }

    #[test]
    fn components_follow_the_deep_water_dispersion_relation() {
        let s = sea(1.5, 8.0, Spectrum::Jonswap { gamma: 3.3 }, 5);
        let f = WaveField::new(&s, G).unwrap();
        let wp = 2.0 * PI / 8.0;
        let mut last = 0.0;
        for c in &f.components {
            assert_eq!(c.k, c.omega * c.omega / G);
            assert!(c.omega >= OMEGA_MIN_FACTOR * wp && c.omega <= OMEGA_MAX_FACTOR * wp);
            assert!(c.omega > last, "frequencies increase");
            assert!((0.0..2.0 * PI).contains(&c.phase));
            last = c.omega;
        }
        // Phase speed ω/k = g/ω: a 10 s wave travels at 15.6 m/s, wavelength 156 m.
        let w = 2.0 * PI / 10.0;
        let one = WaveField::from_components(&[(1.0, w, 0.0)], 0.0, G);
        let k = one.components[0].k;
        // Rounding: measured 1.8e-15 m/s; the wavelength 156.13 m is quoted to 0.005 m.
        assert!((w / k - G / w).abs() < 8e-15);
        assert!((2.0 * PI / k - 156.13).abs() < 0.005);
        // The crest at t = 0 (ξ = 0) is at ξ = c t at time t (measured exact).
        let c = G / w;
        assert!((one.elevation(c * 3.0, 0.0, 3.0) - 1.0).abs() < 4.0 * f64::EPSILON);
    }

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
        // Rounding: measured 5.6e-17 and 1.1e-16.
        let s0 = speed(0.0, 1.3);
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
        // At the surface −w_down equals ∂η/∂t (kinematic condition), here ω a. The central
        // difference over ±1e-4 s is measured 4.3e-10 off; −w_down is ω a exactly.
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

    #[test]
    fn same_seed_same_bits_different_seed_differs() {
        let s = sea(0.8, 6.5, Spectrum::PiersonMoskowitz, 42);
        let f1 = WaveField::new(&s, G).unwrap();
        let f2 = WaveField::new(&s, G).unwrap();
        assert_eq!(f1, f2);
        let mut other = s;
        other.seed = 43;
        let f3 = WaveField::new(&other, G).unwrap();
        let mut differ = 0;
        for i in 0..100 {
            let t = i as f64 * 0.7;
            let (e1, e2, e3) = (
                f1.elevation(1.0, 2.0, t),
                f2.elevation(1.0, 2.0, t),
                f3.elevation(1.0, 2.0, t),
            );
            assert_eq!(e1.to_bits(), e2.to_bits());
            if e1.to_bits() != e3.to_bits() {
                differ += 1;
            }
        }
        assert_eq!(differ, 100);
        // Same Hs whatever the seed (equal-energy bins).
        assert!((f1.significant_height_m() - f3.significant_height_m()).abs() < 1e-12);
    }

    #[test]
    fn first_random_numbers_are_pinned() {
        // Guards the seeding, the stream, the draw order (jitter, then phase) and the
        // uniform conversion: the first component's phase for seed 0 is pinned bit for bit
        // (it involves only ChaCha8 output and exact arithmetic, no libm function). A change
        // of rand_chacha's output would show here.
        let f = WaveField::new(&sea(1.0, 6.0, Spectrum::PiersonMoskowitz, 0), G).unwrap();
        assert_eq!(f.components[0].phase.to_bits(), 0x4003_cff7_0251_d4b3);
        let mut rng = ChaCha8Rng::seed_from_u64(0);
        rng.set_stream(RNG_STREAM);
        let _jitter = uniform_01(&mut rng);
        assert_eq!(f.components[0].phase, 2.0 * PI * uniform_01(&mut rng));
    }

    #[test]
    fn calm_sea() {
        let f = WaveField::new(&sea(0.0, 6.0, Spectrum::PiersonMoskowitz, 1), G).unwrap();
        assert_eq!(f, WaveField::calm());
        assert_eq!(f.components(), 0);
        assert_eq!(f.significant_height_m(), 0.0);
        assert_eq!(f.elevation(1.0, 2.0, 3.0), 0.0);
        assert_eq!(f.orbital_velocity_ned(1.0, 2.0, 3.0, 4.0), [0.0, 0.0, 0.0]);
        assert_eq!(
            f.orbital_acceleration_ned(1.0, 2.0, 3.0, 4.0),
            [0.0, 0.0, 0.0]
        );
    }

    #[test]
    fn bad_parameters_are_named() {
        let ok = sea(1.0, 6.0, Spectrum::Jonswap { gamma: 3.3 }, 1);
        let msg = |s: SeaState, g: f64| WaveField::new(&s, g).unwrap_err().to_string();
        assert_eq!(
            msg(SeaState { hs_m: -1.0, ..ok }, G),
            "hs_m must be >= 0, got -1"
        );
        assert_eq!(
            msg(SeaState { tp_s: 0.0, ..ok }, G),
            "tp_s must be > 0, got 0"
        );
        assert_eq!(
            msg(SeaState { tp_s: -3.0, ..ok }, G),
            "tp_s must be > 0, got -3"
        );
        assert_eq!(
            msg(
                SeaState {
                    spectrum: Spectrum::Jonswap { gamma: 0.5 },
                    ..ok
                },
                G
            ),
            "gamma must be >= 1, got 0.5"
        );
        assert!(msg(
            SeaState {
                spectrum: Spectrum::Jonswap { gamma: 8.0 },
                ..ok
            },
            G
        )
        .starts_with("gamma must be <= 7"));
        assert_eq!(
            msg(
                SeaState {
                    components: 0,
                    ..ok
                },
                G
            ),
            "components must be >= 1, got 0"
        );
        assert_eq!(
            msg(
                SeaState {
                    hs_m: f64::NAN,
                    ..ok
                },
                G
            ),
            "hs_m must be finite, got NaN"
        );
        assert_eq!(
            msg(
                SeaState {
                    tp_s: f64::INFINITY,
                    ..ok
                },
                G
            ),
            "tp_s must be finite, got inf"
        );
        assert_eq!(
            msg(
                SeaState {
                    spectrum: Spectrum::Jonswap { gamma: f64::NAN },
                    ..ok
                },
                G
            ),
            "gamma must be finite, got NaN"
        );
        assert_eq!(
            msg(
                SeaState {
                    direction_rad: f64::NAN,
                    ..ok
                },
                G
            ),
            "direction_rad must be finite, got NaN"
        );
        assert_eq!(msg(ok, 0.0), "g must be > 0, got 0");
        assert_eq!(msg(ok, f64::NAN), "g must be finite, got NaN");
        // Calm seas still check the other parameters.
        assert!(WaveField::new(
            &SeaState {
                hs_m: 0.0,
                tp_s: -1.0,
                ..ok
            },
            G
        )
        .is_err());
        assert!(matches!(
            WaveField::new(&SeaState { hs_m: -0.1, ..ok }, G),
            Err(WaveError::OutOfRange {
                parameter: "hs_m",
                ..
            })
        ));
    }
}
