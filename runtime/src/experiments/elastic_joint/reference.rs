//! `equilibrium`: the rest state of the nominal elastic plant with its links where
//! `[slow.equilibrium] links` puts them (the motors where the springs hold the links against
//! gravity), held.

use super::config::equilibrium;
use crate::config::ConfigError;
use crate::control::{JointReference, Sinusoid};
use crate::model::equilibrium::rest_state;
use crate::tasks::{models, Setup};

/// The rest state of the setup's nominal model with its unactuated coordinates at
/// `[slow.equilibrium] links`; errors name the field.
pub fn rest(setup: &Setup<'_>) -> Result<Vec<f64>, ConfigError> {
    let e = equilibrium(&setup.scenario.slow.plugins)?;
    let model = models::nominal(setup)?;
    let q = rest_state(&*model, &e.links).map_err(|why| {
        ConfigError::invalid("slow.equilibrium.links", format!("{:?}", e.links), why)
    })?;
    Ok(q[..model.dof()].to_vec())
}

/// Build: a hold at the rest state.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn JointReference>, ConfigError> {
    Ok(Box::new(Sinusoid::hold(&rest(setup)?)))
}
