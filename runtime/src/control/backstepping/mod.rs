//! Backstepping for the elastic-joint arm of seed 002: the chain form derived from the model
//! ([`chain`]), the recursive design on it ([`design`]), and the law that joins them.
//!
//! Each cycle the law maps the measured state to the chain state (shifting link 1 and motor 1
//! by the set point: the model does not depend on the base angle), expands the flat output
//! `y = q_l1 − r` to its eighth derivative by Taylor-mode differentiation, forms the errors
//! `e = T Y`, asks the designed `y⁽⁸⁾`, solves `y⁽⁸⁾ = L_f⁸y + b v` for `v` and maps
//! `(v, u2)` to the motor torques through the model. No heap, no lock.

use crate::ad::Scalar;

pub mod chain;
pub mod design;

pub use chain::{chain_state, coordinates, ChainForm, ChainFormError, STATES, STATE_NAMES};
pub use design::{lyapunov, BacksteppingDesign, BacksteppingGains};

/// One cycle of the law.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BacksteppingStep {
    /// The chain input `v = q̈_m1`.
    pub v: f64,
    /// The triangulating `u2 = q̈_m2`.
    pub u2: f64,
    /// Motor torques.
    pub tau: [f64; 2],
    /// Error coordinates.
    pub e: [f64; STATES],
    /// `V = ½ Σ e²`.
    pub lyapunov: f64,
}

/// The backstepping law.
///
/// ```
/// use cadence::control::backstepping::{Backstepping, BacksteppingGains, ChainForm};
/// use cadence::model::{ElasticJoint, ElasticJointParams};
/// let chain = ChainForm::new(ElasticJoint::new(ElasticJointParams::default())).unwrap();
/// let law = Backstepping::new(chain, BacksteppingGains::unit());
/// // At the equilibrium (q_l2 = 0, q_m2 = p7/K2) the law holds link 2 with motor 2 alone.
/// let s = law.step(&[0.0, 0.0, 0.0, 0.25], &[0.0; 4], 0.0);
/// assert!(s.lyapunov < 1e-20 && s.tau[0].abs() < 1e-9 && (s.tau[1] - 50.0).abs() < 1e-9);
/// ```
#[derive(Debug, Clone)]
pub struct Backstepping {
    chain: ChainForm,
    design: BacksteppingDesign,
}

impl Backstepping {
    /// The law of `gains` on `chain` (check the gains with [`BacksteppingGains::invalid`]).
    pub fn new(chain: ChainForm, gains: BacksteppingGains) -> Self {
        Backstepping {
            chain,
            design: BacksteppingDesign::new(gains),
        }
    }

    /// The chain form.
    pub fn chain(&self) -> &ChainForm {
        &self.chain
    }

    /// The design.
    pub fn design(&self) -> &BacksteppingDesign {
        &self.design
    }

    /// The chain state of `(q, q̇)` relative to the set point `r` of link 1.
    #[inline]
    pub fn chain_state(&self, q: &[f64], qd: &[f64], r: f64) -> [f64; STATES] {
        let mut x = chain_state(q, qd);
        x[0] -= r;
        x[6] -= r;
        x
    }

    /// The error coordinates of a chain state.
    pub fn errors(&self, x: &[f64; STATES]) -> [f64; STATES] {
        self.design.errors(&self.chain.flat_output(x, 0.0))
    }

    /// One cycle at `(q, q̇)` (model order `q_l1, q_l2, q_m1, q_m2`) with set point `r` for
    /// link 1.
    pub fn step(&self, q: &[f64], qd: &[f64], r: f64) -> BacksteppingStep {
        let x = self.chain_state(q, qd, r);
        self.step_chain(&x)
    }

    /// One cycle at chain state `x`.
    pub fn step_chain(&self, x: &[f64; STATES]) -> BacksteppingStep {
        let y = self.chain.flat_output(x, 0.0);
        let b: f64 = self.chain.stage_gains(x).iter().product();
        let e = self.design.errors(&y);
        let v = (self.design.commanded_top_derivative(&y) - y[STATES]) / b;
        let (_, u2) = self.chain.rhs(x, v);
        BacksteppingStep {
            v,
            u2,
            tau: self.chain.torques(x, v),
            e,
            lyapunov: lyapunov(&e),
        }
    }

    /// The chain input `v` and the errors at `x` over any scalar (a reference in
    /// double-double runs the same law as the f64 one).
    pub fn input_of<S: Scalar>(&self, x: &[S; STATES]) -> (S, [S; STATES]) {
        let y = self.chain.flat_output(x, S::zero());
        let xv = x.map(|s| s.value());
        let b: f64 = self.chain.stage_gains(&xv).iter().product();
        let e = self.design.errors_of(&y);
        let v = (self.design.commanded_top_derivative_of(&y) - y[STATES]).scale(1.0 / b);
        (v, e)
    }

    /// The chain state whose errors are `e` (the inverse of the change of coordinates):
    /// forward substitution, since `y⁽ᵏ⁻¹⁾` is affine in `x_k` with slope `Π_{j<k} g_j`.
    pub fn state_of_errors(&self, e: &[f64; STATES]) -> [f64; STATES] {
        let want = self.design.derivatives_of(e);
        let mut x = [0.0; STATES];
        for k in 0..STATES {
            // Two Newton steps: the first is exact for an affine dependence, the second
            // removes its rounding.
            for _ in 0..2 {
                let y = self.chain.flat_output(&x, 0.0);
                let slope: f64 = self.chain.stage_gains(&x)[..k].iter().product();
                x[k] += (want[k] - y[k]) / slope;
            }
        }
        x
    }
}
