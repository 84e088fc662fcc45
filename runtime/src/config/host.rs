//! The sections about the host and the run rather than the controller: `[logger]`,
//! `[realtime]`, `[lockstep]`, and the operating `[constraints]` the report counts.

use super::error::{check_vec, invalid, ConfigError};
use super::timing::LoopTiming;
use serde::{Deserialize, Serialize};

/// `[constraints]`: per joint, |q| ≤ q_max, |q̇| ≤ qd_max, |v| ≤ v_max (v the commanded
/// acceleration of the decoupled double integrators).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ConstraintsSection {
    /// Position bound, rad.
    pub q_max: Vec<f64>,
    /// Velocity bound, rad/s.
    pub qd_max: Vec<f64>,
    /// Acceleration-input bound, rad/s².
    pub v_max: Vec<f64>,
}

impl ConstraintsSection {
    /// Check the bounds for `n` joints.
    pub fn validate(&self, n: usize) -> Result<(), ConfigError> {
        check_vec("constraints.q_max", &self.q_max, n, |v| v > 0.0, "> 0")?;
        check_vec("constraints.qd_max", &self.qd_max, n, |v| v > 0.0, "> 0")?;
        check_vec("constraints.v_max", &self.v_max, n, |v| v > 0.0, "> 0")
    }
}

/// How the recording's MCAP chunks are compressed (`logger.compression`).
///
/// The choice trades the logger's CPU against the file's size; every MCAP reader reads all
/// three. Measured on the default scenario (`scripts/bench --only logger_compression`, the
/// table in `docs/observability.md`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, Serialize, Deserialize)]
#[serde(rename_all = "lowercase")]
pub enum ChunkCompression {
    /// zstd at level 1: the smallest files.
    #[default]
    Zstd,
    /// LZ4 (frame format): larger files than zstd; measured here, about as much of the
    /// logger's work.
    Lz4,
    /// Uncompressed chunks: the least CPU, the largest files.
    None,
}

impl ChunkCompression {
    /// The name MCAP gives it (and the report prints); `none` for uncompressed chunks.
    pub fn name(self) -> &'static str {
        match self {
            ChunkCompression::Zstd => "zstd",
            ChunkCompression::Lz4 => "lz4",
            ChunkCompression::None => "none",
        }
    }
}

/// `[logger]`
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoggerSection {
    /// Timing and placement (the file has its keys at the section's top level).
    pub timing: LoopTiming,
    /// Chunk compression of the recording: `zstd` (default), `lz4` or `none`.
    #[serde(default)]
    pub compression: ChunkCompression,
}

impl Default for LoggerSection {
    fn default() -> Self {
        LoggerSection {
            timing: LoopTiming {
                period_us: 10_000,
                phase_us: 0,
                deadline_us: None,
                core: None,
                priority: None,
            },
            compression: ChunkCompression::default(),
        }
    }
}

/// `[live]`: the live view, a process that serves the run to Foxglove over its WebSocket
/// protocol while it goes. Off unless `port` is set (`scripts/run --live PORT`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LiveSection {
    /// Timing and placement (the file has its keys at the section's top level): how often the
    /// 3D scene is sent and the queues are forwarded (default every 20 ms, on core 1).
    #[serde(default = "default_live_timing")]
    pub timing: LoopTiming,
    /// TCP port of the WebSocket server; 0: no live view.
    #[serde(default)]
    pub port: u16,
    /// Address the server binds to: the loopback interface unless a user says otherwise.
    #[serde(default = "default_live_bind")]
    pub bind: String,
    /// Most messages per second forwarded per channel (the 1 kHz ones are decimated by
    /// simulated time; a viewer needs no more, and every encoded message costs the machine
    /// CPU the loops share); 0: every message.
    #[serde(default = "default_live_rate")]
    pub rate_hz: f64,
}

fn default_live_rate() -> f64 {
    100.0
}

fn default_live_bind() -> String {
    "127.0.0.1".into()
}

fn default_live_timing() -> LoopTiming {
    LoopTiming {
        period_us: 20_000,
        phase_us: 0,
        deadline_us: None,
        core: Some(1),
        priority: None,
    }
}

impl Default for LiveSection {
    fn default() -> Self {
        LiveSection {
            timing: default_live_timing(),
            port: 0,
            bind: default_live_bind(),
            rate_hz: default_live_rate(),
        }
    }
}

impl LiveSection {
    /// Whether the run starts a live view.
    pub fn enabled(&self) -> bool {
        self.port != 0
    }

    /// Check the timing and the bind address.
    pub fn validate(&self) -> Result<(), ConfigError> {
        self.timing.validate("live")?;
        if !(self.rate_hz.is_finite() && self.rate_hz >= 0.0) {
            return Err(invalid(
                "live.rate_hz",
                self.rate_hz,
                "messages per second per channel, ≥ 0 (0: every message)",
            ));
        }
        if self.bind.parse::<std::net::IpAddr>().is_err() {
            return Err(invalid(
                "live.bind",
                &self.bind,
                "an IP address (127.0.0.1 for this machine only, 0.0.0.0 for every interface)",
            ));
        }
        Ok(())
    }
}

/// `[realtime]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RealtimeSection {
    /// Ask for SCHED_FIFO at each loop's `priority`.
    #[serde(default = "yes")]
    pub sched_fifo: bool,
    /// Ask for mlockall.
    #[serde(default = "yes")]
    pub mlockall: bool,
    /// Hold /dev/cpu_dma_latency at 0.
    #[serde(default = "yes")]
    pub cpu_dma_latency: bool,
    /// Busy-spin before each release, µs (0: sleep only).
    #[serde(default)]
    pub spin_us: u64,
    /// Timer slack, ns.
    #[serde(default = "one")]
    pub timer_slack_ns: u64,
}

fn yes() -> bool {
    true
}
fn one() -> u64 {
    1
}

impl Default for RealtimeSection {
    fn default() -> Self {
        RealtimeSection {
            sched_fifo: true,
            mlockall: true,
            cpu_dma_latency: true,
            spin_us: 0,
            timer_slack_ns: 1,
        }
    }
}

/// `[lockstep]`
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LockstepSection {
    /// How long a tick waits for an input before the peer is declared absent, ms (wall clock).
    #[serde(default = "default_timeout_ms")]
    pub timeout_ms: u64,
    /// Pin each process to its loop's `core` in lockstep too (affinity only: no SCHED_FIFO, no
    /// memory locking). The placement puts the processes that alternate on one core (plant and
    /// fast loop), so a wait hands the core straight to the peer it waits for; off, the
    /// scheduler places them and a wait spins before it yields.
    #[serde(default = "default_pin")]
    pub pin: bool,
}

fn default_timeout_ms() -> u64 {
    3000
}

fn default_pin() -> bool {
    true
}

impl Default for LockstepSection {
    fn default() -> Self {
        LockstepSection {
            timeout_ms: default_timeout_ms(),
            pin: default_pin(),
        }
    }
}

impl LockstepSection {
    /// Check the section.
    pub fn validate(&self) -> Result<(), ConfigError> {
        if self.timeout_ms == 0 {
            return Err(invalid("lockstep.timeout_ms", 0, "must be > 0"));
        }
        Ok(())
    }
}
