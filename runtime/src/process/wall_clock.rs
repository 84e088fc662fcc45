//! The wall-clock shells' loop (logger, live view, bridge): off the control path, on the wall
//! clock in both clocks, a cycle at each release until the launcher says stop, then one last
//! cycle ([`WallClockShell::end`]) for what came in since.

use super::driver::{self, Cycle, Lifecycle, Shell};
use super::{ProcessError, Session};
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::loops::PeriodicLoop;
use crate::time::Monotonic;

/// A wall-clock loop: one cycle, the last one, and what it needs around the start barrier.
pub trait WallClockShell: Shell {
    /// The real-time requests are applied before [`Shell::open`]: threads the wiring starts
    /// (the bridge's Zenoh runtime) then inherit the loop's policy and core.
    const REALTIME_BEFORE_OPEN: bool = false;
    /// The loop's timing under `clock` (in lockstep a wall-clock role may run faster).
    fn timing_under(s: &Scenario, _clock: ClockMode) -> LoopTiming {
        Self::timing(s)
    }
    /// Called about every millisecond while the process waits at the start barrier (the
    /// bridge carries the barrier's messages between hosts); `false` holds back its READY.
    fn waiting(&mut self, _s: &mut Session) -> Result<bool, ProcessError> {
        Ok(true)
    }
    /// One cycle.
    fn cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError>;
    /// After the stop: the last cycle.
    fn end(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError>;
    /// Messages it rejected so far (published with the loop's statistics).
    fn rejects_total(&self) -> u64 {
        0
    }
    /// The process's own files, just before they are written (the logger attaches them).
    fn before_write(&mut self, _s: &Session, _files: &[(String, Vec<u8>)]) {}
}

/// Run the wall-clock shell `S` until the launcher says stop, then write its statistics.
pub fn run<S: WallClockShell>(s: &mut Session) -> Result<(), ProcessError> {
    let timing = S::timing_under(&s.scenario, s.args.clock);
    let life = Lifecycle {
        timing,
        realtime_before_open: S::REALTIME_BEFORE_OPEN,
        spin_ns: 0,
        wall_clock: true,
        stop_is_end: true,
        before_write: S::before_write,
    };
    driver::run(s, life, |s, shell: &mut S, lp| {
        cycles(s, shell, &timing, lp)
    })
}

fn cycles<S: WallClockShell>(
    s: &mut Session,
    shell: &mut S,
    timing: &LoopTiming,
    lp: &mut PeriodicLoop<Monotonic>,
) -> Result<(), ProcessError> {
    let epoch = s.wait_for_start_while(|s| shell.waiting(s))?;
    shell.start(epoch)?;
    let stats_every = (1_000_000 / timing.period_us).max(1);
    lp.start_at(epoch, crate::time::wall_clock_of(epoch));
    loop {
        let release = lp.wait_release();
        let stop = s.stop_requested();
        let start = lp.now_ns();
        let mut cx = Cycle {
            s,
            metrics: &mut lp.metrics,
            j: release.k,
            k: release.k,
            epoch,
        };
        shell.cycle(&mut cx)?;
        lp.finish(&release, start);
        if release.k.is_multiple_of(stats_every) {
            s.publish_loop_stats(&lp.metrics, shell.rejects_total())?;
        }
        if stop {
            break;
        }
    }
    let j = lp.next_k().saturating_sub(1);
    let mut cx = Cycle {
        s,
        metrics: &mut lp.metrics,
        j,
        k: j,
        epoch,
    };
    shell.end(&mut cx)
}
