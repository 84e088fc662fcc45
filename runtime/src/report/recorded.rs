//! What the recording alone says where a process left no statistics (it was killed, or the
//! run was cut short): the fast loop's tracking, from its telemetry (the reference it followed,
//! the acceleration it commanded) paired with the plant states it acted on.

use crate::recording::RunSeries;
use crate::stats::TrackingSummary;

/// Tracking over the recorded fast-loop cycles: e = q − q_ref (the fast loop's convention) of
/// the state each cycle acted on (same sample time), E_c the RMS of the recorded v (and of
/// v_eq, where the recording has it). `None` without a recorded cycle. A cycle
/// whose state the logger lost is left out, so `samples` counts what was paired.
pub fn tracking(series: &RunSeries) -> Option<TrackingSummary> {
    let n = series.telemetry.first().map(|t| t.q_ref.len()).unwrap_or(0);
    if n == 0 {
        return None;
    }
    let mut sum_e2 = vec![0.0; n];
    let mut sum_v2 = vec![0.0; n];
    let mut sum_veq2 = vec![0.0; n];
    let mut has_eq = true;
    let mut max_abs = vec![0.0f64; n];
    let mut last = vec![0.0; n];
    let mut samples = 0u64;
    for tel in &series.telemetry {
        // The states are sorted by time; the fast loop acted on the one of its own sample time.
        let Ok(i) = series.states.binary_search_by(|s| s.t.total_cmp(&tel.t)) else {
            continue;
        };
        let q = &series.states[i].q;
        if q.len() < n || tel.v.len() < n {
            continue;
        }
        for j in 0..n {
            let e = q[j] - tel.q_ref[j];
            sum_e2[j] += e * e;
            sum_v2[j] += tel.v[j] * tel.v[j];
            match tel.v_eq.get(j) {
                Some(x) => sum_veq2[j] += x * x,
                None => has_eq = false,
            }
            max_abs[j] = max_abs[j].max(e.abs());
            last[j] = e;
        }
        samples += 1;
    }
    if samples == 0 {
        return None;
    }
    let rms = |s: &[f64]| s.iter().map(|x| (x / samples as f64).sqrt()).collect();
    Some(TrackingSummary {
        samples,
        rms_error: rms(&sum_e2),
        max_abs_error: max_abs,
        final_error: last,
        control_effort: rms(&sum_v2),
        control_effort_eq: if has_eq { rms(&sum_veq2) } else { Vec::new() },
    })
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::series::{StateSample, TelemetrySample};

    fn state(t: f64, q: f64) -> StateSample {
        StateSample {
            t,
            q: vec![q],
            qd: vec![0.0],
            tau: vec![0.0],
            flags: 0,
        }
    }

    fn tel(t: f64, q_ref: f64, v: f64) -> TelemetrySample {
        TelemetrySample {
            t,
            flags: 0,
            q_ref: vec![q_ref],
            v: vec![v],
            signals: Default::default(),
            v_eq: vec![v / 2.0],
        }
    }

    #[test]
    fn tracking_pairs_each_cycle_with_the_state_it_acted_on() {
        let series = RunSeries {
            states: vec![state(0.0, 0.0), state(0.001, 0.5), state(0.002, 1.0)],
            // The third cycle's state was lost by the logger: it is left out.
            telemetry: vec![
                tel(0.0, 1.0, 2.0),
                tel(0.001, 0.5, 0.0),
                tel(0.0025, 9.0, 9.0),
            ],
            ..Default::default()
        };
        let t = tracking(&series).unwrap();
        assert_eq!(t.samples, 2);
        assert!((t.rms_error[0] - (0.5f64).sqrt()).abs() < 1e-12);
        assert_eq!(t.max_abs_error, vec![1.0]);
        assert_eq!(t.final_error, vec![0.0]);
        assert!((t.control_effort[0] - 2.0f64.sqrt()).abs() < 1e-12);
        assert!((t.control_effort_eq[0] - 0.5f64.sqrt()).abs() < 1e-12);
        assert!(tracking(&RunSeries::default()).is_none());
    }
}
