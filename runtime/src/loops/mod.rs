//! The periodic loop: absolute release times, per-cycle accounting, no drift.
//!
//! A loop with period P and phase φ is released at `r_k = epoch + φ + k·P` on CLOCK_MONOTONIC.
//! Each cycle records wake-up latency (wake − r_k), compute time (end − start), response time
//! (end − r_k) and the age of its newest input. A cycle whose response exceeds the deadline D is
//! a deadline miss; one that ends past `r_{k+1}` is an overrun: the loop skips to the first
//! release after its end (counting the skipped releases) and never drifts.

mod accounting;
mod periodic;
mod schedule;

pub use accounting::{CycleTimes, CycleVerdict, LoopMetrics, LoopSummary};
pub use periodic::{PeriodicLoop, Release};
pub use schedule::ReleaseSchedule;
