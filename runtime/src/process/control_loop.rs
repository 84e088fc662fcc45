//! The control shells' loop (plant, fast, slow): periodic on its release schedule in
//! `realtime` (or released by its input's arrival, the slow loop across hosts), one tick of the
//! plant at a time in `lockstep`; it ends after the run's last cycle. Its inputs can be
//! rejected, and the rejects are counted, published with the loop's statistics and logged.

use super::driver::{self, Cycle, Lifecycle, Shell};
use super::lockstep::Lockstep;
use super::{ProcessError, Session};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop};
use crate::time::Monotonic;
use crate::wire::JointState;

/// How a lockstep cycle went.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Step {
    /// Cycle `cycle` ran (a process that was behind ran a later one than asked); it computed
    /// from `start` to `end` (CLOCK_MONOTONIC ns) if it had something to compute on.
    Ran {
        /// The cycle that ran.
        cycle: u64,
        /// Compute start and end.
        compute: Option<(u64, u64)>,
    },
    /// Start over at cycle `cycle` (this process was behind and the peer is between cycles).
    Retry {
        /// The cycle to run next.
        cycle: u64,
    },
}

/// How a lockstep cycle went, or why it failed.
pub type Stepped = Result<Step, ProcessError>;

/// A loop acts once on each measurement: a state it has acted on already, or none, counts as
/// a cycle without a state (the plant is late or gone).
#[derive(Debug, Default)]
pub struct FreshStates {
    last_seq: Option<u64>,
    /// Cycles that had no new state.
    pub missed: u64,
}

impl FreshStates {
    /// `state` if it is new (by its sequence number), else none and the cycle counted.
    pub fn take<S: core::ops::Deref<Target = JointState>>(
        &mut self,
        state: Option<S>,
    ) -> Option<S> {
        match state {
            Some(st) if Some(st.header.seq) != self.last_seq => {
                self.last_seq = Some(st.header.seq);
                Some(st)
            }
            _ => {
                self.missed += 1;
                None
            }
        }
    }
}

/// A control loop: one cycle of each clock, and its input rejects.
pub trait ControlShell: Shell {
    /// Plant ticks per cycle (1 but for the slow loop).
    fn ticks_per_cycle(_s: &Scenario) -> u64 {
        1
    }
    /// In realtime, the poll period (ns) of a loop that its input's arrival releases instead of
    /// its clock (`None`: the clock releases it). Such a loop needs no shared epoch: the slow
    /// loop on another host than the plant's.
    fn arrival_poll_ns(_s: &Scenario) -> Option<u64> {
        None
    }
    /// Released by arrival: look for new input; `Some(k)` when the input of a new cycle (plant
    /// tick `k`) is in, held for the next [`ControlShell::realtime_cycle`]. `now_sim_ns` is the
    /// simulated time on this host's clock (a delay fault's line releases by it).
    fn arrival(&mut self, _now_sim_ns: u64) -> Result<Option<u64>, ProcessError> {
        Ok(None)
    }
    /// One realtime cycle (inputs read by polling at the loop's phase).
    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError>;
    /// After the last realtime cycle.
    fn realtime_end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        Ok(())
    }
    /// One lockstep cycle at `cx.j` (paced by the driver).
    fn lockstep_cycle(&mut self, cx: &mut Cycle<'_>, ls: &mut Lockstep) -> Stepped;
    /// Input messages rejected so far.
    fn rejects_total(&self) -> u64;
    /// Report the rejects since the last call (fault events, log lines).
    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError>;
}

/// Run the control shell `S` in the session to the end of the run (or its stop), then write
/// its statistics.
pub fn run<S: ControlShell>(s: &mut Session) -> Result<(), ProcessError> {
    let timing = S::timing(&s.scenario);
    let life = Lifecycle {
        timing,
        realtime_before_open: false,
        spin_ns: s.scenario.realtime.spin_us * 1000,
        wall_clock: s.args.clock == ClockMode::Realtime,
        stop_is_end: false,
        before_write: |_, _, _| {},
    };
    driver::run(s, life, |s, shell: &mut S, lp| {
        cycles(s, shell, &timing, lp)
    })
}

/// Where the loop stands: the epoch, ticks per cycle, the last cycle, how often it publishes
/// its statistics.
struct Pace {
    epoch: u64,
    per_cycle: u64,
    last: u64,
    stats_every: u64,
}

fn cycles<S: ControlShell>(
    s: &mut Session,
    shell: &mut S,
    timing: &LoopTiming,
    lp: &mut PeriodicLoop<Monotonic>,
) -> Result<(), ProcessError> {
    let epoch = s.wait_for_start()?;
    shell.start(epoch)?;
    let per_cycle = S::ticks_per_cycle(&s.scenario);
    let pace = Pace {
        epoch,
        per_cycle,
        last: s.scenario.ticks() / per_cycle,
        stats_every: (1_000_000 / timing.period_us).max(1),
    };
    if s.args.clock == ClockMode::Lockstep {
        return lockstep(s, shell, timing, &mut lp.metrics, &pace);
    }
    lp.start_at(epoch, crate::time::wall_clock_of(epoch));
    match S::arrival_poll_ns(&s.scenario) {
        Some(poll_ns) => arrivals(s, shell, &mut lp.metrics, &pace, poll_ns),
        None => realtime(s, shell, lp, &pace),
    }
}

/// Lockstep: cycle by cycle, each waiting for the inputs stamped with its tick.
fn lockstep<S: ControlShell>(
    s: &mut Session,
    shell: &mut S,
    timing: &LoopTiming,
    metrics: &mut LoopMetrics,
    p: &Pace,
) -> Result<(), ProcessError> {
    let mut ls = Lockstep::new(
        s.scenario.lockstep.timeout_ms,
        s.scenario.plant.timing.period_ns(),
    );
    let mut j = 0;
    while j <= p.last {
        ls.pace(timing.period_ns());
        s.sim_tick = j * p.per_cycle;
        let mut cx = Cycle {
            s,
            metrics,
            j,
            k: j * p.per_cycle,
            epoch: p.epoch,
        };
        match shell.lockstep_cycle(&mut cx, &mut ls)? {
            Step::Retry { cycle } => j = cycle,
            Step::Ran { cycle, compute } => {
                s.sim_tick = cycle * p.per_cycle;
                if let Some((start, end)) = compute {
                    // Simulated time has no wake-up: the cycle starts when its inputs are in.
                    metrics.record(&CycleTimes {
                        release_ns: start,
                        wake_ns: start,
                        start_ns: start,
                        end_ns: end,
                    });
                    if cycle.is_multiple_of(p.stats_every) {
                        s.publish_loop_stats(metrics, shell.rejects_total())?;
                    }
                }
                j = cycle + 1;
            }
        }
    }
    shell.report_rejects(s)
}

/// Realtime: a cycle at each release of the loop's schedule, to the last or the stop.
fn realtime<S: ControlShell>(
    s: &mut Session,
    shell: &mut S,
    lp: &mut PeriodicLoop<Monotonic>,
    p: &Pace,
) -> Result<(), ProcessError> {
    while lp.next_k() <= p.last {
        let release = lp.wait_release();
        if s.stop_requested() {
            return Err(ProcessError::Stopped { role: S::ROLE });
        }
        let start = lp.now_ns();
        s.sim_tick = release.k * p.per_cycle;
        let mut cx = Cycle {
            s,
            metrics: &mut lp.metrics,
            j: release.k,
            k: release.k * p.per_cycle,
            epoch: p.epoch,
        };
        shell.realtime_cycle(&mut cx)?;
        lp.finish(&release, start);
        if release.k.is_multiple_of(p.stats_every) {
            s.publish_loop_stats(&lp.metrics, shell.rejects_total())?;
            shell.report_rejects(s)?;
        }
    }
    let k = lp.next_k().min(p.last + 1).saturating_sub(1) * p.per_cycle;
    let mut cx = Cycle {
        s,
        metrics: &mut lp.metrics,
        j: k / p.per_cycle,
        k,
        epoch: p.epoch,
    };
    shell.realtime_end(&mut cx)?;
    shell.report_rejects(s)
}

/// Realtime cycles released by the input's arrival: poll every `poll_ns`, run a cycle as soon
/// as the input of a new one is in, end after the last cycle's or at the stop (the run's end
/// given by the other side). A cycle's release is the poll that found its input: its
/// response time counts from there.
fn arrivals<S: ControlShell>(
    s: &mut Session,
    shell: &mut S,
    metrics: &mut LoopMetrics,
    p: &Pace,
    poll_ns: u64,
) -> Result<(), ProcessError> {
    let mut ran = 0u64;
    let mut j = 0;
    loop {
        // The other side's stop ends the run here too: a state lost at the very end leaves
        // no cycle waiting for it.
        if s.stop_requested() {
            break;
        }
        let found = crate::time::monotonic_ns();
        let Some(k) = shell.arrival(found.saturating_sub(p.epoch))? else {
            crate::time::sleep_until(found + poll_ns, 0);
            continue;
        };
        j = k / p.per_cycle;
        s.sim_tick = k;
        let mut cx = Cycle {
            s,
            metrics,
            j,
            k,
            epoch: p.epoch,
        };
        shell.realtime_cycle(&mut cx)?;
        metrics.record(&CycleTimes {
            release_ns: found,
            wake_ns: found,
            start_ns: found,
            end_ns: crate::time::monotonic_ns(),
        });
        ran += 1;
        if ran.is_multiple_of(p.stats_every) {
            s.publish_loop_stats(metrics, shell.rejects_total())?;
            shell.report_rejects(s)?;
        }
        if j >= p.last {
            break;
        }
    }
    let mut cx = Cycle {
        s,
        metrics,
        j,
        k: j * p.per_cycle,
        epoch: p.epoch,
    };
    shell.realtime_end(&mut cx)?;
    shell.report_rejects(s)
}
