//! The whole closed loop in one process, without IPC: the lockstep rule applied directly, to
//! the same tasks the processes run.
//!
//! The rule (the same one the lockstep processes follow): at tick k the plant's state x_k is
//! read by the slow loop when k is a multiple of the slow ratio (its plan is offered to the fast
//! loop at the same tick), then by the fast loop, whose command the plant is offered and, if it
//! accepts it, holds over [t_k, t_{k+1}]. States 0..=K are produced, K = duration / plant
//! period.

use crate::config::{ClockMode, ConfigError, Scenario};
use crate::stats::{EnergyReport, MpcReport, PlantCounters, TrackingSummary, Violations};
use crate::tasks::{Catalog, Diverged, FastTask, PlantTask, Setup, SlowTask};
use crate::wire::{JointCommand, JointState, Telemetry};
use serde::Serialize;

/// What a closed-loop run produced: enough to compare two runs bit for bit.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SimOutcome {
    /// Last tick integrated.
    pub ticks: u64,
    /// Final positions.
    pub final_q: Vec<f64>,
    /// Final velocities.
    pub final_qd: Vec<f64>,
    /// Fingerprint of every plant state (see [`PlantTask::trajectory_hash`]).
    pub trajectory_hash: u64,
    /// Tracking statistics of the fast loop (control effort included).
    pub tracking: TrackingSummary,
    /// Fast-loop cycles on the fallback law.
    pub fallback_cycles: u64,
    /// Plans produced by the slow loop.
    pub plans: u64,
    /// The plant's counters.
    pub plant: PlantCounters,
    /// Constraint violations.
    pub violations: Violations,
    /// The MPC's account, if the slow loop runs one.
    pub mpc: Option<MpcReport>,
    /// The plant's energy books at the end.
    pub energy: EnergyReport,
}

/// Why an in-process run stopped.
#[derive(Debug, thiserror::Error)]
pub enum SimError {
    /// The scenario's tasks could not be built.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// The plant diverged.
    #[error(transparent)]
    Diverged(#[from] Diverged),
}

/// Run a validated scenario in-process, its names resolved in `catalog`.
pub fn simulate(s: &Scenario, catalog: &Catalog) -> Result<SimOutcome, SimError> {
    simulate_observed(s, catalog, |_| {})
}

/// [`simulate`], showing `observe` every measured state the loop computes on.
pub fn simulate_observed(
    s: &Scenario,
    catalog: &Catalog,
    mut observe: impl FnMut(&JointState),
) -> Result<SimOutcome, SimError> {
    // Simulated time: solver time bounds do not apply (the result must not depend on speed).
    let mut s = s.clone();
    s.scenario.clock = ClockMode::Lockstep;
    let s = &s;
    let setup = Setup::new(s, catalog)?;
    let mut plant = PlantTask::new(&setup)?;
    let mut fast = FastTask::new(&setup)?;
    let mut slow = SlowTask::new(&setup)?;
    let ticks = s.ticks();
    let ratio = s.slow_ratio();
    let mut plan: Box<crate::wire::Plan> = Box::default();
    let mut command = JointCommand::default();
    let mut telemetry = Telemetry::default();
    for k in 0..=ticks {
        let state = plant.state();
        observe(&state);
        if k % ratio == 0 {
            slow.step(&state, &mut plan);
            fast.accept_plan(&plan);
        }
        fast.step(&state, &mut command, &mut telemetry);
        if k < ticks {
            plant.accept(&command);
            plant.advance(1)?;
        }
    }
    let f = fast.results();
    Ok(SimOutcome {
        ticks,
        final_q: plant.q().to_vec(),
        final_qd: plant.qd().to_vec(),
        trajectory_hash: plant.trajectory_hash(),
        tracking: f.tracking,
        fallback_cycles: f.fallback_cycles,
        plans: slow.plans(),
        plant: plant.counters(),
        violations: f.constraints,
        mpc: slow.mpc_report(),
        energy: plant.energy_report(),
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn scenario() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        )))
        .unwrap()
    }

    #[test]
    fn the_double_integrator_tracks_its_quintic_and_settles_at_the_goal() {
        let s = scenario();
        let out = simulate(&s, &Catalog::core()).unwrap();
        let goal = &s.slow.quintic.as_ref().unwrap().goal;
        for (i, g) in goal.iter().enumerate() {
            assert!(
                (out.final_q[i] - g).abs() < 1e-6,
                "joint {i}: {:?}",
                out.final_q
            );
            assert!(out.final_qd[i].abs() < 1e-6);
            // The plan's reference is exact for the double integrator up to the one-period
            // torque hold, so the error stays far below the move.
            assert!(out.tracking.rms_error[i] < 1e-3, "{:?}", out.tracking);
        }
        assert_eq!(out.fallback_cycles, 0);
        assert_eq!(out.plans, 5000 / 20 + 1);
    }

    #[test]
    fn the_run_is_deterministic_and_sensitive_to_its_inputs() {
        let s = scenario();
        assert_eq!(
            simulate(&s, &Catalog::core()).unwrap(),
            simulate(&s, &Catalog::core()).unwrap()
        );
        let mut t = s.clone();
        t.fast.pd.as_mut().unwrap().kp[0] += 1.0;
        assert_ne!(
            simulate(&s, &Catalog::core()).unwrap().trajectory_hash,
            simulate(&t, &Catalog::core()).unwrap().trajectory_hash
        );
    }
}
