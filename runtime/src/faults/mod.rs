//! Fault injection inside the processes and the judgement of a run against the safety contract.
//!
//! The launcher applies the external faults of a plan (kill, restart, pause, cpu load); each
//! process applies the faults that act on what it sends or receives, at the simulated time of
//! the plan, so a lockstep run with faults repeats exactly:
//! - [`link`]: a lossy or late channel, applied where the messages are received;
//! - [`corrupt`]: bad messages, applied where they are sent, so the receivers' validation is what
//!   stops them;
//! - [`local`]: compute delay of a loop, sensor freeze and noise, payload and disturbance steps;
//! - [`frozen`]: the fast loop's frozen-sensor monitor;
//! - [`evaluate`]: what happened around each fault, from the recording and the process
//!   statistics, judged against the contract.

pub mod corrupt;
pub mod evaluate;
pub mod frozen;
pub mod link;
pub mod local;
