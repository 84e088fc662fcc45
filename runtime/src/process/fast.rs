use super::{Arrival, LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::Writer;
use crate::config::ClockMode;
use crate::faults::corrupt::Corruptor;
use crate::faults::frozen::FrozenSensorMonitor;
use crate::faults::link::Link;
use crate::faults::local::ComputeDelay;
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::metrics::LatencyHistogram;
use crate::tasks::FastTask;
use crate::time::{monotonic_ns, Monotonic};
use crate::wire::{
    command_flags, fault_kind, plan_status, Header, JointCommand, JointState, Plan, Role,
    Telemetry, MAX_DOF,
};

const STATS_EVERY: u64 = 1000;

struct Fast {
    task: FastTask,
    state_in: Link<JointState>,
    plan_in: Link<Plan>,
    corruptor: Corruptor,
    delay: ComputeDelay,
    frozen: FrozenSensorMonitor,
    last_v: [f64; MAX_DOF],
    command_out: Writer<JointCommand>,
    telemetry_out: Writer<Telemetry>,
    plan_age: LatencyHistogram,
    step: LatencyHistogram,
    cycles_without_state: u64,
    in_fallback: bool,
    fallback_entries: u64,
    /// Simulated times (s) the fallback law engaged, the first [`ENTRIES_KEPT`].
    fallback_entry_times: Vec<f64>,
    metrics: LoopMetrics,
}

/// Engagement times kept for the report (preallocated; later ones are counted only).
const ENTRIES_KEPT: usize = 64;

impl Fast {
    fn on_plan(&mut self, plan: &Plan, now_rel: u64) {
        if plan.status & plan_status::HOLD != 0 {
            return;
        }
        self.plan_age
            .record(now_rel.saturating_sub(plan.header.publish_ns));
        self.task.on_plan(plan);
    }

    /// Run the law on a state and publish; returns whether the fallback law ran.
    fn control(&mut self, s: &mut Session, state: &JointState) -> Result<(), ProcessError> {
        let t0 = monotonic_ns();
        let mut out = self.task.step(state);
        self.step.record(monotonic_ns() - t0);
        if let Some(frozen) = self.frozen.observe(state, &self.last_v) {
            tracing::warn!(
                "sensor {} at {:.3} s",
                if frozen {
                    "FROZEN: state unchanged while motion is commanded"
                } else {
                    "live again"
                },
                state.header.sample_time_ns as f64 * 1e-9
            );
            s.fault(
                fault_kind::SENSOR_FROZEN,
                frozen as u32,
                Some(Role::Plant),
                state.header.sample_time_ns as f64 * 1e-9,
            )?;
        }
        self.last_v = out.telemetry.v;
        if self.frozen.frozen {
            out.command.flags |= command_flags::SENSOR_FROZEN;
            out.telemetry.flags |= command_flags::SENSOR_FROZEN;
        }
        if s.args.clock == ClockMode::Realtime {
            let extra = self.delay.extra_ns(state.header.sample_time_ns);
            self.delay.burn(extra);
        }
        self.corruptor.publish(&mut self.command_out, out.command)?;
        self.telemetry_out.publish(out.telemetry)?;
        if out.fallback != self.in_fallback {
            self.in_fallback = out.fallback;
            self.fallback_entries += out.fallback as u64;
            if out.fallback && self.fallback_entry_times.len() < ENTRIES_KEPT {
                self.fallback_entry_times
                    .push(state.header.sample_time_ns as f64 * 1e-9);
            }
            s.fault(
                fault_kind::FALLBACK,
                out.fallback as u32,
                Some(Role::Slow),
                state.header.sample_time_ns as f64 * 1e-9,
            )?;
        }
        Ok(())
    }

    fn stats(&self) -> ProcessStats {
        let mut st = ProcessStats::new(Role::Fast).with_loop(&self.metrics);
        st.add_rejects(self.state_in.reader.rejects());
        st.add_rejects(self.plan_in.reader.rejects());
        st.put("state_link", self.state_in.counters);
        st.put("plan_link", self.plan_in.counters);
        st.put("command_corrupted_sent", self.corruptor.corrupted);
        st.put("delayed_cycles", self.delay.delayed_cycles);
        st.put("sensor_frozen_detections", self.frozen.detections);
        let mut tracking = serde_json::to_value(self.task.tracking.summary()).unwrap_or_default();
        tracking["control_effort"] = serde_json::json!(self.task.control_effort());
        st.put("tracking", tracking);
        st.put("constraints", self.task.violations());
        st.put("law_step_us", self.step.summary_us());
        st.put(
            "sigma_abs_max",
            &self.task.sigma_abs_max[..self.task.tracking.dof()],
        );
        st.histograms.push(("law_step".into(), self.step.clone()));
        st.put("fallback_cycles", self.task.fallback_cycles);
        st.put("stale_plan_cycles", self.task.fallback_cycles);
        st.put("fallback_entries", self.fallback_entries);
        st.put("fallback_entries_s", &self.fallback_entry_times);
        st.put("plans_adopted", self.task.plans_adopted);
        st.put("cycles_without_state", self.cycles_without_state);
        st.put("plan_age_us", self.plan_age.summary_us());
        st.histograms
            .push(("plan_age".into(), self.plan_age.clone()));
        st
    }

    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        s.report_rejects(&mut self.state_in.reader, Some(Role::Plant))?;
        s.report_rejects(&mut self.plan_in.reader, Some(Role::Slow))
    }

    fn rejects(&self) -> u64 {
        self.state_in.reader.rejects().total() + self.plan_in.reader.rejects().total()
    }

    /// Lockstep: no usable state for tick `k`; tell the plant to keep what it holds.
    fn hold(&mut self, s: &Session, k: u64) -> Result<(), ProcessError> {
        self.cycles_without_state += 1;
        self.command_out.publish(JointCommand {
            header: Header {
                tick: k,
                sample_time_ns: k * s.scenario.plant.timing.period_ns(),
                ..Default::default()
            },
            dof: s.dof() as u32,
            flags: command_flags::HOLD,
            ..Default::default()
        })?;
        Ok(())
    }
}

pub(super) fn run(s: &mut Session) -> LoopResult {
    let timing = s.scenario.fast.timing;
    let open = || -> Result<Fast, ProcessError> {
        Ok(Fast {
            task: FastTask::from_scenario(&s.scenario)?,
            state_in: s.link()?,
            plan_in: s.link()?,
            corruptor: Corruptor::for_channel(&s.scenario, "command"),
            delay: ComputeDelay::for_loop(&s.scenario, "fast"),
            frozen: FrozenSensorMonitor::default(),
            last_v: [0.0; MAX_DOF],
            command_out: s.writer()?,
            telemetry_out: s.writer()?,
            plan_age: LatencyHistogram::new(),
            step: LatencyHistogram::new(),
            cycles_without_state: 0,
            in_fallback: false,
            fallback_entries: 0,
            fallback_entry_times: Vec::with_capacity(ENTRIES_KEPT),
            metrics: LoopMetrics::new(timing.period_ns(), timing.deadline_ns()),
        })
    };
    let mut f = open().map_err(|e| (e, Box::new(ProcessStats::new(Role::Fast))))?;
    s.apply_realtime(&timing);
    let result = (|| {
        let epoch = s.wait_for_start()?;
        f.command_out.set_epoch(epoch);
        f.telemetry_out.set_epoch(epoch);
        match s.args.clock {
            ClockMode::Realtime => {
                let schedule = ReleaseSchedule {
                    epoch_ns: epoch,
                    phase_ns: timing.phase_ns(),
                    period_ns: timing.period_ns(),
                };
                let clock = Monotonic {
                    spin_ns: s.scenario.realtime.spin_us * 1000,
                };
                let mut lp = PeriodicLoop::new(clock, schedule, timing.deadline_ns());
                let (interval_ns, intervals) = s.interval_plan();
                lp.metrics.enable_intervals(interval_ns, intervals);
                let r = realtime_cycles(s, &mut f, &mut lp, epoch);
                f.metrics = lp.metrics;
                r
            }
            ClockMode::Lockstep => lockstep(s, &mut f, epoch),
        }
    })();
    let mut stats = f.stats();
    match result {
        Ok(()) => {
            stats.complete = true;
            Ok(stats)
        }
        Err(e) => Err((e, Box::new(stats))),
    }
}

fn realtime_cycles(
    s: &mut Session,
    f: &mut Fast,
    lp: &mut PeriodicLoop<Monotonic>,
    epoch: u64,
) -> Result<(), ProcessError> {
    let ticks = s.scenario.ticks();
    let mut last_state_seq = None;
    while lp.next_k() <= ticks {
        let release = lp.wait_release();
        if s.stop_requested() {
            return Err(ProcessError::Stopped { role: Role::Fast });
        }
        let start = lp.now_ns();
        let now_rel = start.saturating_sub(epoch);
        let now_sim = release.k * s.scenario.plant.timing.period_ns();
        if let Some(plan) = f.plan_in.drain_latest(now_sim)? {
            f.on_plan(&plan, now_rel);
        }
        match f.state_in.drain_latest(now_sim)? {
            Some(state) if Some(state.header.seq) != last_state_seq => {
                last_state_seq = Some(state.header.seq);
                lp.metrics
                    .record_input_age(now_rel.saturating_sub(state.header.publish_ns));
                f.control(s, &state)?;
            }
            // No new state since the last cycle: the plant is late or gone; never act twice
            // on the same measurement.
            _ => f.cycles_without_state += 1,
        }
        lp.finish(&release, start);
        if release.k.is_multiple_of(STATS_EVERY) {
            s.publish_loop_stats(&lp.metrics, f.rejects())?;
            f.report_rejects(s)?;
        }
    }
    f.report_rejects(s)
}

fn lockstep(s: &mut Session, f: &mut Fast, epoch: u64) -> Result<(), ProcessError> {
    let ticks = s.scenario.ticks();
    let ratio = s.scenario.slow_ratio();
    let period_ns = s.scenario.plant.timing.period_ns();
    let mut k = 0;
    while k <= ticks {
        s.pace(period_ns);
        let state = loop {
            match s.await_tick(&mut f.state_in, k, Role::Plant)? {
                Arrival::Fresh(st) => break Some(st),
                // Behind the plant (paused, or joining after a restart): catch up to it.
                Arrival::Later(st) => {
                    k = st.header.tick;
                    break f.state_in.admit(st);
                }
                Arrival::Earlier(_) => {}
                Arrival::Unusable | Arrival::Absent => break None,
            }
        };
        if k % ratio == 0 {
            loop {
                match s.await_tick(&mut f.plan_in, k, Role::Slow)? {
                    Arrival::Fresh(plan) | Arrival::Later(plan) => {
                        f.on_plan(&plan, monotonic_ns().saturating_sub(epoch));
                        break;
                    }
                    // A plan that comes late is still valid for the rest of its horizon.
                    Arrival::Earlier(plan) => {
                        if let Some(plan) = f.plan_in.admit(plan) {
                            f.on_plan(&plan, monotonic_ns().saturating_sub(epoch));
                        }
                    }
                    Arrival::Unusable | Arrival::Absent => break,
                }
            }
        }
        if let Some(plan) = f.plan_in.release_due(k * period_ns) {
            f.on_plan(&plan, monotonic_ns().saturating_sub(epoch));
        }
        let Some(state) = state else {
            f.hold(s, k)?;
            k += 1;
            continue;
        };
        let start = monotonic_ns();
        f.metrics.record_input_age(
            start
                .saturating_sub(epoch)
                .saturating_sub(state.header.publish_ns),
        );
        f.control(s, &state)?;
        let end = monotonic_ns();
        f.metrics.record(&CycleTimes {
            release_ns: start,
            wake_ns: start,
            start_ns: start,
            end_ns: end,
        });
        if k % STATS_EVERY == 0 {
            s.publish_loop_stats(&f.metrics, f.rejects())?;
        }
        k += 1;
    }
    f.report_rejects(s)
}
