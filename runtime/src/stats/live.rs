//! The live view's results.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// What the live view leaves for the report (`report.json` → `live`).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveResults {
    /// Where it served: `ws://ADDR:PORT`.
    pub url: String,
    /// Messages received per channel.
    pub received: BTreeMap<String, u64>,
    /// Messages forwarded per topic (a channel's message counts when a client subscribed to
    /// it; the 3D scene's `/tf` and `/scene` count each frame sent).
    pub forwarded: BTreeMap<String, u64>,
    /// Messages the live view's queues lost (a slow live view loses its own samples, never a
    /// controller's).
    pub lost: u64,
    /// Messages left out by `live.rate_hz` (subscribed, but more often than the rate).
    pub decimated: u64,
    /// Whether it had a 3D scene of the robot (a serial chain), and why not otherwise.
    pub scene: String,
}
