//! A run's recorded signals as plain time series: what the fault judgement, the report's plots
//! and an experiment's report section read. The recording (`crate::recording`) reads them from
//! the log; whoever reads them needs nothing of the log's format.

use std::collections::BTreeMap;

/// One measured state.
#[derive(Debug, Clone, PartialEq)]
pub struct StateSample {
    /// Simulated time, s.
    pub t: f64,
    /// Positions.
    pub q: Vec<f64>,
    /// Velocities.
    pub qd: Vec<f64>,
    /// Applied torque over the previous period.
    pub tau: Vec<f64>,
    /// [`crate::wire::state_flags`] bits.
    pub flags: u32,
}

/// One fast-loop cycle.
#[derive(Debug, Clone, PartialEq)]
pub struct TelemetrySample {
    /// Simulated time of the state it acted on, s.
    pub t: f64,
    /// [`crate::wire::command_flags`] bits.
    pub flags: u32,
    /// Reference followed.
    pub q_ref: Vec<f64>,
    /// Commanded acceleration v.
    pub v: Vec<f64>,
    /// v with the switching term replaced by its equivalent control (empty in an older
    /// recording).
    pub v_eq: Vec<f64>,
    /// The law's own signals, by the names it gave them (`sigma`, `u_ism`, ...).
    pub signals: BTreeMap<String, Vec<f64>>,
}

impl TelemetrySample {
    /// The law's signal `name`, if the record has it.
    pub fn signal(&self, name: &str) -> Option<&[f64]> {
        self.signals.get(name).map(Vec::as_slice)
    }
}

/// One plan.
#[derive(Debug, Clone, PartialEq)]
pub struct PlanSample {
    /// Simulated time it was planned from, s.
    pub t: f64,
    /// [`crate::wire::plan_status`] bits.
    pub status: u32,
    /// Solver iterations.
    pub iterations: u32,
    /// First planned input per joint (u_MPC).
    pub u0: Vec<f64>,
    /// When it was published, s after the epoch.
    pub publish_s: f64,
    /// How long it took to compute, µs.
    pub solve_us: f64,
}
