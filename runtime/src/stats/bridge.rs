//! The Zenoh bridge's results.

use super::timing::Percentiles;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What one imported channel saw (`report.json` → `bridge.imported.<channel>`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ImportedChannel {
    /// Samples that arrived from Zenoh.
    pub received: u64,
    /// Valid messages published on this host's channel.
    pub delivered: u64,
    /// Rejected messages by reason (`encoding`, `length`, or a validation kind): never
    /// delivered.
    pub rejected: BTreeMap<String, u64>,
    /// Age of a delivered message at delivery (publication on the other host to publication
    /// here, through both bridges), µs: meaningful where both hosts share CLOCK_MONOTONIC (one
    /// machine) or a synchronised clock.
    pub age_us: Percentiles,
}

/// What the bridge leaves for the report (`report.json` → `bridge`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeResults {
    /// Key prefix of the run's channels.
    pub prefix: String,
    /// `peer` or `client`.
    pub mode: String,
    /// Endpoints listened on.
    pub listen: Vec<String>,
    /// Endpoints connected to.
    pub connect: Vec<String>,
    /// Messages sent per exported channel.
    pub exported: BTreeMap<String, u64>,
    /// Per exported channel: its publication on this host to its put on the link, µs (the
    /// exporting bridge's part of the one-way latency).
    pub export_wait_us: BTreeMap<String, Percentiles>,
    /// Messages of exported channels the bridge's own queues lost (a slow bridge loses its own
    /// samples, never a controller's).
    pub lost: u64,
    /// Per imported channel.
    pub imported: BTreeMap<String, ImportedChannel>,
    /// Times the link to the other side went down (connected, then no peer).
    pub link_losses: u64,
}
