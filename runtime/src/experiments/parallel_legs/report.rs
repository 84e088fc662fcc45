//! `report.json → seed004`: how the parallel manipulator's platform followed its pose
//! reference, from the recording. Each recorded leg-length triple is turned into the platform
//! pose by the forward model (every root of the t2 polynomial, then the solution nearest the
//! previous pose: the continuity choice), with the table and the plots of the pose against
//! its reference.

use crate::experiments::RecordedRun;
use crate::figure::{Figure, Line, Plot};
use crate::model::parallel::{forward_all, nearest, Pose};
use crate::samples::StateSample;
use crate::section::{number, ExperimentSection};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::time::Instant;

/// The section's key in `report.json`.
pub const KEY: &str = "seed004";

/// The forward model with the continuity choice: the pose (α, λ, Z_o) of leg lengths nearest
/// a pose, or `None` where the legs have no assembly.
pub type ForwardFn = dyn Fn(&[f64], [f64; 3]) -> Option<[f64; 3]>;
/// The reference pose (α, λ, Z_o) at a time, s.
pub type ReferencePoseFn = dyn Fn(f64) -> [f64; 3];

/// What the section needs of a parallel manipulator.
pub struct PlatformView {
    /// The forward model.
    pub forward: Box<ForwardFn>,
    /// The reference pose.
    pub reference: Box<ReferencePoseFn>,
}

/// Names of the pose coordinates, in order.
pub const POSE: [&str; 3] = ["alpha", "lambda", "zo"];

/// Mean and largest time of one forward solve, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct SolveTime {
    /// Mean, µs.
    pub mean: f64,
    /// Largest, µs.
    pub max: f64,
}

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Seed004 {
    /// The pose coordinates of the error vectors (rad, rad, m).
    pub pose_coordinates: [String; 3],
    /// RMS of pose − reference pose over the recorded states.
    pub pose_error_rms: [f64; 3],
    /// Largest |pose − reference pose|.
    pub pose_error_max: [f64; 3],
    /// The angles' RMS errors in degrees (α, λ).
    pub angle_error_rms_deg: [f64; 2],
    /// RMS of leg length − reference leg length, per leg (m).
    pub leg_error_rms: Vec<f64>,
    /// Time of the forward solve (all roots, then the nearest), µs.
    pub forward_solve_us: SolveTime,
    /// Recorded states whose legs had no assembly (0 on a sound run).
    pub forward_failures: usize,
    /// Recorded states used.
    pub samples: usize,
}

/// The platform pose along the recording by the forward model with the continuity choice
/// (each state's solution nearest the previous one, the first nearest the reference), with
/// the reference pose: (t, pose, reference); states whose legs have no assembly are left out.
pub fn pose_series(view: &PlatformView, states: &[StateSample]) -> Vec<(f64, [f64; 3], [f64; 3])> {
    let Some(first) = states.first() else {
        return Vec::new();
    };
    let mut near = (view.reference)(first.t);
    let mut out = Vec::with_capacity(states.len());
    for s in states.iter().filter(|s| s.q.len() >= 3) {
        if let Some(pose) = (view.forward)(&s.q[..3], near) {
            near = pose;
            out.push((s.t, pose, (view.reference)(s.t)));
        }
    }
    out
}

/// The section from the view and the recorded states.
pub fn summarize(
    view: &PlatformView,
    reference: &dyn Fn(usize, f64) -> f64,
    states: &[StateSample],
) -> Option<Seed004> {
    let mut near = (view.reference)(states.first()?.t);
    let (mut sq, mut max) = ([0.0; 3], [0.0f64; 3]);
    let mut leg_sq = [0.0; 3];
    let (mut n, mut failures) = (0usize, 0usize);
    let (mut total_us, mut max_us) = (0.0, 0.0f64);
    for s in states.iter().filter(|s| s.q.len() >= 3) {
        let start = Instant::now();
        let pose = (view.forward)(&s.q[..3], near);
        let us = start.elapsed().as_secs_f64() * 1e6;
        total_us += us;
        max_us = max_us.max(us);
        let Some(pose) = pose else {
            failures += 1;
            continue;
        };
        near = pose;
        let want = (view.reference)(s.t);
        for k in 0..3 {
            let e = pose[k] - want[k];
            sq[k] += e * e;
            max[k] = max[k].max(e.abs());
            let le = s.q[k] - reference(k, s.t);
            leg_sq[k] += le * le;
        }
        n += 1;
    }
    if n == 0 {
        return None;
    }
    let rms = |x: f64| (x / n as f64).sqrt();
    let pose_error_rms = sq.map(rms);
    Some(Seed004 {
        pose_coordinates: POSE.map(String::from),
        pose_error_rms,
        pose_error_max: max,
        angle_error_rms_deg: [
            pose_error_rms[0].to_degrees(),
            pose_error_rms[1].to_degrees(),
        ],
        leg_error_rms: leg_sq.iter().map(|x| rms(*x)).collect(),
        forward_solve_us: SolveTime {
            mean: total_us / (n + failures) as f64,
            max: max_us,
        },
        forward_failures: failures,
        samples: n,
    })
}

/// The view of a run that tracks the platform: the forward model of its nominal geometry
/// (every root of the t2 polynomial, the solution nearest the given pose) and the reference
/// pose.
pub fn view(run: &RecordedRun<'_>) -> Option<PlatformView> {
    let r = super::reference::platform(run.setup).ok()?;
    let spec = run.setup.scenario.nominal_model();
    let g = super::model::params(&spec, run.setup.nominal_section())
        .ok()?
        .geometry;
    let forward = move |legs: &[f64], near: [f64; 3]| {
        let legs: [f64; 3] = legs.get(..3)?.try_into().ok()?;
        let found = forward_all(&g, legs).ok()?;
        let k = nearest(&found.solutions, &Pose::from_array(near))?;
        Some(found.solutions[k].pose.as_array())
    };
    Some(PlatformView {
        forward: Box::new(forward),
        reference: Box::new(move |t| r.pose(t).0),
    })
}

/// `report.json → seed004` of a run that tracks the platform, its table and plots.
pub fn section(run: &RecordedRun<'_>) -> Option<ExperimentSection> {
    if run.setup.scenario.slow.reference != "platform" {
        return None;
    }
    let view = view(run)?;
    let reference = |i: usize, t: f64| run.reference.sample(i, t).0;
    let (value, markdown) = match summarize(&view, &reference, run.states) {
        Some(x) => (serde_json::to_value(&x).unwrap_or_default(), markdown(&x)),
        None => (
            serde_json::json!({ "error": "no recorded plant state had leg lengths with an assembly" }),
            String::new(),
        ),
    };
    Some(ExperimentSection {
        key: KEY,
        value,
        markdown,
        figures: figures(&view, run.states),
        replaces: &[],
    })
}

fn markdown(p: &Seed004) -> String {
    let legs: Vec<String> = p.leg_error_rms.iter().map(|x| number(*x, 6)).collect();
    let mut o = String::new();
    let _ = writeln!(o, "\n## Platform pose (seed 004: forward model of the recorded legs)\n\n| | α (rad) | λ (rad) | Z_o (m) |\n|---|---|---|---|\n| RMS error | {} | {} | {} |\n| max error | {} | {} | {} |\n\nLeg RMS error (m): {}. Forward solve (all roots, nearest): mean {} µs, max {} µs; {} states without an assembly.",
        number(p.pose_error_rms[0], 5), number(p.pose_error_rms[1], 5), number(p.pose_error_rms[2], 5),
        number(p.pose_error_max[0], 5), number(p.pose_error_max[1], 5), number(p.pose_error_max[2], 5),
        legs.join(" / "), number(p.forward_solve_us.mean, 1), number(p.forward_solve_us.max, 1), p.forward_failures);
    o
}

/// Seed 004's figures: the platform pose the forward model finds from the recorded legs,
/// against the reference pose, per coordinate, and its error.
fn figures(view: &PlatformView, st: &[StateSample]) -> Vec<Figure> {
    let series = pose_series(view, st);
    let names = ["α", "λ", "Z_o"];
    let units = ["rad", "rad", "m"];
    let mut figs = Vec::new();
    for k in 0..3 {
        let pose: Vec<(f64, f64)> = series.iter().map(|(t, p, _)| (*t, p[k])).collect();
        let reference: Vec<(f64, f64)> = series.iter().map(|(t, _, r)| (*t, r[k])).collect();
        figs.push(Figure::new(
            format!("seed004-{}", POSE[k]),
            Plot::over_time(
                format!("Platform {} (forward model of the legs) and its reference", names[k]),
                units[k],
                vec![Line::new(names[k], pose), Line::new("reference", reference)],
            ),
            "The pose from the recorded leg lengths: every root of the t2 polynomial, the solution nearest the previous pose.",
        ));
    }
    let errors = (0..3)
        .map(|k| {
            Line::new(
                format!("{} ({})", names[k], units[k]),
                series.iter().map(|(t, p, r)| (*t, p[k] - r[k])).collect(),
            )
        })
        .collect();
    figs.push(Figure::new(
        "seed004-pose-error",
        Plot::over_time("Platform pose error (pose − reference)", "rad, m", errors),
        "What the leg tracking errors make of the platform's pose.",
    ));
    figs
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn errors_are_pose_minus_reference_and_failures_are_counted() {
        let view = PlatformView {
            forward: Box::new(|q: &[f64], _near: [f64; 3]| {
                (q[0] > 0.0).then_some([q[0], q[1], q[2]])
            }),
            reference: Box::new(|_t: f64| [0.0, 0.0, 1.0]),
        };
        let state = |t: f64, q: [f64; 3]| StateSample {
            t,
            q: q.to_vec(),
            qd: vec![0.0; 3],
            tau: vec![0.0; 3],
            flags: 0,
        };
        let states = [
            state(0.0, [0.1, 0.0, 1.0]),
            state(0.001, [-0.1, 0.2, 1.0]),
            state(0.002, [0.3, 0.0, 1.2]),
        ];
        let s = summarize(&view, &|_, _| 1.0, &states).unwrap();
        assert_eq!((s.samples, s.forward_failures), (2, 1));
        assert!((s.pose_error_rms[0] - ((0.01 + 0.09) / 2.0f64).sqrt()).abs() < 1e-15);
        assert!((s.pose_error_max[2] - 0.2).abs() < 1e-15);
        assert!((s.leg_error_rms[0] - ((0.81 + 0.49) / 2.0f64).sqrt()).abs() < 1e-15);
    }
}
