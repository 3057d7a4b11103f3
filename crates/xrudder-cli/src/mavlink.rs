//! `xrudder sil` and `xrudder autopilot` (cargo feature `mavlink`): thin glue around the
//! `xrudder-mavlink` crate (docs/deploy.md § MAVLink).

use std::path::{Path, PathBuf};

use anyhow::{Context, Result};
use clap::Args;
use xrudder::sim::log_format::LogFormat;
use xrudder_core::gains::{ControllerKind, GainSet};
use xrudder_mavlink::autopilot::{AutopilotOptions, Controller};
use xrudder_mavlink::link::{Endpoint, Link};
use xrudder_mavlink::sil::{SilError, SilOptions};

use crate::{file_name, Usage};

/// The MAVLink system and component ids both bridges send as.
const SYSTEM_ID: u8 = 1;
const COMPONENT_ID: u8 = 1;

/// Largest gains or replay file read, bytes.
const MAX_FILE: u64 = 4 << 20;

/// `xrudder sil`.
#[derive(Args)]
pub struct SilArgs {
    /// Scenario file (TOML), e.g. scenarios/paper-heading.toml (commands, no waypoints).
    scenario: PathBuf,
    /// Where to listen for the external autopilot: udpin:HOST:PORT.
    #[arg(long)]
    mavlink: String,
    /// Linear-model preset, overriding the scenario's.
    #[arg(long)]
    preset: Option<String>,
    /// Output directory (sil.csv or sil.mcap, sil-metrics.json).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The log's format: csv (DIR/sil.csv) or mcap (DIR/sil.mcap, ROS 2 profile; needs a
    /// build with the `mcap` feature). docs/logs.md.
    #[arg(long, default_value = "csv", value_name = "FORMAT", value_parser = crate::log_format)]
    log_format: LogFormat,
    /// Longest wait for the peer's first message and for each actuator reply, s.
    #[arg(long, default_value_t = 10.0)]
    timeout_s: f64,
}

/// `xrudder autopilot`.
#[derive(Args)]
pub struct AutopilotArgs {
    /// Gains file (binary, from `xrudder design --export`).
    gains: PathBuf,
    /// Controller of the gains file to fly: lqr, l1ac, mrac, pid, smc.
    #[arg(long, default_value = "lqr", value_parser = file_name::<ControllerKind>)]
    controller: ControllerKind,
    /// The vehicle or simulator: udpout:HOST:PORT (or udpin:HOST:PORT to wait for it).
    #[arg(long, required_unless_present = "replay")]
    mavlink: Option<String>,
    /// No state for this long (wall clock) holds the last safe command, s.
    #[arg(long, default_value_t = 1.0)]
    link_timeout_s: f64,
    /// Stop after this long (wall clock), s, and print the counts; default: until killed.
    #[arg(long)]
    duration_s: Option<f64>,
    /// No socket: print the commands for the recorded state rows of FILE
    /// (xrudder-mavlink's replay format).
    #[arg(long, value_name = "FILE", conflicts_with = "mavlink")]
    replay: Option<PathBuf>,
}

fn read_limited(path: &Path, what: &str) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path)
        .with_context(|| format!("{}: cannot read the {what}", path.display()))?;
    if !meta.is_file() || meta.len() > MAX_FILE {
        return Err(Usage(format!(
            "{}: the {what} must be a regular file of at most 4 MiB",
            path.display()
        ))
        .into());
    }
    std::fs::read(path).with_context(|| format!("{}: cannot read the {what}", path.display()))
}

fn endpoint(text: &str) -> Result<Endpoint> {
    Endpoint::parse(text).map_err(|e| Usage(e.to_string()).into())
}

fn positive(v: f64, flag: &str) -> Result<()> {
    crate::usage(v.is_finite() && v > 0.0 && v <= 1e6, || {
        format!("{flag}: must be within (0, 1e6] s")
    })
}

/// Run `xrudder sil`.
pub fn sil(a: &SilArgs) -> Result<usize> {
    positive(a.timeout_s, "--timeout-s")?;
    crate::check_log_format(a.log_format)?;
    let ep = endpoint(&a.mavlink)?;
    let scn = crate::load_scenario(&a.scenario, a.preset.as_deref(), &crate::Tuning::default())?;
    xrudder_mavlink::sil::check(&scn).map_err(|e| Usage(e.to_string()))?;
    let mut link = Link::open(ep, SYSTEM_ID, COMPONENT_ID)?;
    let mut st = crate::outputs::begin(&a.out)?;
    let name = format!("sil.{}", a.log_format.extension());
    let staged = st.path(&name)?;
    let file = a.log_format.create_sink(&staged)?;
    let mut sink = xrudder::sim::log::Tee(file, xrudder::evaluate::metrics::MetricsSink::new(None));
    let opt = SilOptions {
        timeout_s: a.timeout_s,
        ..SilOptions::default()
    };
    let summary = match xrudder_mavlink::sil::run(&scn, &mut link, &mut sink, &opt) {
        Ok(s) => s,
        Err(SilError::Scenario(m)) => return Err(Usage(m).into()),
        Err(e) => {
            eprintln!("  link: {}", link.counts);
            return Err(e.into());
        }
    };
    let metrics = sink.1.metrics();
    let json = serde_json::to_string_pretty(&metrics)? + "\n";
    let mpath = st.path("sil-metrics.json")?;
    std::fs::write(&mpath, json).with_context(|| format!("{}", mpath.display()))?;
    crate::outputs::commit(st, "sil")?;
    print!("{summary}");
    println!("  wrote {}", a.out.join(&name).display());
    Ok(0)
}

fn controller(path: &Path, kind: ControllerKind) -> Result<Controller> {
    let bytes = read_limited(path, "gains file")?;
    let gains = GainSet::from_bytes(&bytes).map_err(|e| {
        Usage(format!(
            "{}: the gains file is refused: {e}",
            path.display()
        ))
    })?;
    let flight = xrudder_core::flight::FlightController::new(&gains, kind)
        .map_err(|e| Usage(format!("{}: {e}", path.display())))?;
    Ok(Controller {
        flight,
        fin_limit_rad: gains.allocation.fin_max_rad,
    })
}

/// Run `xrudder autopilot`.
pub fn autopilot(a: &AutopilotArgs) -> Result<usize> {
    positive(a.link_timeout_s, "--link-timeout-s")?;
    if let Some(d) = a.duration_s {
        positive(d, "--duration-s")?;
    }
    let ctrl = controller(&a.gains, a.controller)?;
    if let Some(path) = &a.replay {
        let text = String::from_utf8(read_limited(path, "replay file")?)
            .map_err(|_| Usage(format!("{}: not UTF-8 text", path.display())))?;
        let rows = xrudder_mavlink::replay::parse(&text)
            .map_err(|e| Usage(format!("{}: {e}", path.display())))?;
        let mut out = String::new();
        for (t, c) in xrudder_mavlink::replay::replay(ctrl, &rows) {
            use std::fmt::Write;
            let _ = writeln!(
                out,
                "{t} {} {} {} {}",
                c[0].to_bits(),
                c[1].to_bits(),
                c[2].to_bits(),
                c[3].to_bits()
            );
        }
        print!("{out}");
        return Ok(0);
    }
    let ep = endpoint(a.mavlink.as_deref().unwrap_or_default())?;
    let mut link = Link::open(ep, SYSTEM_ID, COMPONENT_ID)?;
    let opt = AutopilotOptions {
        link_timeout_s: a.link_timeout_s,
        duration_s: a.duration_s,
        max_calls: None,
    };
    let summary = xrudder_mavlink::autopilot::run(ctrl, &mut link, &opt)?;
    print!("{summary}");
    Ok(0)
}
