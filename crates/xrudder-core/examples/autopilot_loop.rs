//! The online autopilot step in a loop, as on the vehicle: three LQR plane laws and the
//! X-rudder allocation built from plain gain structs, stepped at 10 Hz against a toy plant
//! (the paper's linear Table 1 plane models, literal preset). The step itself runs on the
//! stack and allocates nothing; only the printing here uses `std`.
//!
//! ```sh
//! cargo run -p xrudder-core --example autopilot_loop
//! ```
//!
//! The gains are the LQR test vectors of the README (Bryson weights on the literal Table 1);
//! on the vehicle they come from `xrudder::design` as the same structs.

use nalgebra::{SMatrix, SVector, Vector2, Vector3, Vector4};
use xrudder_core::allocation::Allocator;
use xrudder_core::autopilot::{Autopilot, Measurement, Reference};
use xrudder_core::plane::{LqrGains, LqrPlane};

/// Controller period and plant integration step, s.
const T: f64 = 0.1;
const H: f64 = 0.01;

fn main() {
    let max = 25f64.to_radians();
    let vertical = LqrPlane::new(LqrGains {
        k: Vector4::new(-0.994972, 0.473876, 0.738647, -0.872665),
        x_trim: Vector4::zeros(),
        u_trim: 0.0,
        u_max: max,
        output: Some(3),
    });
    let horizontal = LqrPlane::new(LqrGains {
        k: Vector3::new(0.210865, -2.197568, -0.833333),
        x_trim: Vector3::zeros(),
        u_trim: 0.0,
        u_max: max,
        output: Some(2),
    });
    // A small roll damper for the toy roll model below.
    let roll = LqrPlane::new(LqrGains {
        k: Vector2::new(0.2, 0.3),
        x_trim: Vector2::zeros(),
        u_trim: 0.0,
        u_max: 5f64.to_radians(),
        output: None,
    });
    let allocator = Allocator::x_rudder(max).expect("valid fin limit");
    let mut ap = Autopilot::new(vertical, horizontal, roll, allocator);

    // Toy plant: Table 1 (literal) vertical [w, q, θ, ζ] and horizontal [v, r, ψ] models and
    // a restoring roll model [p, φ], each driven by its delivered virtual deflection.
    let av = SMatrix::<f64, 4, 4>::from_row_slice(&[
        -0.4726, 0.3474, 0.0482, 0.0, //
        0.5906, -0.4762, -1.7362, 0.0, //
        0.0, 1.0, 0.0, 0.0, //
        1.0, 0.0, -1.543, 0.0,
    ]);
    let bv = Vector4::new(-0.2032, -0.1143, 0.0, 0.0);
    let ah = SMatrix::<f64, 3, 3>::from_row_slice(&[
        -0.4726, -0.3642, 0.0, //
        0.5906, -0.4818, 0.0, //
        0.0, 1.0, 0.0,
    ]);
    let bh = Vector3::new(-0.3374, -4.7209, 0.0);
    let ar = SMatrix::<f64, 2, 2>::from_row_slice(&[-1.0, -3.0, 1.0, 0.0]);
    let br = Vector2::new(10.0, 0.0);

    let mut xv = Vector4::new(0.0, 0.0, 0.0, 5.0);
    let mut xh = Vector3::zeros();
    let mut xr = Vector2::new(0.0, 2f64.to_radians());
    println!("   t [s]   depth [m]   heading [deg]   roll [deg]   fins [deg]");
    for k in 0..=600 {
        let t = k as f64 * T;
        // 1 m deeper at t = 5 s, 30° to starboard at t = 20 s.
        let r = Reference {
            depth_m: if t >= 5.0 { 6.0 } else { 5.0 },
            heading_rad: if t >= 20.0 { 30f64.to_radians() } else { 0.0 },
        };
        let m = Measurement {
            vertical: xv,
            horizontal: xh,
            roll: xr,
        };
        let cmd = ap.update(&m, &r);
        if k % 100 == 0 {
            let f = cmd.allocation.fins.map(f64::to_degrees);
            println!(
                "{t:8.1} {:11.3} {:15.2} {:12.3}   [{:.1}, {:.1}, {:.1}, {:.1}]",
                xv[3],
                xh[2].to_degrees(),
                xr[1].to_degrees(),
                f[0],
                f[1],
                f[2],
                f[3]
            );
        }
        let d = cmd.allocation.delivered;
        for _ in 0..(T / H).round() as usize {
            xv = euler(&av, &bv, &xv, d.stern);
            xh = euler(&ah, &bh, &xh, d.rudder);
            xr = euler(&ar, &br, &xr, d.roll);
        }
    }
    let s = ap.status();
    println!(
        "saturated: vertical {}, horizontal {}; measurement rejected: {}",
        s.vertical.saturated, s.horizontal.saturated, s.measurement_rejected
    );
}

/// One forward-Euler step of ẋ = A x + B u over `H`.
fn euler<const N: usize>(
    a: &SMatrix<f64, N, N>,
    b: &SVector<f64, N>,
    x: &SVector<f64, N>,
    u: f64,
) -> SVector<f64, N> {
    x + (a * x + b * u) * H
}
