//! What every process shell has, and the part of a process's life that does not depend on its
//! kind: open the role's wiring, apply the real-time requests, build the loop and its
//! histograms before the start barrier, and on exit write the typed statistics and histograms
//! the report reads. The loop itself is the kind's: [`super::control_loop`] for the plant, fast
//! and slow loops (periodic, lockstep-capable), [`super::wall_clock`] for the logger, the live
//! view and the bridge (the wall clock in both clocks, until the launcher says stop).

use super::outputs::{self, Histograms};
use super::{ProcessError, Session};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::loops::{LoopMetrics, PeriodicLoop, ReleaseSchedule};
use crate::recording::TimeBase;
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

    /// Record the age, at `now_rel` (ns since the epoch), of an input published at
    /// `publish_ns`.
    pub fn record_input_age(&mut self, now_rel: u64, publish_ns: u64) {
        self.metrics
            .record_input_age(now_rel.saturating_sub(publish_ns));
    }
}

/// The recording's time base of a run under `clock` whose epoch is `epoch` (CLOCK_MONOTONIC
/// ns): realtime log times start at the epoch on the wall clock, so viewers show when the run
/// happened; lockstep log times are simulated time.
pub fn time_base(clock: ClockMode, epoch: u64) -> TimeBase {
    let wall_epoch_ns = crate::time::wall_clock_of(epoch);
    match clock {
        ClockMode::Lockstep => TimeBase::Simulated { wall_epoch_ns },
        ClockMode::Realtime => TimeBase::WallClock { wall_epoch_ns },
    }
}

/// A role's wiring, whatever its kind: its channels and task, its start, its results.
pub trait Shell: Sized {
    /// The role.
    const ROLE: Role;
    /// What the role leaves in `stats/<role>.json` beside the common envelope.
    type Results: Serialize;

    /// Open the role's channels and build its task.
    fn open(s: &Session) -> Result<Self, ProcessError>;
    /// The loop's timing section.
    fn timing(s: &Scenario) -> LoopTiming;
    /// The run epoch is known (publish times count from it; the logger opens its recording).
    fn start(&mut self, epoch_ns: u64) -> Result<(), ProcessError>;
    /// The role's results, its rejects by kind, and its own histograms.
    fn finish(&self, h: &mut Histograms) -> (Self::Results, BTreeMap<String, u64>);
}

/// What a shell does with the files it leaves, just before they are written.
pub(super) type BeforeWrite<S> = fn(&mut S, &Session, &[(String, Vec<u8>)]);

/// How a kind's driver runs a shell: where its timing comes from, when its real-time
/// requests apply, the loop's spin, and what it does with the files it leaves.
pub(super) struct Lifecycle<S> {
    /// The loop's timing (a wall-clock role of a lockstep run may run faster).
    pub timing: LoopTiming,
    /// The real-time requests before [`Shell::open`] (threads the wiring starts inherit them).
    pub realtime_before_open: bool,
    /// The loop's spin before each release, ns.
    pub spin_ns: u64,
    /// The loop reads the wall clock (reserve its interval statistics).
    pub wall_clock: bool,
    /// A stop on request is the loop's normal end.
    pub stop_is_end: bool,
    /// The process's own files, just before they are written.
    pub before_write: BeforeWrite<S>,
}

/// Open `S`, run `cycles` on it, write its statistics: the part every kind shares.
pub(super) fn run<S: Shell>(
    s: &mut Session,
    life: Lifecycle<S>,
    cycles: impl FnOnce(&mut Session, &mut S, &mut PeriodicLoop<Monotonic>) -> Result<(), ProcessError>,
) -> Result<(), ProcessError> {
    let timing = life.timing;
    if life.realtime_before_open {
        s.apply_realtime(&timing);
    }
    let mut shell = S::open(s)?;
    if !life.realtime_before_open {
        s.apply_realtime(&timing);
    }
    // The loop and its histograms are built before the start barrier: allocated (and, under
    // mlockall, faulted in) at the epoch they would hold up the first cycles.
    let schedule = ReleaseSchedule {
        epoch_ns: 0,
        phase_ns: timing.phase_ns(),
        period_ns: timing.period_ns(),
    };
    let mut lp = PeriodicLoop::new(
        Monotonic {
            spin_ns: life.spin_ns,
        },
        schedule,
        timing.deadline_ns(),
    );
    if life.wall_clock {
        let (interval_ns, intervals) = s.interval_plan();
        lp.metrics.reserve_intervals(interval_ns, intervals);
    }
    let result = cycles(s, &mut shell, &mut lp);
    // The statistics and files that follow take milliseconds: at the loop's priority they
    // would hold up the last cycles of a loop that shares the core.
    crate::rt::leave_realtime();
    let normal_end = match &result {
        Ok(()) => true,
        Err(ProcessError::Stopped { .. }) => life.stop_is_end,
        Err(_) => false,
    };
    let files = statistics(s, &shell, &lp.metrics, normal_end, &result);
    (life.before_write)(&mut shell, s, &files);
    let written = outputs::write_files(S::ROLE, &s.args.out, &files);
    match result {
        Err(ProcessError::Stopped { .. }) => written,
        Err(e) => Err(e),
        Ok(()) => written,
    }
}

/// The process's statistics and histograms, as the files it leaves in the run directory.
fn statistics<S: Shell>(
    s: &mut Session,
    shell: &S,
    metrics: &LoopMetrics,
    normal_end: bool,
    result: &Result<(), ProcessError>,
) -> Vec<(String, Vec<u8>)> {
    let mut h = Histograms::default();
    h.add_loop(S::ROLE, metrics);
    let (results, rejects) = shell.finish(&mut h);
    let mut stats = ProcessStats::new(S::ROLE, results);
    stats.complete = normal_end;
    stats.error = (!normal_end).then(|| match result {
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
    outputs::files(&stats, &h)
}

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

/// This process's peak resident set, kB (`VmHWM` in /proc/self/status), where Linux says.
fn peak_rss_kb() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    line.split_whitespace().nth(1)?.parse().ok()
}
