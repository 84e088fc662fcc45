//! `pd`: computed-torque PID on the plan, its acceleration as feedforward, through the nominal
//! model. Its fallback holds the last planned reference with the error integral frozen.

use super::{LawInput, LawOutput};
use crate::config::ConfigError;
use crate::control::{inverse_dynamics_torque, ComputedTorquePd};
use crate::model::Model;
use crate::tasks::{models, Setup, Task, Tick};

/// The computed-torque PID law.
pub struct PdLaw {
    pd: ComputedTorquePd,
    nominal: Model,
}

/// Build from `[fast.pd]` and the nominal model.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn super::Law>, ConfigError> {
    let s = setup.scenario;
    let g =
        s.fast.pd.as_ref().ok_or_else(|| {
            ConfigError::missing("fast.pd", "law = \"pd\" needs a [fast.pd] table")
        })?;
    Ok(Box::new(PdLaw {
        pd: ComputedTorquePd::new(&g.kp, &g.kd, &g.ki),
        nominal: models::nominal(setup)?,
    }))
}

impl Task for PdLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, _tick: Tick, x: &LawInput, out: &mut LawOutput) {
        let dt = if x.fallback { 0.0 } else { x.dt };
        self.pd
            .acceleration(&x.reference, &x.q, &x.qd, dt, &mut out.v);
        inverse_dynamics_torque(&*self.nominal, &x.q, &x.qd, &out.v, &mut out.tau);
    }
}
