//! # Cadence runtime
//!
//! The library every Cadence process links, in parts that import only downward (see
//! `ARCHITECTURE.md` for the picture and the table of allowed directions):
//! - contracts: [`dims`], [`wire`], [`stats`], [`layout`], [`time`], [`rng`];
//! - platform: [`channels`] (the only code that knows iceoryx2), [`loops`], [`metrics`], [`rt`],
//!   [`recording`];
//! - config: [`config`], plain data;
//! - math: [`ad`], [`model`], [`control`], plain numbers;
//! - tasks: [`tasks`] (the task interface, the registry, one task per role) and [`sim`];
//! - faults: [`faults`], injection applied by the process driver;
//! - shells: [`process`], one driver and the wiring of each role;
//! - report: [`report`], the run's reports and the fault verdicts.

#![warn(missing_docs)]
// Numeric kernels index joints, rows and columns by number, as the equations do.
#![allow(clippy::needless_range_loop)]

pub mod ad;
pub mod bridge;
pub mod channels;
pub mod config;
pub mod control;
pub mod dims;
pub mod faults;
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
pub mod sim;
pub mod stats;
pub mod tasks;
pub mod time;
pub mod wire;
