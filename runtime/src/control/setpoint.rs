//! A point of a reference: the planned motion and the reference it tracks, at one instant.

use crate::dims::MAX_DOF;

/// The plan at one instant: the planned motion (q, q̇ under the held input u) and the reference
/// it tracks (q_ref, q̇_ref under u_ref).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ReferencePoint {
    /// Planned position per joint.
    pub q: [f64; MAX_DOF],
    /// Planned velocity per joint.
    pub qd: [f64; MAX_DOF],
    /// Planned acceleration per joint (held over the step).
    pub u: [f64; MAX_DOF],
    /// Reference position per joint.
    pub q_ref: [f64; MAX_DOF],
    /// Reference velocity per joint.
    pub qd_ref: [f64; MAX_DOF],
    /// Reference acceleration per joint.
    pub u_ref: [f64; MAX_DOF],
}

impl ReferencePoint {
    /// A point at rest at `q` (planned and reference alike).
    pub fn at_rest(q: &[f64; MAX_DOF]) -> Self {
        ReferencePoint {
            q: *q,
            qd: [0.0; MAX_DOF],
            u: [0.0; MAX_DOF],
            q_ref: *q,
            qd_ref: [0.0; MAX_DOF],
            u_ref: [0.0; MAX_DOF],
        }
    }
}
