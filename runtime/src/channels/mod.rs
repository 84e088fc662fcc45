//! Channels: the only module that knows iceoryx2.
//!
//! Every channel is a latest-value mailbox: a publish-subscribe service with safe overflow (a slow
//! reader never blocks its writer; its oldest sample is overwritten), history 1 (a late joiner
//! gets the last value) and room for a deep logger queue. Control readers use a buffer of 1 and
//! drain it every cycle; the logger uses [`ReaderDepth::Log`] and sees every sample. All
//! services are built by [`Endpoint::writer`] / [`Endpoint::reader`] through one function, so the
//! QoS of every port of a service matches.
//!
//! Service names and the iceoryx2 file prefix both carry the run id: two runs never see each
//! other, and a dead run's files can be found and removed by its id.
//!
//! Messages are zero-copy: a writer loans a sample in the service's shared memory, the task
//! writes the message there in place ([`Writer::loan`], [`Writer::send`]), and a reader
//! validates and reads it where it lies ([`Reader::next_valid`] returns a [`Received`] that
//! borrows the sample). Whoever must keep a message beyond the cycle copies it out.
//!
//! ```no_run
//! use cadence::channels::{Endpoint, ReaderDepth};
//! use cadence::wire::{Dims, JointState, Role};
//! # fn main() -> Result<(), cadence::channels::ChannelError> {
//! let run_id = 0x1234;
//! let plant = Endpoint::create(Role::Plant, run_id)?;
//! let fast = Endpoint::create(Role::Fast, run_id)?;
//! let mut state_out = plant.writer::<JointState>()?;
//! let mut state_in = fast.reader::<JointState>(ReaderDepth::Control, Dims::full(3))?;
//! let mut state = state_out.loan()?;
//! state.dof = 3;
//! state.inputs = 3;
//! state_out.send(state)?;
//! let newest = state_in.drain_latest()?;
//! assert!(newest.is_some());
//! # Ok(()) }
//! ```

mod cleanup;
mod reader;
mod root;
mod service;
mod writer;

pub use cleanup::{
    clean_run, clean_run_if_stale, resource_files, runs_with_resources, CleanOutcome,
};
pub use reader::{Reader, Received};
pub use root::{current_uid, ensure_ipc_root, ipc_root, owned_by_me, seal_run_files};
pub use service::{Ipc, PooledGuard, PooledRc};
pub use writer::{HasHeaderMut, Loan, Writer, ZeroValid};

use crate::wire::validate::{Expect, SeqTracker};
use crate::wire::*;
use core::fmt::Debug;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;

/// Most publishers one service accepts (one writer per role, plus restarts and tools).
const MAX_PUBLISHERS: usize = 8;
/// Most subscribers one service accepts (the readers of a run plus tools).
const MAX_SUBSCRIBERS: usize = 8;
/// Most nodes on one service.
const MAX_NODES: usize = 16;

/// A message type that travels on its own channel.
pub trait Topic:
    Validate + ZeroCopySend + ZeroValid + HasHeaderMut + Copy + Debug + Default + 'static
{
    /// Channel name inside the run's namespace.
    const NAME: &'static str;
    /// Role that writes the channel; `None` when every process writes it.
    const WRITER: Option<Role>;
    /// Queue depth of a logging reader: how far the logger may lag before it loses samples.
    const LOG_DEPTH: usize;
}

macro_rules! topic {
    ($t:ty, $name:literal, $writer:expr, $depth:literal) => {
        impl Topic for $t {
            const NAME: &'static str = $name;
            const WRITER: Option<Role> = $writer;
            const LOG_DEPTH: usize = $depth;
        }
    };
}
topic!(JointState, "state", Some(Role::Plant), 2048);
topic!(JointCommand, "command", Some(Role::Fast), 2048);
topic!(Telemetry, "telemetry", Some(Role::Fast), 2048);
topic!(Plan, "plan", Some(Role::Slow), 64);
topic!(LoopStats, "loop_stats", None, 64);
topic!(Heartbeat, "heartbeat", None, 64);
topic!(FaultEvent, "fault", None, 256);
topic!(Lifecycle, "lifecycle", Some(Role::Launcher), 8);

/// Names of every channel of a run, for tools and docs.
pub const CHANNELS: [&str; 8] = [
    JointState::NAME,
    JointCommand::NAME,
    Telemetry::NAME,
    Plan::NAME,
    LoopStats::NAME,
    Heartbeat::NAME,
    FaultEvent::NAME,
    Lifecycle::NAME,
];

/// How a reader buffers.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum ReaderDepth {
    /// Buffer of one: the newest value, for control loops.
    Control,
    /// The topic's [`Topic::LOG_DEPTH`]: every sample, for the logger.
    Log,
}

/// Failures of channel operations. Each names the channel (or node) involved.
#[derive(Debug, thiserror::Error)]
pub enum ChannelError {
    /// This user's iceoryx2 root is unusable (see [`ipc_root`]).
    #[error("iceoryx2 root {path}: {why}")]
    Root {
        /// The root directory.
        path: String,
        /// What is wrong.
        why: String,
    },
    /// The iceoryx2 node could not be created.
    #[error("cannot create the iceoryx2 node for {role}: {reason}")]
    Node {
        /// Role of the process.
        role: Role,
        /// iceoryx2's reason.
        reason: String,
    },
    /// A service could not be opened or created.
    #[error("cannot open channel '{channel}': {reason}")]
    Service {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// A publisher or subscriber could not be created.
    #[error("cannot create a port on channel '{channel}': {reason}")]
    Port {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: String,
    },
    /// No sample could be loaned (the service's memory or loan limit is exhausted).
    #[error("cannot loan a sample on channel '{channel}': {reason:?}")]
    Loan {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: iceoryx2::port::LoanError,
    },
    /// Sending failed.
    #[error("cannot send on channel '{channel}': {reason:?}")]
    Send {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: iceoryx2::port::SendError,
    },
    /// Receiving failed.
    #[error("cannot receive on channel '{channel}': {reason:?}")]
    Receive {
        /// Channel name.
        channel: &'static str,
        /// iceoryx2's reason.
        reason: iceoryx2::port::ReceiveError,
    },
}

/// The id that names a run's services and files in one namespace: the run id itself in the
/// default namespace (`""`), otherwise the run id mixed with the namespace's FNV-1a hash, so two
/// launchers of one split run on one machine (`--namespace`) cannot see each other's services
/// except through their bridges, while their messages carry the same run id.
///
/// ```
/// use cadence::channels::channel_id;
/// assert_eq!(channel_id(0x1234, ""), 0x1234);
/// assert_ne!(channel_id(0x1234, "a"), channel_id(0x1234, "b"));
/// ```
pub fn channel_id(run_id: u64, namespace: &str) -> u64 {
    if namespace.is_empty() {
        return run_id;
    }
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in namespace.bytes() {
        h ^= b as u64;
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    run_id ^ h
}

/// File-name prefix of every iceoryx2 resource of a run.
pub fn run_prefix(run_id: u64) -> String {
    format!("cadence_{run_id:016x}_")
}

/// The iceoryx2 configuration of a run: this user's root, the run's own file prefix, dead-node
/// cleanup on.
pub fn iceoryx_config(run_id: u64) -> Config {
    let mut config = Config::default();
    if let Ok(prefix) = FileName::new(run_prefix(run_id).as_bytes()) {
        config.global.prefix = prefix;
    }
    let root = ipc_root();
    if let Ok(root) = Path::new(root.as_os_str().as_encoded_bytes()) {
        config.global.set_root_path(&root);
    }
    config.global.node.cleanup_dead_nodes_on_creation = true;
    config.global.node.cleanup_dead_nodes_on_destruction = true;
    config.global.service.cleanup_dead_nodes_on_open = true;
    config
}

/// Keep iceoryx2's own logging to warnings and errors.
pub fn quiet_iceoryx_logging() {
    set_log_level_from_env_or(LogLevel::Warn);
}

/// One process's access to the channels of one run.
pub struct Endpoint {
    node: Node<Ipc>,
    role: Role,
    run_id: u64,
    channel_id: u64,
}

impl Endpoint {
    /// Create the process's node in the run's namespace. Signal handling stays with the caller:
    /// iceoryx2 installs no handlers.
    pub fn create(role: Role, run_id: u64) -> Result<Self, ChannelError> {
        Self::create_in(role, run_id, "")
    }

    /// [`Endpoint::create`] in `namespace`: the services are named by
    /// [`channel_id`]`(run_id, namespace)`, the messages carry `run_id`.
    pub fn create_in(role: Role, run_id: u64, namespace: &str) -> Result<Self, ChannelError> {
        ensure_ipc_root()?;
        let channel_id = channel_id(run_id, namespace);
        let config = iceoryx_config(channel_id);
        let name = NodeName::new(role.name()).map_err(|e| ChannelError::Node {
            role,
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<Ipc>()
            .map_err(|e| ChannelError::Node {
                role,
                reason: format!("{e:?}"),
            })?;
        Ok(Endpoint {
            node,
            role,
            run_id,
            channel_id,
        })
    }

    /// Role of this endpoint.
    pub fn role(&self) -> Role {
        self.role
    }

    /// Run id of this endpoint.
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    fn service<T: Topic>(&self) -> Result<PubSubFactory<Ipc, T, ()>, ChannelError> {
        let name = format!("cadence/{:016x}/{}", self.channel_id, T::NAME);
        let name = ServiceName::new(&name).map_err(|e| ChannelError::Service {
            channel: T::NAME,
            reason: format!("{e:?}"),
        })?;
        self.node
            .service_builder(&name)
            .publish_subscribe::<T>()
            .enable_safe_overflow(true)
            .history_size(1)
            .subscriber_max_buffer_size(T::LOG_DEPTH)
            .subscriber_max_borrowed_samples(2)
            .max_publishers(MAX_PUBLISHERS)
            .max_subscribers(MAX_SUBSCRIBERS)
            .max_nodes(MAX_NODES)
            .open_or_create()
            .map_err(|e| ChannelError::Service {
                channel: T::NAME,
                reason: format!("{e:?}"),
            })
    }

    /// A writer for topic `T`, stamping headers with this endpoint's role and run.
    pub fn writer<T: Topic>(&self) -> Result<Writer<T>, ChannelError> {
        let service = self.service::<T>()?;
        let publisher = service
            .publisher_builder()
            .max_loaned_samples(2)
            .create()
            .map_err(|e| ChannelError::Port {
                channel: T::NAME,
                reason: format!("{e:?}"),
            })?;
        Ok(Writer {
            _service: service,
            publisher,
            header: Header::new(self.role, self.run_id),
            epoch_ns: 0,
        })
    }

    /// A validating reader for topic `T`; `dims` are checked on payloads that carry
    /// coordinates or inputs.
    pub fn reader<T: Topic>(
        &self,
        depth: ReaderDepth,
        dims: Dims,
    ) -> Result<Reader<T>, ChannelError> {
        let service = self.service::<T>()?;
        let buffer = match depth {
            ReaderDepth::Control => 1,
            ReaderDepth::Log => T::LOG_DEPTH,
        };
        let subscriber = service
            .subscriber_builder()
            .buffer_size(buffer)
            .create()
            .map_err(|e| ChannelError::Port {
                channel: T::NAME,
                reason: format!("{e:?}"),
            })?;
        Ok(Reader {
            _service: service,
            subscriber,
            expect: Expect {
                run_id: self.run_id,
                source: T::WRITER,
                dims,
            },
            seq: SeqTracker::default(),
            rejects: RejectCounters::default(),
            last_reject: None,
            unreported_rejects: 0,
            accepted: 0,
            gaps: 0,
            last_rejected_tick: None,
        })
    }

    /// Remove the resources of dead nodes of this run (a SIGKILLed peer's shared memory).
    pub fn cleanup_dead_nodes(&self) -> usize {
        let state = self.node.try_cleanup_dead_nodes();
        state.cleanups as usize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Removes what a test's run left in the system, even when the test fails.
    struct Cleanup(u64);
    impl Drop for Cleanup {
        fn drop(&mut self) {
            clean_run(self.0);
        }
    }

    fn run_id() -> u64 {
        // Unique per test process and call, so parallel tests never share services.
        use std::sync::atomic::{AtomicU64, Ordering};
        static N: AtomicU64 = AtomicU64::new(0);
        (u64::from(std::process::id()) << 20) | N.fetch_add(1, Ordering::Relaxed) | (0xAB << 56)
    }

    #[test]
    fn control_reader_gets_the_newest_and_logger_gets_every_sample() {
        let id = run_id();
        let _cleanup = Cleanup(id);
        let plant = Endpoint::create(Role::Plant, id).unwrap();
        let fast = Endpoint::create(Role::Fast, id).unwrap();
        let mut w = plant.writer::<JointState>().unwrap();
        let mut control = fast
            .reader::<JointState>(ReaderDepth::Control, Dims::full(2))
            .unwrap();
        let mut log = fast
            .reader::<JointState>(ReaderDepth::Log, Dims::full(2))
            .unwrap();
        for k in 0..10u64 {
            let mut s = w.loan().unwrap();
            s.dof = 2;
            s.inputs = 2;
            s.header.tick = k;
            s.q[0] = k as f64;
            let sent = w.send(s).unwrap();
            assert_eq!(sent.seq, k);
            assert_eq!(sent.run_id, id);
        }
        let newest = control.drain_latest().unwrap().unwrap();
        assert_eq!(newest.header.tick, 9);
        let mut n = 0;
        while let Some(s) = log.next_valid().unwrap() {
            assert_eq!(s.header.tick, n);
            n += 1;
        }
        assert_eq!(n, 10);
        assert_eq!(log.gaps(), 0);
        // A received sample keeps its node alive: it goes too.
        drop((newest, w, control, log, plant, fast));
        // iceoryx2 keeps one global management segment per prefix after the last node is
        // gone; clean_run removes it, and then nothing of the run is left.
        let outcome = clean_run(id);
        assert_eq!(outcome.alive_nodes, 0);
        assert!(
            resource_files(Some(id)).is_empty(),
            "{:?}",
            resource_files(Some(id))
        );
    }

    #[test]
    fn a_wrong_writer_role_and_a_nan_are_rejected_and_counted() {
        let id = run_id();
        let _cleanup = Cleanup(id);
        let imposter = Endpoint::create(Role::Slow, id).unwrap();
        let plant = Endpoint::create(Role::Plant, id).unwrap();
        let fast = Endpoint::create(Role::Fast, id).unwrap();
        let mut bad_writer = imposter.writer::<JointState>().unwrap();
        let mut good_writer = plant.writer::<JointState>().unwrap();
        let mut r = fast
            .reader::<JointState>(ReaderDepth::Log, Dims::full(1))
            .unwrap();
        bad_writer
            .publish(JointState {
                dof: 1,
                inputs: 1,
                ..Default::default()
            })
            .unwrap();
        let mut nan = JointState {
            dof: 1,
            inputs: 1,
            ..Default::default()
        };
        nan.q[0] = f64::NAN;
        good_writer.publish(nan).unwrap();
        good_writer
            .publish(JointState {
                dof: 1,
                inputs: 1,
                ..Default::default()
            })
            .unwrap();
        let got = r.drain_latest().unwrap().unwrap();
        assert_eq!(got.header.seq, 1);
        assert_eq!(r.rejects().total(), 2);
        assert_eq!(
            r.rejects().by_kind[Reject::Source {
                found: 0,
                expected: 0
            }
            .code()],
            1
        );
        let (n, last) = r.take_new_rejects().unwrap();
        assert_eq!(n, 2);
        assert!(matches!(last, Reject::NonFinite { field: "q", .. }));
        assert!(r.take_new_rejects().is_none());
    }

    #[test]
    fn a_loan_starts_zeroed_even_over_a_reused_sample_and_a_replay_reuses_the_last_seq() {
        let id = run_id();
        let _cleanup = Cleanup(id);
        let plant = Endpoint::create(Role::Plant, id).unwrap();
        let fast = Endpoint::create(Role::Fast, id).unwrap();
        let mut w = plant.writer::<JointState>().unwrap();
        let mut r = fast
            .reader::<JointState>(ReaderDepth::Log, Dims::full(2))
            .unwrap();
        for k in 0..8u64 {
            let m = w.loan().unwrap();
            // Shared memory is reused sample after sample: every loan must start at Default.
            assert_eq!(*m, JointState::default(), "loan {k}");
            let mut m = m;
            m.dof = 2;
            m.inputs = 2;
            m.q = [k as f64 + 1.0; crate::wire::MAX_DOF];
            m.tau_applied[15] = 7.0;
            w.send(m).unwrap();
            let got = r.next_valid().unwrap().unwrap();
            assert_eq!((got.q[1], got.tau_applied[15]), (k as f64 + 1.0, 7.0));
        }
        let mut m = w.loan().unwrap();
        m.dof = 2;
        m.inputs = 2;
        let (sent, stale) = w.send_replayed(m).unwrap();
        assert!(stale && sent.seq == 7);
        assert!(r.next_valid().unwrap().is_none(), "a replay is rejected");
        let stale_code = Reject::StaleSeq { found: 0, last: 0 }.code();
        assert_eq!(r.rejects().by_kind[stale_code], 1);
        assert_eq!(w.next_seq(), 8);
    }

    #[test]
    fn two_runs_do_not_see_each_other() {
        let (a, b) = (run_id(), run_id());
        let _cleanup = (Cleanup(a), Cleanup(b));
        let pa = Endpoint::create(Role::Plant, a).unwrap();
        let fb = Endpoint::create(Role::Fast, b).unwrap();
        let mut w = pa.writer::<JointState>().unwrap();
        let mut r = fb
            .reader::<JointState>(ReaderDepth::Log, Dims::full(1))
            .unwrap();
        w.publish(JointState {
            dof: 1,
            inputs: 1,
            ..Default::default()
        })
        .unwrap();
        assert!(r.drain_latest().unwrap().is_none());
        assert_eq!(r.rejects().total(), 0);
    }
}
