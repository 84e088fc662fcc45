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

/// What the logger's heartbeats said: how far it recorded, and how many drains it beat since
/// the plant's last state was recorded.
#[derive(Debug, Default, Clone, Copy, PartialEq)]
struct Progress {
    /// Newest state tick the logger said it recorded.
    recorded: u64,
    /// Its process id, once heard.
    pid: Option<u32>,
    /// The plant's last tick, once it is published: the recording must reach it.
    last_tick: Option<u64>,
    /// Heartbeats (one per drain) heard since one said the last tick was recorded; counted
    /// beat by beat, so a later drain's beat read in the same look counts too.
    beats_after_last: Option<u64>,
}

impl Progress {
    /// One heartbeat of the logger `pid`, stamped with the newest state tick it recorded.
    fn hear(&mut self, pid: u32, tick: u64) {
        if self.pid != Some(pid) {
            // a restarted logger starts over from what it recorded first
            self.recorded = tick;
            self.pid = Some(pid);
        }
        self.recorded = self.recorded.max(tick);
        if let Some(n) = &mut self.beats_after_last {
            *n += 1;
        } else if self.last_tick.is_some_and(|k| self.recorded >= k) {
            self.beats_after_last = Some(0);
        }
    }

    /// The plant published its last state, tick `k`.
    fn last_published(&mut self, k: u64) {
        self.last_tick = Some(k);
        if self.recorded >= k {
            self.beats_after_last.get_or_insert(0);
        }
    }

    /// Whether a drain that began after the one that recorded the last tick has beaten.
    fn drained_past_last(&self) -> bool {
        self.beats_after_last.is_some_and(|n| n >= 1)
    }
}

/// The plant's view of the logger's progress.
pub struct RecorderPace {
    heartbeats: Reader<Heartbeat>,
    progress: Progress,
    /// When it last said anything (CLOCK_MONOTONIC ns).
    heard_ns: u64,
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
            progress: Progress::default(),
            heard_ns: monotonic_ns(),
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
                self.progress.hear(h.pid, h.header.tick);
                self.heard_ns = monotonic_ns();
            }
        }
        Ok(())
    }

    /// Whether the logger can still catch up: its process exists and it spoke within the
    /// timeout.
    fn present(&self) -> bool {
        let alive = self.progress.pid.is_none_or(|pid| {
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
        if k <= self.progress.recorded + MAX_LEAD {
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
        self.progress.last_published(k);
        self.listen()?;
        if ls.is_absent(Role::Logger) || !self.present() {
            return Ok(());
        }
        if self.progress.recorded < k {
            self.wait_for(s, ls, k, k)?;
        }
        // Counted by beats, not by the time of the last one: the drain after the one that
        // recorded tick k may have beaten already, and the logger beats after an empty drain
        // only once, so waiting for a beat after it would wait for the next heartbeat of its
        // session (most of a second).
        let t0 = monotonic_ns();
        while !self.progress.drained_past_last() && self.present() && !ls.is_absent(Role::Logger) {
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
        while self.progress.recorded < needed {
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

#[cfg(test)]
mod tests {
    use super::Progress;

    #[test]
    fn the_drain_after_the_one_that_recorded_the_last_tick_counts_when_read_in_the_same_look() {
        let mut p = Progress::default();
        p.hear(7, 4990);
        p.last_published(5000);
        assert!(!p.drained_past_last());
        // both beats (the drain that recorded 5000, then the empty one) read at once
        p.hear(7, 5000);
        p.hear(7, 5000);
        assert!(p.drained_past_last());
    }

    #[test]
    fn a_drain_that_recorded_the_last_tick_before_it_was_known_is_the_first_of_the_count() {
        let mut p = Progress::default();
        p.hear(7, 5000);
        p.last_published(5000);
        assert!(!p.drained_past_last(), "no drain after it yet");
        p.hear(7, 5000);
        assert!(p.drained_past_last());
    }

    #[test]
    fn beats_short_of_the_last_tick_do_not_count() {
        let mut p = Progress::default();
        p.last_published(5000);
        for t in [4000, 4500, 4999] {
            p.hear(7, t);
        }
        assert!(!p.drained_past_last());
        p.hear(7, 5000);
        assert!(!p.drained_past_last());
        p.hear(7, 5000);
        assert!(p.drained_past_last());
    }

    #[test]
    fn a_restarted_logger_starts_over_from_its_first_word() {
        let mut p = Progress::default();
        p.hear(7, 3000);
        p.hear(9, 1200);
        assert_eq!(p.recorded, 1200);
        assert_eq!(p.pid, Some(9));
    }
}
