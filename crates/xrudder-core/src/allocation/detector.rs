//! Fin-fault detection from fin position feedback: a fin that stays away from its command
//! while not moving, for long enough, is declared stuck at its measured angle (a persistence
//! test on the command–measurement residual). The declared health feeds
//! [`Allocator::set_health`](super::Allocator::set_health) for the failure-aware method.

use super::{fabs, FinHealth, N_FINS};

/// Fin-failure detector: compares the commanded with the measured fin angles (fin position
/// is a sensor). A fin whose measured angle stays more than `threshold` away from its command
/// while it does not move (less than `still` per step) for `persistence` consecutive steps is
/// declared stuck at the measured angle. A floating fin, which weathervanes to about zero
/// angle, is declared stuck near zero, which for allocation is the same as no lift. A
/// declaration is final until [`FaultDetector::reset`].
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FaultDetector {
    threshold: f64,
    still: f64,
    persistence: u32,
    count: [u32; N_FINS],
    last: [f64; N_FINS],
    declared: [FinHealth; N_FINS],
    started: bool,
}

impl FaultDetector {
    /// A detector with mismatch `threshold_rad`, stillness `still_rad` per step and
    /// `persistence_steps` steps.
    pub fn new(threshold_rad: f64, still_rad: f64, persistence_steps: u32) -> Self {
        FaultDetector {
            threshold: fabs(threshold_rad),
            still: fabs(still_rad),
            persistence: persistence_steps.max(1),
            count: [0; N_FINS],
            last: [0.0; N_FINS],
            declared: [FinHealth::Healthy; N_FINS],
            started: false,
        }
    }

    /// One step with last step's `commanded` angles and the `measured` ones now. Returns the
    /// health declared so far. Non-finite measurements are ignored for that fin.
    pub fn update(
        &mut self,
        commanded: &[f64; N_FINS],
        measured: &[f64; N_FINS],
    ) -> [FinHealth; N_FINS] {
        for i in 0..N_FINS {
            if !measured[i].is_finite()
                || !commanded[i].is_finite()
                || self.declared[i] != FinHealth::Healthy
            {
                continue;
            }
            let moving = self.started && fabs(measured[i] - self.last[i]) > self.still;
            if fabs(commanded[i] - measured[i]) > self.threshold && !moving {
                self.count[i] += 1;
                if self.count[i] >= self.persistence {
                    self.declared[i] = FinHealth::Stuck(measured[i]);
                }
            } else {
                self.count[i] = 0;
            }
            self.last[i] = measured[i];
        }
        self.started = true;
        self.declared
    }

    /// What has been declared.
    pub fn declared(&self) -> [FinHealth; N_FINS] {
        self.declared
    }

    /// Forget every declaration.
    pub fn reset(&mut self) {
        self.count = [0; N_FINS];
        self.declared = [FinHealth::Healthy; N_FINS];
        self.started = false;
    }
}

#[cfg(test)]
mod tests {
    use super::super::{FinHealth, N_FINS};
    use super::FaultDetector;

    #[test]
    fn still_mismatch_is_declared_after_the_persistence() {
        let mut d = FaultDetector::new(0.05, 0.01, 3);
        let cmd = [0.2; N_FINS];
        let meas = [0.2, 0.2, 0.0, 0.2];
        assert_eq!(d.update(&cmd, &meas)[2], FinHealth::Healthy);
        assert_eq!(d.update(&cmd, &meas)[2], FinHealth::Healthy);
        let h = d.update(&cmd, &meas);
        assert_eq!(h[2], FinHealth::Stuck(0.0));
        assert_eq!(h[0], FinHealth::Healthy);
        assert_eq!(d.declared(), h);
        d.reset();
        assert_eq!(d.declared(), [FinHealth::Healthy; N_FINS]);
    }

    #[test]
    fn a_moving_fin_or_bad_reading_is_not_declared() {
        let mut d = FaultDetector::new(0.05, 0.01, 2);
        let cmd = [0.3; N_FINS];
        for k in 0..10 {
            // Lagging behind its command but moving towards it.
            let a = 0.02 * f64::from(k);
            let h = d.update(&cmd, &[a, f64::NAN, 0.3, 0.3]);
            assert_eq!(h, [FinHealth::Healthy; N_FINS]);
        }
    }
}
