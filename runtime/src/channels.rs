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
//! ```no_run
//! use cadence::channels::{Endpoint, ReaderDepth};
//! use cadence::wire::{JointState, Role};
//! # fn main() -> Result<(), cadence::channels::ChannelError> {
//! let run_id = 0x1234;
//! let plant = Endpoint::create(Role::Plant, run_id)?;
//! let fast = Endpoint::create(Role::Fast, run_id)?;
//! let mut state_out = plant.writer::<JointState>()?;
//! let mut state_in = fast.reader::<JointState>(ReaderDepth::Control, 3)?;
//! state_out.publish(JointState { dof: 3, ..Default::default() })?;
//! let newest = state_in.drain_latest()?;
//! assert!(newest.is_some());
//! # Ok(()) }
//! ```

use crate::time::monotonic_ns;
use crate::wire::validate::{Expect, SeqTracker};
use crate::wire::*;
use core::fmt::Debug;
use iceoryx2::prelude::*;
use iceoryx2::service::port_factory::publish_subscribe::PortFactory as PubSubFactory;
use std::path::{Path, PathBuf};

/// Root directory of iceoryx2's management files (its default).
pub const ICEORYX_ROOT: &str = "/tmp/iceoryx2";
/// Where iceoryx2 puts shared memory on Linux.
pub const SHM_ROOT: &str = "/dev/shm";
/// Most publishers one service accepts (one writer per role, plus restarts and tools).
const MAX_PUBLISHERS: usize = 8;
/// Most subscribers one service accepts (the readers of a run plus tools).
const MAX_SUBSCRIBERS: usize = 8;
/// Most nodes on one service.
const MAX_NODES: usize = 16;

/// A message type that travels on its own channel.
pub trait Topic: Validate + ZeroCopySend + Copy + Debug + Default + 'static {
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

/// File-name prefix of every iceoryx2 resource of a run.
pub fn run_prefix(run_id: u64) -> String {
    format!("cadence_{run_id:016x}_")
}

/// The iceoryx2 configuration of a run: its own file prefix, dead-node cleanup on.
pub fn iceoryx_config(run_id: u64) -> Config {
    let mut config = Config::default();
    if let Ok(prefix) = FileName::new(run_prefix(run_id).as_bytes()) {
        config.global.prefix = prefix;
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
    node: Node<ipc::Service>,
    role: Role,
    run_id: u64,
}

impl Endpoint {
    /// Create the process's node in the run's namespace. Signal handling stays with the caller:
    /// iceoryx2 installs no handlers.
    pub fn create(role: Role, run_id: u64) -> Result<Self, ChannelError> {
        let config = iceoryx_config(run_id);
        let name = NodeName::new(role.name()).map_err(|e| ChannelError::Node {
            role,
            reason: format!("{e:?}"),
        })?;
        let node = NodeBuilder::new()
            .name(&name)
            .config(&config)
            .signal_handling_mode(SignalHandlingMode::Disabled)
            .create::<ipc::Service>()
            .map_err(|e| ChannelError::Node {
                role,
                reason: format!("{e:?}"),
            })?;
        Ok(Endpoint { node, role, run_id })
    }

    /// Role of this endpoint.
    pub fn role(&self) -> Role {
        self.role
    }

    /// Run id of this endpoint.
    pub fn run_id(&self) -> u64 {
        self.run_id
    }

    fn service<T: Topic>(&self) -> Result<PubSubFactory<ipc::Service, T, ()>, ChannelError> {
        let name = format!("cadence/{:016x}/{}", self.run_id, T::NAME);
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

    /// A validating reader for topic `T`; `dof` is checked on payloads that carry joints.
    pub fn reader<T: Topic>(
        &self,
        depth: ReaderDepth,
        dof: usize,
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
                dof: dof as u32,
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

/// Publishes one topic. Stamps schema, source, pid, run id, sequence number and publish time.
pub struct Writer<T: Topic> {
    _service: PubSubFactory<ipc::Service, T, ()>,
    publisher: iceoryx2::port::publisher::Publisher<ipc::Service, T, ()>,
    header: Header,
    epoch_ns: u64,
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

    /// Publish `msg`. Its header's `tick` and `sample_time_ns` are kept; everything else is
    /// stamped here. Returns the header as sent. Does not allocate.
    pub fn publish(&mut self, mut msg: T) -> Result<Header, ChannelError>
    where
        T: HasHeaderMut,
    {
        let h = msg.header_mut();
        let (tick, sample) = (h.tick, h.sample_time_ns);
        *h = self.header;
        h.tick = tick;
        h.sample_time_ns = sample;
        h.publish_ns = monotonic_ns().saturating_sub(self.epoch_ns);
        let sent = *h;
        self.publisher
            .send_copy(msg)
            .map_err(|reason| ChannelError::Send {
                channel: T::NAME,
                reason,
            })?;
        self.header.seq += 1;
        Ok(sent)
    }

    /// Publish `msg` again under the previous sequence number: a replayed, stale message (fault
    /// injection). Receivers must reject it. Returns the header as sent and whether a previous
    /// number existed (the very first message cannot be stale).
    pub fn publish_replayed(&mut self, msg: T) -> Result<(Header, bool), ChannelError>
    where
        T: HasHeaderMut,
    {
        if self.header.seq == 0 {
            return Ok((self.publish(msg)?, false));
        }
        self.header.seq -= 1;
        Ok((self.publish(msg)?, true))
    }
}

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

/// Reads one topic and validates every sample: schema, run id, writer role, dof, finite and
/// bounded values, sequence order. Rejected samples are counted per kind and never returned.
pub struct Reader<T: Topic> {
    _service: PubSubFactory<ipc::Service, T, ()>,
    subscriber: iceoryx2::port::subscriber::Subscriber<ipc::Service, T, ()>,
    expect: Expect,
    seq: SeqTracker,
    rejects: RejectCounters,
    last_reject: Option<Reject>,
    unreported_rejects: u64,
    accepted: u64,
    gaps: u64,
    last_rejected_tick: Option<u64>,
}

impl<T: Topic> Reader<T> {
    /// The tick stamped on the last rejected message (as written, it may be corrupt too); a
    /// lockstep receiver uses it to know that its input for a tick came and was unusable.
    pub fn last_rejected_tick(&self) -> Option<u64> {
        self.last_rejected_tick
    }

    /// Next valid sample in arrival order, skipping (and counting) invalid ones.
    pub fn next_valid(&mut self) -> Result<Option<T>, ChannelError> {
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
            let msg = *sample.payload();
            drop(sample);
            match msg
                .validate(&self.expect)
                .and_then(|_| self.seq.accept(msg.header()))
            {
                Ok(gap) => {
                    self.accepted += 1;
                    self.gaps += gap;
                    return Ok(Some(msg));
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
    pub fn drain_latest(&mut self) -> Result<Option<T>, ChannelError> {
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

/// The run ids of every iceoryx2 resource left in the system by Cadence runs.
pub fn runs_with_resources() -> Vec<u64> {
    let mut ids: Vec<u64> = Vec::new();
    for file in resource_files(None) {
        let name = file
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_default();
        if let Some(hex) = name.find("cadence_").and_then(|i| name.get(i + 8..i + 24)) {
            if let Ok(id) = u64::from_str_radix(hex, 16) {
                if !ids.contains(&id) {
                    ids.push(id);
                }
            }
        }
    }
    ids.sort_unstable();
    ids
}

/// Files of iceoryx2 resources of one run (or of every Cadence run with `None`), under
/// [`SHM_ROOT`] and [`ICEORYX_ROOT`].
pub fn resource_files(run_id: Option<u64>) -> Vec<PathBuf> {
    let needle = match run_id {
        Some(id) => run_prefix(id),
        None => "cadence_".to_string(),
    };
    let mut out = Vec::new();
    for root in [Path::new(SHM_ROOT), Path::new(ICEORYX_ROOT)] {
        collect_matching(root, &needle, &mut out, 0);
    }
    out.sort();
    out
}

fn collect_matching(dir: &Path, needle: &str, out: &mut Vec<PathBuf>, depth: usize) {
    let Ok(entries) = std::fs::read_dir(dir) else {
        return;
    };
    for entry in entries.flatten() {
        let path = entry.path();
        let is_dir = entry.file_type().map(|t| t.is_dir()).unwrap_or(false);
        if is_dir && depth < 4 {
            collect_matching(&path, needle, out, depth + 1);
        } else if entry.file_name().to_string_lossy().contains(needle) {
            out.push(path);
        }
    }
}

/// What [`clean_run`] found and did.
#[derive(Debug, Clone, Default, PartialEq, Eq)]
pub struct CleanOutcome {
    /// Nodes of the run whose process is still alive (nothing of theirs is touched).
    pub alive_nodes: usize,
    /// Dead nodes whose resources iceoryx2 removed.
    pub dead_nodes_cleaned: usize,
    /// Files removed after all nodes were gone (services nobody owns any more).
    pub files_removed: usize,
}

/// Remove what a run left behind, if none of its processes is alive: first through iceoryx2's
/// dead-node cleanup, then any file with the run's prefix that no live node can still use.
pub fn clean_run(run_id: u64) -> CleanOutcome {
    let config = iceoryx_config(run_id);
    let mut outcome = CleanOutcome::default();
    let _ = Node::<ipc::Service>::list(&config, |state| {
        match state {
            NodeState::Alive(_) => outcome.alive_nodes += 1,
            NodeState::Dead(view) => {
                if view.try_remove_stale_resources().is_ok() {
                    outcome.dead_nodes_cleaned += 1;
                }
            }
            NodeState::Inaccessible(_) | NodeState::Undefined(_) => {}
        }
        CallbackProgression::Continue
    });
    if outcome.alive_nodes == 0 {
        for file in resource_files(Some(run_id)) {
            if std::fs::remove_file(&file).is_ok() {
                outcome.files_removed += 1;
            }
        }
    }
    outcome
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
        let mut control = fast.reader::<JointState>(ReaderDepth::Control, 2).unwrap();
        let mut log = fast.reader::<JointState>(ReaderDepth::Log, 2).unwrap();
        for k in 0..10u64 {
            let mut s = JointState {
                dof: 2,
                ..Default::default()
            };
            s.header.tick = k;
            s.q[0] = k as f64;
            let sent = w.publish(s).unwrap();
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
        drop((w, control, log, plant, fast));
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
        let mut r = fast.reader::<JointState>(ReaderDepth::Log, 1).unwrap();
        bad_writer
            .publish(JointState {
                dof: 1,
                ..Default::default()
            })
            .unwrap();
        let mut nan = JointState {
            dof: 1,
            ..Default::default()
        };
        nan.q[0] = f64::NAN;
        good_writer.publish(nan).unwrap();
        good_writer
            .publish(JointState {
                dof: 1,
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
    fn two_runs_do_not_see_each_other() {
        let (a, b) = (run_id(), run_id());
        let _cleanup = (Cleanup(a), Cleanup(b));
        let pa = Endpoint::create(Role::Plant, a).unwrap();
        let fb = Endpoint::create(Role::Fast, b).unwrap();
        let mut w = pa.writer::<JointState>().unwrap();
        let mut r = fb.reader::<JointState>(ReaderDepth::Log, 1).unwrap();
        w.publish(JointState {
            dof: 1,
            ..Default::default()
        })
        .unwrap();
        assert!(r.drain_latest().unwrap().is_none());
        assert_eq!(r.rejects().total(), 0);
    }
}
