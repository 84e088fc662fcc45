//! `report.json → seed001`: how far the flexible space robot strayed from its planned
//! maneuver, from the recording: the paper's Fig. 4 quantities and the payload tip's distance
//! from the docking path. The deviations of a recorded state come from a function the
//! launcher hands in (the report evaluates no kinematics itself).

use super::RunInfo;
use crate::recording::series::StateSample;
use serde_json::{json, Value};

/// Per recorded state (t, q): [translation, θ1, θ2, θ3 deviations, arm 1 and arm 2 tip
/// elastic displacements, tip-path error]; `None` past the maneuver.
pub type DeviationFn = dyn Fn(f64, &[f64]) -> Option<[f64; 7]>;

/// What the report needs of a space-robot scenario, built by the launcher.
pub struct SpaceRobotView {
    /// The deviations of a state.
    pub deviations: Box<DeviationFn>,
}

/// The deviations along the recording: (t, the seven values).
pub fn series(view: &SpaceRobotView, states: &[StateSample]) -> Vec<(f64, [f64; 7])> {
    states
        .iter()
        .filter_map(|s| Some((s.t, (view.deviations)(s.t, &s.q)?)))
        .collect()
}

fn peak_rms(v: impl Iterator<Item = f64> + Clone) -> Value {
    let n = v.clone().count().max(1) as f64;
    let peak = v.clone().fold(0.0f64, |m, x| m.max(x.abs()));
    let rms = (v.map(|x| x * x).sum::<f64>() / n).sqrt();
    json!({"peak": peak, "rms": rms})
}

/// The section from the deviations along the recording; `None` when no state is covered.
pub fn summarize(series: &[(f64, [f64; 7])]) -> Option<Value> {
    if series.is_empty() {
        return None;
    }
    let col = |i: usize| series.iter().map(move |(_, d)| d[i]);
    let path = peak_rms(col(6));
    Some(json!({
        "tip_path_error": {"rms": path["rms"], "max": path["peak"]},
        "perturbations": {
            "translation": peak_rms(col(0)),
            "rotation_0_1": peak_rms(col(1)),
            "rotation_2_3": peak_rms(series.iter().map(|(_, d)| d[2].abs().max(d[3].abs()))),
            "tip_elastic_arm1": peak_rms(col(4)),
            "tip_elastic_arm2": peak_rms(col(5)),
        },
        "samples": series.len(),
    }))
}

/// `report.json → seed001`: `null` for a run that is not of the space robot.
pub fn section(info: &RunInfo<'_>, states: &[StateSample]) -> Value {
    let Some(view) = info.space_robot else {
        return Value::Null;
    };
    summarize(&series(view, states))
        .unwrap_or_else(|| json!({"error": "no recorded plant state lies within the maneuver"}))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn peaks_are_of_magnitudes_and_rotation_2_3_takes_the_larger_of_the_two() {
        let s = vec![
            (0.0, [1.0, -2.0, 0.5, -0.25, 3.0, -4.0, 0.1]),
            (0.1, [-1.0, 0.0, -0.1, 0.75, 0.0, 0.0, 0.3]),
        ];
        let v = summarize(&s).unwrap();
        let p = &v["perturbations"];
        assert_eq!(p["translation"]["peak"], 1.0);
        assert_eq!(p["translation"]["rms"], 1.0);
        assert_eq!(p["rotation_0_1"]["peak"], 2.0);
        assert_eq!(p["rotation_2_3"]["peak"], 0.75);
        assert_eq!(p["tip_elastic_arm2"]["peak"], 4.0);
        assert_eq!(v["tip_path_error"]["max"], 0.3);
        assert!(summarize(&[]).is_none());
    }
}
