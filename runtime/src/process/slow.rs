use super::{LoopResult, ProcessError, ProcessStats, Session};
use crate::channels::{Reader, ReaderDepth, Writer};
use crate::config::ClockMode;
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::metrics::LatencyHistogram;
use crate::tasks::SlowTask;
use crate::time::{monotonic_ns, Monotonic};
use crate::wire::{JointState, Plan, Role};

const STATS_EVERY: u64 = 50;

struct Slow {
    task: SlowTask,
    solve: LatencyHistogram,
    state_in: Reader<JointState>,
    plan_out: Writer<Plan>,
    cycles_without_state: u64,
    metrics: LoopMetrics,
}

impl Slow {
    fn stats(&self) -> ProcessStats {
        let mut st = ProcessStats::new(Role::Slow).with_loop(&self.metrics);
        st.add_rejects(self.state_in.rejects());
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
            state_in: s.reader(ReaderDepth::Control)?,
            plan_out: s.writer()?,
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
        match w.state_in.drain_latest()? {
            Some(state) if Some(state.header.seq) != last_seq => {
                last_seq = Some(state.header.seq);
                lp.metrics.record_input_age(
                    start
                        .saturating_sub(epoch)
                        .saturating_sub(state.header.publish_ns),
                );
                let t0 = monotonic_ns();
                let plan = w.task.step(&state);
                w.solve.record(monotonic_ns() - t0);
                w.plan_out.publish(plan)?;
            }
            // Stale state: no new plan (the fast loop keeps the last one while it is valid).
            _ => w.cycles_without_state += 1,
        }
        lp.finish(&release, start);
        if release.k.is_multiple_of(STATS_EVERY) {
            s.publish_loop_stats(&lp.metrics, w.state_in.rejects().total())?;
            s.report_rejects(&mut w.state_in, Some(Role::Plant))?;
        }
    }
    s.report_rejects(&mut w.state_in, Some(Role::Plant))
}

fn lockstep(
    s: &mut Session,
    w: &mut Slow,
    epoch: u64,
    last_cycle: u64,
) -> Result<(), ProcessError> {
    let ratio = s.scenario.slow_ratio();
    for j in 0..=last_cycle {
        let state = s.wait_tick(&mut w.state_in, j * ratio, Role::Plant)?;
        let start = monotonic_ns();
        w.metrics.record_input_age(
            start
                .saturating_sub(epoch)
                .saturating_sub(state.header.publish_ns),
        );
        let plan = w.task.step(&state);
        w.solve.record(monotonic_ns() - start);
        w.plan_out.publish(plan)?;
        let end = monotonic_ns();
        w.metrics.record(&CycleTimes {
            release_ns: start,
            wake_ns: start,
            start_ns: start,
            end_ns: end,
        });
        if j % STATS_EVERY == 0 {
            s.publish_loop_stats(&w.metrics, w.state_in.rejects().total())?;
        }
    }
    s.report_rejects(&mut w.state_in, Some(Role::Plant))
}
