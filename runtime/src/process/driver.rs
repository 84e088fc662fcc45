//! The one process driver: it opens a role's wiring, applies the real-time requests, waits at
//! the start barrier, runs the realtime cycle or the lockstep tick, publishes the loop's running
//! statistics, and writes what the process leaves for the report. A role supplies only its
//! [`Shell`]: its channels, its task, and what one cycle does with them.

use super::lockstep::Lockstep;
use super::outputs::{self, Histograms};
use super::{ProcessError, Session};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::loops::{CycleTimes, LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::stats::ProcessStats;
use crate::time::Monotonic;
use crate::wire::Role;
use serde::Serialize;
use std::collections::BTreeMap;

/// One cycle's context: the session, the loop's accounting, and where in the run it is.
pub struct Cycle<'a> {
    /// The process's session.
    pub s: &'a mut Session,
    /// The loop's accounting (input age is the shell's to record).
    pub metrics: &'a mut LoopMetrics,
    /// Cycle index (release k of this loop).
    pub j: u64,
    /// Plant tick of the cycle: `j` × ticks per cycle.
    pub k: u64,
    /// The run epoch, absolute CLOCK_MONOTONIC ns.
    pub epoch: u64,
}

impl Cycle<'_> {
    /// Simulated time of the cycle, ns.
    pub fn sim_ns(&self) -> u64 {
        self.k * self.s.scenario.plant.timing.period_ns()
    }

    /// Now, ns since the run epoch.
    pub fn now_rel(&self) -> u64 {
        crate::time::monotonic_ns().saturating_sub(self.epoch)
    }
}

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

/// A role's wiring: its channels and task, and one cycle of each clock.
pub trait Shell: Sized {
    /// The role.
    const ROLE: Role;
    /// The loop runs on the wall clock in both clocks until the launcher says stop (the logger).
    const UNTIL_STOP: bool = false;
    /// The real-time requests are applied before [`Shell::open`]: threads the wiring starts
    /// (the bridge's Zenoh runtime) then inherit the loop's policy and core.
    const REALTIME_BEFORE_OPEN: bool = false;
    /// What the role leaves in `stats/<role>.json` beside the common envelope.
    type Results: Serialize;

    /// Open the role's channels and build its task.
    fn open(s: &Session) -> Result<Self, ProcessError>;
    /// The loop's timing section.
    fn timing(s: &Scenario) -> LoopTiming;
    /// The loop's timing under `clock` (a wall-clock role of a lockstep run may run faster).
    fn timing_under(s: &Scenario, _clock: ClockMode) -> LoopTiming {
        Self::timing(s)
    }
    /// In realtime, the poll period (ns) of a loop that its input's arrival releases instead of
    /// its clock (`None`: the clock releases it). Such a loop needs no shared epoch: the slow
    /// loop on another host than the plant's.
    fn arrival_poll_ns(_s: &Scenario) -> Option<u64> {
        None
    }
    /// Released by arrival: look for new input; `Some(k)` when the input of a new cycle (plant
    /// tick `k`) is in, held for the next [`Shell::realtime_cycle`]. `now_sim_ns` is the
    /// simulated time on this host's clock (a delay fault's line releases by it).
    fn arrival(&mut self, _now_sim_ns: u64) -> Result<Option<u64>, ProcessError> {
        Ok(None)
    }
    /// Plant ticks per cycle (1 but for the slow loop).
    fn ticks_per_cycle(_s: &Scenario) -> u64 {
        1
    }
    /// The run epoch is known (publish times count from it; the logger opens its recording).
    fn start(&mut self, epoch_ns: u64) -> Result<(), ProcessError>;
    /// One realtime cycle (inputs read by polling at the loop's phase).
    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError>;
    /// After the last realtime cycle (or the stop, for the logger).
    fn realtime_end(&mut self, _cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        Ok(())
    }
    /// One lockstep cycle at `cx.j` (paced by the driver).
    fn lockstep_cycle(
        &mut self,
        cx: &mut Cycle<'_>,
        ls: &mut Lockstep,
    ) -> Result<Step, ProcessError>;
    /// Input messages rejected so far.
    fn rejects_total(&self) -> u64;
    /// Report the rejects since the last call (fault events, log lines).
    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError>;
    /// The role's results, its rejects by kind, and its own histograms.
    fn finish(&self, h: &mut Histograms) -> (Self::Results, BTreeMap<String, u64>);
    /// The process's own files, just before they are written (the logger attaches them).
    fn before_write(&mut self, _s: &Session, _files: &[(String, Vec<u8>)]) {}
    /// Called about every millisecond while the process waits at the start barrier (the
    /// bridge carries the barrier's messages between hosts); `false` holds back its READY.
    fn waiting(&mut self, _s: &mut Session) -> Result<bool, ProcessError> {
        Ok(true)
    }
}

/// Run `S` in the session to the end of the run (or its stop), then write its statistics.
pub fn run<S: Shell>(s: &mut Session) -> Result<(), ProcessError> {
    let timing = S::timing_under(&s.scenario, s.args.clock);
    if S::REALTIME_BEFORE_OPEN {
        s.apply_realtime(&timing);
    }
    let mut shell = S::open(s)?;
    if !S::REALTIME_BEFORE_OPEN {
        s.apply_realtime(&timing);
    }
    // The loop and its histograms are built before the start barrier: allocated (and, under
    // mlockall, faulted in) at the epoch they would hold up the first cycles.
    let wall_clock = S::UNTIL_STOP || s.args.clock == ClockMode::Realtime;
    let schedule = ReleaseSchedule {
        epoch_ns: 0,
        phase_ns: timing.phase_ns(),
        period_ns: timing.period_ns(),
    };
    let spin_ns = match S::UNTIL_STOP {
        true => 0,
        false => s.scenario.realtime.spin_us * 1000,
    };
    let mut lp = PeriodicLoop::new(Monotonic { spin_ns }, schedule, timing.deadline_ns());
    if wall_clock {
        let (interval_ns, intervals) = s.interval_plan();
        lp.metrics.reserve_intervals(interval_ns, intervals);
    }
    let result = cycles(s, &mut shell, &timing, &mut lp);
    // The statistics and files that follow take milliseconds: at the loop's priority they
    // would hold up the last cycles of a loop that shares the core.
    crate::rt::leave_realtime();
    let metrics = &lp.metrics;
    let normal_end = match &result {
        Ok(()) => true,
        Err(ProcessError::Stopped { .. }) => S::UNTIL_STOP,
        Err(_) => false,
    };
    let mut h = Histograms::default();
    h.add_loop(S::ROLE, metrics);
    let (results, rejects) = shell.finish(&mut h);
    let mut stats = ProcessStats::new(S::ROLE, results);
    stats.complete = normal_end;
    stats.error = (!normal_end).then(|| match &result {
        Err(e) => e.to_string(),
        Ok(()) => String::new(),
    });
    if let Some(g) = s.grants() {
        stats.policy = g.policy().to_string();
        stats.core = g.core;
        stats.grants = Some(g.clone());
    }
    stats.loop_summary = Some(metrics.summary());
    stats.max_rss_kb = peak_rss_kb();
    stats.cpu_s = cpu_seconds();
    stats.rejects = rejects;
    let _ = s.beat(crate::wire::process_state::STOPPING);
    let files = outputs::files(&stats, &h);
    shell.before_write(s, &files);
    let written = outputs::write_files(S::ROLE, &s.args.out, &files);
    match result {
        Err(ProcessError::Stopped { .. }) => written,
        Err(e) => Err(e),
        Ok(()) => written,
    }
}

/// This process's peak resident set, kB (`VmHWM` in /proc/self/status), where Linux says.
/// User and system CPU time of this process so far, s.
fn cpu_seconds() -> Option<f64> {
    // SAFETY: a zeroed rusage is valid output storage; RUSAGE_SELF is this process.
    let mut u: libc::rusage = unsafe { std::mem::zeroed() };
    if unsafe { libc::getrusage(libc::RUSAGE_SELF, &mut u) } != 0 {
        return None;
    }
    let s = |t: libc::timeval| t.tv_sec as f64 + t.tv_usec as f64 * 1e-6;
    Some(s(u.ru_utime) + s(u.ru_stime))
}

fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}

fn cycles<S: Shell>(
    s: &mut Session,
    shell: &mut S,
    timing: &LoopTiming,
    lp: &mut PeriodicLoop<Monotonic>,
) -> Result<(), ProcessError> {
    let epoch = s.wait_for_start_while(|s| shell.waiting(s))?;
    shell.start(epoch)?;
    let per_cycle = S::ticks_per_cycle(&s.scenario);
    let last = s.scenario.ticks() / per_cycle;
    let stats_every = (1_000_000 / timing.period_us).max(1);
    let wall_clock = S::UNTIL_STOP || s.args.clock == ClockMode::Realtime;
    if wall_clock {
        lp.start_at(epoch, crate::time::wall_clock_of(epoch));
    }
    if let (true, false, Some(poll_ns)) =
        (wall_clock, S::UNTIL_STOP, S::arrival_poll_ns(&s.scenario))
    {
        let pace = Arrivals {
            epoch,
            poll_ns,
            per_cycle,
            last,
            stats_every,
        };
        return arrivals(s, shell, &mut lp.metrics, &pace);
    }
    if wall_clock {
        return realtime(s, shell, lp, epoch, per_cycle, last, stats_every);
    }
    let metrics = &mut lp.metrics;
    let mut ls = Lockstep::new(
        s.scenario.lockstep.timeout_ms,
        s.scenario.plant.timing.period_ns(),
    );
    let mut j = 0;
    while j <= last {
        ls.pace(timing.period_ns());
        s.sim_tick = j * per_cycle;
        let mut cx = Cycle {
            s,
            metrics,
            j,
            k: j * per_cycle,
            epoch,
        };
        match shell.lockstep_cycle(&mut cx, &mut ls)? {
            Step::Retry { cycle } => j = cycle,
            Step::Ran { cycle, compute } => {
                s.sim_tick = cycle * per_cycle;
                if let Some((start, end)) = compute {
                    // Simulated time has no wake-up: the cycle starts when its inputs are in.
                    metrics.record(&CycleTimes {
                        release_ns: start,
                        wake_ns: start,
                        start_ns: start,
                        end_ns: end,
                    });
                    if cycle.is_multiple_of(stats_every) {
                        s.publish_loop_stats(metrics, shell.rejects_total())?;
                    }
                }
                j = cycle + 1;
            }
        }
    }
    shell.report_rejects(s)
}

fn realtime<S: Shell>(
    s: &mut Session,
    shell: &mut S,
    lp: &mut PeriodicLoop<Monotonic>,
    epoch: u64,
    per_cycle: u64,
    last: u64,
    stats_every: u64,
) -> Result<(), ProcessError> {
    loop {
        if !S::UNTIL_STOP && lp.next_k() > last {
            break;
        }
        let release = lp.wait_release();
        let stop = s.stop_requested();
        if stop && !S::UNTIL_STOP {
            return Err(ProcessError::Stopped { role: S::ROLE });
        }
        let start = lp.now_ns();
        if !S::UNTIL_STOP {
            s.sim_tick = release.k * per_cycle;
        }
        let mut cx = Cycle {
            s,
            metrics: &mut lp.metrics,
            j: release.k,
            k: release.k * per_cycle,
            epoch,
        };
        shell.realtime_cycle(&mut cx)?;
        lp.finish(&release, start);
        if release.k.is_multiple_of(stats_every) {
            s.publish_loop_stats(&lp.metrics, shell.rejects_total())?;
            shell.report_rejects(s)?;
        }
        if stop {
            break;
        }
    }
    let k = lp.next_k().min(last + 1).saturating_sub(1) * per_cycle;
    let mut cx = Cycle {
        s,
        metrics: &mut lp.metrics,
        j: k / per_cycle,
        k,
        epoch,
    };
    shell.realtime_end(&mut cx)?;
    shell.report_rejects(s)
}

/// How a loop released by arrival runs.
struct Arrivals {
    epoch: u64,
    poll_ns: u64,
    per_cycle: u64,
    last: u64,
    stats_every: u64,
}

/// Realtime cycles released by the input's arrival: poll every `poll_ns`, run a cycle as soon
/// as the input of a new one is in, end after the last cycle's or at the stop (the run's end
/// given by the other side). A cycle's release is the poll that found its input: its
/// response time counts from there.
fn arrivals<S: Shell>(
    s: &mut Session,
    shell: &mut S,
    metrics: &mut LoopMetrics,
    p: &Arrivals,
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
            crate::time::sleep_until(found + p.poll_ns, 0);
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
