//! Write the binary gains file of a scenario's designs (every controller that designs):
//! `cargo run -p xrudder-mavlink --example export_gains -- SCENARIO OUT`. The MAVLink peer
//! tests use it for `xrudder autopilot`'s GAINS (what `xrudder design --export` writes).

use xrudder::sim::controllers::{ControllerDesigns, ControllerKind};
use xrudder::sim::scenario::Scenario;

fn main() -> Result<(), Box<dyn std::error::Error>> {
    let args: Vec<String> = std::env::args().collect();
    if args.len() != 3 {
        return Err("usage: export_gains SCENARIO OUT".into());
    }
    let scn = Scenario::from_file(std::path::Path::new(&args[1]), None)?;
    let designs = ControllerDesigns::new(&scn, &ControllerKind::ALL);
    let (gains, refused) = xrudder::sim::gains::of_designs(&scn, &designs)?;
    for (k, why) in refused {
        eprintln!("{}: refused: {why}", k.name());
    }
    std::fs::write(&args[2], xrudder::sim::gains::to_bytes(&gains))?;
    Ok(())
}
