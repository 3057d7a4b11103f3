//! The data side of a panel: drawable runs of a series (non-finite points, and x ≤ 0 on a
//! log axis, break a line), clipping at a fixed y range (cutting exactly at the bound,
//! interpolating in log10 x on log axes), the automatic axis ranges and clean tick labels.

use super::Series;

/// How the x axis of a panel is mapped.
#[derive(Clone, Copy)]
pub(super) struct Axes {
    pub(super) x: (f64, f64),
    pub(super) y: (f64, f64),
    pub(super) log_x: bool,
}

impl Axes {
    /// Position in the plotting area as fractions (0..1, y upwards).
    pub(super) fn frac(&self, p: (f64, f64)) -> (f64, f64) {
        let u = if self.log_x {
            (p.0.log10() - self.x.0.log10()) / (self.x.1.log10() - self.x.0.log10())
        } else {
            (p.0 - self.x.0) / (self.x.1 - self.x.0)
        };
        let v = (p.1 - self.y.0) / (self.y.1 - self.y.0);
        (u, v)
    }
}

/// Split a series into drawable runs: non-finite points (and x ≤ 0 on log-x) break it.
pub(super) fn finite_runs(s: &Series, log_x: bool) -> Vec<Vec<(f64, f64)>> {
    let mut runs = Vec::new();
    let mut cur: Vec<(f64, f64)> = Vec::new();
    for (&x, &y) in s.x.iter().zip(&s.y) {
        let ok = x.is_finite() && y.is_finite() && (!log_x || x > 0.0);
        if ok {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// Clip runs to `lo <= y <= hi`, cutting lines exactly at the bounds
/// (interpolating in log10(x) on log axes so the cut lies on the drawn line).
pub(super) fn clip_runs(
    runs: Vec<Vec<(f64, f64)>>,
    lo: f64,
    hi: f64,
    log_x: bool,
) -> Vec<Vec<(f64, f64)>> {
    let inside = |y: f64| y >= lo && y <= hi;
    let fwd = |x: f64| if log_x { x.log10() } else { x };
    let inv = |u: f64| if log_x { 10f64.powf(u) } else { u };
    let mut out = Vec::new();
    for run in runs {
        if run.len() == 1 {
            if inside(run[0].1) {
                out.push(run);
            }
            continue;
        }
        let mut cur: Vec<(f64, f64)> = Vec::new();
        let mut flush = |cur: &mut Vec<(f64, f64)>| {
            if cur.len() >= 2 {
                out.push(std::mem::take(cur));
            } else {
                cur.clear();
            }
        };
        for w in run.windows(2) {
            let (p, q) = (w[0], w[1]);
            let dy = q.1 - p.1;
            let (mut t0, mut t1) = (0.0_f64, 1.0_f64);
            if dy == 0.0 {
                if !inside(p.1) {
                    flush(&mut cur);
                    continue;
                }
            } else {
                let ta = (lo - p.1) / dy;
                let tb = (hi - p.1) / dy;
                t0 = t0.max(ta.min(tb));
                t1 = t1.min(ta.max(tb));
                if t0 > t1 {
                    flush(&mut cur);
                    continue;
                }
            }
            let at = |t: f64| -> (f64, f64) {
                if t <= 0.0 {
                    p
                } else if t >= 1.0 {
                    q
                } else {
                    let u = fwd(p.0) + t * (fwd(q.0) - fwd(p.0));
                    (inv(u), (p.1 + t * dy).clamp(lo, hi))
                }
            };
            if t0 > 0.0 || cur.is_empty() {
                flush(&mut cur);
                cur.push(at(t0));
            }
            cur.push(at(t1));
            if t1 < 1.0 {
                flush(&mut cur);
            }
        }
        flush(&mut cur);
    }
    out
}

/// Automatic range of values with 5 % padding; a degenerate span is widened.
pub(super) fn padded_range(lo: f64, hi: f64) -> (f64, f64) {
    let span = hi - lo;
    let (a, b) = if span > 0.0 && span.is_finite() {
        (lo - 0.05 * span, hi + 0.05 * span)
    } else {
        let pad = if lo == 0.0 { 1.0 } else { 0.1 * lo.abs() };
        (lo - pad, hi + pad)
    };
    if a.is_finite() && b.is_finite() && a < b {
        (a, b)
    } else {
        (lo.min(-1.0), hi.max(1.0))
    }
}

/// Linear x range: the data extent (no padding: time axes start at the data).
pub(super) fn linear_x_range(lo: f64, hi: f64) -> (f64, f64) {
    if hi > lo && (hi - lo).is_finite() {
        (lo, hi)
    } else {
        padded_range(lo, hi)
    }
}

/// Log x range: the data extent widened to whole decades, plus a hair so the
/// end decades get their ticks despite rounding.
pub(super) fn log_x_range(lo: f64, hi: f64) -> (f64, f64) {
    let mut a = 10f64.powf(lo.log10().floor());
    let mut b = 10f64.powf(hi.log10().ceil());
    if a >= b {
        a /= 10.0;
        b *= 10.0;
    }
    if !(a > 0.0 && b.is_finite()) {
        return (1e-3, 1e3);
    }
    (a * (1.0 - 1e-9), b * (1.0 + 1e-9))
}

/// Trim a fixed-point number's trailing zeros ("2.500" → "2.5", "3.000" → "3").
fn trim_fixed(mut s: String) -> String {
    if s.contains('.') {
        while s.ends_with('0') {
            s.pop();
        }
        if s.ends_with('.') {
            s.pop();
        }
    }
    if s == "-0" {
        s = "0".to_string();
    }
    s
}

/// Tick label for a linear axis spanning `span`: enough decimals to tell
/// ticks apart, no float noise.
pub(super) fn linear_tick(v: f64, span: f64) -> String {
    let mag = if span > 0.0 && span.is_finite() {
        span.log10().floor()
    } else {
        0.0
    };
    let decimals = (3.0 - mag).clamp(0.0, 12.0) as usize;
    trim_fixed(format!("{v:.decimals$}"))
}

/// Tick label for a log axis (ticks are at decades).
pub(super) fn log_tick(v: f64) -> String {
    if !v.is_finite() || v <= 0.0 {
        return format!("{v}");
    }
    let mag = v.log10().round();
    if !(-4.0..6.0).contains(&mag) {
        let mantissa = v / 10f64.powf(mag);
        return format!("{}e{}", trim_fixed(format!("{mantissa:.2}")), mag as i32);
    }
    let decimals = (3.0 - v.log10().floor()).clamp(0.0, 12.0) as usize;
    trim_fixed(format!("{v:.decimals$}"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clipping_cuts_at_bounds() {
        let runs = vec![vec![(0.0, 0.0), (1.0, 2.0), (2.0, 0.0)]];
        let out = clip_runs(runs, -1.0, 1.0, false);
        assert_eq!(
            out,
            vec![vec![(0.0, 0.0), (0.5, 1.0)], vec![(1.5, 1.0), (2.0, 0.0)]]
        );
    }

    #[test]
    fn tick_labels_are_clean() {
        assert_eq!(linear_tick(0.30000000000000004, 1.0), "0.3");
        assert_eq!(linear_tick(-0.0, 1.0), "0");
        assert_eq!(linear_tick(15.0, 20.0), "15");
        assert_eq!(log_tick(0.0010000000000000002), "0.001");
        assert_eq!(log_tick(100.00000000000001), "100");
        assert_eq!(log_tick(1e7), "1e7");
    }
}
