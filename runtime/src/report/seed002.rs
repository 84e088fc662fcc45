//! `report.json → seed002`: how the elastic-joint arm converged under backstepping, from the
//! recording. Each recorded plant state is mapped to the chain state (the report's order
//! x1..x8 = q_l1, q̇_l1, q_l2, q̇_l2, q_m2, q̇_m2, q_m1, q̇_m1) and to the law's Lyapunov
//! function `V = ½ Σ e²` (evaluated by the law itself, which the launcher hands in, so the
//! figure is the design's own).

use super::RunInfo;
use crate::recording::series::{StateSample, TelemetrySample};
use serde::Serialize;
use serde_json::{json, Value};

/// Chain states.
pub const STATES: usize = 8;
/// The chain states in the report's order.
pub const STATE_NAMES: [&str; STATES] = [
    "q_l1", "qd_l1", "q_l2", "qd_l2", "q_m2", "qd_m2", "q_m1", "qd_m1",
];

/// The chain state of `(q, q̇)` in model order `(q_l1, q_l2, q_m1, q_m2)`.
pub fn chain_state(q: &[f64], qd: &[f64]) -> [f64; STATES] {
    [q[0], qd[0], q[1], qd[1], q[3], qd[3], q[2], qd[2]]
}

/// Distance to the equilibrium within which a state has converged.
pub const CONVERGED_WITHIN: f64 = 1e-3;

/// The Lyapunov function along the sampled run.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct LyapunovSummary {
    /// V at the first recorded state.
    pub initial: f64,
    /// V at the last.
    pub final_: f64,
    /// Largest increase of V between consecutive recorded states (0: never increased).
    pub max_increase: f64,
    /// Where that increase ended, s.
    pub max_increase_at_s: f64,
}

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Seed002 {
    /// Chain states in order.
    pub states: Vec<&'static str>,
    /// The equilibrium in chain order.
    pub equilibrium: Vec<f64>,
    /// Per state: the time after which it stays within 1e-3 of the equilibrium, s (`None`:
    /// outside at the end).
    pub convergence_s: Vec<Option<f64>>,
    /// Per state: last value minus equilibrium.
    pub final_error: Vec<f64>,
    /// Largest |v| commanded (the chain input, q̈_m1), rad/s².
    pub v_peak: f64,
    /// Largest |τ| applied per motor, N·m.
    pub tau_peak: Vec<f64>,
    /// V along the run.
    pub lyapunov: LyapunovSummary,
    /// Recorded states used.
    pub samples: usize,
}

/// The chain state of a recorded sample, relative to set point `r` of link 1, or `None` for a
/// sample without four coordinates.
fn chain_of(s: &StateSample) -> Option<[f64; STATES]> {
    (s.q.len() >= 4 && s.qd.len() >= 4).then(|| chain_state(&s.q, &s.qd))
}

/// The section from the law's Lyapunov function, the equilibrium (model order) and the
/// recorded series.
pub fn summarize(
    lyapunov: &dyn Fn(&[f64], &[f64]) -> f64,
    equilibrium: &[f64],
    states: &[StateSample],
    telemetry: &[TelemetrySample],
) -> Option<Seed002> {
    if equilibrium.len() < 4 {
        return None;
    }
    let eq = chain_state(equilibrium, &[0.0; 4]);
    let chain: Vec<(f64, [f64; STATES], &StateSample)> = states
        .iter()
        .filter_map(|s| chain_of(s).map(|x| (s.t, x, s)))
        .collect();
    let (_, last_x, _) = *chain.last()?;
    // Per state: the sample after the last one outside the band (the first sample when it
    // never left; none when the last is outside).
    let convergence: Vec<Option<f64>> = (0..STATES)
        .map(|i| {
            match chain
                .iter()
                .rposition(|(_, x, _)| (x[i] - eq[i]).abs() > CONVERGED_WITHIN)
            {
                None => Some(chain[0].0),
                Some(k) => chain.get(k + 1).map(|(t, _, _)| *t),
            }
        })
        .collect();
    let mut tau_peak = vec![0.0f64; 2];
    for (_, _, s) in &chain {
        for (j, p) in tau_peak.iter_mut().enumerate() {
            if let Some(t) = s.tau.get(j) {
                *p = p.max(t.abs());
            }
        }
    }
    let v_peak = telemetry
        .iter()
        .filter_map(|t| t.v.first())
        .fold(0.0f64, |m, v| m.max(v.abs()));
    let lyap: Vec<(f64, f64)> = chain
        .iter()
        .map(|(t, _, s)| (*t, lyapunov(&s.q, &s.qd)))
        .collect();
    let (mut max_increase, mut max_increase_at_s) = (0.0f64, 0.0);
    for w in lyap.windows(2) {
        let d = w[1].1 - w[0].1;
        if d > max_increase {
            max_increase = d;
            max_increase_at_s = w[1].0;
        }
    }
    Some(Seed002 {
        states: STATE_NAMES.to_vec(),
        equilibrium: eq.to_vec(),
        convergence_s: convergence,
        final_error: (0..STATES).map(|i| last_x[i] - eq[i]).collect(),
        v_peak,
        tau_peak,
        lyapunov: LyapunovSummary {
            initial: lyap[0].1,
            final_: lyap[lyap.len() - 1].1,
            max_increase,
            max_increase_at_s,
        },
        samples: chain.len(),
    })
}

/// V along the recorded states (for the report's plot).
pub fn lyapunov_series(
    lyapunov: &dyn Fn(&[f64], &[f64]) -> f64,
    states: &[StateSample],
) -> Vec<(f64, f64)> {
    states
        .iter()
        .filter(|s| chain_of(s).is_some())
        .map(|s| (s.t, lyapunov(&s.q, &s.qd)))
        .collect()
}

/// The equilibrium a backstepping run regulates to: the reference at t = 0 (the slow loop
/// publishes the rest state as its plan).
pub fn equilibrium(info: &RunInfo<'_>) -> Vec<f64> {
    (0..info.scenario.robot.dof)
        .map(|i| (info.reference)(i, 0.0))
        .collect()
}

/// `report.json → seed002` of a run and its recording: `null` for a law without a Lyapunov
/// function, an object with `error` when nothing was recorded.
pub fn section(info: &RunInfo<'_>, states: &[StateSample], telemetry: &[TelemetrySample]) -> Value {
    let Some(lyapunov) = info.lyapunov else {
        return Value::Null;
    };
    match summarize(lyapunov, &equilibrium(info), states, telemetry) {
        Some(x) => {
            let mut v = json!(x);
            // `final` is a Rust keyword; the report's key is the plain word.
            if let Some(l) = v["lyapunov"].as_object_mut() {
                if let Some(f) = l.remove("final_") {
                    l.insert("final".into(), f);
                }
            }
            v
        }
        None => json!({ "error": "no plant state with four coordinates was recorded" }),
    }
}
