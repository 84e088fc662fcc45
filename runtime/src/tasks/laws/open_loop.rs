//! `open_loop`: torque sinusoids, optionally on top of the nominal gravity torque. No feedback:
//! the plant's own response (and its energy books) is what such a run shows.

use super::{LawInput, LawOutput};
use crate::config::ConfigError;
use crate::control::Sinusoid;
use crate::model::Model;
use crate::tasks::{models, Setup, Task, Tick};

/// The open-loop torque law.
pub struct OpenLoopLaw {
    torque: Sinusoid,
    inputs: usize,
    gravity: Option<Model>,
}

/// Build from `[fast.open_loop]`.
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn super::Law>, ConfigError> {
    let s = setup.scenario;
    let m = s.fast.open_loop.as_ref().ok_or_else(|| {
        ConfigError::missing(
            "fast.open_loop",
            "law = \"open_loop\" needs a [fast.open_loop] table",
        )
    })?;
    let gravity = if m.gravity_compensation {
        let nominal = models::nominal(setup)?;
        if nominal.input_matrix().is_some() {
            return Err(ConfigError::invalid(
                "fast.open_loop.gravity_compensation",
                true,
                "gravity compensation needs a fully actuated nominal model",
            ));
        }
        Some(nominal)
    } else {
        None
    };
    Ok(Box::new(OpenLoopLaw {
        torque: Sinusoid::new(&m.amplitude, &m.omega, &m.phase, &[]),
        inputs: s.robot.inputs(),
        gravity,
    }))
}

impl Task for OpenLoopLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, tick: Tick, x: &LawInput, out: &mut LawOutput) {
        if let Some(m) = &self.gravity {
            m.gravity(&x.q, &mut out.tau);
        }
        let t = tick.t_s();
        for i in 0..self.inputs {
            out.tau[i] += self.torque.sample(i, t).0;
        }
    }
}
