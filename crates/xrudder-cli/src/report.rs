//! Text and JSON renderings for the CLI.

use std::fmt::Write as _;
use std::path::Path;

use nalgebra::DMatrix;
use xrudder::design::lqr::PlaneDesign;
use xrudder::design::margins::{margins_text, LoopMargins};
use xrudder::sim::controllers::Designs;
use xrudder::sim::runner::Summary;
use xrudder::sim::scenario::Scenario;
use xrudder::vehicle::params::{FinModel, Vehicle};

fn fmt_matrix(m: &DMatrix<f64>) -> String {
    let mut s = String::new();
    for i in 0..m.nrows() {
        s.push_str("    [");
        for j in 0..m.ncols() {
            let _ = write!(s, "{:>11.6}", m[(i, j)]);
        }
        s.push_str(" ]\n");
    }
    s
}

fn eig_text(p: &PlaneDesign) -> String {
    xrudder::linalg::poly::format_roots(&p.lqr.closed_loop_eigenvalues)
}

/// Human-readable design report, ending with the margins of every plane and controller.
pub fn design_text(veh: &Vehicle, all: &Designs, margins: &[LoopMargins]) -> String {
    let d = &all.lqr;
    let mut s = String::new();
    let _ = writeln!(s, "vehicle: {} ({})", veh.name, veh.source.display());
    if let Some(p) = &veh.preset {
        let _ = writeln!(s, "preset:  {p}");
    }
    let _ = writeln!(
        s,
        "trim at {:.3} m/s: pitch {:.3} deg, heave {:.4} m/s, delta_s {:.3} deg, delta_p {:.3} deg, thrust {:.3} N",
        d.trim.nu[0],
        d.trim.eta[4].to_degrees(),
        d.trim.nu[2],
        d.trim.virtual_deflection[1].to_degrees(),
        d.trim.virtual_deflection[2].to_degrees(),
        d.trim.thrust_n
    );
    let t = &d.trim;
    if veh.active_propeller().is_some() {
        let _ = writeln!(
            s,
            "propeller at trim: shaft {:.4} rev/s ({:.1} rpm), thrust T {:.4} N, torque Q {:.4} N m (hull roll moment {:.4} N m)",
            t.shaft_rps,
            60.0 * t.shaft_rps,
            t.propeller_thrust_n,
            -t.roll_torque_nm,
            t.roll_torque_nm
        );
    } else {
        let _ = writeln!(
            s,
            "constant thrust {:.4} N, roll torque {:.4} N m",
            t.thrust_n, t.roll_torque_nm
        );
    }
    let _ = writeln!(
        s,
        "trim: sway {:.3e} m/s, delta_r {:.4} deg; residual X {:.2e} N, Y {:.2e} N, Z {:.2e} N, K {:.2e} N m, M {:.2e} N m, N {:.2e} N m, depth rate {:.2e} m/s",
        t.nu[1],
        t.virtual_deflection[0].to_degrees(),
        t.residual[0],
        t.residual[1],
        t.residual[2],
        t.residual[3],
        t.residual[4],
        t.residual[5],
        t.depth_rate_mps
    );
    if veh.calibrated {
        let h = &veh.hydro;
        let _ = writeln!(
            s,
            "calibrated from the linear model: Z_uw {:.3}, Z_uq {:.3}, Z_theta {:.3}, M_uw {:.3}, M_uq {:.3}, M_theta {:.3}, Y_uv {:.3}, Y_ur {:.3}, N_uv {:.3}, N_ur {:.3}",
            h.z_uw, h.z_uq, h.z_theta, h.m_uw, h.m_uq, h.m_theta, h.y_uv, h.y_ur, h.n_uv, h.n_ur
        );
        if let FinModel::Virtual {
            z_ds,
            m_ds,
            y_dr,
            n_dr,
            ..
        } = veh.fins.model
        {
            let _ = writeln!(s, "  fin derivatives at u0: Z_ds {z_ds:.3} N/rad, M_ds {m_ds:.3} N m/rad, Y_dr {y_dr:.3} N/rad, N_dr {n_dr:.3} N m/rad");
        }
    }
    for (name, input, p) in [
        ("vertical plane", "delta_s", &d.vertical),
        ("horizontal plane", "delta_r", &d.horizontal),
        ("roll", "delta_p", &d.roll),
    ] {
        let _ = writeln!(
            s,
            "\n{name}: x = [{}], u = {input}",
            p.model.states.join(", ")
        );
        let _ = write!(s, "  A =\n{}", fmt_matrix(&p.model.a));
        let _ = write!(s, "  B =\n{}", fmt_matrix(&p.model.b.transpose()));
        let _ = writeln!(
            s,
            "  Q = diag({}), R = {:.6}",
            p.q.diagonal()
                .iter()
                .map(|v| format!("{v:.6}"))
                .collect::<Vec<_>>()
                .join(", "),
            p.r
        );
        match (p.period_s, p.sampled_radius) {
            (Some(t), Some(rho)) => {
                let _ = writeln!(
                    s,
                    "  LQR: discrete at T = {t} s on the ZOH plane (sampled closed-loop spectral radius {rho:.6})"
                );
            }
            _ => {
                let _ = writeln!(s, "  LQR: continuous (the paper's eq. 13)");
            }
        }
        let _ = write!(s, "  K =\n{}", fmt_matrix(&p.lqr.k));
        let _ = writeln!(s, "  eig(A - B K) = {}", eig_text(p));
        let _ = writeln!(s, "  Riccati residual = {:.2e}", p.lqr.residual);
    }
    for (name, l1, m) in [
        ("vertical plane", &all.l1.0, &all.mrac.0),
        ("horizontal plane", &all.l1.1, &all.mrac.1),
    ] {
        let _ = writeln!(
            s,
            "\nL1AC, {name} (Ts = {} s, C(s) order {}, bandwidth {} rad/s, B_um {:?}):",
            l1.config.ts_s, l1.config.filter_order, l1.config.bandwidth_radps, l1.config.bum
        );
        let _ = write!(s, "  A_m = A - B K =\n{}", fmt_matrix(&l1.a_m));
        let _ = write!(s, "  B_um =\n{}", fmt_matrix(&l1.b_um));
        let _ = write!(
            s,
            "  adaptation gain -[B_m B_um]^-1 Phi(Ts)^-1 exp(A_m Ts) =\n{}",
            fmt_matrix(&l1.adapt)
        );
        let _ = writeln!(s, "  K_g = {:.6}", l1.k_g);
        let _ = writeln!(
            s,
            "  C(s) H_m^-1 H_um: {:?}: {}",
            l1.variant, l1.variant_reason
        );
        let _ = writeln!(
            s,
            "  static gains H_m(0)^-1 H_um(0) = [{}]",
            l1.f0
                .iter()
                .map(|v| format!("{v:.4}"))
                .collect::<Vec<_>>()
                .join(", ")
        );
        let _ = writeln!(
            s,
            "  u2 filter: {} states, inputs [sigma_1 .. sigma_n, r]",
            l1.filter_a.nrows()
        );
        let _ = writeln!(
            s,
            "MRAC, {name} (Gamma = {}, theta_max = {}):",
            m.config.gamma, m.config.theta_max
        );
        let _ = write!(s, "  P (A_m' P + P A_m = -I) =\n{}", fmt_matrix(&m.p));
        let _ = write!(s, "  P B =\n{}", fmt_matrix(&m.pb.transpose()));
        let _ = writeln!(
            s,
            "  K_g = {:.6}, command activity vs LQR in a linear step test of {}: {:.2}x{}",
            m.k_g,
            m.probe_step,
            m.activity_ratio,
            m.risk
                .as_ref()
                .map(|r| format!("  WARNING: {r}"))
                .unwrap_or_default()
        );
    }
    s.push_str(&baselines_text(all));
    s.push('\n');
    s.push_str(&margins_text(margins));
    s
}

/// The PID and SMC design blocks of the text report (or why each was refused).
fn baselines_text(all: &Designs) -> String {
    let mut s = String::new();
    match &all.pid {
        Err(why) => {
            let _ = writeln!(s, "\nPID: not designed: {why}");
        }
        Ok(pid) => {
            for (name, p) in [("vertical plane", &pid.0), ("horizontal plane", &pid.1)] {
                let (inner, rate) = match p.rate {
                    Some(_) => ("pitch", format!(", k_q {:.6} on q", p.k_rate)),
                    None => ("yaw rate", String::new()),
                };
                let _ = writeln!(
                    s,
                    "\nPID, {name} (cascade, inner {inner} loop at {:.4} rad/s, outer at {:.4} rad/s; T = {} s):",
                    p.inner_bandwidth_radps, p.outer_bandwidth_radps, p.dt
                );
                let _ = writeln!(
                    s,
                    "  reduced model: alpha_rate {:.6}, alpha_angle {:.6}, beta {:.6}; output rate per inner reference {:.6}",
                    p.model.alpha_rate, p.model.alpha_angle, p.model.beta, p.outer_plant_gain
                );
                let _ = writeln!(
                    s,
                    "  outer k_o {:.6}, k_i {:.6} (bound {:.4}, T_t {:.3} s); inner k_c {:.6} on the reference, k_m {:.6}{rate}",
                    p.k_outer, p.k_integral, p.inner_max, p.tracking_s, p.k_reference, p.k_inner,
                );
            }
        }
    }
    match &all.smc {
        Err(why) => {
            let _ = writeln!(s, "\nSMC: not designed: {why}");
        }
        Ok(smc) => {
            for (name, m) in [("vertical plane", &smc.0), ("horizontal plane", &smc.1)] {
                let _ = writeln!(
                    s,
                    "\nSMC, {name} (lambda {:.4} rad/s, k_d {:.4} 1/s, k_s {:.6}, boundary layer {:.6} rad/s{}; T = {} s)",
                    m.lambda_radps,
                    m.k_d,
                    m.k_s,
                    m.phi,
                    m.outer
                        .map(|(o, i)| format!("; depth PI k_o {o:.6}, k_i {i:.6}"))
                        .unwrap_or_default(),
                    m.dt
                );
            }
        }
    }
    s
}

/// Summary printed after a run.
pub fn summary_text(scn: &Scenario, controller: &str, s: &Summary, csv: &Path) -> String {
    let mut o = String::new();
    let _ = writeln!(o, "scenario:   {} ({})", scn.name, scn.source.display());
    let _ = writeln!(
        o,
        "vehicle:    {}{}",
        scn.vehicle.name,
        scn.vehicle.preset_label()
    );
    let _ = writeln!(o, "controller: {controller}");
    match &scn.guidance.limits {
        Some(l) => {
            let _ = writeln!(
                o,
                "shaping:    heading {:.2} deg/s, {:.3} deg/s^2, omega {:.2} rad/s; depth {:.3} m/s, {:.4} m/s^2, omega {:.2} rad/s (turn at 70 % rudder {:.2} deg/s, tau {:.1} s){}",
                l.heading_rate_max_radps.to_degrees(),
                l.heading_accel_max_radps2.to_degrees(),
                l.heading_omega_radps,
                l.depth_rate_max_mps,
                l.depth_accel_max_mps2,
                l.depth_omega_radps,
                l.turn_rate_radps.to_degrees(),
                l.turn_time_constant_s,
                if scn.guidance.feedforward { "; model feedforward" } else { "" }
            );
        }
        None => {
            let _ = writeln!(o, "shaping:    off (commands are steps)");
        }
    }
    if s.status.failed() {
        let _ = writeln!(
            o,
            "RUN FAILED: {}; the log ends at the last finite row and the figures below are those of t = {:.2} s",
            s.status, s.simulated_s
        );
    }
    if let Some(tb) = s.broached_at_s {
        let _ = writeln!(
            o,
            "BROACHED: above the surface at t = {tb:.2} s (min depth {:.3} m); the figures below include flight at the surface",
            s.min_depth_m
        );
    }
    if s.lost_control {
        events_block(
            &mut o,
            "LOST CONTROL: the vehicle left its envelope",
            "the figures below are not those of a controlled run",
            &s.envelope_violations,
            s.envelope_violations_more,
        );
    }
    if s.tracking_degraded {
        events_block(
            &mut o,
            "TRACKING DEGRADED: the vehicle was held off its command",
            "within the envelope, but not where it was sent",
            &s.tracking_events,
            s.tracking_events_more,
        );
    }
    if let Some(m) = &s.mission {
        match m.time_s {
            Some(t) => {
                let _ = writeln!(o, "mission:             complete at t = {t:.1} s");
            }
            None => {
                let _ = writeln!(
                    o,
                    "MISSION INCOMPLETE: the last waypoint was not reached in {:.1} s",
                    s.simulated_s
                );
            }
        }
        let _ = writeln!(
            o,
            "cross-track error:   rms {:.3} m, max {:.3} m, largest leg offset {:.3} m",
            m.cross_track_rms_m, m.cross_track_max_m, m.leg_offset_max_m
        );
    }
    let _ = writeln!(o, "final depth error:   {:+.4} m", s.final_depth_error_m);
    let _ = writeln!(
        o,
        "final heading error: {:+.4} deg",
        s.final_heading_error_deg
    );
    let _ = writeln!(o, "max fin angle:       {:.2} deg", s.max_fin_deg);
    let _ = writeln!(
        o,
        "max pitch, roll:     {:.2} deg, {:.2} deg",
        s.max_pitch_deg, s.max_roll_deg
    );
    let _ = writeln!(o, "min depth:           {:.3} m", s.min_depth_m);
    let pct = |n: usize| 100.0 * n as f64 / s.steps.max(1) as f64;
    let _ = writeln!(
        o,
        "saturated steps:     {} of {} ({:.1} %)",
        s.saturated_steps,
        s.steps,
        pct(s.saturated_steps)
    );
    let _ = writeln!(
        o,
        "rejected inputs:     {} steps ({:.1} %)",
        s.input_rejected_steps,
        pct(s.input_rejected_steps)
    );
    let _ = writeln!(
        o,
        "wall time:           {:.2} ms for {:.1} s simulated ({:.0}x real time)",
        s.wall_s * 1e3,
        s.simulated_s,
        s.real_time_factor
    );
    let _ = writeln!(o, "log:                 {}", csv.display());
    o
}

/// A summary's block of events: the title with their count, then the first five.
fn events_block(
    o: &mut String,
    title: &str,
    what: &str,
    events: &[xrudder::sim::runner::EnvelopeEvent],
    more: usize,
) {
    let n = events.len() + more;
    let _ = writeln!(
        o,
        "{title} ({n} event{}); {what}",
        if n == 1 { "" } else { "s" }
    );
    for e in events.iter().take(5) {
        let _ = writeln!(o, "  t = {:8.2} s  {} ({})", e.time_s, e.reason, e.detail);
    }
    if n > 5 {
        let _ = writeln!(o, "  ... {} more in metrics.json", n - 5);
    }
}
