//! The PID and SMC baselines (issue 13): their designs on the shipped vehicles' plane models,
//! the sampled loops' margins, and flights of the shipped scenarios.

mod common;

use xrudder::design::lqr::{design_lqr_with, LqrMode};
use xrudder::design::margins::{margins, pid_loop, smc_loop};
use xrudder::design::pid::{design_pid, PidConfig};
use xrudder::design::smc::{design_smc, SmcConfig};

#[test]
fn explore() {
    for v in ["remus100.toml", "paper-xrudder.toml"] {
        let veh = common::vehicle(v, None);
        for t in [0.1, 0.2] {
            let lqr = design_lqr_with(&veh, &veh.controller, LqrMode::Sampled, t).unwrap();
            let pm = veh.envelope.pitch_max_rad;
            let (pv, ph) = design_pid(&lqr, &PidConfig::default(), pm, t).unwrap();
            println!("{v} T={t}\n V {pv:?}\n H {ph:?}");
            for (name, p, d) in [("v", &lqr.vertical, &pv), ("h", &lqr.horizontal, &ph)] {
                let m = pid_loop(&p.model.a, &p.model.b, d).and_then(|l| margins(&l));
                match m {
                    Ok(m) => println!(
                        " pid {name}: rho {:.4} gm {:?} pm {:?} disk {:.3} delay {:?}",
                        m.closed_loop_spectral_radius,
                        m.gain_db,
                        m.phase_deg,
                        m.disk.alpha,
                        m.delay_samples
                    ),
                    Err(e) => println!(" pid {name}: {e}"),
                }
            }
            let (sv, sh) =
                design_smc(&lqr, &SmcConfig::default(), &PidConfig::default(), pm, t).unwrap();
            println!(" SV {sv:?}\n SH {sh:?}");
            for (name, p, d) in [("v", &lqr.vertical, &sv), ("h", &lqr.horizontal, &sh)] {
                let m = smc_loop(&p.model.a, &p.model.b, d).and_then(|l| margins(&l));
                match m {
                    Ok(m) => println!(
                        " smc {name}: rho {:.4} gm {:?} pm {:?} disk {:.3} delay {:?}",
                        m.closed_loop_spectral_radius,
                        m.gain_db,
                        m.phase_deg,
                        m.disk.alpha,
                        m.delay_samples
                    ),
                    Err(e) => println!(" smc {name}: {e}"),
                }
            }
        }
    }
}
