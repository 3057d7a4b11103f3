//! `xrudder bench`: medians of the simulator's real-time factor and of the controller step.
//!
//! Timing lives here, never in unit tests: the machines are shared and noisy, so each figure
//! is the median of repeated measurements.

use std::hint::black_box;
use std::path::Path;
use std::time::Instant;

use anyhow::{Context, Result};
use nalgebra::{Vector2, Vector3, Vector4};
use xrudder::sim::controllers::{
    design_scenario, l1_autopilot, lqr_autopilot, mrac_autopilot, simulate_with, ControllerKind,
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

/// Run the benchmarks on the scenarios and print the medians.
pub fn run(quick: bool, scenarios: &[std::path::PathBuf]) -> Result<()> {
    println!("machine: {}", machine());
    for (i, s) in scenarios.iter().enumerate() {
        run_one(quick, s, i == 0)?;
    }
    Ok(())
}

fn run_one(quick: bool, scenario: &Path, steps: bool) -> Result<()> {
    let scn = Scenario::from_file(scenario, None).with_context(|| {
        "bench needs a scenario (run from the repository root or pass --scenario)"
    })?;
    let d = design_scenario(&scn)?;
    let reps = if quick { 5 } else { 41 };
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

    // 1. Whole runs with in-memory logging (one row per control step).
    for kind in [
        ControllerKind::Lqr,
        ControllerKind::L1ac,
        ControllerKind::Mrac,
    ] {
        let mut rtf = Vec::with_capacity(reps);
        let mut rtf_csv = Vec::with_capacity(reps);
        for _ in 0..reps {
            let t0 = Instant::now();
            let run = simulate_with(&scn, &d, kind)?;
            let t_run = t0.elapsed().as_secs_f64();
            let csv = run.log.to_csv();
            let t_all = t0.elapsed().as_secs_f64();
            black_box(csv);
            rtf.push(run.summary.simulated_s / t_run);
            rtf_csv.push(run.summary.simulated_s / t_all);
        }
        println!(
            "simulate {:<5} median {:>6.0}x real time with logging to memory, {:>6.0}x with CSV text, {reps} runs (target >= {target}x)",
            kind.name(),
            median(rtf),
            median(rtf_csv)
        );
    }

    if !steps {
        return Ok(());
    }
    // 2. Controller step (three planes) + allocation.
    let batches = if quick { 5 } else { 31 };
    println!(
        "lqr  step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut lqr_autopilot(&d, &scn.vehicle), batches)
    );
    println!(
        "l1ac step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut l1_autopilot(&d, &scn.vehicle), batches)
    );
    println!(
        "mrac step + allocation: median {:>6.1} ns over {batches} batches of {PER_BATCH} (target <= 1000 ns)",
        step_ns(&mut mrac_autopilot(&d, &scn.vehicle), batches)
    );
    Ok(())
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
