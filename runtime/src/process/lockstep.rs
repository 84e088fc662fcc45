//! The lockstep rules: how a process waits for the input stamped with its tick, when a peer is
//! absent, how it paces itself while one is, and what each arrival class means for a clock
//! input (the state that defines a tick) and for a side input (a command or a plan).

use super::{ProcessError, Session};
use crate::channels::Topic;
use crate::faults::link::{Delivered, Link};
use crate::time::monotonic_ns;
use crate::wire::{fault_kind, Role};
use core::cmp::Ordering;

/// What a lockstep wait for the peer's message of one tick found.
#[derive(Debug)]
pub enum Answer<T: Topic> {
    /// A message of the peer stamped `tick`, ordered against the tick awaited (`Less`: an
    /// earlier one, a peer catching up; `Greater`: a later one, this process is behind).
    /// `message` is `None` when the link's faults dropped or held it back, or when validation
    /// rejected the message of the awaited tick.
    Message {
        /// Against the awaited tick.
        order: Ordering,
        /// Its tick.
        tick: u64,
        /// The message, through the link's faults.
        message: Option<Delivered<T>>,
    },
    /// Nothing came within the wait: the peer is absent (dead, paused, or still joining).
    Absent,
}

/// A clock input (the state a fast or slow cycle computes on) at the awaited tick.
#[derive(Debug)]
pub enum ClockInput<T: Topic> {
    /// The cycle runs at the awaited tick, on this state if one is usable.
    At(Option<Delivered<T>>),
    /// This process is behind: the peer is already at `tick`; resynchronise to it (with the
    /// state of that tick if it is usable).
    Behind {
        /// The peer's tick.
        tick: u64,
        /// Its state, through the link's faults.
        message: Option<Delivered<T>>,
    },
}

/// Pacing and peer absence of one lockstep process.
#[derive(Debug)]
pub struct Lockstep {
    timeout_ns: u64,
    tick_ns: u64,
    /// Peers (bit per role code) whose input stopped arriving.
    absent: u32,
    pace_deadline_ns: u64,
    /// The clock input's pace: the last arrival of this wait (tick, publication ns since the
    /// epoch) and the wall time per tick between publications (a running mean), so a wait
    /// for a tick many ticks ahead can sleep through most of them.
    last_arrival: Option<(u64, u64)>,
    wall_ns_per_tick: f64,
}

/// A wait for a state many ticks ahead wakes this long before its expected arrival, at the
/// least, and spins from there: a timer's wake-up on a VM is tens of µs late, and a burst of
/// faster ticks brings the state early. Not longer: the slow loop's spin takes the core the
/// logger needs, and with a 150 µs margin the state waited longer for the slow loop, not
/// shorter (its mean age 45–107 µs against 5–42 µs with 40–80 µs, and the lockstep factor
/// 1.16× lower: `docs/performance.md`).
const NAP_MARGIN_NS: u64 = 50_000;

/// The margin's share of the time still to go, at the least (the pace is a running mean, and
/// a wait paced at 1 ms a tick, a peer absent, is that much less certain).
const NAP_MARGIN_SHARE: f64 = 0.05;

/// A nap shorter than this costs more in its wake-up than it saves.
const MIN_NAP_NS: u64 = 20_000;

/// The longest sleep of a wait between two polls.
const MAX_NAP_NS: u64 = 5_000_000;

impl Lockstep {
    /// Rules with the scenario's `lockstep.timeout_ms`; `tick_ns` is the plant period (fault
    /// events carry the simulated time of the tick).
    pub fn new(timeout_ms: u64, tick_ns: u64) -> Self {
        Lockstep {
            timeout_ns: timeout_ms * 1_000_000,
            tick_ns,
            absent: 0,
            pace_deadline_ns: 0,
            last_arrival: None,
            wall_ns_per_tick: 0.0,
        }
    }

    /// Pacing: while a peer is absent, every cycle takes `period_ns` of wall time, so that an
    /// outage, a restart and a rejoin happen at the rates they would in real time. Called once
    /// at the start of every lockstep cycle; free when every peer is present.
    pub fn pace(&mut self, period_ns: u64) {
        if self.absent == 0 {
            self.pace_deadline_ns = 0;
            return;
        }
        let now = monotonic_ns();
        if self.pace_deadline_ns == 0 || self.pace_deadline_ns + period_ns < now {
            self.pace_deadline_ns = now;
        } else {
            crate::time::sleep_until(self.pace_deadline_ns, 0);
        }
        self.pace_deadline_ns += period_ns;
    }

    /// True while `peer`'s input is absent.
    pub fn is_absent(&self, peer: Role) -> bool {
        self.absent & (1 << peer.code()) != 0
    }

    /// Mark `peer` absent or present again at `tick`: a fault event and a log line on each
    /// change; while any peer is absent the cycles are paced at real time ([`Lockstep::pace`]).
    pub(super) fn set_absent(
        &mut self,
        s: &mut Session,
        peer: Role,
        absent: bool,
        tick: u64,
    ) -> Result<(), ProcessError> {
        if self.is_absent(peer) == absent {
            return Ok(());
        }
        self.absent ^= 1 << peer.code();
        let t = tick as f64 * self.tick_ns as f64 * 1e-9;
        if absent {
            tracing::warn!(role = %s.role, %peer, "no input from {peer} for tick {tick}: going on without it (lockstep paced at real time while it is absent)");
        } else {
            tracing::info!(role = %s.role, %peer, "input from {peer} again at tick {tick}");
        }
        s.fault(fault_kind::PEER_ABSENT, absent as u32, Some(peer), t)
    }

    /// Wait for `peer`'s message stamped `tick` on `link`. A present peer is waited for up to
    /// `lockstep.timeout_ms` (wall clock); after that it is absent, and an absent peer is waited
    /// for until the end of this cycle's paced slot only. Every message is taken through the
    /// link's faults, whatever its tick; rejected ones are counted and reported.
    pub fn answer<T: Topic>(
        &mut self,
        s: &mut Session,
        link: &mut Link<T>,
        tick: u64,
        peer: Role,
    ) -> Result<Answer<T>, ProcessError> {
        let mut backoff = Backoff::new(s.shares_core_with(peer));
        self.answer_with(s, link, tick, peer, &mut backoff)
    }

    /// [`Lockstep::answer`] with the caller's backoff: a wait that goes on past earlier
    /// messages (a state every tick, for a loop that computes on every 20th) keeps its place
    /// in the backoff instead of spinning afresh after each one.
    fn answer_with<T: Topic>(
        &mut self,
        s: &mut Session,
        link: &mut Link<T>,
        tick: u64,
        peer: Role,
        backoff: &mut Backoff,
    ) -> Result<Answer<T>, ProcessError> {
        let t0 = monotonic_ns();
        let deadline = if self.is_absent(peer) {
            self.pace_deadline_ns.max(t0)
        } else {
            t0 + self.timeout_ns
        };
        loop {
            if let Some(arrival) = link.next_arrival()? {
                self.set_absent(s, peer, false, tick)?;
                return Ok(Answer::Message {
                    order: arrival.tick.cmp(&tick),
                    tick: arrival.tick,
                    message: arrival.message,
                });
            }
            if link.last_rejected_tick() == Some(tick) {
                s.report_rejects(T::NAME, link.take_new_rejects(), Some(peer))?;
                self.set_absent(s, peer, false, tick)?;
                return Ok(Answer::Message {
                    order: Ordering::Equal,
                    tick,
                    message: None,
                });
            }
            if backoff.polls.is_multiple_of(256) && s.stop_requested() {
                return Err(ProcessError::Stopped { role: s.role });
            }
            if monotonic_ns() > deadline {
                self.set_absent(s, peer, true, tick)?;
                return Ok(Answer::Absent);
            }
            backoff.snooze();
        }
    }

    /// The clock input of a cycle at `tick`: earlier states are stale and skipped; a later one
    /// means this process is behind (it was paused, or it is joining) and resynchronises.
    pub fn clock_input<T: Topic>(
        &mut self,
        s: &mut Session,
        link: &mut Link<T>,
        tick: u64,
        peer: Role,
    ) -> Result<ClockInput<T>, ProcessError> {
        let mut backoff = Backoff::new(s.shares_core_with(peer));
        // The pace is learnt within one wait only: the ticks before it include the cycle in
        // which the others waited for this process, and a pace learnt across that stall
        // would make every later sleep longer (and the stall with it).
        self.last_arrival = None;
        loop {
            let answer = self.answer_with(s, link, tick, peer, &mut backoff)?;
            if let Answer::Message {
                tick: arrived,
                message: Some(m),
                ..
            } = &answer
            {
                self.learn_pace(*arrived, m.header().publish_ns);
            }
            match answer {
                Answer::Message {
                    order: Ordering::Less,
                    tick: earlier,
                    message,
                } => {
                    let published = message.map_or(0, |m| m.header().publish_ns);
                    self.nap_towards(s.epoch_ns, earlier, published, tick, &mut backoff);
                }
                Answer::Message {
                    order: Ordering::Equal,
                    message,
                    ..
                } => return Ok(ClockInput::At(message)),
                Answer::Message {
                    order: Ordering::Greater,
                    tick,
                    message,
                } => return Ok(ClockInput::Behind { tick, message }),
                Answer::Absent => return Ok(ClockInput::At(None)),
            }
        }
    }

    /// Learn the wall time per tick from the publication times of the clock inputs of one
    /// wait (`published_ns` since the run epoch; 0 for a message withheld by the link).
    /// Publication times, not arrival times: after a sleep the arrival is the wake-up, and a
    /// pace learnt from wake-ups would grow with every sleep.
    fn learn_pace(&mut self, arrived: u64, published_ns: u64) {
        if published_ns == 0 {
            return;
        }
        if let Some((t0, p0)) = self.last_arrival {
            if arrived > t0 && published_ns > p0 {
                let per_tick = (published_ns - p0) as f64 / (arrived - t0) as f64;
                self.wall_ns_per_tick = if self.wall_ns_per_tick == 0.0 {
                    per_tick
                } else {
                    // one stalled tick moves the pace by at most a factor of 2
                    let sample = per_tick.min(2.0 * self.wall_ns_per_tick);
                    0.8 * self.wall_ns_per_tick + 0.2 * sample
                };
            }
        }
        self.last_arrival = Some((arrived, published_ns));
    }

    /// A state of tick `earlier`, published at `published_ns`, arrived while this process
    /// waits for `tick` (a slow loop computes on every 20th): sleep until a margin before the
    /// state of `tick` is expected (at the pace learnt), then spin for it, instead of polling
    /// through every tick between. Waking by the state itself, in short sleeps, would notice
    /// it a timer's wake-up late (tens of µs on a VM), and the fast loop waits for the plan.
    fn nap_towards(
        &mut self,
        epoch_ns: u64,
        earlier: u64,
        published_ns: u64,
        tick: u64,
        backoff: &mut Backoff,
    ) {
        let ahead = tick.saturating_sub(earlier);
        // While a peer is absent the cycles are paced; keep the wait short then.
        if published_ns == 0 || self.absent != 0 || ahead < 2 || self.wall_ns_per_tick == 0.0 {
            return;
        }
        let (nap, margin) = nap_and_margin(ahead as f64 * self.wall_ns_per_tick);
        // short enough to notice a stop request or an absence soon
        let nap = nap.min(self.timeout_ns / 4);
        let wake = epoch_ns + published_ns + nap;
        if wake >= monotonic_ns() + MIN_NAP_NS {
            crate::time::sleep_until(wake, 0);
            backoff.respin(margin);
        }
    }

    /// A side input at `tick`: every message that gets through is offered to `take` with its
    /// order against the tick (the task's acceptance decides); earlier ones keep the wait going (a peer catching up), the one of
    /// the tick or a later one ends it, as do a withheld one of the tick and an absent peer.
    pub fn side_input<T: Topic>(
        &mut self,
        s: &mut Session,
        link: &mut Link<T>,
        tick: u64,
        peer: Role,
        mut take: impl FnMut(Ordering, &T),
    ) -> Result<(), ProcessError> {
        let mut backoff = Backoff::new(s.shares_core_with(peer));
        loop {
            match self.answer_with(s, link, tick, peer, &mut backoff)? {
                Answer::Message { order, message, .. } => {
                    if let Some(m) = message {
                        take(order, &m);
                    }
                    if order != Ordering::Less {
                        return Ok(());
                    }
                }
                Answer::Absent => return Ok(()),
            }
        }
    }
}

/// A nap towards a state expected `to_go_ns` after the one just read, and the margin it
/// leaves before that arrival: the larger of [`NAP_MARGIN_NS`] and [`NAP_MARGIN_SHARE`] of the
/// time to go; at most [`MAX_NAP_NS`].
fn nap_and_margin(to_go_ns: f64) -> (u64, u64) {
    let margin = (NAP_MARGIN_SHARE * to_go_ns).max(NAP_MARGIN_NS as f64);
    let nap = ((to_go_ns - margin).max(0.0) as u64).min(MAX_NAP_NS);
    (nap, margin as u64)
}

/// How long a wait for a peer on another core spins before it sleeps in short steps: the
/// peer is usually microseconds away (a plan is the slow loop's 10–20 µs after its state),
/// and a sleep wakes tens of µs late on a VM. The fast loop waiting for a plan holds up
/// nothing by spinning: the plant on its core waits for the fast loop.
const SPIN_NS: u64 = 300_000;

/// A wait that has lasted this long (a dead or paused peer) sleeps longer between polls.
const LONG_WAIT_NS: u64 = 20_000_000;

/// Polling backoff for lockstep waits.
/// - The peer shares this core: yield it at once (spinning holds off the very process waited
///   for); a yield hands over in a few µs (`scripts/bench --only ipc_one_way_same_core`).
/// - The peer runs on another core: spin for [`SPIN_NS`] (and again after a nap, through its
///   margin), then sleep in short steps. Not yield: a yielding process stays runnable, and
///   the process it shares its core with (the logger, compressing) then keeps the core for a
///   whole time slice of milliseconds; a sleeper that wakes takes the core back at once.
/// - After a long wait (a dead or paused peer), sleep longer so it costs no CPU.
#[derive(Debug)]
struct Backoff {
    polls: u64,
    same_core: bool,
    started_ns: u64,
    spin_until_ns: u64,
}

impl Backoff {
    fn new(same_core: bool) -> Self {
        let now = monotonic_ns();
        Backoff {
            polls: 0,
            same_core,
            started_ns: now,
            spin_until_ns: now + SPIN_NS,
        }
    }

    /// Spin again, for `extra_ns` more than usual: a nap ended a margin before the arrival.
    fn respin(&mut self, extra_ns: u64) {
        self.spin_until_ns = monotonic_ns() + SPIN_NS + extra_ns;
    }

    fn snooze(&mut self) {
        self.polls += 1;
        let now = monotonic_ns();
        if now > self.started_ns + LONG_WAIT_NS {
            std::thread::sleep(std::time::Duration::from_micros(50));
        } else if self.same_core {
            std::thread::yield_now();
        } else if now < self.spin_until_ns {
            for _ in 0..32 {
                core::hint::spin_loop();
            }
        } else {
            std::thread::sleep(std::time::Duration::from_micros(10));
        }
    }
}

#[cfg(test)]
mod tests {
    use super::{nap_and_margin, MAX_NAP_NS, NAP_MARGIN_NS};

    #[test]
    fn a_nap_ends_a_margin_before_the_expected_state() {
        // 19 ticks to go at 40 µs a tick: 760 µs, wake 50 µs before it
        assert_eq!(nap_and_margin(760_000.0), (710_000, NAP_MARGIN_NS));
        // far ahead (paced at 1 ms a tick), the margin is 5 % of the time to go
        let (nap, margin) = nap_and_margin(4_000_000.0);
        assert_eq!((nap, margin), (3_800_000, 200_000));
        assert_eq!(nap + margin, 4_000_000);
    }

    #[test]
    fn a_state_due_within_the_margin_is_not_napped_for_and_naps_are_bounded() {
        assert_eq!(nap_and_margin(40_000.0).0, 0);
        assert_eq!(nap_and_margin(0.0), (0, NAP_MARGIN_NS));
        assert_eq!(nap_and_margin(1e12).0, MAX_NAP_NS);
    }
}
