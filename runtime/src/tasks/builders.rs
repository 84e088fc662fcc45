//! The builders of the runtime's own models: from a config section's plain data to a model's
//! plain numbers, one function per model (and one for its perturbed parameters where the model
//! has published ranges).

use crate::config::{
    ChainSection, ConfigError, DhConvention as DhName, JointKind as JointName, ModelSpec,
};
use crate::model::serial_chain::{DhConvention, JointKind, LinkSpec};
use crate::model::Manipulator as _;
use crate::model::{DoubleIntegrator, Model, Puma560, Puma560Params, SerialChain, AKB_UNCERTAINTY};
use crate::rng::SplitMix64;

/// Random stream ids, so each use of the scenario seed draws independent numbers.
pub mod streams {
    /// Parameter perturbation.
    pub const PARAMETERS: u64 = 1;
    /// Seed-000 η noise.
    pub const DISTURBANCE: u64 = 2;
    /// Sensor noise.
    pub const SENSOR: u64 = 3;
}

/// The D-H table of a chain section, as the model takes it.
pub fn chain_table(chain: &ChainSection) -> (DhConvention, Vec<LinkSpec>) {
    let convention = match chain.convention {
        DhName::Standard => DhConvention::Standard,
        DhName::Modified => DhConvention::Modified,
    };
    let links = chain
        .links
        .iter()
        .map(|l| LinkSpec {
            joint: match l.joint {
                JointName::Revolute => JointKind::Revolute,
                JointName::Prismatic => JointKind::Prismatic,
            },
            a: l.a,
            alpha: l.alpha,
            d: l.d,
            theta: l.theta,
            mass: l.mass,
            com: l.com,
            inertia: l.inertia,
            armature: l.armature,
            locked: l.locked,
        })
        .collect();
    (convention, links)
}

/// Build the chain of a chain section; errors name `field`.
pub fn chain(chain: &ChainSection, field: &str) -> Result<SerialChain, ConfigError> {
    let (convention, links) = chain_table(chain);
    SerialChain::new(convention, &links, chain.gravity, chain.tool).map_err(|e| {
        ConfigError::invalid(
            format!("{field}.chain"),
            format!("{} links", chain.links.len()),
            e.to_string(),
        )
    })
}

fn chain_of<'a>(spec: &'a ModelSpec, section: &str) -> Result<&'a ChainSection, ConfigError> {
    spec.chain.as_ref().ok_or_else(|| {
        ConfigError::missing(
            format!("{section}.chain"),
            "model = \"serial_chain\" needs [chain] or chain_file",
        )
    })
}

/// `double_integrator`: n decoupled double integrators (needs `inertia`).
pub fn double_integrator(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    if spec.inertia.is_empty() {
        return Err(ConfigError::missing(
            format!("{section}.inertia"),
            "model = \"double_integrator\" needs an inertia per joint",
        ));
    }
    Ok(Box::new(DoubleIntegrator::new(&spec.inertia)))
}

/// `puma560_3dof`: the closed-form PUMA 560, joints 1–3, with AKB's constants.
pub fn puma560(_spec: &ModelSpec, _section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(Puma560::new(Puma560Params::default())))
}

/// `puma560_3dof` with each AKB constant drawn uniform in ±scale·(its published range).
pub fn puma560_perturbed(
    _spec: &ModelSpec,
    scale: f64,
    rng: &mut SplitMix64,
) -> Result<Model, ConfigError> {
    let model = Puma560::new(Puma560Params::default().perturbed(&draw_akb(scale, rng)));
    // Inside the published ranges M stays positive definite; beyond them (scale > 1) a draw
    // may not be an arm. M depends on q2 and q3 only: check a 5° grid of both.
    if let Some((q2, q3)) = indefinite_inertia(&model) {
        return Err(ConfigError::invalid(
            "robot.uncertainty.scale",
            scale,
            format!(
                "the drawn PUMA constants make no arm: M is not positive definite at \
                 q2 = {q2:.3}, q3 = {q3:.3} rad (another scenario.seed or a smaller scale)"
            ),
        ));
    }
    Ok(Box::new(model))
}

/// Offsets of the AKB constants, each uniform in ±scale·(its published range).
fn draw_akb(scale: f64, rng: &mut SplitMix64) -> [f64; AKB_UNCERTAINTY.len()] {
    let mut delta = [0.0; AKB_UNCERTAINTY.len()];
    for (d, u) in delta.iter_mut().zip(AKB_UNCERTAINTY.iter()) {
        *d = scale * u.range * rng.symmetric();
    }
    delta
}

/// The first (q2, q3) on a 5° grid where the 3×3 inertia matrix has a non-positive leading
/// minor (Cholesky breaks down), or `None`.
fn indefinite_inertia(model: &Puma560) -> Option<(f64, f64)> {
    let steps = 72;
    for i in 0..steps {
        for k in 0..steps {
            let q2 = i as f64 * std::f64::consts::TAU / steps as f64;
            let q3 = k as f64 * std::f64::consts::TAU / steps as f64;
            let mut q = [0.0; crate::dims::MAX_DOF];
            (q[1], q[2]) = (q2, q3);
            let mut m = [[0.0; crate::dims::MAX_DOF]; crate::dims::MAX_DOF];
            model.mass_matrix(&q, &mut m);
            if !cholesky_3(&m) {
                return Some((q2, q3));
            }
        }
    }
    None
}

/// Whether the leading 3×3 block of `m` has a Cholesky factor (is positive definite).
fn cholesky_3(m: &crate::model::JointMat) -> bool {
    let mut l = [[0.0f64; 3]; 3];
    for i in 0..3 {
        for j in 0..=i {
            let s: f64 = (0..j).map(|k| l[i][k] * l[j][k]).sum();
            if i == j {
                let d = m[i][i] - s;
                // NaN fails too
                if d.is_nan() || d <= 0.0 {
                    return false;
                }
                l[i][i] = d.sqrt();
            } else {
                l[i][j] = (m[i][j] - s) / l[j][j];
            }
        }
    }
    true
}

/// `serial_chain`: a chain from a D-H table with inertial data (RNEA/CRBA).
pub fn serial_chain(spec: &ModelSpec, section: &str) -> Result<Model, ConfigError> {
    Ok(Box::new(chain(chain_of(spec, section)?, section)?))
}

/// `serial_chain` with each link's mass and inertia scaled by 1 ± scale·10 %.
pub fn serial_chain_perturbed(
    spec: &ModelSpec,
    scale: f64,
    rng: &mut SplitMix64,
) -> Result<Model, ConfigError> {
    let mut table = chain_of(spec, "robot")?.clone();
    for link in table.links.iter_mut() {
        let f = 1.0 + scale * 0.1 * rng.symmetric();
        link.mass *= f;
        for x in link.inertia.iter_mut() {
            *x *= f;
        }
    }
    Ok(Box::new(chain(&table, "robot")?))
}

#[cfg(test)]
mod perturbation_tests {
    use super::*;

    #[test]
    fn a_positive_definite_inertia_passes_and_an_indefinite_one_is_named() {
        let mut m = [[0.0; crate::dims::MAX_DOF]; crate::dims::MAX_DOF];
        (m[0][0], m[1][1], m[2][2], m[0][1], m[1][0]) = (2.0, 1.0, 1.0, 0.5, 0.5);
        assert!(cholesky_3(&m));
        (m[0][1], m[1][0]) = (1.5, 1.5);
        assert!(!cholesky_3(&m), "det of the 2x2 block is 2 - 2.25 < 0");
        assert!(indefinite_inertia(&Puma560::new(Puma560Params::default())).is_none());
        // Twice the published ranges still draws arms on the seeds the robustness map uses.
        for seed in 1..=10 {
            let mut rng = SplitMix64::new(seed, streams::PARAMETERS);
            let arm = Puma560::new(Puma560Params::default().perturbed(&draw_akb(2.0, &mut rng)));
            assert!(indefinite_inertia(&arm).is_none(), "seed {seed}");
        }
    }

    #[test]
    fn the_uncertainty_scale_goes_to_twice_the_published_ranges_and_no_further() {
        let config = std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        ));
        let load = |v: &str| {
            crate::config::Scenario::load_with(config, &[format!("robot.uncertainty.scale={v}")])
        };
        assert!(load("2").is_ok());
        let e = load("2.5").unwrap_err().to_string();
        assert!(
            e.contains("robot.uncertainty.scale") && e.contains("2.5"),
            "{e}"
        );
    }
}
