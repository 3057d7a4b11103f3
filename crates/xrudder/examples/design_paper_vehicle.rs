//! Design the controllers of the paper's X-rudder vehicle and print the LQR gains, the
//! closed-loop eigenvalues and the L1 design figures of each plane.
//!
//! ```sh
//! cargo run -p xrudder --example design_paper_vehicle                    # paper-corrected
//! cargo run -p xrudder --example design_paper_vehicle -- paper-literal   # Table 1 as printed
//! cargo run -p xrudder --example design_paper_vehicle -- paper-literal vehicles/paper-xrudder.toml
//! ```

use std::path::PathBuf;

use xrudder::design::l1::L1Config;
use xrudder::design::mrac::MracConfig;
use xrudder::sim::controllers::design_all;
use xrudder::vehicle::params::Vehicle;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let mut args = std::env::args().skip(1);
    let preset = args.next();
    let path = args.next().map(PathBuf::from).unwrap_or_else(|| {
        let p = PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("../../vehicles/paper-xrudder.toml");
        p.canonicalize().unwrap_or(p)
    });
    let vehicle = Vehicle::from_file(&path, preset.as_deref())?;
    // Controller period 0.1 s, the shipped scenarios' rate.
    let d = design_all(
        &vehicle,
        &vehicle.controller,
        &L1Config::default(),
        &MracConfig::default(),
        0.1,
    )?;
    println!(
        "{}: design speed {} m/s, preset {}",
        path.display(),
        vehicle.design_speed_mps,
        preset.as_deref().unwrap_or("as in the file")
    );
    for (name, plane) in [
        ("vertical", &d.lqr.vertical),
        ("horizontal", &d.lqr.horizontal),
        ("roll", &d.lqr.roll),
    ] {
        let k: Vec<String> = plane.lqr.k.iter().map(|v| format!("{v:.6}")).collect();
        let eig: Vec<String> = plane
            .lqr
            .closed_loop_eigenvalues
            .iter()
            .map(|z| {
                if z.im == 0.0 {
                    format!("{:.4}", z.re)
                } else {
                    format!("{:.4}{:+.4}j", z.re, z.im)
                }
            })
            .collect();
        println!("\n{name} plane, x = [{}]", plane.model.states.join(", "));
        println!("  K           = [{}]", k.join(", "));
        println!("  eig(A − BK) = {}", eig.join(", "));
        println!("  Riccati residual {:.1e}", plane.lqr.residual);
    }
    for (name, l1) in [("vertical", &d.l1.0), ("horizontal", &d.l1.1)] {
        println!(
            "\nL1 {name}: K_g = {:.6}, u2 filter {:?} ({}), largest adaptation gain {:.3}",
            l1.k_g,
            l1.variant,
            l1.variant_reason,
            l1.adapt.amax()
        );
    }
    Ok(())
}
