//! The writing side of a channel: a sample loaned from shared memory, zeroed and written in
//! place, then stamped and sent. Nothing is copied between the writer and its readers.

use super::Ipc;
use super::{ChannelError, Topic};
use crate::time::monotonic_ns;
use crate::wire::*;
use iceoryx2::port::publisher::Publisher;
use iceoryx2::sample_mut::SampleMut;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// A wire type whose all-zero bit pattern is a valid value, equal to its `Default`: only
/// integers and floats, in arrays and nested such structs.
///
/// # Safety
/// An implementation promises that every field is an integer or a float (or an array or a
/// `#[repr(C)]` struct of them), so that zeroed memory is a valid, initialised value.
pub unsafe trait ZeroValid: Sized {}

// SAFETY: each of these is `#[repr(C)]` and holds only u32, u64 and f64 fields, arrays of them,
// and a `Header` of the same kind; their `Default` is all zeros.
unsafe impl ZeroValid for JointState {}
// SAFETY: as above.
unsafe impl ZeroValid for JointCommand {}
// SAFETY: as above.
unsafe impl ZeroValid for Telemetry {}
// SAFETY: as above.
unsafe impl ZeroValid for Plan {}
// SAFETY: as above.
unsafe impl ZeroValid for LoopStats {}
// SAFETY: as above.
unsafe impl ZeroValid for Heartbeat {}
// SAFETY: as above.
unsafe impl ZeroValid for FaultEvent {}
// SAFETY: as above.
unsafe impl ZeroValid for Lifecycle {}

/// Mutable access to a payload's header (every wire type has one).
pub trait HasHeaderMut {
    /// The header.
    fn header_mut(&mut self) -> &mut Header;
}

macro_rules! has_header {
    ($($t:ty),*) => {$(
        impl HasHeaderMut for $t {
            fn header_mut(&mut self) -> &mut Header {
                &mut self.header
            }
        }
    )*};
}
has_header!(
    JointState,
    JointCommand,
    Plan,
    Telemetry,
    LoopStats,
    Heartbeat,
    FaultEvent,
    Lifecycle
);

/// A message being written in the channel's shared memory: zeroed when loaned, written in
/// place through `DerefMut`, sent by [`Writer::send`]. Dropping it unsent returns the memory.
pub struct Loan<T: Topic> {
    sample: SampleMut<Ipc, T, ()>,
}

impl<T: Topic> core::ops::Deref for Loan<T> {
    type Target = T;
    fn deref(&self) -> &T {
        self.sample.payload()
    }
}

impl<T: Topic> core::ops::DerefMut for Loan<T> {
    fn deref_mut(&mut self) -> &mut T {
        self.sample.payload_mut()
    }
}

/// Publishes one topic. Stamps schema, source, pid, run id, sequence number and publish time.
///
/// ```no_run
/// use cadence::channels::Endpoint;
/// use cadence::wire::{JointState, Role};
/// # fn main() -> Result<(), cadence::channels::ChannelError> {
/// let plant = Endpoint::create(Role::Plant, 0x1234)?;
/// let mut state_out = plant.writer::<JointState>()?;
/// let mut state = state_out.loan()?; // zeroed, in shared memory
/// state.dof = 3;
/// state.q[0] = 0.5; // written in place
/// state_out.send(state)?;
/// # Ok(()) }
/// ```
pub struct Writer<T: Topic> {
    pub(super) _service: PubSubFactory<Ipc, T, ()>,
    pub(super) publisher: Publisher<Ipc, T, ()>,
    pub(super) header: Header,
    pub(super) epoch_ns: u64,
}

impl<T: Topic> Writer<T> {
    /// Set the run epoch (absolute CLOCK_MONOTONIC ns) that publish times are relative to.
    pub fn set_epoch(&mut self, epoch_ns: u64) {
        self.epoch_ns = epoch_ns;
    }

    /// Sequence number the next message will carry.
    pub fn next_seq(&self) -> u64 {
        self.header.seq
    }

    /// Loan a message in shared memory, zeroed (its `Default`), to be written in place.
    pub fn loan(&mut self) -> Result<Loan<T>, ChannelError> {
        let mut sample = self
            .publisher
            .loan_uninit()
            .map_err(|reason| ChannelError::Loan {
                channel: T::NAME,
                reason,
            })?;
        // SAFETY: `T: ZeroValid`, so the zeroed payload is a valid, initialised `T`.
        let sample = unsafe {
            sample.payload_mut().as_mut_ptr().write_bytes(0, 1);
            sample.assume_init()
        };
        Ok(Loan { sample })
    }

    /// Stamp and send a loaned message. Its header's `tick` and `sample_time_ns` are kept;
    /// everything else is stamped here. Returns the header as sent. Does not allocate.
    pub fn send(&mut self, loan: Loan<T>) -> Result<Header, ChannelError> {
        self.send_as(loan, self.header.seq)
    }

    fn send_as(&mut self, mut loan: Loan<T>, seq: u64) -> Result<Header, ChannelError> {
        let h = loan.header_mut();
        let (tick, sample) = (h.tick, h.sample_time_ns);
        *h = self.header;
        h.seq = seq;
        h.tick = tick;
        h.sample_time_ns = sample;
        // Before the start barrier the epoch is unknown: 0 says "before the run".
        h.publish_ns = match self.epoch_ns {
            0 => 0,
            e => monotonic_ns().saturating_sub(e),
        };
        let sent = *h;
        loan.sample.send().map_err(|reason| ChannelError::Send {
            channel: T::NAME,
            reason,
        })?;
        self.header.seq = seq + 1;
        Ok(sent)
    }

    /// Send a loaned message again under the previous sequence number: a replayed, stale
    /// message (fault injection). Receivers must reject it. Returns the header as sent and
    /// whether a previous number existed (the very first message cannot be stale).
    pub fn send_replayed(&mut self, loan: Loan<T>) -> Result<(Header, bool), ChannelError> {
        match self.header.seq {
            0 => Ok((self.send(loan)?, false)),
            seq => Ok((self.send_as(loan, seq - 1)?, true)),
        }
    }

    /// Publish a message another host's process wrote, as it came: its header (writer role,
    /// pid, sequence, publication time) unchanged, so the readers here validate and order it
    /// as they would the writer's own. The Zenoh bridge's way in; nothing else uses it.
    pub fn forward(&mut self, msg: &T) -> Result<(), ChannelError> {
        let mut loan = self.loan()?;
        *loan = *msg;
        loan.sample.send().map_err(|reason| ChannelError::Send {
            channel: T::NAME,
            reason,
        })?;
        Ok(())
    }

    /// Publish a message built on the stack (for small control messages: heartbeats, loop
    /// statistics, fault events, lifecycle): one copy into the loaned sample.
    pub fn publish(&mut self, msg: T) -> Result<Header, ChannelError> {
        let mut loan = self.loan()?;
        *loan = msg;
        self.send(loan)
    }
}
