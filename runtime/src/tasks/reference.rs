//! The reference trajectory of a scenario: what the slow loop tracks, and what a report
//! measures tracking error against.

use crate::config::ConfigError;
use crate::config::{ReferenceKind, Scenario};
use crate::control::{QuinticTrajectory, Reference, Sinusoid};
use crate::model::equilibrium::rest_state;

/// The rest state of the nominal model with its unactuated coordinates at `links`
/// (`[slow.equilibrium]`); errors name the field.
pub fn equilibrium(s: &Scenario, links: &[f64]) -> Result<Vec<f64>, ConfigError> {
    let model = super::models::nominal(s)?;
    let q = rest_state(&*model, links)
        .map_err(|why| ConfigError::invalid("slow.equilibrium.links", format!("{links:?}"), why))?;
    Ok(q[..model.dof()].to_vec())
}

/// The reference of a (validated) scenario.
pub fn reference(s: &Scenario) -> Reference {
    if let (ReferenceKind::Equilibrium, Some(e)) = (s.slow.reference, &s.slow.equilibrium) {
        // `check` has built the rest state before any process starts; q0 stands in should
        // it fail here.
        let q = equilibrium(s, &e.links).unwrap_or_else(|_| s.robot.q0.clone());
        let zeros = vec![0.0; q.len()];
        return Reference::Sinusoid(Sinusoid::new(&zeros, &zeros, &zeros, &q));
    }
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
