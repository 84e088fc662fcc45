//! Running tracking statistics of the fast loop: e = q − q_ref and the control effort, per
//! joint, allocation-free.

use crate::dims::MAX_DOF;
use crate::stats::TrackingSummary;

/// Running tracking-error and effort statistics per joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingStats {
    dof: usize,
    samples: u64,
    sum_sq: [f64; MAX_DOF],
    max_abs: [f64; MAX_DOF],
    last: [f64; MAX_DOF],
    effort_sq: [f64; MAX_DOF],
    effort_eq_sq: [f64; MAX_DOF],
}

impl TrackingStats {
    /// Empty statistics for `dof` joints.
    pub fn new(dof: usize) -> Self {
        TrackingStats {
            dof: dof.min(MAX_DOF),
            samples: 0,
            sum_sq: [0.0; MAX_DOF],
            max_abs: [0.0; MAX_DOF],
            last: [0.0; MAX_DOF],
            effort_sq: [0.0; MAX_DOF],
            effort_eq_sq: [0.0; MAX_DOF],
        }
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Add one sample: positions, reference positions, commanded accelerations, and the
    /// commanded accelerations with the switching term replaced by its equivalent control.
    #[inline]
    pub fn record(&mut self, q: &[f64], q_ref: &[f64], v: &[f64], v_eq: &[f64]) {
        for i in 0..self.dof {
            let e = q[i] - q_ref[i];
            self.sum_sq[i] += e * e;
            self.max_abs[i] = self.max_abs[i].max(e.abs());
            self.last[i] = e;
            self.effort_sq[i] += v[i] * v[i];
            self.effort_eq_sq[i] += v_eq[i] * v_eq[i];
        }
        self.samples += 1;
    }

    /// Per-joint RMS, max |e|, final e, E_c = RMS(v) and its equivalent-control reading
    /// RMS(v_eq).
    pub fn summary(&self) -> TrackingSummary {
        let n = self.samples.max(1) as f64;
        TrackingSummary {
            samples: self.samples,
            rms_error: (0..self.dof).map(|i| (self.sum_sq[i] / n).sqrt()).collect(),
            max_abs_error: self.max_abs[..self.dof].to_vec(),
            final_error: self.last[..self.dof].to_vec(),
            control_effort: (0..self.dof)
                .map(|i| (self.effort_sq[i] / n).sqrt())
                .collect(),
            control_effort_eq: (0..self.dof)
                .map(|i| (self.effort_eq_sq[i] / n).sqrt())
                .collect(),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_max_final_and_effort_per_joint() {
        let mut t = TrackingStats::new(2);
        t.record(&[1.0, 0.0], &[0.0, 0.0], &[3.0, 0.0], &[1.0, 0.0]);
        t.record(&[-1.0, 0.0], &[0.0, 0.5], &[-3.0, 4.0], &[1.0, 0.0]);
        let s = t.summary();
        assert_eq!(s.samples, 2);
        assert_eq!(s.rms_error, vec![1.0, (0.125f64).sqrt()]);
        assert_eq!(s.max_abs_error, vec![1.0, 0.5]);
        assert_eq!(s.final_error, vec![-1.0, -0.5]);
        assert_eq!(s.control_effort, vec![3.0, 8f64.sqrt()]);
        assert_eq!(s.control_effort_eq, vec![1.0, 0.0]);
    }
}
