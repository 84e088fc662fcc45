//! The mechanism's geometry (the paper's eq. 5–11): base and platform triangles, the
//! platform frame from (α, λ, Z_o) with the coupled X_o, Y_o, and the legs.

use super::vec3::{add, cross, mat_vec, norm, sub, v3, M3, V3};
use crate::ad::Scalar;
use thiserror::Error;

const SQRT3: f64 = 1.732_050_807_568_877_2;

/// Base and platform sizes: the distances E from O to each base vertex B_i and e from O' to
/// each platform vertex A_i (m).
///
/// ```
/// use cadence::model::parallel::{Geometry, Pose};
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let legs = g.inverse(&Pose { alpha: 0.1, lambda: 0.05, zo: 1.6 }).unwrap();
/// assert!(legs.iter().all(|r| *r > 1.5 && *r < 1.7));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Geometry {
    /// E (m).
    pub base: f64,
    /// e (m).
    pub platform: f64,
}

/// The independent pose parameters θ = (α, λ, Z_o): YXZ Euler angles α (about Y) and λ
/// (about Z'), β = 0 by the constraints, and the platform centre's height.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Pose {
    /// α (rad).
    pub alpha: f64,
    /// λ (rad).
    pub lambda: f64,
    /// Z_o (m).
    pub zo: f64,
}

impl Pose {
    /// As the vector (α, λ, Z_o).
    pub fn as_array(&self) -> [f64; 3] {
        [self.alpha, self.lambda, self.zo]
    }
    /// From the vector (α, λ, Z_o).
    pub fn from_array(a: [f64; 3]) -> Self {
        Pose {
            alpha: a[0],
            lambda: a[1],
            zo: a[2],
        }
    }
}

/// The platform's six pose coordinates: what (α, λ, Z_o) imply through the constraints.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct FullPose {
    /// α (rad).
    pub alpha: f64,
    /// β (rad): 0 on this mechanism.
    pub beta: f64,
    /// λ (rad).
    pub lambda: f64,
    /// X_o (m).
    pub xo: f64,
    /// Y_o (m).
    pub yo: f64,
    /// Z_o (m).
    pub zo: f64,
}

/// A geometry or a pose the model cannot take.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum GeometryError {
    /// A size that is not a positive finite number.
    #[error("{field} = {value}: must be a positive finite length (m)")]
    Size {
        /// `base` or `platform`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// A pose coordinate that is not finite.
    #[error("{field} = {value}: must be finite")]
    NotFinite {
        /// `alpha`, `lambda` or `zo`.
        field: &'static str,
        /// The value given.
        value: f64,
    },
    /// cos λ = 0 puts O' at infinity (X_o = … / cos λ, eq. 9): the UPU leg's plane and the
    /// platform's Y' axis are then both vertical-free and the coupling has no solution.
    #[error("lambda = {value} rad: cos λ = 0 (λ = ±90°), where X_o = … / cos λ has no value")]
    Lambda {
        /// The value given.
        value: f64,
    },
}

/// Where the platform is: its rotation, its centre, and the three legs.
#[derive(Debug, Clone, Copy)]
pub struct Frame<S> {
    /// The rotation from the platform frame to the base frame (eq. 8 with β = 0); its columns
    /// are X', Y', Z'.
    pub rotation: M3<S>,
    /// O' (m).
    pub origin: V3<S>,
    /// e_i = R ᵐA_i, from O' to A_i in base coordinates.
    pub arm: [V3<S>; 3],
    /// A_i − B_i.
    pub leg: [V3<S>; 3],
    /// r_i = |A_i − B_i|.
    pub length: [S; 3],
}

impl Geometry {
    /// A geometry; both sizes must be positive and finite.
    pub fn new(base: f64, platform: f64) -> Result<Self, GeometryError> {
        for (field, value) in [("base", base), ("platform", platform)] {
            if !(value.is_finite() && value > 0.0) {
                return Err(GeometryError::Size { field, value });
            }
        }
        Ok(Geometry { base, platform })
    }

    /// B_i in the base frame (eq. 5), i = 0, 1, 2 for B1, B2, B3.
    pub fn base_vertex(&self, i: usize) -> [f64; 3] {
        vertex(self.base, i)
    }

    /// ᵐA_i in the platform frame (eq. 5).
    pub fn platform_vertex(&self, i: usize) -> [f64; 3] {
        vertex(self.platform, i)
    }

    /// Checks a pose: finite, |λ| < 90°.
    pub fn check(&self, pose: &Pose) -> Result<(), GeometryError> {
        for (field, value) in [
            ("alpha", pose.alpha),
            ("lambda", pose.lambda),
            ("zo", pose.zo),
        ] {
            if !value.is_finite() {
                return Err(GeometryError::NotFinite { field, value });
            }
        }
        if pose.lambda.cos().abs() <= 1e-9 {
            return Err(GeometryError::Lambda { value: pose.lambda });
        }
        Ok(())
    }

    /// The inverse position model (eq. 10–11): leg lengths r1, r2, r3 of a pose.
    pub fn inverse(&self, pose: &Pose) -> Result<[f64; 3], GeometryError> {
        self.check(pose)?;
        Ok(frame(self, pose.as_array()).length)
    }

    /// The six pose coordinates of (α, λ, Z_o) (eq. 9, with X_o's sign derived: see
    /// docs/seed-004.md).
    pub fn full_pose(&self, pose: &Pose) -> FullPose {
        let (xo, yo) = coupled_origin(self, pose.alpha, pose.lambda);
        FullPose {
            alpha: pose.alpha,
            beta: 0.0,
            lambda: pose.lambda,
            xo,
            yo,
            zo: pose.zo,
        }
    }
}

/// Vertex i of an equilateral triangle of circumradius `d` (eq. 5): (√3 d/2, −d/2),
/// (0, d), (−√3 d/2, −d/2).
fn vertex(d: f64, i: usize) -> [f64; 3] {
    match i {
        0 => [SQRT3 * d / 2.0, -d / 2.0, 0.0],
        1 => [0.0, d, 0.0],
        _ => [-SQRT3 * d / 2.0, -d / 2.0, 0.0],
    }
}

/// P(λ) with X_o = cos α · P(λ): P = sin λ (3E + √3 e sin λ − e cos λ) / (2 cos λ), and its
/// first two derivatives, written as ½[3E tan λ + √3 e (sec λ − cos λ) − e sin λ].
pub fn coupling_p<S: Scalar>(g: &Geometry, lambda: S) -> [S; 3] {
    let (big, small) = (g.base, g.platform);
    let (s, c) = lambda.sin_cos();
    let one = S::constant(1.0);
    let sec = one / c;
    let tan = s * sec;
    let p = (tan.scale(3.0 * big) + (sec - c).scale(SQRT3 * small) - s.scale(small)).scale(0.5);
    let p1 = (sec * sec).scale(3.0 * big) + (sec * tan + s).scale(SQRT3 * small) - c.scale(small);
    let p2 = (sec * sec * tan).scale(6.0 * big)
        + (sec * tan * tan + sec * sec * sec + c).scale(SQRT3 * small)
        + s.scale(small);
    [p, p1.scale(0.5), p2.scale(0.5)]
}

/// Y_o(λ) = ½(−E − √3 e sin λ + e cos λ) (eq. 9) and its first two derivatives.
pub fn coupling_y<S: Scalar>(g: &Geometry, lambda: S) -> [S; 3] {
    let (big, small) = (g.base, g.platform);
    let (s, c) = lambda.sin_cos();
    let y = (S::constant(-big) - s.scale(SQRT3 * small) + c.scale(small)).scale(0.5);
    let y1 = (-(c.scale(SQRT3 * small)) - s.scale(small)).scale(0.5);
    let y2 = (s.scale(SQRT3 * small) - c.scale(small)).scale(0.5);
    [y, y1, y2]
}

/// (X_o, Y_o) from (α, λ): the coupling the RPU and UPU legs impose.
pub fn coupled_origin<S: Scalar>(g: &Geometry, alpha: S, lambda: S) -> (S, S) {
    let p = coupling_p(g, lambda)[0];
    (alpha.cos() * p, coupling_y(g, lambda)[0])
}

/// The rotation of eq. 8 (YXZ Euler angles with β = 0): R = R_y(α) R_z(λ).
pub fn rotation<S: Scalar>(alpha: S, lambda: S) -> M3<S> {
    let (sa, ca) = alpha.sin_cos();
    let (sl, cl) = lambda.sin_cos();
    let z = S::zero();
    [
        [ca * cl, -(ca * sl), sa],
        [sl, cl, z],
        [-(sa * cl), sa * sl, ca],
    ]
}

/// The platform's frame and legs at θ = (α, λ, Z_o), in any scalar.
pub fn frame<S: Scalar>(g: &Geometry, theta: [S; 3]) -> Frame<S> {
    let [alpha, lambda, zo] = theta;
    let rotation = rotation(alpha, lambda);
    let (xo, yo) = coupled_origin(g, alpha, lambda);
    let origin = [xo, yo, zo];
    let mut arm = [[S::zero(); 3]; 3];
    let mut leg = [[S::zero(); 3]; 3];
    let mut length = [S::zero(); 3];
    for i in 0..3 {
        let a = g.platform_vertex(i);
        let b = g.base_vertex(i);
        arm[i] = mat_vec(&rotation, v3(a[0], a[1], a[2]));
        leg[i] = sub(add(origin, arm[i]), v3(b[0], b[1], b[2]));
        length[i] = norm(leg[i]);
    }
    Frame {
        rotation,
        origin,
        arm,
        leg,
        length,
    }
}

/// The three constraint functions that define the mechanism, each zero on it: the RPU
/// leg's tip stays in its plane y = −E/2; Z' stays perpendicular to that leg's R axes (Y);
/// O' − B2 stays in the UPU leg's plane through Z and Y'. Written from the joint axes alone
/// (eq. 3–4), not from the coupling: a test holds the coupling to them, and the stiffness
/// check builds its springs on them.
pub fn constraint_residuals(g: &Geometry, rotation: &M3<f64>, origin: [f64; 3]) -> [f64; 3] {
    let a1 = add(origin, mat_vec(rotation, g.platform_vertex(0)));
    let z_prime = [rotation[0][2], rotation[1][2], rotation[2][2]];
    let y_prime = [rotation[0][1], rotation[1][1], rotation[2][1]];
    let normal = cross([0.0, 0.0, 1.0], y_prime);
    let n = norm(normal);
    let b2 = g.base_vertex(1);
    [
        a1[1] + g.base / 2.0,
        z_prime[1],
        super::vec3::dot(normal, sub(origin, b2)) / n,
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::ad::Jet;

    fn g() -> Geometry {
        Geometry::new(0.60, 0.40).unwrap()
    }

    #[test]
    fn the_coupling_satisfies_the_joint_constraints_at_any_pose() {
        let g = g();
        for &(a, l) in &[
            (0.0, 0.0),
            (0.3, -0.2),
            (-0.7, 0.6),
            (1.2, 1.1),
            (-0.2, -1.3),
        ] {
            let f = frame(&g, [a, l, 1.4]);
            let r = constraint_residuals(&g, &f.rotation, f.origin);
            for (k, x) in r.iter().enumerate() {
                assert!(x.abs() < 1e-14, "α {a}, λ {l}: constraint {k} = {x}");
            }
        }
    }

    #[test]
    fn the_paper_s_closed_form_leg_lengths_eq_11_agree_with_the_vectors() {
        // eq. 11, as printed (its X_o is the derived one, with the + sign).
        let g = g();
        let (big, e) = (g.base, g.platform);
        for &(a, l, z) in &[(0.2f64, 0.1f64, 1.5), (-0.4, 0.5, 1.2), (0.9, -0.7, 1.9)] {
            let (sa, ca) = a.sin_cos();
            let (sl, cl) = l.sin_cos();
            let r1 = (3.0 * big * ca * sl - SQRT3 * big * cl + SQRT3 * e * ca).powi(2)
                / (4.0 * cl * cl)
                + 0.25 * (e * sa * sl - 2.0 * z + SQRT3 * e * sa * cl).powi(2);
            let k = 3.0 * big - 3.0 * e * cl + SQRT3 * e * sl;
            let r2 = (z + e * sa * sl).powi(2)
                + 0.25 * k * k
                + ca * ca * sl * sl / (4.0 * cl * cl) * k * k;
            let lengths = g
                .inverse(&Pose {
                    alpha: a,
                    lambda: l,
                    zo: z,
                })
                .unwrap();
            assert!(
                (lengths[0] * lengths[0] - r1).abs() < 1e-12,
                "r1² {} vs {}",
                lengths[0].powi(2),
                r1
            );
            assert!(
                (lengths[1] * lengths[1] - r2).abs() < 1e-12,
                "r2² {} vs {}",
                lengths[1].powi(2),
                r2
            );
        }
    }

    #[test]
    fn coupling_derivatives_match_jets() {
        let g = g();
        for &l in &[-1.2, -0.3, 0.0, 0.4, 1.3] {
            let jet = Jet::<3>::variable(l);
            let p = coupling_p(&g, jet)[0];
            let y = coupling_y(&g, jet)[0];
            let pf = coupling_p(&g, l);
            let yf = coupling_y(&g, l);
            assert!((p.derivative(1) - pf[1]).abs() < 1e-12 * pf[1].abs().max(1.0));
            assert!((p.derivative(2) - pf[2]).abs() < 1e-11 * pf[2].abs().max(1.0));
            assert!((y.derivative(1) - yf[1]).abs() < 1e-14);
            assert!((y.derivative(2) - yf[2]).abs() < 1e-14);
        }
    }

    #[test]
    fn bad_sizes_and_poses_are_named() {
        assert!(matches!(
            Geometry::new(-1.0, 0.4),
            Err(GeometryError::Size { field: "base", .. })
        ));
        assert!(matches!(
            Geometry::new(0.6, f64::NAN),
            Err(GeometryError::Size {
                field: "platform",
                ..
            })
        ));
        let e = g()
            .inverse(&Pose {
                alpha: 0.0,
                lambda: std::f64::consts::FRAC_PI_2,
                zo: 1.0,
            })
            .unwrap_err();
        assert!(e.to_string().contains("lambda = 1.57"), "{e}");
        let e = g()
            .inverse(&Pose {
                alpha: f64::INFINITY,
                lambda: 0.0,
                zo: 1.0,
            })
            .unwrap_err();
        assert!(e.to_string().contains("alpha"), "{e}");
    }
}
