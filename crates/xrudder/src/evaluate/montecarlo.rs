//! Monte Carlo: one scenario run over many seeds (waves, current variation, sensor noise),
//! for each controller, on any number of threads: a seed-only campaign
//! ([`Campaign::seeds_only`]) flown on the campaigns' machinery and kept in memory. Every run
//! is seeded from its index alone and results are taken in index order, so the output is
//! bit-identical whatever the thread count.

use std::fmt::Write as _;

use crate::error::{Error, Result};
use crate::evaluate::campaign::execute::{nominal_designs, ordered, run_cell};
use crate::evaluate::campaign::results::Row;
use crate::evaluate::campaign::Campaign;
use crate::evaluate::metrics::{csv_field, push_metric, Metrics, METRIC_NAMES, N_METRICS};
use crate::sim::controllers::ControllerKind;
use crate::sim::scenario::Scenario;

/// One Monte Carlo case's result.
#[derive(Debug, Clone, PartialEq)]
pub struct Case {
    /// The seed of the run.
    pub seed: u64,
    /// The controller.
    pub kind: ControllerKind,
    /// Its metrics (of no meaning when the case failed).
    pub metrics: Metrics,
    /// Why the case failed (its controller's design was refused, or the run diverged), or
    /// `None` when it completed.
    pub failure: Option<String>,
    /// The run left its envelope or lost control (false for a refused design).
    pub lost_control: bool,
    /// The first envelope event of a lost run (time, reason).
    pub first_violation: Option<(f64, &'static str)>,
    /// The run's tracking was degraded (held off its command; false for a refused design).
    pub tracking_degraded: bool,
}

/// All cases, in (seed, controller) order.
#[derive(Debug, Clone)]
pub struct MonteCarlo {
    /// The cases.
    pub cases: Vec<Case>,
    /// Wall-clock time of the runs, s.
    pub wall_s: f64,
}

/// Most worker threads [`monte_carlo`] starts (the CLI refuses a larger `--threads`).
pub const MAX_THREADS: usize = 256;

/// Most seeds [`monte_carlo`] runs (the CLI refuses a larger `--runs`): a million seeds of a
/// one-minute scenario is days of computing, and every case is kept in memory.
pub const MAX_RUNS: usize = 1_000_000;

/// The worker threads [`monte_carlo`] starts for `threads` asked and `jobs` cases: no more
/// than there are cases, nor than [`MAX_THREADS`], and at least 1.
pub fn worker_threads(threads: usize, jobs: usize) -> usize {
    threads.min(jobs).clamp(1, MAX_THREADS)
}

/// Run `runs` seeds `base_seed, base_seed + 1, …` of `scn` for every controller in `kinds`
/// on [`worker_threads`]`(threads, runs × kinds)` threads.
///
/// A controller whose design is refused and a run that diverges are cases that failed, with
/// their reason ([`Case::failure`]); the others still run.
///
/// # Errors
///
/// A run that cannot start (trim, sensors, waves), more than [`MAX_RUNS`] seeds, or a worker
/// thread the system could not start.
pub fn monte_carlo(
    scn: &Scenario,
    kinds: &[ControllerKind],
    runs: usize,
    base_seed: u64,
    threads: usize,
) -> Result<MonteCarlo> {
    monte_carlo_with_progress(scn, kinds, runs, base_seed, threads, &|_, _| {})
}

/// [`monte_carlo`], calling `progress(done, total)` from the worker threads each time a case
/// has finished (`total` = runs × controllers; `done` counts up to it, in any order of the
/// cases).
///
/// # Errors
///
/// As [`monte_carlo`].
pub fn monte_carlo_with_progress(
    scn: &Scenario,
    kinds: &[ControllerKind],
    runs: usize,
    base_seed: u64,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
) -> Result<MonteCarlo> {
    let never = std::sync::atomic::AtomicBool::new(false);
    monte_carlo_until(scn, kinds, runs, base_seed, threads, progress, &never)
}

/// [`monte_carlo_with_progress`] that stops early once `stop` is set (by another thread: a
/// Ctrl-C watcher): no new case starts, the cases in flight finish, and it returns
/// [`Error::Stopped`].
///
/// # Errors
///
/// As [`monte_carlo`], and [`Error::Stopped`] when stopped.
pub fn monte_carlo_until(
    scn: &Scenario,
    kinds: &[ControllerKind],
    runs: usize,
    base_seed: u64,
    threads: usize,
    progress: &(dyn Fn(usize, usize) + Sync),
    stop: &std::sync::atomic::AtomicBool,
) -> Result<MonteCarlo> {
    if runs > MAX_RUNS {
        return Err(Error::Numerical(format!(
            "monte carlo: {runs} runs is more than the {MAX_RUNS} allowed"
        )));
    }
    // A seed-only campaign on the campaigns' machinery: cell k is (seed k / controllers,
    // controller k mod controllers), the order of the cases.
    let mut base = scn.clone();
    base.seed = base_seed;
    let camp = Campaign::seeds_only(&base, kinds, runs as u64);
    let designs = nominal_designs(&camp);
    let cells = camp.cells() as usize;
    let mut cases = Vec::with_capacity(cells);
    let t0 = std::time::Instant::now();
    ordered(
        cells,
        0,
        worker_threads(threads, cells),
        &|c| run_cell(&camp, &designs, c as u64),
        &mut |c, rows: Vec<Row>| {
            if stop.load(std::sync::atomic::Ordering::Relaxed) {
                return Err(Error::Stopped);
            }
            for r in rows {
                if r.failed.iter().any(|f| f == "cannot-run") {
                    return Err(Error::Numerical(r.reason));
                }
                let kind = camp.controllers[r.controller];
                let mut m = [f64::NAN; N_METRICS];
                m.copy_from_slice(&r.metrics[..N_METRICS]);
                let failure = r
                    .failed
                    .iter()
                    .any(|f| f == "design-refused" || f == "diverged")
                    .then_some(r.reason);
                cases.push(Case {
                    seed: r.seed,
                    kind,
                    metrics: Metrics::from_values(m),
                    failure,
                    lost_control: r.lost_control,
                    first_violation: r.first_violation,
                    tracking_degraded: r.tracking_degraded,
                });
            }
            progress(c + 1, cells);
            Ok(())
        },
    )
    .map_err(|e| match e {
        Error::Numerical(m) if !m.starts_with("cannot run") => {
            Error::Numerical(format!("monte carlo: {m}"))
        }
        e => e,
    })?;
    Ok(MonteCarlo {
        cases,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

pub use crate::evaluate::metrics::quantile;

impl MonteCarlo {
    /// The cases that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Case> {
        self.cases.iter().filter(|c| c.failure.is_some())
    }

    /// The completed cases that lost control.
    pub fn lost(&self) -> impl Iterator<Item = &Case> {
        self.cases
            .iter()
            .filter(|c| c.failure.is_none() && c.lost_control)
    }

    /// One row per case: seed, controller, every metric, `lost_control`, `first_violation`
    /// (`time_s reason`, empty if none) and `tracking_degraded`, then `status` (`completed`
    /// or `failed`) and `failure` (the reason; the metric cells of a failed case are empty).
    pub fn csv(&self) -> String {
        let mut s = String::from("seed,controller,");
        s.push_str(&METRIC_NAMES.join(","));
        s.push_str(",lost_control,first_violation,tracking_degraded,status,failure\n");
        for c in &self.cases {
            let _ = write!(s, "{},{}", c.seed, c.kind.name());
            let first = c
                .first_violation
                .map(|(t, r)| format!("{t} {r}"))
                .unwrap_or_default();
            let mut lost = String::new();
            let _ = write!(
                lost,
                ",{},{},{}",
                c.lost_control,
                csv_field(&first),
                c.tracking_degraded
            );
            match &c.failure {
                None => {
                    for v in c.metrics.values() {
                        push_metric(&mut s, v);
                    }
                    s.push_str(&lost);
                    s.push_str(",completed,\n");
                }
                Some(why) => {
                    s.push_str(&",".repeat(METRIC_NAMES.len()));
                    s.push_str(&lost);
                    let _ = writeln!(s, ",failed,{}", csv_field(why));
                }
            }
        }
        s
    }

    /// The statistics of one metric over one controller's cases.
    pub fn stats(&self, kind: ControllerKind, metric: usize) -> MetricStats {
        let mine = || self.cases.iter().filter(|c| c.kind == kind);
        let runs = mine().count();
        let failed = mine().filter(|c| c.failure.is_some()).count();
        let mut v: Vec<f64> = mine()
            .filter(|c| c.failure.is_none())
            .map(|c| c.metrics.values()[metric])
            .filter(|x| x.is_finite())
            .collect();
        v.sort_by(|a, b| a.total_cmp(b));
        let mean = if v.is_empty() {
            f64::NAN
        } else {
            v.iter().sum::<f64>() / v.len() as f64
        };
        MetricStats {
            runs,
            failed,
            n: v.len(),
            undefined: runs - failed - v.len(),
            mean,
            p5: quantile(&v, 0.05),
            p50: quantile(&v, 0.5),
            p95: quantile(&v, 0.95),
        }
    }

    /// Per controller and metric: over the completed runs where the metric is defined (`n`
    /// of them), the mean and the 5 %, 50 % and 95 % quantiles; then how many completed runs
    /// left it undefined, out of the completed runs, with what that means for the metric
    /// ([`undefined_meaning`]: `never settled: 200 / 200`). Failed runs are counted on the
    /// `FAILED` lines.
    pub fn summary(&self, kinds: &[ControllerKind]) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<38} {:<5} {:>7} {:>10} {:>10} {:>10} {:>10}  undefined",
            "metric", "ctrl", "n", "mean", "p5", "p50", "p95"
        );
        let num = |v: f64| {
            if v.is_finite() {
                format!("{v:>10.4}")
            } else {
                format!("{:>10}", "-")
            }
        };
        for (m, name) in METRIC_NAMES.iter().enumerate() {
            for k in kinds {
                let st = self.stats(*k, m);
                let _ = writeln!(
                    s,
                    "{name:<38} {:<5} {:>7} {} {} {} {}  {}: {} / {}",
                    k.name(),
                    st.n,
                    num(st.mean),
                    num(st.p5),
                    num(st.p50),
                    num(st.p95),
                    undefined_meaning(name),
                    st.undefined,
                    st.runs - st.failed
                );
            }
        }
        for k in kinds {
            let mut failed = self.failed().filter(|c| c.kind == *k);
            if let Some(first) = failed.next() {
                let n = 1 + failed.count();
                let all = self.cases.iter().filter(|c| c.kind == *k).count();
                let _ = writeln!(
                    s,
                    "FAILED {}: {n} of {all} runs (first, seed {}: {})",
                    k.name(),
                    first.seed,
                    first.failure.as_deref().unwrap_or_default()
                );
            }
        }
        for k in kinds {
            let completed = self
                .cases
                .iter()
                .filter(|c| c.kind == *k && c.failure.is_none())
                .count();
            let mut lost = self.lost().filter(|c| c.kind == *k);
            match lost.next() {
                Some(first) => {
                    let n = 1 + lost.count();
                    let (t, why) = first.first_violation.unwrap_or((f64::NAN, ""));
                    let _ = writeln!(
                        s,
                        "LOST CONTROL {}: {n} of {completed} completed runs (first, seed {}: {why} at t = {t:.2} s)",
                        k.name(),
                        first.seed
                    );
                }
                None => {
                    let _ = writeln!(
                        s,
                        "lost control {}: 0 of {completed} completed runs",
                        k.name()
                    );
                }
            }
            let degraded = self
                .cases
                .iter()
                .filter(|c| c.kind == *k && c.failure.is_none() && c.tracking_degraded)
                .count();
            let _ = writeln!(
                s,
                "{} {}: {degraded} of {completed} completed runs",
                if degraded > 0 {
                    "TRACKING DEGRADED"
                } else {
                    "degraded tracking"
                },
                k.name()
            );
        }
        s
    }

    /// `montecarlo-summary.csv`: one row per controller and metric: `controller`, `metric`,
    /// `runs` (cases of the controller), `failed` (of them), `n` (completed runs where the
    /// metric is defined: the statistics are over these), `undefined` (completed runs where
    /// it is not), `undefined_means` ([`undefined_meaning`]), then `mean`, `p5`, `p50`, `p95`
    /// (empty cells when `n` is 0).
    pub fn summary_csv(&self, kinds: &[ControllerKind]) -> String {
        let mut s = String::from(
            "controller,metric,runs,failed,n,undefined,undefined_means,mean,p5,p50,p95\n",
        );
        for k in kinds {
            for (m, name) in METRIC_NAMES.iter().enumerate() {
                let st = self.stats(*k, m);
                let _ = write!(
                    s,
                    "{},{name},{},{},{},{},{}",
                    k.name(),
                    st.runs,
                    st.failed,
                    st.n,
                    st.undefined,
                    undefined_meaning(name)
                );
                for v in [st.mean, st.p5, st.p50, st.p95] {
                    push_metric(&mut s, v);
                }
                s.push('\n');
            }
        }
        s
    }
}

/// One metric's statistics over one controller's Monte Carlo cases
/// ([`MonteCarlo::stats`]); `n + undefined + failed = runs`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MetricStats {
    /// The controller's cases.
    pub runs: usize,
    /// Cases that failed (design refused or run diverged): no metric at all.
    pub failed: usize,
    /// Completed cases where the metric is defined: the statistics are over these.
    pub n: usize,
    /// Completed cases where the metric is undefined.
    pub undefined: usize,
    /// Mean over the `n` defined values (NaN when `n` is 0).
    pub mean: f64,
    /// 5 % quantile (NaN when `n` is 0).
    pub p5: f64,
    /// Median (NaN when `n` is 0).
    pub p50: f64,
    /// 95 % quantile (NaN when `n` is 0).
    pub p95: f64,
}

/// What an undefined value of metric `name` means: `never settled` for the settling times
/// and the deviations after settling, `no fault` for the figures after a fin fault, `never
/// broached` for `broached_at_s`, `undefined` otherwise.
pub fn undefined_meaning(name: &str) -> &'static str {
    if name.ends_with("_settling_s")
        || name == "heading_max_deviation_deg"
        || name == "depth_max_deviation_m"
    {
        "never settled"
    } else if name.contains("_after_fault_") {
        "no fault"
    } else if name == "broached_at_s" {
        "never broached"
    } else {
        "undefined"
    }
}

#[cfg(test)]
mod tests {
    use super::{quantile, worker_threads, Case, MonteCarlo, MAX_THREADS};
    use crate::evaluate::metrics::{Metrics, METRIC_NAMES, N_METRICS};
    use crate::sim::controllers::ControllerKind;

    /// Four LQR cases: one failed, one that never settles in heading, two that settle in
    /// 10 s and 20 s; every other metric 1, `broached_at_s` undefined in all.
    fn cases() -> MonteCarlo {
        let idx = |n: &str| METRIC_NAMES.iter().position(|m| *m == n).unwrap();
        let case = |seed: u64, settling: f64, failure: Option<&str>| {
            let mut v = [1.0; N_METRICS];
            v[idx("heading_settling_s")] = settling;
            v[idx("broached_at_s")] = f64::NAN;
            Case {
                seed,
                kind: ControllerKind::Lqr,
                metrics: Metrics::from_values(v),
                failure: failure.map(str::to_string),
                // The case that never settles also left its envelope.
                lost_control: seed == 2,
                first_violation: (seed == 2).then_some((31.5, "heading error growing")),
                tracking_degraded: seed == 3,
            }
        };
        MonteCarlo {
            cases: vec![
                case(1, 10.0, None),
                case(2, f64::NAN, None),
                case(3, 20.0, None),
                case(4, f64::NAN, Some("diverged")),
            ],
            wall_s: 0.0,
        }
    }

    #[test]
    fn undefined_metrics_are_counted_not_dropped() {
        let mc = cases();
        let settling = METRIC_NAMES
            .iter()
            .position(|m| *m == "heading_settling_s")
            .unwrap();
        let st = mc.stats(ControllerKind::Lqr, settling);
        assert_eq!((st.runs, st.failed, st.n, st.undefined), (4, 1, 2, 1));
        assert_eq!((st.mean, st.p50), (15.0, 15.0));
        let text = mc.summary(&[ControllerKind::Lqr]);
        let line = |name: &str| {
            text.lines()
                .find(|l| l.starts_with(&format!("{name} ")))
                .unwrap_or_else(|| panic!("{name}: {text}"))
                .to_string()
        };
        let l = line("heading_settling_s");
        assert!(l.ends_with("never settled: 1 / 3"), "{l}");
        assert!(l.contains(" 2 ") && l.contains("15.0000"), "{l}");
        // A metric no run defines still has its line, with n = 0 and no statistics.
        let l = line("broached_at_s");
        assert!(
            l.ends_with("never broached: 3 / 3") && l.contains(" - "),
            "{l}"
        );
        assert!(line("pitch_max_deg").ends_with("undefined: 0 / 3"));
        assert!(text.contains("FAILED lqr: 1 of 4 runs (first, seed 4: diverged)"));
        let csv = mc.summary_csv(&[ControllerKind::Lqr]);
        assert_eq!(csv.lines().count(), 1 + N_METRICS);
        assert!(
            csv.contains("\nlqr,heading_settling_s,4,1,2,1,never settled,15,10.5,15,19.5\n"),
            "{csv}"
        );
        assert!(
            csv.contains("\nlqr,broached_at_s,4,1,0,3,never broached,,,,\n"),
            "{csv}"
        );
    }

    #[test]
    fn worker_threads_are_bounded_by_the_cases_and_the_maximum() {
        assert_eq!(worker_threads(0, 10), 1);
        assert_eq!(worker_threads(4, 10), 4);
        assert_eq!(worker_threads(64, 3), 3);
        assert_eq!(worker_threads(4, 0), 1);
        assert_eq!(worker_threads(usize::MAX, usize::MAX), MAX_THREADS);
    }

    #[test]
    fn quantiles_of_a_known_sequence() {
        let v: Vec<f64> = (0..=100).map(f64::from).collect();
        assert_eq!(quantile(&v, 0.05), 5.0);
        assert_eq!(quantile(&v, 0.5), 50.0);
        assert_eq!(quantile(&[1.0, 2.0], 0.5), 1.5);
        assert!(quantile(&[], 0.5).is_nan());
    }

    #[test]
    fn lost_runs_are_counted_per_controller_and_listed_in_the_csv() {
        let mc = cases();
        assert_eq!(mc.lost().count(), 1);
        let summary = mc.summary(&[ControllerKind::Lqr]);
        assert!(
            summary.contains(
                "LOST CONTROL lqr: 1 of 3 completed runs (first, seed 2: heading error growing at t = 31.50 s)"
            ),
            "{summary}"
        );
        let csv = mc.csv();
        let row2 = csv.lines().find(|l| l.starts_with("2,lqr,")).unwrap();
        assert!(
            row2.ends_with(",true,31.5 heading error growing,false,completed,"),
            "{row2}"
        );
        let row1 = csv.lines().find(|l| l.starts_with("1,lqr,")).unwrap();
        assert!(row1.ends_with(",false,,false,completed,"), "{row1}");
        // Degraded tracking is counted apart from the lost runs (seed 3).
        let row3 = csv.lines().find(|l| l.starts_with("3,lqr,")).unwrap();
        assert!(row3.ends_with(",false,,true,completed,"), "{row3}");
        assert!(
            summary.contains("TRACKING DEGRADED lqr: 1 of 3 completed runs"),
            "{summary}"
        );
    }
}
