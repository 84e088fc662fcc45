//! `cart_move`: the cart from where it starts to `[slow.cart_move] to_m`, a quintic from rest
//! to rest over `duration_s` from `start_s`, the pole upright (θ = 0) throughout.

use super::config::cart_move;
use crate::config::ConfigError;
use crate::control::{JointReference, QuinticTrajectory};
use crate::tasks::Setup;

/// Build: the move from `robot.q0`'s cart position.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    let m = cart_move(&setup.scenario.slow.plugins)?;
    let start = setup.scenario.robot.q0.first().copied().unwrap_or(0.0);
    Ok(Box::new(QuinticTrajectory::new(
        &[start, 0.0],
        &[m.to_m, 0.0],
        m.start_s,
        m.duration_s,
    )))
}
