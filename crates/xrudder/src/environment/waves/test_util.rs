//! Shared helpers of the wave unit tests: gravity, a sea state and the numerical energy of a
//! spectrum.

use std::f64::consts::PI;

use super::{spectral_density, SeaState, Spectrum};

pub(super) const G: f64 = 9.81;

pub(super) fn sea(hs: f64, tp: f64, spectrum: Spectrum, seed: u64) -> SeaState {
    SeaState::new(hs, tp, spectrum, 0.3, seed)
}

/// ∫ S dω over (0, ∞) by composite Simpson over [0.02 ω_p, 60 ω_p] (S is ≈ 0 below and
/// the tail above holds a fraction 1.25/60⁴ ≈ 1e-7).
pub(super) fn m0_numeric(spectrum: Spectrum, hs: f64, tp: f64) -> f64 {
    let wp = 2.0 * PI / tp;
    simpson(
        |w| spectral_density(spectrum, hs, tp, w),
        0.02 * wp,
        60.0 * wp,
        200_000,
    )
}

pub(super) fn simpson(f: impl Fn(f64) -> f64, a: f64, b: f64, n: usize) -> f64 {
    let h = (b - a) / n as f64;
    let mut s = f(a) + f(b);
    for i in 1..n {
        s += f(a + i as f64 * h) * if i % 2 == 1 { 4.0 } else { 2.0 };
    }
    s * h / 3.0
}
