//! The slow process: the slow task wired to its channels (states in, plans out) and to the
//! faults that act on them, the lockstep emulation of a delayed solve included.

use super::control_loop::{ControlShell, FreshStates, Step, Stepped};
use super::driver::{Cycle, Shell};
use super::lockstep::{ClockInput, Lockstep};
use super::outputs::{rejects_by_name, Histograms};
use super::{ProcessError, Session};
use crate::channels::{Loan, Writer};
use crate::config::{LoopTiming, Scenario, SlowRelease};
use crate::faults::corrupt::Corruptor;
use crate::faults::late_solve::{LateSolve, SolveSlot};
use crate::faults::link::{Delivered, Link};
use crate::faults::local::ComputeDelay;
use crate::metrics::LatencyHistogram;
use crate::stats::SlowResults;
use crate::tasks::SlowTask;
use crate::time::monotonic_ns;
use crate::wire::{plan_status, JointState, Plan, Role};
use std::collections::BTreeMap;

/// The slow loop's wiring.
pub struct SlowShell {
    task: SlowTask,
    solve: LatencyHistogram,
    state_in: Link<JointState>,
    plan_out: Writer<Plan>,
    corruptor: Corruptor,
    delay: ComputeDelay,
    late: LateSolve<Loan<Plan>>,
    states: FreshStates,
    /// Released by arrival: the state of the next cycle, found and not planned from yet.
    pending: Option<Delivered<JointState>>,
    /// Released by arrival: the last cycle planned.
    last_cycle: Option<u64>,
    ratio: u64,
}

impl SlowShell {
    /// Plan from `state` in place in a loaned sample; returns it and the solve time, ns.
    fn plan(&mut self, state: &JointState) -> Result<(Loan<Plan>, u64), ProcessError> {
        let mut plan = self.plan_out.loan()?;
        let t0 = monotonic_ns();
        self.task.step(state, &mut plan);
        let solve_ns = monotonic_ns() - t0;
        self.solve.record(solve_ns);
        Ok((plan, solve_ns))
    }

    /// Lockstep: no new plan for the cycle at tick `k`.
    fn hold(&mut self, s: &Session, k: u64) -> Result<(), ProcessError> {
        let mut p = self.plan_out.loan()?;
        p.header.tick = k;
        p.header.sample_time_ns = k * s.scenario.plant.timing.period_ns();
        p.dof = s.scenario.robot.dof as u32;
        p.steps = 1;
        p.step_ns = s.scenario.slow.timing.period_ns();
        p.status = plan_status::HOLD;
        self.plan_out.send(p)?;
        Ok(())
    }

    /// Lockstep: the cycle's one plan message, a late plan coming out now or a HOLD.
    fn late_or_hold(
        &mut self,
        s: &Session,
        k: u64,
        late: Option<Loan<Plan>>,
    ) -> Result<(), ProcessError> {
        match late {
            Some(p) => self.corruptor.send(&mut self.plan_out, p).map(|_| ())?,
            None => self.hold(s, k)?,
        }
        Ok(())
    }
}

impl Shell for SlowShell {
    const ROLE: Role = Role::Slow;
    type Results = SlowResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(SlowShell {
            task: SlowTask::new(&s.setup()?)?,
            state_in: s.link()?,
            plan_out: s.writer()?,
            corruptor: Corruptor::for_channel(&s.scenario, "plan"),
            delay: ComputeDelay::for_loop(&s.scenario, "slow"),
            late: LateSolve::default(),
            states: FreshStates::default(),
            solve: LatencyHistogram::new(),
            pending: None,
            last_cycle: None,
            ratio: s.scenario.slow_ratio().max(1),
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.slow.timing
    }

    fn start(&mut self, epoch_ns: u64) -> Result<(), ProcessError> {
        self.plan_out.set_epoch(epoch_ns);
        Ok(())
    }

    fn finish(&self, h: &mut Histograms) -> (SlowResults, BTreeMap<String, u64>) {
        let mpc = self.task.mpc_report().map(|mut m| {
            m.solve_us = self.solve.summary_us();
            m
        });
        if mpc.is_some() {
            h.add("mpc_solve", &self.solve);
        }
        let results = SlowResults {
            planner: self.task.planner_name().to_string(),
            state_link: self.state_in.counters(),
            plan_corrupted_sent: self.corruptor.corrupted,
            delayed_cycles: self.delay.delayed_cycles,
            busy_cycles: self.late.busy_cycles,
            superseded_plans: self.late.superseded_plans,
            plans_published: self.task.plans(),
            mpc,
            cycles_without_state: self.states.missed,
        };
        (results, rejects_by_name(&[self.state_in.rejects()]))
    }
}

impl ControlShell for SlowShell {
    fn ticks_per_cycle(s: &Scenario) -> u64 {
        s.slow_ratio()
    }

    fn arrival_poll_ns(s: &Scenario) -> Option<u64> {
        (s.slow.release == SlowRelease::Arrival).then_some(s.slow.arrival_poll_us * 1000)
    }

    fn arrival(&mut self, now_sim_ns: u64) -> Result<Option<u64>, ProcessError> {
        if let Some(st) = &self.pending {
            return Ok(Some(st.header.tick));
        }
        let Some(state) = self.state_in.drain_latest(now_sim_ns)? else {
            return Ok(None);
        };
        // A state of a cycle already planned (the plant's other ticks, on one host) waits for
        // nothing; a new cycle's state starts it, and the cycles skipped had no state.
        let cycle = state.header.tick / self.ratio;
        if self.last_cycle.is_some_and(|c| cycle <= c) {
            return Ok(None);
        }
        self.states.missed += cycle - self.last_cycle.map_or(0, |c| c + 1);
        self.last_cycle = Some(cycle);
        let k = state.header.tick;
        self.pending = Some(state);
        Ok(Some(k))
    }

    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        let state = match self.pending.take() {
            Some(found) => Some(found),
            None => self.state_in.drain_latest(cx.sim_ns())?,
        };
        // Stale state: no new plan (the fast loop keeps the last one while it is valid).
        if let Some(state) = self.states.take(state) {
            cx.record_input_age(cx.now_rel(), state.header.publish_ns);
            let (mut plan, solve_ns) = self.plan(&state)?;
            let extra = self.delay.extra_ns(state.header.sample_time_ns);
            self.delay.burn(extra);
            plan.solve_ns = solve_ns + extra;
            self.corruptor.send(&mut self.plan_out, plan)?;
        }
        Ok(())
    }

    fn lockstep_cycle(&mut self, cx: &mut Cycle<'_>, ls: &mut Lockstep) -> Stepped {
        let ratio = cx.s.scenario.slow_ratio();
        let (j, state) = match ls.clock_input(cx.s, &mut self.state_in, cx.k, Role::Plant)? {
            ClockInput::At(state) => (cx.j, state),
            // Behind the plant (paused, or joining): resume at the next cycle boundary.
            ClockInput::Behind { tick, message } if tick.is_multiple_of(ratio) => {
                (tick / ratio, message)
            }
            ClockInput::Behind { tick, .. } => {
                return Ok(Step::Retry {
                    cycle: tick.div_ceil(ratio),
                })
            }
        };
        let k = j * ratio;
        let now_sim = k * cx.s.scenario.plant.timing.period_ns();
        // Exactly one plan message per cycle: the fast loop's mailbox holds one, so a second one
        // in the same step could overwrite the first before it is read.
        let late = match self.late.poll(now_sim) {
            // A solve still running (delay fault): nothing new this cycle, a missed release.
            SolveSlot::Busy => {
                cx.metrics.deadline_misses += 1;
                self.hold(cx.s, k)?;
                return Ok(Step::Ran {
                    cycle: j,
                    compute: None,
                });
            }
            SolveSlot::Free(late) => late.map(|mut p| {
                p.header.tick = k;
                p
            }),
        };
        let Some(state) = state else {
            self.states.missed += 1;
            self.late_or_hold(cx.s, k, late)?;
            return Ok(Step::Ran {
                cycle: j,
                compute: None,
            });
        };
        // The next solve starts in the same cycle, as a periodic loop's next release after an
        // overrun.
        let start = monotonic_ns();
        cx.record_input_age(start.saturating_sub(cx.epoch), state.header.publish_ns);
        let (mut plan, solve_ns) = self.plan(&state)?;
        let extra = self.delay.extra_ns(state.header.sample_time_ns);
        plan.solve_ns = solve_ns + extra;
        drop(state);
        if extra > 0 {
            self.delay.delayed_cycles += 1;
            self.late.start(plan, now_sim + extra);
            self.late_or_hold(cx.s, k, late)?;
        } else {
            // A fresh plan supersedes a late one coming out in the same cycle.
            if late.is_some() {
                self.late.supersede();
            }
            drop(late);
            self.corruptor.send(&mut self.plan_out, plan)?;
        }
        Ok(Step::Ran {
            cycle: j,
            compute: Some((start, monotonic_ns() + extra)),
        })
    }

    fn rejects_total(&self) -> u64 {
        self.state_in.rejects().total()
    }

    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        s.report_rejects("state", self.state_in.take_new_rejects(), Some(Role::Plant))
    }
}
