//! Stiffness (section IV, eq. 41–56): the wrenches the legs carry, how they bend, twist and
//! stretch them, and the platform's compliance and stiffness.
//!
//! Sign convention. The paper's virtual work (eq. 51–54) counts the leg deformations against
//! the load, so its deformation is `[δp; δΦ] = −C [F; T]`: the platform moves *against* the
//! load. Physically a load pushes the platform its own way, `+C [F; T]`; both are reported
//! (`deformation` in the paper's sign, `displacement` physical). C (and K = C⁻¹) are the
//! same symmetric positive-definite matrices in both: eq. 55's extra minus and eq. 56's
//! `K = −C` are OCR damage (a compliance and its stiffness are inverses).

use super::geometry::{frame, Geometry, GeometryError, Pose};
use super::vec3::{cross, dot, mul, sub};
use super::velocity::jacobians;
use nalgebra::{Matrix6, SMatrix, Vector6};
use thiserror::Error;

/// Section and material data of the legs (the paper's Table 6 by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Material {
    /// Young's modulus E (Pa).
    pub young: f64,
    /// Bending stiffness EI (N·m²).
    pub ei: f64,
    /// Section area A (m²).
    pub area: f64,
    /// Shear modulus G (Pa).
    pub shear: f64,
    /// Polar moment I_p (m⁴).
    pub polar: f64,
}

impl Default for Material {
    /// Table 6: E = 2.11e11 Pa, EI = 26502 N·m², A = 0.0013 m², G = 80e9 Pa, I_p = 120e-7 m⁴.
    fn default() -> Self {
        Material {
            young: 2.11e11,
            ei: 26502.0,
            area: 0.0013,
            shear: 80e9,
            polar: 120e-7,
        }
    }
}

/// Why a stiffness could not be formed.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum StiffnessError {
    /// A material constant that is not positive and finite.
    #[error("{field} = {value}: must be a positive finite number")]
    Material {
        /// `young`, `ei`, `area`, `shear` or `polar`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// The pose.
    #[error(transparent)]
    Pose(#[from] GeometryError),
    /// J is singular here: the platform has a motion no leg resists.
    #[error("the 6 × 6 Jacobian is singular at {pose:?}: no stiffness (a singular pose)")]
    Singular {
        /// (α, λ, Z_o).
        pose: [f64; 3],
    },
}

/// The decomposition coefficients of eq. 44.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Decomposition {
    /// s1p = τ1 · δ1 (torsion share of T1).
    pub s1p: f64,
    /// s1q = τ1 · (δ1 × R12) (bending share of T1).
    pub s1q: f64,
    /// s2p = ((C − A2) × f2) · δ2 (torsion from F_p2's offset).
    pub s2p: f64,
    /// s2q = ((C − A2) × f2) · (δ2 × f2) (bending from F_p2's offset).
    pub s2q: f64,
}

/// The stiffness model at a pose.
#[derive(Debug, Clone, Copy)]
pub struct Stiffness {
    /// J (6 × 6, eq. 22).
    pub jacobian: Matrix6<f64>,
    /// W (9 × 6, eq. 45): rows F_a1..3, F_p1, F_s, T_1p, T_1q, T_2p, T_2q; columns F_a1..3,
    /// F_p1, F_p2, T1.
    pub w: SMatrix<f64, 9, 6>,
    /// C^r = (K^r)⁻¹ (9 × 9, eq. 50), diagonal in W's row order.
    pub leg_compliance: SMatrix<f64, 9, 9>,
    /// C = J⁻¹ Wᵀ C^r W J⁻ᵀ (6 × 6; m/N, rad/(N·m)).
    pub compliance: Matrix6<f64>,
    /// K = C⁻¹.
    pub stiffness: Matrix6<f64>,
    /// s1p, s1q, s2p, s2q.
    pub decomposition: Decomposition,
    j_inv: Matrix6<f64>,
}

impl Stiffness {
    /// The wrench intensities [F_a1, F_a2, F_a3, F_p1, F_p2, T1] = −J⁻ᵀ [F; T] (eq. 41): what
    /// each leg's actuator and constraints carry under the load.
    pub fn leg_wrenches(&self, load: &Vector6<f64>) -> Vector6<f64> {
        -(self.j_inv.transpose() * load)
    }
    /// The paper's deformation, −C [F; T] (eq. 55).
    pub fn deformation(&self, load: &Vector6<f64>) -> Vector6<f64> {
        -(self.compliance * load)
    }
    /// The physical displacement of the platform, +C [F; T] (δp in m, δΦ in rad).
    pub fn displacement(&self, load: &Vector6<f64>) -> Vector6<f64> {
        self.compliance * load
    }
}

/// The leg stiffnesses of eq. 46–49 in W's row order: k_r1..3 = EA/r_i, k_p1,2 = 3EI/r³,
/// k_1p = G I_p / r1, k_1q = EI / r1, k_2p = G I_p / r2, k_2q = EI / r2.
pub fn leg_stiffnesses(lengths: [f64; 3], m: &Material) -> [f64; 9] {
    let [r1, r2, r3] = lengths;
    [
        m.young * m.area / r1,
        m.young * m.area / r2,
        m.young * m.area / r3,
        3.0 * m.ei / r1.powi(3),
        3.0 * m.ei / r2.powi(3),
        m.shear * m.polar / r1,
        m.ei / r1,
        m.shear * m.polar / r2,
        m.ei / r2,
    ]
}

/// The stiffness model at a pose.
///
/// ```
/// use cadence::model::parallel::{stiffness, Geometry, Material, Pose};
/// use nalgebra::Vector6;
/// let g = Geometry::new(1.2 / 3f64.sqrt(), 0.6 / 3f64.sqrt()).unwrap();
/// let pose = Pose { alpha: (-18.62f64).to_radians(), lambda: 12.4f64.to_radians(), zo: 1.36 };
/// let s = stiffness(&g, &pose, &Material::default()).unwrap();
/// let kc = s.stiffness * s.compliance;
/// assert!((kc - nalgebra::Matrix6::identity()).norm() < 1e-8);
/// let d = s.deformation(&Vector6::new(5.0, 10.0, 10.0, 0.0, 0.0, 0.0));
/// assert!(d.norm() > 1e-4 && d.norm() < 1e-2); // tenths of a millimetre and of a milliradian
/// ```
pub fn stiffness(
    g: &Geometry,
    pose: &Pose,
    material: &Material,
) -> Result<Stiffness, StiffnessError> {
    for (field, value) in [
        ("young", material.young),
        ("ei", material.ei),
        ("area", material.area),
        ("shear", material.shear),
        ("polar", material.polar),
    ] {
        if !(value.is_finite() && value > 0.0) {
            return Err(StiffnessError::Material { field, value });
        }
    }
    let j = jacobians(g, pose)?;
    let j_inv =
        j.j.try_inverse()
            .filter(|m| m.iter().all(|x| x.is_finite()))
            .ok_or(StiffnessError::Singular {
                pose: pose.as_array(),
            })?;
    let f = frame(g, pose.as_array());
    let cw = j.wrenches;
    let delta = |i: usize| mul(1.0 / f.length[i], f.leg[i]);
    let (d1, d2) = (delta(0), delta(1));
    let y = [0.0, 1.0, 0.0];
    let s1p = dot(cw.tau1, d1);
    let s1q = dot(cw.tau1, cross(d1, y));
    let a2 = f.arm[1];
    let lever = cross(sub(cw.d2, a2), cw.f2); // (C − A2) × f2
    let s2p = dot(lever, d2);
    let s2q = dot(lever, cross(d2, cw.f2));
    let mut w = SMatrix::<f64, 9, 6>::zeros();
    for k in 0..5 {
        w[(k, k)] = 1.0;
    }
    w[(5, 5)] = s1p;
    w[(6, 5)] = s1q;
    w[(7, 4)] = s2p;
    w[(8, 4)] = s2q;
    let k = leg_stiffnesses(f.length, material);
    let leg_compliance =
        SMatrix::<f64, 9, 9>::from_diagonal(&SMatrix::<f64, 9, 1>::from_fn(|i, _| 1.0 / k[i]));
    let inner = w.transpose() * leg_compliance * w;
    let compliance = j_inv * inner * j_inv.transpose();
    let compliance = (compliance + compliance.transpose()) * 0.5;
    let stiffness = compliance.try_inverse().ok_or(StiffnessError::Singular {
        pose: pose.as_array(),
    })?;
    Ok(Stiffness {
        jacobian: j.j,
        w,
        leg_compliance,
        compliance,
        stiffness: (stiffness + stiffness.transpose()) * 0.5,
        decomposition: Decomposition { s1p, s1q, s2p, s2q },
        j_inv,
    })
}

#[cfg(test)]
mod tests {
    use super::super::geometry::{coupled_origin, rotation};
    use super::*;
    use nalgebra::{Matrix3, Rotation3, Vector3};

    fn example() -> (Geometry, Pose) {
        let g = Geometry::new(1.2 / 3f64.sqrt(), 0.6 / 3f64.sqrt()).unwrap();
        (
            g,
            Pose {
                alpha: (-18.62f64).to_radians(),
                lambda: 12.4f64.to_radians(),
                zo: 1.36,
            },
        )
    }

    #[test]
    fn k_is_symmetric_positive_definite_and_inverts_c() {
        let (g, pose) = example();
        let s = stiffness(&g, &pose, &Material::default()).unwrap();
        let k = s.stiffness;
        assert!((k - k.transpose()).norm() < 1e-9 * k.norm());
        assert!((k * s.compliance - Matrix6::identity()).norm() < 1e-8);
        assert!(k.symmetric_eigenvalues().iter().all(|e| *e > 0.0));
        let d = s.decomposition;
        // T1's torsion and bending shares decompose a unit vector.
        assert!((d.s1p * d.s1p + d.s1q * d.s1q - 1.0).abs() < 1e-12);
    }

    /// The mechanism as springs: each wrench row's deformation measured on the geometry
    /// itself (a leg's length, the RPU tip's distance from its plane, Z'·Y, a body point at C
    /// from the UPU leg's plane), each with the compliance of the leg's modes it loads in
    /// series, and the platform moved (six coordinates, nothing constrained) until the springs
    /// balance the load: Newton on the equilibrium with finite-difference gradients.
    #[test]
    fn the_deformation_matches_an_equilibrium_of_springs_on_the_geometry() {
        let (g, pose) = example();
        let mat = Material::default();
        let s = stiffness(&g, &pose, &mat).unwrap();
        let f0 = frame(&g, pose.as_array());
        let r0 = Matrix3::from_fn(|i, j| f0.rotation[i][j]);
        let o0 = Vector3::new(f0.origin[0], f0.origin[1], f0.origin[2]);
        let cw = s_wrenches(&g, &pose);
        let c_body = r0.transpose() * (Vector3::from(cw.c) - o0); // C in platform coordinates
        let k = leg_stiffnesses(f0.length, &mat);
        let d = s.decomposition;
        let spring = [
            k[0],
            k[1],
            k[2],
            k[3],
            1.0 / (1.0 / k[4] + d.s2p * d.s2p / k[7] + d.s2q * d.s2q / k[8]),
            1.0 / (d.s1p * d.s1p / k[5] + d.s1q * d.s1q / k[6]),
        ];
        let b2 = Vector3::from(g.base_vertex(1));
        let measures = |x: &Vector6<f64>| -> [f64; 6] {
            let rot = Rotation3::new(Vector3::new(x[3], x[4], x[5])).into_inner() * r0;
            let o = o0 + Vector3::new(x[0], x[1], x[2]);
            let mut out = [0.0; 6];
            for i in 0..3 {
                let a = o + rot * Vector3::from(g.platform_vertex(i));
                out[i] = (a - Vector3::from(g.base_vertex(i))).norm() - f0.length[i];
            }
            let a1 = o + rot * Vector3::from(g.platform_vertex(0));
            out[3] = a1[1] + g.base / 2.0;
            let yp = rot.column(1).into_owned();
            let normal = Vector3::z().cross(&yp).normalize();
            out[4] = normal.dot(&(o + rot * c_body - b2));
            out[5] = -rot.column(2)[1];
            out
        };
        let solve = |load: Vector6<f64>| {
            let mut x = Vector6::zeros();
            let h = 1e-8;
            for _ in 0..6 {
                let m0 = measures(&x);
                let mut grads = [Vector6::zeros(); 6];
                for j in 0..6 {
                    let mut xp = x;
                    let mut xm = x;
                    xp[j] += h;
                    xm[j] -= h;
                    let (mp, mm) = (measures(&xp), measures(&xm));
                    for k in 0..6 {
                        grads[k][j] = (mp[k] - mm[k]) / (2.0 * h);
                    }
                }
                let mut hess = Matrix6::zeros();
                let mut force = -load;
                for k in 0..6 {
                    hess += spring[k] * grads[k] * grads[k].transpose();
                    force += spring[k] * m0[k] * grads[k];
                }
                x -= hess.try_inverse().unwrap() * force;
            }
            x
        };
        // a small load (1 % of the paper's): the linear model must hold to the nonlinearity.
        let load = Vector6::new(5.0, 10.0, 10.0, 0.0, 0.0, 0.0);
        let x = solve(load * 0.01);
        let want = s.displacement(&(load * 0.01));
        assert!(
            (x - want).norm() < 1e-4 * want.norm(),
            "equilibrium {x} vs C w {want}"
        );
        // and in the paper's sign the deformation is the opposite.
        assert!((s.deformation(&(load * 0.01)) + x).norm() < 1e-4 * want.norm());
        // at the paper's load the geometry's nonlinearity shows, and stays small.
        let full = solve(load);
        let rel = (full - s.displacement(&load)).norm() / full.norm();
        assert!(rel < 5e-3, "linear vs nonlinear at the full load: {rel}");
    }

    fn s_wrenches(g: &Geometry, pose: &Pose) -> super::super::velocity::ConstraintWrenches {
        let _ = (
            rotation(pose.alpha, pose.lambda),
            coupled_origin(g, pose.alpha, pose.lambda),
        );
        jacobians(g, pose).unwrap().wrenches
    }

    #[test]
    fn bad_material_is_named() {
        let (g, pose) = example();
        let m = Material {
            ei: -1.0,
            ..Material::default()
        };
        let e = stiffness(&g, &pose, &m).unwrap_err();
        assert!(e.to_string().starts_with("ei = -1"), "{e}");
    }
}
