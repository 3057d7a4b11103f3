//! LQR design of the three plane laws from a vehicle (math.md section 2): linearise at trim,
//! Bryson weights from the vehicle (or scenario) file, K = lqr(A, B, Q, R).

use nalgebra::{DMatrix, SVector};
use xrudder_core::plane::LqrGains;

use crate::error::{Error, Result};
use crate::linalg::{bryson, lqr, LqrSolution};
use crate::vehicle::linearise::{plane_models, PlaneModel};
use crate::vehicle::params::{ControllerWeights, PlaneWeights, Vehicle};
use crate::vehicle::trim::{trim, Trim};

/// One plane's LQR design.
#[derive(Debug, Clone)]
pub struct PlaneDesign {
    /// The linear model it was designed on.
    pub model: PlaneModel,
    /// State weight Q.
    pub q: DMatrix<f64>,
    /// Input weight R (scalar).
    pub r: f64,
    /// K, S, closed-loop eigenvalues, Riccati residual.
    pub lqr: LqrSolution,
    /// Plane state at trim.
    pub x_trim: Vec<f64>,
    /// Virtual deflection at trim, rad.
    pub u_trim: f64,
    /// Command limit, rad.
    pub u_max: f64,
}

impl PlaneDesign {
    fn gains<const N: usize>(&self, output: Option<usize>) -> LqrGains<N> {
        LqrGains {
            k: SVector::<f64, N>::from_fn(|i, _| self.lqr.k[(0, i)]),
            x_trim: SVector::<f64, N>::from_fn(|i, _| self.x_trim[i]),
            u_trim: self.u_trim,
            u_max: self.u_max,
            output,
        }
    }
}

/// The autopilot's design: trim point and the three planes.
#[derive(Debug, Clone)]
pub struct LqrDesign {
    /// Operating point.
    pub trim: Trim,
    /// Depth plane [w, q, θ, ζ] / δs.
    pub vertical: PlaneDesign,
    /// Heading plane [v, r, ψ] / δr.
    pub horizontal: PlaneDesign,
    /// Roll [p, φ] / δp.
    pub roll: PlaneDesign,
}

impl LqrDesign {
    /// Gains of the depth law (output ζ, index 3).
    pub fn vertical_gains(&self) -> LqrGains<4> {
        self.vertical.gains(Some(3))
    }
    /// Gains of the heading law (output ψ, index 2).
    pub fn horizontal_gains(&self) -> LqrGains<3> {
        self.horizontal.gains(Some(2))
    }
    /// Gains of the roll regulator.
    pub fn roll_gains(&self) -> LqrGains<2> {
        self.roll.gains(None)
    }
}

fn plane(
    name: &str,
    model: PlaneModel,
    w: &PlaneWeights,
    x_trim: Vec<f64>,
    u_trim: f64,
    u_max: f64,
) -> Result<PlaneDesign> {
    let ctx = |error| Error::Design {
        context: format!("{name} LQR"),
        error,
    };
    let q = bryson(w.maxima()).map_err(ctx)?;
    let r = 1.0 / (w.input_max * w.input_max);
    let sol = lqr(&model.a, &model.b, &q, &DMatrix::from_element(1, 1, r)).map_err(ctx)?;
    Ok(PlaneDesign {
        model,
        q,
        r,
        lqr: sol,
        x_trim,
        u_trim,
        u_max,
    })
}

/// Design the LQR autopilot of `veh` with weights `weights` (usually `veh.controller`).
pub fn design_lqr(veh: &Vehicle, weights: &ControllerWeights) -> Result<LqrDesign> {
    let t = trim(veh)?;
    let pm = plane_models(veh, &t);
    let u_max = veh.fins.max_rad;
    let vd = plane(
        "vertical-plane",
        pm.vertical,
        &weights.vertical,
        vec![t.nu[2], t.nu[4], t.eta[4], 0.0],
        t.virtual_deflection[1],
        u_max,
    )?;
    let hd = plane(
        "horizontal-plane",
        pm.horizontal,
        &weights.horizontal,
        vec![0.0, 0.0, 0.0],
        t.virtual_deflection[0],
        u_max,
    )?;
    let rd = plane(
        "roll",
        pm.roll,
        &weights.roll,
        vec![0.0, 0.0],
        t.virtual_deflection[2],
        u_max,
    )?;
    Ok(LqrDesign {
        trim: t,
        vertical: vd,
        horizontal: hd,
        roll: rd,
    })
}

/// The LQR autopilot of a design: three [`LqrPlane`](xrudder_core::plane::LqrPlane) laws and
/// the vehicle's pseudo-inverse allocator (depth before heading under saturation).
pub fn lqr_autopilot(
    design: &LqrDesign,
    veh: &Vehicle,
) -> xrudder_core::autopilot::Autopilot<
    xrudder_core::plane::LqrPlane<4>,
    xrudder_core::plane::LqrPlane<3>,
    xrudder_core::plane::LqrPlane<2>,
> {
    use xrudder_core::plane::LqrPlane;
    xrudder_core::autopilot::Autopilot::new(
        LqrPlane::new(design.vertical_gains()),
        LqrPlane::new(design.horizontal_gains()),
        LqrPlane::new(design.roll_gains()),
        veh.allocator(),
    )
}
