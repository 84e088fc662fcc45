//! The fast process: the fast task wired to its channels (states and plans in, commands and
//! telemetry out) and to the faults that act on them.

use super::control_loop::{ControlShell, FreshStates, Step, Stepped};
use super::driver::{Cycle, Shell};
use super::lockstep::{ClockInput, Lockstep};
use super::outputs::{rejects_by_name, Histograms};
use super::{ProcessError, Session};
use crate::channels::Writer;
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::faults::corrupt::Corruptor;
use crate::faults::link::Link;
use crate::faults::local::ComputeDelay;
use crate::metrics::LatencyHistogram;
use crate::stats::FastResults;
use crate::tasks::FastTask;
use crate::time::monotonic_ns;
use crate::wire::{command_flags, fault_kind, JointCommand, JointState, Plan, Role, Telemetry};
use std::collections::BTreeMap;

/// The fast loop's wiring.
pub struct FastShell {
    task: FastTask,
    state_in: Link<JointState>,
    plan_in: Link<Plan>,
    corruptor: Corruptor,
    delay: ComputeDelay,
    command_out: Writer<JointCommand>,
    telemetry_out: Writer<Telemetry>,
    plan_age: LatencyHistogram,
    step: LatencyHistogram,
    states: FreshStates,
}

/// Offer a plan to the fast task; an adopted one's age is measured.
fn offer_plan(task: &mut FastTask, age: &mut LatencyHistogram, plan: &Plan, now_rel: u64) {
    if task.accept_plan(plan) {
        age.record(now_rel.saturating_sub(plan.header.publish_ns));
    }
}

impl FastShell {
    /// Run the task on a state, report what changed, and send the command (through the
    /// faults) and the telemetry.
    fn control(&mut self, s: &mut Session, state: &JointState) -> Result<(), ProcessError> {
        let mut command = self.command_out.loan()?;
        let mut telemetry = self.telemetry_out.loan()?;
        let t0 = monotonic_ns();
        let events = self.task.step(state, &mut command, &mut telemetry);
        self.step.record(monotonic_ns() - t0);
        let t_s = state.header.sample_time_ns as f64 * 1e-9;
        if let Some(frozen) = events.sensor_frozen {
            tracing::warn!(
                "sensor {} at {t_s:.3} s",
                if frozen {
                    "FROZEN: state unchanged while motion is commanded"
                } else {
                    "live again"
                }
            );
            s.fault(
                fault_kind::SENSOR_FROZEN,
                frozen as u32,
                Some(Role::Plant),
                t_s,
            )?;
        }
        if s.args.clock == ClockMode::Realtime {
            let extra = self.delay.extra_ns(state.header.sample_time_ns);
            self.delay.burn(extra);
        }
        self.corruptor.send(&mut self.command_out, command)?;
        self.telemetry_out.send(telemetry)?;
        if let Some(fallback) = events.fallback {
            s.fault(fault_kind::FALLBACK, fallback as u32, Some(Role::Slow), t_s)?;
        }
        Ok(())
    }

    /// Lockstep: no usable state for tick `k`; tell the plant to keep what it holds.
    fn hold(&mut self, s: &Session, k: u64) -> Result<(), ProcessError> {
        self.states.missed += 1;
        let mut c = self.command_out.loan()?;
        c.header.tick = k;
        c.header.sample_time_ns = k * s.scenario.plant.timing.period_ns();
        c.inputs = s.scenario.robot.inputs() as u32;
        c.flags = command_flags::HOLD;
        self.command_out.send(c)?;
        Ok(())
    }
}

impl Shell for FastShell {
    const ROLE: Role = Role::Fast;
    type Results = FastResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(FastShell {
            task: FastTask::new(&s.setup()?)?,
            state_in: s.link()?,
            plan_in: s.link()?,
            corruptor: Corruptor::for_channel(&s.scenario, "command"),
            delay: ComputeDelay::for_loop(&s.scenario, "fast"),
            command_out: s.writer()?,
            telemetry_out: s.writer()?,
            plan_age: LatencyHistogram::new(),
            step: LatencyHistogram::new(),
            states: FreshStates::default(),
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.fast.timing
    }

    fn start(&mut self, epoch_ns: u64) -> Result<(), ProcessError> {
        self.command_out.set_epoch(epoch_ns);
        self.telemetry_out.set_epoch(epoch_ns);
        Ok(())
    }

    fn finish(&self, h: &mut Histograms) -> (FastResults, BTreeMap<String, u64>) {
        h.add("law_step", &self.step);
        h.add("plan_age", &self.plan_age);
        let mut r = self.task.results();
        r.state_link = self.state_in.counters();
        r.plan_link = self.plan_in.counters();
        r.command_corrupted_sent = self.corruptor.corrupted;
        r.delayed_cycles = self.delay.delayed_cycles;
        r.law_step_us = self.step.summary_us();
        r.cycles_without_state = self.states.missed;
        r.plan_age_us = self.plan_age.summary_us();
        let rejects = rejects_by_name(&[self.state_in.rejects(), self.plan_in.rejects()]);
        (r, rejects)
    }
}

impl ControlShell for FastShell {
    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        let now_rel = cx.now_rel();
        if let Some(plan) = self.plan_in.drain_latest(cx.sim_ns())? {
            offer_plan(&mut self.task, &mut self.plan_age, &plan, now_rel);
        }
        if self.plan_in.rejects().total() > 0 {
            self.task.plan_rejected();
        }
        // Never act twice on the same measurement.
        if let Some(state) = self.states.take(self.state_in.drain_latest(cx.sim_ns())?) {
            cx.record_input_age(now_rel, state.header.publish_ns);
            self.control(cx.s, &state)?;
        }
        Ok(())
    }

    fn lockstep_cycle(&mut self, cx: &mut Cycle<'_>, ls: &mut Lockstep) -> Stepped {
        let (k, state) = match ls.clock_input(cx.s, &mut self.state_in, cx.k, Role::Plant)? {
            ClockInput::At(state) => (cx.k, state),
            // Behind the plant (paused, or joining after a restart): catch up to it.
            ClockInput::Behind { tick, message } => (tick, message),
        };
        let sim_ns = k * cx.s.scenario.plant.timing.period_ns();
        let epoch = cx.epoch;
        if k.is_multiple_of(cx.s.scenario.slow_ratio()) {
            // A plan that comes late is still valid for the rest of its horizon.
            let FastShell {
                task,
                plan_in,
                plan_age,
                ..
            } = self;
            ls.side_input(cx.s, plan_in, k, Role::Slow, |_, plan| {
                offer_plan(task, plan_age, plan, monotonic_ns().saturating_sub(epoch));
            })?;
        }
        if self.plan_in.rejects().total() > 0 {
            self.task.plan_rejected();
        }
        if let Some(plan) = self.plan_in.release_due(sim_ns) {
            offer_plan(
                &mut self.task,
                &mut self.plan_age,
                &plan,
                monotonic_ns().saturating_sub(epoch),
            );
        }
        let Some(state) = state else {
            self.hold(cx.s, k)?;
            return Ok(Step::Ran {
                cycle: k,
                compute: None,
            });
        };
        let start = monotonic_ns();
        cx.record_input_age(start.saturating_sub(epoch), state.header.publish_ns);
        self.control(cx.s, &state)?;
        Ok(Step::Ran {
            cycle: k,
            compute: Some((start, monotonic_ns())),
        })
    }

    fn rejects_total(&self) -> u64 {
        self.state_in.rejects().total() + self.plan_in.rejects().total()
    }

    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        s.report_rejects("state", self.state_in.take_new_rejects(), Some(Role::Plant))?;
        s.report_rejects("plan", self.plan_in.take_new_rejects(), Some(Role::Slow))
    }
}
