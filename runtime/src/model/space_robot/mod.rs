//! Seed 001: the flexible space robot (Meirovitch and Chen, 1995) — a platform that
//! translates in the plane (θ0 = 0), two flexible arms (Euler–Bernoulli beams, five assumed
//! modes each), a rigid end effector with its payload. The model is derived, not transcribed
//! (the appendix is garbled): the kinetic energy of each body from the kinematics of eq. 12–23
//! with the body integrals of eq. 30 taken once by quadrature ([`modes`]), M(q) assembled from
//! the bodies' velocity maps and metrics (M = m0 + Σ G_bᵀ N_b G_b), and C(q, q̇) q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q by forward-mode automatic
//! differentiation (dual numbers). See docs/seed-001.md.
//!
//! Coordinates q = [x0, y0, θ1, θ2, θ3, z1 (5), z2 (5)] (15); θ1, θ2, θ3 are absolute angles of
//! the arms and the end effector, as in eq. 57, and the bodies turn by θ_i plus the slopes of
//! the arms' tips (eq. 16–17). Inputs (eq. 34): F_x0, F_y0, τ1, τ2, τ3; τ2 also works through
//! β1 = Υ12ᵀ z1 and τ3 through β1 + β2.

pub mod modes;
pub mod rigid;

use crate::ad::{Jet, Scalar};
use crate::model::linalg::{JointMat, JointVec, ZERO_MAT};
use crate::model::Manipulator;
use modes::{ArmIntegrals, MODES};

/// Coordinates.
pub const DOF: usize = 5 + 2 * MODES;
/// The platform forces and the joint torques (eq. 34's first five inputs).
pub const RIGID_INPUTS: usize = 5;
/// Force actuators per arm at most (one per assumed mode).
pub const MAX_STATIONS: usize = MODES;
/// Inputs at most: the rigid inputs and the arms' force actuators.
pub const INPUTS: usize = RIGID_INPUTS + 2 * MAX_STATIONS;

/// The robot's parameters (section VII.B's values by default).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct SpaceRobotParams {
    /// Platform mass m0 (kg).
    pub m0: f64,
    /// Arm masses m1, m2 (kg), uniform.
    pub arm_mass: [f64; 2],
    /// End effector with payload: mass m3 (kg).
    pub m3: f64,
    /// Its first moment S3 about its joint (kg·m).
    pub s3: f64,
    /// Its second moment I3 about its joint (kg·m²).
    pub i3: f64,
    /// L0: the shoulder's height above the platform's centre (m).
    pub l0: f64,
    /// Arm lengths L1, L2 (m).
    pub arm_length: [f64; 2],
    /// End effector length L3 (m).
    pub l3: f64,
    /// Bending stiffnesses EI1, EI2 (N·m²).
    pub ei: [f64; 2],
    /// Force actuators per arm (eq. 34's f_ji, "acting throughout bodies j"): transverse
    /// forces at x = L·i/n, i = 1..n, turning with the arm; 0 leaves the five rigid inputs.
    pub stations: usize,
}

impl Default for SpaceRobotParams {
    /// m0 = 40, m1 = m2 = 10, m3 = 2 kg; L0 = 2.5, L1 = L2 = 10, L3 = 2 m; EI = 1e4 N·m². The
    /// paper gives no S3, I3: a uniform bar, S3 = m3 L3/2, I3 = m3 L3²/3. Nor the number and
    /// places of the arms' actuators: five per arm (one per mode, so that they span the modal
    /// forces), evenly spaced to the tip.
    fn default() -> Self {
        SpaceRobotParams {
            m0: 40.0,
            arm_mass: [10.0, 10.0],
            m3: 2.0,
            s3: 2.0,
            i3: 8.0 / 3.0,
            l0: 2.5,
            arm_length: [10.0, 10.0],
            l3: 2.0,
            ei: [1e4, 1e4],
            stations: MAX_STATIONS,
        }
    }
}

/// The flexible space robot.
///
/// ```
/// use cadence::model::space_robot::{SpaceRobot, SpaceRobotParams, DOF};
/// use cadence::model::Manipulator;
/// use cadence::model::linalg::{ZERO_MAT, ZERO_VEC};
/// let robot = SpaceRobot::new(SpaceRobotParams::default());
/// let mut m = ZERO_MAT;
/// robot.mass_matrix(&ZERO_VEC, &mut m);
/// // the whole robot's mass moves with x0
/// assert!((m[0][0] - 62.0).abs() < 1e-9);
/// assert_eq!(robot.dof(), DOF);
/// ```
#[derive(Debug, Clone)]
pub struct SpaceRobot {
    p: SpaceRobotParams,
    arms: [ArmIntegrals; 2],
    stiffness: JointMat,
    input: JointMat,
    /// Per arm and station: where it is (m) and Φ there.
    stations: [[(f64, [f64; MODES]); MAX_STATIONS]; 2],
}

/// How a body moves: its base point's velocity, its angular velocity, its modal rates.
#[derive(Debug, Clone, Copy)]
struct BodyRates<S> {
    base: [S; 2],
    omega: S,
    modal: [S; MODES],
}

/// Where a body is: its angle (with sin, cos), its modal coordinates, its tip's deflection.
#[derive(Debug, Clone, Copy)]
struct BodyPose<S> {
    angle: S,
    sin: S,
    cos: S,
    modal: [S; MODES],
    tip: S,
}

/// The velocity coordinates of one body: base velocity (2), angular rate (1), modal rates.
const W: usize = 3 + MODES;

fn dot<S: Scalar>(a: &[f64; MODES], z: &[S; MODES]) -> S {
    let mut s = S::zero();
    for k in 0..MODES {
        s = s + z[k].scale(a[k]);
    }
    s
}

impl SpaceRobot {
    /// The robot.
    pub fn new(p: SpaceRobotParams) -> Self {
        let arms = [
            ArmIntegrals::uniform(p.arm_mass[0], p.arm_length[0], p.ei[0]),
            ArmIntegrals::uniform(p.arm_mass[1], p.arm_length[1], p.ei[1]),
        ];
        let mut stiffness = ZERO_MAT;
        let input = ZERO_MAT;
        for (a, arm) in arms.iter().enumerate() {
            let o = 5 + a * MODES;
            for i in 0..MODES {
                for j in 0..MODES {
                    stiffness[o + i][o + j] = arm.stiffness[i][j];
                }
            }
        }
        let shapes = modes::shapes();
        let n = p.stations.min(MAX_STATIONS);
        let stations = std::array::from_fn(|a| {
            let len = p.arm_length[a];
            std::array::from_fn(|i| {
                let x = len * (i + 1) as f64 / n.max(1) as f64;
                (
                    x,
                    std::array::from_fn(|k| modes::eval(&shapes[k], x, len)[0]),
                )
            })
        });
        let mut robot = SpaceRobot {
            p: SpaceRobotParams { stations: n, ..p },
            arms,
            stiffness,
            input,
            stations,
        };
        let mut b = ZERO_MAT;
        robot.input_map(&[0.0; DOF], &mut b);
        robot.input = b;
        robot
    }

    /// B_f(q) (eq. 48): the generalized force of each input at q, column by column. The first
    /// five by eq. 34: F_x0 δx0 + F_y0 δy0 + τ1 δθ1 + τ2 (δθ2 + δβ1) + τ3 (δθ3 + δβ1 + δβ2);
    /// then a transverse force f at x on arm j, which works through its point's velocity
    /// along the arm's normal n: n·Ȧ_j + x ψ̇_j + Φ_j(x)ᵀ ż_j (n ⟂ the arm, so the deflection's
    /// own turn drops out).
    pub fn input_map(&self, q: &[f64; DOF], b: &mut JointMat) {
        *b = ZERO_MAT;
        for k in 0..RIGID_INPUTS {
            b[k][k] = 1.0;
        }
        for i in 0..MODES {
            b[5 + i][3] = self.arms[0].tip_slope[i];
            b[5 + i][4] = self.arms[0].tip_slope[i];
            b[5 + MODES + i][4] = self.arms[1].tip_slope[i];
        }
        let n = self.p.stations;
        if n == 0 {
            return;
        }
        let (poses, _) = self.poses(q);
        for j in 0..DOF {
            let e: [f64; DOF] = std::array::from_fn(|i| if i == j { 1.0 } else { 0.0 });
            let r = self.rates_at(&poses, &e);
            for arm in 0..2 {
                let (s, c) = (poses[arm].sin, poses[arm].cos);
                let normal = -s * r[arm].base[0] + c * r[arm].base[1];
                for (i, (x, phi)) in self.stations[arm].iter().take(n).enumerate() {
                    let col = RIGID_INPUTS + arm * n + i;
                    b[j][col] = normal + x * r[arm].omega + dot(phi, &r[arm].modal);
                }
            }
        }
    }

    /// The parameters.
    pub fn params(&self) -> &SpaceRobotParams {
        &self.p
    }

    /// Arm `i`'s integrals (0 or 1).
    pub fn arm(&self, i: usize) -> &ArmIntegrals {
        &self.arms[i]
    }

    /// The payload tip (x, y) and the end effector's angle ψ3, in any scalar.
    pub fn tip<S: Scalar>(&self, q: &[S; DOF]) -> ([S; 2], S) {
        let (poses, bases) = self.poses(q);
        let (s, c) = poses[2].angle.sin_cos();
        let l3 = self.p.l3;
        (
            [bases[2][0] + c.scale(l3), bases[2][1] + s.scale(l3)],
            poses[2].angle,
        )
    }

    /// A point of arm `arm` (0 or 1) at distance `x` from its root: its position and the
    /// arm's transverse unit vector there (the direction of u, rotated with ψ).
    pub fn arm_point<S: Scalar>(&self, q: &[S; DOF], arm: usize, x: f64) -> ([S; 2], [S; 2]) {
        let (poses, bases) = self.poses(q);
        let p = &poses[arm];
        let shapes = modes::shapes();
        let len = self.p.arm_length[arm];
        let mut u = S::zero();
        for k in 0..MODES {
            u = u + p.modal[k].scale(modes::eval(&shapes[k], x, len)[0]);
        }
        (
            [
                bases[arm][0] + p.cos.scale(x) - p.sin * u,
                bases[arm][1] + p.sin.scale(x) + p.cos * u,
            ],
            [-p.sin, p.cos],
        )
    }

    /// The bodies' poses and base points: arm 1, arm 2, end effector.
    fn poses<S: Scalar>(&self, q: &[S; DOF]) -> ([BodyPose<S>; 3], [[S; 2]; 3]) {
        let z1: [S; MODES] = std::array::from_fn(|k| q[5 + k]);
        let z2: [S; MODES] = std::array::from_fn(|k| q[5 + MODES + k]);
        let (a1, a2) = (&self.arms[0], &self.arms[1]);
        let beta1 = dot(&a1.tip_slope, &z1);
        let beta2 = dot(&a2.tip_slope, &z2);
        let psi = [q[2], q[3] + beta1, q[4] + beta1 + beta2];
        let sc = psi.map(|a| a.sin_cos());
        let tips = [dot(&a1.tip, &z1), dot(&a2.tip, &z2), S::zero()];
        let zero = [S::zero(); MODES];
        let modal = [z1, z2, zero];
        let poses: [BodyPose<S>; 3] = std::array::from_fn(|b| BodyPose {
            angle: psi[b],
            sin: sc[b].0,
            cos: sc[b].1,
            modal: modal[b],
            tip: tips[b],
        });
        let base1 = [q[0], q[1] + S::constant(self.p.l0)];
        let next = |base: [S; 2], p: &BodyPose<S>, len: f64| {
            [
                base[0] + p.cos.scale(len) - p.sin * p.tip,
                base[1] + p.sin.scale(len) + p.cos * p.tip,
            ]
        };
        let base2 = next(base1, &poses[0], self.p.arm_length[0]);
        let base3 = next(base2, &poses[1], self.p.arm_length[1]);
        (poses, [base1, base2, base3])
    }

    /// The bodies' rates for q̇ at poses: linear in q̇.
    fn rates_at<S: Scalar>(&self, poses: &[BodyPose<S>; 3], qd: &[S; DOF]) -> [BodyRates<S>; 3] {
        let (a1, a2) = (&self.arms[0], &self.arms[1]);
        let zd1: [S; MODES] = std::array::from_fn(|k| qd[5 + k]);
        let zd2: [S; MODES] = std::array::from_fn(|k| qd[5 + MODES + k]);
        let b1 = dot(&a1.tip_slope, &zd1);
        let w = [qd[2], qd[3] + b1, qd[4] + b1 + dot(&a2.tip_slope, &zd2)];
        // Ȧ_next = Ȧ + ω Rot J (L, u_tip) + Rot (0, u̇_tip), J(a, b) = (−b, a)
        let step = |base: [S; 2], p: &BodyPose<S>, omega: S, len: f64, ud: S| {
            let (s, c) = (p.sin, p.cos);
            let (jx, jy) = (-p.tip, S::constant(len));
            let rx = c * jx - s * jy;
            let ry = s * jx + c * jy;
            [base[0] + omega * rx - s * ud, base[1] + omega * ry + c * ud]
        };
        let v1 = [qd[0], qd[1]];
        let v2 = step(
            v1,
            &poses[0],
            w[0],
            self.p.arm_length[0],
            dot(&a1.tip, &zd1),
        );
        let v3 = step(
            v2,
            &poses[1],
            w[1],
            self.p.arm_length[1],
            dot(&a2.tip, &zd2),
        );
        let zero = [S::zero(); MODES];
        [
            BodyRates {
                base: v1,
                omega: w[0],
                modal: zd1,
            },
            BodyRates {
                base: v2,
                omega: w[1],
                modal: zd2,
            },
            BodyRates {
                base: v3,
                omega: w[2],
                modal: zero,
            },
        ]
    }

    /// Body b's kinetic-energy metric N_b (W × W) at its pose, T_b = ½ wᵀ N_b w with
    /// w = (Ȧ, ψ̇, ż).
    fn metric<S: Scalar>(&self, b: usize, p: &BodyPose<S>) -> [[S; W]; W] {
        let mut n = [[S::zero(); W]; W];
        let (m, s_moment, inertia) = if b < 2 {
            let a = &self.arms[b];
            (a.mass, a.first_moment, a.inertia)
        } else {
            (self.p.m3, self.p.s3, self.p.i3)
        };
        n[0][0] = S::constant(m);
        n[1][1] = S::constant(m);
        // ψ̇ Ȧᵀ Rot (−Φ̄ᵀz, S)
        let pa = if b < 2 {
            -dot(&self.arms[b].phi_bar, &p.modal)
        } else {
            S::zero()
        };
        let pb = S::constant(s_moment);
        let a2 = [p.cos * pa - p.sin * pb, p.sin * pa + p.cos * pb];
        n[0][2] = a2[0];
        n[1][2] = a2[1];
        let mut psi2 = S::constant(inertia);
        if b < 2 {
            let a = &self.arms[b];
            let z = &p.modal;
            for k in 0..MODES {
                // Ȧᵀ Rot (0, Φ̄ᵀż): (−s, c) Φ̄_k
                n[0][3 + k] = (-p.sin).scale(a.phi_bar[k]);
                n[1][3 + k] = p.cos.scale(a.phi_bar[k]);
                n[2][3 + k] = S::constant(a.phi_tilde[k]);
                for l in 0..MODES {
                    n[3 + k][3 + l] = S::constant(a.lambda[k][l]);
                    psi2 = psi2 + (z[k] * z[l]).scale(a.lambda[k][l]);
                }
            }
        }
        n[2][2] = psi2;
        for i in 0..W {
            for j in 0..i {
                n[i][j] = n[j][i];
            }
        }
        n
    }

    fn rate_vector<S: Scalar>(r: &BodyRates<S>) -> [S; W] {
        let mut w = [S::zero(); W];
        w[0] = r.base[0];
        w[1] = r.base[1];
        w[2] = r.omega;
        w[3..].copy_from_slice(&r.modal);
        w
    }

    /// The kinetic energy of the platform, the arms and the end effector at (q, q̇), in any
    /// scalar: per beam body (base velocity Ȧ, angle ψ, modal z),
    /// `2T = m|Ȧ|² + ψ̇²(I + zᵀΛz) + żᵀΛż + 2ψ̇ Ȧᵀ Rot(−Φ̄ᵀz, S) + 2 Ȧᵀ Rot(0, Φ̄ᵀż) + 2ψ̇ Φ̃ᵀż`.
    pub fn kinetic_energy<S: Scalar>(&self, q: &[S; DOF], qd: &[S; DOF]) -> S {
        let (poses, _) = self.poses(q);
        let r = self.rates_at(&poses, qd);
        let mut two_t = (qd[0] * qd[0] + qd[1] * qd[1]).scale(self.p.m0);
        for b in 0..3 {
            let n = self.metric(b, &poses[b]);
            let w = Self::rate_vector(&r[b]);
            for i in 0..W {
                let mut row = S::zero();
                for j in 0..W {
                    row = row + n[i][j] * w[j];
                }
                two_t = two_t + w[i] * row;
            }
        }
        two_t.scale(0.5)
    }

    /// M(q) in any scalar: `m0 (e_x e_xᵀ + e_y e_yᵀ) + Σ_b G_bᵀ N_b G_b`, G_b the map from q̇ to
    /// body b's velocity coordinates (its columns are the rates of unit q̇).
    fn mass_of<S: Scalar>(&self, q: &[S; DOF], m: &mut [[S; DOF]; DOF]) {
        let (poses, _) = self.poses(q);
        let mut g = [[[S::zero(); DOF]; W]; 3];
        for j in 0..DOF {
            let e: [S; DOF] =
                std::array::from_fn(|i| if i == j { S::constant(1.0) } else { S::zero() });
            let r = self.rates_at(&poses, &e);
            for b in 0..3 {
                let w = Self::rate_vector(&r[b]);
                for i in 0..W {
                    g[b][i][j] = w[i];
                }
            }
        }
        for row in m.iter_mut() {
            *row = [S::zero(); DOF];
        }
        m[0][0] = S::constant(self.p.m0);
        m[1][1] = S::constant(self.p.m0);
        for b in 0..3 {
            let n = self.metric(b, &poses[b]);
            // N G (W × DOF)
            let mut ng = [[S::zero(); DOF]; W];
            for i in 0..W {
                for k in 0..W {
                    let nik = n[i][k];
                    for j in 0..DOF {
                        ng[i][j] = ng[i][j] + nik * g[b][k][j];
                    }
                }
            }
            for a in 0..DOF {
                for c in a..DOF {
                    let mut sum = S::zero();
                    for i in 0..W {
                        sum = sum + g[b][i][a] * ng[i][c];
                    }
                    m[a][c] = m[a][c] + sum;
                }
            }
        }
        for a in 0..DOF {
            for c in 0..a {
                m[a][c] = m[c][a];
            }
        }
    }

    fn q_of(q: &JointVec) -> [f64; DOF] {
        std::array::from_fn(|i| q[i])
    }
}

impl Manipulator for SpaceRobot {
    fn dof(&self) -> usize {
        DOF
    }

    fn inputs(&self) -> usize {
        RIGID_INPUTS + 2 * self.p.stations
    }

    fn stiffness(&self) -> Option<&JointMat> {
        Some(&self.stiffness)
    }

    /// B_f at q = 0 (the arms' force columns turn with the arms: see
    /// [`SpaceRobot::input_map`]).
    fn input_matrix(&self) -> Option<&JointMat> {
        Some(&self.input)
    }

    fn generalized_force(&self, q: &JointVec, u: &JointVec, f: &mut JointVec) {
        let mut b = ZERO_MAT;
        self.input_map(&Self::q_of(q), &mut b);
        let m = self.inputs();
        *f = [0.0; crate::dims::MAX_DOF];
        for (i, fi) in f.iter_mut().enumerate().take(DOF) {
            *fi = (0..m).map(|j| b[i][j] * u[j]).sum();
        }
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        let mut mm = [[0.0; DOF]; DOF];
        self.mass_of(&Self::q_of(q), &mut mm);
        *m = ZERO_MAT;
        for i in 0..DOF {
            m[i][..DOF].copy_from_slice(&mm[i]);
        }
    }

    /// The Christoffel matrix from ∂M/∂q_k (one dual-number M per coordinate): for analysis
    /// and tests; the plant uses [`Manipulator::coriolis_torque`], which needs one.
    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        let q0 = Self::q_of(q);
        let mut dm = [[[0.0; DOF]; DOF]; DOF];
        for (k, d) in dm.iter_mut().enumerate() {
            let qj: [Jet<2>; DOF] = std::array::from_fn(|i| Jet {
                c: [q0[i], if i == k { 1.0 } else { 0.0 }],
            });
            let mut mj = [[Jet::<2>::constant(0.0); DOF]; DOF];
            self.mass_of(&qj, &mut mj);
            for i in 0..DOF {
                for j in 0..DOF {
                    d[i][j] = mj[i][j].c[1];
                }
            }
        }
        *c = ZERO_MAT;
        for i in 0..DOF {
            for j in 0..DOF {
                c[i][j] = (0..DOF)
                    .map(|k| 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[k])
                    .sum();
            }
        }
    }

    /// C(q, q̇) q̇ = Ṁ q̇ − ½ ∂(q̇ᵀ M q̇)/∂q: Ṁ from one dual-number M along q̇, the gradient of
    /// the kinetic energy from one dual-number T per coordinate.
    fn coriolis_torque(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        let q0 = Self::q_of(q);
        let v: [f64; DOF] = std::array::from_fn(|i| qd[i]);
        let qj: [Jet<2>; DOF] = std::array::from_fn(|i| Jet { c: [q0[i], v[i]] });
        let mut mj = [[Jet::<2>::constant(0.0); DOF]; DOF];
        self.mass_of(&qj, &mut mj);
        let vj: [Jet<2>; DOF] = std::array::from_fn(|i| Jet::constant(v[i]));
        for (i, o) in out.iter_mut().enumerate().take(DOF) {
            let mdot_v: f64 = (0..DOF).map(|j| mj[i][j].c[1] * v[j]).sum();
            let qk: [Jet<2>; DOF] = std::array::from_fn(|l| Jet {
                c: [q0[l], if l == i { 1.0 } else { 0.0 }],
            });
            let dt = self.kinetic_energy(&qk, &vj).c[1];
            *o = mdot_v - dt;
        }
        for o in out.iter_mut().skip(DOF) {
            *o = 0.0;
        }
    }

    fn gravity(&self, _q: &JointVec, g: &mut JointVec) {
        *g = [0.0; crate::dims::MAX_DOF];
    }

    fn potential_energy(&self, _q: &JointVec) -> f64 {
        0.0
    }
}

#[cfg(test)]
mod tests;
