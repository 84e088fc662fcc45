//! The check a launcher makes before it starts any process: every task of the scenario built
//! once, as each process will build it.

use super::{models, registry, FastTask, PlantTask, SlowTask};
use crate::config::{ConfigError, FaultKind, Scenario};

/// Build every task of a scenario once, as each process will: the check a launcher makes
/// before it starts any process, so that a scenario naming an unknown law, missing a table a
/// plug-in needs, or with parameters a plug-in rejects stops there, named.
pub fn check(s: &Scenario) -> Result<(), ConfigError> {
    // Names first: an unknown one is the error to report, not what a known one then misses.
    models::model(&s.robot.model, "robot")?;
    if let Some(n) = &s.nominal {
        models::model(&n.model, "nominal")?;
    }
    registry::law(&s.fast.law)?;
    registry::planner(&s.slow.planner)?;
    if let (crate::config::ReferenceKind::Equilibrium, Some(e)) =
        (s.slow.reference, &s.slow.equilibrium)
    {
        super::reference::equilibrium(s, &e.links)?;
    }
    if s.slow.reference == crate::config::ReferenceKind::Platform {
        super::reference::platform(s)?;
    }
    if s.slow.reference == crate::config::ReferenceKind::Maneuver {
        let m = super::space_robot::schedule_of(s)?;
        let first = &m.samples[0];
        for (field, have, want) in [
            ("robot.q0", s.robot.q0.clone(), first.q),
            ("robot.qd0", s.qd0(), first.qd),
        ] {
            let off = have.len() < 5
                || (0..5).any(|i| (have[i] - want[i]).abs() > 1e-6)
                || have[5..].iter().any(|z| *z != 0.0);
            if off {
                return Err(ConfigError::invalid(
                    field,
                    format!("{have:?}"),
                    format!("must be the planned maneuver's start, {want:?}, with the modes at rest (10 zeros)"),
                ));
            }
        }
    }
    let mut plant = PlantTask::from_scenario(s)?;
    FastTask::from_scenario(s)?;
    SlowTask::from_scenario(s)?;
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

    fn base() -> String {
        std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        ))
        .unwrap()
    }

    fn check_text(text: &str) -> Result<(), ConfigError> {
        check(&Scenario::from_toml(text)?)
    }

    #[test]
    fn every_shipped_scenario_builds_its_tasks() {
        let dir = concat!(env!("CARGO_MANIFEST_DIR"), "/../config");
        for e in std::fs::read_dir(dir).unwrap().flatten() {
            let p = e.path();
            if p.extension().is_some_and(|x| x == "toml") {
                let s = Scenario::load(&p).unwrap();
                check(&s).unwrap_or_else(|e| panic!("{}: {e}", p.display()));
            }
        }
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
