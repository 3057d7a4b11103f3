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

use nalgebra::{DMatrix, SMatrix, SVector, Vector2, Vector3, Vector4};
use xrudder_core::autopilot::{wrap_pi, Measurement};

use crate::linalg::zoh;
use crate::navigation::sensors::{Readings, SensorConfig, SensorError};
use crate::vehicle::linearise::{PlaneModel, PlaneModels};
use crate::vehicle::model::{State, IP, IPHI, IPSI, IQ, IR, ITHETA, IV, IW, IZ};
use crate::vehicle::trim::Trim;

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

/// A linear Kalman filter with `N` states and one scalar input:
/// `x⁺ = A_d x + B_d u + w`, `w ~ N(0, Q_d)`, measured one state at a time.
#[derive(Debug, Clone, PartialEq)]
pub struct PlaneFilter<const N: usize> {
    x: SVector<f64, N>,
    p: SMatrix<f64, N, N>,
    a_d: SMatrix<f64, N, N>,
    b_d: SVector<f64, N>,
    q_d: SMatrix<f64, N, N>,
}

impl<const N: usize> PlaneFilter<N> {
    /// A filter at estimate `x0` with covariance `p0` and the discrete model `(A_d, B_d, Q_d)`.
    pub fn new(
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
        a_d: SMatrix<f64, N, N>,
        b_d: SVector<f64, N>,
        q_d: SMatrix<f64, N, N>,
    ) -> Self {
        PlaneFilter {
            x: x0,
            p: symmetric(&p0),
            a_d,
            b_d,
            q_d: symmetric(&q_d),
        }
    }

    /// The filter of the continuous model `ẋ = A x + B u + w`, `E[w wᵀ] = diag(qc) δ(t−τ)`,
    /// sampled with a zero-order hold over `dt` (Van Loan for `Q_d`). `None` when the shapes
    /// do not match `N` or the discretisation is not finite.
    pub fn from_continuous(
        a: &DMatrix<f64>,
        b: &DMatrix<f64>,
        qc: &SVector<f64, N>,
        dt: f64,
        x0: SVector<f64, N>,
        p0: SMatrix<f64, N, N>,
    ) -> Option<Self> {
        if a.shape() != (N, N) || b.shape() != (N, 1) {
            return None;
        }
        let (ad, bd) = zoh(a, b, dt);
        let qd = van_loan(a, qc, dt);
        let a_d = SMatrix::<f64, N, N>::from_fn(|r, c| ad[(r, c)]);
        let b_d = SVector::<f64, N>::from_fn(|r, _| bd[(r, 0)]);
        let q_d = SMatrix::<f64, N, N>::from_fn(|r, c| qd[(r, c)]);
        let finite = a_d
            .iter()
            .chain(b_d.iter())
            .chain(q_d.iter())
            .all(|v| v.is_finite());
        finite.then(|| Self::new(x0, p0, a_d, b_d, q_d))
    }

    /// Time update with input `u` held over the period.
    pub fn predict(&mut self, u: f64) {
        self.x = self.a_d * self.x + self.b_d * u;
        self.p = symmetric(&(self.a_d * self.p * self.a_d.transpose() + self.q_d));
    }

    /// Measurement update with a direct reading `z` of state `index`, noise variance `r_var`;
    /// with `wrap` the innovation is wrapped to (−π, π]. Joseph-form covariance update.
    ///
    /// Returns the normalised innovation squared ν²/S, or `None` (and no update) when `index`
    /// is out of range, `z` or `r_var` is not finite or negative, or the innovation variance
    /// S is not positive (an exact estimate read by an exact sensor).
    pub fn update_scalar(&mut self, index: usize, z: f64, r_var: f64, wrap: bool) -> Option<f64> {
        if index >= N || !z.is_finite() || !r_var.is_finite() || r_var < 0.0 {
            return None;
        }
        let raw = z - self.x[index];
        let nu = if wrap { wrap_pi(raw) } else { raw };
        let s = self.p[(index, index)] + r_var;
        if !s.is_finite() || s <= 0.0 {
            return None;
        }
        let k: SVector<f64, N> = self.p.column(index) / s;
        self.x += k * nu;
        // I − K H with H = e_indexᵀ, and K R Kᵀ.
        let ikh = SMatrix::<f64, N, N>::from_fn(|r, c| {
            let id = if r == c { 1.0 } else { 0.0 };
            if c == index {
                id - k[r]
            } else {
                id
            }
        });
        let krk = SMatrix::<f64, N, N>::from_fn(|r, c| k[r] * k[c] * r_var);
        let p = ikh * self.p * ikh.transpose() + krk;
        self.p = symmetric(&p);
        Some(nu * nu / s)
    }

    /// One scalar update with a general measurement row: z = h·x + noise (variance `r_var`).
    /// Joseph form; returns the normalised innovation squared ν²/S, or `None` for bad input.
    pub fn update_row(&mut self, h: &SVector<f64, N>, z: f64, r_var: f64) -> Option<f64> {
        if !z.is_finite() || !r_var.is_finite() || r_var < 0.0 || !h.iter().all(|v| v.is_finite()) {
            return None;
        }
        let nu = z - h.dot(&self.x);
        let ph = self.p * h;
        let s = h.dot(&ph) + r_var;
        if !s.is_finite() || s <= 0.0 {
            return None;
        }
        let k = ph / s;
        self.x += k * nu;
        let ikh = SMatrix::<f64, N, N>::identity() - k * h.transpose();
        let p = ikh * self.p * ikh.transpose() + k * k.transpose() * r_var;
        self.p = symmetric(&p);
        Some(nu * nu / s)
    }

    /// Replace state `index` by `value` (no covariance change); ignored out of range.
    pub fn set_state(&mut self, index: usize, value: f64) {
        if index < N {
            self.x[index] = value;
        }
    }

    /// The estimate.
    pub fn state(&self) -> &SVector<f64, N> {
        &self.x
    }

    /// Its covariance.
    pub fn covariance(&self) -> &SMatrix<f64, N, N> {
        &self.p
    }

    /// The discrete model `(A_d, B_d, Q_d)`.
    pub fn model(&self) -> (&SMatrix<f64, N, N>, &SVector<f64, N>, &SMatrix<f64, N, N>) {
        (&self.a_d, &self.b_d, &self.q_d)
    }
}

/// `(M + Mᵀ)/2`.
fn symmetric<const N: usize>(m: &SMatrix<f64, N, N>) -> SMatrix<f64, N, N> {
    (m + m.transpose()) * 0.5
}

/// Van Loan: with `M = [[−A, Q_c], [0, Aᵀ]] T`, `e^M = [[·, E₁₂], [0, E₂₂]]`,
/// `A_d = E₂₂ᵀ` and `Q_d = A_d E₁₂`.
fn van_loan<const N: usize>(a: &DMatrix<f64>, qc: &SVector<f64, N>, dt: f64) -> DMatrix<f64> {
    let mut m = DMatrix::zeros(2 * N, 2 * N);
    m.view_mut((0, 0), (N, N)).copy_from(&(-a * dt));
    for i in 0..N {
        m[(i, N + i)] = qc[i] * dt;
    }
    m.view_mut((N, N), (N, N)).copy_from(&(a.transpose() * dt));
    let e = m.exp();
    let ad = e.view((N, N), (N, N)).transpose();
    let q = &ad * e.view((0, N), (N, N));
    (&q + q.transpose()) * 0.5
}

/// Running normalised-innovation-squared statistics of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct NisChannel {
    /// Number of updates.
    pub count: u64,
    /// Mean of ν²/S over them (0 when there were none); 1 for a consistent filter.
    pub mean: f64,
}

impl NisChannel {
    fn push(&mut self, v: f64) {
        self.count += 1;
        self.mean += (v - self.mean) / self.count as f64;
    }
}

/// NIS statistics per measured channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct NisStats {
    /// Depth (vertical ζ).
    pub depth: NisChannel,
    /// Attitude pitch (vertical θ).
    pub pitch: NisChannel,
    /// Attitude roll (roll φ).
    pub roll: NisChannel,
    /// Heading (horizontal ψ).
    pub heading: NisChannel,
    /// Gyro p (roll).
    pub gyro_p: NisChannel,
    /// Gyro q (vertical).
    pub gyro_q: NisChannel,
    /// Gyro r (horizontal).
    pub gyro_r: NisChannel,
    /// DVL v (horizontal).
    pub dvl_v: NisChannel,
    /// DVL w (vertical).
    pub dvl_w: NisChannel,
}

impl NisStats {
    /// The channels with their names.
    pub fn channels(&self) -> [(&'static str, NisChannel); 9] {
        [
            ("depth", self.depth),
            ("pitch", self.pitch),
            ("roll", self.roll),
            ("heading", self.heading),
            ("gyro_p", self.gyro_p),
            ("gyro_q", self.gyro_q),
            ("gyro_r", self.gyro_r),
            ("dvl_v", self.dvl_v),
            ("dvl_w", self.dvl_w),
        ]
    }
}

/// The three plane filters, fed by the sensors, producing the controllers' [`Measurement`].
#[derive(Debug, Clone)]
pub struct Estimator {
    vertical: PlaneFilter<4>,
    horizontal: PlaneFilter<4>,
    roll: PlaneFilter<3>,
    trim_v: Vector4<f64>,
    trim_h: Vector3<f64>,
    trim_r: Vector2<f64>,
    /// Trim virtual deflections [δr, δs, δp].
    u_trim: [f64; 3],
    /// R of depth, attitude, heading, gyro, DVL.
    r_depth: f64,
    r_attitude: f64,
    r_heading: f64,
    r_gyro: f64,
    r_dvl: f64,
    perfect: bool,
    started: bool,
    nis: NisStats,
}

/// `(A, B)` of the horizontal model augmented with the cross-current sway `c` as a random walk
/// (it does not enter the dynamics, only the DVL reading): `[[A, 0], [0, 0]]`, `[B; 0]`.
fn with_current_state(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut aa = DMatrix::zeros(n + 1, n + 1);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    let mut bb = DMatrix::zeros(n + 1, 1);
    bb.view_mut((0, 0), (n, 1)).copy_from(b);
    (aa, bb)
}

/// `(A, B)` of an n-state plane model whose first state is a rate, augmented with a
/// disturbance acceleration `d` on that rate (a random walk): `[[A, e₁], [0, 0]]`, `[B; 0]`.
fn with_rate_disturbance(a: &DMatrix<f64>, b: &DMatrix<f64>) -> (DMatrix<f64>, DMatrix<f64>) {
    let n = a.nrows();
    let mut aa = DMatrix::zeros(n + 1, n + 1);
    aa.view_mut((0, 0), (n, n)).copy_from(a);
    aa[(0, n)] = 1.0;
    let mut bb = DMatrix::zeros(n + 1, 1);
    bb.view_mut((0, 0), (n, 1)).copy_from(b);
    (aa, bb)
}

/// Check a plane model's shape, layout and entries.
fn check_model(
    m: &PlaneModel,
    plane: &'static str,
    indices: &[usize],
) -> Result<(), EstimationError> {
    let n = indices.len();
    let err = |reason: String| EstimationError::Model { plane, reason };
    if m.a.shape() != (n, n) || m.b.shape() != (n, 1) {
        return Err(err(format!(
            "expected A {n}×{n} and B {n}×1, got A {:?} and B {:?}",
            m.a.shape(),
            m.b.shape()
        )));
    }
    if m.indices != indices {
        return Err(err(format!(
            "expected the states at indices {indices:?} of the full state, got {:?}",
            m.indices
        )));
    }
    if !m.a.iter().chain(m.b.iter()).all(|v| v.is_finite()) {
        return Err(err("A or B has a non-finite entry".into()));
    }
    Ok(())
}

/// The trim value of full-state index `i` (depth and heading are absolute: 0).
fn trim_value(trim: &Trim, i: usize) -> f64 {
    match i {
        IZ | IPSI => 0.0,
        0..=5 => trim.eta[i],
        6..=11 => trim.nu[i - 6],
        _ => 0.0,
    }
}

impl Estimator {
    /// `models` from xrudder::vehicle::linearise::plane_models at the trim `trim`; `dt` the control
    /// period; `sensors` the sensor config (its noise sets R); the initial estimate from the
    /// true initial state `x0` (and P0 from the sensor noise).
    ///
    /// P0 is diagonal with each state's measurement variance R (as if initialised from one
    /// set of readings). The estimate is at the time of `x0`: the first [`Estimator::step`]
    /// is taken to be at that time too and only updates (no prediction).
    pub fn new(
        models: &PlaneModels,
        trim: &Trim,
        sensors: &SensorConfig,
        cfg: &EstimatorConfig,
        dt: f64,
        x0: &State,
    ) -> Result<Self, EstimationError> {
        sensors.validate()?;
        cfg.validate()?;
        if !(dt.is_finite() && dt > 0.0) {
            return Err(EstimationError::Period(dt));
        }
        if let Some(i) = x0.iter().position(|v| !v.is_finite()) {
            return Err(EstimationError::InitialState(i));
        }
        if !trim.eta.iter().chain(trim.nu.iter()).all(|v| v.is_finite()) {
            return Err(EstimationError::Trim {
                what: "pose or velocity",
            });
        }
        if !trim.virtual_deflection.iter().all(|v| v.is_finite()) {
            return Err(EstimationError::Trim {
                what: "virtual deflection",
            });
        }
        const V: [usize; 4] = [IW, IQ, ITHETA, IZ];
        const H: [usize; 3] = [IV, IR, IPSI];
        const R: [usize; 2] = [IP, IPHI];
        check_model(&models.vertical, "vertical", &V)?;
        check_model(&models.horizontal, "horizontal", &H)?;
        check_model(&models.roll, "roll", &R)?;

        let r_depth = sensors.depth.variance();
        let r_attitude = sensors.attitude.variance();
        let r_heading = sensors.heading.variance();
        let r_gyro = sensors.gyro.variance();
        let r_dvl = sensors.dvl.variance();

        let trim_v = Vector4::from_fn(|i, _| trim_value(trim, V[i]));
        let trim_h = Vector3::from_fn(|i, _| trim_value(trim, H[i]));
        let trim_r = Vector2::from_fn(|i, _| trim_value(trim, R[i]));
        let x0v = Vector4::from_fn(|i, _| x0[V[i]] - trim_v[i]);
        let x0h = Vector3::from_fn(|i, _| x0[H[i]] - trim_h[i]);
        let x0r = Vector2::from_fn(|i, _| x0[R[i]] - trim_r[i]);

        let (s, perfect) = (cfg.process_noise_scale, cfg.perfect);
        // Perfect sensing: no noise anywhere, the covariance stays zero.
        let k = if perfect { 0.0 } else { 1.0 };
        let sq = |d: f64| k * s * d * d;
        let qv = Vector4::new(
            sq(HEAVE_ACCEL_DENSITY),
            sq(PITCH_ACCEL_DENSITY),
            sq(ANGLE_RATE_DENSITY),
            sq(DEPTH_RATE_DENSITY),
        );
        let qh = Vector4::new(
            sq(SWAY_ACCEL_DENSITY),
            sq(YAW_ACCEL_DENSITY),
            sq(ANGLE_RATE_DENSITY),
            sq(CURRENT_DRIFT_DENSITY),
        );
        let qr = Vector3::new(
            sq(ROLL_ACCEL_DENSITY),
            sq(ANGLE_RATE_DENSITY),
            sq(ROLL_DISTURBANCE_DENSITY),
        );
        let p0v = SMatrix::<f64, 4, 4>::from_diagonal(
            &(Vector4::new(r_dvl, r_gyro, r_attitude, r_depth) * k),
        );
        let c0 = CURRENT_INITIAL_SIGMA;
        let p0h = SMatrix::<f64, 4, 4>::from_diagonal(
            &(Vector4::new(r_dvl + c0 * c0, r_gyro, r_heading, c0 * c0) * k),
        );
        // The initial over-ground sway is taken as sway through the water (c = 0, uncertain).
        let x0h = Vector4::new(x0h[0], x0h[1], x0h[2], 0.0);
        let (ah, bh) = with_current_state(&models.horizontal.a, &models.horizontal.b);
        let d0 = ROLL_DISTURBANCE_INITIAL_SIGMA;
        let p0r =
            SMatrix::<f64, 3, 3>::from_diagonal(&(Vector3::new(r_gyro, r_attitude, d0 * d0) * k));
        let x0r = Vector3::new(x0r[0], x0r[1], 0.0);
        let (ar, br) = with_rate_disturbance(&models.roll.a, &models.roll.b);

        let disc_err = |plane: &'static str| EstimationError::Model {
            plane,
            reason: format!("the discretisation over dt = {dt} s is not finite"),
        };
        let m = models;
        let vertical =
            PlaneFilter::from_continuous(&m.vertical.a, &m.vertical.b, &qv, dt, x0v, p0v)
                .ok_or_else(|| disc_err("vertical"))?;
        let horizontal = PlaneFilter::from_continuous(&ah, &bh, &qh, dt, x0h, p0h)
            .ok_or_else(|| disc_err("horizontal"))?;
        let roll = PlaneFilter::from_continuous(&ar, &br, &qr, dt, x0r, p0r)
            .ok_or_else(|| disc_err("roll"))?;
        Ok(Estimator {
            vertical,
            horizontal,
            roll,
            trim_v,
            trim_h,
            trim_r,
            u_trim: trim.virtual_deflection,
            r_depth,
            r_attitude,
            r_heading,
            r_gyro,
            r_dvl,
            perfect,
            started: false,
            nis: NisStats::default(),
        })
    }

    /// One control step: predict with last step's applied virtual deflections [δr, δs, δp]
    /// (rad), then update with the readings. Returns the plane states for the controllers.
    ///
    /// `applied` is what the fins delivered over the last period (e.g. the allocation's
    /// `delivered`), absolute (the trim deflections are subtracted here); a non-finite entry
    /// counts as the trim deflection. The first call after [`Estimator::new`] does not
    /// predict (the estimate is already at the time of the first readings).
    pub fn step(&mut self, applied: [f64; 3], readings: &Readings) -> Measurement {
        if self.started {
            let du = |i: usize| {
                let d = applied[i] - self.u_trim[i];
                if d.is_finite() {
                    d
                } else {
                    0.0
                }
            };
            let (dr, ds, dp) = (du(0), du(1), du(2));
            self.vertical.predict(ds);
            self.horizontal.predict(dr);
            self.roll.predict(dp);
        }
        self.started = true;
        let perfect = self.perfect;
        let nis = &mut self.nis;
        if let Some(z) = readings.depth_m {
            update(
                &mut self.vertical,
                perfect,
                3,
                z - self.trim_v[3],
                self.r_depth,
                false,
                &mut nis.depth,
            );
        }
        if let Some([phi, theta]) = readings.roll_pitch_rad {
            update(
                &mut self.vertical,
                perfect,
                2,
                theta - self.trim_v[2],
                self.r_attitude,
                false,
                &mut nis.pitch,
            );
            update(
                &mut self.roll,
                perfect,
                1,
                phi - self.trim_r[1],
                self.r_attitude,
                false,
                &mut nis.roll,
            );
        }
        if let Some(psi) = readings.heading_rad {
            update(
                &mut self.horizontal,
                perfect,
                2,
                psi - self.trim_h[2],
                self.r_heading,
                true,
                &mut nis.heading,
            );
        }
        if let Some([p, q, r]) = readings.rates_radps {
            update(
                &mut self.vertical,
                perfect,
                1,
                q - self.trim_v[1],
                self.r_gyro,
                false,
                &mut nis.gyro_q,
            );
            update(
                &mut self.horizontal,
                perfect,
                1,
                r - self.trim_h[1],
                self.r_gyro,
                false,
                &mut nis.gyro_r,
            );
            update(
                &mut self.roll,
                perfect,
                0,
                p - self.trim_r[0],
                self.r_gyro,
                false,
                &mut nis.gyro_p,
            );
        }
        if let Some([_u, v, w]) = readings.velocity_mps {
            update(
                &mut self.vertical,
                perfect,
                0,
                w - self.trim_v[0],
                self.r_dvl,
                false,
                &mut nis.dvl_w,
            );
            // Over-ground sway: v_r + c.
            let z = v - self.trim_h[0];
            if perfect {
                if z.is_finite() {
                    self.horizontal.set_state(0, z);
                    self.horizontal.set_state(3, 0.0);
                }
            } else if let Some(n) =
                self.horizontal
                    .update_row(&Vector4::new(1.0, 0.0, 0.0, 1.0), z, self.r_dvl)
            {
                nis.dvl_v.push(n);
            }
        }
        self.measurement()
    }

    /// The current estimate as the controllers' plane states (trim added back).
    pub fn measurement(&self) -> Measurement {
        Measurement {
            vertical: self.trim_v + self.vertical.state(),
            horizontal: {
                let x = self.horizontal.state();
                self.trim_h + Vector3::new(x[0] + x[3], x[1], x[2])
            },
            roll: self.trim_r + self.roll.state().fixed_rows::<2>(0),
        }
    }

    /// Running NIS statistics per measured channel (not collected with perfect sensing).
    pub fn nis(&self) -> &NisStats {
        &self.nis
    }

    /// The diagonals of the three covariances: vertical `[w, q, θ, ζ]`, horizontal
    /// `[v, r, ψ]`, roll `[p, φ]`.
    pub fn covariance_diagonals(&self) -> ([f64; 4], [f64; 3], [f64; 2]) {
        let d = |p: &[f64], n: usize, i: usize| p[i * n + i];

        let (v, h, r) = (
            self.vertical.covariance().as_slice(),
            self.horizontal.covariance().as_slice(),
            self.roll.covariance().as_slice(),
        );
        (
            [d(v, 4, 0), d(v, 4, 1), d(v, 4, 2), d(v, 4, 3)],
            // Variance of the output v_r + c.
            [
                d(h, 4, 0) + d(h, 4, 3) + 2.0 * h[3 * 4],
                d(h, 4, 1),
                d(h, 4, 2),
            ],
            [d(r, 3, 0), d(r, 3, 1)],
        )
    }

    /// The vertical, horizontal and roll filters (deviation states; the horizontal filter's
    /// fourth state is the cross-current sway, m/s, the roll filter's third the
    /// roll-acceleration disturbance, rad/s²).
    pub fn filters(&self) -> (&PlaneFilter<4>, &PlaneFilter<4>, &PlaneFilter<3>) {
        (&self.vertical, &self.horizontal, &self.roll)
    }
}

/// One scalar update of `f` (deviation reading `z` of state `i`), or with `perfect` the
/// reading taken as the state (ψ unwrapped onto the estimate with `wrap`).
#[allow(clippy::too_many_arguments)]
fn update<const N: usize>(
    f: &mut PlaneFilter<N>,
    perfect: bool,
    i: usize,
    z: f64,
    r: f64,
    wrap: bool,
    nis: &mut NisChannel,
) {
    if perfect {
        if z.is_finite() {
            let x = f.state()[i];
            f.set_state(i, if wrap { x + wrap_pi(z - x) } else { z });
        }
    } else if let Some(v) = f.update_scalar(i, z, r, wrap) {
        nis.push(v);
    }
}

/// The full-state indices of the estimated plane states, in [`Measurement`] order.
pub const ESTIMATED_INDICES: ([usize; 4], [usize; 3], [usize; 2]) =
    ([IW, IQ, ITHETA, IZ], [IV, IR, IPSI], [IP, IPHI]);

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::{Matrix2, Vector2};

    fn integrator_filter(q: f64, r0: f64) -> PlaneFilter<2> {
        // ẋ1 = x2, ẋ2 = u + w.
        let a = DMatrix::from_row_slice(2, 2, &[0.0, 1.0, 0.0, 0.0]);
        let b = DMatrix::from_row_slice(2, 1, &[0.0, 1.0]);
        PlaneFilter::from_continuous(
            &a,
            &b,
            &Vector2::new(0.0, q),
            0.1,
            Vector2::zeros(),
            Matrix2::identity() * r0,
        )
        .unwrap()
    }

    #[test]
    fn van_loan_matches_the_double_integrator_formula() {
        // Q_d = q [[T³/3, T²/2], [T²/2, T]].
        let f = integrator_filter(2.0, 1.0);
        let (ad, bd, qd) = f.model();
        let t = 0.1;
        assert!((ad[(0, 1)] - t).abs() < 1e-14 && (bd[0] - t * t / 2.0).abs() < 1e-14);
        assert!((qd[(0, 0)] - 2.0 * t.powi(3) / 3.0).abs() < 1e-14);
        assert!((qd[(0, 1)] - 2.0 * t * t / 2.0).abs() < 1e-14);
        assert!((qd[(1, 0)] - qd[(0, 1)]).abs() == 0.0);
        assert!((qd[(1, 1)] - 2.0 * t).abs() < 1e-14);
    }

    #[test]
    fn scalar_update_matches_the_textbook_gain() {
        let mut f = integrator_filter(1.0, 1.0);
        f.predict(0.5);
        let p = *f.covariance();
        let x = *f.state();
        let r = 0.25;
        let nis = f.update_scalar(0, 1.0, r, false).unwrap();
        let s = p[(0, 0)] + r;
        let k = p.column(0) / s;
        let nu = 1.0 - x[0];
        assert!((nis - nu * nu / s).abs() < 1e-15);
        assert!((f.state() - (x + k * nu)).norm() < 1e-15);
        let p_std = p - k * p.row(0);
        assert!((f.covariance() - p_std).norm() < 1e-14);
        assert_eq!(f.covariance(), &f.covariance().transpose());
    }

    #[test]
    fn wrapped_update_uses_the_short_way_round() {
        let mut f = integrator_filter(1.0, 1.0);
        f.set_state(0, 3.1);
        let nis = f.update_scalar(0, -3.1, 1.0, true).unwrap();
        // Innovation 2π − 6.2 = 0.0832, not −6.2.
        let nu = 2.0 * core::f64::consts::PI - 6.2;
        assert!((nis - nu * nu / 2.0).abs() < 1e-12);
        assert!(f.state()[0] > 3.1);
    }

    #[test]
    fn bad_inputs_are_ignored() {
        let mut f = integrator_filter(1.0, 0.0);
        assert_eq!(f.update_scalar(2, 1.0, 1.0, false), None);
        assert_eq!(f.update_scalar(0, f64::NAN, 1.0, false), None);
        assert_eq!(f.update_scalar(0, 1.0, -1.0, false), None);
        // P = 0 and R = 0: S = 0, no update.
        assert_eq!(f.update_scalar(0, 1.0, 0.0, false), None);
        assert_eq!(f.state()[0], 0.0);
    }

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
