//! `report.json → seed004`: how the parallel manipulator's platform followed its pose
//! reference, from the recording. Each recorded leg-length triple is turned into the platform
//! pose by the forward model (every root of the t2 polynomial, then the solution nearest the
//! previous pose: the continuity choice), by a function the launcher hands in as it hands in
//! the reference (the report evaluates no kinematics itself).

use super::RunInfo;
use crate::recording::series::StateSample;
use serde::Serialize;
use serde_json::{json, Value};
use std::time::Instant;

/// The forward model with the continuity choice: the pose (α, λ, Z_o) of leg lengths nearest
/// a pose, or `None` where the legs have no assembly.
pub type ForwardFn = dyn Fn(&[f64], [f64; 3]) -> Option<[f64; 3]>;
/// The reference pose (α, λ, Z_o) at a time, s.
pub type ReferencePoseFn = dyn Fn(f64) -> [f64; 3];

/// What the report needs of a parallel manipulator, built by the launcher.
pub struct PlatformView {
    /// The forward model.
    pub forward: Box<ForwardFn>,
    /// The reference pose.
    pub reference: Box<ReferencePoseFn>,
}

/// Names of the pose coordinates, in order.
pub const POSE: [&str; 3] = ["alpha", "lambda", "zo"];

/// Mean and largest time of one forward solve, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct SolveTime {
    /// Mean, µs.
    pub mean: f64,
    /// Largest, µs.
    pub max: f64,
}

/// The section.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct Seed004 {
    /// The pose coordinates of the error vectors (rad, rad, m).
    pub pose_coordinates: [&'static str; 3],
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
        pose_coordinates: POSE,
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

/// `report.json → seed004`: `null` for a run that is not of a parallel manipulator.
pub fn section(info: &RunInfo<'_>, states: &[StateSample]) -> Value {
    let Some(view) = info.platform else {
        return Value::Null;
    };
    match summarize(view, info.reference, states) {
        Some(x) => json!(x),
        None => json!({ "error": "no recorded plant state had leg lengths with an assembly" }),
    }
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
