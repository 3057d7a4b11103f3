//! The paper's heading manoeuvre (0 → 60° at 5 m, 3 kn) on the nonlinear vehicle with the LQR
//! and the L1 adaptive controller: final heading error and how far the turn moves the depth.
//!
//! ```sh
//! cargo run -p xrudder --example simulate_heading
//! cargo run -p xrudder --example simulate_heading -- scenarios/lake-heading.toml
//! ```

use std::path::PathBuf;

use xrudder::sim::controllers::{design_scenario, simulate_with, ControllerKind};
use xrudder::sim::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let path = std::env::args()
        .nth(1)
        .map(PathBuf::from)
        .unwrap_or_else(|| {
            let p = PathBuf::from(env!("CARGO_MANIFEST_DIR"))
                .join("../../scenarios/paper-heading.toml");
            p.canonicalize().unwrap_or(p)
        });
    let scn = Scenario::from_file(&path, None)?;
    // One design for both runs (the L1 and MRAC designs build on the LQR).
    let designs = design_scenario(&scn)?;
    let command = scn
        .commands
        .iter()
        .rev()
        .find_map(|c| c.heading_rad)
        .unwrap_or(0.0)
        .to_degrees();
    let depth0 = scn.initial.depth_m;
    println!(
        "{}: {} s, heading command {command:.1}°",
        scn.name, scn.timing.duration_s
    );
    for kind in [ControllerKind::Lqr, ControllerKind::L1ac] {
        let run = simulate_with(&scn, &designs, kind)?;
        let heading = run.log.column("heading_deg").ok_or("no heading column")?;
        let depth = run.log.column("depth_m").ok_or("no depth column")?;
        let final_error = heading.last().copied().unwrap_or(f64::NAN) - command;
        let depth_dev = depth.iter().map(|d| (d - depth0).abs()).fold(0.0, f64::max);
        println!(
            "  {:5}: final heading error {final_error:+.4}°, max depth deviation {:.1} mm",
            kind.name(),
            depth_dev * 1000.0
        );
    }
    Ok(())
}
