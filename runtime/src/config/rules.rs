//! The rules that span sections, in one place: how the loops' periods relate, how long a run
//! is in ticks, and how seed 000 splits the acceleration budget between the MPC and the sliding
//! mode. Each section checks its own fields; a plug-in's own requirements (a law that needs a
//! table) are checked where the task registry builds it.

use super::error::{invalid, ConfigError};
use super::Scenario;

/// Check the rules between sections of an otherwise valid scenario.
pub fn check(s: &Scenario) -> Result<(), ConfigError> {
    let plant = s.plant.timing.period_us;
    if s.fast.timing.period_us != plant {
        return Err(invalid(
            "fast.period_us",
            s.fast.timing.period_us,
            format!("must equal plant.period_us ({plant})"),
        ));
    }
    if !s.slow.timing.period_us.is_multiple_of(plant) {
        return Err(invalid(
            "slow.period_us",
            s.slow.timing.period_us,
            format!("must be a multiple of plant.period_us ({plant})"),
        ));
    }
    if ticks(s) == 0 {
        return Err(invalid(
            "scenario.duration_s",
            s.scenario.duration_s,
            "is shorter than one plant period",
        ));
    }
    if s.realtime.spin_us >= plant {
        return Err(invalid(
            "realtime.spin_us",
            s.realtime.spin_us,
            "must be shorter than the plant period",
        ));
    }
    Ok(())
}

/// The rules that depend on the machine a run starts on: every `core` a loop is pinned to, and
/// every core a `cpu_load` fault loads, must exist among its `cpus` online cores.
pub fn check_machine(s: &Scenario, cpus: usize) -> Result<(), ConfigError> {
    for (section, timing) in [
        ("plant", &s.plant.timing),
        ("fast", &s.fast.timing),
        ("slow", &s.slow.timing),
        ("logger", &s.logger.timing),
        // The live view's core matters only where it runs.
        ("live", &s.live.timing),
        ("bridge", &s.bridge.timing),
    ]
    .into_iter()
    .filter(|(section, _)| {
        (*section != "live" || s.live.enabled()) && (*section != "bridge" || s.bridge.enabled())
    }) {
        if let Some(c) = timing.core.filter(|c| *c >= cpus) {
            return Err(invalid(
                format!("{section}.core"),
                c,
                format!("this machine has {cpus} cores online (0..={})", cpus - 1),
            ));
        }
    }
    for (i, f) in s.faults.iter().enumerate() {
        let core = f
            .target
            .strip_prefix("core")
            .and_then(|c| c.parse::<usize>().ok());
        if core.is_some_and(|c| c >= cpus) {
            return Err(invalid(
                format!("faults[{i}].target"),
                &f.target,
                format!(
                    "this machine has {cpus} cores online (core0..core{})",
                    cpus - 1
                ),
            ));
        }
    }
    Ok(())
}

/// Plant ticks in the run: states 0..=ticks are produced.
pub fn ticks(s: &Scenario) -> u64 {
    (s.scenario.duration_s * 1e6 / s.plant.timing.period_us as f64).round() as u64
}

/// Plant ticks per slow-loop period.
pub fn slow_ratio(s: &Scenario) -> u64 {
    s.slow.timing.period_us / s.plant.timing.period_us
}

/// The sliding mode's switching gain U_max of joint `i` (0 without `[fast.ism]`).
pub fn ism_gain(s: &Scenario, i: usize) -> f64 {
    s.fast
        .ism
        .as_ref()
        .and_then(|m| m.gain.get(i).copied())
        .unwrap_or(0.0)
}

/// Seed 000's split of the acceleration budget: the MPC may use v_max − U_max of joint `i`, the
/// sliding mode keeps the rest. The same bound holds with the sliding mode switched off, so the
/// comparison "MPC alone" changes one thing only. Infinite without `[constraints]`.
pub fn mpc_input_bound(s: &Scenario, i: usize) -> f64 {
    let v = s
        .constraints
        .as_ref()
        .and_then(|c| c.v_max.get(i).copied())
        .unwrap_or(f64::INFINITY);
    v - ism_gain(s, i)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::parse_fault_arg;

    fn scenario() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        )))
        .unwrap()
    }

    #[test]
    fn a_core_the_machine_lacks_is_named() {
        let s = scenario();
        check_machine(&s, 2).unwrap();
        let e = check_machine(&s, 1).unwrap_err().to_string();
        assert!(e.contains("slow.core") && e.contains("1 cores"), "{e}");
        let mut s = scenario();
        s.slow.timing.core = None;
        s.logger.timing.core = None;
        s.faults = vec![parse_fault_arg("kind=cpu_load,target=core1,at_s=1,duration_s=1").unwrap()];
        let e = check_machine(&s, 1).unwrap_err().to_string();
        assert!(e.contains("faults[0].target"), "{e}");
    }
}
