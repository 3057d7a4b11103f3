//! `sim::plant::PlantSim` is the runner's plant: fed the fin commands an autopilot gave in
//! a run, it flies the same states (the SIL bridge's vehicle simulator relies on it).

mod common;

use xrudder::sim::controllers::{simulate, ControllerKind};
use xrudder::sim::plant::PlantSim;

fn replay(name: &str) -> f64 {
    let scn = common::scenario(name, None);
    let run = simulate(&scn, ControllerKind::Lqr).expect("run");
    let s = run.log.series();
    let mut sim = PlantSim::new(&scn).expect("plant");
    assert_eq!(sim.periods() + 1, s.time_s().len());
    let mut worst = 0.0f64;
    for i in 0..s.time_s().len() {
        let r = sim.record(&[0.0; 4], 0.0, 0.0, false, false, 0);
        assert_eq!(r.time_s, s.time_s()[i]);
        for (a, b) in [
            (r.depth_m, s.depth_m()[i]),
            (r.heading_deg, s.heading_deg()[i]),
            (r.x_m, s.x_m()[i]),
            (r.y_m, s.y_m()[i]),
            (r.pitch_deg, s.pitch_deg()[i]),
            (r.roll_deg, s.roll_deg()[i]),
            (r.fin1_actual_deg, s.fin1_actual_deg()[i]),
        ] {
            worst = worst.max((a - b).abs());
        }
        if sim.finished() {
            break;
        }
        // The log holds the commands in degrees: back to radians (not always bit-exact).
        let fins = [
            s.fin1_deg()[i].to_radians(),
            s.fin2_deg()[i].to_radians(),
            s.fin3_deg()[i].to_radians(),
            s.fin4_deg()[i].to_radians(),
        ];
        sim.advance(&fins).expect("advance");
    }
    assert!(sim.finished());
    eprintln!("{name}: largest difference {worst:e}");
    worst
}

#[test]
fn the_plant_replays_a_calm_run() {
    // Measured: 3.7e-11 (degrees, m): the degree round trip of the logged fin commands.
    let worst = replay("paper-heading.toml");
    assert!(worst <= 1e-9, "largest difference {worst}");
}

#[test]
fn the_plant_replays_a_run_in_waves_and_current_with_a_fault() {
    // Measured: 3.6e-12 (lake-heading: waves on the hull, a current) and 3.8e-10
    // (fin-failure: a stuck fin), from the degree round trip of the logged fin commands.
    let worst = replay("lake-heading.toml");
    assert!(worst <= 1e-9, "largest difference {worst}");
    let worst = replay("fin-failure.toml");
    assert!(worst <= 1e-9, "largest difference {worst}");
}
