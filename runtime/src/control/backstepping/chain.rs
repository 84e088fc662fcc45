//! The report's chain form of the elastic-joint arm, derived from the model at run time.
//!
//! Collocated partial feedback linearisation makes the motor accelerations the inputs,
//! `q̈_m = (v, u2)`, and leaves the links to the model, `q̈_l = −M_ll⁻¹ (h_l + M_lm q̈_m)`.
//! The non-regular static state feedback triangulation then picks `u2` so that
//! `q̈_l1 = q_l2`. With `x = (q_l1, q̇_l1, q_l2, q̇_l2, q_m2, q̇_m2, q_m1, q̇_m1)` this is a
//! single chain of eight integrators in strict-feedback form,
//! `ẋ_k = F_k(x_1..x_{k+1})` affine in `x_{k+1}`, `ẋ_8 = v`, and `y = x_1 = q_l1` is its flat
//! output: every state and the input are functions of `y` and its derivatives.
//! Nothing here is written out by hand: `M` and `h` come from the model, over any
//! [`Scalar`], and the derivatives of `y` from a Taylor expansion of the chain's flow.

use crate::ad::{Jet, Scalar};
use crate::model::ElasticJoint;

const _: () = assert!(STATES == 8, "flat_output unrolls one pass per state");

/// States of the chain.
pub const STATES: usize = 8;
/// Orders of the flat output the law needs: `y, ẏ, …, y⁽⁸⁾`.
pub const ORDERS: usize = STATES + 1;

/// Chain states by index, in the report's order.
pub const STATE_NAMES: [&str; STATES] = [
    "q_l1", "qd_l1", "q_l2", "qd_l2", "q_m2", "qd_m2", "q_m1", "qd_m1",
];

/// Why a model has no chain form of the report's kind.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum ChainFormError {
    /// A motor acceleration reaches a link acceleration the triangulation needs free of it.
    #[error("motor {motor} couples into link {link}'s acceleration by {coupling:e} at q = {q:?}; the report's chain form needs it 0")]
    Coupling {
        /// Motor (1-based).
        motor: usize,
        /// Link (1-based).
        link: usize,
        /// The entry of M_ll⁻¹ M_lm.
        coupling: f64,
        /// The state where it was found.
        q: [f64; 4],
    },
    /// Motor 2 does not move link 1, so `u2` cannot place `q̈_l1`.
    #[error("motor 2 does not accelerate link 1 at q = {q:?} (M_ll⁻¹ M_lm[1][2] = {coupling:e}); the triangulation needs it")]
    NoTriangulatingInput {
        /// The entry.
        coupling: f64,
        /// The state.
        q: [f64; 4],
    },
}

/// The chain form of an elastic-joint arm.
#[derive(Debug, Clone)]
pub struct ChainForm {
    model: ElasticJoint,
}

/// Generalized coordinates and rates `(q, q̇)`, in the model's order `(q_l1, q_l2, q_m1, q_m2)`,
/// of a chain state.
#[inline]
pub fn coordinates<S: Scalar>(x: &[S; STATES]) -> ([S; 4], [S; 4]) {
    ([x[0], x[2], x[6], x[4]], [x[1], x[3], x[7], x[5]])
}

/// The chain state of `(q, q̇)` in the model's order.
#[inline]
pub fn chain_state(q: &[f64], qd: &[f64]) -> [f64; STATES] {
    [q[0], qd[0], q[1], qd[1], q[3], qd[3], q[2], qd[2]]
}

/// The link-acceleration map of a state: `q̈_l = w − G q̈_m` with `w = −M_ll⁻¹ h_l`,
/// `G = M_ll⁻¹ M_lm`.
struct LinkMap<S> {
    w: [S; 2],
    g: [[S; 2]; 2],
}

impl ChainForm {
    /// The chain form of `model`, after checking at a spread of states that it has the
    /// report's structure (motor 1 reaches no link acceleration, motor 2 reaches link 1's and
    /// not link 2's).
    pub fn new(model: ElasticJoint) -> Result<Self, ChainFormError> {
        let chain = ChainForm { model };
        for i in 0..16 {
            let a = i as f64 * 0.41 - 3.0;
            let q = [0.3 * a, a, -0.2 * a, 0.5 * a];
            let m = chain.link_map(&q, &[0.0; 4]);
            let tol = 1e-12;
            for (link, motor) in [(0, 0), (1, 0), (1, 1)] {
                if m.g[link][motor].abs() > tol {
                    return Err(ChainFormError::Coupling {
                        motor: motor + 1,
                        link: link + 1,
                        coupling: m.g[link][motor],
                        q,
                    });
                }
            }
            if m.g[0][1].abs() < 1e-9 {
                return Err(ChainFormError::NoTriangulatingInput {
                    coupling: m.g[0][1],
                    q,
                });
            }
        }
        Ok(chain)
    }

    /// The model.
    pub fn model(&self) -> &ElasticJoint {
        &self.model
    }

    #[inline]
    fn link_map<S: Scalar>(&self, q: &[S; 4], qd: &[S; 4]) -> LinkMap<S> {
        let m = self.model.mass_matrix_of(q[1]);
        let h = self.model.bias_of(q, qd);
        let det = m[0][0] * m[1][1] - m[0][1] * m[1][0];
        let inv = [
            [m[1][1] / det, -m[0][1] / det],
            [-m[1][0] / det, m[0][0] / det],
        ];
        let mut w = [S::zero(); 2];
        let mut g = [[S::zero(); 2]; 2];
        for i in 0..2 {
            w[i] = -(inv[i][0] * h[0] + inv[i][1] * h[1]);
            for j in 0..2 {
                g[i][j] = inv[i][0] * m[0][2 + j] + inv[i][1] * m[1][2 + j];
            }
        }
        LinkMap { w, g }
    }

    /// The chain's vector field `ẋ = F(x, v)` and the triangulating motor-2 acceleration `u2`.
    #[inline]
    pub fn rhs<S: Scalar>(&self, x: &[S; STATES], v: S) -> ([S; STATES], S) {
        let (q, qd) = coordinates(x);
        let m = self.link_map(&q, &qd);
        // q̈_l1 = w₀ − G₀₀ v − G₀₁ u2 := q_l2.
        let u2 = (m.w[0] - m.g[0][0] * v - q[1]) / m.g[0][1];
        let qdd_l1 = m.w[0] - m.g[0][0] * v - m.g[0][1] * u2;
        let qdd_l2 = m.w[1] - m.g[1][0] * v - m.g[1][1] * u2;
        ([x[1], qdd_l1, x[3], qdd_l2, x[5], u2, x[7], v], u2)
    }

    /// The motor torques that make `q̈_m1 = v` and `q̈_m2 = u2(x)` on the model:
    /// `τ = M_ml q̈_l + M_mm q̈_m + h_m`.
    pub fn torques(&self, x: &[f64; STATES], v: f64) -> [f64; 2] {
        self.torques_of(x, v)
    }

    /// [`Self::torques`] over any scalar.
    pub fn torques_of<S: Scalar>(&self, x: &[S; STATES], v: S) -> [S; 2] {
        let (q, qd) = coordinates(x);
        let (dx, u2) = self.rhs(x, v);
        let m = self.model.mass_matrix_of(q[1]);
        let h = self.model.bias_of(&q, &qd);
        let qdd = [dx[1], dx[3], v, u2];
        let mut tau = [S::zero(); 2];
        for (r, t) in tau.iter_mut().enumerate() {
            let row = 2 + r;
            let mut s = h[row];
            for j in 0..4 {
                s = s + m[row][j] * qdd[j];
            }
            *t = s;
        }
        tau
    }

    /// `y⁽ᵏ⁾`, k = 0..8, of the flat output `y = x_1` along the chain's flow from `x` with `v`
    /// held: Taylor-mode forward differentiation (each pass of the vector field in jet
    /// arithmetic fixes one more coefficient of `x(t)`). Over a nested scalar it also carries
    /// derivatives with respect to whatever that scalar varies.
    pub fn flat_output<S: Scalar>(&self, x: &[S; STATES], v: S) -> [S; ORDERS] {
        // Coefficients of x(t), order by order; pass n fixes order n from the vector field
        // evaluated in jets of n coefficients (orders 0..n−1 are all it depends on), so each
        // pass costs n² and not ORDERS².
        let mut c = [[S::zero(); ORDERS]; STATES];
        for (ci, xi) in c.iter_mut().zip(x.iter()) {
            ci[0] = *xi;
        }
        macro_rules! pass {
            ($n:literal) => {{
                let mut xs = [Jet::<$n, S>::from_value(S::zero()); STATES];
                for i in 0..STATES {
                    xs[i].c.copy_from_slice(&c[i][..$n]);
                }
                let (f, _) = self.rhs(&xs, Jet::<$n, S>::from_value(v));
                let inv = 1.0 / $n as f64;
                for i in 0..STATES {
                    c[i][$n] = f[i].c[$n - 1].scale(inv);
                }
            }};
        }
        pass!(1);
        pass!(2);
        pass!(3);
        pass!(4);
        pass!(5);
        pass!(6);
        pass!(7);
        pass!(8);
        let mut y = [S::zero(); ORDERS];
        let mut fact = 1.0;
        for k in 0..ORDERS {
            if k > 0 {
                fact *= k as f64;
            }
            y[k] = c[0][k].scale(fact);
        }
        y
    }

    /// The stage gains `g_k = ∂F_k/∂x_{k+1}` (and `g_8 = ∂F_8/∂v`) at `x`, by dual numbers.
    /// Their products are the coefficients of the top state in each derivative of `y`.
    pub fn stage_gains(&self, x: &[f64; STATES]) -> [f64; STATES] {
        let mut g = [0.0; STATES];
        for k in 0..STATES {
            let mut xd = [Jet::<2>::constant(0.0); STATES];
            for i in 0..STATES {
                xd[i] = Jet::constant(x[i]);
            }
            let mut v = Jet::<2>::constant(0.0);
            if k + 1 < STATES {
                xd[k + 1] = Jet::variable(x[k + 1]);
            } else {
                v = Jet::variable(0.0);
            }
            let (f, _) = self.rhs(&xd, v);
            g[k] = f[k].c[1];
        }
        g
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::{vec_from, ZERO_VEC};
    use crate::model::{ElasticJointParams, Manipulator};

    fn chain() -> ChainForm {
        ChainForm::new(ElasticJoint::new(ElasticJointParams::default())).unwrap()
    }

    const X: [f64; 8] = [0.2, -0.4, 0.5, 0.3, 0.1, -0.8, -0.3, 0.6];

    #[test]
    fn the_torques_of_the_chain_make_the_model_move_as_the_chain_says() {
        let c = chain();
        let v = 3.7;
        let tau = c.torques(&X, v);
        let (q, qd) = coordinates(&X);
        let mut qdd = ZERO_VEC;
        c.model()
            .forward_dynamics(&vec_from(&q), &vec_from(&qd), &vec_from(&tau), &mut qdd)
            .unwrap();
        let (dx, u2) = c.rhs(&X, v);
        // q̈_l1 = q_l2, q̈_m1 = v, q̈_m2 = u2, q̈_l2 as the chain says.
        assert!((qdd[0] - X[2]).abs() < 1e-12);
        assert!((qdd[2] - v).abs() < 1e-12);
        assert!((qdd[3] - u2).abs() < 1e-12);
        assert!((qdd[1] - dx[3]).abs() < 1e-12);
    }

    #[test]
    fn the_report_s_closed_form_chain_agrees_with_the_derived_one() {
        // Eq. (33) with its operators restored (and block A of the appendix).
        let c = chain();
        let (dx, u2) = c.rhs(&X, 0.0);
        let p = ElasticJointParams::default();
        let [p1, p2, p3, p4, ..] = p.p;
        let (p7, k1, k2) = (p.p[6], p.k[0], p.k[1]);
        let [x1, x2, x3, x4, x5, _, x7, _] = X;
        let x4dot = k2 / p3 * x5
            - (p2 * x2 * x2 * (2.0 * x3).sin() + 2.0 * k2 * x3 + 2.0 * p7 * x3.cos()) / (2.0 * p3);
        let x6dot = k1 / p4 * x7
            - (-p2 * x2 * x4 * (2.0 * x3).sin() + k1 * x1 + p1 * x3 + p2 * x3 * x3.cos().powi(2))
                / p4;
        assert!((dx[3] - x4dot).abs() < 1e-12, "{} vs {x4dot}", dx[3]);
        assert!((u2 - x6dot).abs() < 1e-12, "{u2} vs {x6dot}");
        assert!((dx[1] - x3).abs() < 1e-14);
    }

    #[test]
    fn the_flat_output_derivatives_match_lie_derivatives_by_finite_differences() {
        // y⁽³⁾ = x4 and y⁽⁴⁾ = F4; y⁽⁵⁾ = ∇F4 · F by central differences.
        let c = chain();
        let y = c.flat_output(&X, 0.0);
        let (f, _) = c.rhs(&X, 0.0);
        assert!((y[0] - X[0]).abs() < 1e-15 && (y[1] - X[1]).abs() < 1e-15);
        assert!((y[2] - X[2]).abs() < 1e-14 && (y[3] - X[3]).abs() < 1e-14);
        assert!((y[4] - f[3]).abs() < 1e-12);
        let h = 1e-6;
        let mut xp = X;
        let mut xm = X;
        for i in 0..STATES {
            xp[i] += h * f[i];
            xm[i] -= h * f[i];
        }
        let d = (c.rhs(&xp, 0.0).0[3] - c.rhs(&xm, 0.0).0[3]) / (2.0 * h);
        assert!(
            (y[5] - d).abs() < 1e-6 * d.abs().max(1.0),
            "{} vs {d}",
            y[5]
        );
    }

    #[test]
    fn the_stage_gains_are_the_spring_over_inertia_ratios() {
        let c = chain();
        let g = c.stage_gains(&X);
        let p = ElasticJointParams::default();
        let want = [
            1.0,
            1.0,
            1.0,
            p.k[1] / p.p[2],
            1.0,
            p.k[0] / p.p[3],
            1.0,
            1.0,
        ];
        for k in 0..STATES {
            assert!(
                (g[k] - want[k]).abs() < 1e-12 * want[k],
                "stage {k}: {}",
                g[k]
            );
        }
        // y⁽⁸⁾ is affine in v with slope Π g.
        let y0 = c.flat_output(&X, 0.0)[8];
        let y1 = c.flat_output(&X, 1.0)[8];
        let b: f64 = g.iter().product();
        assert!(((y1 - y0) - b).abs() < 1e-9 * b, "{} vs {b}", y1 - y0);
    }

    #[test]
    fn a_model_whose_first_motor_moves_a_link_directly_is_refused() {
        // A coupling p4 between link 1 and motor 2 is the report's; none at all leaves u2
        // without authority over link 1.
        let mut p = ElasticJointParams::default();
        p.p[3] = 0.0;
        let err = ChainForm::new(ElasticJoint::new(p)).unwrap_err();
        assert!(err
            .to_string()
            .contains("motor 2 does not accelerate link 1"));
    }
}
