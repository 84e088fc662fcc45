//! `elastic_joint`: seed 002's two-link arm with elastic joints (4 coordinates, 2 motors), from
//! `[robot.elastic]` / `[nominal.elastic]`.

use super::config::{elastic, ElasticSection};
use crate::config::{ConfigError, ModelSpec, PluginSections};
use crate::model::{ElasticJoint, ElasticJointParams, Model};
use crate::rng::SplitMix64;

/// The parameters of an `[elastic]` section; errors name `<section>.elastic`.
pub fn params_of(e: &ElasticSection, section: &str) -> Result<ElasticJointParams, ConfigError> {
    let field = |name: &str| format!("{section}.elastic.{name}");
    let p: [f64; 7] = e.p.as_slice().try_into().map_err(|_| {
        ConfigError::invalid(field("p"), format!("{:?}", e.p), "needs 7 values, p1..p7")
    })?;
    let k: [f64; 2] = e.k.as_slice().try_into().map_err(|_| {
        ConfigError::invalid(
            field("k"),
            format!("{:?}", e.k),
            "needs 2 values, K1 and K2",
        )
    })?;
    let params = ElasticJointParams { p, k };
    match params.invalid() {
        Some(why) => Err(ConfigError::invalid(
            format!("{section}.elastic"),
            format!("p = {:?}, k = {:?}", e.p, e.k),
            why,
        )),
        None => Ok(params),
    }
}

/// The parameters of the model `spec` (`[<section>.elastic]`).
pub fn params(spec: &ModelSpec, section: &str) -> Result<ElasticJointParams, ConfigError> {
    params_of(&elastic(&spec.plugins, section)?, section)
}

/// `elastic_joint` with its nominal parameters.
pub fn build(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(ElasticJoint::new(params(spec, section)?)))
}

/// `elastic_joint` with each of p1..p7, K1, K2 scaled by 1 ± scale·10 % (uniform).
pub fn perturbed(spec: &ModelSpec, scale: f64, rng: &mut SplitMix64) -> Result<Model, ConfigError> {
    let mut params = params(spec, "robot")?;
    for x in params.p.iter_mut().chain(params.k.iter_mut()) {
        *x *= 1.0 + scale * 0.1 * rng.symmetric();
    }
    if let Some(why) = params.invalid() {
        return Err(ConfigError::invalid(
            "robot.uncertainty.scale",
            scale,
            format!("the perturbed elastic-joint parameters make no arm: {why}"),
        ));
    }
    Ok(Box::new(ElasticJoint::new(params)))
}

/// The check of a present `[<section>.elastic]`: it parses and makes an arm.
pub fn check_elastic(plugins: &PluginSections, section: &str) -> Result<(), ConfigError> {
    params_of(&elastic(plugins, section)?, section).map(|_| ())
}
