//! The stuck-fin grid (issue 12, item 6): every fin × fault mode × manoeuvre × controller,
//! flown with a baseline allocator (the paper's pseudo-inverse) and a candidate (the
//! failure-aware allocator), the fault declared to the controller when it happens.
//!
//! The grid is data: a campaign file (`campaigns/fault-grid.toml`, described in
//! `docs/allocation.md`, "The stuck-fin grid") names the manoeuvre scenarios, the fins, the
//! fault modes with their angles or factors, the controllers, the two allocators and the
//! criteria. [`run_grid`] flies every case on scoped threads and returns per-case figures
//! against the shaped reference the autopilot follows (the log's `heading_ref_deg`,
//! `depth_ref_m`): the post-fault integrals of |e_ψ| and |e_z| over [fault, end] and their
//! maxima over [fault + settle, end]. [`GridResult::violations`] checks the criteria.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::Mutex;

use serde::Deserialize;
use xrudder_core::allocation::Method;

use crate::error::{Error, InputError, Result};
use crate::evaluate::compare::method_name;
use crate::input::{read_toml, short, Checker};
use crate::sim::controllers::{run_design_into, ControllerDesigns, ControllerKind};
use crate::sim::log::LogSink;
use crate::sim::record::Record;
use crate::sim::scenario::{FaultEvent, FaultMode, Scenario};

/// `faults[k].mode` of a campaign file.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Deserialize)]
#[serde(rename_all = "kebab-case")]
enum ModeName {
    Stuck,
    Floating,
    Effectiveness,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridFile {
    name: String,
    #[serde(default)]
    description: String,
    fault_s: f64,
    settle_s: f64,
    fins: Vec<usize>,
    controllers: Vec<ControllerKind>,
    baseline: Method,
    candidate: Method,
    criteria: CriteriaFile,
    manoeuvres: Vec<ManoeuvreFile>,
    faults: Vec<FaultFile>,
    #[serde(default)]
    known_failures: Vec<KnownFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct KnownFile {
    manoeuvres: Option<Vec<String>>,
    fins: Option<Vec<usize>>,
    mode: Option<ModeName>,
    angles_deg: Option<Vec<f64>>,
    factors: Option<Vec<f64>>,
    controllers: Option<Vec<ControllerKind>>,
    reason: String,
    #[serde(default)]
    must_report: bool,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CriteriaFile {
    heading_max_deg: f64,
    depth_max_m: f64,
    integral_margin: f64,
    #[serde(default)]
    heading_integral_floor_deg_s: f64,
    #[serde(default)]
    depth_integral_floor_m_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ManoeuvreFile {
    name: String,
    scenario: String,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultFile {
    mode: ModeName,
    angles_deg: Option<Vec<f64>>,
    factors: Option<Vec<f64>>,
    #[serde(default)]
    may_lose_control: bool,
}

/// The pass criteria of a grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Criteria {
    /// Bound on the candidate's max |heading error| over [fault + settle, end], deg.
    pub heading_max_deg: f64,
    /// Bound on the candidate's max |depth error| over [fault + settle, end], m.
    pub depth_max_m: f64,
    /// The candidate's post-fault integrals may exceed the baseline's by this fraction
    /// (0.01: 1 %).
    pub integral_margin: f64,
    /// ... plus this much of ∫|e_ψ| dt, deg·s (a resolution below which neither is worse).
    pub heading_integral_floor_deg_s: f64,
    /// ... plus this much of ∫|e_z| dt, m·s.
    pub depth_integral_floor_m_s: f64,
}

/// One manoeuvre of the grid: a scenario (vehicle, commands, timing) without faults.
#[derive(Debug, Clone)]
pub struct Manoeuvre {
    /// Name in the results.
    pub name: String,
    /// The built scenario (its own `[[faults]]` are replaced by each case's).
    pub scenario: Scenario,
}

/// One fault of the grid, applied to each fin in turn.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct GridFault {
    /// What happens to the fin (a stuck angle in rad, as asked: clamped to each vehicle's
    /// fin limit when the case is built).
    pub mode: FaultMode,
    /// The case passes if the candidate's run reports a loss of control (`lost_control`,
    /// degraded tracking or a diverged run) instead of meeting the criteria. A stuck angle
    /// beyond a vehicle's fin limit is flown at the limit and judged so too (a fin at its
    /// stop), whatever this says.
    pub may_lose_control: bool,
}

/// Cases the candidate is known to fail, with the reason (`[[known_failures]]`): each
/// given key narrows the entry (an absent one matches every case); a stuck angle matches
/// the angle the file asked for.
#[derive(Debug, Clone, PartialEq)]
pub struct KnownFailure {
    /// Manoeuvre indices (`None`: all).
    pub manoeuvres: Option<Vec<usize>>,
    /// Fins, 1-based (`None`: all).
    pub fins: Option<Vec<usize>>,
    /// Faults as asked (`None`: all); a mode without angles or factors matches all of them.
    pub faults: Option<FaultMatch>,
    /// Controllers (`None`: all).
    pub controllers: Option<Vec<ControllerKind>>,
    /// Why the case fails.
    pub reason: String,
    /// The case is known to break the criteria, but its run must say so (a loss of control,
    /// degraded tracking or a failed run): a fault the vehicle cannot fly. A matching
    /// violation whose run is silent is unexpected.
    pub must_report: bool,
}

/// The fault part of a [`KnownFailure`].
#[derive(Debug, Clone, PartialEq)]
pub enum FaultMatch {
    /// Stuck at any of these angles (rad; empty: any angle).
    Stuck(Vec<f64>),
    /// Floating.
    Floating,
    /// Any of these factors (empty: any).
    Effectiveness(Vec<f64>),
}

impl KnownFailure {
    /// Whether `case` is one of the entry's.
    pub fn matches(&self, case: &CaseSpec) -> bool {
        let near = |a: f64, b: f64| (a - b).abs() <= 1e-9;
        let fault = match (&self.faults, case.asked) {
            (None, _) => true,
            (Some(FaultMatch::Stuck(v)), FaultMode::Stuck(a)) => {
                v.is_empty() || v.iter().any(|x| near(*x, a))
            }
            (Some(FaultMatch::Floating), FaultMode::Floating) => true,
            (Some(FaultMatch::Effectiveness(v)), FaultMode::Effectiveness(e)) => {
                v.is_empty() || v.iter().any(|x| near(*x, e))
            }
            _ => false,
        };
        fault
            && self
                .manoeuvres
                .as_ref()
                .is_none_or(|m| m.contains(&case.manoeuvre))
            && self.fins.as_ref().is_none_or(|f| f.contains(&case.fin))
            && self
                .controllers
                .as_ref()
                .is_none_or(|c| c.contains(&case.kind))
    }
}

/// A campaign file, read and checked, its manoeuvre scenarios built.
#[derive(Debug, Clone)]
pub struct FaultGrid {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file.
    pub source: PathBuf,
    /// When the fault happens (and is declared), s.
    pub fault_s: f64,
    /// The maxima are taken over [fault + settle, end], s.
    pub settle_s: f64,
    /// Fins, 1-based as in the files.
    pub fins: Vec<usize>,
    /// Controllers.
    pub controllers: Vec<ControllerKind>,
    /// The allocator the candidate must not be worse than.
    pub baseline: Method,
    /// The allocator under test.
    pub candidate: Method,
    /// Pass criteria.
    pub criteria: Criteria,
    /// Manoeuvres.
    pub manoeuvres: Vec<Manoeuvre>,
    /// Faults (each applied to every fin).
    pub faults: Vec<GridFault>,
    /// Cases the candidate is known to fail.
    pub known_failures: Vec<KnownFailure>,
}

impl FaultGrid {
    /// Read and check a campaign file and build its manoeuvre scenarios (paths relative to
    /// the campaign file). Errors name the file and the key.
    pub fn from_file(path: &Path) -> Result<FaultGrid> {
        let f: GridFile = read_toml(path)?;
        let c = Checker::new(path);
        let bad = |key: &str, why: String| -> Error { InputError::invalid(path, key, why).into() };
        let fault_s = c.range("fault_s", f.fault_s, 0.0, 1e6)?;
        let settle_s = c.range("settle_s", f.settle_s, 0.0, 1e6)?;
        if f.fins.is_empty() {
            return Err(bad("fins", "must list at least one fin".into()));
        }
        for (k, fin) in f.fins.iter().enumerate() {
            if !(1..=4).contains(fin) {
                return Err(bad(
                    &format!("fins[{k}]"),
                    format!("must be 1, 2, 3 or 4, got {fin}"),
                ));
            }
        }
        if f.controllers.is_empty() {
            return Err(bad(
                "controllers",
                "must list at least one controller".into(),
            ));
        }
        if f.baseline == f.candidate {
            return Err(bad(
                "candidate",
                format!(
                    "must differ from baseline (both are \"{}\")",
                    method_name(f.baseline)
                ),
            ));
        }
        let criteria = Criteria {
            heading_max_deg: c.positive("criteria.heading_max_deg", f.criteria.heading_max_deg)?,
            depth_max_m: c.positive("criteria.depth_max_m", f.criteria.depth_max_m)?,
            integral_margin: c.range(
                "criteria.integral_margin",
                f.criteria.integral_margin,
                0.0,
                10.0,
            )?,
            heading_integral_floor_deg_s: c.range(
                "criteria.heading_integral_floor_deg_s",
                f.criteria.heading_integral_floor_deg_s,
                0.0,
                1e6,
            )?,
            depth_integral_floor_m_s: c.range(
                "criteria.depth_integral_floor_m_s",
                f.criteria.depth_integral_floor_m_s,
                0.0,
                1e6,
            )?,
        };
        if f.manoeuvres.is_empty() {
            return Err(bad(
                "manoeuvres",
                "missing: at least one [[manoeuvres]]".into(),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut manoeuvres = Vec::with_capacity(f.manoeuvres.len());
        for (k, m) in f.manoeuvres.iter().enumerate() {
            if manoeuvres.iter().any(|x: &Manoeuvre| x.name == m.name) {
                return Err(bad(
                    &format!("manoeuvres[{k}].name"),
                    format!("\"{}\" is given twice", m.name),
                ));
            }
            let sp = dir.join(&m.scenario);
            if !sp.is_file() {
                return Err(bad(
                    &format!("manoeuvres[{k}].scenario"),
                    format!(
                        "scenario file {} does not exist (paths are relative to the campaign file)",
                        sp.display()
                    ),
                ));
            }
            let scenario = Scenario::from_file(&sp, None)?;
            let end = scenario.timing.duration_s;
            if fault_s + settle_s >= end {
                return Err(bad(
                    "settle_s",
                    format!(
                        "fault_s + settle_s = {} s leaves nothing of manoeuvre \"{}\" (its scenario {} has duration_s = {} s)",
                        short(fault_s + settle_s),
                        m.name,
                        sp.display(),
                        short(end)
                    ),
                ));
            }
            manoeuvres.push(Manoeuvre {
                name: m.name.clone(),
                scenario,
            });
        }
        if f.faults.is_empty() {
            return Err(bad("faults", "missing: at least one [[faults]]".into()));
        }
        let mut faults = Vec::new();
        for (k, fl) in f.faults.iter().enumerate() {
            let key = |n: &str| format!("faults[{k}].{n}");
            let used = match fl.mode {
                ModeName::Stuck => "angles_deg",
                ModeName::Effectiveness => "factors",
                ModeName::Floating => "",
            };
            for (name, v) in [("angles_deg", &fl.angles_deg), ("factors", &fl.factors)] {
                if v.is_some() && name != used {
                    return Err(bad(&key(name), format!("is not used by {}", key("mode"))));
                }
            }
            let values = |name: &str, v: &Option<Vec<f64>>| -> Result<Vec<f64>> {
                match v {
                    Some(v) if !v.is_empty() => Ok(v.clone()),
                    _ => Err(bad(
                        &key(name),
                        "missing: a non-empty list is required for this mode".into(),
                    )),
                }
            };
            let may = fl.may_lose_control;
            match fl.mode {
                ModeName::Floating => faults.push(GridFault {
                    mode: FaultMode::Floating,
                    may_lose_control: may,
                }),
                ModeName::Stuck => {
                    for (j, a) in values("angles_deg", &fl.angles_deg)?.iter().enumerate() {
                        let a = c.range(&format!("{}[{j}]", key("angles_deg")), *a, -90.0, 90.0)?;
                        faults.push(GridFault {
                            mode: FaultMode::Stuck(a.to_radians()),
                            may_lose_control: may,
                        });
                    }
                }
                ModeName::Effectiveness => {
                    for (j, e) in values("factors", &fl.factors)?.iter().enumerate() {
                        let e = c.range(&format!("{}[{j}]", key("factors")), *e, 0.0, 1.0)?;
                        faults.push(GridFault {
                            mode: FaultMode::Effectiveness(e),
                            may_lose_control: may,
                        });
                    }
                }
            }
        }
        let mut known_failures = Vec::with_capacity(f.known_failures.len());
        for (k, kf) in f.known_failures.iter().enumerate() {
            let key = |n: &str| format!("known_failures[{k}].{n}");
            let manoeuvres = match &kf.manoeuvres {
                None => None,
                Some(names) => {
                    let mut v = Vec::with_capacity(names.len());
                    for (j, n) in names.iter().enumerate() {
                        let i = manoeuvres
                            .iter()
                            .position(|m| &m.name == n)
                            .ok_or_else(|| {
                                bad(
                                    &format!("{}[{j}]", key("manoeuvres")),
                                    format!("\"{n}\" is not the name of a [[manoeuvres]] entry"),
                                )
                            })?;
                        v.push(i);
                    }
                    Some(v)
                }
            };
            if let Some(fins) = &kf.fins {
                for (j, fin) in fins.iter().enumerate() {
                    if !(1..=4).contains(fin) {
                        return Err(bad(
                            &format!("{}[{j}]", key("fins")),
                            format!("must be 1, 2, 3 or 4, got {fin}"),
                        ));
                    }
                }
            }
            let list = |name: &str, v: &Option<Vec<f64>>, lo: f64, hi: f64| -> Result<Vec<f64>> {
                let mut out = Vec::new();
                for (j, x) in v.iter().flatten().enumerate() {
                    out.push(c.range(&format!("{}[{j}]", key(name)), *x, lo, hi)?);
                }
                Ok(out)
            };
            let used = match kf.mode {
                Some(ModeName::Stuck) => "angles_deg",
                Some(ModeName::Effectiveness) => "factors",
                _ => "",
            };
            for (name, v) in [("angles_deg", &kf.angles_deg), ("factors", &kf.factors)] {
                if v.is_some() && name != used {
                    let why = match kf.mode {
                        None => format!(
                            "needs known_failures[{k}].mode (\"stuck\" for angles_deg, \"effectiveness\" for factors)"
                        ),
                        Some(_) => format!("is not used by known_failures[{k}].mode"),
                    };
                    return Err(bad(&key(name), why));
                }
            }
            let faults = match kf.mode {
                None => None,
                Some(ModeName::Floating) => Some(FaultMatch::Floating),
                Some(ModeName::Stuck) => Some(FaultMatch::Stuck(
                    list("angles_deg", &kf.angles_deg, -90.0, 90.0)?
                        .into_iter()
                        .map(f64::to_radians)
                        .collect(),
                )),
                Some(ModeName::Effectiveness) => Some(FaultMatch::Effectiveness(list(
                    "factors",
                    &kf.factors,
                    0.0,
                    1.0,
                )?)),
            };
            if kf.reason.trim().is_empty() {
                return Err(bad(&key("reason"), "must say why the cases fail".into()));
            }
            known_failures.push(KnownFailure {
                manoeuvres,
                fins: kf.fins.clone(),
                faults,
                controllers: kf.controllers.clone(),
                reason: kf.reason.clone(),
                must_report: kf.must_report,
            });
        }
        Ok(FaultGrid {
            known_failures,
            name: f.name,
            description: f.description,
            source: path.to_path_buf(),
            fault_s,
            settle_s,
            fins: f.fins,
            controllers: f.controllers,
            baseline: f.baseline,
            candidate: f.candidate,
            criteria,
            manoeuvres,
            faults,
        })
    }

    /// Every case of the grid, in (manoeuvre, fin, fault, controller, allocator) order, the
    /// baseline before the candidate.
    pub fn cases(&self) -> Vec<CaseSpec> {
        let mut v = Vec::new();
        for (m, man) in self.manoeuvres.iter().enumerate() {
            let fin_max = man.scenario.vehicle.fins.max_rad;
            for &fin in &self.fins {
                for f in &self.faults {
                    // A stuck angle beyond the fin limit is a fin at its stop: flown at the
                    // limit, and like the grid's ±25° it may lose control if it says so.
                    let (mode, at_stop) = match f.mode {
                        FaultMode::Stuck(a) => (
                            FaultMode::Stuck(a.clamp(-fin_max, fin_max)),
                            a.abs() > fin_max,
                        ),
                        other => (other, false),
                    };
                    for &kind in &self.controllers {
                        for method in [self.baseline, self.candidate] {
                            v.push(CaseSpec {
                                manoeuvre: m,
                                fin,
                                mode,
                                asked: f.mode,
                                may_lose_control: f.may_lose_control || at_stop,
                                kind,
                                method,
                            });
                        }
                    }
                }
            }
        }
        v
    }
}

/// One run of the grid.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CaseSpec {
    /// Index into [`FaultGrid::manoeuvres`].
    pub manoeuvre: usize,
    /// Fin, 1-based.
    pub fin: usize,
    /// The fault flown (a stuck angle clamped to the vehicle's fin limit).
    pub mode: FaultMode,
    /// The fault as the campaign file asked for it.
    pub asked: FaultMode,
    /// Whether the case may end in a reported loss of control (its fault's
    /// `may_lose_control`, or a stuck angle beyond the fin limit).
    pub may_lose_control: bool,
    /// Controller.
    pub kind: ControllerKind,
    /// Allocator.
    pub method: Method,
}

/// The figures of one run, against the shaped reference.
#[derive(Debug, Clone, PartialEq)]
pub struct Figures {
    /// ∫ |e_ψ| dt over [fault, end], deg·s (e_ψ wrapped to ±180°).
    pub heading_integral_deg_s: f64,
    /// ∫ |e_z| dt over [fault, end], m·s.
    pub depth_integral_m_s: f64,
    /// max |e_ψ| over [fault + settle, end], deg.
    pub heading_max_deg: f64,
    /// max |e_z| over [fault + settle, end], m.
    pub depth_max_m: f64,
    /// The run's envelope monitor reported a loss of control.
    pub lost_control: bool,
    /// The run's envelope monitor reported degraded tracking (an error held above its hold
    /// limit).
    pub tracking_degraded: bool,
    /// Why the run failed (a refused design, a diverged run), or `None`.
    pub failure: Option<String>,
}

/// A [`LogSink`] that keeps only the grid's figures (the campaigns' reference-error
/// metrics too).
#[derive(Debug, Clone)]
pub(crate) struct FigureSink {
    fault_s: f64,
    settle_from_s: f64,
    last: Option<(f64, f64, f64)>,
    hi: f64,
    zi: f64,
    hm: f64,
    zm: f64,
}

impl FigureSink {
    /// Integrals from `fault_s` on, maxima from `fault_s + settle_s` on.
    pub(crate) fn new(fault_s: f64, settle_s: f64) -> Self {
        FigureSink::window(fault_s, fault_s + settle_s)
    }

    /// Integrals from `from_s` on, maxima from `settle_from_s` on.
    pub(crate) fn window(from_s: f64, settle_from_s: f64) -> Self {
        FigureSink {
            fault_s: from_s,
            settle_from_s,
            last: None,
            hi: 0.0,
            zi: 0.0,
            hm: 0.0,
            zm: 0.0,
        }
    }

    /// (∫|e_ψ| deg·s, ∫|e_z| m·s, max |e_ψ| deg, max |e_z| m); the maxima are NaN when no
    /// row came after the settling time.
    pub(crate) fn values(&self) -> [f64; 4] {
        let settled = self
            .last
            .is_some_and(|(t, _, _)| t >= self.settle_from_s - 1e-9);
        let (hm, zm) = if settled {
            (self.hm, self.zm)
        } else {
            (f64::NAN, f64::NAN)
        };
        [self.hi, self.zi, hm, zm]
    }
}

/// `x` wrapped to (−180°, 180°].
fn wrap_deg(x: f64) -> f64 {
    let y = (x + 180.0).rem_euclid(360.0) - 180.0;
    if y == -180.0 {
        180.0
    } else {
        y
    }
}

impl LogSink for FigureSink {
    fn start(&mut self, _extra_names: &[&'static str], _rows: usize) -> Result<()> {
        Ok(())
    }

    fn push(&mut self, r: &Record, _extra: &[f64]) -> Result<()> {
        let t = r.time_s;
        if t < self.fault_s - 1e-9 {
            return Ok(());
        }
        let eh = wrap_deg(r.heading_deg - r.heading_ref_deg).abs();
        let ez = (r.depth_m - r.depth_ref_m).abs();
        // Trapezoids between consecutive rows from the fault on.
        if let Some((t0, h0, z0)) = self.last {
            let dt = t - t0;
            self.hi += 0.5 * (h0 + eh) * dt;
            self.zi += 0.5 * (z0 + ez) * dt;
        }
        self.last = Some((t, eh, ez));
        if t >= self.settle_from_s - 1e-9 {
            self.hm = self.hm.max(eh);
            self.zm = self.zm.max(ez);
        }
        Ok(())
    }

    fn finish(&mut self) -> Result<()> {
        Ok(())
    }
}

/// The scenario of a case: the manoeuvre with the case's one fault, declared at once, and
/// the case's allocator.
pub fn case_scenario(grid: &FaultGrid, case: &CaseSpec) -> Scenario {
    let mut sc = grid.manoeuvres[case.manoeuvre].scenario.clone();
    sc.faults = vec![FaultEvent {
        time_s: grid.fault_s,
        fin: case.fin - 1,
        mode: case.mode,
        known_at_s: Some(grid.fault_s),
    }];
    sc.allocation.method = case.method;
    sc
}

/// One case's result.
#[derive(Debug, Clone, PartialEq)]
pub struct CaseResult {
    /// The case.
    pub spec: CaseSpec,
    /// Its figures.
    pub figures: Figures,
}

/// A finished grid.
#[derive(Debug, Clone)]
pub struct GridResult {
    /// The cases, in the order they were given.
    pub cases: Vec<CaseResult>,
    /// Wall-clock time of the runs, s.
    pub wall_s: f64,
}

/// Run `cases` of `grid` on `threads` worker threads (at least 1, at most one per case).
/// Each manoeuvre's controllers are designed once. A refused design or a diverged run is a
/// case with a failure; the others still run.
///
/// # Errors
///
/// A run that cannot start, or a worker thread the system could not start.
pub fn run_grid(grid: &FaultGrid, cases: &[CaseSpec], threads: usize) -> Result<GridResult> {
    let designs: Vec<ControllerDesigns> = grid
        .manoeuvres
        .iter()
        .map(|m| ControllerDesigns::new(&m.scenario, &grid.controllers))
        .collect();
    type Outcome = Result<Figures>;
    let slots: Vec<Mutex<Option<Outcome>>> = cases.iter().map(|_| Mutex::new(None)).collect();
    let next = AtomicUsize::new(0);
    let stop = AtomicBool::new(false);
    let t0 = std::time::Instant::now();
    let workers = threads.min(cases.len()).clamp(1, 256);
    let spawned = std::thread::scope(|s| -> std::io::Result<()> {
        for _ in 0..workers {
            let worker = std::thread::Builder::new().spawn_scoped(s, || loop {
                if stop.load(Ordering::Relaxed) {
                    break;
                }
                let i = next.fetch_add(1, Ordering::Relaxed);
                let Some(case) = cases.get(i) else {
                    break;
                };
                let r = run_case(grid, &designs[case.manoeuvre], case);
                if let Ok(mut slot) = slots[i].lock() {
                    *slot = Some(r);
                }
            });
            if let Err(e) = worker {
                stop.store(true, Ordering::Relaxed);
                return Err(e);
            }
        }
        Ok(())
    });
    spawned
        .map_err(|e| Error::Numerical(format!("fault grid: cannot start a worker thread: {e}")))?;
    let mut out = Vec::with_capacity(cases.len());
    for (i, spec) in cases.iter().enumerate() {
        let figures = slots[i]
            .lock()
            .map_err(|_| Error::Numerical("fault grid: a worker thread panicked".into()))?
            .take()
            .ok_or_else(|| Error::Numerical("fault grid: a case was not run".into()))??;
        out.push(CaseResult {
            spec: *spec,
            figures,
        });
    }
    Ok(GridResult {
        cases: out,
        wall_s: t0.elapsed().as_secs_f64(),
    })
}

fn run_case(grid: &FaultGrid, designs: &ControllerDesigns, case: &CaseSpec) -> Result<Figures> {
    let sc = case_scenario(grid, case);
    let mut sink = FigureSink::new(grid.fault_s, grid.settle_s);
    let (lost_control, tracking_degraded, failure) = match designs.get(case.kind) {
        Err(why) => (false, false, Some(format!("design refused: {why}"))),
        Ok(design) => {
            let summary = run_design_into(&sc, design, &mut sink)?;
            (
                summary.lost_control,
                summary.tracking_degraded,
                summary.status.failed().then(|| summary.status.to_string()),
            )
        }
    };
    Ok(Figures {
        heading_integral_deg_s: sink.hi,
        depth_integral_m_s: sink.zi,
        heading_max_deg: sink.hm,
        depth_max_m: sink.zm,
        lost_control,
        tracking_degraded,
        failure,
    })
}

/// A fault as written in the results: `stuck -15`, `floating`, `effectiveness 0.5`.
pub fn fault_label(mode: &FaultMode) -> String {
    match *mode {
        FaultMode::Stuck(a) => format!("stuck {}", short((a.to_degrees() * 1e9).round() / 1e9)),
        FaultMode::Floating => "floating".into(),
        FaultMode::Effectiveness(e) => format!("effectiveness {}", short(e)),
        FaultMode::Slow {
            rate_factor,
            lag_factor,
        } => format!("slow {} {}", short(rate_factor), short(lag_factor)),
    }
}

/// A case that breaks a criterion.
#[derive(Debug, Clone, PartialEq)]
pub struct Violation {
    /// The candidate's case.
    pub case: CaseSpec,
    /// What is broken, with the numbers.
    pub what: String,
    /// The run said so: it reported a loss of control, degraded tracking or a failure.
    pub says_so: bool,
}

/// The violations of a grid sorted by the campaign's `[[known_failures]]`.
#[derive(Debug, Clone, Default)]
pub struct Verdict {
    /// Violations no known failure covers: the grid fails.
    pub unexpected: Vec<Violation>,
    /// Violations a known failure covers, with the index of the first that does.
    pub known: Vec<(Violation, usize)>,
    /// Known-failure entries that matched a case of this run but no violation (they may be
    /// fixed: remove them).
    pub stale: Vec<usize>,
}

impl GridResult {
    /// [`GridResult::violations`] sorted by the known failures.
    pub fn verdict(&self, grid: &FaultGrid) -> Verdict {
        let mut v = Verdict::default();
        let mut used = vec![false; grid.known_failures.len()];
        for x in self.violations(grid) {
            // Any matching entry that must be reported binds, whichever comes first.
            let must = grid
                .known_failures
                .iter()
                .any(|k| k.must_report && k.matches(&x.case));
            match grid.known_failures.iter().position(|k| k.matches(&x.case)) {
                Some(i) if must && !x.says_so => {
                    used[i] = true;
                    v.unexpected.push(Violation {
                        what: format!(
                            "{}; the run did not report it (a matching known failure must be reported)",
                            x.what
                        ),
                        ..x
                    });
                }
                Some(i) => {
                    used[i] = true;
                    v.known.push((x, i));
                }
                None => v.unexpected.push(x),
            }
        }
        for (i, k) in grid.known_failures.iter().enumerate() {
            let ran = self
                .cases
                .iter()
                .any(|c| c.spec.method == grid.candidate && k.matches(&c.spec));
            if ran && !used[i] {
                v.stale.push(i);
            }
        }
        v
    }

    /// The candidate's result of each case next to the baseline's of the same case
    /// (manoeuvre, fin, fault, controller).
    pub fn pairs(&self, grid: &FaultGrid) -> Vec<(&CaseResult, Option<&CaseResult>)> {
        let same = |a: &CaseSpec, b: &CaseSpec| {
            a.manoeuvre == b.manoeuvre && a.fin == b.fin && a.mode == b.mode && a.kind == b.kind
        };
        self.cases
            .iter()
            .filter(|c| c.spec.method == grid.candidate)
            .map(|c| {
                let base = self
                    .cases
                    .iter()
                    .find(|b| b.spec.method == grid.baseline && same(&b.spec, &c.spec));
                (c, base)
            })
            .collect()
    }

    /// Every case where the candidate breaks a criterion: its maxima over [fault + settle,
    /// end] above the bounds, either post-fault integral above the baseline's × (1 +
    /// margin), a reported loss of control, or a failed run. A case that may lose control
    /// passes when its run reports it (lost control, degraded tracking or diverged).
    pub fn violations(&self, grid: &FaultGrid) -> Vec<Violation> {
        let cr = grid.criteria;
        let mut v = Vec::new();
        for (c, base) in self.pairs(grid) {
            let f = &c.figures;
            let says_so = f.lost_control || f.tracking_degraded || f.failure.is_some();
            if c.spec.may_lose_control && says_so {
                continue;
            }
            let mut what = Vec::new();
            if let Some(why) = &f.failure {
                what.push(format!("failed: {why}"));
            }
            if f.lost_control {
                what.push("lost control".to_string());
            }
            if f.heading_max_deg > cr.heading_max_deg {
                what.push(format!(
                    "max |e_psi| {:.3} deg > {}",
                    f.heading_max_deg,
                    short(cr.heading_max_deg)
                ));
            }
            if f.depth_max_m > cr.depth_max_m {
                what.push(format!(
                    "max |e_z| {:.4} m > {}",
                    f.depth_max_m,
                    short(cr.depth_max_m)
                ));
            }
            match base {
                None => what.push("no baseline run".to_string()),
                Some(b) => {
                    let k = 1.0 + cr.integral_margin;
                    let bf = &b.figures;
                    if f.heading_integral_deg_s
                        > k * bf.heading_integral_deg_s + cr.heading_integral_floor_deg_s
                    {
                        what.push(format!(
                            "int |e_psi| {:.3} deg s > {} x baseline {:.3}",
                            f.heading_integral_deg_s,
                            short(k),
                            bf.heading_integral_deg_s
                        ));
                    }
                    if f.depth_integral_m_s
                        > k * bf.depth_integral_m_s + cr.depth_integral_floor_m_s
                    {
                        what.push(format!(
                            "int |e_z| {:.4} m s > {} x baseline {:.4}",
                            f.depth_integral_m_s,
                            short(k),
                            bf.depth_integral_m_s
                        ));
                    }
                }
            }
            if !what.is_empty() {
                v.push(Violation {
                    case: c.spec,
                    what: what.join("; "),
                    says_so,
                });
            }
        }
        v
    }

    /// One row per case: manoeuvre, fin, fault (as asked, and as flown), controller,
    /// allocator, the four figures, `lost_control`, `tracking_degraded`, `may_lose_control`,
    /// `failure`.
    pub fn csv(&self, grid: &FaultGrid) -> String {
        let mut s = String::from(
            "manoeuvre,fin,fault,fault_flown,controller,allocator,heading_integral_deg_s,\
             depth_integral_m_s,heading_max_deg,depth_max_m,lost_control,tracking_degraded,\
             may_lose_control,failure\n",
        );
        for c in &self.cases {
            let f = &c.figures;
            let _ = writeln!(
                s,
                "{},{},{},{},{},{},{},{},{},{},{},{},{},{}",
                grid.manoeuvres[c.spec.manoeuvre].name,
                c.spec.fin,
                fault_label(&c.spec.asked),
                fault_label(&c.spec.mode),
                c.spec.kind.name(),
                method_name(c.spec.method),
                f.heading_integral_deg_s,
                f.depth_integral_m_s,
                f.heading_max_deg,
                f.depth_max_m,
                f.lost_control,
                f.tracking_degraded,
                c.spec.may_lose_control,
                crate::evaluate::metrics::csv_field(f.failure.as_deref().unwrap_or("")),
            );
        }
        s
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn wrap_is_within_half_a_turn() {
        assert_eq!(wrap_deg(190.0), -170.0);
        assert_eq!(wrap_deg(-190.0), 170.0);
        assert_eq!(wrap_deg(180.0), 180.0);
        assert_eq!(wrap_deg(-180.0), 180.0);
        assert_eq!(wrap_deg(5.0), 5.0);
    }

    #[test]
    fn figures_integrate_from_the_fault_and_take_maxima_after_settling() {
        let mut s = FigureSink::new(1.0, 2.0);
        for k in 0..=40 {
            let t = k as f64 * 0.1;
            let r = Record {
                time_s: t,
                heading_deg: 2.0,
                heading_ref_deg: 0.0,
                // Error 1 m until 3 s, 0.5 m after.
                depth_m: if t < 3.0 - 1e-9 { 1.0 } else { 0.5 },
                depth_ref_m: 0.0,
                ..Record::default()
            };
            s.push(&r, &[]).unwrap();
        }
        // 2 deg over [1, 4] s = 6 deg s; depth 1 m over [1, 2.9], a trapezoid to 0.5 m over
        // [2.9, 3.0], 0.5 m over [3, 4]: 1.9 + 0.075 + 0.5.
        assert!((s.hi - 6.0).abs() < 1e-9, "{}", s.hi);
        assert!((s.zi - 2.475).abs() < 1e-9, "{}", s.zi);
        assert_eq!(s.hm, 2.0);
        assert_eq!(s.zm, 0.5);
    }

    /// A grid of no manoeuvres (the verdict reads only the criteria, the allocators and the
    /// known failures) with one known-failure entry for fin 1 stuck at 5°.
    fn grid_with(must_report: bool) -> FaultGrid {
        FaultGrid {
            name: "t".into(),
            description: String::new(),
            source: PathBuf::from("t.toml"),
            fault_s: 10.0,
            settle_s: 30.0,
            fins: vec![1],
            controllers: vec![ControllerKind::Lqr],
            baseline: Method::PseudoInverse,
            candidate: Method::FailureAware,
            criteria: Criteria {
                heading_max_deg: 5.0,
                depth_max_m: 0.5,
                integral_margin: 0.01,
                heading_integral_floor_deg_s: 0.0,
                depth_integral_floor_m_s: 0.0,
            },
            manoeuvres: Vec::new(),
            faults: Vec::new(),
            known_failures: vec![
                KnownFailure {
                    manoeuvres: None,
                    fins: Some(vec![1]),
                    faults: None,
                    controllers: None,
                    reason: "an earlier, broader entry".into(),
                    must_report: false,
                },
                KnownFailure {
                    manoeuvres: None,
                    fins: Some(vec![1]),
                    faults: Some(FaultMatch::Stuck(vec![5f64.to_radians()])),
                    controllers: None,
                    reason: "cannot be flown".into(),
                    must_report,
                },
            ],
        }
    }

    fn case(method: Method, depth_max_m: f64, lost: bool) -> CaseResult {
        CaseResult {
            spec: CaseSpec {
                manoeuvre: 0,
                fin: 1,
                mode: FaultMode::Stuck(5f64.to_radians()),
                asked: FaultMode::Stuck(5f64.to_radians()),
                may_lose_control: false,
                kind: ControllerKind::Lqr,
                method,
            },
            figures: Figures {
                heading_integral_deg_s: 1.0,
                depth_integral_m_s: 1.0,
                heading_max_deg: 0.1,
                depth_max_m,
                lost_control: lost,
                tracking_degraded: false,
                failure: None,
            },
        }
    }

    #[test]
    fn a_known_failure_that_must_be_reported_fails_when_the_run_is_silent() {
        for (must, lost, unexpected) in [
            (true, false, 1),
            (true, true, 0),
            (false, false, 0),
            (false, true, 0),
        ] {
            let g = grid_with(must);
            let r = GridResult {
                cases: vec![
                    case(Method::PseudoInverse, 3.0, false),
                    case(Method::FailureAware, 4.0, lost),
                ],
                wall_s: 0.0,
            };
            let v = r.verdict(&g);
            assert_eq!(v.unexpected.len(), unexpected, "must {must} lost {lost}");
            assert_eq!(v.known.len(), 1 - unexpected, "must {must} lost {lost}");
            if unexpected == 1 {
                assert!(
                    v.unexpected[0].what.contains("did not report"),
                    "{}",
                    v.unexpected[0].what
                );
            }
        }
    }
}
