//! Monte Carlo: one scenario run over many seeds (waves, current variation, sensor noise),
//! for each controller, on any number of threads. Every run is seeded from its index alone
//! and results are stored by index, so the output is bit-identical whatever the thread count.

use std::fmt::Write as _;
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use crate::error::{Error, Result};
use crate::evaluate::metrics::{csv_field, push_metric, Metrics, MetricsSink, METRIC_NAMES};
use crate::sim::controllers::{run_design_into, ControllerDesigns, ControllerKind};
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
    if runs > MAX_RUNS {
        return Err(Error::Numerical(format!(
            "monte carlo: {runs} runs is more than the {MAX_RUNS} allowed"
        )));
    }
    let d = ControllerDesigns::new(scn, kinds);
    let fault = scn.faults.first().map(|f| f.time_s);
    let jobs: Vec<(u64, ControllerKind)> = (0..runs as u64)
        .flat_map(|i| kinds.iter().map(move |k| (base_seed.wrapping_add(i), *k)))
        .collect();
    type Outcome = Result<(Metrics, Option<String>)>;
    let slots: Vec<Mutex<Option<Outcome>>> = jobs.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let done = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let t0 = std::time::Instant::now();
    let spawned = std::thread::scope(|s| -> std::io::Result<()> {
        for _ in 0..worker_threads(threads, jobs.len()) {
            let worker = std::thread::Builder::new().spawn_scoped(s, || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some((seed, kind)) = jobs.get(i).copied() else {
                    break;
                };
                let mut sc = scn.clone();
                sc.seed = seed;
                if let Some(w) = &mut sc.environment.waves {
                    w.seed = seed;
                }
                // Only the metrics are kept: no log, the metrics accumulate as the rows come.
                let mut sink = MetricsSink::new(fault);
                let r = match d.get(kind) {
                    Err(why) => Ok((sink.metrics(), Some(format!("design refused: {why}")))),
                    Ok(design) => run_design_into(&sc, design, &mut sink).map(|summary| {
                        let failure = summary.status.failed().then(|| summary.status.to_string());
                        (sink.metrics(), failure)
                    }),
                };
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(r);
                }
                progress(done.fetch_add(1, Ordering::Relaxed) + 1, jobs.len());
            });
            if let Err(e) = worker {
                // The workers already started stop at their next case.
                stop.store(true, Ordering::Relaxed);
                return Err(e);
            }
        }
        Ok(())
    });
    spawned
        .map_err(|e| Error::Numerical(format!("monte carlo: cannot start a worker thread: {e}")))?;
    let mut cases = Vec::with_capacity(jobs.len());
    for (i, (seed, kind)) in jobs.iter().enumerate() {
        let r = slots[i]
            .lock()
            .map_err(|_| Error::Numerical("monte carlo: a worker thread panicked".into()))?
            .take()
            .ok_or_else(|| Error::Numerical("monte carlo: a case was not run".into()))?;
        let (metrics, failure) = r?;
        cases.push(Case {
            seed: *seed,
            kind: *kind,
            metrics,
            failure,
        });
    }
    Ok(MonteCarlo {
        cases,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

/// Quantile `q` ∈ [0, 1] of sorted data (linear interpolation).
pub fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

impl MonteCarlo {
    /// The cases that failed.
    pub fn failed(&self) -> impl Iterator<Item = &Case> {
        self.cases.iter().filter(|c| c.failure.is_some())
    }

    /// One row per case: seed, controller, every metric, then `status` (`completed` or
    /// `failed`) and `failure` (the reason; the metric cells of a failed case are empty).
    pub fn csv(&self) -> String {
        let mut s = String::from("seed,controller,");
        s.push_str(&METRIC_NAMES.join(","));
        s.push_str(",status,failure\n");
        for c in &self.cases {
            let _ = write!(s, "{},{}", c.seed, c.kind.name());
            match &c.failure {
                None => {
                    for v in c.metrics.values() {
                        push_metric(&mut s, v);
                    }
                    s.push_str(",completed,\n");
                }
                Some(why) => {
                    s.push_str(&",".repeat(METRIC_NAMES.len()));
                    let _ = writeln!(s, ",failed,{}", csv_field(why));
                }
            }
        }
        s
    }

    /// Per controller and metric: mean, 5 %, 50 % and 95 % quantiles (finite values only).
    pub fn summary(&self, kinds: &[ControllerKind]) -> String {
        let mut s = String::new();
        let _ = writeln!(
            s,
            "{:<38} {:<5} {:>10} {:>10} {:>10} {:>10}",
            "metric", "ctrl", "mean", "p5", "p50", "p95"
        );
        for (m, name) in METRIC_NAMES.iter().enumerate() {
            for k in kinds {
                let mut v: Vec<f64> = self
                    .cases
                    .iter()
                    .filter(|c| c.kind == *k && c.failure.is_none())
                    .map(|c| c.metrics.values()[m])
                    .filter(|x| x.is_finite())
                    .collect();
                if v.is_empty() {
                    continue;
                }
                v.sort_by(|a, b| a.total_cmp(b));
                let mean = v.iter().sum::<f64>() / v.len() as f64;
                let _ = writeln!(
                    s,
                    "{name:<38} {:<5} {mean:>10.4} {:>10.4} {:>10.4} {:>10.4}",
                    k.name(),
                    quantile(&v, 0.05),
                    quantile(&v, 0.5),
                    quantile(&v, 0.95)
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
        s
    }
}

#[cfg(test)]
mod tests {
    use super::{quantile, worker_threads, MAX_THREADS};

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
}
