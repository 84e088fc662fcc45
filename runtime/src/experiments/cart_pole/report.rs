//! `report.json → cart_pole`: whether the pole stayed up and how well the cart followed its
//! move, from the recording: the pole's largest angle, the cart's tracking error, when both
//! settled, the largest force, and the linear loop's cost-to-go along the run (evaluated by
//! the law's own design, so the figure is the design's), with their plots.

use super::law::{design_of, state_error};
use super::lqr::Balance;
use crate::control::JointReference;
use crate::experiments::RecordedRun;
use crate::figure::{Figure, Line, Plot};
use crate::samples::StateSample;
use crate::section::{number, ExperimentSection};
use serde::{Deserialize, Serialize};
use std::fmt::Write;

/// The section's key in `report.json`.
pub const KEY: &str = "cart_pole";

/// The band a settled run stays in: cart within 1 cm of its reference, pole within 0.01 rad
/// of upright.
pub const SETTLED_CART_M: f64 = 0.01;
/// See [`SETTLED_CART_M`].
pub const SETTLED_POLE_RAD: f64 = 0.01;

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CartPoleSection {
    /// The pole stayed above the rail's horizontal (|θ| < π/2) at every recorded state.
    pub balanced: bool,
    /// Largest |θ|, rad.
    pub pole_angle_peak_rad: f64,
    /// θ at the last recorded state, rad.
    pub pole_angle_final_rad: f64,
    /// RMS of the cart's position error against its reference, m.
    pub cart_error_rms_m: f64,
    /// Largest |x − x_ref|, m.
    pub cart_error_max_m: f64,
    /// x − x_ref at the last recorded state, m.
    pub cart_error_final_m: f64,
    /// The time after which cart and pole stay in the settled band, s (`None`: outside at
    /// the end).
    pub settled_s: Option<f64>,
    /// Largest |force| the plant applied, N.
    pub force_peak_n: f64,
    /// The cost-to-go x̃ᵀ P x̃ at the first recorded state.
    pub cost_to_go_initial: f64,
    /// At the last.
    pub cost_to_go_final: f64,
    /// Recorded states used.
    pub samples: usize,
}

/// One recorded state against the reference: (t, error, force).
fn errors(states: &[StateSample], reference: &dyn JointReference) -> Vec<(f64, [f64; 4], f64)> {
    states
        .iter()
        .filter(|s| s.q.len() >= 2 && s.qd.len() >= 2)
        .map(|s| {
            let (x, xd, _) = reference.sample(0, s.t);
            let (th, thd, _) = reference.sample(1, s.t);
            let e = state_error(&s.q, &s.qd, &[x, th], &[xd, thd]);
            let force = s.tau.first().copied().unwrap_or(0.0);
            (s.t, [e[0], e[1], e[2], e[3]], force)
        })
        .collect()
}

/// The section from the design and the recorded states against the reference.
pub fn summarize(
    design: &Balance,
    states: &[StateSample],
    reference: &dyn JointReference,
) -> Option<CartPoleSection> {
    let series = errors(states, reference);
    let (_, last_e, _) = *series.last()?;
    let theta = |s: &StateSample| s.q[1];
    let used: Vec<&StateSample> = states.iter().filter(|s| s.q.len() >= 2).collect();
    let pole_angle_peak_rad = used.iter().fold(0.0f64, |m, s| m.max(theta(s).abs()));
    let outside = |e: &[f64; 4]| e[0].abs() > SETTLED_CART_M || e[1].abs() > SETTLED_POLE_RAD;
    let settled_s = match series.iter().rposition(|(_, e, _)| outside(e)) {
        None => Some(series[0].0),
        Some(k) => series.get(k + 1).map(|(t, _, _)| *t),
    };
    let n = series.len() as f64;
    let cost = |e: &[f64; 4]| design.cost_to_go(&(*e).into());
    Some(CartPoleSection {
        balanced: used
            .iter()
            .all(|s| theta(s).abs() < std::f64::consts::FRAC_PI_2),
        pole_angle_peak_rad,
        pole_angle_final_rad: used.last().map(|s| theta(s)).unwrap_or(f64::NAN),
        cart_error_rms_m: (series.iter().map(|(_, e, _)| e[0] * e[0]).sum::<f64>() / n).sqrt(),
        cart_error_max_m: series.iter().fold(0.0f64, |m, (_, e, _)| m.max(e[0].abs())),
        cart_error_final_m: last_e[0],
        settled_s,
        force_peak_n: series.iter().fold(0.0f64, |m, (_, _, f)| m.max(f.abs())),
        cost_to_go_initial: cost(&series[0].1),
        cost_to_go_final: cost(&last_e),
        samples: series.len(),
    })
}

/// `report.json → cart_pole` of a run of the balancing law, with its plots (which stand in
/// for the generic per-joint input plots: this law has no joint acceleration v).
pub fn section(run: &RecordedRun<'_>) -> Option<ExperimentSection> {
    if run.setup.scenario.fast.law != "cart_pole_lqr" {
        return None;
    }
    let design = design_of(run.setup).ok()?;
    let x = summarize(&design, run.states, run.reference);
    let value = match &x {
        Some(x) => serde_json::to_value(x).unwrap_or_default(),
        None => serde_json::json!({ "error": "no plant state with two coordinates was recorded" }),
    };
    Some(ExperimentSection {
        key: KEY,
        value,
        markdown: x.as_ref().map(markdown).unwrap_or_default(),
        figures: figures(&design, run.states, run.reference),
        replaces: &["inputs"],
    })
}

fn markdown(x: &CartPoleSection) -> String {
    let settled = match x.settled_s {
        Some(t) => format!("{} s", number(t, 3)),
        None => "not settled at the end".into(),
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Cart-pole: balance and cart move\n\n| | value |\n|---|---|\n| pole stayed up (abs θ < π/2) | {} |\n| peak abs θ (rad) | {} |\n| final θ (rad) | {} |\n| cart error RMS / max / final (m) | {} / {} / {} |\n| settled (cart within {} m, pole within {} rad) | {} |\n| peak force (N) | {} |\n| cost-to-go first / last | {} / {} |\n\n{} states.",
        if x.balanced { "yes" } else { "**no**" },
        number(x.pole_angle_peak_rad, 4),
        number(x.pole_angle_final_rad, 5),
        number(x.cart_error_rms_m, 4),
        number(x.cart_error_max_m, 4),
        number(x.cart_error_final_m, 5),
        SETTLED_CART_M,
        SETTLED_POLE_RAD,
        settled,
        number(x.force_peak_n, 3),
        number(x.cost_to_go_initial, 4),
        number(x.cost_to_go_final, 4),
        x.samples
    );
    o
}

fn figures(design: &Balance, st: &[StateSample], reference: &dyn JointReference) -> Vec<Figure> {
    let series = errors(st, reference);
    let pick = |f: &dyn Fn(&StateSample) -> f64| -> Vec<(f64, f64)> {
        st.iter()
            .filter(|s| s.q.len() >= 2)
            .map(|s| (s.t, f(s)))
            .collect()
    };
    let cart_ref: Vec<(f64, f64)> = series
        .iter()
        .map(|(t, _, _)| (*t, reference.sample(0, *t).0))
        .collect();
    let mut cost = Plot::over_time(
        "Cost-to-go x̃ᵀ P x̃ of the linear loop",
        "x̃ᵀ P x̃",
        vec![Line::new(
            "cost-to-go",
            series
                .iter()
                .map(|(t, e, _)| (*t, design.cost_to_go(&(*e).into())))
                .collect(),
        )],
    );
    cost.log_y = true;
    vec![
        Figure::new(
            "cart_pole-cart",
            Plot::over_time(
                "Cart position and its reference",
                "m",
                vec![
                    Line::new("x_cart", pick(&|s| s.q[0])),
                    Line::new("reference", cart_ref),
                ],
            ),
            "The cart's move: a quintic from rest to rest, tracked while the pole is held up.",
        ),
        Figure::new(
            "cart_pole-pole",
            Plot::over_time("Pole angle from upright", "rad", vec![Line::new("θ", pick(&|s| s.q[1]))]),
            "To move the cart forward the law first pushes it back, so the pole leans the way it must go.",
        ),
        Figure::new(
            "cart_pole-force",
            Plot::over_time(
                "Force on the cart (applied)",
                "N",
                vec![Line::new("u", series.iter().map(|(t, _, f)| (*t, *f)).collect())],
            ),
            "What the plant applied over each period, after its saturation.",
        ),
        Figure::new(
            "cart_pole-cost",
            cost,
            "The design's cost-to-go along the sampled run, log axis.",
        ),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::control::QuinticTrajectory;

    fn design() -> Balance {
        let p = crate::experiments::cart_pole::model::example();
        Balance::design(&p, 0.001, [10.0, 100.0, 1.0, 1.0], 0.1).unwrap()
    }

    fn sample(t: f64, x: f64, th: f64, force: f64) -> StateSample {
        StateSample {
            t,
            q: vec![x, th],
            qd: vec![0.0, 0.0],
            tau: vec![force],
            flags: 0,
        }
    }

    #[test]
    fn a_fallen_pole_is_not_balanced_and_the_settling_time_is_after_the_last_excursion() {
        let hold = QuinticTrajectory::new(&[0.0, 0.0], &[0.0, 0.0], 0.0, 1.0);
        let states = vec![
            sample(0.0, 0.0, 0.2, 1.0),
            sample(0.1, 0.05, -0.02, -7.0),
            sample(0.2, 0.001, 0.001, 0.5),
            sample(0.3, 0.0, 0.0, 0.0),
        ];
        let x = summarize(&design(), &states, &hold).unwrap();
        assert!(x.balanced);
        assert_eq!(x.settled_s, Some(0.2));
        assert_eq!(x.force_peak_n, 7.0);
        assert!((x.pole_angle_peak_rad - 0.2).abs() < 1e-15);
        assert!(x.cost_to_go_initial > x.cost_to_go_final);
        let mut fallen = states.clone();
        fallen.push(sample(0.4, 0.0, 1.7, 0.0));
        let y = summarize(&design(), &fallen, &hold).unwrap();
        assert!(!y.balanced && y.settled_s.is_none());
        assert!(summarize(&design(), &[], &hold).is_none());
    }
}
