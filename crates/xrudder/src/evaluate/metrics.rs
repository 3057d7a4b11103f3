//! Performance metrics of a run (defined in `docs/metrics.md`).
//!
//! For each channel (heading, depth) the *step* is the last change of its command in the
//! run: it starts at t0 with size Δ = target − previous command.
//! - overshoot: max over t ≥ t0 of sign(Δ)·(y − target), at least 0 (0 if Δ = 0);
//! - settling: the time after t0 of the last entry into the band |y − target| ≤ 5 % |Δ|
//!   (0 if Δ = 0 or the output never leaves the band; NaN if it ends outside the band);
//! - steady error: mean of y − target over the last 10 % of the run (signed);
//! - max deviation: max |y − target| after t0 + settling (over the whole run if Δ = 0; NaN
//!   if it never settles).
//!
//! Heading differences are wrapped to (−180°, 180°].

use serde::Serialize;

use crate::sim::log::Log;

/// Step-response figures of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct StepMetrics {
    /// Overshoot beyond the target, in the signal's unit.
    pub overshoot: f64,
    /// Settling time after the step, s.
    pub settling_s: f64,
    /// Mean error over the last 10 % of the run.
    pub steady_error: f64,
    /// Largest |error| after settling.
    pub max_deviation: f64,
}

fn wrap180(x: f64) -> f64 {
    let mut v = x % 360.0;
    if v > 180.0 {
        v -= 360.0;
    } else if v <= -180.0 {
        v += 360.0;
    }
    v
}

/// Step metrics of `y` against its command `cmd` (same length as `t`); `angle` wraps the
/// error to (−180°, 180°].
pub fn step_metrics(t: &[f64], y: &[f64], cmd: &[f64], angle: bool) -> StepMetrics {
    let n = t.len().min(y.len()).min(cmd.len());
    if n == 0 {
        return StepMetrics {
            overshoot: f64::NAN,
            settling_s: f64::NAN,
            steady_error: f64::NAN,
            max_deviation: f64::NAN,
        };
    }
    let err = |i: usize| {
        let e = y[i] - cmd[n - 1];
        if angle {
            wrap180(e)
        } else {
            e
        }
    };
    // Last change of the command.
    let mut k0 = 0usize;
    for i in 1..n {
        if (cmd[i] - cmd[i - 1]).abs() > 1e-12 {
            k0 = i;
        }
    }
    let delta = if k0 > 0 {
        let d = cmd[n - 1] - cmd[k0 - 1];
        if angle {
            wrap180(d)
        } else {
            d
        }
    } else {
        0.0
    };
    let t0 = t[k0];
    let overshoot = if delta != 0.0 {
        (k0..n)
            .map(|i| delta.signum() * err(i))
            .fold(0.0f64, f64::max)
    } else {
        0.0
    };
    let band = 0.05 * delta.abs();
    let mut settle_idx = k0;
    if delta != 0.0 {
        for i in k0..n {
            if err(i).abs() > band {
                settle_idx = (i + 1).min(n - 1);
            }
        }
    }
    let settled = delta == 0.0 || err(n - 1).abs() <= band;
    let settling_s = if delta == 0.0 {
        0.0
    } else if settled {
        t[settle_idx] - t0
    } else {
        f64::NAN
    };
    let from = if delta == 0.0 { 0 } else { settle_idx };
    let max_deviation = if settled {
        (from..n).map(|i| err(i).abs()).fold(0.0f64, f64::max)
    } else {
        f64::NAN
    };
    let tail = (n / 10).max(1);
    let steady_error = (n - tail..n).map(err).sum::<f64>() / tail as f64;
    StepMetrics {
        overshoot,
        settling_s,
        steady_error,
        max_deviation,
    }
}

/// Root mean square.
pub fn rms(x: &[f64]) -> f64 {
    if x.is_empty() {
        return f64::NAN;
    }
    (x.iter().map(|v| v * v).sum::<f64>() / x.len() as f64).sqrt()
}

/// Total variation `Σ |x[i] − x[i−1]|`.
pub fn total_variation(x: &[f64]) -> f64 {
    x.windows(2).map(|w| (w[1] - w[0]).abs()).sum()
}

/// The metrics of one run (the keys of `metrics.json`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct Metrics {
    /// Heading overshoot, deg.
    pub heading_overshoot_deg: f64,
    /// Heading settling time (±5 % of the step), s.
    pub heading_settling_s: f64,
    /// Mean heading error over the last 10 % of the run, deg.
    pub heading_steady_error_deg: f64,
    /// Largest |heading error| after settling, deg.
    pub heading_max_deviation_deg: f64,
    /// Depth overshoot, m.
    pub depth_overshoot_m: f64,
    /// Depth settling time, s.
    pub depth_settling_s: f64,
    /// Mean depth error over the last 10 % of the run, m.
    pub depth_steady_error_m: f64,
    /// Largest |depth error| after settling, m.
    pub depth_max_deviation_m: f64,
    /// Largest |pitch|, deg.
    pub pitch_max_deg: f64,
    /// RMS of the X-rudder's virtual commands, √(mean(δr² + δs²)), deg.
    pub rudder_rms_deg: f64,
    /// Σ |Δδr| + Σ |Δδs| over the run (virtual commands, one sample per control step), deg.
    pub rudder_total_variation_deg: f64,
    /// Σ |Δδ_i| over the four fin commands, deg.
    pub fin_total_variation_deg: f64,
    /// Mean speed through the water, m/s.
    pub mean_speed_mps: f64,
    /// Lowest speed, m/s.
    pub min_speed_mps: f64,
    /// Largest |depth error| from the first fin fault on (NaN without faults), m.
    pub depth_max_deviation_after_fault_m: f64,
    /// Largest |heading error| from the first fin fault on (NaN without faults), deg.
    pub heading_max_deviation_after_fault_deg: f64,
}

fn column(log: &Log, name: &str) -> Vec<f64> {
    log.column(name).unwrap_or_default()
}

/// Metrics of a run log; `fault_time_s` is the time of the first fin fault, if any.
pub fn metrics(log: &Log, fault_time_s: Option<f64>) -> Metrics {
    let t = column(log, "time_s");
    let h = column(log, "heading_deg");
    let hc = column(log, "heading_cmd_deg");
    let d = column(log, "depth_m");
    let dc = column(log, "depth_cmd_m");
    let hm = step_metrics(&t, &h, &hc, true);
    let dm = step_metrics(&t, &d, &dc, false);
    let pitch = column(log, "pitch_deg");
    let dr = column(log, "delta_r_deg");
    let ds = column(log, "delta_s_deg");
    let both: Vec<f64> = dr
        .iter()
        .zip(&ds)
        .map(|(a, b)| (a * a + b * b).sqrt())
        .collect();
    let speed = column(log, "speed_mps");
    let mut fin_tv = 0.0;
    for f in ["fin1_deg", "fin2_deg", "fin3_deg", "fin4_deg"] {
        fin_tv += total_variation(&column(log, f));
    }
    let after = |y: &[f64], c: &[f64], angle: bool| match fault_time_s {
        Some(tf) => t
            .iter()
            .zip(y.iter().zip(c))
            .filter(|(t, _)| **t >= tf - 1e-9)
            .map(|(_, (y, c))| {
                let e = y - c;
                if angle {
                    wrap180(e).abs()
                } else {
                    e.abs()
                }
            })
            .fold(0.0f64, f64::max),
        None => f64::NAN,
    };
    Metrics {
        heading_overshoot_deg: hm.overshoot,
        heading_settling_s: hm.settling_s,
        heading_steady_error_deg: hm.steady_error,
        heading_max_deviation_deg: hm.max_deviation,
        depth_overshoot_m: dm.overshoot,
        depth_settling_s: dm.settling_s,
        depth_steady_error_m: dm.steady_error,
        depth_max_deviation_m: dm.max_deviation,
        pitch_max_deg: pitch.iter().map(|p| p.abs()).fold(0.0, f64::max),
        rudder_rms_deg: rms(&both),
        rudder_total_variation_deg: total_variation(&dr) + total_variation(&ds),
        fin_total_variation_deg: fin_tv,
        mean_speed_mps: if speed.is_empty() {
            f64::NAN
        } else {
            speed.iter().sum::<f64>() / speed.len() as f64
        },
        min_speed_mps: speed.iter().copied().fold(f64::INFINITY, f64::min),
        depth_max_deviation_after_fault_m: after(&d, &dc, false),
        heading_max_deviation_after_fault_deg: after(&h, &hc, true),
    }
}

/// The metric names, in the order of [`Metrics::values`].
pub const METRIC_NAMES: &[&str] = &[
    "heading_overshoot_deg",
    "heading_settling_s",
    "heading_steady_error_deg",
    "heading_max_deviation_deg",
    "depth_overshoot_m",
    "depth_settling_s",
    "depth_steady_error_m",
    "depth_max_deviation_m",
    "pitch_max_deg",
    "rudder_rms_deg",
    "rudder_total_variation_deg",
    "fin_total_variation_deg",
    "mean_speed_mps",
    "min_speed_mps",
    "depth_max_deviation_after_fault_m",
    "heading_max_deviation_after_fault_deg",
];

impl Metrics {
    /// The values in the order of [`METRIC_NAMES`].
    pub fn values(&self) -> [f64; 16] {
        [
            self.heading_overshoot_deg,
            self.heading_settling_s,
            self.heading_steady_error_deg,
            self.heading_max_deviation_deg,
            self.depth_overshoot_m,
            self.depth_settling_s,
            self.depth_steady_error_m,
            self.depth_max_deviation_m,
            self.pitch_max_deg,
            self.rudder_rms_deg,
            self.rudder_total_variation_deg,
            self.fin_total_variation_deg,
            self.mean_speed_mps,
            self.min_speed_mps,
            self.depth_max_deviation_after_fault_m,
            self.heading_max_deviation_after_fault_deg,
        ]
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn grid(n: usize, dt: f64) -> Vec<f64> {
        (0..n).map(|i| i as f64 * dt).collect()
    }

    #[test]
    fn first_order_step_settles_at_tau_ln20_without_overshoot() {
        // Command steps 0 → 2 at t = 1 s; y = 2 (1 − e^{−(t−1)/τ}), τ = 3 s.
        let dt = 0.001;
        let t = grid(60_001, dt);
        let cmd: Vec<f64> = t
            .iter()
            .map(|t| if *t >= 1.0 { 2.0 } else { 0.0 })
            .collect();
        let y: Vec<f64> = t
            .iter()
            .map(|t| {
                if *t >= 1.0 {
                    2.0 * (1.0 - (-(t - 1.0) / 3.0).exp())
                } else {
                    0.0
                }
            })
            .collect();
        let m = step_metrics(&t, &y, &cmd, false);
        assert_eq!(m.overshoot, 0.0);
        assert!(
            (m.settling_s - 3.0 * 20f64.ln()).abs() < 2e-3,
            "{}",
            m.settling_s
        );
        assert!(m.steady_error.abs() < 1e-6 && m.steady_error <= 0.0);
        assert!(m.max_deviation <= 0.1 + 1e-9);
    }

    #[test]
    fn second_order_overshoot_matches_the_damping_ratio() {
        // ζ = 0.3, ωn = 2: overshoot e^{−ζπ/√(1−ζ²)} = 37.2 % of the step.
        let (z, wn) = (0.3f64, 2.0f64);
        let wd = wn * (1.0 - z * z).sqrt();
        let t = grid(40_001, 0.001);
        let cmd = vec![1.0; t.len()];
        let mut cmd0 = cmd.clone();
        cmd0[0] = 0.0;
        let y: Vec<f64> = t
            .iter()
            .map(|t| {
                1.0 - (-z * wn * t).exp()
                    * ((wd * t).cos() + z / (1.0 - z * z).sqrt() * (wd * t).sin())
            })
            .collect();
        let m = step_metrics(&t, &y, &cmd0, false);
        let want = (-z * std::f64::consts::PI / (1.0 - z * z).sqrt()).exp();
        assert!(
            (m.overshoot - want).abs() < 1e-5,
            "{} vs {want}",
            m.overshoot
        );
        // Settling into ±5 %: envelope e^{−ζωn t}/√(1−ζ²) < 0.05 bounds it from above.
        let bound = -(0.05 * (1.0 - z * z).sqrt()).ln() / (z * wn);
        assert!(
            m.settling_s > 0.5 * bound && m.settling_s <= bound + 0.01,
            "{} vs {bound}",
            m.settling_s
        );
    }

    #[test]
    fn a_response_that_ends_outside_the_band_has_no_settling_time() {
        let t = grid(100, 0.1);
        let cmd: Vec<f64> = t.iter().map(|t| if *t > 1.0 { 1.0 } else { 0.0 }).collect();
        let y: Vec<f64> = t.iter().map(|t| if *t > 1.0 { 0.8 } else { 0.0 }).collect();
        let m = step_metrics(&t, &y, &cmd, false);
        assert!(m.settling_s.is_nan() && m.max_deviation.is_nan());
        assert!((m.steady_error + 0.2).abs() < 1e-12);
    }

    #[test]
    fn total_variation_and_rms_of_known_sequences() {
        assert_eq!(
            total_variation(&[0.0, 1.0, -1.0, 2.0, 2.0]),
            1.0 + 2.0 + 3.0
        );
        assert_eq!(total_variation(&[5.0]), 0.0);
        assert!((rms(&[3.0, -4.0]) - 12.5f64.sqrt()).abs() < 1e-15);
    }

    #[test]
    fn heading_errors_wrap() {
        // Command 350°, response crossing 0/360: errors are small, not ±360.
        let t = grid(5, 1.0);
        let cmd = vec![0.0, 350.0, 350.0, 350.0, 350.0];
        let y = vec![0.0, -5.0, -9.0, -10.0, -10.0];
        let m = step_metrics(&t, &y, &cmd, true);
        assert!(m.steady_error.abs() < 1e-9, "{}", m.steady_error);
        assert!(m.overshoot.abs() < 1e-9);
        assert!((m.settling_s - 2.0).abs() < 1e-12, "{}", m.settling_s);
    }
}
