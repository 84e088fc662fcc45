//! PUMA 560, joints 1–3 with the wrist locked: the closed-form abbreviated model of Armstrong,
//! Khatib and Burdick (ICRA 1986), as restated in `spec/puma560.md`.
//!
//! `τ = M(q) q̈ + C(q, q̇) q̇ + g(q)`, g the torque that holds the arm. C comes from the
//! Christoffel symbols of M with analytic derivatives, so `Ṁ − 2C` is skew-symmetric; g is the
//! gradient of the potential V, so energy is conserved with τ = 0.
//!
//! Departures from the seed's OCR text (see `docs/models.md`): I7 = 0.298 (not 2.98e-4), the
//! m13 entry is present, and g2 carries the `+ g4·C23` term without which g is not a gradient.

use super::linalg::{solve_spd_fixed, JointMat, JointVec, LinalgError};
use super::{JointSines, Manipulator};

/// The abbreviated constants. Sums of AKB constants appear as one coefficient, rounded as AKB
/// print them (e.g. `m22_base` = Im2 + I2 + I6 ≈ 6.79), so the published check values hold.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Puma560Params {
    /// Im1 + I1 (2.57).
    pub m11_base: f64,
    /// I3 (1.38).
    pub i3: f64,
    /// I4 (0.69).
    pub i4: f64,
    /// I5 (0.372).
    pub i5: f64,
    /// I6 (0.333).
    pub i6: f64,
    /// I7 (0.30 as abbreviated; AKB 0.298).
    pub i7: f64,
    /// I8 (−0.134).
    pub i8: f64,
    /// I9 (0.0238).
    pub i9: f64,
    /// I12 (−0.011).
    pub i12: f64,
    /// I13 (−0.00379).
    pub i13: f64,
    /// Im2 + I2 + I6 (6.79).
    pub m22_base: f64,
    /// Im3 + I6 (1.16).
    pub m33: f64,
    /// Gravity constants g1..g4 (−37.2, −8.44, 1.02, 0.249), N·m.
    pub g: [f64; 4],
}

impl Default for Puma560Params {
    fn default() -> Self {
        Puma560Params {
            m11_base: 2.57,
            i3: 1.38,
            i4: 0.69,
            i5: 0.372,
            i6: 0.333,
            i7: 0.30,
            i8: -0.134,
            i9: 0.0238,
            i12: -0.011,
            i13: -0.00379,
            m22_base: 6.79,
            m33: 1.16,
            g: [-37.2, -8.44, 1.02, 0.249],
        }
    }
}

/// One AKB constant with its published uncertainty.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Uncertain {
    /// Name as in AKB's Table A3.
    pub name: &'static str,
    /// Published ± range.
    pub range: f64,
}

/// The AKB constants the abbreviated model uses, with their published ± ranges, in the order
/// [`Puma560Params::perturbed`] takes its offsets.
pub const AKB_UNCERTAINTY: [Uncertain; 18] = [
    Uncertain {
        name: "I1",
        range: 0.05,
    },
    Uncertain {
        name: "I2",
        range: 0.07,
    },
    Uncertain {
        name: "I3",
        range: 0.05,
    },
    Uncertain {
        name: "I4",
        range: 0.02,
    },
    Uncertain {
        name: "I5",
        range: 0.031,
    },
    Uncertain {
        name: "I6",
        range: 0.016,
    },
    Uncertain {
        name: "I7",
        range: 0.029,
    },
    Uncertain {
        name: "I8",
        range: 0.014,
    },
    Uncertain {
        name: "I9",
        range: 0.012,
    },
    Uncertain {
        name: "I12",
        range: 0.0011,
    },
    Uncertain {
        name: "I13",
        range: 0.0009,
    },
    Uncertain {
        name: "Im1",
        range: 0.27,
    },
    Uncertain {
        name: "Im2",
        range: 0.54,
    },
    Uncertain {
        name: "Im3",
        range: 0.093,
    },
    Uncertain {
        name: "g1",
        range: 0.5,
    },
    Uncertain {
        name: "g2",
        range: 0.20,
    },
    Uncertain {
        name: "g3",
        range: 0.50,
    },
    Uncertain {
        name: "g4",
        range: 0.025,
    },
];

impl Puma560Params {
    /// The constants with offsets `delta[k]` (same order as [`AKB_UNCERTAINTY`]) added to each
    /// AKB constant, propagated into the abbreviated sums.
    pub fn perturbed(&self, delta: &[f64; 18]) -> Self {
        let d = |name: &str| {
            AKB_UNCERTAINTY
                .iter()
                .position(|u| u.name == name)
                .map(|i| delta[i])
                .unwrap_or(0.0)
        };
        let mut p = *self;
        p.m11_base += d("Im1") + d("I1");
        p.i3 += d("I3");
        p.i4 += d("I4");
        p.i5 += d("I5");
        p.i6 += d("I6");
        p.i7 += d("I7");
        p.i8 += d("I8");
        p.i9 += d("I9");
        p.i12 += d("I12");
        p.i13 += d("I13");
        p.m22_base += d("Im2") + d("I2") + d("I6");
        p.m33 += d("Im3") + d("I6");
        p.g[0] += d("g1");
        p.g[1] += d("g2");
        p.g[2] += d("g3");
        p.g[3] += d("g4");
        p
    }
}

/// The closed-form 3-DOF PUMA 560.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct Puma560 {
    /// Its constants.
    pub p: Puma560Params,
}

struct Trig {
    c2: f64,
    s2: f64,
    c3: f64,
    s3: f64,
    c23: f64,
    s23: f64,
}

fn trig(q: &JointVec) -> Trig {
    let (s2, c2) = q[1].sin_cos();
    let (s3, c3) = q[2].sin_cos();
    let (s23, c23) = (q[1] + q[2]).sin_cos();
    Trig {
        c2,
        s2,
        c3,
        s3,
        c23,
        s23,
    }
}

impl Puma560 {
    /// A model with these constants.
    pub fn new(p: Puma560Params) -> Self {
        Puma560 { p }
    }

    /// Forward dynamics on trigonometry already computed: M, C q̇ + g and the Cholesky solve.
    fn forward_dynamics_at(
        &self,
        t: &Trig,
        qd: &JointVec,
        f: &JointVec,
        qdd: &mut JointVec,
    ) -> Result<(), LinalgError> {
        let m = self.mass_matrix_at(t);
        let c = self.coriolis_matrix_at(t, qd);
        let g = self.gravity_at(t);
        for i in 0..3 {
            // bias n = C q̇ (as mat_vec sums it) + g
            let mut s = 0.0;
            for j in 0..3 {
                s += c[i][j] * qd[j];
            }
            let n = s + g[i];
            qdd[i] = f[i] - n;
        }
        solve_spd_fixed(&m, qdd)
    }

    /// ∂M/∂q_k for k = 0..3 (M does not depend on q1, so k = 0 is zero).
    fn mass_matrix_derivatives(&self, t: &Trig) -> [[[f64; 3]; 3]; 3] {
        let p = &self.p;
        let mut d = [[[0.0; 3]; 3]; 3];
        // ∂/∂q2
        d[1][0][0] = -2.0 * p.i3 * t.c2 * t.s2
            + 2.0 * p.i7 * t.s23 * t.c23
            + 2.0 * p.i5 * (t.c2 * t.c23 - t.s2 * t.s23);
        d[1][0][1] = p.i4 * t.c2 - p.i8 * t.s23 - p.i9 * t.s2;
        d[1][0][2] = -p.i8 * t.s23 + p.i13 * t.c23;
        // ∂/∂q3
        d[2][0][0] = 2.0 * p.i7 * t.s23 * t.c23 + 2.0 * p.i5 * t.c2 * t.c23;
        d[2][0][1] = -p.i8 * t.s23;
        d[2][0][2] = -p.i8 * t.s23 + p.i13 * t.c23;
        d[2][1][1] = 2.0 * p.i5 * t.c3;
        d[2][1][2] = p.i5 * t.c3 - p.i12 * t.s3;
        for dk in d.iter_mut() {
            for i in 0..3 {
                for j in 0..i {
                    dk[i][j] = dk[j][i];
                }
            }
        }
        d
    }

    /// M from the joint angles' sines and cosines.
    fn mass_matrix_at(&self, t: &Trig) -> [[f64; 3]; 3] {
        let p = &self.p;
        let m11 =
            p.m11_base + p.i3 * t.c2 * t.c2 + p.i7 * t.s23 * t.s23 + 2.0 * p.i5 * t.c2 * t.s23;
        let m12 = p.i4 * t.s2 + p.i8 * t.c23 + p.i9 * t.c2;
        let m13 = p.i8 * t.c23 + p.i13 * t.s23;
        let m22 = p.m22_base + 2.0 * p.i5 * t.s3;
        let m23 = p.i6 + p.i5 * t.s3 + p.i12 * t.c3;
        [[m11, m12, m13], [m12, m22, m23], [m13, m23, p.m33]]
    }

    /// C(q, q̇) from the Christoffel symbols of ∂M/∂q.
    fn coriolis_matrix_at(&self, t: &Trig, qd: &JointVec) -> [[f64; 3]; 3] {
        let d = self.mass_matrix_derivatives(t);
        let mut c = [[0.0; 3]; 3];
        for i in 0..3 {
            for j in 0..3 {
                let mut s = 0.0;
                for k in 0..3 {
                    s += 0.5 * (d[k][i][j] + d[j][i][k] - d[i][j][k]) * qd[k];
                }
                c[i][j] = s;
            }
        }
        c
    }

    /// g(q).
    fn gravity_at(&self, t: &Trig) -> [f64; 3] {
        let p = &self.p;
        [
            0.0,
            p.g[0] * t.c2 + p.g[1] * t.s23 + p.g[2] * t.s2 + p.g[3] * t.c23,
            p.g[1] * t.s23 + p.g[3] * t.c23,
        ]
    }
}

impl Manipulator for Puma560 {
    fn dof(&self) -> usize {
        3
    }

    fn mass_matrix(&self, q: &JointVec, m: &mut JointMat) {
        let mm = self.mass_matrix_at(&trig(q));
        for i in 0..3 {
            m[i][..3].copy_from_slice(&mm[i]);
        }
    }

    fn coriolis_matrix(&self, q: &JointVec, qd: &JointVec, c: &mut JointMat) {
        let cc = self.coriolis_matrix_at(&trig(q), qd);
        for i in 0..3 {
            c[i][..3].copy_from_slice(&cc[i]);
        }
    }

    fn gravity(&self, q: &JointVec, g: &mut JointVec) {
        g[..3].copy_from_slice(&self.gravity_at(&trig(q)));
    }

    /// The trait's evaluation (M, C q̇ + g, Cholesky) with the trigonometry done once and 3 × 3
    /// storage: the same operations in the same order, so the same result to the bit (a test
    /// holds it), in a fraction of the time (`scripts/bench --only plant_period`).
    fn forward_dynamics_generalized(
        &self,
        q: &JointVec,
        qd: &JointVec,
        f: &JointVec,
        qdd: &mut JointVec,
    ) -> Result<(), LinalgError> {
        self.forward_dynamics_at(&trig(q), qd, f, qdd)
    }

    /// The same evaluation, keeping sin q₂ and sin q₃ of its trigonometry.
    fn forward_dynamics_generalized_keeping_sines(
        &self,
        q: &JointVec,
        qd: &JointVec,
        f: &JointVec,
        qdd: &mut JointVec,
        sines: &mut JointSines,
    ) -> Result<(), LinalgError> {
        let t = trig(q);
        sines.keep(1, t.s2);
        sines.keep(2, t.s3);
        self.forward_dynamics_at(&t, qd, f, qdd)
    }

    fn potential_energy(&self, q: &JointVec) -> f64 {
        let p = &self.p;
        let t = trig(q);
        p.g[0] * t.s2 - p.g[1] * t.c23 - p.g[2] * t.c2 + p.g[3] * t.s23
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::{mat_vec, solve_spd, ZERO_MAT, ZERO_VEC};

    /// The trait's generic evaluation, written out: M, C q̇ + g, Cholesky on 16 × 16 storage.
    fn generic(m: &Puma560, q: &JointVec, qd: &JointVec, f: &JointVec) -> JointVec {
        let mut mm = ZERO_MAT;
        let mut c = ZERO_MAT;
        let (mut ct, mut g) = (ZERO_VEC, ZERO_VEC);
        m.mass_matrix(q, &mut mm);
        m.coriolis_matrix(q, qd, &mut c);
        mat_vec(3, &c, qd, &mut ct);
        m.gravity(q, &mut g);
        let mut qdd = ZERO_VEC;
        for i in 0..3 {
            let n = ct[i] + g[i];
            qdd[i] = f[i] - n;
        }
        solve_spd(3, &mm, &mut qdd).unwrap();
        qdd
    }

    #[test]
    fn the_fused_forward_dynamics_equals_the_generic_evaluation_to_the_bit() {
        let model = Puma560::new(Puma560Params::default());
        let mut rng = crate::rng::SplitMix64::new(11, 0);
        for _ in 0..500 {
            let (mut q, mut qd, mut f) = (ZERO_VEC, ZERO_VEC, ZERO_VEC);
            for i in 0..3 {
                q[i] = 3.0 * rng.symmetric();
                qd[i] = 4.0 * rng.symmetric();
                f[i] = 100.0 * rng.symmetric();
            }
            let mut fused = ZERO_VEC;
            model
                .forward_dynamics_generalized(&q, &qd, &f, &mut fused)
                .unwrap();
            let (mut keeping, mut sines) = (ZERO_VEC, JointSines::default());
            model
                .forward_dynamics_generalized_keeping_sines(&q, &qd, &f, &mut keeping, &mut sines)
                .unwrap();
            let want = generic(&model, &q, &qd, &f);
            for i in 0..3 {
                assert_eq!(
                    fused[i].to_bits(),
                    want[i].to_bits(),
                    "q̈[{i}] at q {q:?}: {} vs {}",
                    fused[i],
                    want[i]
                );
                assert_eq!(
                    keeping[i].to_bits(),
                    want[i].to_bits(),
                    "q̈[{i}] keeping sines"
                );
            }
            // sin q₂ and sin q₃ kept, each what sin gives; sin q₁ is not computed here
            assert_eq!(sines.kept(), 0b110);
            for i in 0..3 {
                assert_eq!(sines.sin(i, q[i]).to_bits(), q[i].sin().to_bits());
            }
        }
    }
}
