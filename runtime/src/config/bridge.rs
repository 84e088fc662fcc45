//! `[bridge]`: the Zenoh bridge, a process beside the logger that carries named channels of
//! the run to other hosts (`export`) and brings theirs in (`import`). Off unless a channel is
//! named. The 1 kHz loop plant ↔ fast never crosses: `command` is never imported, and a split
//! run keeps the plant and the fast loop on one host (the launcher's rule on `--roles`).

use super::error::{invalid, ConfigError};
use super::timing::LoopTiming;
use serde::{Deserialize, Serialize};

/// The channels of a run, as `channels::CHANNELS` names them (config is plain data
/// and does not depend on the channels; a test keeps the two lists equal).
pub const BRIDGE_CHANNELS: [&str; 8] = [
    "state",
    "command",
    "telemetry",
    "plan",
    "loop_stats",
    "heartbeat",
    "fault",
    "lifecycle",
];

/// The channels every process writes: the only ones a host may both export and import (the
/// bridge never sends back what it brought in).
pub const EVERY_WRITER: [&str; 3] = ["loop_stats", "heartbeat", "fault"];

/// How the bridge joins Zenoh.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BridgeMode {
    /// A peer: listens on `listen` and connects to `connect`, directly to the other bridge.
    Peer,
    /// A client: connects to a Zenoh router (or a peer) at `connect`.
    Client,
}

impl BridgeMode {
    /// The name Zenoh's configuration uses.
    pub fn name(self) -> &'static str {
        match self {
            BridgeMode::Peer => "peer",
            BridgeMode::Client => "client",
        }
    }
}

/// `[bridge]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BridgeSection {
    /// Timing and placement (the file has its keys at the section's top level): how often the
    /// bridge polls its queues and Zenoh's (default every 100 µs at SCHED_FIFO 60, on core 1, beside the slow
    /// loop: never on the 1 kHz core).
    #[serde(default = "default_bridge_timing")]
    pub timing: LoopTiming,
    /// `peer` (default) or `client`.
    #[serde(default = "default_mode")]
    pub mode: BridgeMode,
    /// Zenoh endpoints to listen on, `tcp/ADDR:PORT` (only the TCP transport is built in).
    #[serde(default)]
    pub listen: Vec<String>,
    /// Zenoh endpoints to connect to, `tcp/ADDR:PORT`.
    #[serde(default)]
    pub connect: Vec<String>,
    /// Key prefix: channel `c` travels on `<prefix>/c` (and as JSON on `<prefix>/json/c`).
    /// Empty: `cadence/<scenario name>`.
    #[serde(default)]
    pub prefix: String,
    /// Channels carried out of this host.
    #[serde(default)]
    pub export: Vec<String>,
    /// Channels brought into this host (validated like a local message before delivery).
    #[serde(default)]
    pub import: Vec<String>,
    /// Also publish every exported message as JSON on `<prefix>/json/<channel>`, for
    /// dashboards in any language.
    #[serde(default)]
    pub json: bool,
    /// Zenoh's multicast scouting and gossip (off: the bridge talks only to the endpoints it is
    /// given).
    #[serde(default)]
    pub scouting: bool,
    /// How far this host's wall clock is off the other side's, µs (0: the hosts keep their
    /// wall clocks in step, with NTP or PTP). The run epoch that comes in with the start is
    /// re-expressed on this host's clock through the wall clock, shifted by this much: a test
    /// sets it to stand for a host whose clock disagrees. Within ±1 h.
    #[serde(default)]
    pub clock_offset_us: i64,
}

/// The largest `clock_offset_us` taken: an hour.
pub const MAX_CLOCK_OFFSET_US: i64 = 3_600_000_000;

fn default_mode() -> BridgeMode {
    BridgeMode::Peer
}

fn default_bridge_timing() -> LoopTiming {
    // Every 100 µs at SCHED_FIFO 60 (below the slow loop's 70, above the logger): each hop
    // waits at most one period; measured in docs/distributed.md. 50 µs into the period, so
    // that the poll after a tick comes after the plant's publication of it, not just before.
    LoopTiming {
        period_us: 100,
        phase_us: 50,
        deadline_us: None,
        core: Some(1),
        priority: Some(60),
    }
}

impl Default for BridgeSection {
    fn default() -> Self {
        BridgeSection {
            timing: default_bridge_timing(),
            mode: default_mode(),
            listen: Vec::new(),
            connect: Vec::new(),
            prefix: String::new(),
            export: Vec::new(),
            import: Vec::new(),
            json: false,
            scouting: false,
            clock_offset_us: 0,
        }
    }
}

/// The prefix of a scenario without one: `cadence/<name>`, the name's characters that a key
/// expression cannot hold (`/ * $ # ? ` and white space) replaced by `_`.
pub fn default_prefix(scenario_name: &str) -> String {
    let name: String = scenario_name
        .chars()
        .map(|c| {
            if c.is_whitespace() || "/*$#?".contains(c) {
                '_'
            } else {
                c
            }
        })
        .collect();
    format!("cadence/{name}")
}

/// Why `prefix` is not a key expression a bridge can publish under, if it is not.
fn prefix_problem(prefix: &str) -> Option<&'static str> {
    if prefix.starts_with('/') || prefix.ends_with('/') {
        return Some("must not start or end with '/'");
    }
    if prefix.split('/').any(|chunk| chunk.is_empty()) {
        return Some("must not hold an empty chunk ('//')");
    }
    if prefix
        .chars()
        .any(|c| "*$#?".contains(c) || c.is_whitespace())
    {
        return Some("must not hold '*', '$', '#', '?' or white space (a key, not a pattern)");
    }
    None
}

/// Why `endpoint` is not a TCP endpoint `tcp/HOST:PORT`, if it is not.
fn endpoint_problem(endpoint: &str) -> Option<&'static str> {
    let Some(addr) = endpoint.strip_prefix("tcp/") else {
        return Some("must be tcp/HOST:PORT (the bridge is built with Zenoh's TCP transport only)");
    };
    let addr = addr.split('#').next().unwrap_or(addr);
    let Some((host, port)) = addr.rsplit_once(':') else {
        return Some("must be tcp/HOST:PORT");
    };
    if host.is_empty() || port.parse::<u16>().is_err() {
        return Some("must be tcp/HOST:PORT with a port in 0..=65535");
    }
    None
}

impl BridgeSection {
    /// Whether the run starts a bridge: some channel is exported or imported.
    pub fn enabled(&self) -> bool {
        !self.export.is_empty() || !self.import.is_empty()
    }

    /// The key prefix for a scenario named `scenario_name`.
    pub fn prefix_for(&self, scenario_name: &str) -> String {
        if self.prefix.is_empty() {
            default_prefix(scenario_name)
        } else {
            self.prefix.clone()
        }
    }

    /// Check the section on its own (the roles a host runs are the launcher's to check).
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate("bridge")?;
        if self.clock_offset_us.abs() > MAX_CLOCK_OFFSET_US {
            return Err(invalid(
                "bridge.clock_offset_us",
                self.clock_offset_us,
                "must be within ±3600000000 (an hour)",
            ));
        }
        for (field, list) in [
            ("bridge.listen", &self.listen),
            ("bridge.connect", &self.connect),
        ] {
            for e in list {
                if let Some(why) = endpoint_problem(e) {
                    return Err(invalid(field, e, why));
                }
            }
        }
        if !self.prefix.is_empty() {
            if let Some(why) = prefix_problem(&self.prefix) {
                return Err(invalid("bridge.prefix", &self.prefix, why));
            }
        }
        for (field, list) in [
            ("bridge.export", &self.export),
            ("bridge.import", &self.import),
        ] {
            for (i, c) in list.iter().enumerate() {
                if !BRIDGE_CHANNELS.contains(&c.as_str()) {
                    return Err(invalid(
                        format!("{field}[{i}]"),
                        c,
                        format!(
                            "not a channel; the channels: {}",
                            BRIDGE_CHANNELS.join(", ")
                        ),
                    ));
                }
                if list[..i].contains(c) {
                    return Err(invalid(format!("{field}[{i}]"), c, "named twice"));
                }
            }
        }
        if let Some(c) = self
            .import
            .iter()
            .find(|c| self.export.contains(c) && !EVERY_WRITER.contains(&c.as_str()))
        {
            return Err(invalid(
                "bridge.import",
                c,
                "also exported: a channel with one writer crosses one way (its writer's host \
                 exports it); only heartbeat, loop_stats and fault go both ways",
            ));
        }
        if self.import.iter().any(|c| c == "command") {
            return Err(invalid(
                "bridge.import",
                "command",
                "the 1 kHz command stays beside the plant: the fast loop runs on the plant's host",
            ));
        }
        if !self.enabled() {
            return Ok(());
        }
        match self.mode {
            BridgeMode::Client if self.connect.is_empty() => Err(invalid(
                "bridge.connect",
                &self.connect,
                "a client needs an endpoint to connect to",
            )),
            BridgeMode::Peer
                if self.listen.is_empty() && self.connect.is_empty() && !self.scouting =>
            {
                Err(invalid(
                    "bridge.listen",
                    &self.listen,
                    "a peer without scouting needs an endpoint to listen on or connect to",
                ))
            }
            _ => Ok(()),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn section(export: &[&str], import: &[&str]) -> BridgeSection {
        BridgeSection {
            listen: vec!["tcp/127.0.0.1:7447".into()],
            export: export.iter().map(|s| s.to_string()).collect(),
            import: import.iter().map(|s| s.to_string()).collect(),
            ..Default::default()
        }
    }

    fn field_of(e: ConfigError) -> String {
        match e {
            ConfigError::Invalid { field, .. } => field,
            e => panic!("not an invalid field: {e}"),
        }
    }

    #[test]
    fn a_bridge_with_no_channel_is_off_and_one_with_a_channel_is_checked() {
        assert!(!BridgeSection::default().enabled());
        assert!(BridgeSection::default().validate().is_ok());
        assert!(section(&["state", "heartbeat"], &["plan"])
            .validate()
            .is_ok());
        let s = BridgeSection {
            export: vec!["state".into()],
            ..Default::default()
        };
        assert_eq!(field_of(s.validate().unwrap_err()), "bridge.listen");
    }

    #[test]
    fn a_clock_offset_beyond_an_hour_is_refused() {
        let mut s = section(&["state"], &[]);
        s.clock_offset_us = -MAX_CLOCK_OFFSET_US;
        assert!(s.validate().is_ok());
        s.clock_offset_us = MAX_CLOCK_OFFSET_US + 1;
        let e = s.validate().unwrap_err();
        assert!(e.to_string().contains("3600000001"), "{e}");
        assert_eq!(field_of(e), "bridge.clock_offset_us");
    }

    #[test]
    fn bad_channels_are_named_with_their_index() {
        let e = section(&["state", "stat"], &[]).validate().unwrap_err();
        assert!(e.to_string().contains("bridge.export[1]"), "{e}");
        assert!(e.to_string().contains("stat"), "{e}");
        let e = section(&["state", "state"], &[]).validate().unwrap_err();
        assert!(e.to_string().contains("named twice"), "{e}");
        let e = section(&["plan"], &["plan"]).validate().unwrap_err();
        assert!(e.to_string().contains("crosses one way"), "{e}");
        assert!(section(&["heartbeat"], &["heartbeat"]).validate().is_ok());
        let e = section(&[], &["command"]).validate().unwrap_err();
        assert!(e.to_string().contains("beside the plant"), "{e}");
    }

    #[test]
    fn endpoints_must_be_tcp_with_a_port() {
        for bad in [
            "udp/127.0.0.1:7447",
            "tcp/127.0.0.1",
            "tcp/:7447",
            "tcp/h:99999",
        ] {
            let s = BridgeSection {
                connect: vec![bad.into()],
                ..section(&["state"], &[])
            };
            assert_eq!(
                field_of(s.validate().unwrap_err()),
                "bridge.connect",
                "{bad}"
            );
        }
        let s = BridgeSection {
            mode: BridgeMode::Client,
            listen: vec![],
            ..section(&["state"], &[])
        };
        assert_eq!(field_of(s.validate().unwrap_err()), "bridge.connect");
    }

    #[test]
    fn the_prefix_is_a_key_and_defaults_to_the_scenario_name() {
        assert_eq!(
            default_prefix("seed000 mpc/ism*"),
            "cadence/seed000_mpc_ism_"
        );
        assert_eq!(
            BridgeSection::default().prefix_for("seed000"),
            "cadence/seed000"
        );
        for bad in ["/a", "a/", "a//b", "a/*", "a b", "a/$x"] {
            let s = BridgeSection {
                prefix: bad.into(),
                ..section(&["state"], &[])
            };
            assert_eq!(
                field_of(s.validate().unwrap_err()),
                "bridge.prefix",
                "{bad}"
            );
        }
    }
}
