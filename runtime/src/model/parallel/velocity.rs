//! Velocity and acceleration (eq. 17–40): the 6 × 6 Jacobian of three actuation rows and
//! three constraint rows, the decoupling Jacobians from (α̇, λ̇, Ż_o) to v and ω, the leg-rate
//! Jacobian, and the Hessians of the second-order terms.

use super::geometry::{coupling_p, coupling_y, frame, Frame, Geometry, GeometryError, Pose};
use super::vec3::{cross, mul, norm, sub, M3};
use crate::ad::Scalar;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// J01 = ∂O'/∂θ and J02 (ω = J02 θ̇), θ = (α, λ, Z_o) (eq. 24–25).
pub fn decoupling<S: Scalar>(g: &Geometry, theta: [S; 3]) -> (M3<S>, M3<S>) {
    let [alpha, lambda, _] = theta;
    let (sa, ca) = alpha.sin_cos();
    let p = coupling_p(g, lambda);
    let y = coupling_y(g, lambda);
    let (z, one) = (S::zero(), S::constant(1.0));
    let j01 = [[-(sa * p[0]), ca * p[1], z], [z, y[1], z], [z, z, one]];
    let j02 = [[z, sa, z], [one, z, z], [z, ca, z]];
    (j01, j02)
}

/// The actuation rows [δ_iᵀ, (e_i × δ_i)ᵀ] (eq. 17): leg i's rate is this row times [v; ω].
pub fn actuation_rows<S: Scalar>(f: &Frame<S>) -> [[S; 6]; 3] {
    let mut rows = [[S::zero(); 6]; 3];
    for i in 0..3 {
        let inv = S::constant(1.0) / f.length[i];
        let d = mul(inv, f.leg[i]);
        let m = cross(f.arm[i], d);
        rows[i] = [d[0], d[1], d[2], m[0], m[1], m[2]];
    }
    rows
}

/// The leg-rate Jacobian J_θ = ∂r/∂θ = J_α [J01; J02].
pub fn leg_rate_jacobian<S: Scalar>(g: &Geometry, theta: [S; 3]) -> M3<S> {
    let f = frame(g, theta);
    let rows = actuation_rows(&f);
    let (j01, j02) = decoupling(g, theta);
    let mut out = [[S::zero(); 3]; 3];
    for i in 0..3 {
        for k in 0..3 {
            let mut s = S::zero();
            for j in 0..3 {
                s = s + rows[i][j] * j01[j][k] + rows[i][3 + j] * j02[j][k];
            }
            out[i][k] = s;
        }
    }
    out
}

/// The constraint wrenches of eq. 18–21 at a pose (unit lines and where they act).
#[derive(Debug, Clone, Copy)]
pub struct ConstraintWrenches {
    /// f1 = Y, the RPU leg's constraint force, through A1 (d1 = e1).
    pub f1: [f64; 3],
    /// d1 = A1 − O'.
    pub d1: [f64; 3],
    /// f2 = R22 = Z × Y' / |Z × Y'|, the UPU leg's constraint force, through C.
    pub f2: [f64; 3],
    /// d2 = C − O' (eq. 20); C is where R21 meets R24.
    pub d2: [f64; 3],
    /// τ1 = R12 × R13 = Y × Z', the RPU leg's constraint torque.
    pub tau1: [f64; 3],
    /// The point C (eq. 20).
    pub c: [f64; 3],
}

/// The constraint wrenches at a frame.
pub fn constraint_wrenches(g: &Geometry, f: &Frame<f64>, pose: &Pose) -> ConstraintWrenches {
    let r = &f.rotation;
    let y_prime = [r[0][1], r[1][1], r[2][1]];
    let z_prime = [r[0][2], r[1][2], r[2][2]];
    let y = [0.0, 1.0, 0.0];
    let w = cross([0.0, 0.0, 1.0], y_prime);
    let f2 = mul(1.0 / norm(w), w);
    let (sa, _) = pose.alpha.sin_cos();
    let (sl, cl) = pose.lambda.sin_cos();
    let c = [0.0, g.base, pose.zo + (g.base - f.origin[1]) * sa * sl / cl];
    ConstraintWrenches {
        f1: y,
        d1: f.arm[0],
        f2,
        d2: sub(c, f.origin),
        tau1: cross(y, z_prime),
        c,
    }
}

/// Everything first-order at a pose.
#[derive(Debug, Clone, Copy)]
pub struct Jacobians {
    /// J (6 × 6): rows 1–3 actuation [δ_iᵀ, (e_i × δ_i)ᵀ], rows 4–6 the constraints
    /// [f1ᵀ, (d1 × f1)ᵀ], [f2ᵀ, (d2 × f2)ᵀ], [0, τ1ᵀ] (eq. 22). `J [v; ω] = [ṙ; 0]`.
    pub j: Matrix6<f64>,
    /// J01: v = J01 θ̇.
    pub j_v: Matrix3<f64>,
    /// J02: ω = J02 θ̇.
    pub j_omega: Matrix3<f64>,
    /// J_θ = ∂r/∂θ: ṙ = J_θ θ̇.
    pub leg_rates: Matrix3<f64>,
    /// The constraint wrenches.
    pub wrenches: ConstraintWrenches,
}

fn m3(m: &M3<f64>) -> Matrix3<f64> {
    Matrix3::from_fn(|i, j| m[i][j])
}

fn hat(a: [f64; 3]) -> Matrix3<f64> {
    Matrix3::new(0.0, -a[2], a[1], a[2], 0.0, -a[0], -a[1], a[0], 0.0)
}

fn col(a: [f64; 3]) -> Vector3<f64> {
    Vector3::new(a[0], a[1], a[2])
}

/// The Jacobians at a pose.
///
/// ```
/// use cadence::model::parallel::{jacobians, Geometry, Pose};
/// use nalgebra::{Vector3, Vector6};
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let j = jacobians(&g, &Pose { alpha: 0.1, lambda: 0.2, zo: 1.5 }).unwrap();
/// let rates = Vector3::new(0.1, -0.2, 0.05);
/// let (v, w) = (j.j_v * rates, j.j_omega * rates);
/// let twist = Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]);
/// let out = j.j * twist; // leg rates, then three zeros: the constraints do no work
/// assert!(out.fixed_rows::<3>(3).norm() < 1e-14);
/// assert!((out.fixed_rows::<3>(0) - j.leg_rates * rates).norm() < 1e-14);
/// ```
pub fn jacobians(g: &Geometry, pose: &Pose) -> Result<Jacobians, GeometryError> {
    g.check(pose)?;
    let theta = pose.as_array();
    let f = frame(g, theta);
    let rows = actuation_rows(&f);
    let cw = constraint_wrenches(g, &f, pose);
    let m1 = cross(cw.d1, cw.f1);
    let m2 = cross(cw.d2, cw.f2);
    let mut j = Matrix6::zeros();
    for i in 0..3 {
        for k in 0..6 {
            j[(i, k)] = rows[i][k];
        }
    }
    for k in 0..3 {
        j[(3, k)] = cw.f1[k];
        j[(3, 3 + k)] = m1[k];
        j[(4, k)] = cw.f2[k];
        j[(4, 3 + k)] = m2[k];
        j[(5, 3 + k)] = cw.tau1[k];
    }
    let (j01, j02) = decoupling(g, theta);
    Ok(Jacobians {
        j,
        j_v: m3(&j01),
        j_omega: m3(&j02),
        leg_rates: m3(&leg_rate_jacobian(g, theta)),
        wrenches: cw,
    })
}

/// The second-order terms: `[r̈; 0] = J A + [Vᵀ H_k V]_k` (eq. 26), and
/// `a = J01 θ̈ + [θ̇ᵀ H1_k θ̇]_k`, `ε = J02 θ̈ + [θ̇ᵀ H2_k θ̇]_k` (eq. 38–40).
#[derive(Debug, Clone, Copy)]
pub struct Hessians {
    /// H_αi (6 × 6 each), the actuation rows.
    pub actuation: [Matrix6<f64>; 3],
    /// H_v (6 × 6 each), the constraint rows (f1, f2, τ1), symmetric parts.
    pub constraint: [Matrix6<f64>; 3],
    /// H1_k: the second derivatives of X_o, Y_o, Z_o in θ.
    pub linear: [Matrix3<f64>; 3],
    /// H2_k: ∂J02_{k·}/∂θ arranged so ε_k picks up θ̇ᵀ H2_k θ̇ (eq. 40).
    pub angular: [Matrix3<f64>; 3],
}

fn sym(m: Matrix3<f64>) -> Matrix3<f64> {
    (m + m.transpose()) * 0.5
}

fn blocks(tl: Matrix3<f64>, tr: Matrix3<f64>, bl: Matrix3<f64>, br: Matrix3<f64>) -> Matrix6<f64> {
    let mut h = Matrix6::zeros();
    h.fixed_view_mut::<3, 3>(0, 0).copy_from(&tl);
    h.fixed_view_mut::<3, 3>(0, 3).copy_from(&tr);
    h.fixed_view_mut::<3, 3>(3, 0).copy_from(&bl);
    h.fixed_view_mut::<3, 3>(3, 3).copy_from(&br);
    h
}

/// The Hessians at a pose.
pub fn hessians(g: &Geometry, pose: &Pose) -> Result<Hessians, GeometryError> {
    g.check(pose)?;
    let f = frame(g, pose.as_array());
    let cw = constraint_wrenches(g, &f, pose);
    let zero = Matrix3::zeros();
    let id = Matrix3::identity();
    let mut actuation = [Matrix6::zeros(); 3];
    for (i, h) in actuation.iter_mut().enumerate() {
        // r̈_i = δ·(a + ε × e) + δ·(ω × (ω × e)) + |ȧ_⊥|²/r, ȧ = v + ω × e = [I, −ê] V.
        let r = f.length[i];
        let d = col(mul(1.0 / r, f.leg[i]));
        let e = hat(f.arm[i]);
        let n = (id - d * d.transpose()) / r;
        let ec = col(f.arm[i]);
        let centripetal = sym(d * ec.transpose()) - id * d.dot(&ec);
        *h = blocks(n, -n * e, e * n, -e * n * e + centripetal);
    }
    // f1 constant, d1 = e1 turns with the platform: ((ω × d1) × f1)·ω.
    let (d1, f1) = (col(cw.d1), col(cw.f1));
    let h1 = blocks(
        zero,
        zero,
        zero,
        sym(d1 * f1.transpose()) - id * f1.dot(&d1),
    );
    // τ1 = Y × Z', τ̇1 = Y × (ω × Z'): −(Z'·ω)(Y·ω).
    let z_prime = col([f.rotation[0][2], f.rotation[1][2], f.rotation[2][2]]);
    let h3 = blocks(zero, zero, zero, -sym(z_prime * Vector3::y().transpose()));
    // f2 = Z × Y'/|Z × Y'|: ḟ2 = (I − f2 f2ᵀ) Z × (ω × Y') / |Z × Y'| = Lf ω.
    // d2 = μ Y' with C on the line x = 0, y = E: ḋ2 = μ̇ Y' + ω × d2, μ̇ from ẏ_C = 0 (cos λ > 0
    // on the workspace; the paper's eq. 36 uses ẋ_C, which is 0/0 at λ = 0).
    let yp = col([f.rotation[0][1], f.rotation[1][1], f.rotation[2][1]]);
    let f2 = col(cw.f2);
    let nz = Vector3::z().cross(&yp).norm();
    let lf_w = -(id - f2 * f2.transpose()) * hat([0.0, 0.0, 1.0]) * hat([yp[0], yp[1], yp[2]]) / nz;
    let ey = Vector3::y();
    let d2h = hat(cw.d2);
    // μ̇ = −(v_y + (ω × d2)_y) / Y'_y = −(e_yᵀ v − e_yᵀ d̂2 ω) / Y'_y
    let ld_v = -(yp * ey.transpose()) / yp[1];
    let ld_w = (yp * ey.transpose() * d2h) / yp[1] - d2h;
    // Vᵀ H V = ḟ2·v + (ḋ2 × f2 + d2 × ḟ2)·ω
    let f2h = hat(cw.f2);
    let tl = zero;
    let tr = lf_w; // vᵀ Lf ω
    let bl = -f2h * ld_v;
    let br = -f2h * ld_w + d2h * lf_w;
    let raw = blocks(tl, tr, bl, br);
    let h2 = (raw + raw.transpose()) * 0.5;
    // decoupling Hessians
    let (sa, ca) = pose.alpha.sin_cos();
    let p = coupling_p(g, pose.lambda);
    let y = coupling_y(g, pose.lambda);
    let hx = Matrix3::new(
        -ca * p[0],
        -sa * p[1],
        0.0,
        -sa * p[1],
        ca * p[2],
        0.0,
        0.0,
        0.0,
        0.0,
    );
    let hy = Matrix3::new(0.0, 0.0, 0.0, 0.0, y[2], 0.0, 0.0, 0.0, 0.0);
    let mut a1 = zero;
    a1[(0, 1)] = ca;
    let mut a3 = zero;
    a3[(0, 1)] = -sa;
    Ok(Hessians {
        actuation,
        constraint: [h1, h2, h3],
        linear: [hx, hy, zero],
        angular: [a1, zero, a3],
    })
}

/// The platform's motion and the legs' for given rates and accelerations of θ.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Motion {
    /// v (m/s).
    pub v: Vector3<f64>,
    /// ω (rad/s).
    pub omega: Vector3<f64>,
    /// a (m/s²).
    pub a: Vector3<f64>,
    /// ε (rad/s²).
    pub epsilon: Vector3<f64>,
    /// ṙ (m/s).
    pub leg_velocity: Vector3<f64>,
    /// r̈ (m/s²).
    pub leg_acceleration: Vector3<f64>,
}

fn quad3(h: &Matrix3<f64>, x: &Vector3<f64>) -> f64 {
    (x.transpose() * h * x)[(0, 0)]
}

fn quad6(h: &Matrix6<f64>, x: &Vector6<f64>) -> f64 {
    (x.transpose() * h * x)[(0, 0)]
}

/// v, ω, a, ε, ṙ, r̈ from (θ̇, θ̈).
///
/// ```
/// use cadence::model::parallel::{motion, Geometry, Pose};
/// use nalgebra::Vector3;
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let m = motion(&g, &Pose { alpha: 0.1, lambda: 0.2, zo: 1.5 },
///     &Vector3::new(0.0, 0.0, 0.1), &Vector3::zeros()).unwrap();
/// assert!((m.v[2] - 0.1).abs() < 1e-15 && m.omega.norm() < 1e-15);
/// ```
pub fn motion(
    g: &Geometry,
    pose: &Pose,
    rates: &Vector3<f64>,
    accels: &Vector3<f64>,
) -> Result<Motion, GeometryError> {
    let j = jacobians(g, pose)?;
    let h = hessians(g, pose)?;
    let v = j.j_v * rates;
    let omega = j.j_omega * rates;
    let a = j.j_v * accels + Vector3::from_fn(|k, _| quad3(&h.linear[k], rates));
    let epsilon = j.j_omega * accels + Vector3::from_fn(|k, _| quad3(&h.angular[k], rates));
    let twist = Vector6::new(v[0], v[1], v[2], omega[0], omega[1], omega[2]);
    let acc = Vector6::new(a[0], a[1], a[2], epsilon[0], epsilon[1], epsilon[2]);
    let ja = j.j * acc;
    let leg_velocity = (j.j * twist).fixed_rows::<3>(0).into_owned();
    let leg_acceleration = Vector3::from_fn(|i, _| ja[i] + quad6(&h.actuation[i], &twist));
    Ok(Motion {
        v,
        omega,
        a,
        epsilon,
        leg_velocity,
        leg_acceleration,
    })
}

/// The constraint rows' second-order terms along a motion: `J_v A + [Vᵀ H_v V]` must vanish
/// (the constraints hold at every instant).
pub fn constraint_acceleration(
    g: &Geometry,
    pose: &Pose,
    m: &Motion,
) -> Result<Vector3<f64>, GeometryError> {
    let j = jacobians(g, pose)?;
    let h = hessians(g, pose)?;
    let twist = Vector6::new(m.v[0], m.v[1], m.v[2], m.omega[0], m.omega[1], m.omega[2]);
    let acc = Vector6::new(
        m.a[0],
        m.a[1],
        m.a[2],
        m.epsilon[0],
        m.epsilon[1],
        m.epsilon[2],
    );
    let ja = j.j * acc;
    Ok(Vector3::from_fn(|k, _| {
        ja[3 + k] + quad6(&h.constraint[k], &twist)
    }))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Geometry {
        Geometry::new(0.60, 0.40).unwrap()
    }

    /// A smooth motion of θ: θ(t) = θ0 + A sin(ω t + φ).
    fn theta_of(t: f64) -> [f64; 3] {
        [
            0.2 + 0.3 * (1.3 * t + 0.2).sin(),
            -0.1 + 0.4 * (0.9 * t + 1.0).sin(),
            1.5 + 0.1 * (1.7 * t).sin(),
        ]
    }

    fn rates_of(t: f64) -> (Vector3<f64>, Vector3<f64>) {
        let r = Vector3::new(
            0.3 * 1.3 * (1.3 * t + 0.2).cos(),
            0.4 * 0.9 * (0.9 * t + 1.0).cos(),
            0.1 * 1.7 * (1.7 * t).cos(),
        );
        let a = Vector3::new(
            -0.3 * 1.69 * (1.3 * t + 0.2).sin(),
            -0.4 * 0.81 * (0.9 * t + 1.0).sin(),
            -0.1 * 2.89 * (1.7 * t).sin(),
        );
        (r, a)
    }

    fn legs(t: f64) -> Vector3<f64> {
        let l = g().inverse(&Pose::from_array(theta_of(t))).unwrap();
        Vector3::new(l[0], l[1], l[2])
    }

    fn origin(t: f64) -> Vector3<f64> {
        let f = frame(&g(), theta_of(t));
        col(f.origin)
    }

    #[test]
    fn velocities_and_accelerations_match_finite_differences_along_a_motion() {
        let g = g();
        let h = 1e-4;
        for k in 0..12 {
            let t = 0.37 * k as f64;
            let pose = Pose::from_array(theta_of(t));
            let (rates, accels) = rates_of(t);
            let m = motion(&g, &pose, &rates, &accels).unwrap();
            let rd = (legs(t + h) - legs(t - h)) / (2.0 * h);
            let rdd = (legs(t + h) - 2.0 * legs(t) + legs(t - h)) / (h * h);
            assert!(
                (m.leg_velocity - rd).norm() < 1e-8,
                "t {t}: ṙ {} vs {}",
                m.leg_velocity,
                rd
            );
            assert!(
                (m.leg_acceleration - rdd).norm() < 1e-5,
                "t {t}: r̈ {} vs {}",
                m.leg_acceleration,
                rdd
            );
            let vd = (origin(t + h) - origin(t - h)) / (2.0 * h);
            let vdd = (origin(t + h) - 2.0 * origin(t) + origin(t - h)) / (h * h);
            assert!((m.v - vd).norm() < 1e-8);
            assert!((m.a - vdd).norm() < 1e-5);
            // ω from the rotation: Ṙ Rᵀ = ω̂, and ε from ω's derivative.
            let rot = |t: f64| {
                let f = frame(&g, theta_of(t));
                Matrix3::from_fn(|i, j| f.rotation[i][j])
            };
            let w = (rot(t + h) - rot(t - h)) / (2.0 * h) * rot(t).transpose();
            let w = Vector3::new(w[(2, 1)], w[(0, 2)], w[(1, 0)]);
            assert!((m.omega - w).norm() < 1e-8, "ω {} vs {}", m.omega, w);
            let om = |t: f64| {
                let (r, _) = rates_of(t);
                motion(&g, &Pose::from_array(theta_of(t)), &r, &Vector3::zeros())
                    .unwrap()
                    .omega
            };
            let eps = (om(t + h) - om(t - h)) / (2.0 * h);
            assert!(
                (m.epsilon - eps).norm() < 1e-7,
                "ε {} vs {}",
                m.epsilon,
                eps
            );
            // the constraint rows: J_v A + Vᵀ H_v V = 0.
            let c = constraint_acceleration(&g, &pose, &m).unwrap();
            assert!(c.norm() < 1e-12, "t {t}: constraint acceleration {c}");
        }
    }

    #[test]
    fn the_constraint_rows_annihilate_every_feasible_twist_and_c_lies_on_both_axes() {
        let g = g();
        for k in 0..8 {
            let pose = Pose::from_array(theta_of(0.9 * k as f64));
            let j = jacobians(&g, &pose).unwrap();
            for basis in [Vector3::x(), Vector3::y(), Vector3::z()] {
                let (v, w) = (j.j_v * basis, j.j_omega * basis);
                let out = j.j * Vector6::new(v[0], v[1], v[2], w[0], w[1], w[2]);
                assert!(out.fixed_rows::<3>(3).norm() < 1e-13, "{out}");
            }
            let f = frame(&g, pose.as_array());
            let cw = j.wrenches;
            // C − O' is along Y', and C is on the vertical through B2.
            let yp = col([f.rotation[0][1], f.rotation[1][1], f.rotation[2][1]]);
            assert!(col(cw.d2).cross(&yp).norm() < 1e-13);
            assert!(cw.c[0].abs() < 1e-15 && (cw.c[1] - g.base).abs() < 1e-15);
            // J is invertible away from singularities.
            assert!(j.j.determinant().abs() > 1e-6);
        }
    }
}
