//! `cpu_load`: a busy process on a core. Nothing to detect: the loops run on and their misses
//! are counted; the verdict sets latency and misses during the load beside the quiet rest of
//! the run, per loop, from the interval logs (realtime runs; lockstep has no wall-clock timing).

use super::evidence::load_comparison;
use super::Judging;
use crate::config::ClockMode;
use serde_json::Value;

/// `cpu_load` on a core.
pub(super) fn cpu_load(j: &mut Judging<'_>) {
    j.o.detected = true;
    j.o.fallback = Some("none: the loops run on, misses are counted".into());
    let s = j.ev.scenario;
    let mut loops = serde_json::Map::new();
    for (role, timing) in [
        ("plant", s.plant.timing),
        ("fast", s.fast.timing),
        ("slow", s.slow.timing),
    ] {
        if let Some(c) = load_comparison(j.ev, role, timing.deadline_ns(), j.at, j.w.end) {
            loops.insert(role.into(), c);
        }
    }
    if loops.is_empty() && s.scenario.clock == ClockMode::Realtime {
        j.fail("no interval logs to compare the load against".into());
    }
    j.o.details = Value::Object(loops);
}
