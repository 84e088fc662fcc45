//! The names a record gives its coded fields beside their numbers (bits of the flags, states,
//! fault kinds, sources), shared by the value records and the direct ones.

/// Names of the bits of [`state_flags`](crate::wire::state_flags), bit 0 first.
pub const STATE_FLAG_NAMES: [&str; 3] = ["watchdog", "limit", "saturated"];
/// Names of the bits of [`command_flags`](crate::wire::command_flags), bit 0 first.
pub const COMMAND_FLAG_NAMES: [&str; 4] = ["fallback_law", "hold", "sensor_frozen", "startup"];
/// Names of the bits of [`plan_status`](crate::wire::plan_status), bit 0 first.
pub const PLAN_STATUS_NAMES: [&str; 3] = ["fallback", "limit_hit", "hold"];
/// Names of [`process_state`](crate::wire::process_state) values 1, 2, 3.
pub const PROCESS_STATE_NAMES: [&str; 3] = ["ready", "running", "stopping"];
/// Names of [`fault_kind`](crate::wire::fault_kind) values 1..=6.
pub const FAULT_KIND_NAMES: [&str; 6] = [
    "reject",
    "fallback",
    "watchdog",
    "sensor_frozen",
    "injected",
    "peer_absent",
];

/// Names of the [`Role`](crate::wire::Role) codes 1..=7 (a header's `source`).
pub(super) const SOURCE_NAMES: [&str; 7] = [
    "plant", "fast", "slow", "logger", "launcher", "live", "bridge",
];
