//! Run several controllers (and allocators) on one scenario and seed, and turn the runs into
//! the files a paper needs: CSVs, `metrics.json`, `metrics.csv`, figures and an HTML report.

use std::fmt::Write as _;

use xrudder_core::allocation::Method;

use crate::error::Result;
use crate::evaluate::metrics::{
    csv_field, push_metric, Metrics, MetricsSink, Segment, Segments, METRIC_NAMES,
};
use crate::sim::controllers::{run_design_into, ControllerDesigns, ControllerKind, Design};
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
    /// The runs that ran, in the order asked for, with their metrics (a run that diverged
    /// is here too, with its status in its summary and the rows before it diverged).
    pub runs: Vec<(RunSpec, Run, Metrics)>,
    /// The command segments of each run (heading and depth, from every row), one per entry
    /// of `runs`, in its order.
    pub segments: Vec<Segments>,
    /// The runs that could not run because their controller's design was refused, with the
    /// reason.
    pub refused: Vec<(RunSpec, String)>,
}

/// Run every spec on `scn` (same scenario, same seed, same designs). A controller whose
/// design is refused, or a run that diverges, is recorded as failed and the others still
/// run: see [`Comparison::failures`].
///
/// # Errors
///
/// Only what stops the whole comparison: a run that cannot start (trim, sensors, waves) or
/// a failing log sink.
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
    let kinds: Vec<ControllerKind> = specs.iter().map(|s| s.kind).collect();
    let d = ControllerDesigns::new(scn, &kinds);
    let per_run = scn.timing.periods().saturating_add(1);
    let total = per_run.saturating_mul(specs.len());
    let fault = scn.faults.first().map(|f| f.time_s);
    let mut runs = Vec::with_capacity(specs.len());
    let mut segments = Vec::with_capacity(specs.len());
    let mut refused = Vec::new();
    for (i, s) in specs.iter().enumerate() {
        let mut sc = scn.clone();
        if let Some(m) = s.method {
            sc.allocation.method = m;
        }
        let design = match d.get(s.kind) {
            Ok(design) => design,
            Err(why) => {
                refused.push((s.clone(), format!("design refused: {why}")));
                continue;
            }
        };
        let (run, m, seg) = run_logged(&sc, design, fault, log_every, &|k| {
            progress(per_run.saturating_mul(i).saturating_add(k), total)
        })?;
        runs.push((s.clone(), run, m));
        segments.push(seg);
    }
    Ok(Comparison {
        runs,
        segments,
        refused,
    })
}

/// One run of a comparison: its log (one row in `log_every`) and the metrics and command
/// segments of every row.
fn run_logged(
    scn: &Scenario,
    design: Design<'_>,
    fault: Option<f64>,
    log_every: usize,
    progress: &dyn Fn(usize),
) -> Result<(Run, Metrics, Segments)> {
    let mut log = Decimate::new(Log::new(), log_every);
    let mut m = MetricsSink::new(fault);
    let mut sink = Progress::new(Tee(&mut log, &mut m), |k, _| progress(k));
    let summary = run_design_into(scn, design, &mut sink)?;
    let log = log.into_inner();
    Ok((Run { log, summary }, m.metrics(), m.segments()))
}

fn json_number(v: f64) -> serde_json::Value {
    if v.is_finite() {
        serde_json::json!(v)
    } else {
        serde_json::Value::Null
    }
}

impl Comparison {
    /// The failed runs, in the order asked for: a refused design or a run that diverged,
    /// with the reason.
    pub fn failures(&self) -> Vec<(&str, String)> {
        let mut v: Vec<(&str, String)> = self
            .runs
            .iter()
            .filter(|(_, r, _)| r.summary.status.failed())
            .map(|(s, r, _)| (s.name.as_str(), r.summary.status.to_string()))
            .chain(
                self.refused
                    .iter()
                    .map(|(s, why)| (s.name.as_str(), why.clone())),
            )
            .collect();
        let order = |name: &str| {
            self.runs
                .iter()
                .map(|(s, _, _)| s)
                .chain(self.refused.iter().map(|(s, _)| s))
                .position(|s| s.name == name)
        };
        v.sort_by_key(|(n, _)| order(n));
        v
    }

    /// The failure of run `name`, if it failed.
    fn failure(&self, name: &str) -> Option<String> {
        self.failures()
            .into_iter()
            .find(|(n, _)| *n == name)
            .map(|(_, why)| why)
    }

    /// `metrics.json`: controller name → metric name → value (null when undefined), with
    /// `status` ("completed" or "failed"), `failure` (the reason, or null) and `segments`
    /// (`heading` and `depth`: a list of [`Segment`] objects, in time order). A failed run's
    /// metrics and segments are null: they would describe a run that did not happen.
    pub fn metrics_json(&self) -> serde_json::Value {
        let mut top = serde_json::Map::new();
        for (i, (s, _, m)) in self.runs.iter().enumerate() {
            let failure = self.failure(&s.name);
            let mut o = serde_json::Map::new();
            for (k, v) in METRIC_NAMES.iter().zip(m.values()) {
                let v = if failure.is_some() { f64::NAN } else { v };
                o.insert((*k).to_string(), json_number(v));
            }
            let seg = match (&failure, self.segments.get(i)) {
                (None, Some(seg)) => serde_json::json!({
                    "heading": seg.heading.iter().map(segment_json).collect::<Vec<_>>(),
                    "depth": seg.depth.iter().map(segment_json).collect::<Vec<_>>(),
                }),
                _ => serde_json::Value::Null,
            };
            insert_status(&mut o, failure);
            insert_envelope(&mut o, Some(&run_of(&self.runs, &s.name).summary));
            o.insert("segments".into(), seg);
            top.insert(s.name.clone(), serde_json::Value::Object(o));
        }
        for (s, why) in &self.refused {
            let mut o = serde_json::Map::new();
            for k in METRIC_NAMES {
                o.insert(k.to_string(), serde_json::Value::Null);
            }
            insert_status(&mut o, Some(why.clone()));
            insert_envelope(&mut o, None);
            o.insert("segments".into(), serde_json::Value::Null);
            top.insert(s.name.clone(), serde_json::Value::Object(o));
        }
        serde_json::Value::Object(top)
    }

    /// `metrics.csv`: one row per run, then `status` and `failure` (empty metric cells for a
    /// failed run).
    pub fn metrics_csv(&self) -> String {
        let mut s = String::from("controller,");
        s.push_str(&METRIC_NAMES.join(","));
        s.push(',');
        s.push_str(&ENVELOPE_CSV_COLUMNS.join(","));
        s.push_str(",status,failure\n");
        for (spec, run, m) in &self.runs {
            s.push_str(&spec.name);
            let failure = self.failure(&spec.name);
            for v in m.values() {
                push_metric(&mut s, if failure.is_some() { f64::NAN } else { v });
            }
            push_envelope_csv(&mut s, Some(&run.summary));
            match failure {
                Some(why) => {
                    let _ = writeln!(s, ",failed,{}", csv_field(&why));
                }
                None => s.push_str(",completed,\n"),
            }
        }
        for (spec, why) in &self.refused {
            s.push_str(&spec.name);
            s.push_str(&",".repeat(METRIC_NAMES.len()));
            push_envelope_csv(&mut s, None);
            let _ = writeln!(s, ",failed,{}", csv_field(why));
        }
        s
    }

    /// `segments.csv`: one row per command segment of every completed run: `controller`,
    /// `channel` (`heading` or `depth`), `unit` (`deg` or `m`), `segment` (0, 1, … in time
    /// order) and the [`Segment`] fields (an empty cell where undefined). A failed run has no
    /// rows (its status is in `metrics.csv`).
    pub fn segments_csv(&self) -> String {
        let mut s = String::from(
            "controller,channel,unit,segment,t0_s,t1_s,from,to,step,overshoot,settling_s,steady_error,max_deviation\n",
        );
        for (i, (spec, _, _)) in self.runs.iter().enumerate() {
            let Some(seg) = self.segments.get(i) else {
                continue;
            };
            if self.failure(&spec.name).is_some() {
                continue;
            }
            for (channel, unit, list) in
                [("heading", "deg", &seg.heading), ("depth", "m", &seg.depth)]
            {
                for (k, g) in list.iter().enumerate() {
                    let _ = write!(s, "{},{channel},{unit},{k}", csv_field(&spec.name));
                    for v in segment_values(g) {
                        push_metric(&mut s, v);
                    }
                    s.push('\n');
                }
            }
        }
        s
    }

    /// The metric table as aligned text.
    /// A run that broached (went above the mean surface) gets a line of its own after the
    /// table, so its figures are not read as a normal run's.
    pub fn table(&self) -> String {
        let mut s = self.table_without(&[]);
        for (spec, run, _) in &self.runs {
            if let Some(tb) = run.summary.broached_at_s {
                let _ = writeln!(
                    s,
                    "BROACHED {}: above the surface at t = {tb:.2} s (min depth {:.3} m)",
                    spec.name, run.summary.min_depth_m
                );
            }
        }
        for (name, e) in self.lost() {
            let _ = writeln!(
                s,
                "LOST CONTROL {name}: {} at t = {:.2} s ({})",
                e.reason, e.time_s, e.detail
            );
        }
        for (name, e) in self.degraded() {
            let _ = writeln!(
                s,
                "TRACKING DEGRADED {name}: {} at t = {:.2} s ({})",
                e.reason, e.time_s, e.detail
            );
        }
        s
    }

    /// The runs whose tracking was degraded, each with its first such event, in the order
    /// asked for.
    pub fn degraded(&self) -> Vec<(&str, &crate::sim::runner::EnvelopeEvent)> {
        self.first_events(|s| s.tracking_degraded.then_some(&s.tracking_events))
    }

    /// The runs that lost control, each with its first envelope event, in the order asked for.
    pub fn lost(&self) -> Vec<(&str, &crate::sim::runner::EnvelopeEvent)> {
        self.first_events(|s| s.lost_control.then_some(&s.envelope_violations))
    }

    fn first_events<'a>(
        &'a self,
        events: impl Fn(
            &'a crate::sim::runner::Summary,
        ) -> Option<&'a Vec<crate::sim::runner::EnvelopeEvent>>,
    ) -> Vec<(&'a str, &'a crate::sim::runner::EnvelopeEvent)> {
        self.runs
            .iter()
            .filter_map(|(s, r, _)| {
                events(&r.summary)
                    .and_then(|e| e.first())
                    .map(|e| (s.name.as_str(), e))
            })
            .collect()
    }

    /// The metric table of the paper's reproduction: [`Comparison::table`] without the
    /// free-surface envelope metrics ([`ENVELOPE_METRICS`]), which the paper has no figure for
    /// (its plant has no free surface), so that `docs/paper-reproduction.md` keeps its rows.
    pub fn paper_table(&self) -> String {
        self.table_without(&ENVELOPE_METRICS)
    }

    fn table_without(&self, skip: &[&str]) -> String {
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
            if skip.contains(name) {
                continue;
            }
            let _ = write!(s, "{name:<38}");
            for (_, run, m) in &self.runs {
                let v = m.values()[i];
                if run.summary.status.failed() {
                    let _ = write!(s, " {:>w$}", "failed");
                } else if v.is_finite() {
                    let _ = write!(s, " {v:>w$.4}");
                } else {
                    let _ = write!(s, " {:>w$}", "-");
                }
            }
            s.push('\n');
        }
        for (name, why) in self.failures() {
            let _ = writeln!(s, "FAILED {name}: {why}");
        }
        s
    }
}

/// The free-surface envelope metrics (broaching), left out of [`Comparison::paper_table`].
pub const ENVELOPE_METRICS: [&str; 2] = ["broached_at_s", "min_depth_m"];

/// The columns of `metrics.csv` after the metrics: whether the run lost control, its
/// envelope events (`time_s reason; …`), whether its tracking was degraded and those events,
/// and a mission's figures (empty without one).
pub const ENVELOPE_CSV_COLUMNS: [&str; 9] = [
    "lost_control",
    "envelope_violations",
    "tracking_degraded",
    "tracking_events",
    "mission_complete",
    "mission_time_s",
    "cross_track_rms_m",
    "cross_track_max_m",
    "cross_track_leg_offset_max_m",
];

fn run_of<'a>(runs: &'a [(RunSpec, Run, Metrics)], name: &str) -> &'a Run {
    &runs
        .iter()
        .find(|(s, _, _)| s.name == name)
        .expect("a run of the comparison")
        .1
}

fn push_envelope_csv(s: &mut String, summary: Option<&crate::sim::runner::Summary>) {
    let Some(sm) = summary else {
        s.push_str(&",".repeat(ENVELOPE_CSV_COLUMNS.len()));
        return;
    };
    let list = |events: &[crate::sim::runner::EnvelopeEvent]| {
        let v: Vec<String> = events
            .iter()
            .map(|e| format!("{} {}", e.time_s, e.reason))
            .collect();
        csv_field(&v.join("; "))
    };
    let _ = write!(
        s,
        ",{},{},{},{}",
        sm.lost_control,
        list(&sm.envelope_violations),
        sm.tracking_degraded,
        list(&sm.tracking_events)
    );
    match &sm.mission {
        Some(m) => {
            let _ = write!(s, ",{}", m.complete);
            for v in [
                m.time_s.unwrap_or(f64::NAN),
                m.cross_track_rms_m,
                m.cross_track_max_m,
                m.leg_offset_max_m,
            ] {
                push_metric(s, v);
            }
        }
        None => s.push_str(",,,,,"),
    }
}

/// `lost_control`, `envelope_violations` and a mission's figures into a run's JSON entry
/// (null for a refused design).
fn insert_envelope(
    o: &mut serde_json::Map<String, serde_json::Value>,
    summary: Option<&crate::sim::runner::Summary>,
) {
    use serde_json::{json, Value};
    let Some(s) = summary else {
        o.insert("lost_control".into(), Value::Null);
        o.insert("envelope_violations".into(), Value::Null);
        o.insert("tracking_degraded".into(), Value::Null);
        o.insert("tracking_events".into(), Value::Null);
        return;
    };
    let list = |events: &[crate::sim::runner::EnvelopeEvent]| {
        Value::Array(
            events
                .iter()
                .map(|e| json!({"time_s": json_number(e.time_s), "reason": e.reason, "detail": e.detail}))
                .collect(),
        )
    };
    o.insert("lost_control".into(), json!(s.lost_control));
    o.insert("envelope_violations".into(), list(&s.envelope_violations));
    if s.envelope_violations_more > 0 {
        o.insert(
            "envelope_violations_more".into(),
            json!(s.envelope_violations_more),
        );
    }
    o.insert("tracking_degraded".into(), json!(s.tracking_degraded));
    o.insert("tracking_events".into(), list(&s.tracking_events));
    if s.tracking_events_more > 0 {
        o.insert("tracking_events_more".into(), json!(s.tracking_events_more));
    }
    if let Some(m) = &s.mission {
        o.insert("mission_complete".into(), json!(m.complete));
        o.insert(
            "mission_time_s".into(),
            json_number(m.time_s.unwrap_or(f64::NAN)),
        );
        o.insert("cross_track_rms_m".into(), json_number(m.cross_track_rms_m));
        o.insert("cross_track_max_m".into(), json_number(m.cross_track_max_m));
        o.insert(
            "cross_track_leg_offset_max_m".into(),
            json_number(m.leg_offset_max_m),
        );
    }
}

/// A segment's fields in the order of `segments.csv`.
fn segment_values(g: &Segment) -> [f64; 9] {
    [
        g.t0_s,
        g.t1_s,
        g.from,
        g.to,
        g.step,
        g.overshoot,
        g.settling_s,
        g.steady_error,
        g.max_deviation,
    ]
}

fn segment_json(g: &Segment) -> serde_json::Value {
    let keys = [
        "t0_s",
        "t1_s",
        "from",
        "to",
        "step",
        "overshoot",
        "settling_s",
        "steady_error",
        "max_deviation",
    ];
    let mut o = serde_json::Map::new();
    for (k, v) in keys.iter().zip(segment_values(g)) {
        o.insert((*k).to_string(), json_number(v));
    }
    serde_json::Value::Object(o)
}

fn insert_status(o: &mut serde_json::Map<String, serde_json::Value>, failure: Option<String>) {
    let status = if failure.is_some() {
        "failed"
    } else {
        "completed"
    };
    o.insert("status".into(), serde_json::json!(status));
    o.insert(
        "failure".into(),
        failure.map_or(serde_json::Value::Null, serde_json::Value::String),
    );
}
