//! The check a launcher makes before it starts any process: every task of the scenario built
//! once, as each process will build it, and the checks of the plug-in sets it uses.

use super::{FastTask, PlantTask, Setup, SlowTask};
use crate::config::{ConfigError, FaultKind};

/// Build every task of a scenario once, as each process will: the check a launcher makes
/// before it starts any process, so that a scenario naming an unknown law, missing a table a
/// plug-in needs, or with parameters a plug-in rejects stops there, named. (The setup has
/// checked the plug-in sections and made the plans already.)
pub fn check(setup: &Setup<'_>) -> Result<(), ConfigError> {
    let s = setup.scenario;
    let catalog = setup.catalog;
    // Names first: an unknown one is the error to report, not what a known one then misses.
    catalog.model(&s.robot.model, "robot")?;
    if let Some(n) = &s.nominal {
        catalog.model(&n.model, "nominal")?;
    }
    setup.law_entry()?;
    setup.planner_entry()?;
    setup.reference_entry()?;
    let mut plant = PlantTask::new(setup)?;
    FastTask::new(setup)?;
    SlowTask::new(setup)?;
    for set in catalog.used_by(s) {
        if let Some(check) = set.check {
            check(setup)?;
        }
    }
    for (i, f) in s.faults.iter().enumerate() {
        if f.kind == FaultKind::Payload && !plant.set_payload(s.robot.payload_kg) {
            return Err(ConfigError::invalid(
                format!("faults[{i}].kind"),
                "payload",
                format!(
                    "a payload step needs a plant with a tool point ({} has none; a serial_chain has)",
                    s.robot.model
                ),
            ));
        }
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::Scenario;
    use crate::tasks::Catalog;

    fn base() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        ))
        .unwrap()
    }

    fn check_text(text: &str) -> Result<(), ConfigError> {
        let s = Scenario::from_toml(text)?;
        let catalog = Catalog::core();
        check(&Setup::new(&s, &catalog)?)
    }

    #[test]
    fn unknown_names_are_errors_that_list_the_known_ones() {
        let msg = check_text(&base().replace("law = \"pd\"", "law = \"lqr\""))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("fast.law") && msg.contains("lqr") && msg.contains("ism_mpc"));
        let msg = check_text(&base().replace("planner = \"quintic\"", "planner = \"rrt\""))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("slow.planner") && msg.contains("rrt"), "{msg}");
        let msg = check_text(&base().replace("model = \"double_integrator\"", "model = \"scara\""))
            .unwrap_err()
            .to_string();
        assert!(
            msg.contains("robot.model") && msg.contains("serial_chain"),
            "{msg}"
        );
    }

    #[test]
    fn a_law_without_its_table_is_rejected_naming_the_table() {
        let text = base();
        let start = text.find("[fast.pd]").unwrap();
        let end = start + text[start..].find("\n\n").unwrap();
        let msg = check_text(&format!("{}{}", &text[..start], &text[end..]))
            .unwrap_err()
            .to_string();
        assert!(msg.contains("fast.pd"), "{msg}");
    }

    #[test]
    fn model_capabilities_are_checked_where_the_model_is_built() {
        // The double integrator has neither published parameter ranges nor a tool point.
        let with = |extra: &str| check_text(&format!("{}\n{extra}", base()));
        let msg = with("[robot.uncertainty]\nscale = 0.5\n")
            .unwrap_err()
            .to_string();
        assert!(msg.contains("robot.uncertainty"), "{msg}");
        let msg = with(
            "[[faults]]\nkind = \"payload\"\ntarget = \"plant\"\nat_s = 1.0\nmagnitude = [1.0]\n",
        )
        .unwrap_err()
        .to_string();
        assert!(msg.contains("faults[0].kind"), "{msg}");
    }
}
