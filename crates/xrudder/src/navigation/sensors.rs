//! Sensor models: depth, AHRS, gyro and DVL with noise, bias and bias drift.
//!
//! The paper's vehicle carries an IMU/AHRS (roll, pitch, heading and body rates), a Doppler
//! velocity log (body velocity over ground) and a pressure (depth) sensor. Every channel
//! ([`Channel`]) is modelled as
//!
//! ```text
//! y_k = x(t_k) + b(t_k) + σ_n · n_k,          n_k ~ N(0, 1) white
//! b(0) ~ N(0, σ_b²)                           (constant initial bias, drawn once)
//! b(t_k) = b(t_{k−1}) + σ_d √(t_k − t_{k−1}) · m_k,   m_k ~ N(0, 1)   (bias random walk)
//! ```
//!
//! with its own update rate: a channel produces a reading at the sample times `k / rate_hz`
//! (k = 0, 1, …), i.e. at the first call of [`Sensors::sample`] at or after such a time. A
//! multi-axis channel (attitude: roll and pitch; gyro: p, q, r; DVL: u, v, w) has an
//! independent bias, drift and noise per axis.
//!
//! # Reproducibility
//!
//! Everything random is drawn from ChaCha8 streams seeded from one `u64` (one stream per
//! channel, so a channel's noise does not depend on how often the other channels are
//! sampled). The Gaussian samples are Box–Muller transforms of the uniform 53-bit samples,
//! with a logarithm, sine and cosine written here in plain IEEE-754 arithmetic (+, −, ×, ÷
//! and `sqrt`, all correctly rounded) instead of the platform's `libm`, whose last bit may
//! differ between systems: the same seed gives bit-identical readings on any machine.

use rand_chacha::ChaCha8Rng;
use xrudder_core::autopilot::wrap_pi;

use crate::vehicle::model::{State, IP, IPHI, IPSI, IQ, IR, ITHETA, IU, IV, IW, IZ};

/// One sensor channel: update rate, white noise, initial bias and bias random walk.
///
/// The units are those of the measured quantity (m, rad, rad/s or m/s).
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct Channel {
    /// Update rate, Hz (> 0): samples at `k / rate_hz`.
    pub rate_hz: f64,
    /// Standard deviation of the white noise of one sample (≥ 0).
    pub noise_sigma: f64,
    /// Standard deviation of the constant initial bias, drawn once from the seed (≥ 0).
    pub bias_sigma: f64,
    /// Density of the bias random walk, unit/√s (≥ 0): over Δt the bias changes by
    /// `N(0, bias_drift_sigma² Δt)`.
    pub bias_drift_sigma: f64,
}

impl Channel {
    /// A noiseless, unbiased channel sampled at `rate_hz`.
    pub const fn ideal(rate_hz: f64) -> Self {
        Channel {
            rate_hz,
            noise_sigma: 0.0,
            bias_sigma: 0.0,
            bias_drift_sigma: 0.0,
        }
    }

    /// This channel with the bias and the bias drift set to zero (white noise only).
    pub const fn without_bias(self) -> Self {
        Channel {
            bias_sigma: 0.0,
            bias_drift_sigma: 0.0,
            ..self
        }
    }

    /// Measurement-noise variance a filter should assume for this channel when it does not
    /// estimate the bias: `noise_sigma² + bias_sigma²`.
    pub fn variance(&self) -> f64 {
        self.noise_sigma * self.noise_sigma + self.bias_sigma * self.bias_sigma
    }

    fn validate(&self, channel: &'static str) -> Result<(), SensorError> {
        let fields = [
            ("rate_hz", self.rate_hz),
            ("noise_sigma", self.noise_sigma),
            ("bias_sigma", self.bias_sigma),
            ("bias_drift_sigma", self.bias_drift_sigma),
        ];
        for (field, value) in fields {
            if !value.is_finite() {
                return Err(SensorError::NotFinite {
                    channel,
                    field,
                    value,
                });
            }
            if field == "rate_hz" {
                if value <= 0.0 {
                    return Err(SensorError::NotPositive {
                        channel,
                        field,
                        value,
                    });
                }
            } else if value < 0.0 {
                return Err(SensorError::Negative {
                    channel,
                    field,
                    value,
                });
            }
        }
        Ok(())
    }
}

/// The vehicle's sensor suite.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct SensorConfig {
    /// Depth, m (pressure sensor).
    pub depth: Channel,
    /// Roll and pitch, rad (AHRS); independent noise, bias and drift per axis.
    pub attitude: Channel,
    /// Heading, rad (AHRS / compass).
    pub heading: Channel,
    /// Body rates p, q, r, rad/s (gyro); independent per axis.
    pub gyro: Channel,
    /// Body velocity u, v, w over ground, m/s (Doppler velocity log); independent per axis.
    pub dvl: Channel,
}

impl SensorConfig {
    /// A typical small-AUV sensor suite. These are assumptions of the datasheet class of
    /// each sensor, not the paper's (it does not give its sensors):
    ///
    /// | channel  | rate  | noise σ  | initial bias σ | bias drift          | class |
    /// |----------|-------|----------|----------------|---------------------|-------|
    /// | depth    | 10 Hz | 0.02 m   | 0.01 m         | 1e-4 m/√s           | piezo-resistive pressure sensor, 0.05–0.1 % FS over a few bar (offset after surface tare) |
    /// | attitude | 20 Hz | 0.2°     | 0.1°           | 0.002°/√s           | MEMS AHRS roll/pitch, 0.1–0.5° dynamic accuracy |
    /// | heading  | 20 Hz | 0.5°     | 0.5°           | 0.005°/√s           | MEMS AHRS / magnetic compass heading, 0.5–2° (residual hard/soft-iron error as bias) |
    /// | gyro     | 50 Hz | 0.2°/s   | 0.05°/s        | 0.001°/s/√s         | MEMS gyro; bias after turn-on calibration, in-run instability of a few °/h |
    /// | dvl      | 5 Hz  | 0.01 m/s | 0.005 m/s      | 1e-4 m/s/√s         | small Doppler log, single-ping noise ~1 cm/s, long-term accuracy ~0.3 % of 1.5 m/s |
    pub fn typical() -> Self {
        let deg = f64::to_radians;
        SensorConfig {
            depth: Channel {
                rate_hz: 10.0,
                noise_sigma: 0.02,
                bias_sigma: 0.01,
                bias_drift_sigma: 1e-4,
            },
            attitude: Channel {
                rate_hz: 20.0,
                noise_sigma: deg(0.2),
                bias_sigma: deg(0.1),
                bias_drift_sigma: deg(0.002),
            },
            heading: Channel {
                rate_hz: 20.0,
                noise_sigma: deg(0.5),
                bias_sigma: deg(0.5),
                bias_drift_sigma: deg(0.005),
            },
            gyro: Channel {
                rate_hz: 50.0,
                noise_sigma: deg(0.2),
                bias_sigma: deg(0.05),
                bias_drift_sigma: deg(0.001),
            },
            dvl: Channel {
                rate_hz: 5.0,
                noise_sigma: 0.01,
                bias_sigma: 0.005,
                bias_drift_sigma: 1e-4,
            },
        }
    }

    /// Perfect sensing: no noise, bias or drift, every channel at 1 kHz (so that it produces a
    /// reading at every call for any control period of 1 ms or more).
    pub fn perfect() -> Self {
        SensorConfig {
            depth: Channel::ideal(1000.0),
            attitude: Channel::ideal(1000.0),
            heading: Channel::ideal(1000.0),
            gyro: Channel::ideal(1000.0),
            dvl: Channel::ideal(1000.0),
        }
    }

    /// This suite with every bias and bias drift set to zero (white noise only).
    pub fn without_bias(&self) -> Self {
        SensorConfig {
            depth: self.depth.without_bias(),
            attitude: self.attitude.without_bias(),
            heading: self.heading.without_bias(),
            gyro: self.gyro.without_bias(),
            dvl: self.dvl.without_bias(),
        }
    }

    /// The channels with their names, in a fixed order.
    pub fn channels(&self) -> [(&'static str, Channel); 5] {
        [
            ("depth", self.depth),
            ("attitude", self.attitude),
            ("heading", self.heading),
            ("gyro", self.gyro),
            ("dvl", self.dvl),
        ]
    }

    /// Check every field: all finite, `rate_hz > 0`, the sigmas `≥ 0`. The error names the
    /// channel and the field.
    pub fn validate(&self) -> Result<(), SensorError> {
        for (name, ch) in self.channels() {
            ch.validate(name)?;
        }
        Ok(())
    }
}

impl Default for SensorConfig {
    fn default() -> Self {
        Self::typical()
    }
}

/// A bad sensor configuration; the message names the channel and the field, e.g.
/// `sensors.gyro.noise_sigma must be >= 0, got -1`.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SensorError {
    /// A field is NaN or infinite.
    #[error("sensors.{channel}.{field} must be finite, got {value}")]
    NotFinite {
        /// The channel (`depth`, `attitude`, `heading`, `gyro`, `dvl`).
        channel: &'static str,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A field that must be strictly positive (the rate) is not.
    #[error("sensors.{channel}.{field} must be > 0, got {value}")]
    NotPositive {
        /// The channel.
        channel: &'static str,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A standard deviation is negative.
    #[error("sensors.{channel}.{field} must be >= 0, got {value}")]
    Negative {
        /// The channel.
        channel: &'static str,
        /// The field.
        field: &'static str,
        /// The value given.
        value: f64,
    },
}

/// One set of readings; a channel that produced no new sample since the last call is `None`.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Readings {
    /// Depth, m (positive down).
    pub depth_m: Option<f64>,
    /// Roll φ and pitch θ, rad.
    pub roll_pitch_rad: Option<[f64; 2]>,
    /// Heading ψ, rad, wrapped to (−π, π].
    pub heading_rad: Option<f64>,
    /// Body rates p, q, r, rad/s.
    pub rates_radps: Option<[f64; 3]>,
    /// Body velocity u, v, w over ground, m/s.
    pub velocity_mps: Option<[f64; 3]>,
}

/// Tolerance on the sample times, s: a call at `t ≥ k / rate − SAMPLE_TOL_S` takes sample `k`
/// (so that `k · 0.1` and `k / 10` count as the same time).
const SAMPLE_TOL_S: f64 = 1e-9;

/// The ChaCha stream of sensor channel `i` is `SENSOR_RNG_STREAM + i` (i = 1 depth,
/// 2 attitude, 3 heading, 4 gyro, 5 DVL), apart from the streams of the environment models.
pub const SENSOR_RNG_STREAM: u64 = 0x5345_4E53_0000_0000; // "SENS"

/// A reproducible stream of standard normal samples: ChaCha8 seeded with
/// `SeedableRng::seed_from_u64(seed)` on ChaCha stream `stream`, Box–Muller on the 53-bit
/// uniforms (both values of each pair are used, cosine first), with portable `ln`, `sin` and
/// `cos`: bit-identical on any machine.
#[derive(Debug, Clone)]
pub struct Gaussian {
    rng: ChaCha8Rng,
    spare: Option<f64>,
}

impl Gaussian {
    /// The stream for `seed` on ChaCha stream `stream`.
    pub fn new(seed: u64, stream: u64) -> Self {
        Gaussian {
            rng: crate::random::stream(seed, stream),
            spare: None,
        }
    }

    /// The next standard normal sample.
    pub fn sample(&mut self) -> f64 {
        if let Some(z) = self.spare.take() {
            return z;
        }
        // u1 ∈ (0, 1] (so that ln u1 is finite), u2 ∈ [0, 1).
        let u1 = crate::random::uniform_0_1(&mut self.rng);
        let u2 = crate::random::uniform_01(&mut self.rng);
        let r = (-2.0 * portable_ln(u1)).sqrt();
        let (s, c) = portable_sin_cos_turns(u2);
        self.spare = Some(r * s);
        r * c
    }
}

/// Natural logarithm of a positive, finite, normal `x` in plain IEEE arithmetic (portable to
/// the last bit; accurate to a few ulp): `x = m 2^e` with `m ∈ [√½, √2)`, and
/// `ln m = 2 atanh s`, `s = (m − 1)/(m + 1)`, `|s| ≤ 0.172`, by its series to s²³.
fn portable_ln(x: f64) -> f64 {
    let bits = x.to_bits();
    let mut e = ((bits >> 52) & 0x7ff) as i64 - 1023;
    let mut m = f64::from_bits((bits & 0x000f_ffff_ffff_ffff) | 0x3ff0_0000_0000_0000);
    if m > core::f64::consts::SQRT_2 {
        m *= 0.5;
        e += 1;
    }
    let s = (m - 1.0) / (m + 1.0);
    let s2 = s * s;
    // 1 + s²/3 + s⁴/5 + … + s²²/23 by Horner.
    let mut poly = 0.0;
    for k in (1..=11).rev() {
        poly = poly * s2 + 1.0 / (2 * k + 1) as f64;
    }
    poly = poly * s2 + 1.0;
    e as f64 * core::f64::consts::LN_2 + 2.0 * s * poly
}

/// `(sin 2πu, cos 2πu)` for `u ∈ [0, 1)` in plain IEEE arithmetic (portable to the last bit):
/// the quadrant is split off exactly (`4u` and its fractional part are exact), the rest
/// `θ ∈ [0, π/2)` goes through the Taylor series to θ²³.
fn portable_sin_cos_turns(u: f64) -> (f64, f64) {
    let v = 4.0 * u;
    let quadrant = (v as u64).min(3);
    let f = v - quadrant as f64;
    let th = f * core::f64::consts::FRAC_PI_2;
    let t2 = th * th;
    // sin θ = θ (1 − θ²/(2·3) (1 − θ²/(4·5) (1 − …))), cos θ = 1 − θ²/(1·2) (1 − θ²/(3·4) (…)).
    let mut s = 1.0;
    for k in (1..=11).rev() {
        let k = k as f64;
        s = 1.0 - t2 / ((2.0 * k) * (2.0 * k + 1.0)) * s;
    }
    s *= th;
    let mut c = 1.0;
    for k in (1..=11).rev() {
        let k = k as f64;
        c = 1.0 - t2 / ((2.0 * k - 1.0) * (2.0 * k)) * c;
    }
    match quadrant {
        0 => (s, c),
        1 => (c, -s),
        2 => (-s, -c),
        _ => (-c, s),
    }
}

/// The running state of one channel with `K` axes.
#[derive(Debug, Clone)]
struct ChannelState<const K: usize> {
    cfg: Channel,
    bias: [f64; K],
    next_k: u64,
    last_t: Option<f64>,
    noise: Gaussian,
}

impl<const K: usize> ChannelState<K> {
    fn new(cfg: Channel, seed: u64, stream: u64) -> Self {
        let mut noise = Gaussian::new(seed, stream);
        let mut bias = [0.0; K];
        for b in &mut bias {
            *b = cfg.bias_sigma * noise.sample();
        }
        ChannelState {
            cfg,
            bias,
            next_k: 0,
            last_t: None,
            noise,
        }
    }

    /// Whether sample `next_k` is due at `t`; if so, the next one is scheduled after `t`.
    fn due(&mut self, t: f64) -> bool {
        let k_now = ((t + SAMPLE_TOL_S) * self.cfg.rate_hz).floor();
        if k_now.is_nan() || k_now < 0.0 || k_now < self.next_k as f64 {
            return false;
        }
        // k_now is a non-negative whole number here; the cast saturates for absurd t.
        self.next_k = (k_now as u64).saturating_add(1);
        true
    }

    /// One reading of `truth` at `t` (the channel must be due).
    fn read(&mut self, t: f64, truth: [f64; K]) -> [f64; K] {
        let dt = self.last_t.map_or(0.0, |t0| (t - t0).max(0.0));
        self.last_t = Some(t);
        let mut y = [0.0; K];
        for (i, yi) in y.iter_mut().enumerate() {
            if dt > 0.0 {
                self.bias[i] += self.cfg.bias_drift_sigma * dt.sqrt() * self.noise.sample();
            }
            *yi = truth[i] + self.bias[i] + self.cfg.noise_sigma * self.noise.sample();
        }
        y
    }

    fn sample(&mut self, t: f64, truth: [f64; K]) -> Option<[f64; K]> {
        if self.due(t) {
            Some(self.read(t, truth))
        } else {
            None
        }
    }
}

/// The sensor suite in operation: biases, schedules and noise streams.
#[derive(Debug, Clone)]
pub struct Sensors {
    cfg: SensorConfig,
    depth: ChannelState<1>,
    attitude: ChannelState<2>,
    heading: ChannelState<1>,
    gyro: ChannelState<3>,
    dvl: ChannelState<3>,
}

impl Sensors {
    /// A sensor suite with configuration `cfg`; the initial biases and all noise come from
    /// `seed` (the same seed gives bit-identical readings on any machine).
    pub fn new(cfg: &SensorConfig, seed: u64) -> Result<Self, SensorError> {
        cfg.validate()?;
        Ok(Sensors {
            cfg: *cfg,
            depth: ChannelState::new(cfg.depth, seed, SENSOR_RNG_STREAM + 1),
            attitude: ChannelState::new(cfg.attitude, seed, SENSOR_RNG_STREAM + 2),
            heading: ChannelState::new(cfg.heading, seed, SENSOR_RNG_STREAM + 3),
            gyro: ChannelState::new(cfg.gyro, seed, SENSOR_RNG_STREAM + 4),
            dvl: ChannelState::new(cfg.dvl, seed, SENSOR_RNG_STREAM + 5),
        })
    }

    /// The configuration.
    pub fn config(&self) -> &SensorConfig {
        &self.cfg
    }

    /// The current biases `(depth, [roll, pitch], heading, [p, q, r], [u, v, w])`.
    #[allow(clippy::type_complexity)]
    pub fn biases(&self) -> (f64, [f64; 2], f64, [f64; 3], [f64; 3]) {
        (
            self.depth.bias[0],
            self.attitude.bias,
            self.heading.bias[0],
            self.gyro.bias,
            self.dvl.bias,
        )
    }

    /// Sample at time t (s) from the true state: each channel produces a reading when its next
    /// sample time has come (sample times k / rate_hz). Bias drift is integrated over the
    /// time since the channel's last sample.
    ///
    /// The reading is of the state `x` passed in (the state at `t`). When several sample
    /// times of a channel have passed since the last call, one reading is produced (the
    /// channel is then effectively sampled at the call rate). The first sample of a channel
    /// carries the initial bias without drift. A non-finite `t` gives no readings.
    pub fn sample(&mut self, t: f64, x: &State) -> Readings {
        if !t.is_finite() {
            return Readings::default();
        }
        Readings {
            depth_m: self.depth.sample(t, [x[IZ]]).map(|y| y[0]),
            roll_pitch_rad: self.attitude.sample(t, [x[IPHI], x[ITHETA]]),
            heading_rad: self.heading.sample(t, [x[IPSI]]).map(|y| wrap_pi(y[0])),
            rates_radps: self.gyro.sample(t, [x[IP], x[IQ], x[IR]]),
            velocity_mps: self.dvl.sample(t, [x[IU], x[IV], x[IW]]),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn portable_ln_matches_std() {
        let mut worst: f64 = 0.0;
        let mut g = Gaussian::new(7, 9);
        for i in 0..20_000 {
            let u = crate::random::uniform_0_1(&mut g.rng);
            let x = if i % 2 == 0 { u } else { u * 1e6 + 1e-300 };
            let d = (portable_ln(x) - x.ln()).abs() / x.ln().abs().max(1.0);
            worst = worst.max(d);
        }
        assert!(worst < 4e-16, "relative error {worst}");
        assert_eq!(portable_ln(1.0), 0.0);
    }

    #[test]
    fn portable_sin_cos_matches_std() {
        let mut worst: f64 = 0.0;
        for i in 0..100_000 {
            let u = i as f64 / 100_000.0;
            let (s, c) = portable_sin_cos_turns(u);
            let a = 2.0 * core::f64::consts::PI * u;
            worst = worst.max((s - a.sin()).abs()).max((c - a.cos()).abs());
        }
        assert!(worst < 1e-15, "error {worst}");
    }

    /// Golden bits: the same seed must give these exact numbers on every machine (they use
    /// only ChaCha8 and correctly rounded IEEE arithmetic).
    #[test]
    fn golden_bits_are_machine_independent() {
        let mut g = Gaussian::new(42, SENSOR_RNG_STREAM + 1);
        let got: Vec<u64> = (0..6).map(|_| g.sample().to_bits()).collect();
        assert_eq!(
            got,
            [
                0xbfacecf9befd097f,
                0xbff0c726aa1f83fe,
                0x3f98b80f08bc582f,
                0x3f676babba890c45,
                0x3fe04d43f19aba2d,
                0xbfef938b41a7a60c
            ]
        );
        let mut s = Sensors::new(&SensorConfig::typical(), 42).unwrap();
        let mut x = State::zeros();
        x[IZ] = 5.0;
        x[IPSI] = 3.0;
        let _ = s.sample(0.0, &x);
        let r = s.sample(0.2, &x);
        assert_eq!(r.depth_m.map(f64::to_bits), Some(0x4013ff7b2c33c64a));
        assert_eq!(r.heading_rad.map(f64::to_bits), Some(0x400823b41200b3ef));
        assert_eq!(
            r.velocity_mps.map(|v| v.map(f64::to_bits)),
            Some([0x3f938c5658a47c0e, 0xbf93694bc47c7db2, 0x3f8a144b54ae71bc])
        );
    }

    #[test]
    fn gaussian_has_unit_variance() {
        let mut g = Gaussian::new(42, 1);
        let n = 200_000;
        let (mut s1, mut s2, mut s4) = (0.0, 0.0, 0.0);
        for _ in 0..n {
            let z = g.sample();
            s1 += z;
            s2 += z * z;
            s4 += z * z * z * z;
        }
        let n = n as f64;
        let (mean, var, kurt) = (s1 / n, s2 / n, s4 / n);
        assert!(mean.abs() < 0.01, "mean {mean}");
        assert!((var - 1.0).abs() < 0.01, "variance {var}");
        assert!((kurt - 3.0).abs() < 0.06, "fourth moment {kurt}");
    }

    #[test]
    fn channels_follow_their_rates() {
        let mut s = Sensors::new(&SensorConfig::typical(), 3).unwrap();
        let x = State::zeros();
        let mut counts = [0usize; 5];
        // 10 s at 100 Hz calls (t = k · 0.01, not exactly k / rate).
        for k in 0..1000 {
            let r = s.sample(k as f64 * 0.01, &x);
            counts[0] += usize::from(r.depth_m.is_some());
            counts[1] += usize::from(r.roll_pitch_rad.is_some());
            counts[2] += usize::from(r.heading_rad.is_some());
            counts[3] += usize::from(r.rates_radps.is_some());
            counts[4] += usize::from(r.velocity_mps.is_some());
        }
        assert_eq!(counts, [100, 200, 200, 500, 50]);
        // Calls slower than a channel's rate give one reading per call.
        let mut s = Sensors::new(&SensorConfig::typical(), 3).unwrap();
        let n = (0..100)
            .filter(|k| s.sample(*k as f64 * 0.1, &x).rates_radps.is_some())
            .count();
        assert_eq!(n, 100);
    }

    #[test]
    fn noise_and_bias_have_the_configured_size() {
        let mut cfg = SensorConfig::typical();
        cfg.depth.bias_drift_sigma = 0.0;
        let mut s = Sensors::new(&cfg, 11).unwrap();
        let mut x = State::zeros();
        x[IZ] = 5.0;
        let b = s.biases().0;
        let n = 20_000;
        let (mut s1, mut s2) = (0.0, 0.0);
        for k in 0..n {
            let d = s.sample(k as f64 * 0.1, &x).depth_m.unwrap() - 5.0 - b;
            s1 += d;
            s2 += d * d;
        }
        let sd = (s2 / n as f64).sqrt();
        assert!((s1 / n as f64).abs() < 1e-3);
        assert!((sd - 0.02).abs() < 5e-4, "noise sd {sd}");
    }

    #[test]
    fn bias_drift_is_a_random_walk() {
        // Many seeds: after 100 s the bias has spread by σ_d √100.
        let mut cfg = SensorConfig::perfect();
        cfg.gyro = Channel {
            rate_hz: 10.0,
            noise_sigma: 0.0,
            bias_sigma: 0.0,
            bias_drift_sigma: 0.01,
        };
        let x = State::zeros();
        let mut s2 = 0.0;
        let seeds = 400;
        for seed in 0..seeds {
            let mut s = Sensors::new(&cfg, seed).unwrap();
            for k in 0..=1000 {
                s.sample(k as f64 * 0.1, &x);
            }
            s2 += s.biases().3[1].powi(2);
        }
        let sd = (s2 / seeds as f64).sqrt();
        assert!((sd - 0.1).abs() < 0.01, "drift sd {sd}");
    }

    #[test]
    fn heading_is_wrapped_and_validation_names_the_field() {
        let mut s = Sensors::new(&SensorConfig::perfect(), 1).unwrap();
        let mut x = State::zeros();
        x[IPSI] = 3.5;
        let h = s.sample(0.0, &x).heading_rad.unwrap();
        assert!((h - (3.5 - 2.0 * core::f64::consts::PI)).abs() < 1e-15);
        let mut cfg = SensorConfig::typical();
        cfg.gyro.noise_sigma = -1.0;
        let e = Sensors::new(&cfg, 0).unwrap_err();
        assert_eq!(
            e.to_string(),
            "sensors.gyro.noise_sigma must be >= 0, got -1"
        );
        cfg = SensorConfig::typical();
        cfg.dvl.rate_hz = 0.0;
        assert_eq!(
            cfg.validate().unwrap_err().to_string(),
            "sensors.dvl.rate_hz must be > 0, got 0"
        );
        cfg = SensorConfig::typical();
        cfg.attitude.bias_sigma = f64::NAN;
        assert_eq!(
            cfg.validate().unwrap_err().to_string(),
            "sensors.attitude.bias_sigma must be finite, got NaN"
        );
    }
}
