//! `noise_burst`, `payload` and `disturbance`: matched uncertainty. Nothing to detect: the
//! inner loop must absorb it, without the plant's watchdog engaging, and the tracking error
//! must come back within twice its baseline once a finite fault ends.

use super::evidence::{engagements_within, error_of};
use super::Judging;

/// `noise_burst` on the sensor.
pub(super) fn noise_burst(j: &mut Judging<'_>) {
    absorbed(j)
}

/// `payload`: a step of the payload mass.
pub(super) fn payload(j: &mut Judging<'_>) {
    absorbed(j)
}

/// `disturbance`: a step or sinusoid of matched disturbance.
pub(super) fn disturbance(j: &mut Judging<'_>) {
    absorbed(j)
}

fn absorbed(j: &mut Judging<'_>) {
    j.o.detected = false;
    j.o.fallback = Some("none: the controller absorbs it".into());
    let (at, until) = (j.at, j.w.judged_until());
    let entries = j.plant().map(|p| p.watchdog_entries_s.clone());
    let (own, stalls) = entries
        .map(|e| engagements_within(j.ev, &e, at, until))
        .unwrap_or_default();
    if !own.is_empty() {
        j.fail(format!(
            "{} watchdog engagement(s) during the fault",
            own.len()
        ));
    }
    j.host_stalls(&stalls);
    let (end, run_end) = (j.w.end, j.w.run_end);
    if j.f.end_ns() != u64::MAX && end < run_end - 0.05 {
        if let Some(base) = j.o.max_error_before {
            // Back within twice the baseline (and a floor for a baseline near zero).
            let band = 2.0 * base + 1e-3;
            let ev = j.ev;
            let back = ev
                .series
                .states_in(end, run_end + 1.0)
                .find(|st| error_of(ev, st) <= band)
                .map(|st| (st.t - end) * 1e3);
            j.o.recovered = Some(back.is_some());
            j.o.recovered_after_ms = back;
        }
    }
    let noisy =
        j.ev.stats
            .plant
            .as_ref()
            .map(|p| p.results.sensor_noisy_samples);
    j.o.details = serde_json::json!({"noisy_samples": noisy, "host_stalls": stalls});
}
