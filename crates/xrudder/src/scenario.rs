//! Scenario files: vehicle, preset, initial state, a timeline of depth and heading commands,
//! duration and steps (documented in `docs/scenarios.md`).

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::design::l1::{BumChoice, L1Config, NmpPolicy};
use crate::design::mrac::MracConfig;
use crate::error::{InputError, Result};

/// `"orthogonal"` or `"paper"`.
pub fn parse_bum(s: &str) -> Option<BumChoice> {
    match s {
        "orthogonal" => Some(BumChoice::Orthogonal),
        "paper" => Some(BumChoice::Paper),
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
use crate::params::{
    horizontal_weights, read_toml, roll_weights, vertical_weights, Checker, ControllerWeights,
    HorizontalWeightsFile, RollWeightsFile, Vehicle, VerticalWeightsFile,
};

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
    #[serde(default)]
    environment: EnvironmentFile,
    #[serde(default)]
    controller: ControllerOverrideFile,
    l1: Option<L1File>,
    mrac: Option<MracFile>,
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

/// Environment of the run (this issue: a constant current; waves and sensors come later).
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Environment {
    /// Current velocity, NED, m/s (the direction is where it flows to).
    pub current_ned: [f64; 3],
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
    /// Controller weights (vehicle file, with the scenario's overrides).
    pub weights: ControllerWeights,
    /// L1 parameters (defaults of `L1Config` with the scenario's `[l1]` keys).
    pub l1: L1Config,
    /// MRAC parameters.
    pub mrac: MracConfig,
}

impl Scenario {
    /// Load a scenario and its vehicle. `preset` overrides the scenario's and the vehicle's.
    pub fn from_file(path: &Path, preset: Option<&str>) -> Result<Scenario> {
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
        let vehicle = Vehicle::from_file(&vpath, preset)?;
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
        let environment = Environment {
            current_ned: [speed * dir_rad.cos(), speed * dir_rad.sin(), 0.0],
        };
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
        Ok(Scenario {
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
            weights,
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
