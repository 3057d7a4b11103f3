//! State estimation: Kalman filters producing the plane states from the sensors.
//!
//! # One filter per plane
//!
//! The controllers are per plane (vertical `[w, q, θ, ζ]`, horizontal `[v, r, ψ]`, roll
//! `[p, φ]`), and each was designed on the linear plane model of
//! [`crate::vehicle::linearise::plane_models`]. The estimator runs one linear Kalman filter
//! ([`PlaneFilter`]) per plane on exactly those models, so the estimate is the state the
//! controller's design assumed, the filters stay small (4, 3 and 3 states) and a plane's
//! filter can be checked against its controller's model. The cross-coupling between the
//! planes (sway–roll through z_g, roll–yaw in turns, the nonlinear drag, the speed loss of
//! fin drag) is small near straight, level flight and is taken up by the process noise.
//!
//! # Model
//!
//! The plane models are about the trim point, so each filter works on deviations
//! `x − x_trim` with the input `δ − δ_trim` (δs for the vertical plane, δr horizontal, δp
//! roll). The vertical trim carries `w_trim` and `θ_trim`; depth ζ and heading ψ are absolute
//! (their trim value is 0), which is consistent because the models do not depend on ζ or ψ.
//! Prediction uses the zero-order-hold discretisation ([`crate::linalg::zoh`]) of
//! `(A, B)` over the control period, with the applied deflection held over the period:
//!
//! ```text
//! x⁻ = A_d x + B_d (δ − δ_trim),     P⁻ = A_d P A_dᵀ + Q_d
//! ```
//!
//! **Roll disturbance state.** The roll filter carries a third, internal state: a roll
//! angular-acceleration disturbance `d` (ṗ = … + d, ḋ = white), so its states are
//! `[p, φ, d]` and it outputs `[p, φ]`. The reason is the roll mode: stiff and lightly
//! damped (ω ≈ 9.3 rad/s, ζ ≈ 0.11 on the paper vehicle), while what the roll plane model
//! leaves out, the roll moment of the yaw rate in a turn (the `m z_g u r` Coriolis term) and
//! the sway–roll coupling of water disturbances, is slow. A slow moment holds a quasi-static
//! roll offset `φ = d/ω²` with `p ≈ 0`, which white noise on ṗ cannot represent: with only
//! `[p, φ]` the normalised φ error was 10–20 (biased estimate) or, with enough noise to follow
//! it, the gyro-p innovations fell to a third of their predicted size (tests/estimation.rs).
//! The disturbance state makes both consistent.
//!
//! **Cross-current state.** The plane models describe motion *through the water*, while the
//! DVL in bottom lock measures sway *over the ground*: in a current they differ by the
//! current's body-frame sway c. A filter that took the DVL's v for the model's v biased its
//! yaw-rate estimate by about 1°/s in a 0.2 m/s cross current (the model's N_v v moment was
//! "seen" without the matching ṙ). The horizontal filter therefore carries a fourth,
//! internal state c (a random walk, [`CURRENT_DRIFT_DENSITY`]): states `[v_r, r, ψ, c]`,
//! dynamics on v_r, DVL reading v_r + c, and it outputs the over-ground sway v_r + c, the
//! same quantity the controllers get with perfect sensing. The vertical plane needs no such
//! state (no vertical current; wave orbital velocities are fast and go to process noise).
//!
//! **Process noise.** A continuous white noise with diagonal density `Q_c` (the constants
//! below, squared and multiplied by [`EstimatorConfig::process_noise_scale`]), discretised
//! exactly by Van Loan's method, `Q_d = ∫₀^T e^{Aτ} Q_c e^{Aᵀτ} dτ`: white *accelerations*
//! on the dynamic states w, q, v, r, p, a random walk of the roll disturbance, and small
//! white rates on the kinematic states ζ, θ, ψ, φ:
//!
//! | noise on  | density                                                   |
//! |-----------|-----------------------------------------------------------|
//! | ẇ         | [`HEAVE_ACCEL_DENSITY`] = 0.01 m/s²/√Hz                    |
//! | q̇         | [`PITCH_ACCEL_DENSITY`] = 0.005 rad/s²/√Hz                 |
//! | v̇         | [`SWAY_ACCEL_DENSITY`] = 0.01 m/s²/√Hz                     |
//! | ṙ         | [`YAW_ACCEL_DENSITY`] = 0.005 rad/s²/√Hz                   |
//! | ṗ         | [`ROLL_ACCEL_DENSITY`] = 0.001 rad/s²/√Hz                  |
//! | ḋ (roll)  | [`ROLL_DISTURBANCE_DENSITY`] = 0.05 rad/s³/√Hz             |
//! | ζ̇         | [`DEPTH_RATE_DENSITY`] = 0.001 m/s/√Hz                     |
//! | θ̇, ψ̇, φ̇   | [`ANGLE_RATE_DENSITY`] = 0.0002 rad/s/√Hz                  |
//!
//! They were sized on the nonlinear paper vehicle (tests/estimation.rs): 30 min at 5 m and
//! 1.5 m/s, a depth and heading hold following ±0.5 m and ±10° command sines, water
//! turbulence of 1 cm/s (each NED component a Gauss–Markov process, τ = 5 s), typical
//! bias-free sensors, 10 Hz. There the time-averaged normalised innovation squared of every
//! channel is 0.81–1.02 and the mean squared normalised estimation error of every state
//! 0.56–1.52 (two seeds). In calm water (no turbulence) the filter is conservative (NIS
//! 0.77–0.99, normalised errors 0.4–1.0); at 2 cm/s turbulence it becomes optimistic (depth
//! 3.2): scale the noise with [`EstimatorConfig::process_noise_scale`] for rougher water.
//!
//! # Measurements
//!
//! Each state is measured directly (H is a unit row), except the DVL's sway, which reads
//! v_r + c (H = [1, 0, 0, 1]); one scalar update per reading that arrived (sequential scalar
//! updates equal the batch update, the channels being independent): vertical w (DVL),
//! q (gyro), θ (attitude), ζ (depth); horizontal v_r + c (DVL), r (gyro), ψ (heading); roll
//! p (gyro), φ (attitude). The heading innovation is wrapped to
//! (−π, π] and the estimate's ψ is kept continuous (it may leave (−π, π]; the controllers
//! wrap it against the reference). The covariance update is in Joseph form and P is
//! re-symmetrised after every step.
//!
//! The sensor biases are **not** estimated. The measurement-noise variance of a channel is
//! `R = noise_sigma² + bias_sigma²` ([`crate::navigation::sensors::Channel::variance`]), which keeps the
//! innovations' size right on average over bias draws but treats the bias as white: a
//! constant bias passes straight into the estimate, and the filter's covariance does not
//! include it (with biased sensors the normalised estimation errors are not ~1). With the
//! typical sensors the heading bias (σ 0.5°) is the visible one: the estimated heading is off
//! by the heading sensor's bias, so the vehicle holds a heading off by that much; likewise
//! depth (σ 1 cm), pitch and roll (σ 0.1°), and the gyro and DVL biases shift the rate and
//! velocity estimates. The bias drift is not in R either (it is slow: see
//! [`crate::navigation::sensors::SensorConfig::typical`]).
//!
//! # Perfect sensing
//!
//! With [`EstimatorConfig::perfect`] the filter gains are bypassed: each state takes its
//! reading as it arrives (ψ unwrapped onto the continuous estimate) and is predicted with the
//! model in between; the covariances are zero and no NIS is collected. With
//! [`crate::navigation::sensors::SensorConfig::perfect`] (every channel read at every step) the
//! estimator then returns the true plane states.
//!
//! # Layout
//!
//! `kalman.rs` holds the generic linear [`PlaneFilter`] (ZOH and Van Loan discretisation,
//! Joseph-form scalar updates), `planes.rs` the plane models as the filters see them (the
//! cross-current and roll-disturbance augmentations, model checks, trim values), `nis.rs`
//! the innovation statistics and `estimator.rs` the [`Estimator`] that runs the three
//! filters on the sensor readings; this file the noise densities, the options and the
//! errors.

use crate::navigation::sensors::SensorError;

mod estimator;
mod kalman;
mod nis;
mod planes;

pub use estimator::Estimator;
pub use kalman::PlaneFilter;
pub use nis::{NisChannel, NisStats};

/// Process-noise density of the heave acceleration ẇ, m/s²/√Hz.
pub const HEAVE_ACCEL_DENSITY: f64 = 0.01;
/// Process-noise density of the pitch angular acceleration q̇, rad/s²/√Hz.
pub const PITCH_ACCEL_DENSITY: f64 = 0.005;
/// Process-noise density of the sway acceleration v̇, m/s²/√Hz.
pub const SWAY_ACCEL_DENSITY: f64 = 0.01;
/// Process-noise density of the yaw angular acceleration ṙ, rad/s²/√Hz.
pub const YAW_ACCEL_DENSITY: f64 = 0.005;
/// Process-noise density of the roll angular acceleration ṗ, rad/s²/√Hz.
pub const ROLL_ACCEL_DENSITY: f64 = 0.001;
/// Process-noise density of the roll-moment disturbance state (a random walk), rad/s³/√Hz.
pub const ROLL_DISTURBANCE_DENSITY: f64 = 0.05;
/// Initial standard deviation of the roll-moment disturbance state, rad/s².
pub const ROLL_DISTURBANCE_INITIAL_SIGMA: f64 = 0.05;

/// Random-walk density of the cross-current sway state of the horizontal filter, m/s/√s.
pub const CURRENT_DRIFT_DENSITY: f64 = 0.005;

/// Initial standard deviation of the cross-current sway state, m/s.
pub const CURRENT_INITIAL_SIGMA: f64 = 0.3;
/// Process-noise density of the depth rate ζ̇, m/s/√Hz.
pub const DEPTH_RATE_DENSITY: f64 = 0.001;
/// Process-noise density of the angle rates θ̇, ψ̇, φ̇, rad/s/√Hz.
pub const ANGLE_RATE_DENSITY: f64 = 0.0002;

/// Options of the estimator.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct EstimatorConfig {
    /// Factor on the process-noise densities (default 1; ≥ 0).
    pub process_noise_scale: f64,
    /// Take the readings as exact (no filtering); meant for
    /// [`crate::navigation::sensors::SensorConfig::perfect`].
    pub perfect: bool,
}

impl Default for EstimatorConfig {
    fn default() -> Self {
        EstimatorConfig {
            process_noise_scale: 1.0,
            perfect: false,
        }
    }
}

impl EstimatorConfig {
    /// Check the fields: `process_noise_scale` finite and `≥ 0`.
    pub fn validate(&self) -> Result<(), EstimationError> {
        let s = self.process_noise_scale;
        if s.is_finite() && s >= 0.0 {
            Ok(())
        } else {
            Err(EstimationError::ProcessNoiseScale(s))
        }
    }
}

/// Why an estimator could not be built.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum EstimationError {
    /// The sensor configuration (which sets R) is invalid.
    #[error(transparent)]
    Sensors(#[from] SensorError),
    /// `process_noise_scale` is negative or not finite.
    #[error("estimator.process_noise_scale must be finite and >= 0, got {0}")]
    ProcessNoiseScale(f64),
    /// The control period is not positive and finite.
    #[error("estimator: the control period dt must be finite and > 0, got {0} s")]
    Period(f64),
    /// A plane model has the wrong shape or state layout, or non-finite entries.
    #[error("estimator: {plane} plane model: {reason}")]
    Model {
        /// `vertical`, `horizontal` or `roll`.
        plane: &'static str,
        /// What is wrong.
        reason: String,
    },
    /// The trim point has a non-finite entry.
    #[error("estimator: the trim point has a non-finite {what}")]
    Trim {
        /// Which entry.
        what: &'static str,
    },
    /// The initial state has a non-finite entry.
    #[error("estimator: the initial state has a non-finite entry at index {0}")]
    InitialState(usize),
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn config_is_checked() {
        let c = EstimatorConfig {
            process_noise_scale: -1.0,
            perfect: false,
        };
        assert_eq!(
            c.validate().unwrap_err().to_string(),
            "estimator.process_noise_scale must be finite and >= 0, got -1"
        );
        assert!(EstimatorConfig::default().validate().is_ok());
    }
}
