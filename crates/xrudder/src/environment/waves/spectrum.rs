//! The one-sided wave spectra S(ω) the sea is drawn from: Pierson–Moskowitz and JONSWAP in
//! the Hs/Tp form of DNV-RP-C205 (2010) §3.5.5 and Fossen (2011), *Handbook of Marine Craft
//! Hydrodynamics and Motion Control*, §8.2 (see [`spectral_density`]).

use std::f64::consts::PI;

/// Largest JONSWAP peak-enhancement factor accepted: the normalisation
/// `A_γ = 1 − 0.287 ln γ` keeps m₀ within 2 % of Hs²/16 for 1 ≤ γ ≤ 7 (it is 7 % low at
/// γ = 10 and turns negative at γ ≈ 32.6).
pub const GAMMA_MAX: f64 = 7.0;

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
/// γ = 3.3 and within 2 % for γ ≤ 7;
/// [`WaveField::significant_height_m`](super::WaveField::significant_height_m) reports the
/// value actually generated.
///
/// Returns 0 for `omega <= 0` (and NaN `omega`). The parameters are not validated here
/// ([`WaveField::new`](super::WaveField::new) does): e.g. `tp_s <= 0` gives a meaningless value.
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

#[cfg(test)]
mod tests {
    use super::super::test_util::m0_numeric;
    use super::*;

    #[test]
    fn pm_integral_is_hs2_over_16() {
        for (hs, tp) in [(0.5, 6.0), (2.0, 10.0), (4.0, 12.0)] {
            let m0 = m0_numeric(Spectrum::PiersonMoskowitz, hs, tp);
            let exact = hs * hs / 16.0;
            assert!(
                // The band [0.02, 60] ω_p misses 1.25/60⁴ ≈ 1e-7 of the energy (measured 9.6e-8).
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
}
