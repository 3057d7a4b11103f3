//! The model feedforward (`guidance::feedforward`, docs/guidance.md "Model feedforward") as
//! each plane law takes it (`PlaneController::update_reference`), on the paper vehicle's
//! designs: without feedforward a law is what it was, bit for bit; with it, the LQR at the
//! reference state commands exactly the feedforward deflection, and L1AC and MRAC add
//! K x_d + δ_d to their command and nothing else.

mod common;

use nalgebra::{Vector3, Vector4};
use xrudder::design::lqr::feedforward;
use xrudder_core::guidance::feedforward::PlaneFeedforward;
use xrudder_core::guidance::shaping::Shaped;
use xrudder_core::l1::L1Plane;
use xrudder_core::mrac::MracPlane;
use xrudder_core::plane::{LqrPlane, PlaneController};

/// A shaped reference in a 10°/s starboard turn and a 0.2 m/s dive, both accelerating.
fn shaped() -> Shaped {
    Shaped {
        depth_m: 6.0,
        depth_rate_mps: 0.2,
        heading_rad: 0.5,
        heading_rate_radps: 10f64.to_radians(),
        heading_accel_radps2: 2f64.to_radians(),
        pitch_rad: -0.13,
        depth_accel_mps2: 0.02,
        ..Shaped::default()
    }
}

#[test]
fn each_law_takes_the_feedforward_as_it_is_documented() {
    let d = common::designs("paper-corrected");
    let ff = feedforward(&d.lqr).expect("the paper vehicle's planes hold a turn and a dive");
    let sh = shaped();
    let (fv, fh) = (ff.vertical(&sh), ff.horizontal(&sh));
    // The linear planes are satisfied: v̇ = 0, ṙ = ṙ_d; ẇ = 0, q̇ = 0, ζ̇ = ζ̇_d (rounding:
    // measured below 1e-16).
    let (h, v) = (&d.lqr.horizontal.model, &d.lqr.vertical.model);
    let dh =
        |i: usize| (0..3).map(|j| h.a[(i, j)] * fh.state[j]).sum::<f64>() + h.b[(i, 0)] * fh.input;
    let dv =
        |i: usize| (0..4).map(|j| v.a[(i, j)] * fv.state[j]).sum::<f64>() + v.b[(i, 0)] * fv.input;
    assert!(dh(0).abs() < 1e-14 && (dh(1) - sh.heading_accel_radps2).abs() < 1e-14);
    assert!(dv(0).abs() < 1e-14 && dv(1).abs() < 1e-14);
    assert!((dv(3) - sh.depth_rate_mps).abs() < 1e-14);
    // A starboard turn needs negative rudder on this vehicle (N_δ < 0), a dive positive
    // stern plane and a nose-down pitch.
    assert!(fh.input < 0.0, "{}", fh.input);
    assert!(
        fv.input > 0.0 && fv.state[2] < 0.0,
        "{} {}",
        fv.input,
        fv.state[2]
    );

    // LQR: at x = x_trim + x_d with the output on its reference, the command is u_trim + δ_d.
    let g = d.lqr.horizontal_gains();
    let mut lqr = LqrPlane::new(g);
    let x = g.x_trim + fh.state + Vector3::new(0.0, 0.0, sh.heading_rad);
    let u = lqr.update_reference(&x, sh.heading_rad, &fh);
    assert!((u - (g.u_trim + fh.input)).abs() < 1e-15, "{u}");
    // Zero feedforward deflection is update_tracking, bit for bit.
    let mut a = LqrPlane::new(g);
    let mut b = LqrPlane::new(g);
    let state_only = PlaneFeedforward {
        input: 0.0,
        model_input: 0.0,
        ..fh
    };
    assert_eq!(
        a.update_reference(&x, 0.3, &state_only).to_bits(),
        b.update_tracking(&x, 0.3, &fh.state).to_bits()
    );

    // L1AC and MRAC: the first step with the feedforward is the step without it plus
    // K x_d + δ_d (x_d without its output component); with none, the step is `update`'s.
    let xv = d.lqr.vertical.x_trim.clone();
    let xm = Vector4::new(xv[0] + 0.01, xv[1], xv[2] - 0.02, 5.5);
    let gl = d.l1.0.gains::<4>(&d.lqr.vertical);
    let gm = d.mrac.0.gains::<4>(&d.lqr.vertical);
    let mut xd = fv.state;
    xd[3] = 0.0;
    let extra = gl.k.dot(&xd) + fv.input;
    assert!(extra.abs() > 1e-3, "a feedforward that matters: {extra}");
    let (mut p, mut q, mut r) = (L1Plane::new(gl), L1Plane::new(gl), L1Plane::new(gl));
    let with = p.update_reference(&xm, 6.0, &fv);
    let without = q.update(&xm, 6.0);
    let zero = r.update_reference(&xm, 6.0, &PlaneFeedforward::zero());
    assert_eq!(zero.to_bits(), without.to_bits());
    let lim = gl.u_max;
    assert!(
        (with - (without + extra).clamp(-lim, lim)).abs() < 1e-15,
        "{with} {without} {extra}"
    );
    let (mut p, mut q) = (MracPlane::new(gm), MracPlane::new(gm));
    let with = p.update_reference(&xm, 6.0, &fv);
    let without = q.update(&xm, 6.0);
    let extra = gm.k.dot(&xd) + fv.input;
    assert!(
        (with - (without + extra).clamp(-lim, lim)).abs() < 1e-15,
        "{with} {without} {extra}"
    );
    // Non-finite feedforward is rejected like a non-finite measurement: the last command held.
    let bad = PlaneFeedforward {
        input: f64::NAN,
        ..fv
    };
    let held = p.update_reference(&xm, 6.0, &bad);
    assert_eq!(held, with);
    assert!(p.status().input_rejected);
}

#[test]
fn the_fitted_map_passes_through_the_vehicle_s_own_steady_turn() {
    // REMUS 100: Prestero's linear set is spiral-unstable at trim, so the linear map holds
    // its 70 % turn with rudder of the opposite sign; the LQR's fitted map gives exactly the
    // rudder of that turn.
    let scn = common::scenario("remus-depth-heading.toml", None);
    let lim = scn.guidance.limits.expect("shaping on");
    let turn = lim.steady_turn.expect("REMUS settles into its 70 % turn");
    let d = xrudder::sim::controllers::design_scenario(&scn).expect("designs");
    let lin = feedforward(&d.lqr).expect("linear map");
    let fit = lin.with_steady_turn(turn.rate, turn.velocity_mps, turn.deflection_rad);
    let at = Shaped {
        heading_rate_radps: turn.rate,
        ..Shaped::default()
    };
    let (l, f) = (lin.horizontal(&at), fit.horizontal(&at));
    assert!(
        (f.input - turn.deflection_rad).abs() < 1e-12,
        "{} {}",
        f.input,
        turn.deflection_rad
    );
    // Measured: the linear map asks for −9.81° where the turn takes +9.52°.
    assert!(f.input > 0.16 && l.input < -0.16, "{} {}", l.input, f.input);
    assert_eq!(f.model_input, l.input);
}
