//! The wire contract: every message that crosses a process boundary.
//!
//! All payloads are `#[repr(C)]`, fixed-capacity plain data that iceoryx2 can place in shared
//! memory without serialisation. Each carries a [`Header`] with the schema version, the run id,
//! a per-publisher sequence number, the simulated sample time of the data and the monotonic time
//! it was published. Each type has a stable `type_name`, so binaries built separately agree on it.
//!
//! Receivers never trust a payload: [`validate`] checks schema, run id, dof, finiteness and
//! sequence order and returns a typed [`Reject`].

pub mod bytes;
mod messages;
pub mod signals;
pub mod validate;

pub use messages::*;
pub use signals::{Lanes, Signal, LAW_SIGNALS};
pub use validate::{Reject, RejectCounters, Validate};
