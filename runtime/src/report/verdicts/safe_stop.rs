//! The safe stop, judged wherever the plant's watchdog engaged around a fault, whatever the
//! fault: no joint limit crossed and every torque finite while it acts; standstill within the
//! time derived from the torque limit and the inertia; the position held where the arm came to
//! rest against the disturbance; and normal control back once the fault is over.
//!
//! Standstill is judged on a window, as a drive's standstill monitor does, not on one sample:
//! the seed-000 disturbance alone changes q̇₃ by up to 0.02 rad/s within one plant period,
//! before any controller can act. A coordinate is at standstill from `t` when it stays within
//! [`STANDSTILL_SPEED`] × [`STANDSTILL_WINDOW_S`] of `q(t)` for the whole window: its speed
//! averaged over any part of the window is below 0.01 rad/s, and it does not oscillate.

use super::Judging;
use crate::recording::series::StateSample;
use crate::wire::state_flags;
use serde::Serialize;
use serde_json::{json, Value};

/// Standstill: averaged speed below this, rad/s.
pub const STANDSTILL_SPEED: f64 = 0.01;
/// Standstill: over this window, s.
pub const STANDSTILL_WINDOW_S: f64 = 0.1;
/// The held position is kept within this of where the arm came to rest, rad.
pub const HOLD_TOLERANCE: f64 = 0.05;

/// One stretch of the safe stop, as the recording shows it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct StopStretch {
    /// When the stop began (the first period on the safe stop), s.
    pub engaged_s: f64,
    /// When fresh commands took over again, s (none within the judged window).
    pub released_s: Option<f64>,
    /// Speed of each coordinate where the stop began, rad/s.
    pub speed_at_engagement: Vec<f64>,
    /// The longest time to standstill allowed: the braking ramp from the larger of that speed
    /// and the velocity bound, plus the hold's settling, over the actuated coordinates, s.
    pub allowed_s: f64,
    /// From the engagement to standstill, s (none if not reached, or the stretch too short).
    pub standstill_after_s: Option<f64>,
    /// Largest |q − q_standstill| over the actuated coordinates until the release, rad.
    pub hold_deviation: Option<f64>,
    /// Long enough to judge standstill (allowed time plus the window).
    pub judged: bool,
}

/// The samples of one stretch: `states[k0]` is the state the stop began from.
fn stretches(states: &[&StateSample]) -> Vec<(usize, Option<usize>)> {
    let on = |s: &StateSample| s.flags & state_flags::WATCHDOG != 0;
    let mut out = Vec::new();
    let mut k = 0;
    while k < states.len() {
        if on(states[k]) {
            // The flagged state ends the first period on the safe stop; it began at the one
            // before.
            let begin = k.saturating_sub(1);
            let mut end = k;
            while end < states.len() && on(states[end]) {
                end += 1;
            }
            out.push((begin, (end < states.len()).then_some(end)));
            k = end;
        } else {
            k += 1;
        }
    }
    out
}

/// Judge every stretch of the safe stop in the fault's window; returns the details (null when
/// the watchdog never engaged there).
pub(super) fn judge(j: &mut Judging<'_>) -> Value {
    let (from, until) = (j.at, j.w.judged_until());
    // One state before the window too: the stop may begin with the fault's first period.
    let states: Vec<&StateSample> = j.ev.series.states_in(from - 0.002, until).collect();
    let found = stretches(&states);
    if found.is_empty() {
        return Value::Null;
    }
    let Some(plant) = j.plant().map(|p| p.safe_stop.clone()) else {
        return Value::Null;
    };
    let n = plant.actuated.len();
    let stop = Stop {
        actuated: (0..n).filter(|&i| plant.actuated[i]).collect(),
        plant,
    };
    let mut out = Vec::new();
    for (begin, end) in found {
        let o = judge_stretch(j, &stop, &states, begin, end);
        // Once the fault is over, commands must come back.
        if o.released_s.is_none() && j.w.end + 0.25 < until && until < j.w.run_end {
            j.fail(format!(
                "the plant was still on its safe stop {:.0} ms after the fault ended",
                (until - j.w.end) * 1e3
            ));
        }
        out.push(o);
    }
    json!(out)
}

/// The plant's safe stop as configured, and the coordinates it brakes.
struct Stop {
    plant: crate::stats::SafeStopReport,
    actuated: Vec<usize>,
}

/// One stretch, `states[begin]` the state it began from, `states[end]` the first released.
fn judge_stretch(
    j: &mut Judging<'_>,
    stop: &Stop,
    states: &[&StateSample],
    begin: usize,
    end: Option<usize>,
) -> StopStretch {
    let (plant, actuated) = (&stop.plant, &stop.actuated);
    let n = plant.actuated.len();
    let s0 = states[begin];
    let last = end.map(|e| e - 1).unwrap_or(states.len() - 1);
    let speed: Vec<f64> = s0.qd.iter().take(n).map(|v| v.abs()).collect();
    let allowed = actuated
        .iter()
        .map(|&i| {
            let bound = plant.velocity_bound.get(i).copied().unwrap_or(0.0);
            speed[i].max(bound) / plant.brake_decel[i]
        })
        .fold(0.0, f64::max)
        + plant.settle_s;
    let engaged = s0.t;
    let stretch_end = states[last].t;
    let judged = stretch_end - engaged >= allowed + STANDSTILL_WINDOW_S;
    let mut o = StopStretch {
        engaged_s: engaged,
        released_s: end.map(|e| states[e].t),
        speed_at_engagement: speed,
        allowed_s: allowed,
        standstill_after_s: None,
        hold_deviation: None,
        judged,
    };
    judge_bounded(j, &states[begin..=last], engaged);
    if !judged {
        return o;
    }
    match standstill_from(&states[begin..=last], actuated) {
        Some(k) => {
            let on = &states[begin + k..=last];
            let after = on[0].t - engaged;
            o.standstill_after_s = Some(after);
            let q_s = &on[0].q;
            let dev = on
                .iter()
                .flat_map(|s| actuated.iter().map(move |&i| (s.q[i] - q_s[i]).abs()))
                .fold(0.0, f64::max);
            o.hold_deviation = Some(dev);
            if after > allowed + 1e-9 {
                j.fail(format!(
                    "standstill {:.0} ms after the safe stop began, more than the {:.0} ms derived",
                    after * 1e3,
                    allowed * 1e3
                ));
            }
            if dev >= HOLD_TOLERANCE {
                j.fail(format!(
                    "the held position moved by {dev:.3} rad, more than {HOLD_TOLERANCE} rad"
                ));
            }
        }
        None => j.fail(format!(
            "no standstill during a {:.0} ms safe stop (derived: within {:.0} ms)",
            (stretch_end - engaged) * 1e3,
            allowed * 1e3
        )),
    }
    o
}

/// No limit crossed (from inside them) and nothing non-finite while the stop acts (`on`: the
/// stretch's states, the first the one it began from).
fn judge_bounded(j: &mut Judging<'_>, on: &[&StateSample], engaged: f64) {
    let outside = on
        .iter()
        .filter(|s| s.flags & state_flags::LIMIT != 0)
        .count();
    let inside_before = on[0].flags & state_flags::LIMIT == 0;
    if inside_before && outside > 0 {
        j.fail(format!(
            "{outside} state(s) outside the joint limits during the safe stop from {engaged:.3} s"
        ));
    }
    let non_finite = on
        .iter()
        .filter(|s| {
            s.q.iter()
                .chain(&s.qd)
                .chain(&s.tau)
                .any(|x| !x.is_finite())
        })
        .count();
    if non_finite > 0 {
        j.fail(format!(
            "{non_finite} state(s) with a non-finite value during the safe stop"
        ));
    }
}

/// The first state of `on` from which every actuated coordinate stays within the standstill
/// tolerance for a whole window (none before the stretch ends).
fn standstill_from(on: &[&StateSample], actuated: &[usize]) -> Option<usize> {
    let tol = STANDSTILL_SPEED * STANDSTILL_WINDOW_S;
    let stretch_end = on.last()?.t;
    (0..on.len()).find(|&k| {
        let t0 = on[k].t;
        if t0 + STANDSTILL_WINDOW_S > stretch_end {
            return false;
        }
        on[k..]
            .iter()
            .take_while(|s| s.t <= t0 + STANDSTILL_WINDOW_S)
            .all(|s| actuated.iter().all(|&i| (s.q[i] - on[k].q[i]).abs() <= tol))
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn st(t: f64, watchdog: bool) -> StateSample {
        StateSample {
            t,
            q: vec![0.0],
            qd: vec![0.0],
            tau: vec![0.0],
            flags: if watchdog { state_flags::WATCHDOG } else { 0 },
        }
    }

    #[test]
    fn a_stretch_begins_one_state_before_its_first_flag_and_ends_at_the_release() {
        let s: Vec<StateSample> = (0..10)
            .map(|k| st(k as f64, (3..6).contains(&k) || k >= 8))
            .collect();
        let r: Vec<&StateSample> = s.iter().collect();
        assert_eq!(stretches(&r), vec![(2, Some(6)), (7, None)]);
    }
}
