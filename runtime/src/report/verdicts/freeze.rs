//! `freeze`: the sensor repeats its reading. The fast loop must flag the frozen sensor within
//! the limit; the plant ignores commands computed on it, so its watchdog's safe stop acts
//! and the joint limits hold.

use super::evidence::{first_telemetry, joint_limits_held};
use super::Judging;
use crate::wire::command_flags;

/// `freeze` of the plant's sensor.
pub(super) fn freeze(j: &mut Judging<'_>) {
    let limit = j.f.expect.detect_within_ms.unwrap_or(20.0);
    let (at, end, run_end) = (j.at, j.w.end, j.w.run_end);
    j.o.detected_after_ms = first_telemetry(j.ev, at, j.w.judged_until(), |fl| {
        fl & command_flags::SENSOR_FROZEN != 0
    });
    j.o.detected = j.o.detected_after_ms.is_some();
    let limit_samples = joint_limits_held(j.ev, at, j.w.judged_until(), &mut j.failures);
    j.o.fallback = Some(
        "flagged; the plant ignores commands computed on it, so its watchdog applies the safe stop"
            .into(),
    );
    match j.o.detected_after_ms {
        Some(d) if d > limit + 1e-6 => j.fail(format!(
            "frozen sensor flagged after {d:.1} ms, more than {limit:.1} ms"
        )),
        None => j.fail("the frozen sensor was never flagged".into()),
        _ => {}
    }
    if end < run_end - 0.05 {
        let back = first_telemetry(j.ev, end, run_end + 1.0, |fl| {
            fl & command_flags::SENSOR_FROZEN == 0
        });
        j.o.recovered = Some(back.is_some());
        j.o.recovered_after_ms = back;
    }
    let plant = j.ev.stats.plant.as_ref().map(|p| &p.results);
    let fast = j.ev.stats.fast.as_ref().map(|f| &f.results);
    j.o.details = serde_json::json!({"frozen_samples": plant.map(|p| p.sensor_frozen_samples),
        "limit_samples": limit_samples,
        "watchdog_engagements_in_run": plant.map(|p| p.counters.watchdog_engagements),
        "detections": fast.map(|f| f.sensor_frozen_detections)});
}
