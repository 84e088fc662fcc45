use super::{Arrival, LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::Writer;
use crate::config::ClockMode;
use crate::faults::corrupt::Corruptor;
use crate::faults::link::Link;
use crate::faults::local::{PlantStep, PlantSteps, SensorFaults};
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::metrics::LatencyHistogram;
use crate::tasks::PlantTask;
use crate::time::{monotonic_ns, Monotonic};
use crate::wire::{command_flags, fault_kind, JointCommand, JointState, Role};

/// Publish times of the last states, by seq, to measure sense-to-actuate latency.
const SENT_RING: usize = 64;
/// Loop statistics are published this often, in cycles.
const STATS_EVERY: u64 = 1000;

struct Plant {
    task: PlantTask,
    state_out: Writer<JointState>,
    command_in: Link<JointCommand>,
    corruptor: Corruptor,
    sensor: SensorFaults,
    steps: PlantSteps,
    held: Option<JointCommand>,
    sent: [(u64, u64); SENT_RING],
    sense_to_actuate: LatencyHistogram,
    commands_applied: u64,
    /// Simulated times (s) the watchdog engaged, the first [`ENTRIES_KEPT`].
    watchdog_entries: Vec<f64>,
    metrics: LoopMetrics,
}

/// Engagement times kept for the report (preallocated; later ones are counted only).
const ENTRIES_KEPT: usize = 64;

impl Plant {
    /// Adopt a command unless it is a lockstep HOLD, was computed on a sensor the fast loop
    /// judges frozen (the held command ages and the watchdog's safe torque takes over), or is
    /// older than the one held.
    fn on_command(&mut self, cmd: JointCommand) {
        if cmd.flags & (command_flags::HOLD | command_flags::SENSOR_FROZEN) != 0
            || self.held.is_some_and(|h| h.header.tick > cmd.header.tick)
        {
            return;
        }
        let (seq, published) = self.sent[(cmd.state_seq % SENT_RING as u64) as usize];
        if seq == cmd.state_seq {
            self.sense_to_actuate
                .record(cmd.header.publish_ns.saturating_sub(published));
        }
        self.held = Some(cmd);
        self.commands_applied += 1;
    }

    /// Fire the plan's payload and disturbance steps due now.
    fn apply_steps(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        let t_ns = self.task.tick() * s.scenario.plant.timing.period_ns();
        while let Some((index, step)) = self.steps.due(t_ns) {
            match &step {
                PlantStep::Payload(kg) => self.task.set_payload(*kg),
                PlantStep::Disturbance {
                    amplitude,
                    frequency_hz,
                    from_ns,
                    to_ns,
                } => self.task.set_fault_disturbance(
                    amplitude,
                    *frequency_hz,
                    *from_ns as f64 * 1e-9,
                    if *to_ns == u64::MAX {
                        f64::INFINITY
                    } else {
                        *to_ns as f64 * 1e-9
                    },
                ),
            }
            tracing::warn!("fault plan: {step:?} at {:.3} s", t_ns as f64 * 1e-9);
            s.fault(fault_kind::INJECTED, index as u32, None, t_ns as f64 * 1e-9)?;
        }
        Ok(())
    }

    /// Integrate `periods` periods and note a watchdog engagement.
    fn advance(&mut self, periods: u64, period_ns: u64) -> Result<(), ProcessError> {
        let was = self.task.watchdog_active();
        self.task.advance(self.held.as_ref(), periods)?;
        if self.task.watchdog_active() && !was && self.watchdog_entries.len() < ENTRIES_KEPT {
            self.watchdog_entries
                .push(self.task.tick() as f64 * period_ns as f64 * 1e-9);
        }
        Ok(())
    }

    fn publish_state(&mut self) -> Result<(), ProcessError> {
        let mut state = self.task.state();
        self.sensor.apply(&mut state);
        let sent = self.corruptor.publish(&mut self.state_out, state)?;
        self.sent[(sent.seq % SENT_RING as u64) as usize] = (sent.seq, sent.publish_ns);
        Ok(())
    }

    fn stats(&self) -> ProcessStats {
        let mut st = ProcessStats::new(Role::Plant).with_loop(&self.metrics);
        st.add_rejects(self.command_in.reader.rejects());
        st.put("command_link", self.command_in.counters);
        st.put("state_corrupted_sent", self.corruptor.corrupted);
        st.put("sensor_frozen_samples", self.sensor.frozen_samples);
        st.put("sensor_noisy_samples", self.sensor.noisy_samples);
        st.put("ticks", self.task.tick());
        st.put("final_q", self.task.q());
        st.put("final_qd", self.task.qd());
        st.put(
            "trajectory_hash",
            format!("{:016x}", self.task.trajectory_hash()),
        );
        st.put("counters", self.task.counters);
        st.put("energy", self.task.energy_report());
        st.put("watchdog_active_at_end", self.task.watchdog_active());
        st.put("commands_applied", self.commands_applied);
        st.put("watchdog_entries_s", &self.watchdog_entries);
        st.put("sense_to_actuate_us", self.sense_to_actuate.summary_us());
        st.histograms
            .push(("sense_to_actuate".into(), self.sense_to_actuate.clone()));
        st
    }
}

pub(super) fn run(s: &mut Session) -> LoopResult {
    let timing = s.scenario.plant.timing;
    let open = || -> Result<Plant, ProcessError> {
        Ok(Plant {
            task: PlantTask::from_scenario(&s.scenario)?,
            state_out: s.writer()?,
            command_in: s.link()?,
            corruptor: Corruptor::for_channel(&s.scenario, "state"),
            sensor: SensorFaults::from_scenario(&s.scenario),
            steps: PlantSteps::from_scenario(&s.scenario),
            held: None,
            sent: [(u64::MAX, 0); SENT_RING],
            sense_to_actuate: LatencyHistogram::new(),
            commands_applied: 0,
            watchdog_entries: Vec::with_capacity(ENTRIES_KEPT),
            metrics: LoopMetrics::new(timing.period_ns(), timing.deadline_ns()),
        })
    };
    let mut p = open().map_err(|e| (e, Box::new(ProcessStats::new(Role::Plant))))?;
    s.apply_realtime(&timing);
    let result = match s.args.clock {
        ClockMode::Realtime => realtime(s, &mut p),
        ClockMode::Lockstep => lockstep(s, &mut p),
    };
    let mut stats = p.stats();
    match result {
        Ok(()) => {
            stats.complete = true;
            Ok(stats)
        }
        Err(e) => Err((e, Box::new(stats))),
    }
}

fn realtime(s: &mut Session, p: &mut Plant) -> Result<(), ProcessError> {
    let timing = s.scenario.plant.timing;
    let epoch = s.wait_for_start()?;
    p.state_out.set_epoch(epoch);
    let ticks = s.scenario.ticks();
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
    let result = realtime_cycles(s, p, &mut lp, epoch, ticks);
    p.metrics = lp.metrics;
    result
}

fn realtime_cycles(
    s: &mut Session,
    p: &mut Plant,
    lp: &mut PeriodicLoop<Monotonic>,
    epoch: u64,
    ticks: u64,
) -> Result<(), ProcessError> {
    while lp.next_k() <= ticks {
        let release = lp.wait_release();
        if s.stop_requested() {
            return Err(ProcessError::Stopped { role: Role::Plant });
        }
        let start = lp.now_ns();
        let now_sim = release.k * s.scenario.plant.timing.period_ns();
        if let Some(cmd) = p.command_in.drain_latest(now_sim)? {
            p.on_command(cmd);
        }
        // After an overrun the plant integrates every period that passed: physics does not skip.
        let behind = release.k.min(ticks) - p.task.tick();
        if behind > 0 {
            p.apply_steps(s)?;
            p.advance(behind, s.scenario.plant.timing.period_ns())?;
        }
        p.publish_state()?;
        if let Some(c) = &p.held {
            let now_rel = monotonic_ns().saturating_sub(epoch);
            lp.metrics
                .record_input_age(now_rel.saturating_sub(c.header.publish_ns));
        }
        lp.finish(&release, start);
        if release.k.is_multiple_of(STATS_EVERY) {
            s.publish_loop_stats(&lp.metrics, p.command_in.reader.rejects().total())?;
            s.report_rejects(&mut p.command_in.reader, Some(Role::Fast))?;
        }
    }
    // An overrun at the very end may skip the last releases: physics still reaches the end of
    // the run, and the final state is published.
    if p.task.tick() < ticks {
        let behind = ticks - p.task.tick();
        p.advance(behind, s.scenario.plant.timing.period_ns())?;
        p.publish_state()?;
    }
    s.report_rejects(&mut p.command_in.reader, Some(Role::Fast))?;
    Ok(())
}

fn lockstep(s: &mut Session, p: &mut Plant) -> Result<(), ProcessError> {
    let epoch = s.wait_for_start()?;
    p.state_out.set_epoch(epoch);
    let ticks = s.scenario.ticks();
    let period_ns = s.scenario.plant.timing.period_ns();
    for k in 0..=ticks {
        s.pace(period_ns);
        if k > 0 {
            // The fast loop's answer for tick k − 1; without one the held command ages and the
            // watchdog takes over once it is too old.
            loop {
                match s.await_tick(&mut p.command_in, k - 1, Role::Fast)? {
                    Arrival::Fresh(cmd) => {
                        let now_rel = monotonic_ns().saturating_sub(epoch);
                        p.metrics
                            .record_input_age(now_rel.saturating_sub(cmd.header.publish_ns));
                        p.on_command(cmd);
                        break;
                    }
                    Arrival::Earlier(cmd) => p.on_command(cmd),
                    Arrival::Later(_) | Arrival::Unusable | Arrival::Absent => break,
                }
            }
            if let Some(late) = p.command_in.release_due(k * period_ns) {
                p.on_command(late);
            }
        }
        let start = monotonic_ns();
        if k > 0 {
            p.apply_steps(s)?;
            p.advance(1, period_ns)?;
        }
        p.publish_state()?;
        let end = monotonic_ns();
        p.metrics.record(&CycleTimes {
            release_ns: start,
            wake_ns: start,
            start_ns: start,
            end_ns: end,
        });
        if k % STATS_EVERY == 0 {
            s.publish_loop_stats(&p.metrics, p.command_in.reader.rejects().total())?;
        }
    }
    s.report_rejects(&mut p.command_in.reader, Some(Role::Fast))?;
    Ok(())
}
