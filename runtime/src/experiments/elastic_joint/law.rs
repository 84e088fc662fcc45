//! `backstepping`: seed 002's law on the elastic-joint arm (`robot.model = "elastic_joint"`):
//! the chain form derived from the nominal model, the recursive design with gains `κ = σ = ω`
//! (`[fast.backstepping] omega`; 1 is the report's design), the flat output `q_l1` regulated
//! to the reference's link-1 position. Its output: the motor torques, `v = (v, u2)` (the
//! chain input and the triangulating motor-2 acceleration), and its signals: the errors
//! `e1..e8` (`chain_error`) and `V = ½ Σ e²` (`lyapunov`).

use super::config::backstepping;
use super::model;
use crate::config::ConfigError;
use crate::control::backstepping::{lyapunov, Backstepping, BacksteppingGains, ChainForm, STATES};
use crate::model::ElasticJoint;
use crate::tasks::laws::{Law, LawInput, LawOutput};
use crate::tasks::{Setup, Task, Tick};
use crate::wire::{Lanes, Signal};

/// What the law publishes: the chain's errors and its Lyapunov function.
pub const SIGNALS: &[Signal] = &[
    Signal {
        name: "chain_error",
        unit: "rad·s⁻ᵏ⁺¹ (e_k)",
        about: "the backstepping errors e1..e8 of the chain form (e_k in the (k−1)-th derivative of q_l1's units)",
        lanes: Lanes::Fixed(STATES),
    },
    Signal {
        name: "lyapunov",
        unit: "(as Σ e²)",
        about: "the design's Lyapunov function V = ½ Σ e²",
        lanes: Lanes::Fixed(1),
    },
];
const CHAIN_ERROR: usize = 0;
const LYAPUNOV: usize = 1;

/// The backstepping law.
pub struct BacksteppingLaw {
    law: Backstepping,
}

/// The law of a setup: `[fast.backstepping]` on the nominal elastic-joint model.
pub fn law_of(setup: &Setup<'_>) -> Result<Backstepping, ConfigError> {
    let s = setup.scenario;
    let section = backstepping(&s.fast.plugins)?;
    let spec = s.nominal_model();
    let where_ = setup.nominal_section();
    if spec.model != "elastic_joint" {
        return Err(ConfigError::invalid(
            format!("{where_}.model"),
            &spec.model,
            "law = \"backstepping\" works on the chain form of model = \"elastic_joint\"",
        ));
    }
    let params = model::params(&spec, where_)?;
    let chain = ChainForm::new(ElasticJoint::new(params))
        .map_err(|e| ConfigError::invalid(format!("{where_}.elastic"), "", e.to_string()))?;
    Ok(Backstepping::new(
        chain,
        BacksteppingGains::time_scaled(section.omega),
    ))
}

/// Build from `[fast.backstepping]` and the nominal model.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn Law>, ConfigError> {
    Ok(Box::new(BacksteppingLaw {
        law: law_of(setup)?,
    }))
}

impl Task for BacksteppingLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, _tick: Tick, x: &LawInput, out: &mut LawOutput) {
        let r = x.reference.q_ref[0];
        let s = self.law.step(&x.q[..4], &x.qd[..4], r);
        out.tau[..2].copy_from_slice(&s.tau);
        out.v[0] = s.v;
        out.v[1] = s.u2;
        out.signals[CHAIN_ERROR][..STATES].copy_from_slice(&s.e);
        out.signals[LYAPUNOV][0] = s.lyapunov;
    }
}

/// The law's Lyapunov function at measured states (q, q̇), with the set point of link 1 `r`.
pub struct LyapunovOf {
    law: Backstepping,
    r: f64,
}

impl LyapunovOf {
    /// The law of `setup`, regulating link 1 to `r`.
    pub fn new(setup: &Setup<'_>, r: f64) -> Result<LyapunovOf, ConfigError> {
        Ok(LyapunovOf {
            law: law_of(setup)?,
            r,
        })
    }

    /// V at (q, q̇); NaN for a state without four coordinates.
    pub fn at(&self, q: &[f64], qd: &[f64]) -> f64 {
        if q.len() < 4 || qd.len() < 4 {
            return f64::NAN;
        }
        let x = self.law.chain_state(q, qd, self.r);
        lyapunov(&self.law.errors(&x))
    }
}
