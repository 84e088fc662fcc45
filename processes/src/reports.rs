//! A run's reports with what the report is handed from above it: the reference the run tracked
//! (the task layer's) and the experiments' sections (each experiment's own), both from the
//! scenario and the catalog of every experiment. The launcher writes them at the end of a run
//! and `cadence report` when it rebuilds one from its recording.

use cadence::config::Scenario;
use cadence::control::{JointReference, Sinusoid};
use cadence::experiments::{self, RecordedRun};
use cadence::recording::RunSeries;
use cadence::report::{self, Report, ReportError, ReportReadError, Reports, RunInfo, RunRecord};
use cadence::section::ExperimentSection;
use cadence::tasks::Setup;
use std::path::Path;

/// Write `report.json`, `report.md` and `report.html` of the run in `dir`.
pub fn write(dir: &Path, scenario: &Scenario, record: &RunRecord) -> Result<Reports, ReportError> {
    let catalog = experiments::catalog();
    let mut record = record.clone();
    // The setup reads the plans the launcher made into the run directory; a run rebuilt where
    // they are gone still gets its report, without what needs them.
    let setup = Setup::new(scenario, &catalog);
    let reference = setup.as_ref().map_err(|e| e.to_string()).and_then(|s| {
        s.reference()
            .map_err(|e| format!("the reference does not build: {e}"))
    });
    let reference: Box<dyn JointReference> = match reference {
        Ok(r) => r,
        Err(why) => {
            record.problems.push(format!(
                "the report measures tracking against a hold at robot.q0 and has no experiment \
                 section: {why}"
            ));
            Box::new(Sinusoid::hold(&scenario.robot.q0))
        }
    };
    let sections = |series: &RunSeries| -> Vec<ExperimentSection> {
        match &setup {
            Ok(setup) => experiments::sections(&RecordedRun {
                setup,
                states: &series.states,
                telemetry: &series.telemetry,
                reference: &*reference,
            }),
            Err(_) => experiments::EXPERIMENTS
                .iter()
                .filter_map(|e| e.report_key().map(ExperimentSection::absent))
                .collect(),
        }
    };
    report::write_reports(
        dir,
        &RunInfo {
            scenario,
            record: &record,
            reference: &|i, t| reference.sample(i, t).0,
            sections: &sections,
        },
    )
}

/// Read a run's `report.json` with its types; a key that is neither one of the report's
/// sections nor an experiment's is an error naming it.
pub fn read(path: &Path) -> Result<Report, ReportReadError> {
    let keys: Vec<&str> = experiments::EXPERIMENTS
        .iter()
        .filter_map(|e| e.report_key())
        .collect();
    Report::read(path, &keys)
}
