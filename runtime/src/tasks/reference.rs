//! The reference trajectory of a scenario: what the slow loop tracks, and what a report
//! measures tracking error against.

use crate::config::{ReferenceKind, Scenario};
use crate::control::{QuinticTrajectory, Reference, Sinusoid};

/// The reference of a (validated) scenario.
pub fn reference(s: &Scenario) -> Reference {
    match (s.slow.reference, &s.slow.sinusoid) {
        (ReferenceKind::Sinusoid, Some(m)) => {
            Reference::Sinusoid(Sinusoid::new(&m.amplitude, &m.omega, &m.phase, &m.offset))
        }
        _ => {
            let m = s.slow.quintic.as_ref();
            let goal = m
                .map(|m| m.goal.clone())
                .unwrap_or_else(|| s.robot.q0.clone());
            let (start, dur) = m.map(|m| (m.start_s, m.move_s)).unwrap_or((0.0, 1.0));
            Reference::Quintic(QuinticTrajectory::new(&s.robot.q0, &goal, start, dur))
        }
    }
}
