//! Flight logs for identification: the measured channels and fin commands of a logged run,
//! read from xrudder's sensor log (`simulate --sensor-log`), xrudder's run CSV, or any CSV
//! through a column map file (docs/identification.md § Logs), or from an MCAP run log
//! (`simulate --log-format mcap`, cargo feature `mcap`: `mcap_input`, docs/logs.md § "As input
//! to identify").

use std::path::{Path, PathBuf};

use serde::Deserialize;

use crate::error::{InputError, Result};
use crate::vehicle::model::{IP, IPHI, IPSI, IQ, IR, ITHETA, IU, IV, IW, IZ};
use crate::vehicle::params::N_FINS;

/// The number of measured channels.
pub const N_CHANNELS: usize = 10;

/// A measured channel: one state of the model as a sensor sees it.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Channel {
    /// Depth (pressure sensor), m.
    Depth,
    /// Roll φ (AHRS), rad.
    Roll,
    /// Pitch θ (AHRS), rad.
    Pitch,
    /// Heading ψ (compass), rad.
    Heading,
    /// Roll rate p (gyro), rad/s.
    RollRate,
    /// Pitch rate q (gyro), rad/s.
    PitchRate,
    /// Yaw rate r (gyro), rad/s.
    YawRate,
    /// Surge u over ground (DVL), m/s.
    Surge,
    /// Sway v over ground (DVL), m/s.
    Sway,
    /// Heave w over ground (DVL), m/s.
    Heave,
}

impl Channel {
    /// Every channel, in log order.
    pub const ALL: [Channel; N_CHANNELS] = [
        Channel::Depth,
        Channel::Roll,
        Channel::Pitch,
        Channel::Heading,
        Channel::RollRate,
        Channel::PitchRate,
        Channel::YawRate,
        Channel::Surge,
        Channel::Sway,
        Channel::Heave,
    ];

    /// Its name in column maps and reports.
    pub fn name(self) -> &'static str {
        match self {
            Channel::Depth => "depth",
            Channel::Roll => "roll",
            Channel::Pitch => "pitch",
            Channel::Heading => "heading",
            Channel::RollRate => "roll_rate",
            Channel::PitchRate => "pitch_rate",
            Channel::YawRate => "yaw_rate",
            Channel::Surge => "surge",
            Channel::Sway => "sway",
            Channel::Heave => "heave",
        }
    }

    /// The model state it measures.
    pub fn state_index(self) -> usize {
        match self {
            Channel::Depth => IZ,
            Channel::Roll => IPHI,
            Channel::Pitch => ITHETA,
            Channel::Heading => IPSI,
            Channel::RollRate => IP,
            Channel::PitchRate => IQ,
            Channel::YawRate => IR,
            Channel::Surge => IU,
            Channel::Sway => IV,
            Channel::Heave => IW,
        }
    }

    /// An angle or an angular rate (its log unit may be degrees).
    pub fn angular(self) -> bool {
        matches!(
            self,
            Channel::Roll
                | Channel::Pitch
                | Channel::Heading
                | Channel::RollRate
                | Channel::PitchRate
                | Channel::YawRate
        )
    }

    /// The unit of reports: deg or deg/s for angular channels, m or m/s otherwise.
    pub fn report_unit(self) -> &'static str {
        match self {
            Channel::Depth => "m",
            Channel::Roll | Channel::Pitch | Channel::Heading => "deg",
            Channel::RollRate | Channel::PitchRate | Channel::YawRate => "deg/s",
            _ => "m/s",
        }
    }

    /// Factor from SI to the report unit.
    pub fn report_scale(self) -> f64 {
        if self.angular() {
            180.0 / std::f64::consts::PI
        } else {
            1.0
        }
    }

    /// The channel named `name`.
    pub fn from_name(name: &str) -> Option<Channel> {
        Channel::ALL.into_iter().find(|c| c.name() == name)
    }

    fn index(self) -> usize {
        Channel::ALL.iter().position(|c| *c == self).unwrap_or(0)
    }
}

/// One column of a map: its header name and the factor to SI.
#[derive(Debug, Clone, PartialEq)]
pub struct MappedColumn {
    /// The header name.
    pub column: String,
    /// Value in SI = value in the file × scale.
    pub scale: f64,
}

/// Which CSV columns hold what, and in which units.
#[derive(Debug, Clone, PartialEq)]
pub struct ColumnMap {
    /// Time.
    pub time: MappedColumn,
    /// The four fin commands, fin 1 first (the plant's actuators follow them).
    pub fins: [MappedColumn; N_FINS],
    /// The measured channels present (absent channels are not fitted).
    pub channels: Vec<(Channel, MappedColumn)>,
    /// The noise σ of a channel, SI, where the map gives it (otherwise estimated from the
    /// log).
    pub sigma: Vec<(Channel, f64)>,
    /// The map's name (a file, or `sensor-log` / `run-log`).
    pub name: String,
}

const DEG: f64 = std::f64::consts::PI / 180.0;

impl ColumnMap {
    /// The map of xrudder's sensor log ([`crate::sim::sensor_log::SENSOR_COLUMNS`]).
    pub fn sensor_log() -> ColumnMap {
        let col = |c: &str, s: f64| MappedColumn {
            column: c.to_string(),
            scale: s,
        };
        let names = [
            "depth_m",
            "roll_deg",
            "pitch_deg",
            "heading_deg",
            "roll_rate_dps",
            "pitch_rate_dps",
            "yaw_rate_dps",
            "surge_mps",
            "sway_mps",
            "heave_mps",
        ];
        ColumnMap {
            time: col("time_s", 1.0),
            fins: [1, 2, 3, 4].map(|i| col(&format!("fin{i}_cmd_deg"), DEG)),
            channels: Channel::ALL
                .iter()
                .zip(names)
                .map(|(c, n)| (*c, col(n, if c.angular() { DEG } else { 1.0 })))
                .collect(),
            sigma: Vec::new(),
            name: "sensor-log".into(),
        }
    }

    /// The map of xrudder's run CSV (`simulate`'s DIR/CONTROLLER.csv): its true states
    /// (for a check of the fitter without sensor noise, or a log of another simulator in
    /// that layout).
    pub fn run_log() -> ColumnMap {
        let mut m = ColumnMap::sensor_log();
        m.fins = [1, 2, 3, 4].map(|i| MappedColumn {
            column: format!("fin{i}_deg"),
            scale: DEG,
        });
        m.name = "run-log".into();
        m
    }

    /// A column map file (TOML, docs/identification.md § Column maps).
    ///
    /// # Errors
    ///
    /// The file cannot be read or parsed, or a key is invalid (naming the file and key).
    pub fn from_file(path: &Path) -> Result<ColumnMap> {
        let f: MapFile = crate::input::read_toml(path)?;
        let bad =
            |k: &str, r: String| -> crate::error::Error { InputError::invalid(path, k, r).into() };
        let unit_scale = |key: &str, unit: &str, angular: bool| -> Result<f64> {
            match (unit, angular) {
                ("deg", true) => Ok(DEG),
                ("rad", true) => Ok(1.0),
                ("m", false) | ("m/s", false) | ("si", _) => Ok(1.0),
                _ => Err(bad(
                    key,
                    format!(
                        "unit `{unit}`: expected {}",
                        if angular {
                            "`deg` or `rad`"
                        } else {
                            "`m` (depth) or `m/s` (velocities)"
                        }
                    ),
                )),
            }
        };
        let time_scale = match f.time.unit.as_deref().unwrap_or("s") {
            "s" => 1.0,
            "ms" => 1e-3,
            "us" => 1e-6,
            u => {
                return Err(bad(
                    "time.unit",
                    format!("unit `{u}`: expected `s`, `ms` or `us`"),
                ))
            }
        };
        let fin_scale = unit_scale("fins.unit", f.fins.unit.as_deref().unwrap_or("deg"), true)?;
        let mut channels = Vec::new();
        let mut sigma = Vec::new();
        for (name, c) in &f.channels {
            let key = format!("channels.{name}");
            let ch = Channel::from_name(name).ok_or_else(|| {
                bad(
                    &key,
                    format!(
                        "unknown channel `{name}`: expected one of {}",
                        Channel::ALL.map(|c| c.name()).join(", ")
                    ),
                )
            })?;
            let default_unit = if ch.angular() { "deg" } else { "si" };
            let scale = unit_scale(
                &format!("{key}.unit"),
                c.unit.as_deref().unwrap_or(default_unit),
                ch.angular(),
            )?;
            if let Some(s) = c.sigma {
                if !(s.is_finite() && s > 0.0) {
                    return Err(bad(
                        &format!("{key}.sigma"),
                        format!(
                            "must be a finite number > 0, got {}",
                            crate::input::short(s)
                        ),
                    ));
                }
                sigma.push((ch, s * scale));
            }
            channels.push((
                ch,
                MappedColumn {
                    column: c.column.clone(),
                    scale,
                },
            ));
        }
        if channels.is_empty() {
            return Err(bad("channels", "no measured channel is mapped".into()));
        }
        channels.sort_by_key(|(c, _)| c.index());
        sigma.sort_by_key(|(c, _)| c.index());
        Ok(ColumnMap {
            time: MappedColumn {
                column: f.time.column,
                scale: time_scale,
            },
            fins: f.fins.columns.map(|c| MappedColumn {
                column: c,
                scale: fin_scale,
            }),
            channels,
            sigma,
            name: path.display().to_string(),
        })
    }
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct MapFile {
    time: TimeFile,
    fins: FinsFile,
    channels: std::collections::BTreeMap<String, ChannelFile>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct TimeFile {
    column: String,
    unit: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct FinsFile {
    columns: [String; N_FINS],
    unit: Option<String>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct ChannelFile {
    column: String,
    unit: Option<String>,
    sigma: Option<f64>,
}

/// A logged run: the fin commands at every row and the measured channels where they sampled.
#[derive(Debug, Clone)]
pub struct FlightLog {
    /// The file it was read from.
    pub source: PathBuf,
    /// Row times, s (strictly increasing).
    pub time_s: Vec<f64>,
    /// Fin commands of each row, rad, held until the next row.
    pub fins_rad: Vec<[f64; N_FINS]>,
    /// Each channel's samples in SI (NaN: no sample at that row), in [`Channel::ALL`]
    /// order; the heading unwrapped; an unmapped channel is all NaN.
    pub meas: [Vec<f64>; N_CHANNELS],
    /// Noise σ given by the column map, SI.
    pub sigma: [Option<f64>; N_CHANNELS],
}

impl FlightLog {
    /// The samples of channel `c` (NaN where none).
    pub fn channel(&self, c: Channel) -> &[f64] {
        &self.meas[c.index()]
    }

    /// The number of samples of channel `c`.
    pub fn samples(&self, c: Channel) -> usize {
        self.channel(c).iter().filter(|v| !v.is_nan()).count()
    }

    /// Duration, s.
    pub fn duration_s(&self) -> f64 {
        match (self.time_s.first(), self.time_s.last()) {
            (Some(a), Some(b)) => b - a,
            _ => 0.0,
        }
    }

    /// Read `path` with the column map `map`, or the sensor log's / run CSV's map chosen by
    /// the header when `map` is `None`. A file named `*.mcap` is an MCAP run log written by
    /// `simulate --log-format mcap` (its fields are the CSV's columns; cargo feature `mcap`);
    /// any other file is CSV (comma-separated, one header line).
    ///
    /// # Errors
    ///
    /// The file cannot be read; a mapped column is missing from the header; a cell is not a
    /// number, or is NaN or infinite (a blank cell is "no sample", allowed in measured
    /// channels only); the times are not strictly increasing; fewer than 10 rows. Each error
    /// names the file, the column and the line. For an MCAP file also: it is not an MCAP
    /// file, is truncated or damaged, has no row messages or rows of another schema (see
    /// `mcap_input::read`); a build without the feature `mcap` refuses it.
    pub fn read(path: &Path, map: Option<&ColumnMap>) -> Result<FlightLog> {
        if path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"))
        {
            #[cfg(feature = "mcap")]
            return mcap_input::read(path, map);
            #[cfg(not(feature = "mcap"))]
            return Err(InputError::invalid(
                path,
                "format",
                "an MCAP log needs a build with MCAP support: build xrudder with \
                 `--features mcap` (xrudder-cli: `cargo build -p xrudder-cli --features mcap`), \
                 or give the run's CSV",
            )
            .into());
        }
        let text = crate::input::read_text(path)?;
        FlightLog::parse(&text, path, map)
    }

    /// [`FlightLog::read`] of CSV text already read.
    ///
    /// # Errors
    ///
    /// As [`FlightLog::read`].
    pub fn parse(text: &str, path: &Path, map: Option<&ColumnMap>) -> Result<FlightLog> {
        let mut lines = text.lines().enumerate();
        let header: Vec<&str> = match lines.next() {
            Some((_, h)) => h
                .trim_start_matches('\u{feff}')
                .split(',')
                .map(str::trim)
                .collect(),
            None => {
                return Err(InputError::invalid(path, "header", "the log is empty").into());
            }
        };
        let rows = lines.filter(|(_, l)| !l.trim().is_empty()).map(|(ln, l)| {
            let cells = l.split(',').map(|c| Cell::Text(c.trim())).collect();
            Ok((ln + 1, cells))
        });
        FlightLog::from_table(path, &header, map, "line", rows)
    }

    /// A flight log from a table: the column names `header` and its rows, each with its
    /// number (1-based, named `unit` in errors: "line", "message") and its cells in header
    /// order (a missing cell is blank). The map is chosen by the header when `map` is
    /// `None`. CSV ([`FlightLog::parse`]) and MCAP (`mcap_input`) both come through here,
    /// so the same run read from either gives the same log.
    pub(crate) fn from_table<'a>(
        path: &Path,
        header: &[&str],
        map: Option<&ColumnMap>,
        unit: &str,
        rows: impl Iterator<Item = Result<(usize, Vec<Cell<'a>>)>>,
    ) -> Result<FlightLog> {
        let bad =
            |k: &str, r: String| -> crate::error::Error { InputError::invalid(path, k, r).into() };
        let auto;
        let map = match map {
            Some(m) => m,
            None => {
                auto = if header.contains(&"fin1_cmd_deg") {
                    ColumnMap::sensor_log()
                } else if header.contains(&"fin1_deg") && header.contains(&"heading_deg") {
                    ColumnMap::run_log()
                } else {
                    return Err(bad(
                        "header",
                        "neither xrudder's sensor log (fin1_cmd_deg, ...) nor its run CSV \
                         (fin1_deg, heading_deg, ...): give a column map (--columns FILE)"
                            .into(),
                    ));
                };
                &auto
            }
        };
        let find = |c: &MappedColumn| -> Result<usize> {
            header.iter().position(|h| *h == c.column).ok_or_else(|| {
                bad(
                    &c.column,
                    format!("column missing from the header (column map {})", map.name),
                )
            })
        };
        let it = find(&map.time)?;
        let mut ifin = [0usize; N_FINS];
        for (i, c) in map.fins.iter().enumerate() {
            ifin[i] = find(c)?;
        }
        let mut ich = Vec::new();
        for (ch, c) in &map.channels {
            ich.push((*ch, find(c)?, c));
        }
        let mut log = FlightLog {
            source: path.to_path_buf(),
            time_s: Vec::new(),
            fins_rad: Vec::new(),
            meas: Default::default(),
            sigma: [None; N_CHANNELS],
        };
        for (ch, s) in &map.sigma {
            log.sigma[ch.index()] = Some(*s);
        }
        for row in rows {
            let (ln, cells) = row?;
            let cell = |j: usize, c: &MappedColumn, blank_ok: bool| -> Result<f64> {
                let blank = || {
                    if blank_ok {
                        Ok(f64::NAN)
                    } else {
                        Err(bad(
                            &c.column,
                            format!("{unit} {ln}: blank (a value is required in every row)"),
                        ))
                    }
                };
                let v = match cells.get(j) {
                    None | Some(Cell::Text("")) => return blank(),
                    // In a binary log NaN is the blank: no sample.
                    Some(Cell::Value(v)) if v.is_nan() => return blank(),
                    Some(Cell::Value(v)) => *v,
                    Some(Cell::Text(s)) => match s.parse::<f64>() {
                        Ok(v) => v,
                        Err(_) => {
                            return Err(bad(
                                &c.column,
                                format!("{unit} {ln}: `{s}` is not a number"),
                            ))
                        }
                    },
                };
                if v.is_finite() {
                    Ok(v * c.scale)
                } else {
                    Err(bad(
                        &c.column,
                        format!(
                            "{unit} {ln}: {} is not a finite number (leave the cell blank for \
                             no sample)",
                            crate::input::short(v)
                        ),
                    ))
                }
            };
            let t = cell(it, &map.time, false)?;
            if let Some(&tp) = log.time_s.last() {
                if t <= tp {
                    return Err(bad(
                        &map.time.column,
                        format!("{unit} {ln}: time {t} s does not increase (previous row {tp} s)"),
                    ));
                }
            }
            let mut fins = [0.0; N_FINS];
            for i in 0..N_FINS {
                fins[i] = cell(ifin[i], &map.fins[i], false)?;
            }
            log.time_s.push(t);
            log.fins_rad.push(fins);
            let row = log.time_s.len() - 1;
            for m in log.meas.iter_mut() {
                m.push(f64::NAN);
            }
            for (ch, j, c) in &ich {
                log.meas[ch.index()][row] = cell(*j, c, true)?;
            }
        }
        if log.time_s.len() < 10 {
            return Err(bad(
                &map.time.column,
                format!(
                    "the log has {} rows: at least 10 are needed",
                    log.time_s.len()
                ),
            ));
        }
        // The compass heading is wrapped; the model's is integrated.
        let h = &mut log.meas[Channel::Heading.index()];
        let mut last: Option<f64> = None;
        let mut turns = 0.0;
        let tau = std::f64::consts::TAU;
        for v in h.iter_mut().filter(|v| !v.is_nan()) {
            if let Some(p) = last {
                let raw = *v + turns;
                let d = raw - p;
                if d > std::f64::consts::PI {
                    turns -= tau;
                } else if d < -std::f64::consts::PI {
                    turns += tau;
                }
            }
            *v += turns;
            last = Some(*v);
        }
        Ok(log)
    }
}

/// One cell of a table row given to [`FlightLog::from_table`].
#[derive(Debug, Clone, Copy)]
pub(crate) enum Cell<'a> {
    /// The text of a CSV cell (empty: blank).
    Text(&'a str),
    /// A value of a binary log (NaN: blank).
    #[cfg_attr(not(feature = "mcap"), allow(dead_code))]
    Value(f64),
}

#[cfg(feature = "mcap")]
#[path = "mcap_input.rs"]
pub mod mcap_input;

#[cfg(all(test, not(feature = "mcap")))]
mod tests {
    #[test]
    fn an_mcap_log_without_the_feature_says_how_to_build() {
        let p = std::path::Path::new("run.mcap");
        let e = super::FlightLog::read(p, None).unwrap_err().to_string();
        assert!(
            e.starts_with("run.mcap") && e.contains("--features mcap"),
            "{e}"
        );
    }
}
