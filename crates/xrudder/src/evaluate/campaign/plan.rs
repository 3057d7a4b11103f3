//! The checked campaign: its base scenarios, factors, sampling, criteria and search, the
//! sample of an index and the scenario a run flies.

use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

use sha2::{Digest, Sha256};
use xrudder_core::allocation::Method;

use super::file::{
    CampaignFile, CriterionFile, DistributionName, FactorFile, FaultModeName, Knowledge, LevelFile,
    MethodName, Perturbation,
};
use super::sampling::{
    cholesky, lhs_permutation, normal_quantile, open_uniform, sample_stream, Distribution,
};
use crate::error::{InputError, Result};
use crate::evaluate::compare::method_name;
use crate::evaluate::metrics::METRIC_NAMES;
use crate::input::{read_text, read_toml, short, Checker};
use crate::sim::controllers::ControllerKind;
use crate::sim::scenario::{DetectionConfig, FaultEvent, FaultMode, Scenario};
use crate::timing::Timing;
use crate::vehicle::perturb::{self, Group, Quantity};

/// The metrics a campaign adds to [`METRIC_NAMES`], against the shaped reference the
/// autopilot follows: ∫|e_ψ| dt and ∫|e_z| dt from the first fault (the start without one) to
/// the end, and max |e_ψ|, max |e_z| from `settle_s` after the first fault (after the last
/// command without one) to the end.
pub const EXTRA_METRICS: [&str; 4] = [
    "heading_iae_deg_s",
    "depth_iae_m_s",
    "heading_max_settled_deg",
    "depth_max_settled_m",
];

/// Most runs a campaign may have (the index is a u64, but a billion runs is years).
pub const MAX_RUNS: u64 = 100_000_000;

/// Most samples of a Latin hypercube (its permutations are held in memory).
pub const MAX_LHS_SAMPLES: u64 = 1_000_000;

/// Every metric a row has: [`METRIC_NAMES`] then [`EXTRA_METRICS`].
pub fn metric_names() -> impl Iterator<Item = &'static str> {
    METRIC_NAMES.iter().copied().chain(EXTRA_METRICS)
}

/// A scenario quantity a factor can perturb.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ScenarioQuantity {
    /// `environment.current.speed_mps`.
    CurrentSpeed,
    /// `environment.current.direction_deg`.
    CurrentDirection,
    /// `environment.waves.hs_m`.
    WavesHs,
    /// `environment.waves.tp_s`.
    WavesTp,
    /// `environment.waves.direction_deg`.
    WavesDirection,
    /// `sensors.noise_scale`: every sensor channel's noise, bias and drift σ times it
    /// (nominal 1).
    SensorNoise,
    /// `measurement_delay_s`.
    MeasurementDelay,
}

const SCENARIO_QUANTITIES: [(ScenarioQuantity, &str, &str); 7] = [
    (
        ScenarioQuantity::CurrentSpeed,
        "environment.current.speed_mps",
        "current",
    ),
    (
        ScenarioQuantity::CurrentDirection,
        "environment.current.direction_deg",
        "current",
    ),
    (ScenarioQuantity::WavesHs, "environment.waves.hs_m", "waves"),
    (ScenarioQuantity::WavesTp, "environment.waves.tp_s", "waves"),
    (
        ScenarioQuantity::WavesDirection,
        "environment.waves.direction_deg",
        "waves-direction",
    ),
    (
        ScenarioQuantity::SensorNoise,
        "sensors.noise_scale",
        "sensor-noise",
    ),
    (
        ScenarioQuantity::MeasurementDelay,
        "measurement_delay_s",
        "measurement-delay",
    ),
];

impl ScenarioQuantity {
    /// The dotted name.
    pub fn name(self) -> &'static str {
        SCENARIO_QUANTITIES
            .iter()
            .find(|q| q.0 == self)
            .map_or("", |q| q.1)
    }

    /// Why `scn` has no such quantity, if it has none.
    fn missing(self, scn: &Scenario) -> Option<&'static str> {
        match self {
            ScenarioQuantity::WavesHs
            | ScenarioQuantity::WavesTp
            | ScenarioQuantity::WavesDirection
                if scn.environment.waves.is_none() =>
            {
                Some("has no [environment.waves]")
            }
            ScenarioQuantity::SensorNoise if scn.sensors.is_none() => {
                Some("has no [sensors] (perfect sensing has no noise to scale)")
            }
            _ => None,
        }
    }

    /// The value in `scn`.
    pub fn get(self, scn: &Scenario) -> f64 {
        let e = &scn.environment;
        match self {
            ScenarioQuantity::CurrentSpeed => e.current.speed_mps,
            ScenarioQuantity::CurrentDirection => e.current.direction_rad.to_degrees(),
            ScenarioQuantity::WavesHs => e.waves.map_or(f64::NAN, |w| w.hs_m),
            ScenarioQuantity::WavesTp => e.waves.map_or(f64::NAN, |w| w.tp_s),
            ScenarioQuantity::WavesDirection => {
                e.waves.map_or(f64::NAN, |w| w.direction_rad.to_degrees())
            }
            ScenarioQuantity::SensorNoise => 1.0,
            ScenarioQuantity::MeasurementDelay => scn.measurement_delay_s,
        }
    }

    /// Set it in `scn` (`nominal` is the base scenario's value), or why `x` cannot be.
    fn set(self, scn: &mut Scenario, x: f64) -> std::result::Result<(), String> {
        let e = &mut scn.environment;
        let nonneg = |what: &str| {
            if x >= 0.0 && x.is_finite() {
                Ok(())
            } else {
                Err(format!("{what} = {x} must be finite and not negative"))
            }
        };
        match self {
            ScenarioQuantity::CurrentSpeed => {
                nonneg(self.name())?;
                e.current.speed_mps = x;
            }
            ScenarioQuantity::CurrentDirection => e.current.direction_rad = x.to_radians(),
            ScenarioQuantity::WavesHs => {
                nonneg(self.name())?;
                if let Some(w) = &mut e.waves {
                    w.hs_m = x;
                }
            }
            ScenarioQuantity::WavesTp => {
                if x.is_nan() || x <= 0.0 {
                    return Err(format!("{} = {x} must be positive", self.name()));
                }
                if let Some(w) = &mut e.waves {
                    w.tp_s = x;
                }
            }
            ScenarioQuantity::WavesDirection => {
                if let Some(w) = &mut e.waves {
                    w.direction_rad = x.to_radians();
                }
            }
            ScenarioQuantity::SensorNoise => {
                nonneg(self.name())?;
                if let Some(s) = &mut scn.sensors {
                    for c in [
                        &mut s.depth,
                        &mut s.attitude,
                        &mut s.heading,
                        &mut s.gyro,
                        &mut s.dvl,
                    ] {
                        c.noise_sigma *= x;
                        c.bias_sigma *= x;
                        c.bias_drift_sigma *= x;
                    }
                }
            }
            ScenarioQuantity::MeasurementDelay => {
                nonneg(self.name())?;
                if x > 10.0 {
                    return Err(format!("{} = {x} s is above 10 s", self.name()));
                }
                scn.measurement_delay_s = x;
            }
        }
        Ok(())
    }
}

/// What a numeric column perturbs.
#[derive(Debug, Clone, Copy)]
pub enum Target {
    /// A quantity of the plant (the built vehicle).
    Vehicle(&'static Quantity),
    /// A quantity of the scenario.
    Scenario(ScenarioQuantity),
}

impl Target {
    /// The dotted name.
    pub fn name(&self) -> &'static str {
        match self {
            Target::Vehicle(q) => q.name,
            Target::Scenario(q) => q.name(),
        }
    }
}

/// One value of a sample: a column of `runs.csv`, applied to one quantity or to a group's
/// quantities together.
#[derive(Debug, Clone)]
pub struct Column {
    /// The column name (the factor's name, or `factor:quantity` for a group drawn per
    /// quantity or a correlated set).
    pub name: String,
    /// What it perturbs (several quantities for a group scaled together).
    pub targets: Vec<Target>,
    /// How the value applies to the nominal.
    pub perturbation: Perturbation,
}

/// How a numeric factor's value is chosen.
#[derive(Debug, Clone, PartialEq)]
pub enum Spec {
    /// One of these values (every one in a grid; uniformly chosen when sampled).
    Values(Vec<f64>),
    /// Drawn from a distribution (random or Latin-hypercube sampling).
    Distribution(Distribution),
}

/// A fin fault of a `levels` factor.
#[derive(Debug, Clone, PartialEq)]
pub struct FaultLevel {
    /// The level's name (the column value, and what criteria filters name).
    pub name: String,
    /// The fin, 0-based.
    pub fin: usize,
    /// The fault as asked (a stuck angle is flown at most at each vehicle's fin limit).
    pub mode: FaultMode,
    /// When it happens, s.
    pub time_s: f64,
    /// How the controller learns of it.
    pub known: Knowledge,
}

/// One level of a `levels` factor: its name and its fault (`None`: the healthy vehicle).
#[derive(Debug, Clone, PartialEq)]
pub struct Level {
    /// The name (the column value, and what criteria filters name).
    pub name: String,
    /// The fault, if any.
    pub fault: Option<FaultLevel>,
}

/// A factor of the campaign.
#[derive(Debug, Clone)]
pub enum Factor {
    /// Numeric quantities; `shared`: one column (one draw) for all the factor's quantities,
    /// else a column per quantity, each drawn on its own.
    Numeric {
        /// Name.
        name: String,
        /// Its columns.
        columns: Vec<Column>,
        /// One draw for all columns.
        shared: bool,
        /// How values are chosen.
        spec: Spec,
    },
    /// Fault levels.
    Levels {
        /// Name (the column).
        name: String,
        /// The levels, in the file's order (a level with several fins is one level per fin).
        levels: Vec<Level>,
    },
}

impl Factor {
    /// The factor's name.
    pub fn name(&self) -> &str {
        match self {
            Factor::Numeric { name, .. } | Factor::Levels { name, .. } => name,
        }
    }
}

/// A multivariate-normal set of quantities (identified parameters and their covariance).
#[derive(Debug, Clone)]
pub struct Correlated {
    /// Name.
    pub name: String,
    /// One column per quantity.
    pub columns: Vec<Column>,
    /// The mean of the sample values.
    pub mean: Vec<f64>,
    /// The lower Cholesky factor of the covariance.
    pub chol: Vec<Vec<f64>>,
}

/// How samples are drawn.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum SamplingMethod {
    /// Every combination of the factors' values and levels.
    Grid,
    /// Independent draws, sample `s` from its own stream.
    Random,
    /// Latin hypercube: each draw stratified into `samples` equal-probability bins.
    LatinHypercube,
}

impl SamplingMethod {
    /// The name in files.
    pub fn name(self) -> &'static str {
        match self {
            SamplingMethod::Grid => "grid",
            SamplingMethod::Random => "random",
            SamplingMethod::LatinHypercube => "latin-hypercube",
        }
    }
}

/// What a criterion compares.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum Bound {
    /// metric ≤ max.
    Max(f64),
    /// metric ≥ min.
    Min(f64),
    /// metric ≤ the twin's × (1 + margin) + floor, the twin being the same cell's run with
    /// allocator `relative_to` (not applied when the twin's value is undefined).
    Paired {
        /// The twin's allocator.
        relative_to: Method,
        /// Allowed fraction above the twin.
        margin: f64,
        /// Allowed amount above the twin, in the metric's units.
        floor: f64,
    },
}

/// A success criterion and the runs it applies to.
#[derive(Debug, Clone)]
pub struct Criterion {
    /// Its name in `runs.csv`'s `failed` column and in the summary.
    pub name: String,
    /// Index into [`metric_names`].
    pub metric: usize,
    /// The bound.
    pub bound: Bound,
    /// Controllers it applies to (`None`: all).
    pub controllers: Option<Vec<ControllerKind>>,
    /// Allocators it applies to (`None`: all but a paired criterion's twin).
    pub allocators: Option<Vec<Method>>,
    /// Base scenarios it applies to, by index (`None`: all).
    pub scenarios: Option<Vec<usize>>,
    /// Per levels factor (its index among the levels factors), the levels it applies to.
    pub levels: Vec<(usize, Vec<usize>)>,
}

/// The envelope search of a one-factor campaign.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Search {
    /// The searched factor's index.
    pub factor: usize,
    /// The lower end of the search, in the factor's values.
    pub low: f64,
    /// The upper end.
    pub high: f64,
    /// The nominal value (from the perturbation: 1 for `scale`, 0 for `relative`/`absolute`).
    pub nominal: f64,
    /// Bisection steps per side.
    pub steps: u32,
    /// Seeds per point (a point succeeds if every seed does).
    pub seeds: u64,
}

/// A base scenario of the campaign.
#[derive(Debug, Clone)]
pub struct Base {
    /// Its name (the scenario's `name`).
    pub name: String,
    /// The scenario file.
    pub path: PathBuf,
    /// The built scenario (duration overridden by the campaign's `duration_s`).
    pub scenario: Scenario,
}

/// A checked campaign.
#[derive(Debug, Clone)]
pub struct Campaign {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file.
    pub source: PathBuf,
    /// Base scenarios.
    pub bases: Vec<Base>,
    /// Controllers.
    pub controllers: Vec<ControllerKind>,
    /// Allocators (`None`: the scenario's own, a single run per cell).
    pub allocators: Vec<Option<Method>>,
    /// Seeds per sample: seed k flies the scenario's seed + k.
    pub seeds: u64,
    /// Design on the perturbed vehicle too.
    pub redesign: bool,
    /// The window of the settled maxima, s.
    pub settle_s: f64,
    /// Sampling method.
    pub method: SamplingMethod,
    /// Number of samples.
    pub samples: u64,
    /// Sampling seed.
    pub sampling_seed: u64,
    /// Factors.
    pub factors: Vec<Factor>,
    /// Correlated sets.
    pub correlated: Vec<Correlated>,
    /// A loss of control fails a run.
    pub fail_on_lost_control: bool,
    /// Degraded tracking fails a run.
    pub fail_on_tracking_degraded: bool,
    /// Criteria.
    pub criteria: Vec<Criterion>,
    /// The envelope search, if the campaign is one.
    pub search: Option<Search>,
    /// SHA-256 of the campaign file, every scenario and vehicle file it uses, and the
    /// xrudder version (hex).
    pub hash: String,
    /// Latin-hypercube permutations, one per draw (empty otherwise).
    lhs: Vec<Vec<u32>>,
}

/// One sample: a value per numeric column (in [`Campaign::columns`] order) and a level per
/// levels factor (in factor order; `None`: the level is "no fault").
#[derive(Debug, Clone, PartialEq)]
pub struct Sample {
    /// Column values.
    pub values: Vec<f64>,
    /// Level indices.
    pub levels: Vec<usize>,
}

/// Where a run is in the campaign.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct RunIndex {
    /// Sample.
    pub sample: u64,
    /// Base scenario.
    pub base: usize,
    /// Seed offset.
    pub seed: u64,
    /// Controller index.
    pub controller: usize,
    /// Allocator index.
    pub allocator: usize,
}

impl Campaign {
    /// Read and check a campaign file and build its base scenarios. Everything is checked
    /// before any run: an unknown key or quantity, an empty range, a singular covariance, a
    /// quantity a base scenario does not have, each named with the file and key.
    ///
    /// # Errors
    ///
    /// An [`InputError`] naming the file and key, or a scenario's own error.
    pub fn from_file(path: &Path) -> Result<Campaign> {
        let f: CampaignFile = read_toml(path)?;
        let c = Checker::new(path);
        let bad = |key: String, why: String| -> crate::Error {
            InputError::invalid(path, key, why).into()
        };
        if f.name.trim().is_empty() {
            return Err(bad("name".into(), "must not be empty".into()));
        }
        if f.scenarios.is_empty() {
            return Err(bad(
                "scenarios".into(),
                "must name at least one scenario".into(),
            ));
        }
        if f.controllers.is_empty() {
            return Err(bad(
                "controllers".into(),
                "must name at least one controller".into(),
            ));
        }
        let dir = path.parent().unwrap_or(Path::new("."));
        let mut hasher = Sha256::new();
        hasher.update(b"xrudder ");
        hasher.update(env!("CARGO_PKG_VERSION").as_bytes());
        hasher.update(b"\ncampaign\n");
        hasher.update(read_text(path)?.as_bytes());
        let settle_s = c.range("settle_s", f.settle_s.unwrap_or(30.0), 0.0, 1e6)?;
        let mut bases = Vec::new();
        for (k, s) in f.scenarios.iter().enumerate() {
            // Canonical, so that the rows (which may quote a scenario's or a vehicle's path)
            // do not depend on how the campaign file's path was spelled.
            let p = dir.join(s);
            let p = p.canonicalize().unwrap_or(p);
            if !p.is_file() {
                return Err(bad(
                    format!("scenarios[{k}]"),
                    format!(
                        "scenario file {} does not exist (paths are relative to the campaign file)",
                        p.display()
                    ),
                ));
            }
            let mut scn = Scenario::from_file(&p, None)?;
            if let Some(d) = f.duration_s {
                let d = c.range("duration_s", d, 0.0, 1e6)?;
                let t = &scn.timing;
                let l1_ts = (t.adapt_dt_s != t.control_dt_s).then_some(t.adapt_dt_s);
                scn.timing = Timing::new(t.plant_dt_s, t.control_dt_s, l1_ts, d)
                    .map_err(|e| bad("duration_s".into(), e.to_string()))?;
            }
            hasher.update(b"\nscenario\n");
            hasher.update(read_text(&p)?.as_bytes());
            hasher.update(b"\nvehicle\n");
            hasher.update(read_text(&scn.vehicle.source)?.as_bytes());
            if bases.iter().any(|b: &Base| b.name == scn.name) {
                return Err(bad(
                    format!("scenarios[{k}]"),
                    format!("a second scenario named `{}`", scn.name),
                ));
            }
            bases.push(Base {
                name: scn.name.clone(),
                path: p,
                scenario: scn,
            });
        }
        let mut allocators: Vec<Option<Method>> = f.allocators.iter().map(|m| Some(*m)).collect();
        if allocators.is_empty() {
            allocators.push(None);
        }
        for (i, m) in f.allocators.iter().enumerate() {
            if f.allocators[..i].contains(m) {
                return Err(bad(
                    format!("allocators[{i}]"),
                    format!("`{}` is listed twice", method_name(*m)),
                ));
            }
        }
        for (i, k) in f.controllers.iter().enumerate() {
            if f.controllers[..i].contains(k) {
                return Err(bad(
                    format!("controllers[{i}]"),
                    format!("`{}` is listed twice", k.name()),
                ));
            }
        }
        let seeds = f.seeds.unwrap_or(1);
        if !(1..=1_000_000).contains(&seeds) {
            return Err(bad(
                "seeds".into(),
                format!("must be within [1, 1000000], got {seeds}"),
            ));
        }
        let method = match f.sampling.method {
            MethodName::Grid => SamplingMethod::Grid,
            MethodName::Random => SamplingMethod::Random,
            MethodName::LatinHypercube => SamplingMethod::LatinHypercube,
        };
        let mut factors = Vec::new();
        for (k, ff) in f.factors.iter().enumerate() {
            factors.push(factor(&c, path, k, ff, &bases, method)?);
        }
        let mut names: Vec<String> = Vec::new();
        for (k, fa) in factors.iter().enumerate() {
            if names.iter().any(|n| n == fa.name()) {
                return Err(bad(
                    format!("factors[{k}].name"),
                    format!("a second factor named `{}`", fa.name()),
                ));
            }
            names.push(fa.name().to_string());
        }
        let mut correlated = Vec::new();
        for (k, cf) in f.correlated.iter().enumerate() {
            let key = |n: &str| format!("correlated[{k}].{n}");
            if method == SamplingMethod::Grid {
                return Err(bad(
                    key("name"),
                    "a correlated set needs sampling.method = \"random\" or \"latin-hypercube\""
                        .into(),
                ));
            }
            let n = cf.quantities.len();
            if n == 0 {
                return Err(bad(key("quantities"), "must not be empty".into()));
            }
            if cf.mean.len() != n {
                return Err(bad(
                    key("mean"),
                    format!("has {} values for {n} quantities", cf.mean.len()),
                ));
            }
            if cf.covariance.len() != n || cf.covariance.iter().any(|r| r.len() != n) {
                return Err(bad(
                    key("covariance"),
                    format!("must be a {n} x {n} matrix (one row per quantity)"),
                ));
            }
            for (i, r) in cf.covariance.iter().enumerate() {
                for (j, x) in r.iter().enumerate() {
                    c.finite(&format!("correlated[{k}].covariance[{i}][{j}]"), *x)?;
                    if (x - cf.covariance[j][i]).abs() > 1e-12 * x.abs().max(1e-300) {
                        return Err(bad(
                            key("covariance"),
                            format!(
                                "is not symmetric: [{i}][{j}] = {} but [{j}][{i}] = {}",
                                short(*x),
                                short(cf.covariance[j][i])
                            ),
                        ));
                    }
                }
            }
            for (i, m) in cf.mean.iter().enumerate() {
                c.finite(&format!("correlated[{k}].mean[{i}]"), *m)?;
            }
            let chol = cholesky(&cf.covariance).ok_or_else(|| {
                bad(
                    key("covariance"),
                    "is singular or not positive definite (a quantity that is a combination of the others, or a zero variance, cannot be sampled from it)".into(),
                )
            })?;
            let perturbation = cf.perturbation.unwrap_or_default();
            let mut columns = Vec::new();
            for (i, q) in cf.quantities.iter().enumerate() {
                let target = target(path, &format!("correlated[{k}].quantities[{i}]"), q, &bases)?;
                columns.push(Column {
                    name: format!("{}:{q}", cf.name),
                    targets: vec![target],
                    perturbation,
                });
            }
            if names.contains(&cf.name) {
                return Err(bad(
                    key("name"),
                    format!("a second factor named `{}`", cf.name),
                ));
            }
            names.push(cf.name.clone());
            correlated.push(Correlated {
                name: cf.name.clone(),
                columns,
                mean: cf.mean.clone(),
                chol,
            });
        }
        let samples = match method {
            SamplingMethod::Grid => {
                if f.sampling.samples.is_some() {
                    return Err(bad(
                        "sampling.samples".into(),
                        "must not be given for a grid (its size is the product of the factors' values)".into(),
                    ));
                }
                factors
                    .iter()
                    .try_fold(1u64, |n, fa| {
                        n.checked_mul(match fa {
                            Factor::Numeric {
                                spec: Spec::Values(v),
                                ..
                            } => v.len() as u64,
                            Factor::Levels { levels, .. } => levels.len() as u64,
                            Factor::Numeric { .. } => 1,
                        })
                    })
                    .unwrap_or(u64::MAX)
            }
            _ => {
                let n = f.sampling.samples.ok_or_else(|| {
                    bad(
                        "sampling.samples".into(),
                        format!(
                            "missing: required by sampling.method = \"{}\"",
                            method.name()
                        ),
                    )
                })?;
                if n == 0 {
                    return Err(bad("sampling.samples".into(), "must be at least 1".into()));
                }
                n
            }
        };
        let sampling_seed = f.sampling.seed.unwrap_or(1);
        let fail_on_lost_control = f.success.lost_control;
        let fail_on_tracking_degraded = f.success.tracking_degraded;
        let mut criteria = Vec::new();
        for (k, cf) in f.criteria.iter().enumerate() {
            criteria.push(criterion(
                path,
                k,
                cf,
                &bases,
                &factors,
                &f.allocators,
                &f.controllers,
            )?);
        }
        let search = match &f.search {
            None => None,
            Some(s) => {
                let fi = factors
                    .iter()
                    .position(|fa| fa.name() == s.factor)
                    .ok_or_else(|| {
                        bad(
                            "search.factor".into(),
                            format!(
                                "`{}` is not one of the campaign's factors ({})",
                                s.factor,
                                names.join(", ")
                            ),
                        )
                    })?;
                if let Some(i) = criteria
                    .iter()
                    .position(|c| matches!(c.bound, Bound::Paired { .. }))
                {
                    return Err(bad(
                        format!("criteria[{i}].relative_to"),
                        "a paired criterion compares runs of one cell; an envelope search flies each allocator on its own, so it cannot take one".into(),
                    ));
                }
                if factors.len() != 1 || !correlated.is_empty() {
                    return Err(bad(
                        "search.factor".into(),
                        "an envelope search varies one factor: the campaign must have no other factors".into(),
                    ));
                }
                let Factor::Numeric {
                    shared: true,
                    columns,
                    ..
                } = &factors[fi]
                else {
                    return Err(bad(
                        "search.factor".into(),
                        format!("`{}` must be a numeric factor drawn once for all its quantities (not `each`, not levels)", s.factor),
                    ));
                };
                let nominal = columns[0].perturbation.nominal().ok_or_else(|| {
                    bad(
                        "search.factor".into(),
                        "a factor with perturbation = \"set\" has no nominal to search from: use scale, relative or absolute".into(),
                    )
                })?;
                c.finite("search.low", s.low)?;
                c.finite("search.high", s.high)?;
                if !(s.low <= nominal && nominal <= s.high && s.low < s.high) {
                    return Err(bad(
                        "search.low".into(),
                        format!("the search range [`search.low`, `search.high`] = [{}, {}] must hold the nominal value {} (one end may be the nominal: a one-sided search)", short(s.low), short(s.high), short(nominal)),
                    ));
                }
                let steps = s.steps.unwrap_or(6);
                if !(1..=30).contains(&steps) {
                    return Err(bad(
                        "search.steps".into(),
                        format!("must be within [1, 30], got {steps}"),
                    ));
                }
                let seeds = s.seeds.unwrap_or(seeds);
                if !(1..=10_000).contains(&seeds) {
                    return Err(bad(
                        "search.seeds".into(),
                        format!("must be within [1, 10000], got {seeds}"),
                    ));
                }
                Some(Search {
                    factor: fi,
                    low: s.low,
                    high: s.high,
                    nominal,
                    steps,
                    seeds,
                })
            }
        };
        let mut camp = Campaign {
            name: f.name,
            description: f.description,
            source: path.to_path_buf(),
            bases,
            controllers: f.controllers,
            allocators,
            seeds,
            redesign: f.redesign,
            settle_s,
            method,
            samples,
            sampling_seed,
            factors,
            correlated,
            fail_on_lost_control,
            fail_on_tracking_degraded,
            criteria,
            search,
            hash: String::new(),
            lhs: Vec::new(),
        };
        if camp.search.is_none() {
            let runs = camp.cells().checked_mul(camp.allocators.len() as u64);
            if runs.is_none_or(|r| r > MAX_RUNS) {
                return Err(bad(
                    "sampling".into(),
                    format!(
                        "the campaign has more than {MAX_RUNS} runs ({} samples x {} scenarios x {} seeds x {} controllers x {} allocators)",
                        camp.samples, camp.bases.len(), camp.seeds, camp.controllers.len(), camp.allocators.len()
                    ),
                ));
            }
        }
        if camp.method == SamplingMethod::LatinHypercube && camp.search.is_none() {
            if camp.samples > MAX_LHS_SAMPLES {
                return Err(bad(
                    "sampling.samples".into(),
                    format!(
                        "a Latin hypercube has at most {MAX_LHS_SAMPLES} samples, got {}",
                        camp.samples
                    ),
                ));
            }
            camp.lhs = (0..camp.draws())
                .map(|d| lhs_permutation(camp.sampling_seed, d, camp.samples as usize))
                .collect();
        }
        let digest = hasher.finalize();
        camp.hash = digest.iter().map(|b| format!("{b:02x}")).collect();
        Ok(camp)
    }

    /// A seed-only campaign (what `montecarlo` flies): `scn` as its one base scenario, seeds
    /// `scn.seed` + 0 … `seeds` − 1, every controller of `kinds`, the scenario's own
    /// allocator, no factors and no criteria beyond the run's own end.
    pub fn seeds_only(scn: &Scenario, kinds: &[ControllerKind], seeds: u64) -> Campaign {
        Campaign {
            name: scn.name.clone(),
            description: scn.description.clone(),
            source: scn.source.clone(),
            bases: vec![Base {
                name: scn.name.clone(),
                path: scn.source.clone(),
                scenario: scn.clone(),
            }],
            controllers: kinds.to_vec(),
            allocators: vec![None],
            seeds: seeds.max(1),
            redesign: false,
            settle_s: 30.0,
            method: SamplingMethod::Grid,
            samples: 1,
            sampling_seed: 1,
            factors: Vec::new(),
            correlated: Vec::new(),
            fail_on_lost_control: true,
            fail_on_tracking_degraded: false,
            criteria: Vec::new(),
            search: None,
            hash: String::new(),
            lhs: Vec::new(),
        }
    }

    /// The numeric columns, in `runs.csv` order: each factor's, then each correlated set's.
    pub fn columns(&self) -> Vec<&Column> {
        let mut v: Vec<&Column> = Vec::new();
        for f in &self.factors {
            if let Factor::Numeric { columns, .. } = f {
                v.extend(columns.iter());
            }
        }
        for c in &self.correlated {
            v.extend(c.columns.iter());
        }
        v
    }

    /// The levels factors, in factor order: (name, levels).
    pub fn level_factors(&self) -> Vec<(&str, &[Level])> {
        self.factors
            .iter()
            .filter_map(|f| match f {
                Factor::Levels { name, levels } => Some((name.as_str(), levels.as_slice())),
                Factor::Numeric { .. } => None,
            })
            .collect()
    }

    /// The number of uniform draws one sample makes (a Latin hypercube stratifies each).
    fn draws(&self) -> usize {
        let f: usize = self
            .factors
            .iter()
            .map(|f| match f {
                Factor::Numeric { shared: true, .. } | Factor::Levels { .. } => 1,
                Factor::Numeric { columns, .. } => columns.len(),
            })
            .sum();
        f + self
            .correlated
            .iter()
            .map(|c| c.columns.len())
            .sum::<usize>()
    }

    /// Cells (sample × scenario × seed × controller): the unit of work; each flies every
    /// allocator, so that paired criteria compare runs of one cell.
    pub fn cells(&self) -> u64 {
        self.samples
            .saturating_mul(self.bases.len() as u64)
            .saturating_mul(self.seeds)
            .saturating_mul(self.controllers.len() as u64)
    }

    /// Runs (cells × allocators).
    pub fn runs(&self) -> u64 {
        self.cells().saturating_mul(self.allocators.len() as u64)
    }

    /// Where cell `cell` is.
    pub fn cell_index(&self, cell: u64) -> RunIndex {
        let nc = self.controllers.len() as u64;
        let controller = (cell % nc) as usize;
        let rest = cell / nc;
        let seed = rest % self.seeds;
        let rest = rest / self.seeds;
        let nb = self.bases.len() as u64;
        let base = (rest % nb) as usize;
        RunIndex {
            sample: rest / nb,
            base,
            seed,
            controller,
            allocator: 0,
        }
    }

    /// Sample `s` (0 ≤ s < samples).
    pub fn sample(&self, s: u64) -> Sample {
        let mut values = Vec::new();
        let mut levels = Vec::new();
        match self.method {
            SamplingMethod::Grid => {
                // Mixed radix, the last factor fastest.
                let mut digits = vec![0usize; self.factors.len()];
                let mut rest = s;
                for (k, f) in self.factors.iter().enumerate().rev() {
                    let n = match f {
                        Factor::Numeric {
                            spec: Spec::Values(v),
                            ..
                        } => v.len() as u64,
                        Factor::Levels { levels, .. } => levels.len() as u64,
                        Factor::Numeric { .. } => 1,
                    };
                    digits[k] = (rest % n) as usize;
                    rest /= n;
                }
                for (f, d) in self.factors.iter().zip(digits) {
                    match f {
                        Factor::Numeric { columns, spec, .. } => {
                            let v = match spec {
                                Spec::Values(v) => v[d],
                                Spec::Distribution(dist) => dist.quantile(0.5),
                            };
                            // A grid has no `each` factors: one column per factor.
                            values.extend(std::iter::repeat_n(v, columns.len()));
                        }
                        Factor::Levels { .. } => levels.push(d),
                    }
                }
            }
            SamplingMethod::Random | SamplingMethod::LatinHypercube => {
                let mut rng = sample_stream(self.sampling_seed, s);
                let n = self.samples as f64;
                let mut draw = 0usize;
                let mut next = |rng: &mut rand_chacha::ChaCha8Rng| {
                    let u = open_uniform(rng);
                    let u = match self.lhs.get(draw) {
                        Some(p) => (p[s as usize] as f64 + u) / n,
                        None => u,
                    };
                    draw += 1;
                    u
                };
                let pick = |spec: &Spec, u: f64| match spec {
                    Spec::Values(v) => v[((u * v.len() as f64) as usize).min(v.len() - 1)],
                    Spec::Distribution(d) => d.quantile(u),
                };
                for f in &self.factors {
                    match f {
                        Factor::Numeric {
                            columns,
                            shared,
                            spec,
                            ..
                        } => {
                            let _ = shared;
                            for _ in columns {
                                values.push(pick(spec, next(&mut rng)));
                            }
                        }
                        Factor::Levels { levels: l, .. } => {
                            let u = next(&mut rng);
                            levels.push(((u * l.len() as f64) as usize).min(l.len() - 1));
                        }
                    }
                }
                for c in &self.correlated {
                    let z: Vec<f64> = c
                        .columns
                        .iter()
                        .map(|_| normal_quantile(next(&mut rng)))
                        .collect();
                    for i in 0..z.len() {
                        let lz: f64 = (0..=i).map(|j| c.chol[i][j] * z[j]).sum();
                        values.push(c.mean[i] + lz);
                    }
                }
            }
        }
        Sample { values, levels }
    }

    /// The scenario of base `base` with sample `sample` and seed offset `seed` (the
    /// allocator is set per run), or why the sample cannot be flown (an invalid perturbed
    /// vehicle or scenario).
    pub fn scenario(
        &self,
        base: usize,
        sample: &Sample,
        seed: u64,
    ) -> std::result::Result<Scenario, String> {
        let mut scn = self.bases[base].scenario.clone();
        // As `montecarlo`: the run's seed, and the waves' (a scenario's waves take its seed).
        scn.seed = scn.seed.wrapping_add(seed);
        if let Some(w) = &mut scn.environment.waves {
            w.seed = scn.seed;
        }
        let mut plant = scn.vehicle.clone();
        let mut perturbed_plant = false;
        for (col, v) in self.columns().iter().zip(&sample.values) {
            for t in &col.targets {
                match *t {
                    Target::Vehicle(q) => {
                        let x = col.perturbation.apply(q.get(&plant), *v);
                        q.set(&mut plant, x);
                        perturbed_plant = true;
                    }
                    Target::Scenario(q) => {
                        let x = col.perturbation.apply(q.get(&scn), *v);
                        q.set(&mut scn, x)?;
                    }
                }
            }
        }
        let fin_max = scn.vehicle.fins.max_rad;
        for ((_, levels), &l) in self.level_factors().iter().zip(&sample.levels) {
            let Some(level) = &levels[l].fault else {
                continue;
            };
            let mode = match level.mode {
                FaultMode::Stuck(a) => FaultMode::Stuck(a.clamp(-fin_max, fin_max)),
                m => m,
            };
            scn.faults.push(FaultEvent {
                time_s: level.time_s,
                fin: level.fin,
                mode,
                known_at_s: (level.known == Knowledge::Declared).then_some(level.time_s),
            });
            match level.known {
                Knowledge::Declared => {}
                Knowledge::Detected => {
                    scn.detection = scn.detection.or(Some(DetectionConfig::default()));
                }
                Knowledge::Blind => scn.detection = None,
            }
        }
        scn.faults.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        if perturbed_plant {
            perturb::finish(&mut plant).map_err(|e| e.to_string())?;
            if self.redesign {
                scn.vehicle = plant;
                scn.guidance.limits = crate::sim::scenario::guidance::resolve(
                    &scn.guidance,
                    &scn.vehicle,
                    scn.weights.horizontal.input_max,
                    scn.weights.vertical.input_max,
                    &scn.source,
                )
                .map_err(|e| format!("redesign: {e}"))?;
            } else {
                scn.plant = Some(Box::new(plant));
            }
        }
        Ok(scn)
    }

    /// The label of an allocator index (`scenario` for the scenario's own).
    pub fn allocator_name(&self, a: usize) -> &'static str {
        self.allocators[a].map_or("scenario", method_name)
    }
}

/// The target named `q`: a vehicle quantity or a scenario quantity, checked against every
/// base scenario.
fn target(path: &Path, key: &str, q: &str, bases: &[Base]) -> Result<Target> {
    let t = if let Some(v) = perturb::quantity(q) {
        Target::Vehicle(v)
    } else if let Some(s) = SCENARIO_QUANTITIES.iter().find(|s| s.1 == q) {
        Target::Scenario(s.0)
    } else {
        let names: Vec<&str> = perturb::quantities()
            .map(|q| q.name)
            .chain(SCENARIO_QUANTITIES.iter().map(|s| s.1))
            .collect();
        return Err(InputError::invalid(
            path,
            key,
            format!(
                "`{q}` is not a quantity xrudder can perturb; the quantities are: {}",
                names.join(", ")
            ),
        )
        .into());
    };
    if let Target::Vehicle(v) = t {
        // A quantity the vehicle's model does not have (`fins.x_m` of virtual fins).
        for b in bases {
            if v.get(&b.scenario.vehicle).is_nan() {
                return Err(InputError::invalid(
                    path,
                    key,
                    format!(
                        "`{q}`: the vehicle of scenario {} has no such quantity (its fin model is not the per-fin lift model)",
                        b.path.display()
                    ),
                )
                .into());
            }
        }
    }
    if let Target::Scenario(s) = t {
        for b in bases {
            if let Some(why) = s.missing(&b.scenario) {
                return Err(InputError::invalid(
                    path,
                    key,
                    format!("`{q}`: scenario {} {why}", b.path.display()),
                )
                .into());
            }
        }
    }
    Ok(t)
}

/// The vehicle groups and the scenario groups by name.
fn group_targets(name: &str) -> Option<Vec<Target>> {
    let vehicle = [
        Group::Hydrodynamics,
        Group::AddedMass,
        Group::Mass,
        Group::CentreOfGravity,
        Group::FinEffectiveness,
        Group::Actuator,
        Group::Speed,
    ];
    if let Some(g) = vehicle.iter().find(|g| g.name() == name) {
        let mut v: Vec<Target> = perturb::group(*g).map(Target::Vehicle).collect();
        if *g == Group::FinEffectiveness {
            // Per-fin effectiveness; the lift derivatives are `fins.lift` on their own.
            v.retain(|t| t.name() != "fins.lift");
        }
        return Some(v);
    }
    let v: Vec<Target> = SCENARIO_QUANTITIES
        .iter()
        .filter(|s| s.2 == name)
        .map(|s| Target::Scenario(s.0))
        .collect();
    (!v.is_empty()).then_some(v)
}

/// Every group name.
pub fn group_names() -> Vec<&'static str> {
    let mut v = vec![
        "hydrodynamics",
        "added-mass",
        "mass",
        "centre-of-gravity",
        "fin-effectiveness",
        "actuator",
        "speed",
    ];
    for s in SCENARIO_QUANTITIES {
        if !v.contains(&s.2) {
            v.push(s.2);
        }
    }
    v
}

fn factor(
    c: &Checker,
    path: &Path,
    k: usize,
    f: &FactorFile,
    bases: &[Base],
    method: SamplingMethod,
) -> Result<Factor> {
    let key = |n: &str| format!("factors[{k}].{n}");
    let bad =
        |n: &str, why: String| -> crate::Error { InputError::invalid(path, key(n), why).into() };
    if let Some(levels) = &f.levels {
        for (n, given) in [
            ("quantity", f.quantity.is_some()),
            ("group", f.group.is_some()),
            ("values", f.values.is_some()),
            ("distribution", f.distribution.is_some()),
            ("perturbation", f.perturbation.is_some()),
        ] {
            if given {
                return Err(bad(
                    n,
                    "must not be given with `levels` (a fault factor)".into(),
                ));
            }
        }
        let name = f.name.clone().unwrap_or_else(|| "fault".into());
        if levels.is_empty() {
            return Err(bad("levels", "must not be empty".into()));
        }
        let mut out: Vec<Level> = Vec::new();
        for (j, l) in levels.iter().enumerate() {
            for lv in fault_levels(c, path, &format!("factors[{k}].levels[{j}]"), l, bases)? {
                if out.iter().any(|o| o.name == lv.name) {
                    return Err(bad(
                        &format!("levels[{j}]"),
                        format!("a second level named `{}`", lv.name),
                    ));
                }
                out.push(lv);
            }
        }
        return Ok(Factor::Levels { name, levels: out });
    }
    let targets = match (&f.quantity, &f.group) {
        (Some(q), None) => vec![target(path, &key("quantity"), q, bases)?],
        (None, Some(g)) => {
            let t = group_targets(g).ok_or_else(|| {
                bad(
                    "group",
                    format!(
                        "`{g}` is not a group; the groups are: {}",
                        group_names().join(", ")
                    ),
                )
            })?;
            // Scenario quantities of a group must exist in every base.
            for tg in &t {
                if let Target::Scenario(s) = tg {
                    for b in bases {
                        if let Some(why) = s.missing(&b.scenario) {
                            return Err(bad(
                                "group",
                                format!(
                                    "`{g}` ({}): scenario {} {why}",
                                    s.name(),
                                    b.path.display()
                                ),
                            ));
                        }
                    }
                }
            }
            t
        }
        (Some(_), Some(_)) => {
            return Err(bad("group", "give `quantity` or `group`, not both".into()));
        }
        (None, None) => {
            return Err(bad(
                "quantity",
                format!("missing: a factor needs `factors[{k}].quantity`, `factors[{k}].group` or `factors[{k}].levels`"),
            ));
        }
    };
    let name = f
        .name
        .clone()
        .or_else(|| f.quantity.clone())
        .or_else(|| f.group.clone())
        .unwrap_or_default();
    if name.trim().is_empty() || name.contains([',', '"', '\n', '\r']) {
        return Err(bad(
            "name",
            "must not be empty nor hold a comma, quote or line break".into(),
        ));
    }
    if f.each && f.quantity.is_some() {
        return Err(bad("each", "applies to a group only".into()));
    }
    let perturbation = f.perturbation.unwrap_or_default();
    let spec = match (&f.values, f.distribution) {
        (Some(_), Some(_)) => {
            return Err(bad(
                "distribution",
                "give `values` or `distribution`, not both".into(),
            ));
        }
        (Some(v), None) => {
            if v.is_empty() {
                return Err(bad("values", "must not be empty (an empty range)".into()));
            }
            for (i, x) in v.iter().enumerate() {
                c.finite(&key(&format!("values[{i}]")), *x)?;
            }
            for n in ["low", "high", "mean", "sd"] {
                let given = match n {
                    "low" => f.low,
                    "high" => f.high,
                    "mean" => f.mean,
                    _ => f.sd,
                };
                if given.is_some() {
                    return Err(bad(n, "must not be given with `values`".into()));
                }
            }
            Spec::Values(v.clone())
        }
        (None, Some(d)) => {
            if method == SamplingMethod::Grid {
                return Err(bad(
                    "distribution",
                    "a grid needs `values`: a distribution is for sampling.method = \"random\" or \"latin-hypercube\"".into(),
                ));
            }
            let need = |n: &str, v: Option<f64>| -> Result<f64> {
                let x = v.ok_or_else(|| {
                    bad(
                        n,
                        format!("missing: required by distribution = \"{}\"", dist_name(d)),
                    )
                })?;
                c.finite(&key(n), x)
            };
            let no = |n: &str, v: Option<f64>| -> Result<()> {
                match v {
                    Some(_) => Err(bad(
                        n,
                        format!("must not be given with distribution = \"{}\"", dist_name(d)),
                    )),
                    None => Ok(()),
                }
            };
            let dist = match d {
                DistributionName::Uniform => {
                    no("mean", f.mean)?;
                    no("sd", f.sd)?;
                    let (low, high) = (need("low", f.low)?, need("high", f.high)?);
                    if low >= high {
                        return Err(bad(
                            "high",
                            format!(
                                "must be above factors[{k}].low = {} (an empty range), got {}",
                                short(low),
                                short(high)
                            ),
                        ));
                    }
                    Distribution::Uniform { low, high }
                }
                DistributionName::Normal => {
                    no("low", f.low)?;
                    no("high", f.high)?;
                    let (mean, sd) = (need("mean", f.mean)?, need("sd", f.sd)?);
                    if sd <= 0.0 {
                        return Err(bad("sd", format!("must be positive, got {}", short(sd))));
                    }
                    Distribution::Normal { mean, sd }
                }
                DistributionName::TruncatedNormal => {
                    let (mean, sd) = (need("mean", f.mean)?, need("sd", f.sd)?);
                    let (low, high) = (need("low", f.low)?, need("high", f.high)?);
                    if sd <= 0.0 {
                        return Err(bad("sd", format!("must be positive, got {}", short(sd))));
                    }
                    if low >= high {
                        return Err(bad(
                            "high",
                            format!(
                                "must be above factors[{k}].low = {} (an empty range), got {}",
                                short(low),
                                short(high)
                            ),
                        ));
                    }
                    let d = Distribution::TruncatedNormal {
                        mean,
                        sd,
                        low,
                        high,
                    };
                    if d.kept_mass().is_nan() || d.kept_mass() <= 1e-9 {
                        return Err(bad("low", format!("the window [{}, {}] holds almost none of the normal's probability (mean {}, sd {})", short(low), short(high), short(mean), short(sd))));
                    }
                    d
                }
            };
            Spec::Distribution(dist)
        }
        (None, None) => {
            return Err(bad(
                "values",
                "missing: a factor needs `values` or `distribution`".into(),
            ));
        }
    };
    if f.each && method == SamplingMethod::Grid && targets.len() > 1 {
        return Err(bad(
            "each",
            format!("a grid over each of the group's {} quantities on its own would have {}^{} samples: sample them (sampling.method = \"random\" or \"latin-hypercube\") or scale them together (each = false)", targets.len(), match &spec { Spec::Values(v) => v.len(), Spec::Distribution(_) => 1 }, targets.len()),
        ));
    }
    let shared = !f.each || targets.len() == 1;
    let columns = if shared {
        vec![Column {
            name: name.clone(),
            targets,
            perturbation,
        }]
    } else {
        targets
            .iter()
            .map(|t| Column {
                name: format!("{name}:{}", t.name()),
                targets: vec![*t],
                perturbation,
            })
            .collect()
    };
    Ok(Factor::Numeric {
        name,
        columns,
        shared,
        spec,
    })
}

fn dist_name(d: DistributionName) -> &'static str {
    match d {
        DistributionName::Uniform => "uniform",
        DistributionName::Normal => "normal",
        DistributionName::TruncatedNormal => "truncated-normal",
    }
}

/// The levels of one `levels` entry (one per fin listed; `mode` absent: no fault).
fn fault_levels(
    c: &Checker,
    path: &Path,
    key: &str,
    l: &LevelFile,
    bases: &[Base],
) -> Result<Vec<Level>> {
    let k = |n: &str| format!("{key}.{n}");
    let bad =
        |n: &str, why: String| -> crate::Error { InputError::invalid(path, k(n), why).into() };
    let Some(mode_name) = l.mode else {
        if !l.fins.is_empty()
            || l.angle_deg.is_some()
            || l.factor.is_some()
            || l.rate_factor.is_some()
            || l.lag_factor.is_some()
            || l.time_s.is_some()
        {
            return Err(bad("mode", "missing: a level without `mode` is the healthy vehicle and takes no fins, angle, factors or time".into()));
        }
        let name = l.name.clone().unwrap_or_else(|| "healthy".into());
        if name.trim().is_empty() || name.contains([',', '"', '\n', '\r']) {
            return Err(bad(
                "name",
                "must not be empty nor hold a comma, quote or line break".into(),
            ));
        }
        return Ok(vec![Level { name, fault: None }]);
    };
    let mode = match mode_name {
        FaultModeName::Stuck => {
            let a = l
                .angle_deg
                .ok_or_else(|| bad("angle_deg", "missing: required by mode = \"stuck\"".into()))?;
            FaultMode::Stuck(c.range(&k("angle_deg"), a, -90.0, 90.0)?.to_radians())
        }
        FaultModeName::Floating => FaultMode::Floating,
        FaultModeName::Effectiveness => {
            let e = l.factor.ok_or_else(|| {
                bad(
                    "factor",
                    "missing: required by mode = \"effectiveness\"".into(),
                )
            })?;
            FaultMode::Effectiveness(c.range(&k("factor"), e, 0.0, 1.0)?)
        }
        FaultModeName::Slow => {
            let r = c.range(&k("rate_factor"), l.rate_factor.unwrap_or(1.0), 1e-3, 1.0)?;
            let g = c.range(&k("lag_factor"), l.lag_factor.unwrap_or(1.0), 1.0, 1000.0)?;
            FaultMode::Slow {
                rate_factor: r,
                lag_factor: g,
            }
        }
    };
    if l.angle_deg.is_some() && mode_name != FaultModeName::Stuck {
        return Err(bad("angle_deg", "is for mode = \"stuck\" only".into()));
    }
    if l.factor.is_some() && mode_name != FaultModeName::Effectiveness {
        return Err(bad("factor", "is for mode = \"effectiveness\" only".into()));
    }
    if (l.rate_factor.is_some() || l.lag_factor.is_some()) && mode_name != FaultModeName::Slow {
        return Err(bad(
            "rate_factor",
            "rate_factor and lag_factor are for mode = \"slow\" only".into(),
        ));
    }
    if l.fins.is_empty() {
        return Err(bad(
            "fins",
            "missing: the fins the fault hits (1 to 4), one level each".into(),
        ));
    }
    let time = c.range(&k("time_s"), l.time_s.unwrap_or(10.0), 0.0, 1e6)?;
    for b in bases {
        if time >= b.scenario.timing.duration_s {
            return Err(bad(
                "time_s",
                format!(
                    "{} s is not within scenario {}'s duration_s = {} s",
                    short(time),
                    b.path.display(),
                    short(b.scenario.timing.duration_s)
                ),
            ));
        }
    }
    let mut out = Vec::new();
    for (i, fin) in l.fins.iter().enumerate() {
        if l.fins[..i].contains(fin) {
            return Err(bad(
                &format!("fins[{i}]"),
                format!("fin {fin} is listed twice"),
            ));
        }
        if !(1..=4).contains(fin) {
            return Err(bad(
                &format!("fins[{i}]"),
                format!("must be a fin number 1 to 4, got {fin}"),
            ));
        }
        // The angle as the file gave it (not its round trip through radians).
        let what = match mode {
            FaultMode::Stuck(_) => format!("stuck{}", short(l.angle_deg.unwrap_or(0.0))),
            FaultMode::Floating => "floating".into(),
            FaultMode::Effectiveness(e) => format!("effectiveness{}", short(e)),
            FaultMode::Slow {
                rate_factor,
                lag_factor,
            } => {
                format!("slow{}x{}", short(rate_factor), short(lag_factor))
            }
        };
        let name = match &l.name {
            Some(n) if l.fins.len() == 1 => n.clone(),
            Some(n) => format!("{n}-fin{fin}"),
            None => format!("fin{fin}-{what}-{}", l.known.name()),
        };
        if name.trim().is_empty() || name.contains([',', '"', '\n', '\r']) {
            return Err(bad(
                "name",
                "must not be empty nor hold a comma, quote or line break".into(),
            ));
        }
        out.push(Level {
            name: name.clone(),
            fault: Some(FaultLevel {
                name,
                fin: (*fin - 1) as usize,
                mode,
                time_s: time,
                known: l.known,
            }),
        });
    }
    Ok(out)
}

fn criterion(
    path: &Path,
    k: usize,
    f: &CriterionFile,
    bases: &[Base],
    factors: &[Factor],
    allocators: &[Method],
    controllers: &[ControllerKind],
) -> Result<Criterion> {
    let key = |n: &str| format!("criteria[{k}].{n}");
    let bad =
        |n: &str, why: String| -> crate::Error { InputError::invalid(path, key(n), why).into() };
    // A filter naming what the campaign does not fly would never apply: refused.
    for (i, c) in f.controllers.iter().flatten().enumerate() {
        if !controllers.contains(c) {
            return Err(bad(
                &format!("controllers[{i}]"),
                format!("`{}` is not one of the campaign's controllers", c.name()),
            ));
        }
    }
    for (i, a) in f.allocators.iter().flatten().enumerate() {
        if !allocators.contains(a) {
            return Err(bad(
                &format!("allocators[{i}]"),
                format!(
                    "`{}` is not one of the campaign's allocators (top-level `allocators`)",
                    method_name(*a)
                ),
            ));
        }
    }
    let metric = metric_names().position(|m| m == f.metric).ok_or_else(|| {
        bad(
            "metric",
            format!(
                "`{}` is not a metric; the metrics are: {}",
                f.metric,
                metric_names().collect::<Vec<_>>().join(", ")
            ),
        )
    })?;
    let c = Checker::new(path);
    let bound = match (f.max, f.min, f.relative_to) {
        (Some(m), None, None) => Bound::Max(c.finite(&key("max"), m)?),
        (None, Some(m), None) => Bound::Min(c.finite(&key("min"), m)?),
        (None, None, Some(r)) => {
            if !allocators.contains(&r) {
                return Err(bad(
                    "relative_to",
                    format!("`{}` is not one of the campaign's allocators (a paired criterion compares a run with its twin under that allocator)", method_name(r)),
                ));
            }
            Bound::Paired {
                relative_to: r,
                margin: c.range(&key("margin"), f.margin.unwrap_or(0.0), 0.0, 1e3)?,
                floor: c.range(&key("floor"), f.floor.unwrap_or(0.0), 0.0, 1e12)?,
            }
        }
        (None, None, None) => {
            return Err(bad(
                "max",
                "missing: a criterion needs `max`, `min` or `relative_to`".into(),
            ));
        }
        _ => {
            return Err(bad(
                "max",
                "give one of `max`, `min` and `relative_to`".into(),
            ))
        }
    };
    if !matches!(bound, Bound::Paired { .. }) && (f.margin.is_some() || f.floor.is_some()) {
        return Err(bad(
            "margin",
            "margin and floor are for a paired criterion (`relative_to`)".into(),
        ));
    }
    let scenarios = match &f.scenarios {
        None => None,
        Some(v) => Some(
            v.iter()
                .enumerate()
                .map(|(i, n)| {
                    bases.iter().position(|b| &b.name == n).ok_or_else(|| {
                        bad(
                            &format!("scenarios[{i}]"),
                            format!(
                                "`{n}` is not one of the campaign's scenarios ({})",
                                bases
                                    .iter()
                                    .map(|b| b.name.as_str())
                                    .collect::<Vec<_>>()
                                    .join(", ")
                            ),
                        )
                    })
                })
                .collect::<Result<Vec<_>>>()?,
        ),
    };
    let level_factors: Vec<(&str, &[Level])> = factors
        .iter()
        .filter_map(|f| match f {
            Factor::Levels { name, levels } => Some((name.as_str(), levels.as_slice())),
            Factor::Numeric { .. } => None,
        })
        .collect();
    let mut levels = Vec::new();
    for (fname, names) in f.levels.iter().flatten() {
        let Some(fi) = level_factors.iter().position(|(n, _)| n == fname) else {
            return Err(bad(
                &format!("levels.{fname}"),
                format!("`{fname}` is not a levels factor of the campaign"),
            ));
        };
        let mut idx = Vec::new();
        for (i, n) in names.iter().enumerate() {
            let j = level_factors[fi]
                .1
                .iter()
                .position(|l| &l.name == n)
                .ok_or_else(|| {
                    bad(
                        &format!("levels.{fname}[{i}]"),
                        format!("`{n}` is not a level of factor `{fname}`"),
                    )
                })?;
            idx.push(j);
        }
        levels.push((fi, idx));
    }
    let name = match &f.name {
        Some(n) => n.clone(),
        None => match bound {
            Bound::Max(m) => format!("{}<={}", f.metric, short(m)),
            Bound::Min(m) => format!("{}>={}", f.metric, short(m)),
            Bound::Paired { relative_to, .. } => {
                format!("{}<={}", f.metric, method_name(relative_to))
            }
        },
    };
    if name.contains([',', '"', '\n', '\r', ';']) {
        return Err(bad(
            "name",
            "must not hold a comma, semicolon, quote or line break".into(),
        ));
    }
    if super::results::NOT_FLOWN.contains(&name.as_str())
        || ["lost_control", "tracking_degraded"].contains(&name.as_str())
    {
        return Err(bad(
            "name",
            format!("`{name}` is the name of a built-in failure; choose another"),
        ));
    }
    Ok(Criterion {
        name,
        metric,
        bound,
        controllers: f.controllers.clone(),
        allocators: f.allocators.clone(),
        scenarios,
        levels,
    })
}

impl Criterion {
    /// Whether it applies to a run of base `base`, controller `kind`, allocator `alloc` and
    /// level indices `levels`.
    pub fn applies(
        &self,
        base: usize,
        kind: ControllerKind,
        alloc: Option<Method>,
        levels: &[usize],
    ) -> bool {
        let alloc_ok = match (&self.allocators, self.bound, alloc) {
            (Some(v), _, Some(a)) => v.contains(&a),
            (Some(_), _, None) => false,
            (None, Bound::Paired { relative_to, .. }, a) => a != Some(relative_to),
            (None, _, _) => true,
        };
        alloc_ok
            && self.controllers.as_ref().is_none_or(|c| c.contains(&kind))
            && self.scenarios.as_ref().is_none_or(|s| s.contains(&base))
            && self
                .levels
                .iter()
                .all(|(f, ok)| levels.get(*f).is_some_and(|l| ok.contains(l)))
    }
}

/// A summary of the plan for `--dry-run`: runs, cells and what they are made of.
pub fn describe(c: &Campaign) -> String {
    let mut m: BTreeMap<&str, String> = BTreeMap::new();
    m.insert(
        "scenarios",
        c.bases
            .iter()
            .map(|b| b.name.as_str())
            .collect::<Vec<_>>()
            .join(", "),
    );
    m.insert(
        "controllers",
        c.controllers
            .iter()
            .map(|k| k.name())
            .collect::<Vec<_>>()
            .join(", "),
    );
    m.insert(
        "allocators",
        (0..c.allocators.len())
            .map(|a| c.allocator_name(a))
            .collect::<Vec<_>>()
            .join(", "),
    );
    let mut s = format!(
        "campaign {}: {} runs ({} samples by {} x {} scenarios x {} seeds x {} controllers x {} allocators)\n",
        c.name,
        c.runs(),
        c.samples,
        c.method.name(),
        c.bases.len(),
        c.seeds,
        c.controllers.len(),
        c.allocators.len()
    );
    for (k, v) in m {
        s.push_str(&format!("  {k}: {v}\n"));
    }
    s.push_str(&format!(
        "  design: {}\n",
        if c.redesign {
            "redesigned on each perturbed vehicle"
        } else {
            "once, on the nominal vehicle (perturbations apply to the plant)"
        }
    ));
    s
}
