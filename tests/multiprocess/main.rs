//! Multi-process tests: whole runs through the launcher, as a user starts them, one module
//! per subject (`lifecycle`, `identity`, `reports`, `recording`, `commands`, `seeds`, and the
//! command line's refusals in `cli`), one test binary.
//!
//! Every test owns a [`RunGuard`]: when it is dropped (also on a failed assertion) it kills the
//! launcher and every process listed in the run's `pids.json` by PID, and removes the run's
//! shared memory.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

#[path = "../common/mod.rs"]
mod common;

mod cli;
mod commands;
mod identity;
mod lifecycle;
mod recording;
mod reports;
mod seeds;
