//! The timing records: percentiles of a histogram, a loop's totals, the real-time grants.

use serde::{Deserialize, Serialize};

/// Percentiles of a histogram, µs.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Percentiles {
    /// Median.
    pub p50: f64,
    /// 90th percentile.
    pub p90: f64,
    /// 99th percentile.
    pub p99: f64,
    /// 99.9th percentile.
    pub p999: f64,
    /// Largest value.
    pub max: f64,
    /// Mean.
    pub mean: f64,
    /// Smallest value.
    pub min: f64,
    /// Standard deviation.
    pub std: f64,
    /// Values recorded.
    pub count: u64,
}

/// A loop's totals and percentiles.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LoopSummary {
    /// Period, µs.
    pub period_us: f64,
    /// Deadline, µs.
    pub deadline_us: f64,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles with response > deadline.
    pub deadline_misses: u64,
    /// Cycles that ended past the next release.
    pub overruns: u64,
    /// Releases skipped after overruns.
    pub skipped_releases: u64,
    /// Wake-up latency.
    pub wakeup_latency_us: Percentiles,
    /// Compute time.
    pub compute_us: Percentiles,
    /// Response time.
    pub response_us: Percentiles,
    /// Age of the newest primary input.
    pub input_age_us: Percentiles,
}

/// The outcome of one real-time request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(tag = "status", rename_all = "snake_case")]
pub enum Grant {
    /// Not asked for.
    NotRequested,
    /// Granted.
    Granted,
    /// Refused by the OS.
    Refused {
        /// errno.
        errno: i32,
        /// The OS's message.
        error: String,
    },
}

impl Grant {
    /// True when granted.
    pub fn granted(&self) -> bool {
        matches!(self, Grant::Granted)
    }
}

/// What was granted, per request.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RtGrants {
    /// SCHED_FIFO.
    pub sched_fifo: Grant,
    /// Priority asked for, if any.
    #[serde(deserialize_with = "super::present")]
    pub priority: Option<i32>,
    /// mlockall.
    pub mlockall: Grant,
    /// Core pinning.
    pub pinned: Grant,
    /// Core asked for, if any.
    #[serde(deserialize_with = "super::present")]
    pub core: Option<usize>,
    /// /dev/cpu_dma_latency held at 0.
    pub cpu_dma_latency: Grant,
    /// Timer slack.
    pub timer_slack: Grant,
    /// A time slice of the normal policy (`sched_setattr`'s `sched_runtime`; kernels before
    /// 6.12 accept and ignore it).
    #[serde(default = "not_requested")]
    pub time_slice: Grant,
}

fn not_requested() -> Grant {
    Grant::NotRequested
}

impl RtGrants {
    /// Scheduling policy in effect, as the report names it.
    pub fn policy(&self) -> &'static str {
        if self.sched_fifo.granted() {
            "SCHED_FIFO"
        } else {
            "SCHED_OTHER"
        }
    }

    /// One line per refused request, for a loud warning.
    pub fn refusals(&self) -> Vec<String> {
        let mut out = Vec::new();
        for (what, g) in [
            ("SCHED_FIFO", &self.sched_fifo),
            ("mlockall", &self.mlockall),
            ("core pinning", &self.pinned),
            ("/dev/cpu_dma_latency", &self.cpu_dma_latency),
            ("timer slack", &self.timer_slack),
            ("time slice", &self.time_slice),
        ] {
            if let Grant::Refused { errno, error } = g {
                out.push(format!("{what} refused (errno {errno}: {error})"));
            }
        }
        out
    }

    /// The grant of one request by its report name (`sched_fifo`, `mlockall`,
    /// `cpu_dma_latency`, `pinned`, `timer_slack`).
    pub fn by_name(&self, name: &str) -> Option<&Grant> {
        Some(match name {
            "sched_fifo" => &self.sched_fifo,
            "mlockall" => &self.mlockall,
            "cpu_dma_latency" => &self.cpu_dma_latency,
            "pinned" => &self.pinned,
            "timer_slack" => &self.timer_slack,
            _ => return None,
        })
    }
}
