//! The slow loop's results.

use super::{LinkCounters, Percentiles};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The terminal level ρ of one joint's MPC and which bound set it.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TerminalLevel {
    /// ρ: the minimum of the three.
    pub rho: f64,
    /// The level the input bound allows.
    pub by_input: f64,
    /// The level the position bound allows.
    pub by_q: f64,
    /// The level the velocity bound allows.
    pub by_qd: f64,
}

/// Solver iterations per joint solve.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct IterationStats {
    /// Mean.
    pub mean: f64,
    /// Most.
    pub max: u32,
}

/// What the MPC did over the run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct MpcReport {
    /// Compute time of one plan (every joint), µs.
    pub solve_us: Percentiles,
    /// Interior-point iterations per joint solve (0 on the unconstrained path).
    pub iterations: IterationStats,
    /// Joint solves per solver outcome.
    pub status: BTreeMap<String, u64>,
    /// Plans with at least one joint on the fallback law.
    pub fallback_plans: u64,
    /// Joint solves.
    pub solves: u64,
    /// Joint solves answered by the unconstrained minimiser (it kept every constraint).
    #[serde(default)]
    pub unconstrained_solves: u64,
    /// Joint solves that ran Clarabel's interior-point method.
    #[serde(default)]
    pub interior_point_solves: u64,
    /// Of those, the ones whose answer was refined on its active set to a verified KKT point
    /// (the optimum to rounding); the others keep Clarabel's answer (fallback plans included).
    #[serde(default)]
    pub polished_solves: u64,
    /// Terminal level per joint.
    pub terminal_level: Vec<TerminalLevel>,
}

/// What the slow loop leaves for the report (`report.json` → `slow`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SlowResults {
    /// The planner that ran (its registry name).
    pub planner: String,
    /// What the state link's faults did.
    pub state_link: LinkCounters,
    /// Plans sent corrupted on purpose.
    pub plan_corrupted_sent: u64,
    /// Cycles that carried a compute-delay fault.
    pub delayed_cycles: u64,
    /// Cycles that published no plan because a delayed solve was still running (lockstep).
    pub busy_cycles: u64,
    /// Late plans not published because a fresh one came out in the same cycle (lockstep).
    pub superseded_plans: u64,
    /// Plans computed.
    pub plans_published: u64,
    /// The MPC's account, for an MPC planner.
    #[serde(deserialize_with = "super::present")]
    pub mpc: Option<MpcReport>,
    /// Cycles with no new state to plan from.
    pub cycles_without_state: u64,
}
