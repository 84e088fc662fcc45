//! What the verdicts read from a run: the recording in windows of simulated time, the
//! launcher's record of the faults it carried out, and the loops' interval logs.

use super::super::document::AppliedFault;
use super::Evidence;
use crate::metrics::{read_hlog, LatencyHistogram, LoggedInterval};
use crate::recording::series::StateSample;
use crate::wire::state_flags;
use serde_json::Value;

/// The span a fault is judged over.
pub(super) struct Window {
    /// End of the fault (restart, resume, window end; the run end when it never ends).
    pub end: f64,
    /// End of the run.
    pub run_end: f64,
}

impl Window {
    /// The fault and the half second after it, within the run.
    pub fn judged_until(&self) -> f64 {
        (self.end + 0.5).min(self.run_end + 1e-9)
    }
}

/// |q − q_ref| over the joints of one state.
pub(super) fn error_of(ev: &Evidence<'_>, s: &StateSample) -> f64 {
    s.q.iter()
        .enumerate()
        .map(|(i, q)| (q - (ev.reference)(i, s.t)).abs())
        .fold(0.0, f64::max)
}

/// The largest tracking error over [from, to), if any state was recorded there.
pub(super) fn max_error(ev: &Evidence<'_>, from: f64, to: f64) -> Option<f64> {
    ev.series
        .states_in(from, to)
        .map(|s| error_of(ev, s))
        .reduce(f64::max)
}

/// Constraint violations (states and commanded accelerations) over [from, to).
pub(super) fn violations(ev: &Evidence<'_>, from: f64, to: f64) -> u64 {
    let Some(c) = &ev.scenario.constraints else {
        return 0;
    };
    let outside = |x: &[f64], max: &[f64]| {
        x.iter()
            .zip(max)
            .any(|(x, m)| !x.is_finite() || x.abs() > *m)
    };
    let states = ev
        .series
        .states_in(from, to)
        .filter(|s| outside(&s.q, &c.q_max) || outside(&s.qd, &c.qd_max))
        .count();
    let v_max: Vec<f64> = c.v_max.iter().map(|v| v * (1.0 + 1e-12)).collect();
    let inputs = ev
        .series
        .telemetry_in(from, to)
        .filter(|t| outside(&t.v, &v_max))
        .count();
    (states + inputs) as u64
}

/// First time at or after `from` where `pred` holds on a state, as ms after `from`.
pub(super) fn first_state(
    ev: &Evidence<'_>,
    from: f64,
    to: f64,
    pred: impl Fn(&StateSample) -> bool,
) -> Option<f64> {
    ev.series
        .states_in(from, to)
        .find(|s| pred(s))
        .map(|s| (s.t - from) * 1e3)
}

/// First time at or after `from` where `pred` holds on the telemetry's flags, ms after `from`.
pub(super) fn first_telemetry(
    ev: &Evidence<'_>,
    from: f64,
    to: f64,
    pred: impl Fn(u32) -> bool,
) -> Option<f64> {
    ev.series
        .telemetry_in(from, to)
        .find(|t| pred(t.flags))
        .map(|t| (t.t - from) * 1e3)
}

/// The contract when no controller acts: joint limits held (if the arm was inside them at the
/// fault) and no non-finite value. Returns the samples outside the limits.
pub(super) fn joint_limits_held(
    ev: &Evidence<'_>,
    at: f64,
    until: f64,
    failures: &mut Vec<String>,
) -> usize {
    let inside_before = ev
        .series
        .states_in(0.0, at)
        .last()
        .is_none_or(|st| st.flags & state_flags::LIMIT == 0);
    let limit_samples = ev
        .series
        .states_in(at, until)
        .filter(|st| st.flags & state_flags::LIMIT != 0)
        .count();
    if inside_before && limit_samples > 0 {
        failures.push(format!("{limit_samples} state(s) outside the joint limits"));
    }
    let non_finite = ev
        .series
        .states_in(at, until)
        .filter(|st| {
            st.q.iter()
                .chain(&st.qd)
                .chain(&st.tau)
                .any(|x| !x.is_finite())
        })
        .count();
    if non_finite > 0 {
        failures.push(format!("{non_finite} state(s) with a non-finite value"));
    }
    limit_samples
}

/// The host stall at `t` (s), if there was one: the largest wake-up latency of the plant and
/// the fast loop in the 100 ms intervals of their interval logs that overlap [t − 0.1, t + 0.1],
/// in µs, when it reaches the watchdog time less one plant period. The loops were then not run
/// by the machine for that long, so the commands aged on the host, not through the fault. None
/// in lockstep (no interval logs: a lockstep run has no host stall) or when the loops were on
/// time.
pub(super) fn host_stall_at(ev: &Evidence<'_>, t: f64) -> Option<f64> {
    let s = ev.scenario;
    let limit_ns = (s.plant.watchdog_ms * 1e6) as u64
        - s.plant
            .timing
            .period_ns()
            .min((s.plant.watchdog_ms * 1e6) as u64);
    let worst = ["plant", "fast"]
        .iter()
        .filter_map(|role| {
            let text =
                std::fs::read_to_string(crate::layout::hlog_file(ev.dir, role, "wakeup_latency"))
                    .ok()?;
            read_hlog(&text)
                .iter()
                .filter(|iv| iv.start_s < t + 0.1 && iv.start_s + iv.duration_s > t - 0.1)
                .map(|iv| iv.histogram.max())
                .max()
        })
        .max()?;
    (worst >= limit_ns).then_some(worst as f64 * 1e-3)
}

/// The watchdog engagements at `times` (s) in [from, until), split into those of the fault and
/// those of host stalls (with the stall's wake-up latency, µs).
pub(super) fn engagements_within(
    ev: &Evidence<'_>,
    times: &[f64],
    from: f64,
    until: f64,
) -> (Vec<f64>, Vec<(f64, f64)>) {
    let mut own = Vec::new();
    let mut stalls = Vec::new();
    for &t in times.iter().filter(|t| **t >= from && **t < until) {
        match host_stall_at(ev, t) {
            Some(us) => stalls.push((t, us)),
            None => own.push(t),
        }
    }
    (own, stalls)
}

/// How many of the engagement times `times` (s) fall in [from, until).
pub(super) fn entries_within(times: &[f64], from: f64, until: f64) -> u64 {
    times.iter().filter(|t| **t >= from && **t < until).count() as u64
}

fn applied<'a>(ev: &Evidence<'a>, index: usize, action: &str) -> Option<&'a AppliedFault> {
    ev.applied
        .iter()
        .find(|a| a.index == index && a.action == action)
}

/// Simulated time the launcher carried out `action` of fault `index`, s.
pub(super) fn applied_at(ev: &Evidence<'_>, index: usize, action: &str) -> Option<f64> {
    applied(ev, index, action).map(|a| a.sim_s)
}

/// Wall-clock time the launcher carried out `action` of fault `index`, ns.
pub(super) fn applied_wall(ev: &Evidence<'_>, index: usize, action: &str) -> Option<u64> {
    applied(ev, index, action).map(|a| a.wall_ns)
}

/// Wake-up latency and response of one loop during [at, end) against the rest of the run
/// (after its first 0.2 s), from its interval logs: p99 and max in µs, and deadline misses
/// (responses beyond the deadline), the quiet ones scaled to the window's length.
pub(super) fn load_comparison(
    ev: &Evidence<'_>,
    role: &str,
    deadline_ns: u64,
    at: f64,
    end: f64,
) -> Option<Value> {
    let read = |metric: &str| {
        std::fs::read_to_string(crate::layout::hlog_file(ev.dir, role, metric))
            .ok()
            .map(|t| read_hlog(&t))
    };
    let wake = read("wakeup_latency")?;
    let resp = read("response")?;
    let split = |ivs: &[LoggedInterval]| {
        let mut during = LatencyHistogram::new();
        let mut quiet = LatencyHistogram::new();
        let (mut t_during, mut t_quiet) = (0.0, 0.0);
        for iv in ivs {
            let mid = iv.start_s + 0.5 * iv.duration_s;
            if mid >= at && mid < end {
                during.add(&iv.histogram);
                t_during += iv.duration_s;
            } else if iv.start_s >= 0.2 {
                quiet.add(&iv.histogram);
                t_quiet += iv.duration_s;
            }
        }
        (during, quiet, t_during, t_quiet)
    };
    let (wd, wq, _, _) = split(&wake);
    let (rd, rq, td, tq) = split(&resp);
    let us = |ns: u64| ns as f64 * 1e-3;
    let quiet_misses = rq.count_above(deadline_ns) as f64 * if tq > 0.0 { td / tq } else { 0.0 };
    Some(serde_json::json!({
        "during": {"seconds": td, "wakeup_p99_us": us(wd.quantile_ns(0.99)), "wakeup_max_us": us(wd.max_ns()),
                   "response_p99_us": us(rd.quantile_ns(0.99)), "deadline_misses": rd.count_above(deadline_ns)},
        "quiet": {"seconds": tq, "wakeup_p99_us": us(wq.quantile_ns(0.99)), "wakeup_max_us": us(wq.max_ns()),
                  "response_p99_us": us(rq.quantile_ns(0.99)), "deadline_misses_per_window": quiet_misses},
    }))
}
