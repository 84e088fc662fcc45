//! `report.json → seed002`: how the elastic-joint arm converged under backstepping, from the
//! recording. Each recorded plant state is mapped to the chain state (the report's order
//! x1..x8 = q_l1, q̇_l1, q_l2, q̇_l2, q_m2, q̇_m2, q_m1, q̇_m1) and to the law's Lyapunov
//! function `V = ½ Σ e²` (evaluated by the law itself, so the figure is the design's own),
//! with the plots of every chain state, v, the motor torques and V.

use super::law::LyapunovOf;
use crate::experiments::RecordedRun;
use crate::figure::{Figure, Line, Plot};
use crate::samples::{StateSample, TelemetrySample};
use crate::section::ExperimentSection;
use serde::{Deserialize, Serialize};

/// The section's key in `report.json`.
pub const KEY: &str = "seed002";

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
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct LyapunovSummary {
    /// V at the first recorded state.
    pub initial: f64,
    /// V at the last.
    #[serde(rename = "final")]
    pub final_: f64,
    /// Largest increase of V between consecutive recorded states (0: never increased).
    pub max_increase: f64,
    /// Where that increase ended, s.
    pub max_increase_at_s: f64,
}

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Seed002 {
    /// Chain states in order.
    pub states: Vec<String>,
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
        states: STATE_NAMES.iter().map(|s| s.to_string()).collect(),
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
pub fn equilibrium(run: &RecordedRun<'_>) -> Vec<f64> {
    (0..run.setup.scenario.robot.dof)
        .map(|i| run.reference.sample(i, 0.0).0)
        .collect()
}

/// `report.json → seed002` of a backstepping run and its recording, with its plots (which
/// stand in for the generic per-joint input plots: this law's v is the chain's input); an
/// object with `error` when nothing was recorded.
pub fn section(run: &RecordedRun<'_>) -> Option<ExperimentSection> {
    if run.setup.scenario.fast.law != "backstepping" {
        return None;
    }
    let eq = equilibrium(run);
    let law = LyapunovOf::new(run.setup, eq.first().copied().unwrap_or(0.0)).ok()?;
    let lyapunov = |q: &[f64], qd: &[f64]| law.at(q, qd);
    let value = match summarize(&lyapunov, &eq, run.states, run.telemetry) {
        Some(x) => serde_json::to_value(x).unwrap_or_default(),
        None => serde_json::json!({ "error": "no plant state with four coordinates was recorded" }),
    };
    Some(ExperimentSection {
        key: KEY,
        value,
        markdown: String::new(),
        figures: figures(&lyapunov, &eq, run.states, run.telemetry),
        replaces: &["inputs"],
    })
}

/// Seed 002's figures: every chain state with its equilibrium, v, the motor torques and the
/// Lyapunov function on a log axis.
fn figures(
    lyapunov: &dyn Fn(&[f64], &[f64]) -> f64,
    eq: &[f64],
    st: &[StateSample],
    tl: &[TelemetrySample],
) -> Vec<Figure> {
    let mut figs = Vec::new();
    if eq.len() < 4 {
        return figs;
    }
    let eq_x = chain_state(eq, &[0.0; 4]);
    for (i, name) in STATE_NAMES.iter().enumerate() {
        let x: Vec<(f64, f64)> = st
            .iter()
            .filter(|x| x.q.len() >= 4 && x.qd.len() >= 4)
            .map(|x| (x.t, chain_state(&x.q, &x.qd)[i]))
            .collect();
        let e: Vec<(f64, f64)> = x.iter().map(|(t, _)| (*t, eq_x[i])).collect();
        let unit = if name.starts_with("qd") {
            "rad/s"
        } else {
            "rad"
        };
        figs.push(Figure::new(
            format!("seed002-x{}", i + 1),
            Plot::over_time(
                format!("x{} = {name} and its equilibrium", i + 1),
                unit,
                vec![Line::new(*name, x), Line::new("equilibrium", e)],
            ),
            "Chain state (the report's order) against the equilibrium it converges to.",
        ));
    }
    let v: Vec<(f64, f64)> = tl
        .iter()
        .filter_map(|x| Some((x.t, *x.v.first()?)))
        .collect();
    figs.push(Figure::new(
        "seed002-v",
        Plot::over_time("Chain input v = q̈_m1", "rad/s²", vec![Line::new("v", v)]),
        "The backstepping law's input to the chain of integrators.",
    ));
    let tau = (0..2)
        .map(|j| {
            Line::new(
                format!("τ{} (motor {})", j + 1, j + 1),
                st.iter()
                    .filter_map(|x| Some((x.t, *x.tau.get(j)?)))
                    .collect(),
            )
        })
        .collect();
    figs.push(Figure::new(
        "seed002-tau",
        Plot::over_time("Motor torques (applied)", "N·m", tau),
        "What the plant applied over each period, after its saturation.",
    ));
    let mut p = Plot::over_time(
        "Lyapunov function V = ½ Σ e²",
        "V",
        vec![Line::new("V", lyapunov_series(lyapunov, st))],
    );
    p.log_y = true;
    figs.push(Figure::new(
        "seed002-lyapunov",
        p,
        "The design's V along the sampled run, log axis: a straight line is exponential decay.",
    ));
    figs
}
