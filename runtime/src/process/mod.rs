//! Process shells: one driver ([`driver`]) and the wiring of each role.
//!
//! The driver opens a role's channels and task, announces the process with heartbeats, waits at
//! the start barrier for the run epoch, applies its real-time requests (realtime clock), runs
//! its loop, and on exit writes its typed statistics and histograms into the run directory for
//! the launcher's report. Shells come in two kinds, each trait only what its kind needs: a
//! control shell ([`plant`], [`fast`], [`slow`]; [`control_loop`]) is periodic and
//! lockstep-capable, its inputs rejected and counted; a wall-clock shell ([`logger`], [`live`],
//! [`bridge`]; [`wall_clock`]) runs on the wall clock in both clocks until the launcher says
//! stop. The logger and the live view read the run through one [`tap`] of deep queues. A shell
//! holds only its channels, its task and the faults that act on them: the control policy is
//! the task's.
//!
//! Clocks: in `realtime` every loop sleeps to its absolute releases and reads its inputs by
//! polling latest-value mailboxes at its phase; in `lockstep` the plant is the master and each
//! tick waits (with a timeout) for the inputs stamped with that tick ([`lockstep`]), following
//! the rule of [`crate::sim`], so the result is bit-identical to the in-process run.

pub mod bridge;
pub mod control_loop;
pub mod driver;
pub mod fast;
mod launched_faults;
pub mod live;
pub mod lockstep;
pub mod logger;
pub mod outputs;
pub mod plant;
mod recorder_pace;
mod session;
pub mod slow;
pub mod tap;
pub mod wall_clock;

pub use session::{
    install_signal_handlers, stop_signal_name, stop_signalled, ProcessArgs, Session,
};

use crate::channels::ChannelError;
use crate::config::ConfigError;
use crate::wire::Role;

/// Why a process stopped with an error.
#[derive(Debug, thiserror::Error)]
pub enum ProcessError {
    /// The scenario did not load, or its tasks could not be built.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// A channel operation failed.
    #[error(transparent)]
    Channel(#[from] ChannelError),
    /// No start command from the launcher in time.
    #[error("{role}: no start command from the launcher within {waited_ms} ms")]
    StartTimeout {
        /// This process.
        role: Role,
        /// How long it waited.
        waited_ms: u64,
    },
    /// Writing a file of the run failed.
    #[error("{role}: cannot write {path}: {reason}")]
    Io {
        /// This process.
        role: Role,
        /// File.
        path: String,
        /// OS reason.
        reason: String,
    },
    /// The plant's state diverged.
    #[error("plant: {0}")]
    Diverged(#[from] crate::tasks::Diverged),
    /// The Zenoh bridge failed (an endpoint taken, a declaration refused).
    #[error("bridge: {0}")]
    Bridge(#[from] crate::bridge::BridgeError),
    /// The live view's server failed (its port taken, its address not this machine's).
    #[error("live: {reason}")]
    Live {
        /// What failed.
        reason: String,
    },
    /// A stop was requested (signal or launcher) before the run ended.
    #[error("{role}: stopped on request before the end of the run")]
    Stopped {
        /// This process.
        role: Role,
    },
}

/// Run the process of the control shell `S` (plant, fast, slow) to completion. Each binary in
/// `processes/` names its own shell, so it links only its own code: the control processes
/// carry no live-view server (with mlockall, every page a binary maps is resident).
pub fn run_control<S: control_loop::ControlShell>(
    args: &ProcessArgs,
    catalog: crate::tasks::Catalog,
) -> Result<(), ProcessError> {
    let mut session = open(S::ROLE, args, catalog)?;
    control_loop::run::<S>(&mut session)
}

/// Run the process of the wall-clock shell `S` (logger, live view, bridge) to completion.
pub fn run_wall_clock<S: wall_clock::WallClockShell>(
    args: &ProcessArgs,
    catalog: crate::tasks::Catalog,
) -> Result<(), ProcessError> {
    let mut session = open(S::ROLE, args, catalog)?;
    wall_clock::run::<S>(&mut session)
}

fn open(
    role: Role,
    args: &ProcessArgs,
    catalog: crate::tasks::Catalog,
) -> Result<Session, ProcessError> {
    install_signal_handlers();
    crate::channels::quiet_iceoryx_logging();
    Session::open(role, args, catalog)
}
