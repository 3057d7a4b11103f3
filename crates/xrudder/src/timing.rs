//! The one owner of time: the plant (RK4) step, the controller period T, the L1 adaptation
//! period Ts and the run's duration, checked together once.
//!
//! The rules: `1e-5 ≤ plant step ≤ 0.1 s`; `plant step ≤ T ≤ 10 s` and T a whole multiple of
//! the plant step; `1e-4 s ≤ Ts ≤ T` and T a whole multiple of Ts, with T/Ts dividing the
//! plant steps of a period (the runner calls the autopilot every Ts, and every call must fall
//! on a plant step); `1e-3 s ≤ duration ≤ 1e6 s`, a whole multiple of T. A period is "a
//! whole multiple" of a step when the ratio is within 1e-9 (relative) of an integer (1e-6 for
//! the duration, a count of periods). Ts defaults to T.
//!
//! Design uses [`check_adaptation`] for the L1 discretisation, the scenario reader
//! [`Timing::new`], the command line [`Timing::with_adaptation`]; each maps a
//! [`TimingError`]'s [`Quantity`] to its own key or flag.

use crate::input::short;

/// A time quantity of a run, for error messages (the scenario key or flag it comes from is the
/// caller's to name).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Quantity {
    /// The plant (RK4) step, `plant_dt_s`.
    PlantStep,
    /// The controller period T, `control_dt_s`.
    ControlPeriod,
    /// The L1 adaptation period Ts, `l1.ts_s`.
    AdaptationPeriod,
    /// The run's duration, `duration_s`.
    Duration,
}

impl Quantity {
    /// The scenario-file key of this quantity.
    pub fn key(self) -> &'static str {
        match self {
            Quantity::PlantStep => "plant_dt_s",
            Quantity::ControlPeriod => "control_dt_s",
            Quantity::AdaptationPeriod => "l1.ts_s",
            Quantity::Duration => "duration_s",
        }
    }
}

/// Why a set of periods is refused.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum TimingError {
    /// Outside its range (or not finite).
    #[error("must be within [{}, {}] s, got {} s", short(*.lo), short(*.hi), short(*.value))]
    Range {
        /// The quantity.
        quantity: Quantity,
        /// Lower bound, s.
        lo: f64,
        /// Upper bound, s.
        hi: f64,
        /// The value, s.
        value: f64,
    },
    /// Not a whole multiple of the step it must be built from.
    #[error("{what}")]
    NotMultiple {
        /// The quantity.
        quantity: Quantity,
        /// The rule, with the numbers.
        what: String,
    },
}

impl TimingError {
    /// The quantity the error is about.
    pub fn quantity(&self) -> Quantity {
        match self {
            TimingError::Range { quantity, .. } | TimingError::NotMultiple { quantity, .. } => {
                *quantity
            }
        }
    }
}

/// Bounds of the plant step, s.
pub const PLANT_DT_RANGE_S: (f64, f64) = (1e-5, 0.1);
/// Upper bound of the controller period, s.
pub const CONTROL_DT_MAX_S: f64 = 10.0;
/// Lower bound of the adaptation period, s.
pub const ADAPT_DT_MIN_S: f64 = 1e-4;
/// Bounds of the duration, s.
pub const DURATION_RANGE_S: (f64, f64) = (1e-3, 1e6);

/// Checked periods of a run.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Timing {
    /// Plant (RK4) step, s.
    pub plant_dt_s: f64,
    /// Controller period T, s.
    pub control_dt_s: f64,
    /// L1 adaptation period Ts, s (the autopilot is called every Ts; T for the other laws'
    /// designs, which run once per period).
    pub adapt_dt_s: f64,
    /// Duration, s.
    pub duration_s: f64,
}

fn range(quantity: Quantity, v: f64, lo: f64, hi: f64) -> Result<f64, TimingError> {
    if v.is_finite() && (lo..=hi).contains(&v) {
        Ok(v)
    } else {
        Err(TimingError::Range {
            quantity,
            lo,
            hi,
            value: v,
        })
    }
}

/// Whether `ratio` is within 1e-9 (relative) of an integer.
fn whole(ratio: f64) -> bool {
    (ratio - ratio.round()).abs() <= 1e-9 * ratio
}

/// Check an adaptation period Ts against the controller period T: Ts positive, T a whole
/// multiple of it (T/Ts ≥ 1). Returns T/Ts.
pub fn check_adaptation(control_dt_s: f64, adapt_dt_s: f64) -> Result<usize, TimingError> {
    let ratio = control_dt_s / adapt_dt_s;
    if !(adapt_dt_s > 0.0 && adapt_dt_s.is_finite()) || ratio < 1.0 - 1e-9 || !whole(ratio) {
        return Err(TimingError::NotMultiple {
            quantity: Quantity::AdaptationPeriod,
            what: format!(
                "the controller period T = {} s must be a whole multiple of Ts = {} s",
                short(control_dt_s),
                short(adapt_dt_s)
            ),
        });
    }
    Ok(ratio.round() as usize)
}

impl Timing {
    /// Check the periods together. `adapt_dt_s = None` means Ts = T.
    pub fn new(
        plant_dt_s: f64,
        control_dt_s: f64,
        adapt_dt_s: Option<f64>,
        duration_s: f64,
    ) -> Result<Timing, TimingError> {
        let duration_s = range(
            Quantity::Duration,
            duration_s,
            DURATION_RANGE_S.0,
            DURATION_RANGE_S.1,
        )?;
        let plant_dt_s = range(
            Quantity::PlantStep,
            plant_dt_s,
            PLANT_DT_RANGE_S.0,
            PLANT_DT_RANGE_S.1,
        )?;
        let control_dt_s = range(
            Quantity::ControlPeriod,
            control_dt_s,
            plant_dt_s,
            CONTROL_DT_MAX_S,
        )?;
        if !whole(control_dt_s / plant_dt_s) {
            return Err(TimingError::NotMultiple {
                quantity: Quantity::ControlPeriod,
                what: format!(
                    "must be a whole multiple of plant_dt_s ({} s), got {} s",
                    short(plant_dt_s),
                    short(control_dt_s)
                ),
            });
        }
        let periods = duration_s / control_dt_s;
        if (periods - periods.round()).abs() > 1e-6 * periods.max(1.0) {
            return Err(TimingError::NotMultiple {
                quantity: Quantity::Duration,
                what: format!(
                    "must be a whole multiple of control_dt_s ({} s), got {} s",
                    short(control_dt_s),
                    short(duration_s)
                ),
            });
        }
        let t = Timing {
            plant_dt_s,
            control_dt_s,
            adapt_dt_s: control_dt_s,
            duration_s,
        };
        match adapt_dt_s {
            Some(ts) => t.with_adaptation(ts),
            None => Ok(t),
        }
    }

    /// The same periods with the adaptation period Ts = `adapt_dt_s`: within
    /// [1e-4 s, T], T a whole multiple of it, and T/Ts dividing the plant steps of a period.
    pub fn with_adaptation(mut self, adapt_dt_s: f64) -> Result<Timing, TimingError> {
        range(
            Quantity::AdaptationPeriod,
            adapt_dt_s,
            ADAPT_DT_MIN_S,
            self.control_dt_s,
        )?;
        let calls = check_adaptation(self.control_dt_s, adapt_dt_s)?;
        let steps = self.plant_steps_per_period();
        if !steps.is_multiple_of(calls) {
            return Err(TimingError::NotMultiple {
                quantity: Quantity::AdaptationPeriod,
                what: format!(
                    "Ts = {} s: the {calls} calls per controller period must divide its {steps} plant steps (plant_dt_s = {} s)",
                    short(adapt_dt_s),
                    short(self.plant_dt_s)
                ),
            });
        }
        self.adapt_dt_s = adapt_dt_s;
        Ok(self)
    }

    /// Plant steps per controller period, T / plant step.
    pub fn plant_steps_per_period(&self) -> usize {
        (self.control_dt_s / self.plant_dt_s).round() as usize
    }

    /// Autopilot calls per controller period, T / Ts.
    pub fn calls_per_period(&self) -> usize {
        (self.control_dt_s / self.adapt_dt_s).round().max(1.0) as usize
    }

    /// Controller periods in the run, duration / T (the log has one more row, at t = 0).
    pub fn periods(&self) -> usize {
        (self.duration_s / self.control_dt_s).round() as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn counts_of_a_valid_timing() {
        let t = Timing::new(0.01, 0.1, Some(0.05), 60.0).unwrap();
        assert_eq!(t.plant_steps_per_period(), 10);
        assert_eq!(t.calls_per_period(), 2);
        assert_eq!(t.periods(), 600);
        let t = Timing::new(0.01, 0.05, None, 1.0).unwrap();
        assert_eq!(t.adapt_dt_s, 0.05, "Ts defaults to T");
        assert_eq!(t.calls_per_period(), 1);
    }

    #[test]
    fn each_rule_names_its_quantity() {
        let q = |r: Result<Timing, TimingError>| r.unwrap_err().quantity();
        assert_eq!(q(Timing::new(0.2, 0.4, None, 10.0)), Quantity::PlantStep);
        assert_eq!(
            q(Timing::new(0.01, 0.015, None, 10.0)),
            Quantity::ControlPeriod
        );
        assert_eq!(q(Timing::new(0.01, 0.1, None, 10.05)), Quantity::Duration);
        assert_eq!(
            q(Timing::new(0.01, 0.1, Some(0.2), 10.0)),
            Quantity::AdaptationPeriod
        );
        assert_eq!(
            q(Timing::new(0.01, 0.1, Some(0.03), 10.0)),
            Quantity::AdaptationPeriod
        );
        // 0.1 / 0.025 = 4 calls do not divide 5 plant steps of 0.02 s.
        assert_eq!(
            q(Timing::new(0.02, 0.1, Some(0.025), 10.0)),
            Quantity::AdaptationPeriod
        );
        assert_eq!(
            q(Timing::new(f64::NAN, 0.1, None, 10.0)),
            Quantity::PlantStep
        );
        assert!(check_adaptation(0.1, 0.0).is_err());
        assert_eq!(check_adaptation(0.1, 0.025).unwrap(), 4);
    }
}
