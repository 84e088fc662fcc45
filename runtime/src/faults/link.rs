//! A lossy, late channel as its receiver sees it: `drop` and `delay_msgs` faults of the plan.
//!
//! Whether a message is hit is a pure function of the seed, the fault and the message's tick
//! ([`FaultSpec::hits`]), so every receiver of a channel loses the same messages and a run
//! repeats. Late messages wait in a preallocated delay line; nothing allocates per message.

use crate::channels::{ChannelError, Reader, Received, Topic};
use crate::config::{FaultKind, FaultSpec, Scenario};
use crate::wire::{Header, Reject, RejectCounters};

/// Most link faults on one channel.
const MAX_RULES: usize = 4;
/// Messages a delay line holds; beyond it a late message is lost (and counted).
pub const DELAY_LINE: usize = 256;

#[derive(Debug, Clone)]
struct Rule {
    index: usize,
    spec: FaultSpec,
}

/// What happens to one message on the way.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Fate {
    /// It arrives now.
    Deliver,
    /// It never arrives.
    Drop,
    /// It arrives once the receiver's simulated time reaches this, ns.
    DelayUntil(u64),
}

/// The link faults of one channel.
#[derive(Debug, Clone, Default)]
pub struct LinkFaults {
    rules: Vec<Rule>,
    seed: u64,
}

impl LinkFaults {
    /// The `drop` and `delay_msgs` faults of `channel` in the scenario's plan.
    pub fn for_channel(s: &Scenario, channel: &str) -> Self {
        let rules = s
            .faults
            .iter()
            .enumerate()
            .filter(|(_, f)| {
                matches!(f.kind, FaultKind::Drop | FaultKind::DelayMsgs) && f.target == channel
            })
            .take(MAX_RULES)
            .map(|(index, f)| Rule {
                index,
                spec: f.clone(),
            })
            .collect();
        LinkFaults {
            rules,
            seed: s.scenario.seed,
        }
    }

    /// True when the channel has no link fault.
    pub fn is_empty(&self) -> bool {
        self.rules.is_empty()
    }

    /// The fate of the message with `header`, judged by its sample time.
    pub fn fate(&self, header: &Header) -> Fate {
        let t = header.sample_time_ns;
        for r in &self.rules {
            if r.spec.active_at(t) && r.spec.hits(self.seed, r.index, header.tick) {
                return match r.spec.kind {
                    FaultKind::Drop => Fate::Drop,
                    _ => Fate::DelayUntil(t + (r.spec.delay_ms * 1e6).round() as u64),
                };
            }
        }
        Fate::Deliver
    }
}

pub use crate::stats::LinkCounters;

/// Messages held back until their release time; preallocated, so holding and releasing do
/// not allocate.
#[derive(Debug, Clone)]
pub struct DelayLine<T: Copy> {
    slots: Vec<Option<(u64, T)>>,
}

impl<T: Copy> DelayLine<T> {
    /// A line of `capacity` slots (0 for a channel without delay faults).
    pub fn new(capacity: usize) -> Self {
        DelayLine {
            slots: vec![None; capacity],
        }
    }

    /// Hold `msg` until `release_ns`; false when the line is full.
    pub fn hold(&mut self, release_ns: u64, msg: T) -> bool {
        match self.slots.iter_mut().find(|s| s.is_none()) {
            Some(slot) => {
                *slot = Some((release_ns, msg));
                true
            }
            None => false,
        }
    }

    /// Release every message due at `now_ns`; returns the one `newer` ranks highest.
    pub fn release_due(&mut self, now_ns: u64, newer: impl Fn(&T, &T) -> bool) -> Option<T> {
        let mut newest: Option<T> = None;
        for slot in self.slots.iter_mut() {
            if let Some((release, msg)) = *slot {
                if release <= now_ns {
                    *slot = None;
                    if newest.as_ref().is_none_or(|n| newer(&msg, n)) {
                        newest = Some(msg);
                    }
                }
            }
        }
        newest
    }

    /// Messages held now.
    pub fn len(&self) -> usize {
        self.slots.iter().filter(|s| s.is_some()).count()
    }

    /// True when nothing is held.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

fn newer<T: Topic>(a: &T, b: &T) -> bool {
    a.header().tick > b.header().tick
}

/// A message as a receiver gets it: read in place from the channel, or released from the
/// link's delay line (a copy a delay fault held back). Either way it reads as a `T`.
pub enum Delivered<T: Topic> {
    /// In the channel's shared memory.
    Channel(Received<T>),
    /// Released late from the delay line.
    Released(T),
}

impl<T: Topic> core::ops::Deref for Delivered<T> {
    type Target = T;
    fn deref(&self) -> &T {
        match self {
            Delivered::Channel(r) => r,
            Delivered::Released(m) => m,
        }
    }
}

impl<T: Topic> core::fmt::Debug for Delivered<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(&**self, f)
    }
}

/// One valid message taken from the channel, after the link's faults.
#[derive(Debug)]
pub struct Arrival<T: Topic> {
    /// The tick it is stamped with.
    pub tick: u64,
    /// The message, or `None` when the link's faults dropped it or held it back.
    pub message: Option<Delivered<T>>,
}

/// A validating reader behind the channel's link faults: every message it hands out went
/// through the faults first, whatever its tick. The reader is the link's own.
pub struct Link<T: Topic> {
    reader: Reader<T>,
    faults: LinkFaults,
    line: DelayLine<T>,
    counters: LinkCounters,
}

impl<T: Topic> Link<T> {
    /// A link over `reader` with `faults`; the delay line is allocated here, once.
    pub fn new(reader: Reader<T>, faults: LinkFaults) -> Self {
        let capacity = if faults.is_empty() { 0 } else { DELAY_LINE };
        Link {
            reader,
            faults,
            line: DelayLine::new(capacity),
            counters: LinkCounters::default(),
        }
    }

    /// Pass a received message through the faults: `Some` if it arrives now.
    fn admit(&mut self, msg: Received<T>) -> Option<Received<T>> {
        match self.faults.fate(msg.header()) {
            Fate::Deliver => Some(msg),
            Fate::Drop => {
                self.counters.dropped += 1;
                None
            }
            Fate::DelayUntil(release) => {
                if self.line.hold(release, *msg) {
                    self.counters.delayed += 1;
                } else {
                    self.counters.overflowed += 1;
                }
                None
            }
        }
    }

    /// The next valid message of the channel through the faults, or `None` when nothing is
    /// pending. Rejected messages are counted by the reader and skipped.
    pub fn next_arrival(&mut self) -> Result<Option<Arrival<T>>, ChannelError> {
        let Some(msg) = self.reader.next_valid()? else {
            return Ok(None);
        };
        let tick = msg.header().tick;
        Ok(Some(Arrival {
            tick,
            message: self.admit(msg).map(Delivered::Channel),
        }))
    }

    /// The newest held-back message due at simulated time `now_ns` (older due ones are
    /// superseded by it and released too).
    pub fn release_due(&mut self, now_ns: u64) -> Option<T> {
        self.line.release_due(now_ns, newer)
    }

    /// Drain the channel and return the newest message that arrives by `now_ns` (released late
    /// ones included), if any.
    pub fn drain_latest(&mut self, now_ns: u64) -> Result<Option<Delivered<T>>, ChannelError> {
        let mut newest = None;
        while let Some(msg) = self.reader.next_valid()? {
            if let Some(m) = self.admit(msg) {
                newest = Some(m);
            }
        }
        let late = self.release_due(now_ns);
        Ok(match (newest, late) {
            (Some(n), Some(l)) if newer(&l, &n) => Some(Delivered::Released(l)),
            (None, Some(l)) => Some(Delivered::Released(l)),
            (n, _) => n.map(Delivered::Channel),
        })
    }

    /// The tick stamped on the last message validation rejected (see
    /// [`Reader::last_rejected_tick`]).
    pub fn last_rejected_tick(&self) -> Option<u64> {
        self.reader.last_rejected_tick()
    }

    /// Rejects since the last call, with the most recent reason.
    pub fn take_new_rejects(&mut self) -> Option<(u64, Reject)> {
        self.reader.take_new_rejects()
    }

    /// Rejects per kind so far.
    pub fn rejects(&self) -> &RejectCounters {
        self.reader.rejects()
    }

    /// What the faults did so far.
    pub fn counters(&self) -> LinkCounters {
        self.counters
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_fault_arg;

    fn faults(args: &[&str]) -> LinkFaults {
        LinkFaults {
            rules: args
                .iter()
                .enumerate()
                .map(|(index, a)| Rule {
                    index,
                    spec: parse_fault_arg(a).unwrap(),
                })
                .collect(),
            seed: 1,
        }
    }

    fn header(tick: u64) -> Header {
        Header {
            tick,
            sample_time_ns: tick * 1_000_000,
            ..Default::default()
        }
    }

    #[test]
    fn fates_follow_the_window_and_the_kind() {
        let f = faults(&[
            "kind=drop,target=command,at_s=1,duration_s=0.5",
            "kind=delay_msgs,target=command,at_s=2,duration_s=0.5,delay_ms=30",
        ]);
        assert_eq!(f.fate(&header(999)), Fate::Deliver);
        assert_eq!(f.fate(&header(1000)), Fate::Drop);
        assert_eq!(f.fate(&header(1499)), Fate::Drop);
        assert_eq!(f.fate(&header(1500)), Fate::Deliver);
        assert_eq!(f.fate(&header(2100)), Fate::DelayUntil(2_130_000_000));
        assert!(LinkFaults::default().is_empty());
    }

    #[test]
    fn the_delay_line_releases_when_due_and_counts_when_full() {
        let mut line = DelayLine::new(2);
        assert!(line.hold(30, 3u64));
        assert!(line.hold(10, 1u64));
        assert!(!line.hold(20, 2u64));
        assert_eq!(line.release_due(5, |a, b| a > b), None);
        assert_eq!(line.release_due(10, |a, b| a > b), Some(1));
        assert_eq!(line.len(), 1);
        assert_eq!(line.release_due(100, |a, b| a > b), Some(3));
        assert!(line.is_empty());
    }
}
