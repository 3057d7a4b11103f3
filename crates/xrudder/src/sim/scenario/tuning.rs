//! The scenario's controller settings: Bryson-weight overrides, `[l1]`, `[mrac]`, `[pid]` and
//! `[smc]`. The L1
//! adaptation period `l1.ts_s` belongs to the run's [`crate::timing::Timing`], checked with the
//! other periods.

use std::path::Path;

use super::file::{ControllerOverrideFile, L1File, MracFile, PidFile, SmcFile};
use crate::design::l1::L1Config;
use crate::design::mrac::MracConfig;
use crate::error::{InputError, Result};
use crate::input::Checker;
use crate::vehicle::file::{horizontal_weights, roll_weights, vertical_weights};
use crate::vehicle::params::ControllerWeights;

/// The vehicle's weights `base` with the scenario's `[controller.*]` overrides.
pub(super) fn weights(
    c: &Checker,
    controller: &ControllerOverrideFile,
    base: ControllerWeights,
) -> Result<ControllerWeights> {
    let mut weights = base;
    if let Some(w) = &controller.vertical {
        weights.vertical = vertical_weights(c, "controller.vertical", w)?;
    }
    if let Some(w) = &controller.horizontal {
        weights.horizontal = horizontal_weights(c, "controller.horizontal", w)?;
    }
    if let Some(w) = &controller.roll {
        weights.roll = roll_weights(c, "controller.roll", w)?;
    }
    Ok(weights)
}

/// `[l1]` over the defaults of [`L1Config`] (its `ts_s` is set from the run's timing).
pub(super) fn l1(c: &Checker, path: &Path, l1_file: Option<&L1File>) -> Result<L1Config> {
    let mut l1 = L1Config::default();
    if let Some(l) = l1_file {
        if let Some(v) = l.bandwidth_radps {
            l1.bandwidth_radps = c.range(
                "l1.bandwidth_radps",
                v,
                crate::design::l1::BANDWIDTH_MIN_RADPS,
                crate::design::l1::BANDWIDTH_MAX_RADPS,
            )?;
        }
        if let Some(v) = l.filter_order {
            if v != 1 && v != 2 {
                return Err(InputError::invalid(
                    path,
                    "l1.filter_order",
                    format!("must be 1 or 2, got {v}"),
                )
                .into());
            }
            l1.filter_order = v;
        }
        if let Some(v) = l.filter_damping {
            l1.filter_damping = c.range("l1.filter_damping", v, 0.05, 5.0)?;
        }
        if let Some(v) = l.bum {
            l1.bum = v;
        }
        if let Some(v) = l.nmp {
            l1.nmp = v;
        }
        if let Some(v) = l.predictor {
            l1.predictor = v;
        }
        if let Some(v) = l.sigma_max {
            l1.sigma_max = c.positive("l1.sigma_max", v)?;
        }
    }
    Ok(l1)
}

/// `[mrac]` over the defaults of [`MracConfig`].
pub(super) fn mrac(c: &Checker, mrac_file: Option<&MracFile>) -> Result<MracConfig> {
    let mut mrac = MracConfig::default();
    if let Some(m) = mrac_file {
        if let Some(v) = m.gamma {
            mrac.gamma = c.range("mrac.gamma", v, 0.0, crate::design::mrac::GAMMA_MAX)?;
        }
        if let Some(v) = m.theta_max {
            mrac.theta_max = c.positive("mrac.theta_max", v)?;
        }
        if let Some(v) = m.epsilon {
            mrac.epsilon = c.range("mrac.epsilon", v, 1e-6, 10.0)?;
        }
    }
    Ok(mrac)
}

/// `[pid]` over the defaults of [`PidConfig`](crate::design::pid::PidConfig).
pub(super) fn pid(c: &Checker, file: Option<&PidFile>) -> Result<crate::design::pid::PidConfig> {
    use crate::design::pid as d;
    let mut cfg = d::PidConfig::default();
    if let Some(f) = file {
        if let Some(v) = f.bandwidth_radps {
            cfg.bandwidth_radps = Some(c.range(
                "pid.bandwidth_radps",
                v,
                d::BANDWIDTH_MIN_RADPS,
                d::BANDWIDTH_MAX_RADPS,
            )?);
        }
        if let Some(v) = f.separation {
            let (lo, hi) = d::SEPARATION_RANGE;
            cfg.separation = c.range("pid.separation", v, lo, hi)?;
        }
        if let Some(v) = f.damping {
            let (lo, hi) = d::DAMPING_RANGE;
            cfg.damping = c.range("pid.damping", v, lo, hi)?;
        }
    }
    Ok(cfg)
}

/// `[smc]` over the defaults of [`SmcConfig`](crate::design::smc::SmcConfig).
pub(super) fn smc(c: &Checker, file: Option<&SmcFile>) -> Result<crate::design::smc::SmcConfig> {
    use crate::design::pid::{BANDWIDTH_MAX_RADPS as HI, BANDWIDTH_MIN_RADPS as LO};
    let mut cfg = crate::design::smc::SmcConfig::default();
    if let Some(f) = file {
        if let Some(v) = f.lambda_radps {
            cfg.lambda_radps = Some(c.range("smc.lambda_radps", v, LO, HI)?);
        }
        if let Some(v) = f.reaching_radps {
            cfg.reaching_radps = Some(c.range("smc.reaching_radps", v, LO, HI)?);
        }
        if let Some(v) = f.switching_fraction {
            let (lo, hi) = crate::design::smc::SWITCHING_RANGE;
            cfg.switching_fraction = Some(c.range("smc.switching_fraction", v, lo, hi)?);
        }
        if let Some(v) = f.boundary_layer_radps {
            cfg.boundary_layer_radps = Some(c.range("smc.boundary_layer_radps", v, 1e-4, 10.0)?);
        }
    }
    Ok(cfg)
}
