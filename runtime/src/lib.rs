//! # Cadence runtime
//!
//! The library every Cadence process links: the wire contract and its channels (the only code
//! that knows iceoryx2), clocks and the self-measuring periodic loop, latency histograms,
//! scenario configuration, robot models, control laws, transport-free tasks, the process shells
//! that wrap a task with channels and a clock, and the run report.
//!
//! See `ARCHITECTURE.md` at the repository root for the processes, channels and rates.

#![warn(missing_docs)]
// Numeric kernels index joints, rows and columns by number, as the equations do.
#![allow(clippy::needless_range_loop)]

pub mod channels;
pub mod config;
pub mod control;
pub mod faults;
pub mod loops;
pub mod metrics;
pub mod model;
pub mod process;
pub mod recording;
pub mod report;
pub mod rng;
pub mod rt;
pub mod sim;
pub mod tasks;
pub mod time;
pub mod wire;
