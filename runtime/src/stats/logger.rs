//! The logger's results.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the logger saw on one channel.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ChannelCount {
    /// Valid messages received.
    pub received: u64,
    /// Messages the writer sent that the logger never got (queue overflow): sequence gaps.
    pub lost: u64,
    /// Messages rejected by validation.
    pub rejected: u64,
}

/// What the logger leaves for the report (`report.json` → `logger`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggerResults {
    /// Messages written to the recording per channel.
    pub recorded: BTreeMap<String, u64>,
    /// Messages lost by the logger over every channel.
    pub lost_total: u64,
    /// Per channel.
    pub channels: BTreeMap<String, ChannelCount>,
    /// Messages whose log time was raised to the previous one of their channel, so that log
    /// times stay in order per channel (several publishers share heartbeat, loop_stats and
    /// fault, and their messages arrive in arrival order).
    #[serde(default)]
    pub reordered: u64,
}
