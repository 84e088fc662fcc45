//! Lockstep back-pressure from the logger: the plant, which sets the pace of a lockstep run,
//! never gets further ahead of the recording than the logger's queues hold.
//!
//! In lockstep nothing but the logger's own speed bounds how fast the loops run, and the
//! logger reads every sample through queues of [`crate::channels::Topic::LOG_DEPTH`] (2048
//! states). A plant that outruns it by more overwrites samples the recording never gets. So the
//! logger announces, with a heartbeat stamped with the newest state tick it has recorded, how
//! far it is; every [`CHECK_EVERY`] ticks the plant reads those heartbeats and, when it is more
//! than [`MAX_LEAD`] ticks ahead, waits for the logger. A logger whose process is gone
//! (killed), or that has not been heard for `lockstep.timeout_ms` of wall time (paused, hung),
//! is absent, as any lockstep peer: a fault event says so, the plant does not wait for it and
//! paces itself at real time while it is absent (so a restart rejoins at the rate it would in
//! real time), and the recording's hole is the fault's, reported as such. A restarted logger is
//! waited for again from its first word.

use super::lockstep::Lockstep;
use super::{ProcessError, Session};
use crate::channels::{Reader, ReaderDepth};
use crate::time::monotonic_ns;
use crate::wire::{Heartbeat, Role};

/// Ticks between two looks at the logger's progress.
pub const CHECK_EVERY: u64 = 64;
/// How far the plant may run ahead of the recording, ticks: half the state queue, so the
/// logger's queues never fill (plans, 1 per 20 ticks, have 64 places: 1280 ticks, more than
/// this lead and one check interval).
pub const MAX_LEAD: u64 = 1024;

/// The plant's view of the logger's progress.
pub struct RecorderPace {
    heartbeats: Reader<Heartbeat>,
    /// Newest state tick the logger said it recorded.
    recorded: u64,
    /// When it last said anything (CLOCK_MONOTONIC ns).
    heard_ns: u64,
    /// Its process id, once heard.
    pid: Option<u32>,
    /// Wall time without a word after which it is absent (`lockstep.timeout_ms`).
    timeout_ns: u64,
    /// Checks that had to wait.
    pub waits: u64,
    /// Wall time the plant waited for the logger, ns.
    pub waited_ns: u64,
}

impl RecorderPace {
    /// Read the logger's heartbeats from now on.
    pub fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(RecorderPace {
            heartbeats: s.reader(ReaderDepth::Log)?,
            recorded: 0,
            heard_ns: monotonic_ns(),
            pid: None,
            timeout_ns: s.scenario.lockstep.timeout_ms * 1_000_000,
            waits: 0,
            waited_ns: 0,
        })
    }

    /// The run starts: the logger is expected from now on.
    pub fn start(&mut self) {
        self.heard_ns = monotonic_ns();
    }

    fn listen(&mut self) -> Result<(), ProcessError> {
        while let Some(h) = self.heartbeats.next_valid()? {
            if h.header.source == Role::Logger.code() {
                if self.pid != Some(h.pid) {
                    // a restarted logger starts over from what it recorded first
                    self.recorded = h.header.tick;
                    self.pid = Some(h.pid);
                }
                self.recorded = self.recorded.max(h.header.tick);
                self.heard_ns = monotonic_ns();
            }
        }
        Ok(())
    }

    /// Whether the logger can still catch up: its process exists and it spoke within the
    /// timeout.
    fn present(&self) -> bool {
        let alive = self.pid.is_none_or(|pid| {
            // SAFETY: signal 0 only checks that the process exists.
            unsafe { libc::kill(pid as libc::pid_t, 0) == 0 }
        });
        alive && monotonic_ns() - self.heard_ns < self.timeout_ns
    }

    /// Before the plant computes tick `k`: every [`CHECK_EVERY`] ticks, wait while it is more
    /// than [`MAX_LEAD`] ticks ahead of a present logger; mark it absent in `ls` when it is gone
    /// and present again when it speaks.
    pub fn hold(&mut self, s: &mut Session, ls: &mut Lockstep, k: u64) -> Result<(), ProcessError> {
        if !k.is_multiple_of(CHECK_EVERY) {
            return Ok(());
        }
        let heard = self.heard_ns;
        self.listen()?;
        if ls.is_absent(Role::Logger) {
            if self.heard_ns == heard {
                return Ok(());
            }
            ls.set_absent(s, Role::Logger, false, k)?;
        }
        // Gone now, not only once the plant is far ahead: from here on the run goes at real
        // time, so a restart rejoins where it would in a realtime run.
        if !self.present() {
            return ls.set_absent(s, Role::Logger, true, k);
        }
        if k <= self.recorded + MAX_LEAD {
            return Ok(());
        }
        self.wait_for(s, ls, k, k - MAX_LEAD)
    }

    /// After the plant published its last state, tick `k`: wait until a present logger has
    /// recorded it, and then for one more of its drains, which begins after the other loops'
    /// last messages of that tick. The processes' channels close when they exit, and what the
    /// logger had not read by then would be lost unnoticed (a short run ends before the plant
    /// is ever far ahead of it).
    pub fn drain_to(
        &mut self,
        s: &mut Session,
        ls: &mut Lockstep,
        k: u64,
    ) -> Result<(), ProcessError> {
        self.listen()?;
        if ls.is_absent(Role::Logger) || !self.present() {
            return Ok(());
        }
        if self.recorded < k {
            self.wait_for(s, ls, k, k)?;
        }
        let seen = self.heard_ns;
        let t0 = monotonic_ns();
        while self.heard_ns == seen && self.present() && !ls.is_absent(Role::Logger) {
            std::thread::sleep(std::time::Duration::from_micros(20));
            self.listen()?;
        }
        self.waited_ns += monotonic_ns() - t0;
        Ok(())
    }

    /// Wait while the logger has recorded less than `needed`, unless it goes absent.
    fn wait_for(
        &mut self,
        s: &mut Session,
        ls: &mut Lockstep,
        k: u64,
        needed: u64,
    ) -> Result<(), ProcessError> {
        let t0 = monotonic_ns();
        self.waits += 1;
        while self.recorded < needed {
            if !self.present() {
                ls.set_absent(s, Role::Logger, true, k)?;
                break;
            }
            std::thread::sleep(std::time::Duration::from_micros(20));
            self.listen()?;
        }
        self.waited_ns += monotonic_ns() - t0;
        Ok(())
    }
}
