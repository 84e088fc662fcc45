//! `report.json → seed003`: where the PRRR arm's tool went. Each recorded state and the
//! reference at its time go through the arm's forward kinematics (the robot's D-H chain as the
//! plant has it, tool point included): the tool's position (x, y, z) and its angle
//! φ = θ1 + θ2 + θ3 about the vertical, measured against the reference's, with the table and
//! the plots of the path in the table's plane and of the error over time.

use crate::experiments::RecordedRun;
use crate::figure::{Figure, Line, Plot, Stroke};
use crate::model::kinematics::tool_pose;
use crate::model::linalg::vec_from;
use crate::model::serial_chain::SerialChain;
use crate::model::Manipulator as _;
use crate::section::{number, ExperimentSection};
use crate::tasks::builders;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;

/// The section's key in `report.json`.
pub const KEY: &str = "seed003";

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Seed003 {
    /// RMS of the tool position's error (x, y, z), m.
    pub tool_error_rms: [f64; 3],
    /// Largest |error| of the tool position per axis, m.
    pub tool_error_max: [f64; 3],
    /// Largest distance of the tool from its reference position, m.
    pub tool_distance_max: f64,
    /// RMS of the tool angle's error φ − φ_ref, rad.
    pub tool_angle_error_rms: f64,
    /// The tool's position at the last recorded state, m.
    pub final_tool_position: [f64; 3],
    /// Recorded states used.
    pub samples: usize,
}

/// The tool's position and angle about the base's z axis at `q`.
fn tool(chain: &SerialChain, q: &[f64]) -> ([f64; 3], f64) {
    let p = tool_pose(chain, &vec_from(q));
    (p.position, p.rotation[1][0].atan2(p.rotation[0][0]))
}

/// The tool's position and angle.
type ToolAt = ([f64; 3], f64);
/// (t, measured tool, reference tool) along the recording.
type ToolSeries = Vec<(f64, ToolAt, ToolAt)>;

fn series(run: &RecordedRun<'_>, chain: &SerialChain) -> ToolSeries {
    let n = chain.dof();
    run.states
        .iter()
        .filter(|s| s.q.len() >= n)
        .map(|s| {
            let q_ref: Vec<f64> = (0..n).map(|i| run.reference.sample(i, s.t).0).collect();
            (s.t, tool(chain, &s.q[..n]), tool(chain, &q_ref))
        })
        .collect()
}

/// The section from the tool series; `None` when no state was recorded.
fn summarize(series: &ToolSeries) -> Option<Seed003> {
    let (_, (last, _), _) = series.last()?;
    let (mut sq, mut max, mut dist, mut phi_sq) = ([0.0; 3], [0.0f64; 3], 0.0f64, 0.0);
    for (_, (p, phi), (r, phi_ref)) in series {
        let mut d2 = 0.0;
        for k in 0..3 {
            let e = p[k] - r[k];
            sq[k] += e * e;
            max[k] = max[k].max(e.abs());
            d2 += e * e;
        }
        dist = dist.max(d2.sqrt());
        // The angle's error wrapped into (−π, π].
        let e = (phi - phi_ref).sin().atan2((phi - phi_ref).cos());
        phi_sq += e * e;
    }
    let n = series.len() as f64;
    Some(Seed003 {
        tool_error_rms: sq.map(|x| (x / n).sqrt()),
        tool_error_max: max,
        tool_distance_max: dist,
        tool_angle_error_rms: (phi_sq / n).sqrt(),
        final_tool_position: *last,
        samples: series.len(),
    })
}

/// The section, its table and its plots, of a run of a lift carrying a planar 3R arm.
pub fn section(run: &RecordedRun<'_>) -> Option<ExperimentSection> {
    let c = run.setup.scenario.robot.chain.as_ref()?;
    let chain = builders::chain(c, "robot").ok()?;
    let series = series(run, &chain);
    let x = summarize(&series)?;
    Some(ExperimentSection {
        key: KEY,
        value: serde_json::to_value(&x).unwrap_or_default(),
        markdown: markdown(&x),
        figures: figures(&series),
        replaces: &[],
    })
}

fn markdown(x: &Seed003) -> String {
    let v = |a: &[f64; 3]| {
        a.iter()
            .map(|e| number(*e, 5))
            .collect::<Vec<_>>()
            .join(" / ")
    };
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Tool in task space (seed 003: forward kinematics of the recorded joints)\n\n| | x / y / z (m) |\n|---|---|\n| RMS error | {} |\n| max error | {} |\n| final position | {} |\n\nLargest distance from the reference tool position {} m; tool angle φ RMS error {} rad; {} states.",
        v(&x.tool_error_rms),
        v(&x.tool_error_max),
        v(&x.final_tool_position),
        number(x.tool_distance_max, 5),
        number(x.tool_angle_error_rms, 5),
        x.samples
    );
    o
}

fn figures(series: &ToolSeries) -> Vec<Figure> {
    let path = |pick: fn(&(f64, ToolAt, ToolAt)) -> [f64; 3]| {
        series
            .iter()
            .map(|x| {
                let p = pick(x);
                (p[0], p[1])
            })
            .collect::<Vec<_>>()
    };
    let plane = Plot {
        title: "Tool path in the table's plane".into(),
        x_label: "x (m)".into(),
        y_label: "y (m)".into(),
        lines: vec![
            Line::new("reference", path(|x| x.2 .0)).drawn(Stroke::Dashed),
            Line::new("tool (measured)", path(|x| x.1 .0)),
        ],
        ..Plot::default()
    };
    let errors = (0..3)
        .map(|k| {
            Line::new(
                ["x", "y", "z"][k],
                series
                    .iter()
                    .map(|(t, (p, _), (r, _))| (*t, p[k] - r[k]))
                    .collect(),
            )
        })
        .collect();
    vec![
        Figure::new(
            "seed003-tool-path",
            plane,
            "The tool point from the recorded joints (solid) and from the reference (dashed, beneath), seen from above.",
        ),
        Figure::new(
            "seed003-tool-error",
            Plot::over_time("Tool position error (measured − reference)", "m", errors),
            "Per axis of the base frame.",
        ),
    ]
}
