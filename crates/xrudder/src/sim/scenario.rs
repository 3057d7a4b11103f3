//! Scenario files: vehicle, preset, initial state, a timeline of depth and heading commands,
//! duration and steps (documented in `docs/scenarios.md`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::design::l1::{BumChoice, L1Config, NmpPolicy};
use crate::design::mrac::MracConfig;
use crate::environment::current::{Current, CurrentConfig, GaussMarkov};
use crate::environment::waves::{SeaState, Spectrum, WaveField};
use crate::error::{InputError, Result};
use crate::navigation::estimation::EstimatorConfig;
use crate::navigation::sensors::SensorConfig;

/// `"orthogonal"` or `"paper"`.
pub fn parse_bum(s: &str) -> Option<BumChoice> {
    match s {
        "orthogonal" => Some(BumChoice::Orthogonal),
        "paper" => Some(BumChoice::Paper),
        _ => None,
    }
}

/// `"pseudo-inverse"`, `"weighted"`, `"redistributed"` or `"failure-aware"`.
pub fn parse_method(s: &str) -> Option<xrudder_core::allocation::Method> {
    use xrudder_core::allocation::Method;
    match s {
        "pseudo-inverse" => Some(Method::PseudoInverse),
        "weighted" => Some(Method::Weighted),
        "redistributed" => Some(Method::Redistributed),
        "failure-aware" => Some(Method::FailureAware),
        _ => None,
    }
}

/// `"continuous"` or `"sampled"`.
pub fn parse_predictor(s: &str) -> Option<crate::design::l1::Predictor> {
    use crate::design::l1::Predictor;
    match s {
        "continuous" => Some(Predictor::Continuous),
        "sampled" => Some(Predictor::Sampled),
        _ => None,
    }
}

/// `"static"` or `"mirror"`.
pub fn parse_nmp(s: &str) -> Option<NmpPolicy> {
    match s {
        "static" => Some(NmpPolicy::Static),
        "mirror" => Some(NmpPolicy::Mirror),
        _ => None,
    }
}
use crate::input::{read_toml, Checker};
use crate::vehicle::file::{
    horizontal_weights, roll_weights, vertical_weights, HorizontalWeightsFile, ParsedVehicle,
    RollWeightsFile, VerticalWeightsFile,
};
use crate::vehicle::params::{ControllerWeights, Vehicle};

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ScenarioFile {
    name: String,
    #[serde(default)]
    description: String,
    vehicle: String,
    preset: Option<String>,
    duration_s: f64,
    #[serde(default = "default_plant_dt")]
    plant_dt_s: f64,
    #[serde(default = "default_control_dt")]
    control_dt_s: f64,
    initial: InitialFile,
    commands: Vec<CommandFile>,
    seed: Option<u64>,
    #[serde(default)]
    environment: EnvironmentFile,
    #[serde(default)]
    controller: ControllerOverrideFile,
    l1: Option<L1File>,
    mrac: Option<MracFile>,
    #[serde(default)]
    faults: Vec<FaultFile>,
    allocation: Option<AllocationFile>,
    fault_detection: Option<DetectionFile>,
    sensors: Option<SensorsFile>,
    estimator: Option<EstimatorFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct SensorsFile {
    enabled: bool,
    profile: Option<String>,
    depth: Option<ChannelFile>,
    attitude: Option<ChannelFile>,
    heading: Option<ChannelFile>,
    gyro: Option<ChannelFile>,
    dvl: Option<ChannelFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct ChannelFile {
    rate_hz: Option<f64>,
    noise_sigma: Option<f64>,
    bias_sigma: Option<f64>,
    bias_drift_sigma: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct EstimatorFile {
    process_noise_scale: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct FaultFile {
    time_s: f64,
    fin: usize,
    mode: String,
    angle_deg: Option<f64>,
    factor: Option<f64>,
    rate_factor: Option<f64>,
    lag_factor: Option<f64>,
    known_at_s: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct AllocationFile {
    method: Option<String>,
    saturation: Option<String>,
    priority: Option<Vec<String>>,
    weights: Option<[f64; 4]>,
    rate_limited: Option<bool>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct DetectionFile {
    enabled: bool,
    threshold_deg: Option<f64>,
    still_deg: Option<f64>,
    persistence_s: Option<f64>,
}

/// What happens to a fin at a fault.
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum FaultMode {
    /// Stuck at this angle, rad.
    Stuck(f64),
    /// Disconnected: weathervanes, no lift.
    Floating,
    /// Lift times this factor (0–1).
    Effectiveness(f64),
    /// Slow servo: rate limit times `rate_factor`, time constant times `lag_factor`.
    Slow {
        /// Multiplier of the rate limit (0–1].
        rate_factor: f64,
        /// Multiplier of the time constant (≥ 1).
        lag_factor: f64,
    },
}

/// A fin fault on the scenario's timeline.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultEvent {
    /// When it happens in the plant, s.
    pub time_s: f64,
    /// Which fin, 0-based (the file counts from 1).
    pub fin: usize,
    /// What happens.
    pub mode: FaultMode,
    /// When the controller is told of it, s (`None`: never; only a detector can find it).
    pub known_at_s: Option<f64>,
}

/// Allocation settings of a scenario.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct AllocationConfig {
    /// Distribution method.
    pub method: xrudder_core::allocation::Method,
    /// Saturation handling.
    pub saturation: xrudder_core::allocation::SaturationMode,
    /// Priority order under saturation.
    pub priority: [xrudder_core::allocation::Axis; 3],
    /// Fin weights.
    pub weights: [f64; 4],
    /// Whether commands are limited to what the fins can move in one control period.
    pub rate_limited: bool,
}

impl Default for AllocationConfig {
    fn default() -> Self {
        use xrudder_core::allocation::{Axis, Method, SaturationMode};
        AllocationConfig {
            method: Method::PseudoInverse,
            saturation: SaturationMode::Priority,
            priority: [Axis::Stern, Axis::Roll, Axis::Rudder],
            weights: [1.0; 4],
            rate_limited: false,
        }
    }
}

/// Fin-failure detection settings (`docs/allocation.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct DetectionConfig {
    /// Mismatch between command and measured fin angle, rad.
    pub threshold_rad: f64,
    /// The fin counts as not moving below this change per control step, rad.
    pub still_rad: f64,
    /// How long the mismatch must last, s.
    pub persistence_s: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct L1File {
    ts_s: Option<f64>,
    bandwidth_radps: Option<f64>,
    filter_order: Option<u8>,
    filter_damping: Option<f64>,
    bum: Option<String>,
    nmp: Option<String>,
    sigma_max: Option<f64>,
    predictor: Option<String>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct MracFile {
    gamma: Option<f64>,
    theta_max: Option<f64>,
    epsilon: Option<f64>,
}

fn default_plant_dt() -> f64 {
    0.01
}
fn default_control_dt() -> f64 {
    0.1
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct InitialFile {
    depth_m: f64,
    heading_deg: f64,
    speed_mps: Option<f64>,
    #[serde(default)]
    north_m: f64,
    #[serde(default)]
    east_m: f64,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CommandFile {
    time_s: f64,
    depth_m: Option<f64>,
    heading_deg: Option<f64>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct EnvironmentFile {
    #[serde(default)]
    current_speed_mps: f64,
    #[serde(default)]
    current_direction_deg: f64,
    current_variation: Option<CurrentVariationFile>,
    waves: Option<WavesFile>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct CurrentVariationFile {
    speed_sigma_mps: Option<f64>,
    speed_tau_s: Option<f64>,
    direction_sigma_deg: Option<f64>,
    direction_tau_s: Option<f64>,
    speed_min_mps: Option<f64>,
    speed_max_mps: Option<f64>,
    shear_per_m: Option<f64>,
    reference_depth_m: Option<f64>,
}

#[derive(Debug, Deserialize)]
#[serde(deny_unknown_fields)]
struct WavesFile {
    hs_m: f64,
    tp_s: f64,
    spectrum: String,
    gamma: Option<f64>,
    direction_deg: f64,
    components: Option<usize>,
}

#[derive(Debug, Default, Deserialize)]
#[serde(deny_unknown_fields)]
struct ControllerOverrideFile {
    vertical: Option<VerticalWeightsFile>,
    horizontal: Option<HorizontalWeightsFile>,
    roll: Option<RollWeightsFile>,
}

/// Initial condition (the rest of the state is the trim point).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Initial {
    /// Depth, m.
    pub depth_m: f64,
    /// Heading, rad.
    pub heading_rad: f64,
    /// Surge speed, m/s (`None`: the trim speed).
    pub speed_mps: Option<f64>,
    /// North position, m.
    pub north_m: f64,
    /// East position, m.
    pub east_m: f64,
}

/// A step in the commands at `time_s`; `None` keeps the previous value.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct CommandPoint {
    /// When it takes effect, s.
    pub time_s: f64,
    /// New depth command, m.
    pub depth_m: Option<f64>,
    /// New heading command, rad.
    pub heading_rad: Option<f64>,
}

/// Environment of the run: current and waves (`docs/scenarios.md`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Environment {
    /// The current: constant speed and direction (where it flows to), optional Gauss–Markov
    /// variation and depth profile.
    pub current: CurrentConfig,
    /// Waves, if any.
    pub waves: Option<SeaState>,
}

/// A checked scenario with its vehicle loaded.
#[derive(Debug, Clone)]
pub struct Scenario {
    /// Name.
    pub name: String,
    /// Free text.
    pub description: String,
    /// The file.
    pub source: PathBuf,
    /// The vehicle (preset applied).
    pub vehicle: Vehicle,
    /// Duration, s.
    pub duration_s: f64,
    /// Plant (RK4) step, s.
    pub plant_dt_s: f64,
    /// Controller period T, s (a whole multiple of the plant step).
    pub control_dt_s: f64,
    /// Initial condition.
    pub initial: Initial,
    /// Command timeline, sorted by time.
    pub commands: Vec<CommandPoint>,
    /// Environment.
    pub environment: Environment,
    /// Seed of everything random in the run (waves, current variation, sensor noise).
    pub seed: u64,
    /// Controller weights (vehicle file, with the scenario's overrides).
    pub weights: ControllerWeights,
    /// L1 parameters (defaults of `L1Config` with the scenario's `[l1]` keys).
    pub l1: L1Config,
    /// MRAC parameters.
    pub mrac: MracConfig,
    /// Fin faults, in time order.
    pub faults: Vec<FaultEvent>,
    /// Allocation settings.
    pub allocation: AllocationConfig,
    /// Fin-failure detection, if enabled.
    pub detection: Option<DetectionConfig>,
    /// Sensors (SI). `None`: perfect sensing, the controllers read the true state.
    pub sensors: Option<SensorConfig>,
    /// Kalman-filter settings, used with `sensors`.
    pub estimator: EstimatorConfig,
}

/// A scenario file read and checked, its vehicle parsed but not yet built (calibration and
/// trim are model steps: [`ParsedScenario::build`]).
#[derive(Debug, Clone)]
pub struct ParsedScenario {
    vehicle: ParsedVehicle,
    scenario: Scenario,
}

impl ParsedScenario {
    /// The checked scenario; its `vehicle` is the vehicle as read, before calibration and trim.
    pub fn as_read(&self) -> &Scenario {
        &self.scenario
    }

    /// Build the vehicle (calibration, thrust trim): the scenario the simulator runs.
    pub fn build(self) -> Result<Scenario> {
        let mut scenario = self.scenario;
        scenario.vehicle = self.vehicle.build()?;
        Ok(scenario)
    }
}

impl Scenario {
    /// Read, check and build a scenario and its vehicle: [`Scenario::parse`] then
    /// [`ParsedScenario::build`]. `preset` overrides the scenario's and the vehicle's.
    pub fn from_file(path: &Path, preset: Option<&str>) -> Result<Scenario> {
        Scenario::parse(path, preset)?.build()
    }

    /// Read and check a scenario and its vehicle file without building the vehicle.
    /// `preset` overrides the scenario's and the vehicle's.
    pub fn parse(path: &Path, preset: Option<&str>) -> Result<ParsedScenario> {
        let f: ScenarioFile = read_toml(path)?;
        let c = Checker::new(path);
        let dir = path.parent().unwrap_or(Path::new("."));
        let vpath = dir.join(&f.vehicle);
        if !vpath.is_file() {
            return Err(InputError::invalid(
                path,
                "vehicle",
                format!(
                    "vehicle file {} does not exist (paths are relative to the scenario file)",
                    vpath.display()
                ),
            )
            .into());
        }
        let preset = preset.or(f.preset.as_deref());
        let parsed_vehicle = ParsedVehicle::from_file(&vpath, preset)?;
        let vehicle = parsed_vehicle.as_read().clone();
        let duration = c.range("duration_s", f.duration_s, 1e-3, 1e6)?;
        let plant_dt = c.range("plant_dt_s", f.plant_dt_s, 1e-5, 0.1)?;
        let control_dt = c.range("control_dt_s", f.control_dt_s, plant_dt, 10.0)?;
        let ratio = control_dt / plant_dt;
        if (ratio - ratio.round()).abs() > 1e-9 * ratio {
            return Err(InputError::invalid(
                path,
                "control_dt_s",
                format!(
                    "must be a whole multiple of plant_dt_s ({plant_dt} s), got {control_dt} s"
                ),
            )
            .into());
        }
        let periods = duration / control_dt;
        if (periods - periods.round()).abs() > 1e-6 * periods.max(1.0) {
            return Err(InputError::invalid(
                path,
                "duration_s",
                format!(
                    "must be a whole multiple of control_dt_s ({control_dt} s), got {duration} s"
                ),
            )
            .into());
        }
        let i = &f.initial;
        let initial = Initial {
            depth_m: c.range("initial.depth_m", i.depth_m, -10.0, 11000.0)?,
            heading_rad: c.finite("initial.heading_deg", i.heading_deg)?.to_radians(),
            speed_mps: match i.speed_mps {
                Some(s) => Some(c.range("initial.speed_mps", s, 0.0, 20.0)?),
                None => None,
            },
            north_m: c.finite("initial.north_m", i.north_m)?,
            east_m: c.finite("initial.east_m", i.east_m)?,
        };
        let mut commands = Vec::with_capacity(f.commands.len());
        let mut last_t = f64::NEG_INFINITY;
        for (k, cmd) in f.commands.iter().enumerate() {
            let key = |n: &str| format!("commands[{k}].{n}");
            let t = c.range(&key("time_s"), cmd.time_s, 0.0, 1e6)?;
            if t < last_t {
                return Err(InputError::invalid(
                    path,
                    key("time_s"),
                    "commands must be in time order",
                )
                .into());
            }
            last_t = t;
            let depth = match cmd.depth_m {
                Some(d) => Some(c.range(&key("depth_m"), d, -10.0, 11000.0)?),
                None => None,
            };
            let heading = match cmd.heading_deg {
                Some(h) => Some(c.finite(&key("heading_deg"), h)?.to_radians()),
                None => None,
            };
            if depth.is_none() && heading.is_none() {
                return Err(InputError::invalid(
                    path,
                    format!("commands[{k}]"),
                    "gives neither depth_m nor heading_deg",
                )
                .into());
            }
            commands.push(CommandPoint {
                time_s: t,
                depth_m: depth,
                heading_rad: heading,
            });
        }
        let e = &f.environment;
        let speed = c.range(
            "environment.current_speed_mps",
            e.current_speed_mps,
            0.0,
            5.0,
        )?;
        let dir_rad = c
            .finite("environment.current_direction_deg", e.current_direction_deg)?
            .to_radians();
        let seed = f.seed.unwrap_or(1);
        let mut current = CurrentConfig::steady(speed, dir_rad);
        if let Some(v) = &e.current_variation {
            let k = |n: &str| format!("environment.current_variation.{n}");
            for (tau, sigma, name) in [
                (v.speed_tau_s, v.speed_sigma_mps, "speed_tau_s"),
                (v.direction_tau_s, v.direction_sigma_deg, "direction_tau_s"),
            ] {
                if tau.is_some() && sigma.is_none() {
                    return Err(InputError::invalid(path, k(name), "given without its sigma (speed_sigma_mps / direction_sigma_deg): no variation would be applied").into());
                }
            }
            if let Some(sig) = v.speed_sigma_mps {
                let tau = v.speed_tau_s.ok_or_else(|| {
                    InputError::invalid(
                        path,
                        k("speed_tau_s"),
                        "missing: required with speed_sigma_mps",
                    )
                })?;
                current.speed_variation = Some(GaussMarkov {
                    sigma: c.range(&k("speed_sigma_mps"), sig, 0.0, 5.0)?,
                    tau_s: c.positive(&k("speed_tau_s"), tau)?,
                });
            }
            if let Some(sig) = v.direction_sigma_deg {
                let tau = v.direction_tau_s.ok_or_else(|| {
                    InputError::invalid(
                        path,
                        k("direction_tau_s"),
                        "missing: required with direction_sigma_deg",
                    )
                })?;
                current.direction_variation = Some(GaussMarkov {
                    sigma: c
                        .range(&k("direction_sigma_deg"), sig, 0.0, 180.0)?
                        .to_radians(),
                    tau_s: c.positive(&k("direction_tau_s"), tau)?,
                });
            }
            let lo = c.range(
                &k("speed_min_mps"),
                v.speed_min_mps.unwrap_or(0.0),
                0.0,
                5.0,
            )?;
            let hi = match v.speed_max_mps {
                Some(h) => c.range(&k("speed_max_mps"), h, lo, 10.0)?,
                None => f64::INFINITY,
            };
            current.speed_bounds_mps = (lo, hi);
            current.shear_per_m =
                c.range(&k("shear_per_m"), v.shear_per_m.unwrap_or(0.0), -10.0, 10.0)?;
            current.reference_depth_m = c.range(
                &k("reference_depth_m"),
                v.reference_depth_m.unwrap_or(0.0),
                -10.0,
                11000.0,
            )?;
        }
        if speed < current.speed_bounds_mps.0 || speed > current.speed_bounds_mps.1 {
            return Err(InputError::invalid(
                path,
                "environment.current_speed_mps",
                format!(
                    "{speed} m/s is outside environment.current_variation's bounds [speed_min_mps, speed_max_mps] = [{}, {}]",
                    current.speed_bounds_mps.0, current.speed_bounds_mps.1
                ),
            )
            .into());
        }
        // Check it now, so a bad combination is an input error naming the file.
        if let Err(err) = Current::new(&current, seed) {
            return Err(InputError::invalid(
                path,
                "environment.current_variation",
                err.to_string(),
            )
            .into());
        }
        let waves = match &e.waves {
            None => None,
            Some(w) => {
                let spectrum = match w.spectrum.as_str() {
                    "pierson-moskowitz" | "pm" => Spectrum::PiersonMoskowitz,
                    "jonswap" => Spectrum::Jonswap { gamma: w.gamma.unwrap_or(3.3) },
                    other => {
                        return Err(InputError::invalid(
                            path,
                            "environment.waves.spectrum",
                            format!("unknown spectrum \"{other}\": expected \"pierson-moskowitz\" or \"jonswap\""),
                        )
                        .into())
                    }
                };
                let sea = SeaState {
                    hs_m: w.hs_m,
                    tp_s: w.tp_s,
                    spectrum,
                    direction_rad: c
                        .finite("environment.waves.direction_deg", w.direction_deg)?
                        .to_radians(),
                    components: w
                        .components
                        .unwrap_or(crate::environment::waves::DEFAULT_COMPONENTS),
                    seed,
                };
                if let Err(err) = WaveField::new(&sea, vehicle.g_mps2) {
                    return Err(
                        InputError::invalid(path, "environment.waves", err.to_string()).into(),
                    );
                }
                Some(sea)
            }
        };
        let environment = Environment { current, waves };
        let mut weights = vehicle.controller;
        if let Some(w) = &f.controller.vertical {
            weights.vertical = vertical_weights(&c, "controller.vertical", w)?;
        }
        if let Some(w) = &f.controller.horizontal {
            weights.horizontal = horizontal_weights(&c, "controller.horizontal", w)?;
        }
        if let Some(w) = &f.controller.roll {
            weights.roll = roll_weights(&c, "controller.roll", w)?;
        }
        let mut l1 = L1Config::default();
        if let Some(l) = &f.l1 {
            if let Some(v) = l.ts_s {
                l1.ts_s = c.range("l1.ts_s", v, 1e-4, control_dt)?;
                let k = control_dt / l1.ts_s;
                if (k - k.round()).abs() > 1e-9 * k {
                    return Err(InputError::invalid(path, "l1.ts_s", format!("the controller period control_dt_s = {control_dt} s must be a whole multiple of it, got {v} s")).into());
                }
            }
            if let Some(v) = l.bandwidth_radps {
                l1.bandwidth_radps = c.range("l1.bandwidth_radps", v, 1e-3, 1e3)?;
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
            if let Some(v) = &l.bum {
                l1.bum = parse_bum(v).ok_or_else(|| {
                    InputError::invalid(
                        path,
                        "l1.bum",
                        format!("unknown value \"{v}\": expected \"orthogonal\" or \"paper\""),
                    )
                })?;
            }
            if let Some(v) = &l.nmp {
                l1.nmp = parse_nmp(v).ok_or_else(|| {
                    InputError::invalid(
                        path,
                        "l1.nmp",
                        format!("unknown value \"{v}\": expected \"static\" or \"mirror\""),
                    )
                })?;
            }
            if let Some(v) = &l.predictor {
                l1.predictor = parse_predictor(v).ok_or_else(|| {
                    InputError::invalid(
                        path,
                        "l1.predictor",
                        format!("unknown value \"{v}\": expected \"continuous\" or \"sampled\""),
                    )
                })?;
            }
            if let Some(v) = l.sigma_max {
                l1.sigma_max = c.positive("l1.sigma_max", v)?;
            }
        }
        let mut mrac = MracConfig::default();
        if let Some(m) = &f.mrac {
            if let Some(v) = m.gamma {
                mrac.gamma = c.range("mrac.gamma", v, 0.0, 1e9)?;
            }
            if let Some(v) = m.theta_max {
                mrac.theta_max = c.positive("mrac.theta_max", v)?;
            }
            if let Some(v) = m.epsilon {
                mrac.epsilon = c.range("mrac.epsilon", v, 1e-6, 10.0)?;
            }
        }
        let mut faults = Vec::with_capacity(f.faults.len());
        for (k, fl) in f.faults.iter().enumerate() {
            let key = |n: &str| format!("faults[{k}].{n}");
            let time_s = c.range(&key("time_s"), fl.time_s, 0.0, 1e6)?;
            if !(1..=4).contains(&fl.fin) {
                return Err(InputError::invalid(
                    path,
                    key("fin"),
                    format!("must be 1, 2, 3 or 4, got {}", fl.fin),
                )
                .into());
            }
            let need = |n: &str, v: Option<f64>| -> Result<f64> {
                v.ok_or_else(|| {
                    InputError::invalid(
                        path,
                        key(n),
                        format!("missing: required for mode = \"{}\"", fl.mode),
                    )
                    .into()
                })
            };
            // Keys of another mode are a mistake, not something to ignore.
            let used: &[&str] = match fl.mode.as_str() {
                "stuck" => &["angle_deg"],
                "effectiveness" => &["factor"],
                "slow" => &["rate_factor", "lag_factor"],
                _ => &[],
            };
            for (name, v) in [
                ("angle_deg", fl.angle_deg),
                ("factor", fl.factor),
                ("rate_factor", fl.rate_factor),
                ("lag_factor", fl.lag_factor),
            ] {
                if v.is_some() && !used.contains(&name) {
                    return Err(InputError::invalid(
                        path,
                        key(name),
                        format!("is not used by mode = \"{}\"", fl.mode),
                    )
                    .into());
                }
            }
            let mode = match fl.mode.as_str() {
                "stuck" => {
                    let a = need("angle_deg", fl.angle_deg)?;
                    FaultMode::Stuck(c.range(&key("angle_deg"), a, -vehicle.fins.max_rad.to_degrees(), vehicle.fins.max_rad.to_degrees())?.to_radians())
                }
                "floating" => FaultMode::Floating,
                "effectiveness" => FaultMode::Effectiveness(c.range(&key("factor"), need("factor", fl.factor)?, 0.0, 1.0)?),
                "slow" => FaultMode::Slow {
                    rate_factor: c.range(&key("rate_factor"), fl.rate_factor.unwrap_or(1.0), 1e-3, 1.0)?,
                    lag_factor: c.range(&key("lag_factor"), fl.lag_factor.unwrap_or(1.0), 1.0, 1e3)?,
                },
                other => {
                    return Err(InputError::invalid(
                        path,
                        key("mode"),
                        format!("unknown value \"{other}\": expected \"stuck\", \"floating\", \"effectiveness\" or \"slow\""),
                    )
                    .into())
                }
            };
            let known_at_s = match fl.known_at_s {
                Some(t) => Some(c.range(&key("known_at_s"), t, time_s, 1e6)?),
                None => None,
            };
            faults.push(FaultEvent {
                time_s,
                fin: fl.fin - 1,
                mode,
                known_at_s,
            });
        }
        faults.sort_by(|a, b| a.time_s.total_cmp(&b.time_s));
        let mut allocation = AllocationConfig::default();
        if let Some(a) = &f.allocation {
            use xrudder_core::allocation::{Axis, SaturationMode};
            if let Some(m) = &a.method {
                allocation.method = parse_method(m).ok_or_else(|| {
                    InputError::invalid(
                        path,
                        "allocation.method",
                        format!("unknown value \"{m}\": expected \"pseudo-inverse\", \"weighted\", \"redistributed\" or \"failure-aware\""),
                    )
                })?;
            }
            if let Some(m) = &a.saturation {
                allocation.saturation = match m.as_str() {
                    "priority" => SaturationMode::Priority,
                    "scale" => SaturationMode::Scale,
                    other => {
                        return Err(InputError::invalid(
                            path,
                            "allocation.saturation",
                            format!(
                                "unknown value \"{other}\": expected \"priority\" or \"scale\""
                            ),
                        )
                        .into())
                    }
                };
            }
            if let Some(p) = &a.priority {
                let mut order = Vec::new();
                for (k, name) in p.iter().enumerate() {
                    order.push(match name.as_str() {
                        "stern" | "depth" => Axis::Stern,
                        "rudder" | "heading" => Axis::Rudder,
                        "roll" => Axis::Roll,
                        other => {
                            return Err(InputError::invalid(
                                path,
                                format!("allocation.priority[{k}]"),
                                format!("unknown axis \"{other}\": expected \"stern\" (depth), \"rudder\" (heading) or \"roll\""),
                            )
                            .into())
                        }
                    });
                }
                let ok = order.len() == 3
                    && [Axis::Stern, Axis::Rudder, Axis::Roll]
                        .iter()
                        .all(|a| order.contains(a));
                if !ok {
                    return Err(InputError::invalid(
                        path,
                        "allocation.priority",
                        "must name each of \"stern\", \"rudder\" and \"roll\" once",
                    )
                    .into());
                }
                allocation.priority = [order[0], order[1], order[2]];
            }
            if let Some(w) = a.weights {
                for (k, v) in w.iter().enumerate() {
                    c.positive(&format!("allocation.weights[{k}]"), *v)?;
                }
                allocation.weights = w;
            }
            if let Some(r) = a.rate_limited {
                allocation.rate_limited = r;
            }
        }
        let detection = match &f.fault_detection {
            Some(d) if d.enabled => Some(DetectionConfig {
                threshold_rad: c
                    .range(
                        "fault_detection.threshold_deg",
                        d.threshold_deg.unwrap_or(3.0),
                        0.01,
                        45.0,
                    )?
                    .to_radians(),
                still_rad: c
                    .range(
                        "fault_detection.still_deg",
                        d.still_deg.unwrap_or(0.2),
                        0.0,
                        10.0,
                    )?
                    .to_radians(),
                persistence_s: c.range(
                    "fault_detection.persistence_s",
                    d.persistence_s.unwrap_or(1.0),
                    control_dt,
                    100.0,
                )?,
            }),
            _ => None,
        };
        let sensors = match &f.sensors {
            Some(sf) if sf.enabled => {
                let mut cfg = match sf.profile.as_deref().unwrap_or("typical") {
                    "typical" => SensorConfig::typical(),
                    "perfect" => SensorConfig::perfect(),
                    other => {
                        return Err(InputError::invalid(
                            path,
                            "sensors.profile",
                            format!(
                                "unknown value \"{other}\": expected \"typical\" or \"perfect\""
                            ),
                        )
                        .into())
                    }
                };
                // Angles in the file are degrees (deg, deg/s), the rest SI.
                let deg = std::f64::consts::PI / 180.0;
                for (name, file, ch, scale) in [
                    ("depth", &sf.depth, &mut cfg.depth, 1.0),
                    ("attitude", &sf.attitude, &mut cfg.attitude, deg),
                    ("heading", &sf.heading, &mut cfg.heading, deg),
                    ("gyro", &sf.gyro, &mut cfg.gyro, deg),
                    ("dvl", &sf.dvl, &mut cfg.dvl, 1.0),
                ] {
                    if let Some(cf) = file {
                        let k = |n: &str| format!("sensors.{name}.{n}");
                        if let Some(v) = cf.rate_hz {
                            ch.rate_hz = c.range(&k("rate_hz"), v, 1e-3, 1e4)?;
                        }
                        if let Some(v) = cf.noise_sigma {
                            ch.noise_sigma = c.range(&k("noise_sigma"), v, 0.0, 1e3)? * scale;
                        }
                        if let Some(v) = cf.bias_sigma {
                            ch.bias_sigma = c.range(&k("bias_sigma"), v, 0.0, 1e3)? * scale;
                        }
                        if let Some(v) = cf.bias_drift_sigma {
                            ch.bias_drift_sigma =
                                c.range(&k("bias_drift_sigma"), v, 0.0, 1e3)? * scale;
                        }
                    }
                }
                if let Err(err) = cfg.validate() {
                    return Err(InputError::invalid(path, "sensors", err.to_string()).into());
                }
                Some(cfg)
            }
            _ => None,
        };
        let mut estimator = EstimatorConfig::default();
        if let Some(ef) = &f.estimator {
            if let Some(v) = ef.process_noise_scale {
                estimator.process_noise_scale = c.positive("estimator.process_noise_scale", v)?;
            }
        }
        let scenario = Scenario {
            sensors,
            estimator,
            faults,
            allocation,
            detection,
            l1,
            mrac,
            name: f.name,
            description: f.description,
            source: path.to_path_buf(),
            vehicle,
            duration_s: duration,
            plant_dt_s: plant_dt,
            control_dt_s: control_dt,
            initial,
            commands,
            environment,
            seed,
            weights,
        };
        Ok(ParsedScenario {
            vehicle: parsed_vehicle,
            scenario,
        })
    }

    /// The commanded (depth m, heading rad) at time `t`: the latest command at or before `t`
    /// for each channel, the initial state before any.
    pub fn reference_at(&self, t: f64) -> (f64, f64) {
        let mut depth = self.initial.depth_m;
        let mut heading = self.initial.heading_rad;
        for c in &self.commands {
            if c.time_s > t + 1e-9 {
                break;
            }
            if let Some(d) = c.depth_m {
                depth = d;
            }
            if let Some(h) = c.heading_rad {
                heading = h;
            }
        }
        (depth, heading)
    }
}
