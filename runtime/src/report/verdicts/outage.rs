//! `kill` and `pause`: a process gone (dead, or stopped), and back after a restart or a resume.
//! The contract per target: a slow outage is noticed by the fast loop within one plan horizon
//! (its terminal law takes over); a fast outage by the plant's watchdog within W (its safe
//! stop takes over: judged in `safe_stop.rs`); a logger outage by nobody (no control path waits
//! for it), and what was recorded before it stays readable. A bridge's outage (this host's or
//! the other's) cuts the link: to the fast loop it is a slow outage, and judged as one.

use super::evidence::{
    applied_wall, engagements_within, entries_within, first_state, first_telemetry,
    joint_limits_held,
};
use super::Judging;
use crate::config::FaultKind;
use crate::wire::{command_flags, state_flags};

/// `kill`, judged by its target.
pub(super) fn kill(j: &mut Judging<'_>) {
    outage(j)
}

/// `pause`, judged by its target.
pub(super) fn pause(j: &mut Judging<'_>) {
    outage(j)
}

fn outage(j: &mut Judging<'_>) {
    match j.f.target.as_str() {
        // The link gone is, to the fast loop, the slow loop gone: no new plans.
        "slow" | "bridge" | "remote_bridge" => slow(j),
        "fast" => fast(j),
        _ => logger(j),
    }
}

fn slow(j: &mut Judging<'_>) {
    let s = j.ev.scenario;
    let fast_period_ms = s.fast.timing.period_us as f64 * 1e-3;
    let horizon_ms = s.slow.horizon_ns() as f64 * 1e-6;
    // The fast loop must notice the stale plan within one horizon and run its terminal law; a
    // plan published just before the fault stays valid that long.
    let limit =
        j.f.expect
            .detect_within_ms
            .unwrap_or(horizon_ms + 2.0 * fast_period_ms);
    let (at, end, run_end) = (j.at, j.w.end, j.w.run_end);
    let outage_ms = (end - at) * 1e3;
    j.o.detected_after_ms = first_telemetry(j.ev, at, j.w.judged_until(), |fl| {
        fl & command_flags::FALLBACK_LAW != 0
    });
    j.o.detected = j.o.detected_after_ms.is_some();
    j.o.fallback = Some("fast loop: terminal LQ law (saturated) toward the last plan's end".into());
    match j.o.detected_after_ms {
        Some(d) if d > limit + 1e-6 => j.fail(format!(
            "stale plan noticed after {d:.1} ms, more than {limit:.1} ms"
        )),
        None if outage_ms > limit => j.fail(format!(
            "no fallback during a {outage_ms:.0} ms outage of the slow loop"
        )),
        _ => {}
    }
    if let Some(r) = j.resumed.filter(|r| *r < run_end - 0.05) {
        let back = first_telemetry(j.ev, r, run_end + 1.0, |fl| {
            fl & command_flags::FALLBACK_LAW == 0
        });
        j.o.recovered = Some(back.is_some());
        j.o.recovered_after_ms = back;
        if back.is_none() {
            j.fail("the fast loop never followed a new plan after the restart".into());
        }
    }
    let fallback_cycles = j.ev.stats.fast.as_ref().map(|f| f.results.fallback_cycles);
    j.o.details = serde_json::json!({"outage_ms": outage_ms, "detect_limit_ms": limit,
        "fast_fallback_cycles": fallback_cycles});
}

fn fast(j: &mut Judging<'_>) {
    let limit =
        j.f.expect
            .detect_within_ms
            .unwrap_or(j.ev.scenario.plant.watchdog_ms + 2.0 * j.plant_period_ms());
    let (at, end, run_end) = (j.at, j.w.end, j.w.run_end);
    let outage_ms = (end - at) * 1e3;
    j.o.detected_after_ms = first_state(j.ev, at, j.w.judged_until(), |st| {
        st.flags & state_flags::WATCHDOG != 0
    });
    j.o.detected = j.o.detected_after_ms.is_some();
    j.o.fallback =
        Some("plant: safe stop (brake within the torque limit, then hold the position)".into());
    match j.o.detected_after_ms {
        Some(d) if d > limit + 1e-6 => j.fail(format!(
            "watchdog engaged after {d:.1} ms, more than {limit:.1} ms"
        )),
        None if outage_ms > limit => j.fail(format!(
            "no watchdog during a {outage_ms:.0} ms outage of the fast loop"
        )),
        _ => {}
    }
    let limit_samples = joint_limits_held(j.ev, at, j.w.judged_until(), &mut j.failures);
    if let Some(r) = j.resumed.filter(|r| *r < run_end - 0.05) {
        let back = first_state(j.ev, r, run_end + 1.0, |st| {
            st.flags & state_flags::WATCHDOG == 0
        });
        j.o.recovered = Some(back.is_some());
        j.o.recovered_after_ms = back;
        if back.is_none() {
            j.fail("the plant never got fresh commands after the restart".into());
        }
    }
    let watchdog_periods = (j.ev.stats.plant.as_ref()).map(|p| p.results.counters.watchdog_periods);
    j.o.details = serde_json::json!({"outage_ms": outage_ms, "detect_limit_ms": limit,
        "limit_samples": limit_samples, "watchdog_periods": watchdog_periods});
}

fn logger(j: &mut Judging<'_>) {
    // The logger: control must not notice at all.
    j.o.detected = true;
    j.o.fallback = Some("none needed: no control path waits for the logger".into());
    // Engagements of the watchdog or the fallback law from the fault on (the log of that time
    // is what the logger lost; the processes kept the times themselves).
    let (at, until) = (j.at, j.w.judged_until());
    let entries = j.plant().map(|p| p.watchdog_entries_s.clone());
    let (own, stalls) = entries
        .as_ref()
        .map(|e| engagements_within(j.ev, e, at, until))
        .unwrap_or_default();
    let watchdog = entries.map(|_| own.len() as u64);
    let fallbacks = j
        .fast()
        .map(|f| entries_within(&f.fallback_entries_s, at, until));
    let (w, f) = (watchdog.unwrap_or(0), fallbacks.unwrap_or(0));
    if w > 0 || f > 0 {
        j.fail(format!(
            "control was affected: {w} watchdog engagement(s), {f} fallback entry(ies)"
        ));
    }
    j.host_stalls(&stalls);
    // A kill loses at most the chunk being written: the first segment must reach to within one
    // flush interval (plus two logger periods) of the kill, in wall time.
    let ev = j.ev;
    let first = ev.series.segments.first();
    let acted = if j.f.kind == FaultKind::Kill {
        "kill"
    } else {
        "stop"
    };
    let kill_wall = applied_wall(ev, j.index, acted);
    let allowed_ns = crate::recording::McapLog::FLUSH_EVERY_NS
        + 2 * ev.scenario.logger.timing.period_ns()
        + 100_000_000;
    let lost_ns = match (first, kill_wall) {
        (Some(g), Some(k)) if g.error.is_none() => g.last_publish_ns.map(|t| k.saturating_sub(t)),
        _ => None,
    };
    match lost_ns {
        Some(l) if l <= allowed_ns => {}
        _ => j.fail(format!(
            "the log before the fault is not readable up to it: {:?} ms before the kill are missing, at most {} ms may be",
            lost_ns.map(|l| l / 1_000_000),
            allowed_ns / 1_000_000
        )),
    }
    if j.f.kind == FaultKind::Kill {
        if let Some(r) = j.resumed.filter(|r| *r < j.w.run_end - 0.2) {
            let seg = ev.series.segments.get(1);
            let ok = seg.is_some_and(|g| g.error.is_none() && g.messages > 0);
            j.o.recovered = Some(ok);
            j.o.recovered_after_ms = seg
                .and_then(|g| g.state_span_s)
                .map(|(a, _)| ((a - r) * 1e3).max(0.0));
            if !ok {
                j.fail("the restarted logger wrote no readable segment".into());
            }
        }
    }
    j.o.details = serde_json::json!({"segments": ev.series.segments,
        "watchdog_engagements": watchdog, "fallback_entries": fallbacks, "host_stalls": stalls});
}
