//! Fault injection: what the process driver applies, at the plan's simulated times, so that a
//! lockstep run with faults repeats exactly. Tasks never see it.
//!
//! The launcher applies the external faults of a plan (kill, restart, pause, cpu load); each
//! process's driver applies the faults that act on what it sends or receives:
//! - [`link`]: a lossy or late channel, applied where the messages are received;
//! - [`corrupt`]: bad messages, applied where they are sent, so the receivers' validation is what
//!   stops them;
//! - [`local`]: compute delay of a loop, sensor freeze and noise, payload and disturbance steps;
//! - [`late_solve`]: the lockstep emulation of a delayed solve of the slow loop.
//!
//! How each fault is judged against the safety contract is the report's part
//! (`cadence::report::verdicts`).

pub mod corrupt;
pub mod late_solve;
pub mod link;
pub mod local;
