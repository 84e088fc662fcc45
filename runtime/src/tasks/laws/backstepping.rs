//! `backstepping`: seed 002's law on the elastic-joint arm (`robot.model = "elastic_joint"`):
//! the chain form derived from the nominal model, the recursive design with gains `κ = σ = ω`
//! (`[fast.backstepping] omega`; 1 is the report's design), the flat output `q_l1` regulated
//! to the reference's link-1 position. Its output: the motor torques, `v = (v, u2)` (the
//! chain input and the triangulating motor-2 acceleration), the errors `e1..e8` in `aux_a` and
//! `V = ½ Σ e²` in `aux_b[0]`.

use super::{LawInput, LawOutput};
use crate::config::{ConfigError, Scenario};
use crate::control::backstepping::{Backstepping, BacksteppingGains, ChainForm, STATES};
use crate::model::ElasticJoint;
use crate::tasks::{builders, Task, Tick};

/// The backstepping law.
pub struct BacksteppingLaw {
    law: Backstepping,
}

/// The law of a scenario: `[fast.backstepping]` on the nominal elastic-joint model.
pub fn law_of(s: &Scenario) -> Result<Backstepping, ConfigError> {
    let section = s.fast.backstepping.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "fast.backstepping",
            "law = \"backstepping\" needs a [fast.backstepping] table (omega)",
        )
    })?;
    let spec = s.nominal_model();
    let where_ = if s.nominal.is_some() {
        "nominal"
    } else {
        "robot"
    };
    if spec.model != "elastic_joint" {
        return Err(ConfigError::invalid(
            format!("{where_}.model"),
            &spec.model,
            "law = \"backstepping\" works on the chain form of model = \"elastic_joint\"",
        ));
    }
    let params = builders::elastic_params(&spec, where_)?;
    let chain = ChainForm::new(ElasticJoint::new(params))
        .map_err(|e| ConfigError::invalid(format!("{where_}.elastic"), "", e.to_string()))?;
    Ok(Backstepping::new(
        chain,
        BacksteppingGains::time_scaled(section.omega),
    ))
}

/// Build from `[fast.backstepping]` and the nominal model.
pub fn build(s: &Scenario) -> Result<Box<dyn super::Law>, ConfigError> {
    Ok(Box::new(BacksteppingLaw { law: law_of(s)? }))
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
        out.aux_a[..STATES].copy_from_slice(&s.e);
        out.aux_b[0] = s.lyapunov;
    }
}

/// A function of a measured state (q, q̇).
pub type StateFunction = dyn Fn(&[f64], &[f64]) -> f64;

/// The law's Lyapunov function of a backstepping scenario at a measured state (q, q̇), with
/// the set point of link 1 its reference holds at t = 0; `None` for another law or one that
/// does not build.
pub fn lyapunov_of(s: &Scenario) -> Option<Box<StateFunction>> {
    if s.fast.law != "backstepping" {
        return None;
    }
    let law = law_of(s).ok()?;
    let r = crate::tasks::reference(s).sample(0, 0.0).0;
    Some(Box::new(move |q: &[f64], qd: &[f64]| {
        if q.len() < 4 || qd.len() < 4 {
            return f64::NAN;
        }
        let x = law.chain_state(q, qd, r);
        crate::control::backstepping::lyapunov(&law.errors(&x))
    }))
}
