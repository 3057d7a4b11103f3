//! The scenario's `[sensors]` (profile and per-channel overrides, SI inside) and
//! `[estimator]`.

use std::path::Path;

use super::file::{EstimatorFile, SensorProfile, SensorsFile};
use crate::error::{InputError, Result};
use crate::input::Checker;
use crate::navigation::estimation::EstimatorConfig;
use crate::navigation::sensors::SensorConfig;

/// `[sensors]`: `None` when absent or disabled (perfect sensing).
pub(super) fn sensors(
    c: &Checker,
    path: &Path,
    file: Option<&SensorsFile>,
) -> Result<Option<SensorConfig>> {
    let sensors = match file {
        Some(sf) if sf.enabled => {
            let mut cfg = match sf.profile.unwrap_or_default() {
                SensorProfile::Typical => SensorConfig::typical(),
                SensorProfile::Perfect => SensorConfig::perfect(),
            };
            // Angles in the file are degrees (deg, deg/s), the rest SI.
            let deg = std::f64::consts::PI / 180.0;
            for (name, file, ch, scale) in [
                ("depth", &sf.depth, &mut cfg.depth, 1.0),
                ("attitude", &sf.attitude, &mut cfg.attitude, deg),
                ("heading", &sf.heading, &mut cfg.heading, deg),
                ("gyro", &sf.gyro, &mut cfg.gyro, deg),
                ("dvl", &sf.dvl, &mut cfg.dvl, 1.0),
            ] {
                if let Some(cf) = file {
                    let k = |n: &str| format!("sensors.{name}.{n}");
                    if let Some(v) = cf.rate_hz {
                        ch.rate_hz = c.range(&k("rate_hz"), v, 1e-3, 1e4)?;
                    }
                    if let Some(v) = cf.noise_sigma {
                        ch.noise_sigma = c.range(&k("noise_sigma"), v, 0.0, 1e3)? * scale;
                    }
                    if let Some(v) = cf.bias_sigma {
                        ch.bias_sigma = c.range(&k("bias_sigma"), v, 0.0, 1e3)? * scale;
                    }
                    if let Some(v) = cf.bias_drift_sigma {
                        ch.bias_drift_sigma = c.range(&k("bias_drift_sigma"), v, 0.0, 1e3)? * scale;
                    }
                }
            }
            if let Err(err) = cfg.validate() {
                return Err(InputError::invalid(
                    path,
                    "sensors",
                    crate::input::shorten_numbers(&err.to_string()),
                )
                .into());
            }
            Some(cfg)
        }
        _ => None,
    };
    Ok(sensors)
}

/// `[estimator]` over the defaults of [`EstimatorConfig`].
pub(super) fn estimator(c: &Checker, file: Option<&EstimatorFile>) -> Result<EstimatorConfig> {
    let mut estimator = EstimatorConfig::default();
    if let Some(ef) = file {
        if let Some(v) = ef.process_noise_scale {
            estimator.process_noise_scale = c.positive("estimator.process_noise_scale", v)?;
        }
    }
    Ok(estimator)
}
