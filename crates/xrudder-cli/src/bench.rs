//! `xrudder bench`: medians of the simulator's real-time factor and of the controller step.
//!
//! Timing lives here, never in unit tests: the machines are shared and noisy, so each figure
//! is the median of repeated measurements.

use std::hint::black_box;
use std::time::Instant;

use anyhow::{Context, Result};
use nalgebra::{Vector2, Vector3, Vector4};
use xrudder::sim::controllers::{
    design_scenario, l1_autopilot, lqr_autopilot, mrac_autopilot, pid_autopilot, simulate_with,
    smc_autopilot, ControllerKind, Designs,
};
use xrudder::sim::scenario::Scenario;
use xrudder_core::autopilot::{Autopilot, Measurement, Reference};
use xrudder_core::plane::PlaneController;

fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(|a, b| a.total_cmp(b));
    let n = v.len();
    if n % 2 == 1 {
        v[n / 2]
    } else {
        0.5 * (v[n / 2 - 1] + v[n / 2])
    }
}

fn machine() -> String {
    let cpu = std::fs::read_to_string("/proc/cpuinfo")
        .ok()
        .and_then(|s| {
            s.lines()
                .find(|l| l.starts_with("model name"))
                .map(|l| l.split(':').nth(1).unwrap_or("").trim().to_string())
        })
        .unwrap_or_else(|| "unknown CPU".into());
    let cores = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    format!("{cpu}, {cores} cores available, single-threaded runs")
}

const KINDS: [ControllerKind; 5] = [
    ControllerKind::Lqr,
    ControllerKind::L1ac,
    ControllerKind::Mrac,
    ControllerKind::Pid,
    ControllerKind::Smc,
];

/// One scenario's runs: per controller and repetition, the real-time factors of the run
/// with logging to memory and of the run plus its CSV text.
struct Timed {
    scn: Scenario,
    d: Designs,
    memory: [Vec<f64>; 5],
    csv: [Vec<f64>; 5],
}

/// Run the benchmarks on the scenarios and print the medians.
///
/// Repetitions are interleaved over the scenarios and controllers (repetition k of every
/// scenario, then k + 1), so a ratio between two figures is taken within a repetition,
/// where the machine's load is nearly the same, and its median reported.
pub fn run(quick: bool, scenarios: &[std::path::PathBuf]) -> Result<()> {
    println!("machine: {}", machine());
    let mut timed = Vec::with_capacity(scenarios.len());
    for s in scenarios {
        let scn = Scenario::from_file(s, None).with_context(|| {
            "bench needs a scenario (run from the repository root or pass --scenario)"
        })?;
        let d = design_scenario(&scn)?;
        timed.push(Timed {
            scn,
            d,
            memory: Default::default(),
            csv: Default::default(),
        });
    }
    let reps = if quick { 5 } else { 41 };
    for _ in 0..reps {
        for t in &mut timed {
            for (k, kind) in KINDS.into_iter().enumerate() {
                let t0 = Instant::now();
                let run = simulate_with(&t.scn, &t.d, kind)?;
                let t_run = t0.elapsed().as_secs_f64();
                let csv = run.log.to_csv();
                let t_all = t0.elapsed().as_secs_f64();
                black_box(csv);
                t.memory[k].push(run.summary.simulated_s / t_run);
                t.csv[k].push(run.summary.simulated_s / t_all);
            }
        }
    }
    for t in &timed {
        print_scenario(t, reps);
    }
    if timed.len() > 1 {
        let first = &timed[0];
        for t in &timed[1..] {
            for (k, kind) in KINDS.into_iter().enumerate() {
                println!(
                    "ratio {} / {} {:<5} median {:.2} with logging to memory, {:.2} with CSV text",
                    t.scn.name,
                    first.scn.name,
                    kind.name(),
                    median_ratio(&t.memory[k], &first.memory[k]),
                    median_ratio(&t.csv[k], &first.csv[k]),
                );
            }
        }
    }
    if let Some(t) = timed.first() {
        steps(quick, t);
    }
    Ok(())
}

/// The median of the repetition-wise ratios `a[i] / b[i]`.
fn median_ratio(a: &[f64], b: &[f64]) -> f64 {
    median(a.iter().zip(b).map(|(x, y)| x / y).collect())
}

fn print_scenario(t: &Timed, reps: usize) {
    let scn = &t.scn;
    let loaded = scn.sensors.is_some() || scn.environment.waves.is_some();
    let target = if loaded { 5_000 } else { 10_000 };
    println!(
        "scenario: {} ({:.0} s simulated, plant step {} s, control {} s{})",
        scn.name,
        scn.timing.duration_s,
        scn.timing.plant_dt_s,
        scn.timing.control_dt_s,
        if loaded {
            ", with current, waves, sensors and Kalman filters"
        } else {
            ", no environment"
        }
    );
    // Whole runs with in-memory logging (one row per control step), and the same run plus
    // the CSV text of its log (the bytes a CsvSink writes, without the disk).
    for (k, kind) in KINDS.into_iter().enumerate() {
        println!(
            "simulate {:<5} median {:>6.0}x real time with logging to memory, {:>6.0}x with CSV text (CSV/memory {:.2}), {reps} runs (target >= {target}x)",
            kind.name(),
            median(t.memory[k].clone()),
            median(t.csv[k].clone()),
            median_ratio(&t.csv[k], &t.memory[k]),
        );
    }
}

/// Controller step (three planes) + allocation, on the first scenario's designs.
fn steps(quick: bool, t: &Timed) {
    let (d, veh) = (&t.d, &t.scn.vehicle);
    let batches = if quick { 5 } else { 31 };
    println!(
        "lqr  step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut lqr_autopilot(d, veh), batches)
    );
    println!(
        "l1ac step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut l1_autopilot(d, veh), batches)
    );
    println!(
        "mrac step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut mrac_autopilot(d, veh), batches)
    );
    println!(
        "pid  step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        pid_autopilot(d, veh).map_or(f64::NAN, |mut a| step_ns(&mut a, batches))
    );
    println!(
        "smc  step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        smc_autopilot(d, veh).map_or(f64::NAN, |mut a| step_ns(&mut a, batches))
    );
    // The same steps as the runner flies them by default (the scenario's allocation, reference
    // shaping and model feedforward), built from the scenario's gain set after a round trip
    // through its exported bytes; then the vehicle-side FlightController on those bytes
    // (line of sight off, envelope monitor on).
    for kind in KINDS {
        let Ok(design) = d.get(kind) else {
            continue;
        };
        let bytes =
            xrudder::sim::gains::to_bytes(&xrudder::sim::controllers::gain_set_of(&t.scn, design));
        let Ok(g) = xrudder_core::gains::GainSet::from_bytes(&bytes) else {
            println!(
                "{:<4} gains: the exported bytes do not load back",
                kind.name()
            );
            continue;
        };
        let shaped = match kind {
            ControllerKind::Lqr => g.lqr_autopilot().map(|mut a| step_ns(&mut a, batches)),
            ControllerKind::L1ac => g.l1_autopilot().map(|mut a| step_ns(&mut a, batches)),
            ControllerKind::Mrac => g.mrac_autopilot().map(|mut a| step_ns(&mut a, batches)),
            ControllerKind::Pid => g.pid_autopilot().map(|mut a| step_ns(&mut a, batches)),
            ControllerKind::Smc => g.smc_autopilot().map(|mut a| step_ns(&mut a, batches)),
        };
        println!(
            "{:<4} step + shaping + feedforward + allocation: median {:>6.1} ns (target <= 1000 ns)",
            kind.name(),
            shaped.unwrap_or(f64::NAN)
        );
        let flight = xrudder_core::flight::FlightController::new(&g, kind)
            .map_or(f64::NAN, |mut f| flight_step_ns(&mut f, batches));
        println!(
            "{:<4} FlightController step (loaded gains, envelope monitor): median {:>6.1} ns (target <= 1000 ns)",
            kind.name(),
            flight
        );
    }
}

/// The median time of one [`xrudder_core::flight::FlightController::update`] over `batches`
/// batches of [`PER_BATCH`], on the measurements and commands of [`step_ns`].
fn flight_step_ns(f: &mut xrudder_core::flight::FlightController, batches: usize) -> f64 {
    let mut ns = Vec::with_capacity(batches);
    let mut input = xrudder_core::flight::FlightInput {
        reference: Reference {
            depth_m: 6.0,
            heading_rad: 1.0,
        },
        speed_mps: 1.5,
        ..Default::default()
    };
    for b in 0..batches {
        let t0 = Instant::now();
        for i in 0..PER_BATCH {
            let s = (i as f64) * 1e-6 + b as f64 * 1e-3;
            input.measurement = Measurement {
                vertical: Vector4::new(0.01 * s, -0.02, 0.03 + s, 5.0 + s),
                horizontal: Vector3::new(0.02, 0.01 * s, 0.5 - s),
                roll: Vector2::new(0.001, s),
            };
            black_box(f.update(black_box(&input)));
        }
        ns.push(t0.elapsed().as_secs_f64() * 1e9 / PER_BATCH as f64);
    }
    median(ns)
}

const PER_BATCH: usize = 100_000;

fn step_ns<V: PlaneController<4>, H: PlaneController<3>, R: PlaneController<2>>(
    ap: &mut Autopilot<V, H, R>,
    batches: usize,
) -> f64 {
    let mut ns = Vec::with_capacity(batches);
    let r = Reference {
        depth_m: 6.0,
        heading_rad: 1.0,
    };
    for b in 0..batches {
        let t0 = Instant::now();
        for i in 0..PER_BATCH {
            let s = (i as f64) * 1e-6 + b as f64 * 1e-3;
            let m = Measurement {
                vertical: Vector4::new(0.01 * s, -0.02, 0.03 + s, 5.0 + s),
                horizontal: Vector3::new(0.02, 0.01 * s, 0.5 - s),
                roll: Vector2::new(0.001, s),
            };
            black_box(ap.update(black_box(&m), black_box(&r)));
        }
        ns.push(t0.elapsed().as_secs_f64() * 1e9 / PER_BATCH as f64);
    }
    median(ns)
}

/// The peak resident memory of this process (`VmHWM` of /proc/self/status), bytes.
fn peak_rss_bytes() -> Option<u64> {
    let s = std::fs::read_to_string("/proc/self/status").ok()?;
    let l = s.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = l.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// `xrudder bench --campaign`: `runs` runs in all (every controller, seeds k = 0, 1, … of
/// `scenario` set to 100 s; no per-step CSV) through the campaign machinery (rows streamed
/// to disk, criteria, summary, commit of runs.csv, summary.json and the report) and through
/// the in-process path (the designs and `run_design_into` into a metrics sink on the same
/// threads, nothing written), alternated `reps` times; prints the medians, the overhead and
/// the peak memory.
pub fn campaign(quick: bool, scenario: &std::path::Path) -> Result<()> {
    use xrudder::evaluate::campaign::{execute, results, Campaign};
    println!("machine: {}", machine());
    let runs_per_kind: u64 = if quick { 20 } else { 2000 };
    let reps = if quick { 1 } else { 2 };
    let dir = std::env::temp_dir().join(format!("xrudder-bench-campaign-{}", std::process::id()));
    std::fs::create_dir_all(&dir)?;
    let scn_path = scenario
        .canonicalize()
        .with_context(|| format!("bench --campaign: {}", scenario.display()))?;
    let file = dir.join("bench.toml");
    std::fs::write(
        &file,
        format!(
            "name = \"bench\"\nscenarios = [{:?}]\ncontrollers = [\"lqr\", \"l1ac\", \"mrac\", \"pid\", \"smc\"]\nseeds = {runs_per_kind}\nduration_s = 100.0\n",
            scn_path.display().to_string()
        ),
    )?;
    let camp = Campaign::from_file(&file)?;
    let threads = std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1);
    let total = camp.runs();
    let base = camp.bases[0].scenario.clone();
    let (mut t_camp, mut t_direct) = (Vec::new(), Vec::new());
    for _ in 0..reps {
        // The in-process path: the same runs, nothing written.
        let t0 = Instant::now();
        let designs = xrudder::sim::controllers::ControllerDesigns::new(&base, &KINDS);
        let next = std::sync::atomic::AtomicU64::new(0);
        std::thread::scope(|s| {
            for _ in 0..threads {
                s.spawn(|| loop {
                    let i = next.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
                    if i >= total {
                        break;
                    }
                    let (seed, kind) = (i / 5, KINDS[(i % 5) as usize]);
                    let mut scn = base.clone();
                    scn.seed = scn.seed.wrapping_add(seed);
                    if let Some(w) = &mut scn.environment.waves {
                        w.seed = w.seed.wrapping_add(seed);
                    }
                    let mut sink = xrudder::evaluate::metrics::MetricsSink::new(None);
                    if let Ok(d) = designs.get(kind) {
                        let _ = black_box(xrudder::sim::controllers::run_design_into(
                            &scn, d, &mut sink,
                        ));
                    }
                    black_box(sink.metrics());
                });
            }
        });
        t_direct.push(t0.elapsed().as_secs_f64());
        // The campaign machinery, as `xrudder campaign` runs it.
        let out = dir.join("out");
        let t0 = Instant::now();
        let opts = execute::Options {
            threads,
            force: true,
            ..execute::Options::default()
        };
        let execute::Outcome::Flown { manifest, rows, .. } =
            execute::run(&camp, &out, &opts, &|_, _| {})?
        else {
            anyhow::bail!("bench: the campaign was not flown");
        };
        let s = results::summarise(&manifest, &rows)?;
        let extra = xrudder::report::campaign::files(&manifest, &s, &rows)?;
        execute::commit(
            &out,
            &xrudder::output::Producer::new("bench", Vec::new()),
            &manifest,
            &rows,
            &s,
            &extra,
        )?;
        t_camp.push(t0.elapsed().as_secs_f64());
        black_box(s);
    }
    let _ = std::fs::remove_dir_all(&dir);
    let (c, d) = (median(t_camp.clone()), median(t_direct.clone()));
    println!(
        "campaign: {total} runs of {} set to 100 s ({} controllers x {runs_per_kind} seeds) on {threads} threads, {reps} repetition(s)",
        base.name,
        KINDS.len()
    );
    println!(
        "  through the campaign machinery: median {c:.2} s ({:.0} runs/s); in-process path: median {d:.2} s; overhead {:+.1} % (per repetition: {})",
        total as f64 / c,
        100.0 * (c / d - 1.0),
        t_camp
            .iter()
            .zip(&t_direct)
            .map(|(a, b)| format!("{:+.1} %", 100.0 * (a / b - 1.0)))
            .collect::<Vec<_>>()
            .join(", ")
    );
    match peak_rss_bytes() {
        Some(b) => println!("  peak memory (VmHWM): {:.1} MiB", b as f64 / 1048576.0),
        None => println!("  peak memory: not available on this system"),
    }
    Ok(())
}
