//! `xrudder`: design, simulate and benchmark X-rudder AUV autopilots.

use std::path::{Path, PathBuf};
use std::process::ExitCode;

use anyhow::{Context, Result};
use clap::{Parser, Subcommand, ValueEnum};

mod bench;
mod report;

/// X-rudder AUV depth and heading control: from the vehicle file to a designed controller
/// and a simulation on the nonlinear 6-DOF model.
#[derive(Parser)]
#[command(name = "xrudder", version, about)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand)]
enum Command {
    /// Linearise a vehicle at trim and design its controllers; print A, B, K and eigenvalues.
    Design {
        /// Vehicle file (TOML), e.g. vehicles/paper-xrudder.toml.
        vehicle: PathBuf,
        /// Linear-model preset (paper-literal or paper-corrected for the paper's vehicle).
        #[arg(long)]
        preset: Option<String>,
        /// Print JSON instead of text.
        #[arg(long)]
        json: bool,
    },
    /// Run a scenario; write DIR/<controller>.csv and print a summary.
    Simulate {
        /// Scenario file (TOML), e.g. scenarios/paper-heading.toml.
        scenario: PathBuf,
        /// Controller.
        #[arg(long, value_enum, default_value_t = Controller::Lqr)]
        controller: Controller,
        /// Linear-model preset, overriding the scenario's.
        #[arg(long)]
        preset: Option<String>,
        /// Output directory.
        #[arg(long, default_value = "out")]
        out: PathBuf,
    },
    /// Benchmark the simulator and the controller step; print medians.
    Bench {
        /// Fewer repetitions (for a smoke test).
        #[arg(long)]
        quick: bool,
    },
}

/// Controllers that `simulate` can run.
#[derive(Clone, Copy, ValueEnum)]
enum Controller {
    /// LQR state feedback per plane (paper eqs. 11, 13).
    Lqr,
}

impl Controller {
    fn name(self) -> &'static str {
        match self {
            Controller::Lqr => "lqr",
        }
    }
}

fn main() -> ExitCode {
    let cli = Cli::parse();
    match run(cli) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            let input = e.chain().any(|c| {
                matches!(c.downcast_ref::<xrudder::Error>(), Some(xrudder::Error::Input(_)))
                    || c.downcast_ref::<xrudder::InputError>().is_some()
            });
            ExitCode::from(if input { 2 } else { 1 })
        }
    }
}

fn run(cli: Cli) -> Result<()> {
    match cli.command {
        Command::Design { vehicle, preset, json } => design(&vehicle, preset.as_deref(), json),
        Command::Simulate {
            scenario,
            controller,
            preset,
            out,
        } => simulate(&scenario, controller, preset.as_deref(), &out),
        Command::Bench { quick } => bench::run(quick),
    }
}

fn design(path: &Path, preset: Option<&str>, json: bool) -> Result<()> {
    let veh = xrudder::params::Vehicle::from_file(path, preset)?;
    let d = xrudder::design::autopilot::design_lqr(&veh, &veh.controller)?;
    if json {
        println!("{}", serde_json::to_string_pretty(&report::design_json(&veh, &d))?);
    } else {
        print!("{}", report::design_text(&veh, &d));
    }
    Ok(())
}

fn simulate(path: &Path, controller: Controller, preset: Option<&str>, out: &Path) -> Result<()> {
    let scn = xrudder::scenario::Scenario::from_file(path, preset)?;
    let d = xrudder::design::autopilot::design_lqr(&scn.vehicle, &scn.weights)?;
    let run = match controller {
        Controller::Lqr => {
            let mut ap = xrudder::design::autopilot::lqr_autopilot(&d, &scn.vehicle);
            xrudder::sim::run(&scn, &mut ap, None, &[])?
        }
    };
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create the output directory", out.display()))?;
    let csv = out.join(format!("{}.csv", controller.name()));
    run.log.write_csv(&csv)?;
    print!("{}", report::summary_text(&scn, controller.name(), &run.summary, &csv));
    Ok(())
}
