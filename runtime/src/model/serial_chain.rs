//! A serial chain built from a Denavit–Hartenberg table with link masses, centres of mass and
//! inertias: RNEA (recursive Newton–Euler) for inverse dynamics, bias and gravity, CRBA
//! (composite rigid body) for the mass matrix. f64, fixed capacity, no heap after construction.
//!
//! Spatial vectors are (angular, linear) pairs in each body's frame, Featherstone's notation.
//! Body i's frame is the frame in which joint i moves along/about its local z axis; both D-H
//! conventions reduce to "a fixed transform Tx(a)·Rx(α), then the joint Rz(θ)·Tz(d)":
//! standard D-H takes (a, α) from the previous row, modified D-H from the same row.

use super::linalg::{JointMat, JointVec};
use super::Manipulator;
use crate::dims::MAX_DOF;
use nalgebra::{Matrix3, Matrix6, Vector3, Vector6};

/// Which D-H convention a table uses.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum DhConvention {
    /// Spong/Paul: `T = Rz(θ_i) Tz(d_i) Tx(a_i) Rx(α_i)`; inertial data in frame i (distal).
    Standard,
    /// Craig: `T = Rx(α_{i−1}) Tx(a_{i−1}) Rz(θ_i) Tz(d_i)`; inertial data in frame i.
    Modified,
}

/// Revolute or prismatic.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum JointKind {
    /// q is θ (rad).
    Revolute,
    /// q is d (m).
    Prismatic,
}

/// One row of the table plus the link's inertial parameters.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LinkSpec {
    /// Joint type.
    pub joint: JointKind,
    /// a (m): a_i (standard) or a_{i−1} (modified).
    pub a: f64,
    /// α (rad): α_i (standard) or α_{i−1} (modified).
    pub alpha: f64,
    /// d (m); for a prismatic joint, the offset added to q.
    pub d: f64,
    /// θ offset (rad); for a revolute joint, added to q.
    pub theta: f64,
    /// Link mass (kg).
    pub mass: f64,
    /// Centre of mass in the link's D-H frame (m).
    pub com: [f64; 3],
    /// Inertia about the centre of mass in the link's D-H frame: Ixx, Iyy, Izz, Ixy, Iyz, Ixz.
    pub inertia: [f64; 6],
    /// Reflected actuator inertia added to the joint's diagonal of M (kg·m² or kg).
    pub armature: f64,
    /// The joint is locked at its offset (q = 0): the link is merged rigidly into the previous
    /// one and the chain has one joint less (a locked wrist, for example).
    pub locked: bool,
}

/// Rigid transform of a child frame in its parent: `x_parent = R x_child + p`.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Pose {
    r: Matrix3<f64>,
    p: Vector3<f64>,
}

impl Pose {
    fn identity() -> Self {
        Pose {
            r: Matrix3::identity(),
            p: Vector3::zeros(),
        }
    }
    fn then(&self, child: &Pose) -> Pose {
        Pose {
            r: self.r * child.r,
            p: self.p + self.r * child.p,
        }
    }
    /// Motion vector from parent to child coordinates.
    fn motion_to_child(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let e = self.r.transpose();
        (e * w, e * (v - self.p.cross(w)))
    }
    /// Force vector from child to parent coordinates.
    fn force_to_parent(&self, n: &Vector3<f64>, f: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let fp = self.r * f;
        (self.r * n + self.p.cross(&fp), fp)
    }
    /// The 6×6 motion transform parent → child, [[E, 0], [−E r×, E]].
    fn motion_matrix(&self) -> Matrix6<f64> {
        let e = self.r.transpose();
        let mut x = Matrix6::zeros();
        x.fixed_view_mut::<3, 3>(0, 0).copy_from(&e);
        x.fixed_view_mut::<3, 3>(3, 3).copy_from(&e);
        x.fixed_view_mut::<3, 3>(3, 0)
            .copy_from(&(-e * skew(&self.p)));
        x
    }
}

fn skew(v: &Vector3<f64>) -> Matrix3<f64> {
    Matrix3::new(0.0, -v.z, v.y, v.z, 0.0, -v.x, -v.y, v.x, 0.0)
}

fn rot_x(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(1.0, 0.0, 0.0, 0.0, c, -s, 0.0, s, c)
}

fn rot_z(a: f64) -> Matrix3<f64> {
    let (s, c) = a.sin_cos();
    Matrix3::new(c, -s, 0.0, s, c, 0.0, 0.0, 0.0, 1.0)
}

/// Inertial parameters of one body in its body frame.
#[derive(Debug, Clone, Copy, PartialEq)]
struct Body {
    mass: f64,
    com: Vector3<f64>,
    inertia_com: Matrix3<f64>,
}

impl Body {
    /// I·(ω, v) = (I_c ω + c × h, h), h = m (v + ω × c).
    fn apply(&self, w: &Vector3<f64>, v: &Vector3<f64>) -> (Vector3<f64>, Vector3<f64>) {
        let h = self.mass * (v + w.cross(&self.com));
        (self.inertia_com * w + self.com.cross(&h), h)
    }
    fn matrix(&self) -> Matrix6<f64> {
        let cx = skew(&self.com);
        let m = self.mass;
        let mut i = Matrix6::zeros();
        i.fixed_view_mut::<3, 3>(0, 0)
            .copy_from(&(self.inertia_com - m * cx * cx));
        i.fixed_view_mut::<3, 3>(0, 3).copy_from(&(m * cx));
        i.fixed_view_mut::<3, 3>(3, 0).copy_from(&(-m * cx));
        i.fixed_view_mut::<3, 3>(3, 3)
            .copy_from(&(m * Matrix3::identity()));
        i
    }
    /// Add a point mass at `at` (body frame).
    fn with_point_mass(&self, mass: f64, at: &Vector3<f64>) -> Body {
        self.with_body(&Body {
            mass,
            com: *at,
            inertia_com: Matrix3::zeros(),
        })
    }

    /// Rigidly add another body given in this body's frame.
    fn with_body(&self, other: &Body) -> Body {
        if other.mass <= 0.0 {
            return *self;
        }
        let total = self.mass + other.mass;
        let com = (self.com * self.mass + other.com * other.mass) / total;
        // Parallel-axis theorem: both parts moved to the new centre of mass.
        let shift =
            |m: f64, d: Vector3<f64>| m * (Matrix3::identity() * d.dot(&d) - d * d.transpose());
        let inertia_com = self.inertia_com
            + other.inertia_com
            + shift(self.mass, self.com - com)
            + shift(other.mass, other.com - com);
        Body {
            mass: total,
            com,
            inertia_com,
        }
    }

    /// This body expressed in a parent frame in which its own frame has pose `pose`.
    fn moved(&self, pose: &Pose) -> Body {
        Body {
            mass: self.mass,
            com: pose.p + pose.r * self.com,
            inertia_com: pose.r * self.inertia_com * pose.r.transpose(),
        }
    }
}

#[derive(Debug, Clone, Copy, PartialEq)]
struct Link {
    joint: JointKind,
    tree: Pose,
    d: f64,
    theta: f64,
    armature: f64,
    body: Body,
}

impl Link {
    /// The joint's own motion Rz(θ + q)·Tz(d) or Rz(θ)·Tz(d + q).
    fn joint_pose_at(&self, q: f64) -> Pose {
        match self.joint {
            JointKind::Revolute => Pose {
                r: rot_z(q + self.theta),
                p: Vector3::new(0.0, 0.0, self.d),
            },
            JointKind::Prismatic => Pose {
                r: rot_z(self.theta),
                p: Vector3::new(0.0, 0.0, self.d + q),
            },
        }
    }
}

/// Errors building a chain.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChainError {
    /// Too many or no links.
    #[error("a chain needs 1..={MAX_DOF} links, got {0}")]
    Links(usize),
    /// A value is not finite or out of range.
    #[error("link {link}: {field} = {value} ({why})")]
    Invalid {
        /// Link index (0-based).
        link: usize,
        /// Field.
        field: &'static str,
        /// Value.
        value: f64,
        /// What is allowed.
        why: &'static str,
    },
}

/// A serial chain with RNEA and CRBA.
#[derive(Debug, Clone, PartialEq)]
pub struct SerialChain {
    n: usize,
    links: [Link; MAX_DOF],
    /// Gravity in the base frame, m/s² (e.g. [0, 0, −9.81]).
    gravity: Vector3<f64>,
    /// The last link's body without payload, and where a payload sits (last D-H frame).
    last_body: Body,
    tool: Vector3<f64>,
    tool_in_body: Vector3<f64>,
    /// The last link's D-H frame (the tool's frame) in the last moving body's frame: they
    /// differ by the locked links after it, and in standard D-H by the link's own (a, α).
    tool_frame: Pose,
    payload: f64,
}

impl SerialChain {
    /// Build from a table. `gravity` is the gravity vector in the base frame; `tool` the tool
    /// point in the last link's D-H frame (where a payload mass sits).
    pub fn new(
        convention: DhConvention,
        specs: &[LinkSpec],
        gravity: [f64; 3],
        tool: [f64; 3],
    ) -> Result<Self, ChainError> {
        if specs.is_empty() || specs.iter().filter(|s| !s.locked).count() > MAX_DOF {
            return Err(ChainError::Links(specs.len()));
        }
        let blank = Link {
            joint: JointKind::Revolute,
            tree: Pose::identity(),
            d: 0.0,
            theta: 0.0,
            armature: 0.0,
            body: Body {
                mass: 0.0,
                com: Vector3::zeros(),
                inertia_com: Matrix3::zeros(),
            },
        };
        let mut links = [blank; MAX_DOF];
        let mut tool_in_body = Vector3::from(tool);
        let mut tool_frame = Pose::identity();
        let mut n_moving = 0;
        let mut fixed = Pose::identity();
        for (i, s) in specs.iter().enumerate() {
            for (field, value) in [
                ("a", s.a),
                ("alpha", s.alpha),
                ("d", s.d),
                ("theta", s.theta),
                ("mass", s.mass),
                ("armature", s.armature),
            ] {
                if !value.is_finite() {
                    return Err(ChainError::Invalid {
                        link: i,
                        field,
                        value,
                        why: "must be finite",
                    });
                }
            }
            if s.mass < 0.0 {
                return Err(ChainError::Invalid {
                    link: i,
                    field: "mass",
                    value: s.mass,
                    why: "must be >= 0",
                });
            }
            if s.armature < 0.0 {
                return Err(ChainError::Invalid {
                    link: i,
                    field: "armature",
                    value: s.armature,
                    why: "must be >= 0",
                });
            }
            for &v in s.com.iter().chain(s.inertia.iter()) {
                if !v.is_finite() {
                    return Err(ChainError::Invalid {
                        link: i,
                        field: "com/inertia",
                        value: v,
                        why: "must be finite",
                    });
                }
            }
            let [ixx, iyy, izz, ixy, iyz, ixz] = s.inertia;
            let inertia = Matrix3::new(ixx, ixy, ixz, ixy, iyy, iyz, ixz, iyz, izz);
            let com = Vector3::from(s.com);
            // (a, α) of the fixed part before joint i, and the D-H frame i inside body i.
            let (tree, body_from_dh) = match convention {
                DhConvention::Modified => (
                    Pose {
                        r: rot_x(s.alpha),
                        p: Vector3::new(s.a, 0.0, 0.0),
                    },
                    Pose::identity(),
                ),
                DhConvention::Standard => {
                    let prev = if i > 0 {
                        Pose {
                            r: rot_x(specs[i - 1].alpha),
                            p: Vector3::new(specs[i - 1].a, 0.0, 0.0),
                        }
                    } else {
                        Pose::identity()
                    };
                    (
                        prev,
                        Pose {
                            r: rot_x(s.alpha),
                            p: Vector3::new(s.a, 0.0, 0.0),
                        },
                    )
                }
            };
            let body = Body {
                mass: s.mass,
                com: body_from_dh.p + body_from_dh.r * com,
                inertia_com: body_from_dh.r * inertia * body_from_dh.r.transpose(),
            };
            if s.locked {
                if n_moving == 0 {
                    return Err(ChainError::Invalid {
                        link: i,
                        field: "locked",
                        value: 1.0,
                        why: "the first joint cannot be locked",
                    });
                }
                // Pose of this (locked) body's frame in the last moving body's frame.
                let frozen = Link {
                    joint: s.joint,
                    tree,
                    d: s.d,
                    theta: s.theta,
                    armature: 0.0,
                    body,
                };
                fixed = fixed.then(&frozen.tree).then(&frozen.joint_pose_at(0.0));
                let merged = links[n_moving - 1].body.with_body(&body.moved(&fixed));
                links[n_moving - 1].body = merged;
            } else {
                if n_moving >= MAX_DOF {
                    return Err(ChainError::Links(n_moving + 1));
                }
                links[n_moving] = Link {
                    joint: s.joint,
                    tree: fixed.then(&tree),
                    d: s.d,
                    theta: s.theta,
                    armature: s.armature,
                    body,
                };
                n_moving += 1;
                fixed = Pose::identity();
            }
            if i == specs.len() - 1 {
                let t = fixed.then(&body_from_dh);
                tool_in_body = t.p + t.r * Vector3::from(tool);
                tool_frame = t;
            }
        }
        let n = n_moving;
        Ok(SerialChain {
            n,
            links,
            gravity: Vector3::from(gravity),
            last_body: links[n - 1].body,
            tool: Vector3::from(tool),
            tool_in_body,
            tool_frame,
            payload: 0.0,
        })
    }

    /// Set a point-mass payload at the tool (kg, ≥ 0). Allocation-free, for payload steps.
    pub fn set_payload(&mut self, mass: f64) {
        let mass = if mass.is_finite() { mass.max(0.0) } else { 0.0 };
        self.payload = mass;
        self.links[self.n - 1].body = self.last_body.with_point_mass(mass, &self.tool_in_body);
    }

    /// Payload mass now.
    pub fn payload(&self) -> f64 {
        self.payload
    }

    /// Tool point in the last link's D-H frame.
    pub fn tool(&self) -> [f64; 3] {
        self.tool.into()
    }

    /// Tool point in the last moving body's frame (what [`SerialChain::body_pose`] of the last
    /// joint refers to).
    pub fn tool_in_last_body(&self) -> [f64; 3] {
        self.tool_in_body.into()
    }

    /// Rotation (row-major) of the last link's D-H frame, the tool's frame, in the last moving
    /// body's frame.
    pub fn tool_rotation_in_last_body(&self) -> [[f64; 3]; 3] {
        let r = self.tool_frame.r;
        [
            [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
            [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
            [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
        ]
    }

    /// Kind of joint `i`.
    pub fn joint_kind(&self, i: usize) -> JointKind {
        self.links[i].joint
    }

    fn joint_pose(&self, i: usize, q: f64) -> Pose {
        let l = &self.links[i];
        l.tree.then(&l.joint_pose_at(q))
    }

    /// Pose of body `i`'s frame in the base frame: rotation (row-major) and origin.
    pub fn body_pose(&self, q: &JointVec, i: usize) -> ([[f64; 3]; 3], [f64; 3]) {
        let mut pose = Pose::identity();
        for (k, qk) in q.iter().enumerate().take(i + 1) {
            pose = pose.then(&self.joint_pose(k, *qk));
        }
        let r = pose.r;
        (
            [
                [r[(0, 0)], r[(0, 1)], r[(0, 2)]],
                [r[(1, 0)], r[(1, 1)], r[(1, 2)]],
                [r[(2, 0)], r[(2, 1)], r[(2, 2)]],
            ],
            pose.p.into(),
        )
    }

    fn axis(kind: JointKind) -> (Vector3<f64>, Vector3<f64>) {
        match kind {
            JointKind::Revolute => (Vector3::z(), Vector3::zeros()),
            JointKind::Prismatic => (Vector3::zeros(), Vector3::z()),
        }
    }

    /// RNEA: τ = M q̈ + C q̇ + (g if `with_gravity`), armature included.
    pub fn rnea(
        &self,
        q: &JointVec,
        qd: &JointVec,
        qdd: &JointVec,
        with_gravity: bool,
        tau: &mut JointVec,
    ) {
        let n = self.n;
        let mut poses = [Pose::identity(); MAX_DOF];
        let mut vel = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        let mut acc = [(Vector3::zeros(), Vector3::zeros()); MAX_DOF];
        let mut force = [(Vector3::<f64>::zeros(), Vector3::<f64>::zeros()); MAX_DOF];
        let (mut w, mut v) = (Vector3::zeros(), Vector3::zeros());
        // Gravity as a fictitious upward acceleration of the base.
        let (mut dw, mut dv) = (
            Vector3::zeros(),
            if with_gravity {
                -self.gravity
            } else {
                Vector3::zeros()
            },
        );
        for i in 0..n {
            let x = self.joint_pose(i, q[i]);
            poses[i] = x;
            let (sw, sv) = Self::axis(self.links[i].joint);
            let (pw, pv) = x.motion_to_child(&w, &v);
            let (aw, av) = x.motion_to_child(&dw, &dv);
            // v_i = X v_{i−1} + S q̇;  a_i = X a_{i−1} + S q̈ + v_i ×m S q̇
            w = pw + sw * qd[i];
            v = pv + sv * qd[i];
            let (jw, jv) = (sw * qd[i], sv * qd[i]);
            dw = aw + sw * qdd[i] + w.cross(&jw);
            dv = av + sv * qdd[i] + w.cross(&jv) + v.cross(&jw);
            vel[i] = (w, v);
            acc[i] = (dw, dv);
        }
        for i in 0..n {
            let b = &self.links[i].body;
            let (aw, av) = acc[i];
            let (vw, vv) = vel[i];
            let (iaw, iav) = b.apply(&aw, &av);
            let (ivw, ivv) = b.apply(&vw, &vv);
            // f = I a + v ×f I v,  (ω, v) ×f (n, f) = (ω × n + v × f, ω × f)
            force[i] = (iaw + vw.cross(&ivw) + vv.cross(&ivv), iav + vw.cross(&ivv));
        }
        for i in (0..n).rev() {
            let (fn_, ff) = force[i];
            tau[i] = match self.links[i].joint {
                JointKind::Revolute => fn_.z,
                JointKind::Prismatic => ff.z,
            } + self.links[i].armature * qdd[i];
            if i > 0 {
                let (pn, pf) = poses[i].force_to_parent(&fn_, &ff);
                force[i - 1].0 += pn;
                force[i - 1].1 += pf;
            }
        }
    }

    /// CRBA: the mass matrix from composite rigid-body inertias, armature on the diagonal.
    pub fn crba(&self, q: &JointVec, m: &mut JointMat) {
        let n = self.n;
        let mut x = [Matrix6::<f64>::zeros(); MAX_DOF];
        let mut ic = [Matrix6::<f64>::zeros(); MAX_DOF];
        for i in 0..n {
            x[i] = self.joint_pose(i, q[i]).motion_matrix();
            ic[i] = self.links[i].body.matrix();
        }
        for i in (1..n).rev() {
            let add = x[i].transpose() * ic[i] * x[i];
            ic[i - 1] += add;
        }
        let s = |i: usize| -> Vector6<f64> {
            match self.links[i].joint {
                JointKind::Revolute => Vector6::new(0.0, 0.0, 1.0, 0.0, 0.0, 0.0),
                JointKind::Prismatic => Vector6::new(0.0, 0.0, 0.0, 0.0, 0.0, 1.0),
            }
        };
        for i in 0..n {
            let si = s(i);
            let mut f = ic[i] * si;
            m[i][i] = si.dot(&f) + self.links[i].armature;
            let mut j = i;
            while j > 0 {
                f = x[j].transpose() * f;
                j -= 1;
                let v = f.dot(&s(j));
                m[i][j] = v;
                m[j][i] = v;
            }
        }
    }
}

impl Manipulator for SerialChain {
    fn dof(&self) -> usize {
        self.n
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        self.crba(q, m);
    }

    /// Christoffel C from central differences of M (h = 1e-6): for checks and reports; the
    /// control path uses [`Manipulator::coriolis_torque`], which is exact (RNEA).
    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        let n = self.n;
        let h = 1e-6;
        let mut dm = [[[0.0; MAX_DOF]; MAX_DOF]; MAX_DOF];
        for k in 0..n {
            let (mut qp, mut qm) = (*q, *q);
            qp[k] += h;
            qm[k] -= h;
            let (mut mp, mut mm) = ([[0.0; MAX_DOF]; MAX_DOF], [[0.0; MAX_DOF]; MAX_DOF]);
            self.crba(&qp, &mut mp);
            self.crba(&qm, &mut mm);
            for i in 0..n {
                for j in 0..n {
                    dm[k][i][j] = (mp[i][j] - mm[i][j]) / (2.0 * h);
                }
            }
        }
        for i in 0..n {
            for j in 0..n {
                c[i][j] = (0..n)
                    .map(|k| 0.5 * (dm[k][i][j] + dm[j][i][k] - dm[i][j][k]) * qd[k])
                    .sum();
            }
        }
    }

    fn coriolis_torque(&self, q: &JointVec, qd: &JointVec, out: &mut JointVec) {
        self.rnea(q, qd, &[0.0; MAX_DOF], false, out);
    }

    fn gravity(&self, q: &JointVec, g: &mut JointVec) {
        self.rnea(q, &[0.0; MAX_DOF], &[0.0; MAX_DOF], true, g);
    }

    fn bias(&self, q: &JointVec, qd: &JointVec, n: &mut JointVec) {
        self.rnea(q, qd, &[0.0; MAX_DOF], true, n);
    }

    fn inverse_dynamics(&self, q: &JointVec, qd: &JointVec, qdd: &JointVec, tau: &mut JointVec) {
        self.rnea(q, qd, qdd, true, tau);
    }

    fn set_payload(&mut self, kg: f64) -> bool {
        SerialChain::set_payload(self, kg);
        true
    }

    fn potential_energy(&self, q: &JointVec) -> f64 {
        let mut pose = Pose::identity();
        let mut v = 0.0;
        for i in 0..self.n {
            pose = pose.then(&self.joint_pose(i, q[i]));
            let b = &self.links[i].body;
            let c = pose.p + pose.r * b.com;
            v -= b.mass * self.gravity.dot(&c);
        }
        v
    }
}
