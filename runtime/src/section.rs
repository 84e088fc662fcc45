//! A section an experiment adds to a run's report, as plain data: its key in `report.json`, its
//! value, its part of `report.md` and its figures in `report.html`. The experiment computes it
//! from the recording; the report writes it as it is, beside its own sections.

use crate::figure::Figure;

/// One experiment's section of a report.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct ExperimentSection {
    /// Its key in `report.json` (stable: outside readers use it).
    pub key: &'static str,
    /// Its value; `null` for a run that is not of the experiment.
    pub value: serde_json::Value,
    /// Its part of `report.md` (a heading and a table), empty for none.
    pub markdown: String,
    /// Its plots, drawn after the tracking plots.
    pub figures: Vec<Figure>,
    /// The runtime's own figures it stands in for, by id prefix (`inputs`: the per-joint
    /// plots of v = u_MPC + u_ISM, for a law whose v is not a joint's acceleration).
    pub replaces: &'static [&'static str],
}

impl ExperimentSection {
    /// The section of a run that is not of the experiment: `null`, nothing drawn.
    pub fn absent(key: &'static str) -> ExperimentSection {
        ExperimentSection {
            key,
            value: serde_json::Value::Null,
            ..ExperimentSection::default()
        }
    }
}

/// A number as the report's tables print it: `digits` decimals, scientific notation beyond
/// 1e4 and below 1e-3, `–` for one that is not finite.
pub fn number(x: f64, digits: usize) -> String {
    if !x.is_finite() {
        return "–".into();
    }
    if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3) {
        format!("{x:.3e}")
    } else {
        format!("{x:.digits$}")
    }
}
