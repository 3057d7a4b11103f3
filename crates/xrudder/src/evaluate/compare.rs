//! Run several controllers (and allocators) on one scenario and seed, and turn the runs into
//! the files a paper needs: CSVs, `metrics.json`, `metrics.csv`, figures and an HTML report.

use std::fmt::Write as _;

use xrudder_core::allocation::Method;

use crate::error::Result;
use crate::evaluate::metrics::{Metrics, MetricsSink, METRIC_NAMES};
use crate::sim::controllers::{design_scenario, simulate_into, ControllerKind, Designs};
use crate::sim::log::{Decimate, Log, Progress, Tee};
use crate::sim::runner::Run;
use crate::sim::scenario::Scenario;

/// One run of a comparison.
#[derive(Debug, Clone, PartialEq)]
pub struct RunSpec {
    /// Name used for files and legends (`lqr`, `l1ac`, `lqr+failure-aware`, …).
    pub name: String,
    /// Controller.
    pub kind: ControllerKind,
    /// Allocation method, overriding the scenario's.
    pub method: Option<Method>,
}

/// The name of an allocation method as written in files.
pub fn method_name(m: Method) -> &'static str {
    match m {
        Method::PseudoInverse => "pseudo-inverse",
        Method::Weighted => "weighted",
        Method::Redistributed => "redistributed",
        Method::FailureAware => "failure-aware",
    }
}

/// Every combination of controllers × allocation methods (names get `+method` only when more
/// than one method is compared).
pub fn specs(kinds: &[ControllerKind], methods: &[Method]) -> Vec<RunSpec> {
    let mut v = Vec::new();
    for k in kinds {
        if methods.is_empty() {
            v.push(RunSpec {
                name: k.name().to_string(),
                kind: *k,
                method: None,
            });
        }
        for m in methods {
            let name = if methods.len() > 1 {
                format!("{}+{}", k.name(), method_name(*m))
            } else {
                k.name().to_string()
            };
            v.push(RunSpec {
                name,
                kind: *k,
                method: Some(*m),
            });
        }
    }
    v
}

/// A finished comparison.
#[derive(Debug, Clone)]
pub struct Comparison {
    /// Runs in the order asked for, with their metrics.
    pub runs: Vec<(RunSpec, Run, Metrics)>,
}

/// Run every spec on `scn` (same scenario, same seed, same designs).
pub fn compare(scn: &Scenario, specs: &[RunSpec]) -> Result<Comparison> {
    compare_with(scn, specs, 1, &|_, _| {})
}

/// [`compare`] keeping one row in `log_every` of each run's log (rows 0, N, 2N, … and the
/// last, as [`Decimate`] does; the CSVs and figures are drawn from it) while the metrics come
/// from every row, so they do not depend on `log_every`. `progress(done, total)` is called
/// as the rows of all runs go by (`total` = rows per run × runs).
pub fn compare_with(
    scn: &Scenario,
    specs: &[RunSpec],
    log_every: usize,
    progress: &dyn Fn(usize, usize),
) -> Result<Comparison> {
    let d = design_scenario(scn)?;
    let per_run = scn.timing.periods().saturating_add(1);
    let total = per_run.saturating_mul(specs.len());
    let fault = scn.faults.first().map(|f| f.time_s);
    let mut runs = Vec::with_capacity(specs.len());
    for (i, s) in specs.iter().enumerate() {
        let mut sc = scn.clone();
        if let Some(m) = s.method {
            sc.allocation.method = m;
        }
        let (run, m) = run_logged(&sc, &d, s.kind, fault, log_every, &|k| {
            progress(per_run.saturating_mul(i).saturating_add(k), total)
        })?;
        runs.push((s.clone(), run, m));
    }
    Ok(Comparison { runs })
}

/// One run of a comparison: its log (one row in `log_every`) and the metrics of every row.
fn run_logged(
    scn: &Scenario,
    d: &Designs,
    kind: ControllerKind,
    fault: Option<f64>,
    log_every: usize,
    progress: &dyn Fn(usize),
) -> Result<(Run, Metrics)> {
    let mut log = Decimate::new(Log::new(), log_every);
    let mut m = MetricsSink::new(fault);
    let mut sink = Progress::new(Tee(&mut log, &mut m), |k, _| progress(k));
    let summary = simulate_into(scn, d, kind, &mut sink)?;
    let log = log.into_inner();
    Ok((Run { log, summary }, m.metrics()))
}

fn json_number(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

impl Comparison {
    /// `metrics.json`: controller name → metric name → value (null when undefined).
    pub fn metrics_json(&self) -> serde_json::Value {
        let mut top = serde_json::Map::new();
        for (s, _, m) in &self.runs {
            let mut o = serde_json::Map::new();
            for (k, v) in METRIC_NAMES.iter().zip(m.values()) {
                o.insert((*k).to_string(), json_number(v));
            }
            top.insert(s.name.clone(), serde_json::Value::Object(o));
        }
        serde_json::Value::Object(top)
    }

    /// `metrics.csv`: one row per run.
    pub fn metrics_csv(&self) -> String {
        let mut s = String::from("controller,");
        s.push_str(&METRIC_NAMES.join(","));
        s.push('\n');
        for (spec, _, m) in &self.runs {
            s.push_str(&spec.name);
            for v in m.values() {
                let _ = write!(s, ",{v}");
            }
            s.push('\n');
        }
        s
    }

    /// The metric table as aligned text.
    pub fn table(&self) -> String {
        let mut s = String::new();
        let w = self
            .runs
            .iter()
            .map(|(r, _, _)| r.name.len())
            .max()
            .unwrap_or(8)
            .max(10);
        let _ = write!(s, "{:<38}", "metric");
        for (r, _, _) in &self.runs {
            let _ = write!(s, " {:>w$}", r.name);
        }
        s.push('\n');
        for (i, name) in METRIC_NAMES.iter().enumerate() {
            let _ = write!(s, "{name:<38}");
            for (_, _, m) in &self.runs {
                let v = m.values()[i];
                if v.is_finite() {
                    let _ = write!(s, " {v:>w$.4}");
                } else {
                    let _ = write!(s, " {:>w$}", "-");
                }
            }
            s.push('\n');
        }
        s
    }
}
