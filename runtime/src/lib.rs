//! # Cadence runtime
//!
//! The library every Cadence process links, in parts that import only downward (see
//! `ARCHITECTURE.md` for the picture and the table of allowed directions):
//! - contracts: [`dims`], [`wire`], [`stats`], [`layout`], [`time`], [`rng`], and the plain data
//!   the report and the experiments share: [`figure`], [`samples`], [`section`];
//! - platform: [`channels`] (the only code that knows iceoryx2), [`loops`], [`metrics`], [`rt`],
//!   [`recording`];
//! - config: [`config`], plain data;
//! - math: [`ad`], [`model`], [`control`], plain numbers;
//! - tasks: [`tasks`] (the task interface, the catalog, one task per role), [`sim`] (the closed
//!   loop in one process) and [`harness`] (one task driven from scripted or recorded inputs);
//! - faults: [`faults`], injection applied by the process driver;
//! - shells: [`process`], control and wall-clock shells, one driver, the wiring of each role;
//! - report: [`report`], the run's reports and the fault verdicts;
//! - experiments: [`experiments`], one folder per robot or study (seeds 001–004): its
//!   plug-ins, checks, planning step, report section, commands and benchmarks, registered
//!   in one place (the cart-pole is the example of one brought from outside).

#![warn(missing_docs)]
// Numeric kernels index joints, rows and columns by number, as the equations do.
#![allow(clippy::needless_range_loop)]

pub mod ad;
pub mod bridge;
pub mod channels;
pub mod config;
pub mod control;
pub mod dims;
pub mod experiments;
pub mod faults;
pub mod figure;
pub mod harness;
pub mod layout;
pub mod live;
pub mod loops;
pub mod metrics;
pub mod model;
pub mod process;
pub mod recording;
pub mod report;
pub mod rng;
pub mod rt;
pub mod samples;
pub mod section;
pub mod sim;
pub mod stats;
pub mod tasks;
pub mod time;
pub mod wire;
