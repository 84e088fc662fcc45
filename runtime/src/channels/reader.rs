//! The reading side of a channel: every sample validated where it lies in shared memory and
//! read there; a rejected one is counted per kind and never handed out.

use super::Ipc;
use super::{ChannelError, Topic};
use crate::wire::validate::{Expect, SeqTracker};
use crate::wire::*;
use iceoryx2::port::subscriber::Subscriber;
use iceoryx2::sample::Sample;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// A valid message as it lies in the channel's shared memory, read in place through `Deref`.
/// Hold it briefly: a reader may borrow at most two samples at once. `*received` copies it out
/// for whoever must keep it.
pub struct Received<T: Topic> {
    sample: Sample<Ipc, T, ()>,
}

impl<T: Topic> core::ops::Deref for Received<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.sample.payload()
    }
}

impl<T: Topic> core::fmt::Debug for Received<T> {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        core::fmt::Debug::fmt(&**self, f)
    }
}

/// Reads one topic and validates every sample: schema, run id, writer role, counts, finite and
/// bounded values, sequence order. Rejected samples are counted per kind and never returned.
///
/// ```no_run
/// use cadence::channels::{Endpoint, ReaderDepth};
/// use cadence::wire::{Dims, JointState, Role};
/// # fn main() -> Result<(), cadence::channels::ChannelError> {
/// let fast = Endpoint::create(Role::Fast, 0x1234)?;
/// let mut state_in = fast.reader::<JointState>(ReaderDepth::Control, Dims::full(3))?;
/// if let Some(state) = state_in.drain_latest()? {
///     println!("q0 = {}", state.q[0]); // read where it lies
/// }
/// println!("{} rejected", state_in.rejects().total());
/// # Ok(()) }
/// ```
pub struct Reader<T: Topic> {
    pub(super) _service: PubSubFactory<Ipc, T, ()>,
    pub(super) subscriber: Subscriber<Ipc, T, ()>,
    pub(super) expect: Expect,
    pub(super) seq: SeqTracker,
    pub(super) rejects: RejectCounters,
    pub(super) last_reject: Option<Reject>,
    pub(super) unreported_rejects: u64,
    pub(super) accepted: u64,
    pub(super) gaps: u64,
    pub(super) last_rejected_tick: Option<u64>,
}

impl<T: Topic> Reader<T> {
    /// The tick stamped on the last rejected message (as written, it may be corrupt too); a
    /// lockstep receiver uses it to know that its input for a tick came and was unusable.
    pub fn last_rejected_tick(&self) -> Option<u64> {
        self.last_rejected_tick
    }

    /// Next valid sample in arrival order, skipping (and counting) invalid ones.
    pub fn next_valid(&mut self) -> Result<Option<Received<T>>, ChannelError> {
        loop {
            let sample = self
                .subscriber
                .receive()
                .map_err(|reason| ChannelError::Receive {
                    channel: T::NAME,
                    reason,
                })?;
            let Some(sample) = sample else {
                return Ok(None);
            };
            let msg = sample.payload();
            match msg
                .validate(&self.expect)
                .and_then(|_| self.seq.accept(msg.header()))
            {
                Ok(gap) => {
                    self.accepted += 1;
                    self.gaps += gap;
                    return Ok(Some(Received { sample }));
                }
                Err(reject) => {
                    self.last_rejected_tick = Some(msg.header().tick);
                    self.rejects.count(&reject);
                    self.last_reject = Some(reject);
                    self.unreported_rejects += 1;
                }
            }
        }
    }

    /// Drain everything pending and return the newest valid sample, if any arrived.
    pub fn drain_latest(&mut self) -> Result<Option<Received<T>>, ChannelError> {
        let mut newest = None;
        while let Some(msg) = self.next_valid()? {
            newest = Some(msg);
        }
        Ok(newest)
    }

    /// Rejects per kind so far.
    pub fn rejects(&self) -> &RejectCounters {
        &self.rejects
    }

    /// Rejects since the last call, with the most recent reason (for a fault event and a log
    /// line outside the hot path).
    pub fn take_new_rejects(&mut self) -> Option<(u64, Reject)> {
        if self.unreported_rejects == 0 {
            return None;
        }
        let n = core::mem::take(&mut self.unreported_rejects);
        self.last_reject.map(|r| (n, r))
    }

    /// Valid samples returned so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }

    /// Sequence numbers skipped by the writer's stream as this reader saw it (overwritten in a
    /// full queue, or never delivered). For a logging reader this is its loss count.
    pub fn gaps(&self) -> u64 {
        self.gaps
    }
}
