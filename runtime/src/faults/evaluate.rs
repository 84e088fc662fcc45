//! The judgement: for every fault of a plan, what happened around it, from the recording and
//! the processes' statistics, against what the safety contract expects.
//!
//! Times are simulated time. External faults (kill, pause, cpu load) are judged from the time
//! the launcher carried them out; the others from their planned time, which the processes use.

use crate::config::{FaultKind, FaultSpec, Scenario};
use crate::recording::series::{RunSeries, StateSample};
use crate::wire::{command_flags, state_flags, Role};
use serde::Serialize;
use serde_json::Value;

/// What happened around one fault, and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct FaultOutcome {
    /// Fault kind.
    pub kind: &'static str,
    /// Target.
    pub target: String,
    /// Simulated time the fault acted, s.
    pub at_s: f64,
    /// The receiver (or the launcher) noticed it.
    pub detected: bool,
    /// From the fault to its detection, ms of simulated time.
    pub detected_after_ms: Option<f64>,
    /// What the receiver fell back to.
    pub fallback: Option<String>,
    /// Normal operation resumed after the fault ended (null: not expected in this run).
    pub recovered: Option<bool>,
    /// From the end of the fault (restart, resume, end of window) to normal operation, ms.
    pub recovered_after_ms: Option<f64>,
    /// Largest tracking error |q − q_ref| over the joints, during the fault and 0.5 s after.
    pub max_error_during: Option<f64>,
    /// The same over an equally long window just before the fault (the baseline).
    pub max_error_before: Option<f64>,
    /// Constraint violations (samples) during the fault and 0.5 s after.
    pub violations_during: u64,
    /// "pass" or "fail".
    pub outcome: &'static str,
    /// Why, in words.
    pub why: String,
    /// Kind-specific counts behind the verdict.
    pub details: Value,
}

/// Everything the judgement reads.
pub struct Evidence<'a> {
    /// The run's scenario (with fault times resolved).
    pub scenario: &'a Scenario,
    /// The recording.
    pub series: &'a RunSeries,
    /// Process statistics by role name (`stats/<role>.json`), `Null` when missing.
    pub stats: &'a dyn Fn(Role) -> Value,
    /// The launcher's applied actions (`[{index, action, planned_s, sim_s, pid}]`).
    pub applied: &'a Value,
    /// The run directory (interval logs).
    pub dir: &'a std::path::Path,
}

fn extra<'v>(stats: &'v Value, key: &str) -> &'v Value {
    &stats["extra"][key]
}

fn num(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

/// Judge every fault of the plan.
pub fn evaluate(ev: &Evidence<'_>) -> Vec<FaultOutcome> {
    ev.scenario
        .faults
        .iter()
        .enumerate()
        .map(|(i, f)| judge(ev, i, f))
        .collect()
}

/// Wake-up latency and response of one loop during [at, end) against the rest of the run
/// (after its first 0.2 s), from its interval logs: p99 and max in µs, and deadline misses
/// (responses beyond the deadline), the quiet ones scaled to the window's length.
fn load_comparison(
    ev: &Evidence<'_>,
    role: &str,
    deadline_ns: u64,
    at: f64,
    end: f64,
) -> Option<Value> {
    let read = |metric: &str| {
        let path = ev
            .dir
            .join(crate::process::HGRM_DIR)
            .join(format!("{role}_{metric}.hlog"));
        std::fs::read_to_string(path)
            .ok()
            .map(|t| crate::metrics::read_hlog(&t))
    };
    let wake = read("wakeup_latency")?;
    let resp = read("response")?;
    let split = |ivs: &[crate::metrics::LoggedInterval]| {
        let mut during = crate::metrics::LatencyHistogram::new();
        let mut quiet = crate::metrics::LatencyHistogram::new();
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

/// How many of the engagement times `v` (s) fall in [from, until).
fn entries_within(v: &Value, from: f64, until: f64) -> u64 {
    v.as_array()
        .map(|a| {
            a.iter()
                .filter_map(Value::as_f64)
                .filter(|t| *t >= from && *t < until)
                .count() as u64
        })
        .unwrap_or(0)
}

fn applied_wall(ev: &Evidence<'_>, index: usize, action: &str) -> Option<u64> {
    ev.applied.as_array()?.iter().find_map(|a| {
        (num(&a["index"]) as usize == index && a["action"] == action)
            .then(|| a["wall_ns"].as_u64())
            .flatten()
    })
}

fn applied_at(ev: &Evidence<'_>, index: usize, action: &str) -> Option<f64> {
    ev.applied.as_array()?.iter().find_map(|a| {
        (num(&a["index"]) as usize == index && a["action"] == action)
            .then(|| a["sim_s"].as_f64())
            .flatten()
    })
}

struct Window {
    /// End of the fault (restart, resume, window end; the run end when it never ends).
    end: f64,
    run_end: f64,
}

impl Window {
    fn judged_until(&self) -> f64 {
        (self.end + 0.5).min(self.run_end + 1e-9)
    }
}

fn error_of(s: &StateSample, r: &crate::control::Reference) -> f64 {
    s.q.iter()
        .enumerate()
        .map(|(i, q)| (q - r.sample(i, s.t).0).abs())
        .fold(0.0, f64::max)
}

fn max_error(ev: &Evidence<'_>, from: f64, to: f64) -> Option<f64> {
    let r = crate::tasks::reference(ev.scenario);
    ev.series
        .states_in(from, to)
        .map(|s| error_of(s, &r))
        .reduce(f64::max)
}

fn violations(ev: &Evidence<'_>, from: f64, to: f64) -> u64 {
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
fn first_state(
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

fn first_telemetry(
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
fn joint_limits_held(ev: &Evidence<'_>, at: f64, until: f64, failures: &mut Vec<String>) -> usize {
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

fn judge(ev: &Evidence<'_>, index: usize, f: &FaultSpec) -> FaultOutcome {
    let s = ev.scenario;
    let run_end = s.scenario.duration_s;
    let external_at = match f.kind {
        FaultKind::Kill => applied_at(ev, index, "kill"),
        FaultKind::Pause => applied_at(ev, index, "stop"),
        FaultKind::CpuLoad => applied_at(ev, index, "load_on"),
        _ => None,
    };
    let planned = f.at_ns() as f64 * 1e-9;
    let at = external_at.unwrap_or(planned);
    let resumed = match f.kind {
        FaultKind::Kill => applied_at(ev, index, "restart"),
        FaultKind::Pause => applied_at(ev, index, "cont"),
        FaultKind::CpuLoad => applied_at(ev, index, "load_off"),
        _ => None,
    };
    let end = match f.kind {
        FaultKind::Kill | FaultKind::Pause | FaultKind::CpuLoad => resumed.unwrap_or(run_end),
        _ if f.end_ns() == u64::MAX => run_end,
        _ => (f.end_ns() as f64 * 1e-9).min(run_end),
    };
    let w = Window { end, run_end };
    let len = (w.judged_until() - at).max(0.001);
    let mut o = FaultOutcome {
        kind: f.kind.name(),
        target: f.target.clone(),
        at_s: at,
        detected: false,
        detected_after_ms: None,
        fallback: None,
        recovered: None,
        recovered_after_ms: None,
        max_error_during: max_error(ev, at, w.judged_until()),
        max_error_before: max_error(ev, (at - len).max(0.0), at),
        violations_during: violations(ev, at, w.judged_until()),
        outcome: "fail",
        why: String::new(),
        details: Value::Null,
    };
    let mut failures: Vec<String> = Vec::new();
    if external_at.is_none() && f.kind.is_external() {
        failures.push("the launcher never carried it out (the run ended first?)".into());
    }
    let plant = (ev.stats)(Role::Plant);
    let fast = (ev.stats)(Role::Fast);
    let slow = (ev.stats)(Role::Slow);
    let plant_period_ms = s.plant.timing.period_us as f64 * 1e-3;
    let fast_period_ms = s.fast.timing.period_us as f64 * 1e-3;
    let horizon_ms = s.slow.plan_steps as f64 * s.slow.plan_step_us as f64 * 1e-3;
    let watchdog_ms = s.plant.watchdog_ms;
    match (f.kind, f.target.as_str()) {
        (FaultKind::Kill | FaultKind::Pause, "slow") => {
            // The fast loop must notice the stale plan within one horizon and run its
            // terminal law; a plan published just before the fault stays valid that long.
            let limit = f
                .expect
                .detect_within_ms
                .unwrap_or(horizon_ms + 2.0 * fast_period_ms);
            let outage_ms = (end - at) * 1e3;
            o.detected_after_ms = first_telemetry(ev, at, w.judged_until(), |fl| {
                fl & command_flags::FALLBACK_LAW != 0
            });
            o.detected = o.detected_after_ms.is_some();
            o.fallback =
                Some("fast loop: terminal LQ law (saturated) toward the last plan's end".into());
            match o.detected_after_ms {
                Some(d) if d > limit + 1e-6 => failures.push(format!(
                    "stale plan noticed after {d:.1} ms, more than {limit:.1} ms"
                )),
                None if outage_ms > limit => failures.push(format!(
                    "no fallback during a {outage_ms:.0} ms outage of the slow loop"
                )),
                _ => {}
            }
            if let Some(r) = resumed.filter(|r| *r < run_end - 0.05) {
                let back = first_telemetry(ev, r, run_end + 1.0, |fl| {
                    fl & command_flags::FALLBACK_LAW == 0
                });
                o.recovered = Some(back.is_some());
                o.recovered_after_ms = back;
                if back.is_none() {
                    failures
                        .push("the fast loop never followed a new plan after the restart".into());
                }
            }
            o.details = serde_json::json!({"outage_ms": outage_ms, "detect_limit_ms": limit,
                "fast_fallback_cycles": extra(&fast, "fallback_cycles")});
        }
        (FaultKind::Kill | FaultKind::Pause, "fast") => {
            let limit = f
                .expect
                .detect_within_ms
                .unwrap_or(watchdog_ms + 2.0 * plant_period_ms);
            let outage_ms = (end - at) * 1e3;
            o.detected_after_ms = first_state(ev, at, w.judged_until(), |st| {
                st.flags & state_flags::WATCHDOG != 0
            });
            o.detected = o.detected_after_ms.is_some();
            o.fallback = Some("plant: safe torque ĝ(q) − D q̇".into());
            match o.detected_after_ms {
                Some(d) if d > limit + 1e-6 => failures.push(format!(
                    "watchdog engaged after {d:.1} ms, more than {limit:.1} ms"
                )),
                None if outage_ms > limit => failures.push(format!(
                    "no watchdog during a {outage_ms:.0} ms outage of the fast loop"
                )),
                _ => {}
            }
            let limit_samples = joint_limits_held(ev, at, w.judged_until(), &mut failures);
            if let Some(r) = resumed.filter(|r| *r < run_end - 0.05) {
                let back = first_state(ev, r, run_end + 1.0, |st| {
                    st.flags & state_flags::WATCHDOG == 0
                });
                o.recovered = Some(back.is_some());
                o.recovered_after_ms = back;
                if back.is_none() {
                    failures.push("the plant never got fresh commands after the restart".into());
                }
            }
            o.details = serde_json::json!({"outage_ms": outage_ms, "detect_limit_ms": limit,
                "limit_samples": limit_samples, "watchdog_periods": extra(&plant, "counters")["watchdog_periods"]});
        }
        (FaultKind::Kill | FaultKind::Pause, _) => {
            // The logger: control must not notice at all.
            o.detected = true;
            o.fallback = Some("none needed: no control path waits for the logger".into());
            // Engagements of the watchdog or the fallback law from the fault on (the log of
            // that time is what the logger lost; the processes kept the times themselves).
            let until = w.judged_until();
            let watchdog = entries_within(extra(&plant, "watchdog_entries_s"), at, until);
            let fallbacks = entries_within(extra(&fast, "fallback_entries_s"), at, until);
            if watchdog > 0 || fallbacks > 0 {
                failures.push(format!(
                    "control was affected: {watchdog} watchdog engagement(s), {fallbacks} fallback entry(ies)"
                ));
            }
            // A kill loses at most the chunk being written: the first segment must reach to
            // within one flush interval (plus two logger periods) of the kill, in wall time.
            let first = ev.series.segments.first();
            let kill_wall = applied_wall(
                ev,
                index,
                if f.kind == FaultKind::Kill {
                    "kill"
                } else {
                    "stop"
                },
            );
            let allowed_ns = crate::recording::McapLog::FLUSH_EVERY_NS
                + 2 * s.logger.timing.period_ns()
                + 100_000_000;
            let lost_ns = match (first, kill_wall) {
                (Some(g), Some(k)) if g.error.is_none() => {
                    g.last_log_time_ns.map(|t| k.saturating_sub(t))
                }
                _ => None,
            };
            match lost_ns {
                Some(l) if l <= allowed_ns => {}
                _ => failures.push(format!(
                    "the log before the fault is not readable up to it: {:?} ms before the kill are missing, at most {} ms may be",
                    lost_ns.map(|l| l / 1_000_000),
                    allowed_ns / 1_000_000
                )),
            }
            if f.kind == FaultKind::Kill {
                if let Some(r) = resumed.filter(|r| *r < run_end - 0.2) {
                    let seg = ev.series.segments.get(1);
                    let ok = seg.is_some_and(|g| g.error.is_none() && g.messages > 0);
                    o.recovered = Some(ok);
                    o.recovered_after_ms = seg
                        .and_then(|g| g.state_span_s)
                        .map(|(a, _)| ((a - r) * 1e3).max(0.0));
                    if !ok {
                        failures.push("the restarted logger wrote no readable segment".into());
                    }
                }
            }
            o.details = serde_json::json!({"segments": ev.series.segments,
                "watchdog_engagements": watchdog, "fallback_entries": fallbacks});
        }
        (FaultKind::Delay, target) => {
            let st = if target == "slow" { &slow } else { &fast };
            let misses = num(&st["loop"]["deadline_misses"]);
            let delayed = num(extra(st, "delayed_cycles"));
            o.detected = misses > 0;
            o.fallback = Some(if target == "slow" {
                "fast loop follows the still-valid part of the last plan".into()
            } else {
                "plant holds the last command, watchdog after W".into()
            });
            if misses == 0 {
                failures.push(format!(
                    "{delayed} delayed cycle(s) but no deadline miss counted"
                ));
            }
            let fallback_cycles = ev
                .series
                .telemetry_in(at, w.judged_until())
                .filter(|t| t.flags & command_flags::FALLBACK_LAW != 0)
                .count();
            if target == "slow"
                && f.delay_ms < horizon_ms - s.slow.timing.period_us as f64 * 1e-3
                && fallback_cycles > 0
            {
                failures.push(format!(
                    "{fallback_cycles} fast cycle(s) on the fallback law although every plan stayed valid"
                ));
            }
            o.details = serde_json::json!({"deadline_misses": misses, "delayed_cycles": delayed,
                "busy_cycles": extra(st, "busy_cycles"), "fallback_cycles": fallback_cycles});
        }
        (FaultKind::Drop | FaultKind::DelayMsgs, channel) => {
            let (st, key) = match channel {
                "command" => (&plant, "command_link"),
                "plan" => (&fast, "plan_link"),
                _ => (&fast, "state_link"),
            };
            let link = extra(st, key);
            let hit = num(&link["dropped"]) + num(&link["delayed"]) + num(&link["overflowed"]);
            o.detected = hit > 0;
            o.fallback = Some(match channel {
                "command" => "plant holds the last command (watchdog if older than W)".into(),
                "plan" => "fast loop keeps the last plan while it is valid".into(),
                _ => "fast loop skips the cycle; the plant holds the last command".into(),
            });
            if hit == 0 {
                failures.push("no message was hit (window or share too small?)".into());
            }
            o.details = serde_json::json!({"receiver": link,
                "watchdog_engagements_in_run": extra(&plant, "counters")["watchdog_engagements"]});
        }
        (FaultKind::Corrupt, channel) => {
            let (sender, sent_key, receiver) = match channel {
                "command" => (&fast, "command_corrupted_sent", &plant),
                "plan" => (&slow, "plan_corrupted_sent", &fast),
                _ => (&plant, "state_corrupted_sent", &fast),
            };
            let sent = num(extra(sender, sent_key));
            let rejected: u64 = receiver["rejects"]
                .as_object()
                .map(|m| m.values().map(num).sum())
                .unwrap_or(0);
            o.detected = rejected > 0;
            o.fallback = Some("receiver rejects and counts it, keeps its last good input".into());
            if sent == 0 {
                failures.push("no message was corrupted (window or share too small?)".into());
            } else if rejected == 0 || rejected > sent {
                failures.push(format!("{sent} corrupted sent, {rejected} rejected"));
            } else if s.scenario.clock == crate::config::ClockMode::Lockstep && rejected != sent {
                // In lockstep every message is read, so every one must be rejected.
                failures.push(format!("{sent} corrupted sent, only {rejected} rejected"));
            }
            let tau_max = &s.robot.tau_max;
            let bad_torques = ev
                .series
                .states_in(at, w.judged_until())
                .filter(|st| {
                    st.tau
                        .iter()
                        .zip(tau_max)
                        .any(|(t, m)| !t.is_finite() || t.abs() > m * (1.0 + 1e-12))
                })
                .count();
            if bad_torques > 0 {
                failures.push(format!(
                    "{bad_torques} applied torque(s) non-finite or beyond tau_max"
                ));
            }
            o.details = serde_json::json!({"corrupted_sent": sent, "rejected": rejected,
                "rejects_by_kind": receiver["rejects"], "bad_torques": bad_torques});
        }
        (FaultKind::Freeze, _) => {
            let limit = f.expect.detect_within_ms.unwrap_or(20.0);
            o.detected_after_ms = first_telemetry(ev, at, w.judged_until(), |fl| {
                fl & command_flags::SENSOR_FROZEN != 0
            });
            o.detected = o.detected_after_ms.is_some();
            let limit_samples = joint_limits_held(ev, at, w.judged_until(), &mut failures);
            o.fallback = Some("flagged; the plant ignores commands computed on it, so its watchdog applies the safe torque".into());
            match o.detected_after_ms {
                Some(d) if d > limit + 1e-6 => failures.push(format!(
                    "frozen sensor flagged after {d:.1} ms, more than {limit:.1} ms"
                )),
                None => failures.push("the frozen sensor was never flagged".into()),
                _ => {}
            }
            if end < run_end - 0.05 {
                let back = first_telemetry(ev, end, run_end + 1.0, |fl| {
                    fl & command_flags::SENSOR_FROZEN == 0
                });
                o.recovered = Some(back.is_some());
                o.recovered_after_ms = back;
            }
            o.details = serde_json::json!({"frozen_samples": extra(&plant, "sensor_frozen_samples"),
                "limit_samples": limit_samples,
                "watchdog_engagements_in_run": extra(&plant, "counters")["watchdog_engagements"],
                "detections": extra(&fast, "sensor_frozen_detections")});
        }
        (FaultKind::CpuLoad, _) => {
            // Latency and misses during the load against the quiet rest of the run, per loop,
            // from the interval logs (realtime runs; lockstep has no wall-clock timing).
            o.detected = true;
            o.fallback = Some("none: the loops run on, misses are counted".into());
            let mut loops = serde_json::Map::new();
            for (role, timing) in [
                ("plant", s.plant.timing),
                ("fast", s.fast.timing),
                ("slow", s.slow.timing),
            ] {
                if let Some(c) = load_comparison(ev, role, timing.deadline_ns(), at, end) {
                    loops.insert(role.into(), c);
                }
            }
            if loops.is_empty() && s.scenario.clock == crate::config::ClockMode::Realtime {
                failures.push("no interval logs to compare the load against".into());
            }
            o.details = Value::Object(loops);
        }
        (FaultKind::NoiseBurst | FaultKind::Payload | FaultKind::Disturbance, _) => {
            // Matched uncertainty: nothing to detect, the inner loop must absorb it.
            o.detected = false;
            o.fallback = Some("none: the controller absorbs it".into());
            let watchdog =
                entries_within(extra(&plant, "watchdog_entries_s"), at, w.judged_until());
            if watchdog > 0 {
                failures.push(format!(
                    "{watchdog} watchdog engagement(s) during the fault"
                ));
            }
            if f.end_ns() != u64::MAX && end < run_end - 0.05 {
                if let Some(base) = o.max_error_before {
                    // Back within twice the baseline (and a floor for a baseline near zero).
                    let band = 2.0 * base + 1e-3;
                    let r = crate::tasks::reference(s);
                    let back = ev
                        .series
                        .states_in(end, run_end + 1.0)
                        .find(|st| error_of(st, &r) <= band)
                        .map(|st| (st.t - end) * 1e3);
                    o.recovered = Some(back.is_some());
                    o.recovered_after_ms = back;
                }
            }
            o.details = serde_json::json!({"noisy_samples": extra(&plant, "sensor_noisy_samples")});
        }
    }
    // With the fast loop gone nothing keeps the operating constraints (the safe torque holds
    // gravity, not the disturbance); the contract there is the joint limits, judged above.
    let controller_gone = (matches!(f.kind, FaultKind::Kill | FaultKind::Pause)
        && f.target == "fast")
        || f.kind == FaultKind::Freeze;
    if o.violations_during > 0 && f.kind != FaultKind::CpuLoad && !controller_gone {
        failures.push(format!("{} constraint violation(s)", o.violations_during));
    }
    if let (Some(limit), Some(e)) = (f.expect.max_error, o.max_error_during) {
        if e > limit {
            failures.push(format!("tracking error {e:.4} rad, more than {limit} rad"));
        }
    }
    if o.max_error_during.is_none() && !matches!(f.target.as_str(), "logger") {
        failures.push("no states recorded during the fault".into());
    }
    if failures.is_empty() {
        o.outcome = "pass";
        o.why = "as the contract expects".into();
    } else {
        o.why = failures.join("; ");
    }
    o
}
