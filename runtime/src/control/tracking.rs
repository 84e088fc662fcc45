use crate::wire::MAX_DOF;
use serde::Serialize;

/// Running tracking-error statistics per joint: e = q − q_ref.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct TrackingStats {
    dof: usize,
    samples: u64,
    sum_sq: [f64; MAX_DOF],
    max_abs: [f64; MAX_DOF],
    last: [f64; MAX_DOF],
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
        }
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// Add one sample.
    #[inline]
    pub fn record(&mut self, q: &[f64], q_ref: &[f64]) {
        for i in 0..self.dof {
            let e = q[i] - q_ref[i];
            self.sum_sq[i] += e * e;
            self.max_abs[i] = self.max_abs[i].max(e.abs());
            self.last[i] = e;
        }
        self.samples += 1;
    }

    /// Per-joint RMS, max |e| and final e.
    pub fn summary(&self) -> TrackingSummary {
        let n = self.samples.max(1) as f64;
        TrackingSummary {
            samples: self.samples,
            rms_error: (0..self.dof).map(|i| (self.sum_sq[i] / n).sqrt()).collect(),
            max_abs_error: self.max_abs[..self.dof].to_vec(),
            final_error: self.last[..self.dof].to_vec(),
        }
    }
}

/// Tracking results per joint, as written to the report.
#[derive(Debug, Clone, PartialEq, Serialize, serde::Deserialize)]
pub struct TrackingSummary {
    /// Samples (fast-loop cycles) included.
    pub samples: u64,
    /// RMS of e per joint.
    pub rms_error: Vec<f64>,
    /// Largest |e| per joint.
    pub max_abs_error: Vec<f64>,
    /// e at the last sample per joint.
    pub final_error: Vec<f64>,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn rms_max_and_final_per_joint() {
        let mut t = TrackingStats::new(2);
        t.record(&[1.0, 0.0], &[0.0, 0.0]);
        t.record(&[-1.0, 0.0], &[0.0, 0.5]);
        let s = t.summary();
        assert_eq!(s.samples, 2);
        assert_eq!(s.rms_error, vec![1.0, (0.125f64).sqrt()]);
        assert_eq!(s.max_abs_error, vec![1.0, 0.5]);
        assert_eq!(s.final_error, vec![-1.0, -0.5]);
    }
}
