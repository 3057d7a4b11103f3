//! `xrudder`: design, simulate and benchmark X-rudder AUV autopilots.

use std::path::{Path, PathBuf};
use std::process::ExitCode;
use xrudder::vehicle::params::PlantProfile;

use anyhow::{Context, Result};
use clap::{Args, Parser, Subcommand};
use xrudder::design::l1::{BumChoice, L1Config, NmpPolicy, Predictor};
use xrudder::design::mrac::MracConfig;
use xrudder::input::short;
use xrudder::sim::controllers::{design_all_with, ControllerDesigns, ControllerKind};
use xrudder::sim::log_format::LogFormat;
use xrudder_core::allocation::Method;

use long_run::Long;

mod bench;
mod campaign;
mod disk;
mod identify;
mod long_run;
mod manoeuvre;
#[cfg(feature = "mavlink")]
mod mavlink;
mod memory;
mod outputs;
mod progress;
mod report;
mod signals;

/// X-rudder AUV depth and heading control: from the vehicle file to a designed controller
/// and a simulation on the nonlinear 6-DOF model.
#[derive(Parser)]
#[command(name = "xrudder", version, about)]
struct Cli {
    /// Exit with status 3 when any run failed (a refused design in a batch, a run that
    /// diverged) or lost control (left its envelope); without it such runs are results,
    /// reported in the summary and metrics, and the exit status is 0.
    #[arg(long, global = true)]
    strict: bool,
    #[command(subcommand)]
    command: Command,
    /// No progress and no output-size notice on stderr (errors and warnings are still
    /// printed).
    #[arg(long, global = true)]
    quiet: bool,
}

/// Controller parameters that can be set on the command line (they override the scenario).
#[derive(Args, Clone, Default)]
struct Tuning {
    /// L1 adaptation period Ts, s (the controller period must be a whole multiple of it).
    #[arg(long)]
    l1_ts: Option<f64>,
    /// L1 filter bandwidth ω, rad/s (C(s) = ω/(s + ω)).
    #[arg(long)]
    l1_bandwidth: Option<f64>,
    /// L1 filter order (1 or 2).
    #[arg(long)]
    l1_order: Option<u8>,
    /// L1 unmatched input matrix: orthogonal or paper.
    #[arg(long, value_parser = file_name::<BumChoice>)]
    l1_bum: Option<BumChoice>,
    /// L1 non-minimum-phase handling: static or mirror.
    #[arg(long, value_parser = file_name::<NmpPolicy>)]
    l1_nmp: Option<NmpPolicy>,
    /// L1 predictor: continuous (the paper's eq. 18) or sampled (exact sampled-data loop).
    #[arg(long, value_parser = file_name::<Predictor>)]
    l1_predictor: Option<Predictor>,
    /// MRAC adaptation gain Γ.
    #[arg(long)]
    mrac_gamma: Option<f64>,
    /// MRAC parameter bound θmax.
    #[arg(long)]
    mrac_theta_max: Option<f64>,
    /// Allocation method: pseudo-inverse, weighted, redistributed or failure-aware
    /// (overrides the scenario's `[allocation]` method).
    #[arg(long, value_parser = file_name::<Method>)]
    allocation: Option<Method>,
    /// Plant profile: default or paper (overrides the scenario's `[plant] profile`).
    #[arg(long, value_parser = file_name::<PlantProfile>)]
    plant: Option<PlantProfile>,
    /// LQR design: sampled (a discrete LQR at the controller period, the default) or
    /// continuous (the paper's); overrides the scenario's `controller.lqr_design`.
    #[arg(long, value_parser = file_name::<xrudder::design::lqr::LqrMode>)]
    lqr_design: Option<xrudder::design::lqr::LqrMode>,
}

impl Tuning {
    /// Apply the L1 and MRAC flags (not `--l1-ts`: the adaptation period belongs to the
    /// timing, see [`adaptation_period`]).
    fn apply(&self, l1: &mut L1Config, mrac: &mut MracConfig) -> Result<()> {
        if let Some(v) = self.l1_bandwidth {
            use xrudder::design::l1::{BANDWIDTH_MAX_RADPS as HI, BANDWIDTH_MIN_RADPS as LO};
            usage((LO..=HI).contains(&v), || {
                format!(
                    "--l1-bandwidth must be within [{LO}, {HI}] rad/s, got {}",
                    short(v)
                )
            })?;
            l1.bandwidth_radps = v;
        }
        if let Some(v) = self.l1_order {
            usage(v == 1 || v == 2, || {
                format!("--l1-order must be 1 or 2, got {v}")
            })?;
            l1.filter_order = v;
        }
        if let Some(v) = self.l1_bum {
            l1.bum = v;
        }
        if let Some(v) = self.l1_nmp {
            l1.nmp = v;
        }
        if let Some(v) = self.l1_predictor {
            l1.predictor = v;
        }
        if let Some(v) = self.mrac_gamma {
            use xrudder::design::mrac::GAMMA_MAX;
            usage((0.0..=GAMMA_MAX).contains(&v), || {
                format!(
                    "--mrac-gamma must be within [0, {}], got {}",
                    short(GAMMA_MAX),
                    short(v)
                )
            })?;
            mrac.gamma = v;
        }
        if let Some(v) = self.mrac_theta_max {
            usage(v.is_finite() && v > 0.0, || {
                format!("--mrac-theta-max must be positive, got {}", short(v))
            })?;
            mrac.theta_max = v;
        }
        Ok(())
    }
}

#[derive(Subcommand)]
enum Command {
    /// Linearise a vehicle at trim and design its controllers; print A, B, K, eigenvalues
    /// and the L1 and MRAC design matrices.
    ///
    /// With `--export FILE` it writes every designed gain the core needs (all five
    /// controllers, allocation, reference models, feedforward, line of sight, envelope) as a
    /// checksummed binary that `xrudder-core` loads without std (and FILE.json, its readable
    /// twin), or with `--emit rust` a `const` Rust source (docs/deploy.md).
    Design {
        /// Vehicle file (TOML), e.g. vehicles/paper-xrudder.toml (or --scenario).
        #[arg(required_unless_present = "scenario", conflicts_with = "scenario")]
        vehicle: Option<PathBuf>,
        /// Design for a scenario instead (its [l1], [mrac], [pid], [smc], [allocation],
        /// [guidance] and envelope settings and its control period); needs --export.
        #[arg(long, requires = "export")]
        scenario: Option<PathBuf>,
        /// Write the gains to FILE (binary, with FILE.json), or the Rust source with --emit rust.
        #[arg(long, value_name = "FILE")]
        export: Option<PathBuf>,
        /// What --export writes: binary (and its JSON twin) or rust (a `const GAINS`).
        #[arg(long, default_value = "binary", requires = "export", value_parser = ["binary", "rust"])]
        emit: String,
        /// Linear-model preset (paper-literal or paper-corrected for the paper's vehicle).
        #[arg(long)]
        preset: Option<String>,
        /// Controller period T, s, for the L1 and MRAC discretisation (1e-5 to 10).
        #[arg(long, default_value_t = 0.1)]
        control_dt: f64,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
        #[command(flatten)]
        tuning: Tuning,
    },
    /// Run a scenario; write DIR/CONTROLLER.csv (or .mcap) and print a summary.
    Simulate {
        /// Scenario file (TOML), e.g. scenarios/paper-heading.toml.
        scenario: PathBuf,
        /// Controller: lqr, l1ac (or l1), mrac.
        #[arg(long, default_value = "lqr", value_parser = file_name::<ControllerKind>)]
        controller: ControllerKind,
        /// Linear-model preset, overriding the scenario's.
        #[arg(long)]
        preset: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Keep one row in N in the CSV: rows 0, N, 2N, … and the last (1 to 1,000,000);
        /// the summary comes from every row.
        #[arg(long, default_value_t = 1, value_name = "N")]
        log_every: usize,
        /// Fly the gains of an exported file (`design --export`) instead of designing.
        #[arg(long, value_name = "FILE")]
        gains: Option<PathBuf>,
        /// Also write DIR/CONTROLLER.io.csv: every autopilot call's inputs and fin commands,
        /// exactly (for a replay through the core or the C ABI).
        #[arg(long)]
        io_log: bool,
        /// Also write DIR/CONTROLLER.sensors.csv: the sensors' raw readings at every
        /// autopilot call (blank where a channel did not sample) and the fin commands, what a
        /// vehicle logs and `xrudder identify` reads; needs [sensors] in the scenario.
        #[arg(long)]
        sensor_log: bool,
        /// The log's format: csv (DIR/CONTROLLER.csv) or mcap (DIR/CONTROLLER.mcap, ROS 2
        /// profile; needs a build with the `mcap` feature). docs/logs.md.
        #[arg(long, default_value = "csv", value_name = "FORMAT", value_parser = log_format)]
        log_format: LogFormat,
        #[command(flatten)]
        tuning: Tuning,
    },
    /// Run several controllers on one scenario and seed; write each run's CSV, metrics.json,
    /// metrics.csv and the figures (PNG and SVG), and print the metric table.
    Compare {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Controllers, comma-separated: lqr, l1ac (or l1), mrac.
        #[arg(long, value_delimiter = ',', default_value = "lqr,l1ac,mrac", value_parser = file_name::<ControllerKind>)]
        controllers: Vec<ControllerKind>,
        /// Allocation methods to compare, comma-separated (default: the scenario's):
        /// pseudo-inverse, weighted, redistributed, failure-aware.
        #[arg(long, value_delimiter = ',', value_parser = file_name::<Method>)]
        allocations: Vec<Method>,
        /// Linear-model preset, overriding the scenario's.
        #[arg(long)]
        preset: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Also write a self-contained report.html.
        #[arg(long)]
        report: bool,
        /// Keep one row in N in the CSVs and figures: rows 0, N, 2N, … and the last (1 to
        /// 1,000,000); the metrics come from every row.
        #[arg(long, default_value_t = 1, value_name = "N")]
        log_every: usize,
        /// The runs' log format: csv or mcap (ROS 2 profile; needs a build with the `mcap`
        /// feature); the metrics and figures are the same. docs/logs.md.
        #[arg(long, default_value = "csv", value_name = "FORMAT", value_parser = log_format)]
        log_format: LogFormat,
        #[command(flatten)]
        tuning: Tuning,
    },
    /// Frequency-domain and L1-norm analysis of the L1 design (paper Fig. 5): Bode of G1, G2,
    /// Gd per plane (PNG, SVG, CSV), the L1 norms and the stability condition (analysis.json).
    Analyze {
        /// Vehicle file (TOML).
        vehicle: PathBuf,
        /// Linear-model preset.
        #[arg(long)]
        preset: Option<String>,
        /// Lipschitz bounds of the matched and unmatched uncertainty, L1,L2.
        #[arg(long, value_delimiter = ',', default_value = "0.1,0.1")]
        lipschitz: Vec<f64>,
        /// Controller period T, s (1e-5 to 10).
        #[arg(long, default_value_t = 0.1)]
        control_dt: f64,
        /// Output directory.
        #[arg(long, default_value = "out/analysis")]
        out: PathBuf,
        #[command(flatten)]
        tuning: Tuning,
    },
    /// Regenerate every figure of the paper from the shipped scenarios on both presets, the
    /// HTML reports, and the reproduction table (paper-reproduction.md).
    Reproduce {
        /// Directory of the shipped scenarios.
        #[arg(long, default_value = "scenarios")]
        scenarios: PathBuf,
        /// Output directory.
        #[arg(long, default_value = "out/reproduce")]
        out: PathBuf,
        /// Also write the table to this file (e.g. docs/paper-reproduction.md).
        #[arg(long)]
        doc: Option<PathBuf>,
    },
    /// Run a scenario over many seeds (waves, current variation, sensor noise) for each
    /// controller; write montecarlo.csv (one row per run) and montecarlo-summary.csv, and
    /// print per metric n (the runs where it is defined), mean and 5/50/95 % quantiles over
    /// them, and the runs where it is undefined. Bit-identical for any number of threads.
    Montecarlo {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Number of seeds, 1 to 1,000,000.
        #[arg(long, default_value_t = 100)]
        runs: usize,
        /// First seed (the others follow it, up to u64::MAX: they never wrap).
        #[arg(long, default_value_t = 1)]
        seed: u64,
        /// Controllers, comma-separated: lqr, l1ac (or l1), mrac.
        #[arg(long, value_delimiter = ',', default_value = "lqr,l1ac,mrac", value_parser = file_name::<ControllerKind>)]
        controllers: Vec<ControllerKind>,
        /// Worker threads, 1 to 256 (default: all cores; never more than the runs).
        #[arg(long)]
        threads: Option<usize>,
        /// Linear-model preset, overriding the scenario's.
        #[arg(long)]
        preset: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        #[command(flatten)]
        tuning: Tuning,
    },
    /// Fly vehicles open loop (fins held, no autopilot) from trim at 50 m: straight with the
    /// fins at trim, turning circles, zig-zags 10/10 and 20/20, stern-plane dives; print the
    /// figures (or JSON), write manoeuvre.json and track figures to DIR.
    Manoeuvre(manoeuvre::Args),
    /// Fit a vehicle file's coefficients to logged runs (output error of the nonlinear
    /// model, Levenberg–Marquardt): the fitted file, standard errors, correlations, flags
    /// (docs/identification.md).
    Identify(identify::Args),
    /// Estimate a first vehicle file from a geometry file (docs/geometry.md): added mass by
    /// strip theory, cross-flow drag, body and fin lift (Prestero 2001 ch. 4), every
    /// coefficient's method in a comment; print a short table.
    Estimate {
        /// Geometry file (TOML), e.g. vehicles/geometry/remus100.toml.
        geometry: PathBuf,
        /// The vehicle file to write.
        #[arg(long, value_name = "VEHICLE.toml")]
        out: PathBuf,
    },
    /// Fly a fault grid (a campaign file such as campaigns/fault-grid.toml: fins × fault
    /// modes × manoeuvres × controllers, baseline and candidate allocators), write
    /// faultgrid.csv (one row per run) and print the worst cases; exit 1 when a case breaks
    /// the file's criteria (docs/allocation.md, "The stuck-fin grid").
    Faultgrid {
        /// Campaign file (TOML).
        campaign: PathBuf,
        /// Worker threads, 1 to 256 (default: all cores).
        #[arg(long)]
        threads: Option<usize>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
        /// Read and check the campaign file and its scenarios and list its cases; fly
        /// nothing, write nothing.
        #[arg(long)]
        check: bool,
    },
    /// Fly a robustness campaign (docs/campaigns.md): base scenarios x sampled perturbations
    /// of the vehicle and the scenario x seeds x controllers x allocators, judged by the
    /// file's criteria; write runs.csv, summary.json, manifest.json, figures and report.html.
    /// `campaign merge DIR...` merges shards.
    Campaign(campaign::Args),
    /// Benchmark the simulator and the controller steps; print medians.
    Bench {
        /// Fewer repetitions (for a smoke test).
        #[arg(long)]
        quick: bool,
        /// Time 10,000 runs (200 with --quick) of a scenario set to 100 s through the
        /// campaign machinery and through the in-process path; print both, the overhead and
        /// the peak memory.
        #[arg(long)]
        campaign: bool,
        /// The scenario of --campaign.
        #[arg(long, default_value = "scenarios/lake-heading.toml")]
        campaign_scenario: PathBuf,
        /// Scenarios to time (the controller-step figures use the first).
        #[arg(
            long,
            value_delimiter = ',',
            default_value = "scenarios/paper-heading.toml,scenarios/lake-heading.toml"
        )]
        scenario: Vec<PathBuf>,
    },
    /// Be the vehicle simulator of an external autopilot over MAVLink, in lockstep
    /// (docs/deploy.md § MAVLink); writes DIR/sil.csv and DIR/sil-metrics.json.
    #[cfg(feature = "mavlink")]
    Sil(mavlink::SilArgs),
    /// Fly a MAVLink vehicle with a controller of an exported gains file
    /// (docs/deploy.md § MAVLink).
    #[cfg(feature = "mavlink")]
    Autopilot(mavlink::AutopilotArgs),
    /// (This build has no MAVLink: `cargo build --release -p xrudder-cli --features mavlink`.)
    #[cfg(not(feature = "mavlink"))]
    #[command(hide = true)]
    Sil {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
    /// (This build has no MAVLink: `cargo build --release -p xrudder-cli --features mavlink`.)
    #[cfg(not(feature = "mavlink"))]
    #[command(hide = true)]
    Autopilot {
        #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
        args: Vec<String>,
    },
}

/// Parse a command-line value by the name it has in the files (serde's kebab-case names), so
/// the flags accept exactly what the files do and an unknown value lists the valid ones.
fn file_name<T: serde::de::DeserializeOwned>(s: &str) -> std::result::Result<T, String> {
    use serde::de::IntoDeserializer;
    T::deserialize(s.trim().into_deserializer()).map_err(|e: serde::de::value::Error| e.to_string())
}

fn main() -> ExitCode {
    restore_sigpipe();
    signals::install();
    let cli = Cli::parse();
    let strict = cli.strict;
    match run(cli) {
        Ok(0) => ExitCode::SUCCESS,
        Ok(failed) => {
            if strict {
                eprintln!(
                    "error: --strict: {failed} run(s) failed or lost control (see the summary)"
                );
                ExitCode::from(3)
            } else {
                ExitCode::SUCCESS
            }
        }
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e.chain().any(|c| {
                matches!(
                    c.downcast_ref::<xrudder::Error>(),
                    Some(xrudder::Error::Input(_))
                ) || c.downcast_ref::<xrudder::InputError>().is_some()
                    || c.downcast_ref::<Usage>().is_some()
            });
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

/// `xrudder estimate`: the geometry's estimate written as a vehicle file, and a short table.
fn estimate(geometry: &Path, out: &Path, quiet: bool) -> Result<usize> {
    use xrudder::vehicle::estimate as est;
    let geo = est::Geometry::from_file(geometry)?;
    let e = est::estimate(&geo);
    let text = e.to_vehicle_toml();
    // The written file must read back; an estimate outside the vehicle file's ranges (a hull
    // far beyond any AUV) is refused with the geometry named, and nothing is written.
    xrudder::vehicle::file::ParsedVehicle::parse_str(&text, out, None).map_err(|err| {
        anyhow::anyhow!(
            "the estimate of {} is not a valid vehicle file: {err}",
            geometry.display()
        )
    })?;
    let written = xrudder::output::write_file(out, text.as_bytes())
        .with_context(|| format!("writing {}", out.display()))?;
    println!("{:<20} {:>14}  method", "coefficient", "estimate");
    for c in &e.coefficients {
        if c.table == "physical" && c.method == "given" {
            continue;
        }
        let method: String = c.method.chars().take(60).collect();
        println!("{:<20} {:>14}  {method}", c.key, short_sig(c.value));
    }
    if !quiet {
        eprintln!("wrote {}", written.display());
    }
    Ok(0)
}

/// Four significant digits.
fn short_sig(v: f64) -> String {
    format!("{v:.4e}")
        .parse::<f64>()
        .map(|x| format!("{x}"))
        .unwrap_or_else(|_| format!("{v}"))
}

/// Restore the default disposition of SIGPIPE, which the Rust runtime sets to "ignore"
/// before `main`: a write to a closed pipe (`xrudder design V.toml | head -1`) then ends the
/// process quietly, killed by SIGPIPE (status 141 = 128 + 13 in the shell), as `cat`, `ls`
/// and the other Unix filters do, instead of `println!` panicking on `EPIPE` (exit 101).
/// Output files are regular files and are not affected; on other platforms this does
/// nothing.
fn restore_sigpipe() {
    #[cfg(unix)]
    // SAFETY: `signal` with `SIG_DFL` installs no handler (nothing runs in signal context);
    // it is called first thing in `main`, before any other thread exists.
    unsafe {
        libc::signal(libc::SIGPIPE, libc::SIG_DFL);
    }
}

/// A bad command-line value (exit code 2, like a bad file).
#[derive(Debug)]
struct Usage(String);

impl std::fmt::Display for Usage {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

impl std::error::Error for Usage {}

/// `Err(Usage)` unless `ok`.
fn usage(ok: bool, msg: impl FnOnce() -> String) -> Result<()> {
    if ok {
        Ok(())
    } else {
        Err(Usage(msg()).into())
    }
}

/// Run a command; returns the number of runs that failed (0 for commands that do not run
/// simulations), which `--strict` turns into exit status 3.
fn run(cli: Cli) -> Result<usize> {
    let quiet = cli.quiet;
    match cli.command {
        Command::Design {
            vehicle,
            scenario,
            export,
            emit,
            preset,
            control_dt,
            json,
            tuning,
        } => match (export, vehicle) {
            (Some(file), vehicle) => {
                let source = match (&scenario, &vehicle) {
                    (Some(s), _) => GainsSource::Scenario(s),
                    (None, Some(v)) => GainsSource::Vehicle(v, control_dt),
                    (None, None) => unreachable!("clap requires a vehicle or --scenario"),
                };
                export_gains(source, preset.as_deref(), &tuning, &file, &emit).map(|()| 0)
            }
            (None, Some(vehicle)) => {
                design(&vehicle, preset.as_deref(), control_dt, json, &tuning).map(|()| 0)
            }
            (None, None) => unreachable!("--scenario requires --export"),
        },
        Command::Simulate {
            scenario,
            controller,
            preset,
            out,
            log_every,
            gains,
            io_log,
            sensor_log,
            log_format,
            tuning,
        } => simulate(
            &scenario,
            controller,
            preset.as_deref(),
            &out,
            &tuning,
            Long::new(log_every, quiet)?,
            SimulateExtras {
                gains: gains.as_deref(),
                io_log,
                sensor_log,
                log_format,
            },
        ),
        Command::Compare {
            scenario,
            controllers,
            allocations,
            preset,
            out,
            report,
            log_every,
            log_format,
            tuning,
        } => compare(
            &scenario,
            &controllers,
            &allocations,
            preset.as_deref(),
            &out,
            (report, log_format),
            &tuning,
            Long::new(log_every, quiet)?,
        ),
        Command::Analyze {
            vehicle,
            preset,
            lipschitz,
            control_dt,
            out,
            tuning,
        } => analyze(
            &vehicle,
            preset.as_deref(),
            &lipschitz,
            control_dt,
            &out,
            &tuning,
        )
        .map(|()| 0),
        Command::Campaign(a) => campaign::run(a, quiet),
        Command::Faultgrid {
            campaign,
            threads,
            out,
            check,
        } => fault_grid(&campaign, threads, &out, quiet, check).map(|()| 0),
        Command::Montecarlo {
            scenario,
            runs,
            seed,
            controllers,
            threads,
            preset,
            out,
            tuning,
        } => {
            let scn = load_scenario(&scenario, preset.as_deref(), &tuning)?;
            let kinds = check_kinds(&controllers)?;
            use xrudder::evaluate::montecarlo::{worker_threads, MAX_RUNS, MAX_THREADS};
            usage((1..=MAX_RUNS).contains(&runs), || {
                format!("--runs must be within [1, {MAX_RUNS}], got {runs}")
            })?;
            // The seeds are seed, seed + 1, …: they must not wrap past u64::MAX to 0.
            let last = u64::MAX - (runs as u64 - 1);
            usage(seed <= last, || {
                format!(
                    "--seed {seed} with --runs {runs}: the seeds would pass {}; the first seed can be at most {last}",
                    u64::MAX
                )
            })?;
            if let Some(t) = threads {
                usage((1..=MAX_THREADS).contains(&t), || {
                    format!("--threads must be within [1, {MAX_THREADS}], got {t}")
                })?;
            }
            let threads = threads.unwrap_or_else(|| {
                std::thread::available_parallelism()
                    .map(|n| n.get())
                    .unwrap_or(1)
            });
            // As many as are started: no more than there are cases.
            let threads = worker_threads(threads, runs.saturating_mul(kinds.len()));
            long_run::check_montecarlo(&scn, threads)?;
            let mut st = outputs::begin(&out)?;
            let steps = long_run::plant_steps(&scn, runs.saturating_mul(kinds.len()));
            let bar = progress::Reporter::new("montecarlo", "runs", quiet, steps);
            let mc = xrudder::evaluate::montecarlo::monte_carlo_with_progress(
                &scn,
                &kinds,
                runs,
                seed,
                threads,
                &|done, total| bar.update(done, total),
            );
            bar.finish();
            let mc = mc.with_context(|| in_file(&scn))?;
            let file = st.write("montecarlo.csv", mc.csv().as_bytes())?;
            let summary_file =
                st.write("montecarlo-summary.csv", mc.summary_csv(&kinds).as_bytes())?;
            outputs::commit(st, "montecarlo")?;
            println!(
                "scenario: {}, {} seeds from {seed} x {} controllers = {} runs in {:.2} s on {threads} threads",
                scn.name,
                runs,
                kinds.len(),
                mc.cases.len(),
                mc.wall_s
            );
            print!("{}", mc.summary(&kinds));
            println!("wrote {}", file.display());
            println!("wrote {}", summary_file.display());
            Ok(mc.failed().count() + mc.lost().count())
        }
        Command::Reproduce {
            scenarios,
            out,
            doc,
        } => {
            let t0 = std::time::Instant::now();
            let mut st = outputs::begin(&out)?;
            let r = xrudder::report::reproduce::reproduce(&scenarios, &mut st)?;
            let files = r.write_markdown(&mut st, doc.as_deref(), "scripts/reproduce.sh")?;
            outputs::commit(st, "reproduce")?;
            println!(
                "reproduced in {:.1} s; tables: {}",
                t0.elapsed().as_secs_f64(),
                files
                    .iter()
                    .map(|f| f.display().to_string())
                    .collect::<Vec<_>>()
                    .join(", ")
            );
            println!(
                "figures and report.html per scenario under {}",
                out.display()
            );
            Ok(0)
        }
        Command::Manoeuvre(args) => manoeuvre::run(&args),
        Command::Identify(args) => identify::run(&args, quiet),
        Command::Estimate { geometry, out } => estimate(&geometry, &out, quiet),
        Command::Bench {
            quick,
            scenario,
            campaign,
            campaign_scenario,
        } => if campaign {
            bench::campaign(quick, &campaign_scenario)
        } else {
            bench::run(quick, &scenario)
        }
        .map(|()| 0),
        #[cfg(feature = "mavlink")]
        Command::Sil(a) => mavlink::sil(&a),
        #[cfg(feature = "mavlink")]
        Command::Autopilot(a) => mavlink::autopilot(&a),
        #[cfg(not(feature = "mavlink"))]
        Command::Sil { .. } | Command::Autopilot { .. } => Err(Usage(
            "this xrudder was built without MAVLink; build it with `cargo build --release -p xrudder-cli --features mavlink` (docs/deploy.md § MAVLink)".into(),
        )
        .into()),
    }
}

fn design(
    path: &Path,
    preset: Option<&str>,
    control_dt: f64,
    json: bool,
    tuning: &Tuning,
) -> Result<()> {
    let (veh, d) = design_vehicle(path, preset, control_dt, tuning)?;
    let margins = xrudder::report::design::all_margins(&d, control_dt);
    if json {
        println!(
            "{}",
            serde_json::to_string_pretty(&xrudder::report::design::design_json(
                &veh, &d, &margins
            ))?
        );
    } else {
        print!("{}", report::design_text(&veh, &d, &margins));
    }
    Ok(())
}

/// `--log-format csv|mcap`.
fn log_format(name: &str) -> std::result::Result<LogFormat, String> {
    LogFormat::parse(name).ok_or_else(|| format!("expected csv or mcap, got {name:?}"))
}

/// A log format this build cannot write is a usage error (exit 2).
fn check_log_format(format: LogFormat) -> Result<()> {
    usage(format.available(), || {
        "--log-format mcap: this xrudder was built without MCAP support; build it with \
         `cargo build --release -p xrudder-cli --features mcap`"
            .to_string()
    })
}

/// `simulate`'s options beyond the run itself.
struct SimulateExtras<'a> {
    /// An exported gains file to fly instead of designing.
    gains: Option<&'a Path>,
    /// Write the autopilot's I/O log too.
    io_log: bool,
    /// Write the sensor log too.
    sensor_log: bool,
    /// The log's format.
    log_format: LogFormat,
}

fn simulate(
    path: &Path,
    kind: ControllerKind,
    preset: Option<&str>,
    out: &Path,
    tuning: &Tuning,
    long: Long,
    extras: SimulateExtras<'_>,
) -> Result<usize> {
    check_log_format(extras.log_format)?;
    let scn = load_scenario(path, preset, tuning)?;
    long_run::check_simulate(&scn, kind, out, long)?;
    let gains = match extras.gains {
        Some(file) => {
            let g = xrudder::sim::gains::load(file)?;
            check_loaded_gains(&g, file, &scn, kind)?;
            g
        }
        None => {
            // Only this controller's designs: another controller's refusal does not stop it.
            let d = ControllerDesigns::new(&scn, &[kind]);
            if let Some(m) = d.mrac() {
                for m in [&m.0, &m.1] {
                    if let Some(r) = &m.risk {
                        eprintln!("warning: MRAC: {r}");
                    }
                }
            }
            let design = d.get(kind).map_err(|why| {
                anyhow::anyhow!(
                    "{}: the {} design was refused: {why}",
                    scn.source.display(),
                    kind.name()
                )
            })?;
            xrudder::sim::controllers::gain_set_of(&scn, design)
        }
    };
    if extras.sensor_log && scn.sensors.is_none() {
        return Err(Usage(format!(
            "{}: --sensor-log needs sensors in the loop ([sensors] with enabled = true): \
             with perfect sensing there are no readings to log",
            scn.source.display()
        ))
        .into());
    }
    let mut st = outputs::begin(out)?;
    use std::io::Write as _;
    let mut sensors = match extras.sensor_log {
        true => {
            let p = st.path(&format!("{}.sensors.csv", kind.name()))?;
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(&p).with_context(|| format!("{}", p.display()))?,
            );
            writeln!(f, "{}", xrudder::sim::sensor_log::SENSOR_COLUMNS)?;
            Some((f, None::<std::io::Error>))
        }
        false => None,
    };
    let mut io = match extras.io_log {
        true => {
            let p = st.path(&format!("{}.io.csv", kind.name()))?;
            let mut f = std::io::BufWriter::new(
                std::fs::File::create(&p).with_context(|| format!("{}", p.display()))?,
            );
            writeln!(f, "{}", xrudder::sim::gains::IO_COLUMNS)?;
            Some((f, None::<std::io::Error>))
        }
        false => None,
    };
    // The rows stream to the log (CSV or MCAP) in the staging directory as the run goes
    // (memory stays flat); it replaces an earlier log when the command commits.
    let name = format!("{}.{}", kind.name(), extras.log_format.extension());
    let staged = st.path(&name)?;
    let csv = out.join(&name);
    let steps = long_run::plant_steps(&scn, 1);
    let bar = progress::Reporter::new("simulate", "rows", long.quiet, steps);
    let summary = extras
        .log_format
        .create_sink(&staged)
        .map_err(anyhow::Error::from)
        .and_then(|file| {
            let mut sink = xrudder::sim::log::Progress::new(
                xrudder::sim::log::Decimate::new(file, long.log_every),
                |k, n| bar.update(k, n),
            );
            let mut observe = |r: &xrudder::sim::runner::CallRecord| {
                if let Some((f, err @ None)) = &mut io {
                    if let Err(e) = writeln!(f, "{}", xrudder::sim::gains::io_row(r)) {
                        *err = Some(e);
                    }
                }
                if let Some((f, err @ None)) = &mut sensors {
                    if let Err(e) = writeln!(f, "{}", xrudder::sim::sensor_log::sensor_row(r)) {
                        *err = Some(e);
                    }
                }
            };
            Ok(xrudder::sim::controllers::run_gains_observed(
                &scn,
                &gains,
                kind,
                &mut sink,
                &mut observe,
            )?)
        });
    bar.finish();
    let summary = summary.with_context(|| in_file(&scn))?;
    if let Some((mut f, err)) = io {
        if let Some(e) = err {
            return Err(anyhow::Error::from(e).context("writing the I/O log"));
        }
        f.flush().context("writing the I/O log")?;
    }
    if let Some((mut f, err)) = sensors {
        if let Some(e) = err {
            return Err(anyhow::Error::from(e).context("writing the sensor log"));
        }
        f.flush().context("writing the sensor log")?;
    }
    outputs::commit(st, &format!("simulate {}", kind.name()))?;
    print!(
        "{}",
        report::summary_text(&scn, kind.name(), &summary, &csv)
    );
    Ok(usize::from(summary.status.failed() || summary.lost_control))
}

/// Where `design --export` takes its settings from.
enum GainsSource<'a> {
    /// A scenario file.
    Scenario(&'a Path),
    /// A vehicle file and the controller period (every scenario section at its default).
    Vehicle(&'a Path, f64),
}

/// `design --export FILE [--emit binary|rust]`.
fn export_gains(
    source: GainsSource<'_>,
    preset: Option<&str>,
    tuning: &Tuning,
    file: &Path,
    emit: &str,
) -> Result<()> {
    use xrudder::sim::gains;
    let scn = match source {
        GainsSource::Scenario(p) => load_scenario(p, preset, tuning)?,
        GainsSource::Vehicle(v, dt) => {
            check_control_dt(dt)?;
            let parsed = xrudder::sim::scenario::Scenario::for_vehicle(v, preset, dt)
                .map_err(|e| preset_flag(e, preset))?;
            tune_scenario(parsed, preset, tuning)?
        }
    };
    // The file the design came from: the scenario, or the vehicle (its scenario is made up).
    let label = match source {
        GainsSource::Scenario(p) => p.display().to_string(),
        GainsSource::Vehicle(v, dt) => format!("{} (--control-dt {})", v.display(), short(dt)),
    };
    let designs = ControllerDesigns::new(&scn, &ControllerKind::ALL);
    let (g, refused) = xrudder::sim::controllers::gain_set_all(&scn, &designs).map_err(|why| {
        anyhow::anyhow!(
            "{label}: the LQR design was refused, so no controller can be exported: {why}"
        )
    })?;
    for (kind, why) in &refused {
        eprintln!(
            "warning: {}: the {} controller is not in the file: {why}",
            scn.vehicle.source.display(),
            kind.name()
        );
    }
    let names: Vec<&str> = ControllerKind::ALL
        .iter()
        .filter(|k| g.has(**k))
        .map(|k| k.name())
        .collect();
    match emit {
        "rust" => {
            let src = gains::to_rust(&g, &label);
            xrudder::output::write_file(file, src.as_bytes())?;
            println!(
                "wrote {} (Rust source, `pub const GAINS`, format v{}): {}",
                file.display(),
                xrudder_core::gains::FORMAT_VERSION,
                names.join(", ")
            );
        }
        _ => {
            let bytes = gains::to_bytes(&g);
            let json = serde_json::to_string_pretty(&gains::to_json(&g))?;
            let mut twin = file.as_os_str().to_owned();
            twin.push(".json");
            let twin = PathBuf::from(twin);
            // Both written before either is renamed into place: a failure of either write
            // leaves both old files as they were.
            let mut bin = xrudder::output::AtomicFile::create(file)?;
            let mut txt = xrudder::output::AtomicFile::create(&twin)?;
            bin.write_all(&bytes)?;
            txt.write_all(format!("{json}\n").as_bytes())?;
            txt.commit()?;
            bin.commit()?;
            let crc = u32::from_le_bytes(bytes[bytes.len() - 4..].try_into()?);
            println!(
                "wrote {} ({} bytes, format v{}, CRC-32 {crc:08x}) and {}: {}",
                file.display(),
                bytes.len(),
                xrudder_core::gains::FORMAT_VERSION,
                twin.display(),
                names.join(", ")
            );
        }
    }
    Ok(())
}

/// A loaded gains file must fit the scenario it flies: its control period, and the
/// controller asked for.
fn check_loaded_gains(
    g: &xrudder_core::gains::GainSet,
    file: &Path,
    scn: &xrudder::sim::scenario::Scenario,
    kind: ControllerKind,
) -> Result<()> {
    if g.control_period_s != scn.timing.control_dt_s {
        return Err(xrudder::InputError::invalid(
            file,
            "GainSet.control_period_s",
            format!(
                "{} s, but {} has control_dt_s = {} s (export the gains for this period)",
                short(g.control_period_s),
                scn.source.display(),
                short(scn.timing.control_dt_s)
            ),
        )
        .into());
    }
    if !g.has(kind) {
        return Err(xrudder::InputError::invalid(
            file,
            kind.name(),
            "this controller is not in the file (its design was refused when it was exported)",
        )
        .into());
    }
    Ok(())
}

fn load_scenario(
    path: &Path,
    preset: Option<&str>,
    tuning: &Tuning,
) -> Result<xrudder::sim::scenario::Scenario> {
    let parsed = xrudder::sim::scenario::Scenario::parse(path, preset)
        .map_err(|e| preset_flag(e, preset))?;
    tune_scenario(parsed, preset, tuning)
}

/// Build a parsed scenario with the command line's tuning flags.
fn tune_scenario(
    parsed: xrudder::sim::scenario::ParsedScenario,
    preset: Option<&str>,
    tuning: &Tuning,
) -> Result<xrudder::sim::scenario::Scenario> {
    let parsed = match tuning.plant {
        Some(p) => parsed.with_profile(p),
        None => parsed,
    };
    let mut scn = parsed.build().map_err(|e| preset_flag(e, preset))?;
    tuning.apply(&mut scn.l1, &mut scn.mrac)?;
    if let Some(ts) = tuning.l1_ts {
        scn.timing = scn
            .timing
            .with_adaptation(ts)
            .map_err(|e| Usage(format!("--l1-ts: {e}")))?;
        scn.l1.ts_s = scn.timing.adapt_dt_s;
    }
    if let Some(m) = tuning.allocation {
        scn.allocation.method = m;
    }
    if let Some(m) = tuning.lqr_design {
        scn.lqr_mode = m;
    }
    Ok(scn)
}

#[allow(clippy::too_many_arguments)] // one per flag group of the subcommand
fn compare(
    path: &Path,
    controllers: &[ControllerKind],
    allocations: &[Method],
    preset: Option<&str>,
    out: &Path,
    (report, log_format): (bool, LogFormat),
    tuning: &Tuning,
    long: Long,
) -> Result<usize> {
    check_log_format(log_format)?;
    let scn = load_scenario(path, preset, tuning)?;
    let kinds = check_kinds(controllers)?;
    for (i, m) in allocations.iter().enumerate() {
        usage(!allocations[..i].contains(m), || {
            let name = serde_json::to_string(m).unwrap_or_default();
            format!("--allocations: {} is named twice", name.trim_matches('"'))
        })?;
    }
    let specs = xrudder::evaluate::compare::specs(&kinds, allocations);
    long_run::check_compare(&scn, &specs, out, long)?;
    let mut st = outputs::begin(out)?;
    let t0 = std::time::Instant::now();
    let steps = long_run::plant_steps(&scn, specs.len());
    let bar = progress::Reporter::new("compare", "rows", long.quiet, steps);
    let cmp =
        xrudder::evaluate::compare::compare_with(&scn, &specs, long.log_every, &|done, total| {
            bar.update(done, total)
        });
    bar.finish();
    let cmp = cmp.with_context(|| in_file(&scn))?;
    cmp.write_as(&scn, &mut st, "", report, log_format)?;
    let files = outputs::commit(st, "compare")?;
    println!(
        "scenario: {} ({}), vehicle {}{}, {} runs in {:.2} s",
        scn.name,
        scn.source.display(),
        scn.vehicle.name,
        scn.vehicle.preset_label(),
        specs.len(),
        t0.elapsed().as_secs_f64()
    );
    print!("{}", cmp.table());
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(cmp.failures().len() + cmp.lost().len())
}

fn analyze(
    path: &Path,
    preset: Option<&str>,
    lipschitz: &[f64],
    control_dt: f64,
    out: &Path,
    tuning: &Tuning,
) -> Result<()> {
    usage(
        lipschitz.len() == 2 && lipschitz.iter().all(|v| v.is_finite() && *v >= 0.0),
        || format!("--lipschitz takes two non-negative numbers L1,L2, got {lipschitz:?}"),
    )?;
    let mut st = outputs::begin(out)?;
    let (veh, d) = design_vehicle(path, preset, control_dt, tuning)?;
    let a = xrudder::report::analyze::analyze(&d, (lipschitz[0], lipschitz[1]))?
        .with_margins(&d, control_dt);
    a.write(&veh, &mut st, "")?;
    let files = outputs::commit(st, "analyze")?;
    println!("vehicle: {}{}", veh.name, veh.preset_label());
    print!("{}", a.text());
    println!("wrote {} files to {}", files.len(), out.display());
    Ok(())
}

/// `--control-dt` within the range of a scenario's control_dt_s (its lower bound is the
/// smallest plant step).
fn check_control_dt(dt: f64) -> Result<()> {
    use xrudder::timing::{CONTROL_DT_MAX_S as HI, PLANT_DT_RANGE_S};
    let lo = PLANT_DT_RANGE_S.0;
    usage((lo..=HI).contains(&dt), || {
        format!(
            "--control-dt must be within [{}, {}] s, got {}",
            short(lo),
            short(HI),
            short(dt)
        )
    })
}

/// Load a vehicle and design all its controllers with the command line's tuning.
fn design_vehicle(
    path: &Path,
    preset: Option<&str>,
    control_dt: f64,
    tuning: &Tuning,
) -> Result<(
    xrudder::vehicle::params::Vehicle,
    xrudder::sim::controllers::Designs,
)> {
    check_control_dt(control_dt)?;
    let mut parsed = xrudder::vehicle::file::ParsedVehicle::from_file(path, preset)
        .map_err(|e| preset_flag(e, preset))?;
    if let Some(p) = tuning.plant {
        parsed.set_profile(p);
    }
    let veh = parsed.build().map_err(|e| preset_flag(e, preset))?;
    let (mut l1, mut mrac) = (L1Config::default(), MracConfig::default());
    tuning.apply(&mut l1, &mut mrac)?;
    l1.ts_s = adaptation_period(control_dt, tuning.l1_ts)?;
    let d = design_all_with(
        &veh,
        &veh.controller,
        &l1,
        &mrac,
        control_dt,
        tuning.lqr_design.unwrap_or_default(),
    )
    .with_context(|| format!("{}", path.display()))?;
    Ok((veh, d))
}

/// The L1 adaptation period Ts for a controller period T without a scenario: `--l1-ts`, or T
/// when not given, checked by the timing's rule.
fn adaptation_period(control_dt: f64, l1_ts: Option<f64>) -> Result<f64> {
    let ts = l1_ts.unwrap_or(control_dt);
    xrudder::timing::check_adaptation(control_dt, ts)
        .map_err(|e| Usage(format!("--l1-ts: {e}")))?;
    Ok(ts)
}

/// The scenario and its vehicle, for the context of a refusal that needs the built model.
fn in_file(scn: &xrudder::sim::scenario::Scenario) -> String {
    format!(
        "{} (vehicle {})",
        scn.source.display(),
        scn.vehicle.source.display()
    )
}

/// A refused preset that `--preset` asked for names the flag.
fn preset_flag(e: xrudder::Error, preset: Option<&str>) -> anyhow::Error {
    let about_preset = matches!(
        &e,
        xrudder::Error::Input(xrudder::InputError::Invalid { key, .. }) if key == "linear_model.preset"
    );
    match preset {
        Some(p) if about_preset => anyhow::Error::new(e).context(format!("--preset {p:?}")),
        _ => e.into(),
    }
}

/// The `--controllers` list: at least one, each once.
fn check_kinds(kinds: &[ControllerKind]) -> Result<Vec<ControllerKind>> {
    usage(!kinds.is_empty(), || {
        "--controllers: name at least one controller".to_string()
    })?;
    for (i, k) in kinds.iter().enumerate() {
        usage(!kinds[..i].contains(k), || {
            format!("--controllers: {} is named twice", k.name())
        })?;
    }
    Ok(kinds.to_vec())
}

/// `xrudder faultgrid`: run the grid, write `faultgrid.csv`, print the worst figures per
/// manoeuvre and controller and every case that breaks the criteria (then exit 1).
fn fault_grid(
    campaign: &Path,
    threads: Option<usize>,
    out: &Path,
    quiet: bool,
    check: bool,
) -> Result<()> {
    use xrudder::evaluate::faultgrid::{fault_label, run_grid, FaultGrid};
    if let Some(t) = threads {
        usage((1..=256).contains(&t), || {
            format!("--threads must be within [1, 256], got {t}")
        })?;
    }
    let grid = FaultGrid::from_file(campaign)?;
    let threads = threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let cases = grid.cases();
    if check {
        println!(
            "campaign: {} ({}): {} manoeuvres x {} fins x {} faults x {} controllers x 2 allocators = {} runs, {} known-failure entries; checked, nothing flown",
            grid.name,
            campaign.display(),
            grid.manoeuvres.len(),
            grid.fins.len(),
            grid.faults.len(),
            grid.controllers.len(),
            cases.len(),
            grid.known_failures.len()
        );
        return Ok(());
    }
    let mut st = outputs::begin(out)?;
    if !quiet {
        eprintln!("faultgrid: {} runs on {threads} threads", cases.len());
    }
    let r =
        run_grid(&grid, &cases, threads).with_context(|| format!("in {}", campaign.display()))?;
    let file = st.write("faultgrid.csv", r.csv(&grid).as_bytes())?;
    outputs::commit(st, "faultgrid")?;
    println!(
        "campaign: {}, {} runs in {:.1} s on {threads} threads",
        grid.name,
        r.cases.len(),
        r.wall_s
    );
    println!(
        "{:<14} {:<5} {:>10} {:>10} {:>12} {:>12} {:>6}",
        "manoeuvre", "ctrl", "max e_psi", "max e_z", "int ratio psi", "int ratio z", "lost"
    );
    for (m, man) in grid.manoeuvres.iter().enumerate() {
        for kind in &grid.controllers {
            let pairs: Vec<_> = r
                .pairs(&grid)
                .into_iter()
                .filter(|(c, _)| {
                    c.spec.manoeuvre == m && c.spec.kind == *kind && !c.spec.may_lose_control
                })
                .collect();
            let worst = |f: &dyn Fn(&xrudder::evaluate::faultgrid::Figures) -> f64| {
                pairs.iter().map(|(c, _)| f(&c.figures)).fold(0.0, f64::max)
            };
            let ratio = |f: &dyn Fn(&xrudder::evaluate::faultgrid::Figures) -> f64| {
                pairs
                    .iter()
                    .filter_map(|(c, b)| b.map(|b| f(&c.figures) / f(&b.figures)))
                    .fold(0.0, f64::max)
            };
            let lost = pairs.iter().filter(|(c, _)| c.figures.lost_control).count();
            println!(
                "{:<14} {:<5} {:>10.3} {:>10.4} {:>12.4} {:>12.4} {:>6}",
                man.name,
                kind.name(),
                worst(&|f| f.heading_max_deg),
                worst(&|f| f.depth_max_m),
                ratio(&|f| f.heading_integral_deg_s),
                ratio(&|f| f.depth_integral_m_s),
                lost
            );
        }
    }
    let may: Vec<_> = r
        .pairs(&grid)
        .into_iter()
        .filter(|(c, _)| c.spec.may_lose_control)
        .collect();
    if !may.is_empty() {
        let lost = may.iter().filter(|(c, _)| c.figures.lost_control).count();
        let degraded = may
            .iter()
            .filter(|(c, _)| !c.figures.lost_control && c.figures.tracking_degraded)
            .count();
        println!(
            "cases that may lose control: {} of {} reported a loss of control, {} more degraded tracking",
            lost,
            may.len(),
            degraded
        );
    }
    println!("wrote {}", file.display());
    let verdict = r.verdict(&grid);
    let line = |x: &xrudder::evaluate::faultgrid::Violation| {
        format!(
            "{} fin {} {} {}: {}",
            grid.manoeuvres[x.case.manoeuvre].name,
            x.case.fin,
            fault_label(&x.case.asked),
            x.case.kind.name(),
            x.what
        )
    };
    for (x, i) in &verdict.known {
        println!("known failure [{i}] {}", line(x));
    }
    for i in &verdict.stale {
        println!(
            "note: known_failures[{i}] matched no failing case: {}",
            grid.known_failures[*i].reason
        );
    }
    for x in &verdict.unexpected {
        println!("FAIL {}", line(x));
    }
    println!(
        "{} known failure(s), {} unexpected",
        verdict.known.len(),
        verdict.unexpected.len()
    );
    if verdict.unexpected.is_empty() {
        println!("every other case meets the criteria");
        Ok(())
    } else {
        anyhow::bail!(
            "{} case(s) break the criteria of {} and are not known failures",
            verdict.unexpected.len(),
            campaign.display()
        )
    }
}
