//! `delay`: extra compute in every cycle of a loop. The loop misses its deadlines (counted);
//! a delayed slow loop's plans stay valid as long as the delay is shorter than the rest of the
//! horizon, so the fast loop must not fall back.

use super::Judging;
use crate::wire::command_flags;

/// `delay`, of the fast or the slow loop.
pub(super) fn delay(j: &mut Judging<'_>) {
    let slow_target = j.f.target == "slow";
    let (misses, delayed, busy) = if slow_target {
        let st = j.ev.stats.slow.as_ref();
        j.slow();
        (
            st.and_then(|s| s.loop_summary.as_ref())
                .map(|l| l.deadline_misses),
            st.map(|s| s.results.delayed_cycles),
            st.map(|s| s.results.busy_cycles),
        )
    } else {
        let st = j.ev.stats.fast.as_ref();
        j.fast();
        (
            st.and_then(|s| s.loop_summary.as_ref())
                .map(|l| l.deadline_misses),
            st.map(|s| s.results.delayed_cycles),
            None,
        )
    };
    j.o.detected = misses.is_some_and(|m| m > 0);
    j.o.fallback = Some(if slow_target {
        "fast loop follows the still-valid part of the last plan".into()
    } else {
        "plant holds the last command, watchdog after W".into()
    });
    if misses == Some(0) {
        j.fail(format!(
            "{} delayed cycle(s) but no deadline miss counted",
            delayed.unwrap_or(0)
        ));
    }
    let fallback_cycles =
        j.ev.series
            .telemetry_in(j.at, j.w.judged_until())
            .filter(|t| t.flags & command_flags::FALLBACK_LAW != 0)
            .count();
    let s = j.ev.scenario;
    let horizon_ms = s.slow.horizon_ns() as f64 * 1e-6;
    if slow_target
        && j.f.delay_ms < horizon_ms - s.slow.timing.period_us as f64 * 1e-3
        && fallback_cycles > 0
    {
        j.fail(format!(
            "{fallback_cycles} fast cycle(s) on the fallback law although every plan stayed valid"
        ));
    }
    j.o.details = serde_json::json!({"deadline_misses": misses, "delayed_cycles": delayed,
        "busy_cycles": busy, "fallback_cycles": fallback_cycles});
}
