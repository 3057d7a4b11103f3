//! The scenario's `[environment]`: current (steady, Gauss–Markov variation, depth shear) and
//! waves, checked against their models' own rules without building them (the runner builds
//! them once per run, with the run's seed).

use std::path::Path;

use super::file::{EnvironmentFile, SpectrumName};
use super::Environment;
use crate::environment::current::{CurrentConfig, GaussMarkov};
use crate::environment::waves::{SeaState, Spectrum};
use crate::error::{InputError, Result};
use crate::input::{shorten_numbers, Checker};

use super::HEADING_MAX_DEG;

/// The largest significant wave height, m (beyond the highest sea states recorded).
pub const HS_MAX_M: f64 = 20.0;
/// The range of the peak period, s (lake chop to long ocean swell).
pub const TP_RANGE_S: (f64, f64) = (1.0, 30.0);

/// Check `[environment]`; `seed` is the scenario's, `g_mps2` the vehicle's gravity.
pub(super) fn parse(
    c: &Checker,
    path: &Path,
    e: &EnvironmentFile,
    seed: u64,
    g_mps2: f64,
) -> Result<Environment> {
    let speed = c.range(
        "environment.current_speed_mps",
        e.current_speed_mps,
        0.0,
        5.0,
    )?;
    let dir_rad = c
        .range(
            "environment.current_direction_deg",
            e.current_direction_deg,
            -HEADING_MAX_DEG,
            HEADING_MAX_DEG,
        )?
        .to_radians();
    let mut current = CurrentConfig::steady(speed, dir_rad);
    if let Some(v) = &e.current_variation {
        let k = |n: &str| format!("environment.current_variation.{n}");
        for (tau, sigma, name) in [
            (v.speed_tau_s, v.speed_sigma_mps, "speed_tau_s"),
            (v.direction_tau_s, v.direction_sigma_deg, "direction_tau_s"),
        ] {
            if tau.is_some() && sigma.is_none() {
                let sigma = if name == "speed_tau_s" {
                    "speed_sigma_mps"
                } else {
                    "direction_sigma_deg"
                };
                return Err(InputError::invalid(
                    path,
                    k(name),
                    format!(
                        "given without its sigma {}: no variation would be applied",
                        k(sigma)
                    ),
                )
                .into());
            }
        }
        if let Some(sig) = v.speed_sigma_mps {
            let tau = v.speed_tau_s.ok_or_else(|| {
                InputError::invalid(
                    path,
                    k("speed_tau_s"),
                    "missing: required with speed_sigma_mps",
                )
            })?;
            current.speed_variation = Some(GaussMarkov {
                sigma: c.range(&k("speed_sigma_mps"), sig, 0.0, 5.0)?,
                tau_s: c.positive(&k("speed_tau_s"), tau)?,
            });
        }
        if let Some(sig) = v.direction_sigma_deg {
            let tau = v.direction_tau_s.ok_or_else(|| {
                InputError::invalid(
                    path,
                    k("direction_tau_s"),
                    "missing: required with direction_sigma_deg",
                )
            })?;
            current.direction_variation = Some(GaussMarkov {
                sigma: c
                    .range(&k("direction_sigma_deg"), sig, 0.0, 180.0)?
                    .to_radians(),
                tau_s: c.positive(&k("direction_tau_s"), tau)?,
            });
        }
        let lo = c.range(
            &k("speed_min_mps"),
            v.speed_min_mps.unwrap_or(0.0),
            0.0,
            5.0,
        )?;
        let hi = match v.speed_max_mps {
            Some(h) => c.range(&k("speed_max_mps"), h, lo, 10.0)?,
            None => f64::INFINITY,
        };
        current.speed_bounds_mps = (lo, hi);
        current.shear_per_m =
            c.range(&k("shear_per_m"), v.shear_per_m.unwrap_or(0.0), -10.0, 10.0)?;
        current.reference_depth_m = c.range(
            &k("reference_depth_m"),
            v.reference_depth_m.unwrap_or(0.0),
            -10.0,
            11000.0,
        )?;
    }
    if speed < current.speed_bounds_mps.0 || speed > current.speed_bounds_mps.1 {
        return Err(InputError::invalid(
            path,
            "environment.current_speed_mps",
            format!(
                "{speed} m/s is outside environment.current_variation's bounds [speed_min_mps, speed_max_mps] = [{}, {}]",
                current.speed_bounds_mps.0, current.speed_bounds_mps.1
            ),
        )
        .into());
    }
    // Check it now, so a bad combination is an input error naming the file.
    if let Err(err) = current.validate() {
        return Err(InputError::invalid(
            path,
            "environment.current_variation",
            shorten_numbers(&err.to_string()),
        )
        .into());
    }
    let waves = match &e.waves {
        None => None,
        Some(w) => {
            let spectrum = match w.spectrum {
                SpectrumName::PiersonMoskowitz => Spectrum::PiersonMoskowitz,
                SpectrumName::Jonswap => Spectrum::Jonswap {
                    gamma: w.gamma.unwrap_or(3.3),
                },
            };
            let max = crate::environment::waves::MAX_COMPONENTS;
            if let Some(n) = w.components.filter(|n| *n > max) {
                return Err(InputError::invalid(
                    path,
                    "environment.waves.components",
                    format!(
                        "must be at most {max} (each plant step sums every component), got {n}"
                    ),
                )
                .into());
            }
            let k = |n: &str| format!("environment.waves.{n}");
            let sea = SeaState {
                hs_m: c.range(&k("hs_m"), w.hs_m, 0.0, HS_MAX_M)?,
                tp_s: c.range(&k("tp_s"), w.tp_s, TP_RANGE_S.0, TP_RANGE_S.1)?,
                spectrum,
                direction_rad: c
                    .range(
                        &k("direction_deg"),
                        w.direction_deg,
                        -HEADING_MAX_DEG,
                        HEADING_MAX_DEG,
                    )?
                    .to_radians(),
                components: w
                    .components
                    .unwrap_or(crate::environment::waves::DEFAULT_COMPONENTS),
                seed,
            };
            if let Err(err) = sea.validate(g_mps2) {
                use crate::environment::waves::WaveError;
                // The key of the parameter the model refused.
                let key = match &err {
                    WaveError::NotFinite { parameter, .. }
                    | WaveError::OutOfRange { parameter, .. } => match *parameter {
                        "direction_rad" => k("direction_deg"),
                        // The vehicle's gravity (checked on its file first).
                        "g" => "environment.waves".to_string(),
                        p => k(p),
                    },
                    WaveError::NoComponents(_) | WaveError::TooManyComponents(_) => k("components"),
                    WaveError::TooSteep { .. } => k("hs_m"),
                };
                let mut msg = shorten_numbers(&err.to_string());
                if matches!(err, WaveError::TooSteep { .. }) {
                    // Steepness is hs_m and tp_s together: name the other key in full too.
                    msg = msg.replace("tp_s", &k("tp_s"));
                }
                return Err(InputError::invalid(path, key, msg).into());
            }
            Some(sea)
        }
    };
    Ok(Environment { current, waves })
}
