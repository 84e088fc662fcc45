use super::{Arrival, LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::Writer;
use crate::config::ClockMode;
use crate::faults::corrupt::Corruptor;
use crate::faults::link::Link;
use crate::faults::local::ComputeDelay;
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::metrics::LatencyHistogram;
use crate::tasks::SlowTask;
use crate::time::{monotonic_ns, Monotonic};
use crate::wire::{plan_status, Header, JointState, Plan, Role};

const STATS_EVERY: u64 = 50;

struct Slow {
    task: SlowTask,
    solve: LatencyHistogram,
    state_in: Link<JointState>,
    plan_out: Writer<Plan>,
    corruptor: Corruptor,
    delay: ComputeDelay,
    /// Lockstep emulation of a late solve: the plan and the simulated time it comes out.
    in_flight: Option<(Plan, u64)>,
    /// Cycles that published no plan because the solve was still running (lockstep).
    busy_cycles: u64,
    /// Late plans not published because a fresh one came out in the same cycle (lockstep).
    superseded_plans: u64,
    cycles_without_state: u64,
    metrics: LoopMetrics,
}

impl Slow {
    /// Lockstep: no new plan for the cycle at tick `k`.
    fn hold(&mut self, s: &Session, k: u64) -> Result<(), ProcessError> {
        self.plan_out.publish(Plan {
            header: Header {
                tick: k,
                sample_time_ns: k * s.scenario.plant.timing.period_ns(),
                ..Default::default()
            },
            dof: s.dof() as u32,
            steps: 1,
            step_ns: s.scenario.slow.timing.period_ns(),
            status: plan_status::HOLD,
            ..Default::default()
        })?;
        Ok(())
    }

    fn stats(&self) -> ProcessStats {
        let mut st = ProcessStats::new(Role::Slow).with_loop(&self.metrics);
        st.add_rejects(self.state_in.reader.rejects());
        st.put("state_link", self.state_in.counters);
        st.put("plan_corrupted_sent", self.corruptor.corrupted);
        st.put("delayed_cycles", self.delay.delayed_cycles);
        st.put("busy_cycles", self.busy_cycles);
        st.put("superseded_plans", self.superseded_plans);
        st.put("plans_published", self.task.plans);
        if let Some(m) = self.task.mpc_counters() {
            let iterations_mean = m.iterations_total as f64 / m.solves.max(1) as f64;
            st.put(
                "mpc",
                serde_json::json!({
                    "solve_us": self.solve.summary_us(),
                    "iterations": {"mean": iterations_mean, "max": m.iterations_max},
                    "status": m.status,
                    "fallback_plans": m.fallback_plans,
                    "solves": m.solves,
                    "terminal_level": m.terminal_level,
                }),
            );
            st.histograms.push(("mpc_solve".into(), self.solve.clone()));
        }
        st.put("cycles_without_state", self.cycles_without_state);
        st
    }
}

pub(super) fn run(s: &mut Session) -> LoopResult {
    let timing = s.scenario.slow.timing;
    let open = || -> Result<Slow, ProcessError> {
        Ok(Slow {
            task: SlowTask::from_scenario(&s.scenario)?,
            state_in: s.link()?,
            plan_out: s.writer()?,
            corruptor: Corruptor::for_channel(&s.scenario, "plan"),
            delay: ComputeDelay::for_loop(&s.scenario, "slow"),
            in_flight: None,
            busy_cycles: 0,
            superseded_plans: 0,
            cycles_without_state: 0,
            solve: LatencyHistogram::new(),
            metrics: LoopMetrics::new(timing.period_ns(), timing.deadline_ns()),
        })
    };
    let mut w = open().map_err(|e| (e, Box::new(ProcessStats::new(Role::Slow))))?;
    s.apply_realtime(&timing);
    let result = (|| {
        let epoch = s.wait_for_start()?;
        w.plan_out.set_epoch(epoch);
        let last_cycle = s.scenario.ticks() / s.scenario.slow_ratio();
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
                let r = realtime_cycles(s, &mut w, &mut lp, epoch, last_cycle);
                w.metrics = lp.metrics;
                r
            }
            ClockMode::Lockstep => lockstep(s, &mut w, epoch, last_cycle),
        }
    })();
    let mut stats = w.stats();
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
    w: &mut Slow,
    lp: &mut PeriodicLoop<Monotonic>,
    epoch: u64,
    last_cycle: u64,
) -> Result<(), ProcessError> {
    let mut last_seq = None;
    while lp.next_k() <= last_cycle {
        let release = lp.wait_release();
        if s.stop_requested() {
            return Err(ProcessError::Stopped { role: Role::Slow });
        }
        let start = lp.now_ns();
        let now_sim = release.k * s.scenario.slow.timing.period_ns();
        match w.state_in.drain_latest(now_sim)? {
            Some(state) if Some(state.header.seq) != last_seq => {
                last_seq = Some(state.header.seq);
                lp.metrics.record_input_age(
                    start
                        .saturating_sub(epoch)
                        .saturating_sub(state.header.publish_ns),
                );
                let t0 = monotonic_ns();
                let mut plan = w.task.step(&state);
                let solve_ns = monotonic_ns() - t0;
                w.solve.record(solve_ns);
                let extra = w.delay.extra_ns(state.header.sample_time_ns);
                w.delay.burn(extra);
                plan.solve_ns = solve_ns + extra;
                w.corruptor.publish(&mut w.plan_out, plan)?;
            }
            // Stale state: no new plan (the fast loop keeps the last one while it is valid).
            _ => w.cycles_without_state += 1,
        }
        lp.finish(&release, start);
        if release.k.is_multiple_of(STATS_EVERY) {
            s.publish_loop_stats(&lp.metrics, w.state_in.reader.rejects().total())?;
            s.report_rejects(&mut w.state_in.reader, Some(Role::Plant))?;
        }
    }
    s.report_rejects(&mut w.state_in.reader, Some(Role::Plant))
}

fn lockstep(
    s: &mut Session,
    w: &mut Slow,
    epoch: u64,
    last_cycle: u64,
) -> Result<(), ProcessError> {
    let ratio = s.scenario.slow_ratio();
    let period_ns = s.scenario.slow.timing.period_ns();
    let tick_ns = s.scenario.plant.timing.period_ns();
    let mut j = 0;
    while j <= last_cycle {
        s.pace(period_ns);
        let k = j * ratio;
        let state = match s.await_tick(&mut w.state_in, k, Role::Plant)? {
            Arrival::Fresh(st) => Some(st),
            // Behind the plant (paused, or joining): resume at the next cycle boundary.
            Arrival::Later(st) if st.header.tick % ratio == 0 => {
                j = st.header.tick / ratio;
                w.state_in.admit(st)
            }
            Arrival::Later(st) => {
                j = st.header.tick.div_ceil(ratio);
                continue;
            }
            Arrival::Earlier(_) => continue,
            Arrival::Unusable | Arrival::Absent => None,
        };
        let k = j * ratio;
        let now_sim = k * tick_ns;
        // A solve still running (delay fault): nothing new this cycle, a missed release.
        // Exactly one plan message per cycle: the fast loop's mailbox holds one, so a second
        // one in the same step could overwrite the first before it is read.
        let mut late = None;
        if let Some((plan, out_at)) = w.in_flight {
            if out_at > now_sim {
                w.busy_cycles += 1;
                w.metrics.deadline_misses += 1;
                w.hold(s, k)?;
                j += 1;
                continue;
            }
            w.in_flight = None;
            // Stamped with the cycle it comes out in (the lockstep step it answers); its
            // sample time stays the state it was planned from, so the fast loop follows the
            // part of it that is still ahead.
            let mut p = plan;
            p.header.tick = k;
            late = Some(p);
        }
        let Some(state) = state else {
            w.cycles_without_state += 1;
            match late {
                Some(p) => w.corruptor.publish(&mut w.plan_out, p).map(|_| ())?,
                None => w.hold(s, k)?,
            }
            j += 1;
            continue;
        };
        // The next solve starts in the same cycle, as a periodic loop's next release after an
        // overrun.
        let start = monotonic_ns();
        w.metrics.record_input_age(
            start
                .saturating_sub(epoch)
                .saturating_sub(state.header.publish_ns),
        );
        let mut plan = w.task.step(&state);
        let solve_ns = monotonic_ns() - start;
        w.solve.record(solve_ns);
        let extra = w.delay.extra_ns(state.header.sample_time_ns);
        plan.solve_ns = solve_ns + extra;
        if extra > 0 {
            w.delay.delayed_cycles += 1;
            w.in_flight = Some((plan, now_sim + extra));
            match late {
                Some(p) => w.corruptor.publish(&mut w.plan_out, p).map(|_| ())?,
                None => w.hold(s, k)?,
            }
        } else {
            // A fresh plan supersedes a late one coming out in the same cycle.
            w.superseded_plans += late.is_some() as u64;
            w.corruptor.publish(&mut w.plan_out, plan)?;
        }
        let end = monotonic_ns();
        w.metrics.record(&CycleTimes {
            release_ns: start,
            wake_ns: start,
            start_ns: start,
            end_ns: end + extra,
        });
        if j % STATS_EVERY == 0 {
            s.publish_loop_stats(&w.metrics, w.state_in.reader.rejects().total())?;
        }
        j += 1;
    }
    s.report_rejects(&mut w.state_in.reader, Some(Role::Plant))
}
