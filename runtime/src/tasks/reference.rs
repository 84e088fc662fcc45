//! The runtime's own references: the quintic move (`[slow.quintic]`) and the sinusoids
//! (`[slow.sinusoid]`), each built from its section. What a run tracks is the reference
//! `slow.reference` names in the catalog ([`super::Setup::reference`]).

use super::Setup;
use crate::config::ConfigError;
use crate::control::{JointReference, QuinticTrajectory, Sinusoid};

/// `quintic`: rest to rest from `robot.q0` to `[slow.quintic] goal`, then a hold.
pub fn quintic(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    let s = setup.scenario;
    let m = s.slow.quintic.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "slow.quintic",
            "the reference is the quintic: add a [slow.quintic] table",
        )
    })?;
    Ok(Box::new(QuinticTrajectory::new(
        &s.robot.q0,
        &m.goal,
        m.start_s,
        m.move_s,
    )))
}

/// `sinusoid`: `offset + amplitude sin(omega t + phase)` per joint.
pub fn sinusoid(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    let m = setup.scenario.slow.sinusoid.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "slow.sinusoid",
            "reference = \"sinusoid\" needs a [slow.sinusoid] table",
        )
    })?;
    Ok(Box::new(Sinusoid::new(
        &m.amplitude,
        &m.omega,
        &m.phase,
        &m.offset,
    )))
}
