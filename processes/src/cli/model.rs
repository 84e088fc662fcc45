//! `cadence model`: a scenario's robot model (or a D-H file's chain) evaluated at a state, or
//! the closed-form inverse kinematics of a lift carrying a planar 3R arm, as JSON.

use super::outcome::printed;
use super::Outcome;
use std::path::{Path, PathBuf};

/// Evaluate a scenario's robot model (or a D-H file's chain) at a state and print JSON: M,
/// C·q̇, g, τ.
#[derive(clap::Args, Debug)]
pub struct ModelArgs {
    /// Scenario file.
    #[arg(long, required_unless_present = "chain", conflicts_with = "chain")]
    config: Option<PathBuf>,
    /// A D-H file (config/robots/*.toml) evaluated as it is written: unperturbed, the
    /// locked joints at 0, no friction.
    #[arg(long)]
    chain: Option<PathBuf>,
    /// With --chain: a point-mass payload at the tool, kg.
    #[arg(
        long,
        requires = "chain",
        default_value_t = 0.0,
        allow_hyphen_values = true
    )]
    payload: f64,
    /// Which model: the controller's `nominal` one, or the `plant` as simulated (perturbed,
    /// with payload; friction and disturbances are not part of the rigid-body model).
    #[arg(long, default_value = "nominal", value_parser = ["nominal", "plant"])]
    which: String,
    /// Positions, comma-separated (default zeros).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    q: Vec<f64>,
    /// Velocities, comma-separated (default zeros).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    qd: Vec<f64>,
    /// Accelerations, comma-separated (default zeros).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    qdd: Vec<f64>,
    /// Inverse kinematics instead: tool target x,y,z,phi (a lift carrying a planar 3R arm).
    #[arg(long, value_delimiter = ',', allow_hyphen_values = true)]
    ik: Vec<f64>,
    /// Elbow branch for --ik.
    #[arg(long, default_value = "up", value_parser = ["up", "down"])]
    elbow: String,
}

/// Evaluate, or solve the inverse kinematics.
pub fn model(a: ModelArgs) -> Outcome {
    printed(match (&a.config, &a.chain) {
        (_, Some(file)) if a.ik.is_empty() => chain(file, a.payload, &a.q, &a.qd, &a.qdd),
        (Some(config), None) if a.ik.is_empty() => scenario(config, &a.which, &a.q, &a.qd, &a.qdd),
        (Some(config), None) => ik(config, &a.ik, &a.elbow),
        _ => Err("--ik needs --config (a scenario with a lift and planar 3R arm)".into()),
    })
}

/// Checks the state's lengths against `n` joints and that every value is finite.
fn check_state(n: usize, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<(), String> {
    for (flag, v) in [("q", q), ("qd", qd), ("qdd", qdd)] {
        if !v.is_empty() && v.len() != n {
            return Err(format!(
                "--{flag} has {} values, the robot has {n} joints",
                v.len()
            ));
        }
        if let Some(x) = v.iter().find(|x| !x.is_finite()) {
            return Err(format!("--{flag} contains {x}, which is not finite"));
        }
    }
    Ok(())
}

/// `--chain FILE`: the D-H file's chain as written, with a payload at the tool.
fn chain(file: &Path, payload: f64, q: &[f64], qd: &[f64], qdd: &[f64]) -> Result<String, String> {
    use cadence::model::evaluate::evaluate;
    use cadence::model::Manipulator as _;
    if !(payload.is_finite() && payload >= 0.0) {
        return Err(format!(
            "--payload {payload}: must be a finite mass >= 0 kg"
        ));
    }
    let section = cadence::config::ChainSection::from_file(file, "--chain")
        .map_err(|e| format!("{}: {e}", file.display()))?;
    for (field, v) in [("gravity", section.gravity), ("tool", section.tool)] {
        if v.iter().any(|x| !x.is_finite()) {
            return Err(format!(
                "{}: {field} = {v:?}: must be finite",
                file.display()
            ));
        }
    }
    let mut chain = cadence::tasks::builders::chain(&section, "--chain")
        .map_err(|e| format!("{}: {e}", file.display()))?;
    chain.set_payload(payload);
    check_state(chain.dof(), q, qd, qdd)?;
    let e = evaluate(&chain, Some(&chain), q, qd, qdd);
    serde_json::to_string_pretty(&e).map_err(|e| e.to_string())
}

/// `--config FILE`: the scenario's nominal or plant model.
fn scenario(
    config: &Path,
    which: &str,
    q: &[f64],
    qd: &[f64],
    qdd: &[f64],
) -> Result<String, String> {
    use cadence::model::evaluate::evaluate;
    use cadence::tasks::models;
    let s = cadence::config::Scenario::load(config).map_err(|e| e.to_string())?;
    check_state(s.robot.dof, q, qd, qdd)?;
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let model = match which {
        "plant" => models::plant(&setup),
        _ => models::nominal(&setup),
    }
    .map_err(|e| e.to_string())?;
    // The tool's kinematics, where the arm is a chain (masses do not change it).
    let spec = match which {
        "plant" => s.robot.model_spec(),
        _ => s.nominal_model(),
    };
    let chain = match &spec.chain {
        Some(c) => Some(cadence::tasks::builders::chain(c, "robot").map_err(|e| e.to_string())?),
        None => None,
    };
    let e = evaluate(&*model, chain.as_ref(), q, qd, qdd);
    serde_json::to_string_pretty(&e).map_err(|e| e.to_string())
}

/// `--ik x,y,z,phi`: both elbow branches' closed form, the one asked for.
fn ik(config: &Path, target: &[f64], elbow: &str) -> Result<String, String> {
    use cadence::model::kinematics::{Elbow, LiftPlanar3rIk};
    let s = cadence::config::Scenario::load(config).map_err(|e| e.to_string())?;
    if target.len() != 4 {
        return Err(format!(
            "--ik takes x,y,z,phi (4 values), got {}",
            target.len()
        ));
    }
    let ik = s
        .robot
        .chain
        .as_ref()
        .and_then(|c| {
            let (convention, links) = cadence::tasks::builders::chain_table(c);
            LiftPlanar3rIk::from_table(convention, &links)
        })
        .ok_or_else(|| {
            "--ik needs a lift carrying a planar 3R arm (standard D-H: a prismatic joint, then three revolute joints about parallel axes)"
                .to_string()
        })?;
    let elbow = match elbow {
        "down" => Elbow::Down,
        _ => Elbow::Up,
    };
    let q = ik
        .solve(target[0], target[1], target[2], target[3], elbow)
        .map_err(|e| e.to_string())?;
    serde_json::to_string_pretty(&serde_json::json!({"target": target, "elbow": format!("{elbow:?}").to_lowercase(), "q": q}))
        .map_err(|e| e.to_string())
}
