//! `xrudder campaign` and `xrudder campaign merge` (docs/campaigns.md).

use std::path::{Path, PathBuf};

use anyhow::{Context as _, Result};
use clap::{Args as ClapArgs, Subcommand};
use xrudder::evaluate::campaign::execute::{self, Options, Outcome};
use xrudder::evaluate::campaign::results::{summarise, Manifest};
use xrudder::evaluate::campaign::Campaign;
use xrudder::output::Producer;

use crate::progress;
use crate::{usage, Usage};

/// `xrudder campaign`'s arguments.
#[derive(ClapArgs)]
#[command(args_conflicts_with_subcommands = true, subcommand_negates_reqs = true)]
pub struct Args {
    #[command(subcommand)]
    action: Option<Action>,
    /// Campaign file (TOML), e.g. campaigns/model-uncertainty.toml.
    #[arg(required = true)]
    campaign: Option<PathBuf>,
    /// Output directory: runs.csv, summary.json, manifest.json, the figures and report.html.
    #[arg(long, default_value = "out/campaign")]
    out: PathBuf,
    /// Worker threads, 1 to 256 (default: all cores).
    #[arg(long)]
    threads: Option<usize>,
    /// Fly only the K-th of N disjoint slices (units u with u mod N = K - 1), e.g. 2/8.
    #[arg(long, value_name = "K/N")]
    shard: Option<String>,
    /// Fly only the runs with an index below N.
    #[arg(long, value_name = "N")]
    limit: Option<u64>,
    /// Print the run count and an estimate of the time (from one nominal run of each
    /// scenario, flown now); write nothing.
    #[arg(long)]
    dry_run: bool,
    /// Read and check the campaign file and its scenarios and print what it would fly; fly
    /// nothing, write nothing.
    #[arg(long)]
    check: bool,
    /// Continue an interrupted run from the rows it has.
    #[arg(long)]
    resume: bool,
    /// Start over: fly a slice that is already finished, or drop an unfinished one.
    #[arg(long)]
    force: bool,
}

#[derive(Subcommand)]
enum Action {
    /// Merge finished shards (DIR1 DIR2 ...) into one campaign: the same runs.csv,
    /// summary.json and report as a run on one machine.
    Merge {
        /// The shards' output directories.
        #[arg(required = true)]
        dirs: Vec<PathBuf>,
        /// Output directory.
        #[arg(long, default_value = "out/campaign")]
        out: PathBuf,
    },
}

fn parse_shard(s: &str) -> Result<(u64, u64)> {
    let bad = || Usage(format!("--shard must be K/N with 1 <= K <= N, got `{s}`"));
    let (k, n) = s.split_once('/').ok_or_else(bad)?;
    let k: u64 = k.trim().parse().map_err(|_| bad())?;
    let n: u64 = n.trim().parse().map_err(|_| bad())?;
    if k == 0 || n == 0 || k > n || n > execute::MAX_SHARDS {
        return Err(Usage(format!(
            "--shard must be K/N with 1 <= K <= N <= {}, got `{s}`",
            execute::MAX_SHARDS
        ))
        .into());
    }
    Ok((k, n))
}

fn producer(group: &str) -> Producer {
    Producer::new(
        group,
        std::env::args_os()
            .skip(1)
            .map(|a| a.to_string_lossy().into_owned())
            .collect(),
    )
}

/// Write the committed outputs of a flown or merged slice and print its summary; returns the
/// runs that did not succeed.
fn finish(out: &Path, group: &str, m: &Manifest, rows: &Path, quiet: bool) -> Result<usize> {
    let s = summarise(m, rows)?;
    let extra = xrudder::report::campaign::files(m, &s, rows)?;
    let c = execute::commit(out, &producer(group), m, rows, &s, &extra)?;
    print!("{}", s.text());
    if !quiet {
        eprintln!("wrote {} files to {}", c.files.len(), out.display());
    }
    Ok((s.runs - s.successes) as usize)
}

/// Run `xrudder campaign`.
pub fn run(a: Args, quiet: bool) -> Result<usize> {
    if let Some(Action::Merge { dirs, out }) = a.action {
        let (m, rows) = execute::merge(&dirs, &out)?;
        return finish(&out, "campaign", &m, &rows, quiet);
    }
    let Some(path) = a.campaign else {
        return Err(Usage("a campaign file is required".into()).into());
    };
    if let Some(t) = a.threads {
        usage((1..=256).contains(&t), || {
            format!("--threads must be within [1, 256], got {t}")
        })?;
    }
    let shard = a.shard.as_deref().map(parse_shard).transpose()?;
    if let Some(l) = a.limit {
        usage(l >= 1, || "--limit must be at least 1".into())?;
    }
    usage(!(a.resume && a.force), || {
        "--resume and --force exclude each other".into()
    })?;
    let camp = Campaign::from_file(&path)?;
    let threads = a.threads.unwrap_or_else(|| {
        std::thread::available_parallelism()
            .map(|n| n.get())
            .unwrap_or(1)
    });
    let opts = Options {
        threads,
        shard,
        limit: a.limit,
        resume: a.resume,
        force: a.force,
    };
    if a.check {
        print!("{}", xrudder::evaluate::campaign::plan::describe(&camp));
        let (runs, units) = slice(&camp, &opts);
        println!(
            "this slice: {runs} runs{} in {units} units; checked, nothing flown",
            if camp.search.is_some() {
                " at most"
            } else {
                ""
            }
        );
        return Ok(0);
    }
    if a.dry_run {
        return dry_run(&camp, &opts).map(|()| 0);
    }
    let total_steps = plant_steps(&camp);
    let bar = progress::Reporter::new("campaign", "runs", quiet, total_steps);
    let r = execute::run(&camp, &a.out, &opts, &|d, t| {
        bar.update(d as usize, t as usize)
    });
    bar.finish();
    match r.with_context(|| format!("in {}", path.display()))? {
        Outcome::AlreadyFinished => {
            if !quiet {
                eprintln!(
                    "campaign: {} already holds this slice, finished (rerun it with --force)",
                    a.out.display()
                );
            }
            Ok(0)
        }
        Outcome::Flown {
            manifest,
            rows,
            flown,
            resumed,
            wall_s,
        } => {
            if !quiet {
                eprintln!(
                    "campaign: {flown} runs in {wall_s:.1} s on {threads} threads{}",
                    if resumed > 0 {
                        format!(" ({resumed} resumed)")
                    } else {
                        String::new()
                    }
                );
            }
            finish(&a.out, "campaign", &manifest, &rows, quiet)
        }
    }
}

/// Plant steps of the whole campaign (for the progress threshold).
fn plant_steps(camp: &Campaign) -> u64 {
    let per_run: u64 = camp
        .bases
        .iter()
        .map(|b| {
            b.scenario.timing.periods() as u64 * b.scenario.timing.plant_steps_per_period() as u64
        })
        .max()
        .unwrap_or(0);
    per_run.saturating_mul(camp.runs().max(1))
}

/// The runs (at most, for a search) and the units of the slice `opts` asks for.
fn slice(camp: &Campaign, opts: &Options) -> (u64, usize) {
    let units = if camp.search.is_some() {
        xrudder::evaluate::campaign::search::units(camp)
    } else {
        camp.cells()
    };
    let per = if camp.search.is_some() {
        xrudder::evaluate::campaign::search::max_runs_per_unit(camp)
    } else {
        camp.allocators.len() as u64
    };
    let mine = execute::slice_units(units, per, opts.shard, opts.limit);
    (mine.len() as u64 * per, mine.len())
}

fn dry_run(camp: &Campaign, opts: &Options) -> Result<()> {
    print!("{}", xrudder::evaluate::campaign::plan::describe(camp));
    let (runs, units) = slice(camp, opts);
    // The time of one nominal run of each scenario with the first controller, flown now.
    let designs = execute::nominal_designs(camp);
    let mut per_run = 0.0;
    for (b, d) in camp.bases.iter().zip(&designs) {
        let t0 = std::time::Instant::now();
        if let Ok(design) = d.get(camp.controllers[0]) {
            let mut sink = xrudder::evaluate::metrics::MetricsSink::new(None);
            let _ = xrudder::sim::controllers::run_design_into(&b.scenario, design, &mut sink);
        }
        per_run += t0.elapsed().as_secs_f64() / camp.bases.len() as f64;
    }
    let eta = per_run * runs as f64 / opts.threads.max(1) as f64;
    println!(
        "this slice: {runs} runs{} in {} units; about {} on {} threads ({:.3} s per run measured on the nominal scenarios); nothing flown",
        if camp.search.is_some() { " at most" } else { "" },
        units,
        progress::short_duration(eta),
        opts.threads,
        per_run
    );
    Ok(())
}
