//! `cadence pm`: seed 004's parallel manipulator from the command line, as JSON in SI units
//! (every angle also in degrees, under the same name with `_deg`).

use crate::experiments::command::{parsed, CommandEntry, CommandError, Host};
use crate::model::parallel::{
    forward_all, jacobians, motion, nearest, stiffness, FullPose, Geometry, Material, Pose,
};
use clap::{Args, CommandFactory, Parser, Subcommand};
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};
use serde_json::{json, Map, Value};

/// `cadence pm`.
pub const COMMAND: CommandEntry = CommandEntry {
    name: "pm",
    args: Pm::command,
    run: pm,
};

fn pm(m: &clap::ArgMatches, _host: &dyn Host) -> Result<String, CommandError> {
    let cli: Pm = parsed(m)?;
    run(&cli.cmd).map_err(CommandError::Usage)
}

/// Seed 004's parallel manipulator: inverse and forward position, velocity and acceleration,
/// stiffness, as JSON in SI units.
#[derive(Parser, Debug)]
#[command(name = "pm")]
pub struct Pm {
    #[command(subcommand)]
    cmd: PmCmd,
}

/// The pm subcommands.
#[derive(Subcommand, Debug)]
enum PmCmd {
    /// Leg lengths of a pose (eq. 10–11), and the pose's six coordinates.
    Inverse {
        #[command(flatten)]
        size: Size,
        #[command(flatten)]
        pose: PoseArgs,
    },
    /// Every pose with given leg lengths (the t2 polynomial, eq. 12–16), its roots, and the
    /// pose nearest --near.
    Forward {
        #[command(flatten)]
        size: Size,
        /// Leg lengths r1,r2,r3 (m).
        #[arg(long, allow_hyphen_values = true)]
        legs: String,
        /// Pick the solution nearest this alpha,lambda,zo (rad, rad, m).
        #[arg(long, allow_hyphen_values = true)]
        near: Option<String>,
    },
    /// The 6 × 6 Jacobian, the decoupling Jacobians, and the motion for given rates (and
    /// accelerations) of alpha, lambda, zo.
    Velocity {
        #[command(flatten)]
        size: Size,
        #[command(flatten)]
        pose: PoseArgs,
        /// Rates alphȧ,λ̇,Ż_o (rad/s, rad/s, m/s).
        #[arg(long, allow_hyphen_values = true)]
        rates: String,
        /// Accelerations α̈,λ̈,Z̈_o (rad/s², rad/s², m/s²).
        #[arg(long, allow_hyphen_values = true)]
        accels: Option<String>,
    },
    /// The stiffness and compliance matrices and the deformation under a load (section IV).
    Stiffness {
        #[command(flatten)]
        size: Size,
        #[command(flatten)]
        pose: PoseArgs,
        /// Load force fx,fy,fz (N) at O'.
        #[arg(long, allow_hyphen_values = true, default_value = "0,0,0")]
        force: String,
        /// Load torque tx,ty,tz (N·m) about O'.
        #[arg(long, allow_hyphen_values = true, default_value = "0,0,0")]
        torque: String,
        /// Young's modulus (Pa).
        #[arg(long, allow_negative_numbers = true)]
        young: Option<f64>,
        /// Bending stiffness EI (N·m²).
        #[arg(long, allow_negative_numbers = true)]
        ei: Option<f64>,
        /// Leg section area (m²).
        #[arg(long, allow_negative_numbers = true)]
        area: Option<f64>,
        /// Shear modulus (Pa).
        #[arg(long, allow_negative_numbers = true)]
        shear: Option<f64>,
        /// Polar moment of the section (m⁴).
        #[arg(long, allow_negative_numbers = true)]
        polar: Option<f64>,
    },
}

/// The triangles.
#[derive(Args, Debug)]
struct Size {
    /// E: distance from O to each base vertex (m).
    #[arg(long, allow_negative_numbers = true)]
    base: f64,
    /// e: distance from O' to each platform vertex (m).
    #[arg(long, allow_negative_numbers = true)]
    platform: f64,
}

/// A pose (α, λ, Z_o), angles in rad or in degrees.
#[derive(Args, Debug)]
struct PoseArgs {
    /// α (rad).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "alpha_deg")]
    alpha: Option<f64>,
    /// α (degrees).
    #[arg(long, allow_negative_numbers = true)]
    alpha_deg: Option<f64>,
    /// λ (rad).
    #[arg(long, allow_negative_numbers = true, conflicts_with = "lambda_deg")]
    lambda: Option<f64>,
    /// λ (degrees).
    #[arg(long, allow_negative_numbers = true)]
    lambda_deg: Option<f64>,
    /// Z_o (m).
    #[arg(long, allow_negative_numbers = true)]
    zo: f64,
}

impl PoseArgs {
    fn pose(&self) -> Result<Pose, String> {
        let angle = |rad: Option<f64>, deg: Option<f64>, name: &str| match (rad, deg) {
            (Some(r), _) => Ok(r),
            (None, Some(d)) => Ok(d.to_radians()),
            (None, None) => Err(format!("--{name} or --{name}-deg is required")),
        };
        Ok(Pose {
            alpha: angle(self.alpha, self.alpha_deg, "alpha")?,
            lambda: angle(self.lambda, self.lambda_deg, "lambda")?,
            zo: self.zo,
        })
    }
}

/// Three comma-separated numbers; `flag` names the option in the error.
pub fn triple(text: &str, flag: &str) -> Result<[f64; 3], String> {
    let parts: Vec<&str> = text.split(',').map(str::trim).collect();
    if parts.len() != 3 {
        return Err(format!(
            "--{flag} {text:?}: takes three comma-separated numbers, got {}",
            parts.len()
        ));
    }
    let mut out = [0.0; 3];
    for (o, p) in out.iter_mut().zip(&parts) {
        *o = p
            .parse::<f64>()
            .map_err(|_| format!("--{flag} {text:?}: {p:?} is not a number"))?;
        if !o.is_finite() {
            return Err(format!("--{flag} {text:?}: {p} is not finite"));
        }
    }
    Ok(out)
}

fn geometry(s: &Size) -> Result<Geometry, String> {
    Geometry::new(s.base, s.platform).map_err(|e| e.to_string())
}

fn angle(map: &mut Map<String, Value>, name: &str, rad: f64) {
    map.insert(name.to_string(), json!(rad));
    map.insert(format!("{name}_deg"), json!(rad.to_degrees()));
}

fn full_pose(p: &FullPose) -> Map<String, Value> {
    let mut m = Map::new();
    angle(&mut m, "alpha", p.alpha);
    angle(&mut m, "beta", p.beta);
    angle(&mut m, "lambda", p.lambda);
    m.insert("xo".into(), json!(p.xo));
    m.insert("yo".into(), json!(p.yo));
    m.insert("zo".into(), json!(p.zo));
    m
}

fn rows6(m: &Matrix6<f64>) -> Value {
    json!((0..6)
        .map(|i| (0..6).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

fn rows3(m: &Matrix3<f64>) -> Value {
    json!((0..3)
        .map(|i| (0..3).map(|j| m[(i, j)]).collect::<Vec<_>>())
        .collect::<Vec<_>>())
}

fn vec3(v: &Vector3<f64>) -> Value {
    json!([v[0], v[1], v[2]])
}

/// Runs a pm subcommand; the JSON text, or the error for exit status 2.
fn run(cmd: &PmCmd) -> Result<String, String> {
    let value = match cmd {
        PmCmd::Inverse { size, pose } => {
            let g = geometry(size)?;
            let pose = pose.pose()?;
            let legs = g.inverse(&pose).map_err(|e| e.to_string())?;
            json!({"legs": legs, "pose": full_pose(&g.full_pose(&pose))})
        }
        PmCmd::Forward { size, legs, near } => {
            let g = geometry(size)?;
            let legs = triple(legs, "legs")?;
            let near = near.as_deref().map(|n| triple(n, "near")).transpose()?;
            let found = forward_all(&g, legs).map_err(|e| e.to_string())?;
            let solutions: Vec<Value> = found
                .solutions
                .iter()
                .map(|s| {
                    let mut m = Map::new();
                    m.insert("t2".into(), json!(s.t2));
                    m.insert("t1".into(), json!(s.t1));
                    m.extend(full_pose(&s.full));
                    m.insert("residual".into(), json!(s.residual));
                    Value::Object(m)
                })
                .collect();
            let nearest = near.and_then(|n| nearest(&found.solutions, &Pose::from_array(n)));
            json!({
                "polynomial_degree": found.polynomial.degree(),
                "t2_roots": {"real": found.real_roots, "complex": found.complex_roots},
                "solutions": solutions,
                "nearest": nearest,
            })
        }
        PmCmd::Velocity {
            size,
            pose,
            rates,
            accels,
        } => {
            let g = geometry(size)?;
            let pose = pose.pose()?;
            let r = Vector3::from(triple(rates, "rates")?);
            let a = accels.as_deref().map(|a| triple(a, "accels")).transpose()?;
            let j = jacobians(&g, &pose).map_err(|e| e.to_string())?;
            let m = motion(&g, &pose, &r, &Vector3::from(a.unwrap_or([0.0; 3])))
                .map_err(|e| e.to_string())?;
            let mut out = json!({
                "J": rows6(&j.j),
                "J_v": rows3(&j.j_v),
                "J_omega": rows3(&j.j_omega),
                "J_legs": rows3(&j.leg_rates),
                "v": vec3(&m.v),
                "omega": vec3(&m.omega),
                "leg_velocity": vec3(&m.leg_velocity),
            });
            if a.is_some() {
                out["a"] = vec3(&m.a);
                out["epsilon"] = vec3(&m.epsilon);
                out["leg_acceleration"] = vec3(&m.leg_acceleration);
            }
            out
        }
        PmCmd::Stiffness {
            size,
            pose,
            force,
            torque,
            young,
            ei,
            area,
            shear,
            polar,
        } => {
            let g = geometry(size)?;
            let pose = pose.pose()?;
            let d = Material::default();
            let material = Material {
                young: young.unwrap_or(d.young),
                ei: ei.unwrap_or(d.ei),
                area: area.unwrap_or(d.area),
                shear: shear.unwrap_or(d.shear),
                polar: polar.unwrap_or(d.polar),
            };
            let f = triple(force, "force")?;
            let t = triple(torque, "torque")?;
            let s = stiffness(&g, &pose, &material).map_err(|e| e.to_string())?;
            let load = Vector6::new(f[0], f[1], f[2], t[0], t[1], t[2]);
            let v6 = |v: Vector6<f64>| json!(v.iter().copied().collect::<Vec<_>>());
            json!({
                "K": rows6(&s.stiffness),
                "C": rows6(&s.compliance),
                "deformation": v6(s.deformation(&load)),
                "displacement": v6(s.displacement(&load)),
                "leg_wrenches": v6(s.leg_wrenches(&load)),
                "W": (0..9).map(|i| (0..6).map(|j| s.w[(i, j)]).collect::<Vec<_>>()).collect::<Vec<_>>(),
                "leg_compliance": (0..9).map(|i| s.leg_compliance[(i, i)]).collect::<Vec<_>>(),
                "decomposition": {"s1p": s.decomposition.s1p, "s1q": s.decomposition.s1q,
                                  "s2p": s.decomposition.s2p, "s2q": s.decomposition.s2q},
                "material": {"young": material.young, "ei": material.ei, "area": material.area,
                             "shear": material.shear, "polar": material.polar},
            })
        }
    };
    serde_json::to_string_pretty(&value).map_err(|e| e.to_string())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn lists_take_negative_numbers_and_name_the_flag_when_wrong() {
        assert_eq!(triple("-5,10,10", "force").unwrap(), [-5.0, 10.0, 10.0]);
        let e = triple("1,2", "legs").unwrap_err();
        assert!(e.contains("--legs") && e.contains("three"), "{e}");
        let e = triple("1,x,2", "rates").unwrap_err();
        assert!(e.contains("\"x\" is not a number"), "{e}");
    }
}
