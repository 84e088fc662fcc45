//! `report.json → seed001`: how far the flexible space robot strayed from its planned
//! maneuver, from the recording: the paper's Fig. 4 quantities and the payload tip's distance
//! from the docking path, with their table and plots.

use super::schedule;
use crate::control::redundancy::DockingPath;
use crate::control::tvlqr::Schedule;
use crate::experiments::RecordedRun;
use crate::figure::{Figure, Line, Plot};
use crate::model::space_robot::{modes::MODES, SpaceRobot, DOF};
use crate::samples::StateSample;
use crate::section::{number, ExperimentSection};
use crate::tasks::Setup;
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::sync::Arc;

/// The section's key in `report.json`.
pub const KEY: &str = "seed001";

/// Peak and RMS of a deviation over the maneuver.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PeakRms {
    /// Largest magnitude.
    pub peak: f64,
    /// Root mean square.
    pub rms: f64,
}

/// The payload tip's distance from the docking path.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PathError {
    /// Root mean square, m.
    pub rms: f64,
    /// Largest, m.
    pub max: f64,
}

/// Fig. 4's quantities.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Perturbations {
    /// The platform's translation |Δ(x0, y0)|, m.
    pub translation: PeakRms,
    /// Δθ1, rad.
    pub rotation_0_1: PeakRms,
    /// The larger of |Δθ2|, |Δθ3|, rad.
    pub rotation_2_3: PeakRms,
    /// Arm 1's tip elastic displacement, m.
    pub tip_elastic_arm1: PeakRms,
    /// Arm 2's tip elastic displacement, m.
    pub tip_elastic_arm2: PeakRms,
}

/// The section.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Seed001 {
    /// The payload tip's distance from the docking path.
    pub tip_path_error: PathError,
    /// Fig. 4's quantities.
    pub perturbations: Perturbations,
    /// Recorded states within the maneuver.
    pub samples: usize,
}

/// The deviations of a recorded state from the maneuver: [translation, θ1, θ2, θ3, arm 1 and
/// arm 2 tip elastic displacements, tip-path error].
pub struct Deviations {
    schedule: Arc<Schedule>,
    robot: SpaceRobot,
}

impl Deviations {
    /// The deviations of a run along `schedule` of `robot`.
    pub fn new(schedule: Arc<Schedule>, robot: SpaceRobot) -> Deviations {
        Deviations { schedule, robot }
    }

    /// The seven deviations of state q at t; `None` past the maneuver or for a state without
    /// the robot's coordinates.
    pub fn at(&self, t: f64, q: &[f64]) -> Option<[f64; 7]> {
        let z = self.schedule.sample_at(t)?;
        let q: [f64; DOF] = q.get(..DOF)?.try_into().ok()?;
        let (tip, _) = self.robot.tip(&q);
        let (r, _, _) = DockingPath.sample(t);
        let elastic = |arm: usize| -> f64 {
            let a = self.robot.arm(arm);
            (0..MODES).map(|k| a.tip[k] * q[5 + arm * MODES + k]).sum()
        };
        Some([
            (q[0] - z.q[0]).hypot(q[1] - z.q[1]),
            q[2] - z.q[2],
            q[3] - z.q[3],
            q[4] - z.q[4],
            elastic(0),
            elastic(1),
            (tip[0] - r[0]).hypot(tip[1] - r[1]),
        ])
    }

    /// The deviations along the recording: (t, the seven values).
    pub fn series(&self, states: &[StateSample]) -> Vec<(f64, [f64; 7])> {
        states
            .iter()
            .filter_map(|s| Some((s.t, self.at(s.t, &s.q)?)))
            .collect()
    }
}

fn peak_rms(v: impl Iterator<Item = f64> + Clone) -> PeakRms {
    let n = v.clone().count().max(1) as f64;
    let peak = v.clone().fold(0.0f64, |m, x| m.max(x.abs()));
    let rms = (v.map(|x| x * x).sum::<f64>() / n).sqrt();
    PeakRms { peak, rms }
}

/// The section from the deviations along the recording; `None` when no state is covered.
pub fn summarize(series: &[(f64, [f64; 7])]) -> Option<Seed001> {
    if series.is_empty() {
        return None;
    }
    let col = |i: usize| series.iter().map(move |(_, d)| d[i]);
    let path = peak_rms(col(6));
    Some(Seed001 {
        tip_path_error: PathError {
            rms: path.rms,
            max: path.peak,
        },
        perturbations: Perturbations {
            translation: peak_rms(col(0)),
            rotation_0_1: peak_rms(col(1)),
            rotation_2_3: peak_rms(series.iter().map(|(_, d)| d[2].abs().max(d[3].abs()))),
            tip_elastic_arm1: peak_rms(col(4)),
            tip_elastic_arm2: peak_rms(col(5)),
        },
        samples: series.len(),
    })
}

/// The deviations of a run of the space robot, from its setup's schedule and robot.
pub fn deviations(setup: &Setup<'_>) -> Option<Deviations> {
    let s = setup.scenario;
    let sched = schedule::of(setup).ok()?;
    let params = super::params(&s.robot.model_spec(), "robot").ok()?;
    Some(Deviations::new(sched, SpaceRobot::new(params)))
}

/// The section, its table and Fig. 4's plots, of a run that tracks the maneuver.
pub fn section(run: &RecordedRun<'_>) -> Option<ExperimentSection> {
    if run.setup.scenario.slow.reference != "maneuver" {
        return None;
    }
    let view = deviations(run.setup)?;
    let series = view.series(run.states);
    let Some(x) = summarize(&series) else {
        return Some(ExperimentSection {
            key: KEY,
            value: serde_json::json!({"error": "no recorded plant state lies within the maneuver"}),
            ..ExperimentSection::default()
        });
    };
    Some(ExperimentSection {
        key: KEY,
        value: serde_json::to_value(x).unwrap_or_default(),
        markdown: markdown(&x),
        figures: figures(&series),
        replaces: &[],
    })
}

fn markdown(x: &Seed001) -> String {
    let p = &x.perturbations;
    let row = |v: &PeakRms| format!("{} ({})", number(v.peak, 6), number(v.rms, 6));
    let mut o = String::new();
    let _ = writeln!(
        o,
        "\n## Deviation from the maneuver (seed 001)\n\n| | peak (RMS) |\n|---|---|\n| platform translation (m) | {} |\n| θ1 (rad) | {} |\n| θ2, θ3 (rad) | {} |\n| arm 1 tip elastic displacement (m) | {} |\n| arm 2 tip elastic displacement (m) | {} |\n| payload tip off the docking path (m) | {} ({}) |",
        row(&p.translation),
        row(&p.rotation_0_1),
        row(&p.rotation_2_3),
        row(&p.tip_elastic_arm1),
        row(&p.tip_elastic_arm2),
        number(x.tip_path_error.max, 6),
        number(x.tip_path_error.rms, 6)
    );
    o
}

/// Seed 001's figures (the paper's Fig. 4 a–d for this run, and the tip's distance from the
/// docking path): the flexible robot's deviations from its planned maneuver.
fn figures(series: &[(f64, [f64; 7])]) -> Vec<Figure> {
    let col = |i: usize| -> Vec<(f64, f64)> { series.iter().map(|(t, d)| (*t, d[i])).collect() };
    // (figure id, title, unit, its lines: name and column)
    type Panel<'a> = (&'a str, &'a str, &'a str, Vec<(&'a str, usize)>);
    let panels: [Panel; 5] = [
        (
            "seed001-translation",
            "Fig. 4a: perturbation of the platform's translation",
            "m",
            vec![("|Δ(x0, y0)|", 0)],
        ),
        (
            "seed001-rotation-0-1",
            "Fig. 4b: perturbation of θ1 (θ0 ≡ 0)",
            "rad",
            vec![("Δθ1", 1)],
        ),
        (
            "seed001-rotation-2-3",
            "Fig. 4c: perturbations of θ2 and θ3",
            "rad",
            vec![("Δθ2", 2), ("Δθ3", 3)],
        ),
        (
            "seed001-tip-elastic",
            "Fig. 4d: tip elastic displacements of arms 1 and 2",
            "m",
            vec![("arm 1", 4), ("arm 2", 5)],
        ),
        (
            "seed001-tip-path",
            "Payload tip's distance from the docking path",
            "m",
            vec![("|tip − r(t)|", 6)],
        ),
    ];
    panels
        .into_iter()
        .map(|(id, title, unit, lines)| {
            Figure::new(
                id,
                Plot::over_time(
                    title,
                    unit,
                    lines
                        .into_iter()
                        .map(|(n, i)| Line::new(n, col(i)))
                        .collect(),
                ),
                "From the recorded plant states against the planned maneuver (modal coordinates: 0).",
            )
        })
        .collect()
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
        let p = &v.perturbations;
        assert_eq!(p.translation.peak, 1.0);
        assert_eq!(p.translation.rms, 1.0);
        assert_eq!(p.rotation_0_1.peak, 2.0);
        assert_eq!(p.rotation_2_3.peak, 0.75);
        assert_eq!(p.tip_elastic_arm2.peak, 4.0);
        assert_eq!(v.tip_path_error.max, 0.3);
        assert!(summarize(&[]).is_none());
    }
}
