//! The `xrudder-ros2` binary: `sil` and `autopilot` over ROS 2 (DDS), docs/ros2.md.
//!
//! Exit codes: 0 done, 1 run-time failure (no peer within the time-out, DDS or file
//! errors), 2 bad command line or input file.

use std::net::IpAddr;
use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use xrudder::output::{Producer, Staging};
use xrudder::sim::log_format::LogFormat;
use xrudder_core::gains::{ControllerKind, GainSet};
use xrudder_ros2::autopilot::{self, AutopilotOptions, AutopilotTopics};
use xrudder_ros2::node::Node;
use xrudder_ros2::sil::{self, SilError, SilOptions, SilTopics};

/// Largest gains or replay file read, bytes.
const MAX_FILE: u64 = 4 << 20;

/// A bad command line or input (exit 2).
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

#[derive(Parser)]
#[command(
    name = "xrudder-ros2",
    version,
    about = "xrudder's ROS 2 bridges (DDS, no ROS install)"
)]
struct Cli {
    #[command(subcommand)]
    cmd: Cmd,
}

#[derive(Subcommand)]
enum Cmd {
    /// xrudder as the vehicle simulator of a ROS 2 controller, in lockstep.
    Sil(SilArgs),
    /// The core's flight controller as a ROS 2 node.
    Autopilot(AutopilotArgs),
}

/// The DDS flags both commands take.
#[derive(Args)]
struct DdsArgs {
    /// ROS 2 namespace of the topics (e.g. /auv1); `/clock` is always global.
    #[arg(long, default_value = "")]
    namespace: String,
    /// DDS domain id (ROS_DOMAIN_ID), 0..=232.
    #[arg(long, default_value_t = 0)]
    domain: u32,
    /// Use only this local address for DDS (repeatable), e.g. 127.0.0.1 for loopback.
    #[arg(long, value_name = "ADDR")]
    only_network: Vec<IpAddr>,
}

#[derive(Args)]
struct SilArgs {
    /// Scenario file (TOML), e.g. scenarios/paper-heading.toml (commands, no waypoints).
    scenario: PathBuf,
    #[command(flatten)]
    dds: DdsArgs,
    /// Linear-model preset, overriding the scenario's.
    #[arg(long)]
    preset: Option<String>,
    /// Output directory (sil.csv or sil.mcap, sil-metrics.json).
    #[arg(long, default_value = "out")]
    out: PathBuf,
    /// The log's format: csv (DIR/sil.csv) or mcap (DIR/sil.mcap, ROS 2 profile,
    /// docs/logs.md).
    #[arg(long, default_value = "csv", value_name = "FORMAT", value_parser = log_format)]
    log_format: LogFormat,
    /// Longest wait for each fins command (the first one included), s.
    #[arg(long, default_value_t = 10.0)]
    timeout_s: f64,
}

#[derive(Args)]
struct AutopilotArgs {
    /// Gains file (binary, from `xrudder design VEHICLE --export FILE`).
    gains: PathBuf,
    /// Controller of the gains file to fly: lqr, l1ac, mrac, pid, smc.
    #[arg(long, default_value = "lqr")]
    controller: String,
    #[command(flatten)]
    dds: DdsArgs,
    /// No state for this long (wall clock) is a lost link: the last safe command is
    /// published again every call period until states come again, s.
    #[arg(long, default_value_t = 1.0)]
    link_timeout_s: f64,
    /// Stop after this long (wall clock), s, and print the counts; default: until killed.
    #[arg(long)]
    duration_s: Option<f64>,
    /// Stop after this many controller calls.
    #[arg(long)]
    max_calls: Option<u64>,
    /// No DDS: print the commands for the recorded rows of FILE (see
    /// `xrudder_ros2::autopilot::REPLAY_FIELDS`): `sec nanosec` and the four fin angles as
    /// the decimal u64 bits of their f64.
    #[arg(long, value_name = "FILE")]
    replay: Option<PathBuf>,
}

/// `--log-format csv|mcap`.
fn log_format(name: &str) -> std::result::Result<LogFormat, String> {
    LogFormat::parse(name).ok_or_else(|| format!("expected csv or mcap, got {name:?}"))
}

fn usage(ok: bool, msg: impl FnOnce() -> String) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Usage(msg()).into())
    }
}

fn positive(v: f64, flag: &str) -> Result<()> {
    usage(v.is_finite() && v > 0.0 && v <= 1e6, || {
        format!("{flag}: must be within (0, 1e6] s")
    })
}

fn read_limited(path: &Path, what: &str) -> Result<Vec<u8>> {
    let meta = std::fs::metadata(path)
        .with_context(|| format!("{}: cannot read the {what}", path.display()))?;
    usage(meta.is_file() && meta.len() <= MAX_FILE, || {
        format!(
            "{}: the {what} must be a regular file of at most 4 MiB",
            path.display()
        )
    })?;
    std::fs::read(path).with_context(|| format!("{}: cannot read the {what}", path.display()))
}

fn node(d: &DdsArgs) -> Result<Node> {
    // Check the names before any socket is opened: a bad flag is a usage error.
    xrudder_ros2::node::namespace(&d.namespace).map_err(|e| Usage(e.to_string()))?;
    usage(d.domain <= 232, || {
        format!("--domain {}: must be within 0..=232", d.domain)
    })?;
    Ok(Node::new(d.domain, &d.namespace, &d.only_network)?)
}

fn run_sil(a: &SilArgs) -> Result<()> {
    positive(a.timeout_s, "--timeout-s")?;
    let parsed = xrudder::sim::scenario::Scenario::parse(&a.scenario, a.preset.as_deref())
        .map_err(|e| Usage(e.to_string()))?;
    let scn = parsed.build().map_err(|e| Usage(e.to_string()))?;
    sil::check(&scn).map_err(|e| Usage(e.to_string()))?;
    let node = node(&a.dds)?;
    let mut topics = SilTopics::new(&node)?;
    let mut st = Staging::begin(&a.out)?;
    let name = format!("sil.{}", a.log_format.extension());
    let staged = st.path(&name)?;
    let file = a.log_format.create_sink(&staged)?;
    let mut sink = xrudder::sim::log::Tee(file, xrudder::evaluate::metrics::MetricsSink::new(None));
    let opt = SilOptions {
        timeout_s: a.timeout_s,
        ..SilOptions::default()
    };
    let summary = match sil::run(&scn, &mut topics, &mut sink, &opt) {
        Ok(s) => s,
        Err(SilError::Scenario(m)) => return Err(Usage(m).into()),
        Err(e) => return Err(e.into()),
    };
    let json = serde_json::to_string_pretty(&sink.1.metrics())? + "\n";
    let mpath = st.path("sil-metrics.json")?;
    std::fs::write(&mpath, json).with_context(|| format!("{}", mpath.display()))?;
    let args = std::env::args_os()
        .skip(1)
        .map(|a| a.to_string_lossy().into_owned())
        .collect();
    st.commit(&Producer::new("ros2-sil", args))?;
    print!("{summary}");
    println!("  wrote {}", a.out.join(&name).display());
    Ok(())
}

fn flight(path: &Path, kind: &str) -> Result<xrudder_core::flight::FlightController> {
    let kind: ControllerKind = match kind {
        "lqr" => ControllerKind::Lqr,
        "l1ac" => ControllerKind::L1ac,
        "mrac" => ControllerKind::Mrac,
        "pid" => ControllerKind::Pid,
        "smc" => ControllerKind::Smc,
        other => {
            return Err(Usage(format!(
                "--controller {other:?}: expected lqr, l1ac, mrac, pid or smc"
            ))
            .into())
        }
    };
    let bytes = read_limited(path, "gains file")?;
    let gains = GainSet::from_bytes(&bytes).map_err(|e| {
        Usage(format!(
            "{}: the gains file is refused: {e}",
            path.display()
        ))
    })?;
    xrudder_core::flight::FlightController::new(&gains, kind)
        .map_err(|e| Usage(format!("{}: {e}", path.display())).into())
}

fn run_autopilot(a: &AutopilotArgs) -> Result<()> {
    positive(a.link_timeout_s, "--link-timeout-s")?;
    if let Some(d) = a.duration_s {
        positive(d, "--duration-s")?;
    }
    let fc = flight(&a.gains, &a.controller)?;
    if let Some(path) = &a.replay {
        let text = String::from_utf8(read_limited(path, "replay file")?)
            .map_err(|_| Usage(format!("{}: not UTF-8 text", path.display())))?;
        let rows = autopilot::parse_replay(&text)
            .map_err(|e| Usage(format!("{}: {e}", path.display())))?;
        let mut out = String::new();
        for (t, f) in autopilot::replay(fc, &rows) {
            use std::fmt::Write;
            let _ = writeln!(
                out,
                "{} {} {} {} {} {}",
                t.sec,
                t.nanosec,
                f[0].to_bits(),
                f[1].to_bits(),
                f[2].to_bits(),
                f[3].to_bits()
            );
        }
        print!("{out}");
        return Ok(());
    }
    let node = node(&a.dds)?;
    let mut topics = AutopilotTopics::new(&node)?;
    let opt = AutopilotOptions {
        link_timeout_s: a.link_timeout_s,
        duration_s: a.duration_s,
        max_calls: a.max_calls,
    };
    let summary = autopilot::run(fc, &mut topics, &opt)?;
    print!("{summary}");
    Ok(())
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    let r = match &cli.cmd {
        Cmd::Sil(a) => run_sil(a),
        Cmd::Autopilot(a) => run_autopilot(a),
    };
    match r {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            if e.downcast_ref::<Usage>().is_some() {
                ExitCode::from(2)
            } else {
                ExitCode::from(1)
            }
        }
    }
}
