//! `tvlqr`: seed 001's perturbation controller on the flexible space robot
//! (`robot.model = "space_robot"`): u = Q0(t) + u_o(t) − G(t) x from the schedule planned
//! along the maneuver of `[fast.tvlqr] case`, x the measured deviation of all 15 coordinates
//! from it. `feedback = false` and `open_loop = false` leave Q0 alone (the paper's
//! "uncontrolled"). Past the schedule's end the inputs are 0 (the robot coasts). Its output:
//! the inputs, and its signals x's displacement part (`deviation`, 15) and the inputs beyond
//! Q0 (`correction`).

use super::config::tvlqr_section;
use super::schedule;
use crate::config::ConfigError;
use crate::control::tvlqr::Schedule;
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::model::space_robot::DOF;
use crate::tasks::laws::{Law, LawInput, LawOutput};
use crate::tasks::{Setup, Task, Tick};
use crate::wire::{Lanes, Signal};
use std::sync::Arc;

/// What the law publishes: the deviation from the maneuver and the inputs beyond Q0.
pub const SIGNALS: &[Signal] = &[
    Signal {
        name: "deviation",
        unit: "rad|m",
        about: "x's displacement part: each coordinate less the maneuver's (the modes less 0)",
        lanes: Lanes::Coordinates,
    },
    Signal {
        name: "correction",
        unit: "N·m|N",
        about: "the inputs beyond the rigid feedforward Q0: u_o and the TV-LQR feedback −G(t) x",
        lanes: Lanes::Inputs,
    },
];
const DEVIATION: usize = 0;
const CORRECTION: usize = 1;

/// The perturbation controller.
pub struct TvlqrLaw {
    schedule: Arc<Schedule>,
    feedback: bool,
    open_loop: bool,
}

/// Build from `[fast.tvlqr]` and the setup's schedule (the file the launcher planned, or a
/// plan made for this setup).
pub fn build(setup: &Setup<'_>) -> Result<Box<dyn Law>, ConfigError> {
    let s = setup.scenario;
    let t = tvlqr_section(&s.fast.plugins)?;
    if s.robot.model != "space_robot" {
        return Err(ConfigError::invalid(
            "robot.model",
            &s.robot.model,
            "law = \"tvlqr\" is seed 001's controller: model = \"space_robot\"",
        ));
    }
    Ok(Box::new(TvlqrLaw {
        schedule: schedule::of(setup)?,
        feedback: t.feedback,
        open_loop: t.open_loop,
    }))
}

impl Task for TvlqrLaw {
    type Input = LawInput;
    type Output = LawOutput;

    fn step(&mut self, tick: Tick, x: &LawInput, out: &mut LawOutput) {
        let Some(s) = self.schedule.sample_at(tick.t_s()) else {
            return;
        };
        if self.feedback {
            self.schedule.input(s, &x.q, &x.qd, &mut out.tau);
            if !self.open_loop {
                for (u, o) in out.tau.iter_mut().zip(s.open_loop.iter()) {
                    *u -= o;
                }
            }
        } else {
            out.tau[..RIGID_DOF].copy_from_slice(&s.force);
            if self.open_loop {
                for (u, o) in out
                    .tau
                    .iter_mut()
                    .zip(s.open_loop.iter())
                    .take(self.schedule.inputs)
                {
                    *u += o;
                }
            }
        }
        for i in 0..DOF {
            out.signals[DEVIATION][i] = x.q[i] - if i < RIGID_DOF { s.q[i] } else { 0.0 };
        }
        for i in 0..self.schedule.inputs {
            out.signals[CORRECTION][i] = out.tau[i] - if i < RIGID_DOF { s.force[i] } else { 0.0 };
        }
    }
}
