//! The batch tools: many runs of a scenario as one study, each run a launcher of its own.
//! [`sweep`] runs a grid of config values × seeds ([`sweep_outputs`] writes its JSON, CSV and box
//! plots, [`sweep_trend`] draws a figure against a swept value), [`compare`] runs seed 000 with
//! and without the sliding mode beside the paper's tables, [`campaign`] runs the fault
//! catalogue; [`shard`] is the one rule by which each is cut into parts that a cluster runs and
//! merged back into exactly the whole, and [`progress`] what they print while they run.

pub mod campaign;
pub mod compare;
pub mod progress;
pub mod shard;
pub mod sweep;
pub mod sweep_outputs;
pub mod sweep_trend;
