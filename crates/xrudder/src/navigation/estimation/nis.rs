//! Filter consistency: the running mean of the normalised innovation squared ν²/S of each
//! measured channel (NIS; about 1 for a consistent filter, e.g. Bar-Shalom, Li & Kirubarajan,
//! *Estimation with Applications to Tracking and Navigation*, 2001).

/// Running normalised-innovation-squared statistics of one channel.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct NisChannel {
    /// Number of updates.
    pub count: u64,
    /// Mean of ν²/S over them (0 when there were none); 1 for a consistent filter.
    pub mean: f64,
}

impl NisChannel {
    pub(super) fn push(&mut self, v: f64) {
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

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn push_keeps_the_running_mean() {
        let mut c = NisChannel::default();
        for v in [1.0, 2.0, 6.0] {
            c.push(v);
        }
        assert_eq!(c.count, 3);
        assert!((c.mean - 3.0).abs() < 1e-15);
        let s = NisStats {
            heading: c,
            ..NisStats::default()
        };
        let names: Vec<&str> = s.channels().iter().map(|(n, _)| *n).collect();
        assert_eq!(names.len(), 9);
        assert_eq!(s.channels()[3], ("heading", c));
    }
}
