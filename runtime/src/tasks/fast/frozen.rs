//! The frozen-sensor monitor, a safety function of the fast task: a measurement that does not
//! change while the arm must be moving (a joint with velocity, or a commanded acceleration) is
//! physically impossible, so after a few such samples the sensor is judged frozen and flagged.

use crate::wire::{JointState, MAX_DOF};

/// Samples in a row before the sensor is judged frozen.
pub const FROZEN_AFTER: u32 = 3;
/// Velocity or commanded acceleration above which motion is expected.
const MOTION_EPS: f64 = 1e-6;

/// Tracks identical consecutive measurements.
#[derive(Debug, Clone, Copy, Default)]
pub struct FrozenSensorMonitor {
    last: Option<([f64; MAX_DOF], [f64; MAX_DOF])>,
    repeats: u32,
    /// True while the sensor is judged frozen.
    pub frozen: bool,
    /// Times the sensor was judged frozen.
    pub detections: u64,
}

impl FrozenSensorMonitor {
    /// Look at a new state with the acceleration commanded on the previous cycle; returns
    /// `Some(true)` when the sensor becomes frozen, `Some(false)` when it is live again.
    pub fn observe(&mut self, s: &JointState, v_commanded: &[f64; MAX_DOF]) -> Option<bool> {
        let n = s.dof as usize;
        let same = self
            .last
            .is_some_and(|(q, qd)| q[..n] == s.q[..n] && qd[..n] == s.qd[..n]);
        let motion_expected =
            (0..n).any(|i| s.qd[i].abs() > MOTION_EPS || v_commanded[i].abs() > MOTION_EPS);
        self.last = Some((s.q, s.qd));
        if same && motion_expected {
            self.repeats += 1;
        } else {
            self.repeats = 0;
        }
        let was = self.frozen;
        self.frozen = self.repeats >= FROZEN_AFTER;
        if self.frozen && !was {
            self.detections += 1;
        }
        (self.frozen != was).then_some(self.frozen)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn repeated_readings_under_motion_are_flagged_and_cleared() {
        let mut m = FrozenSensorMonitor::default();
        let mut s = JointState {
            dof: 2,
            ..Default::default()
        };
        s.qd[0] = 0.5;
        let v = [0.0; MAX_DOF];
        assert_eq!(m.observe(&s, &v), None);
        for _ in 1..FROZEN_AFTER {
            assert_eq!(m.observe(&s, &v), None);
        }
        assert_eq!(m.observe(&s, &v), Some(true));
        assert_eq!(m.observe(&s, &v), None);
        s.q[0] = 0.01;
        assert_eq!(m.observe(&s, &v), Some(false));
        assert_eq!(m.detections, 1);
    }

    #[test]
    fn an_arm_at_rest_with_nothing_commanded_is_not_frozen() {
        let mut m = FrozenSensorMonitor::default();
        let s = JointState {
            dof: 2,
            ..Default::default()
        };
        for _ in 0..10 {
            assert_eq!(m.observe(&s, &[0.0; MAX_DOF]), None);
        }
        let mut v = [0.0; MAX_DOF];
        v[1] = 3.0;
        for _ in 0..FROZEN_AFTER - 1 {
            m.observe(&s, &v);
        }
        assert_eq!(m.observe(&s, &v), Some(true));
    }
}
