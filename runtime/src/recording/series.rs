//! A run's recording as time series: what the fault judgement and the plots read. Every
//! segment of the log (a restarted logger writes a new one) is read, in order.

use super::mcap_log::read_messages;
use crate::layout::segments;
use serde::Serialize;
use serde_json::Value;
use std::path::{Path, PathBuf};

pub use crate::samples::{PlanSample, StateSample, TelemetrySample};

/// One fault event.
#[derive(Debug, Clone, PartialEq)]
pub struct EventSample {
    /// Role code of the detector.
    pub source: u32,
    /// [`crate::wire::fault_kind`].
    pub kind: u32,
    /// Kind-specific code.
    pub code: u32,
    /// Peer role code.
    pub peer: u32,
    /// Value (simulated time, s, for most kinds).
    pub value: f64,
}

/// Running totals of a loop.
#[derive(Debug, Clone, PartialEq)]
pub struct LoopStatsSample {
    /// Role code of the loop.
    pub source: u32,
    /// Publish time, s after the epoch.
    pub publish_s: f64,
    /// Cycles so far.
    pub cycles: u64,
    /// Deadline misses so far.
    pub deadline_misses: u64,
    /// Wake-up latency p99 so far, ns.
    pub wakeup_p99_ns: u64,
}

/// A log segment and what could be read of it.
#[derive(Debug, Clone, PartialEq, Serialize)]
pub struct SegmentInfo {
    /// File.
    pub path: PathBuf,
    /// Messages read.
    pub messages: usize,
    /// First and last state sample time in it, s.
    pub state_span_s: Option<(f64, f64)>,
    /// Newest publish time in it, ns since the Unix epoch (wall clock).
    pub last_publish_ns: Option<u64>,
    /// Why it could not be read.
    pub error: Option<String>,
}

/// Every series of a run's recording.
#[derive(Debug, Clone, Default)]
pub struct RunSeries {
    /// Plant states.
    pub states: Vec<StateSample>,
    /// Fast-loop telemetry.
    pub telemetry: Vec<TelemetrySample>,
    /// Plans.
    pub plans: Vec<PlanSample>,
    /// Fault events.
    pub events: Vec<EventSample>,
    /// Loop statistics.
    pub loop_stats: Vec<LoopStatsSample>,
    /// The segments read.
    pub segments: Vec<SegmentInfo>,
}

/// The numeric arrays of a telemetry record that are not the record's own: the law's signals,
/// by their names.
fn law_signals(d: &Value) -> std::collections::BTreeMap<String, Vec<f64>> {
    const OWN: [&str; 5] = ["q_ref", "qd_ref", "v", "v_eq", "e"];
    d.as_object()
        .into_iter()
        .flatten()
        .filter(|(k, v)| {
            !OWN.contains(&k.as_str())
                && v.as_array().is_some_and(|a| a.iter().all(Value::is_number))
        })
        .map(|(k, v)| (k.clone(), floats(v)))
        .collect()
}

fn floats(v: &Value) -> Vec<f64> {
    v.as_array()
        .map(|a| a.iter().map(|x| x.as_f64().unwrap_or(f64::NAN)).collect())
        .unwrap_or_default()
}

fn u(v: &Value) -> u64 {
    v.as_u64().unwrap_or(0)
}

fn sample_s(d: &Value) -> f64 {
    u(&d["header"]["sample_time_ns"]) as f64 * 1e-9
}

impl RunSeries {
    /// Read every segment of the run directory `dir`.
    pub fn load(dir: &Path) -> RunSeries {
        let mut r = RunSeries::default();
        for path in segments(dir) {
            let mut info = SegmentInfo {
                path: path.clone(),
                messages: 0,
                state_span_s: None,
                last_publish_ns: None,
                error: None,
            };
            match read_messages(&path) {
                Ok(msgs) => {
                    info.messages = msgs.len();
                    for m in msgs {
                        info.last_publish_ns = info.last_publish_ns.max(Some(m.publish_time));
                        r.push(&m.topic, &m.data, &mut info);
                    }
                }
                Err(e) => info.error = Some(e.to_string()),
            }
            r.segments.push(info);
        }
        let by_t = |a: &f64, b: &f64| a.total_cmp(b);
        r.states.sort_by(|a, b| by_t(&a.t, &b.t));
        r.telemetry.sort_by(|a, b| by_t(&a.t, &b.t));
        r.plans.sort_by(|a, b| by_t(&a.t, &b.t));
        r
    }

    fn push(&mut self, topic: &str, d: &Value, info: &mut SegmentInfo) {
        let flags = u(&d["flags"]) as u32;
        match topic {
            "state" => {
                let t = sample_s(d);
                info.state_span_s = Some(match info.state_span_s {
                    None => (t, t),
                    Some((a, b)) => (a.min(t), b.max(t)),
                });
                self.states.push(StateSample {
                    t,
                    q: floats(&d["q"]),
                    qd: floats(&d["qd"]),
                    tau: floats(&d["tau_applied"]),
                    flags,
                });
            }
            "telemetry" => self.telemetry.push(TelemetrySample {
                t: sample_s(d),
                flags,
                q_ref: floats(&d["q_ref"]),
                v: floats(&d["v"]),
                v_eq: floats(&d["v_eq"]),
                signals: law_signals(d),
            }),
            "plan" => {
                let u0 = d["u"]
                    .as_array()
                    .and_then(|a| a.first())
                    .map(floats)
                    .unwrap_or_default();
                self.plans.push(PlanSample {
                    t: sample_s(d),
                    status: u(&d["status"]) as u32,
                    iterations: u(&d["iterations"]) as u32,
                    u0,
                    publish_s: u(&d["header"]["publish_ns"]) as f64 * 1e-9,
                    solve_us: u(&d["solve_ns"]) as f64 * 1e-3,
                });
            }
            "fault" => self.events.push(EventSample {
                source: u(&d["header"]["source"]) as u32,
                kind: u(&d["kind"]) as u32,
                code: u(&d["code"]) as u32,
                peer: u(&d["peer"]) as u32,
                value: d["value"].as_f64().unwrap_or(f64::NAN),
            }),
            "loop_stats" => self.loop_stats.push(LoopStatsSample {
                source: u(&d["header"]["source"]) as u32,
                publish_s: u(&d["header"]["publish_ns"]) as f64 * 1e-9,
                cycles: u(&d["cycles"]),
                deadline_misses: u(&d["deadline_misses"]),
                wakeup_p99_ns: d["wakeup_ns"].get(1).map(u).unwrap_or(0),
            }),
            _ => {}
        }
    }

    /// States with `from <= t < to`.
    pub fn states_in(&self, from: f64, to: f64) -> impl Iterator<Item = &StateSample> {
        self.states.iter().filter(move |s| s.t >= from && s.t < to)
    }

    /// Telemetry with `from <= t < to`.
    pub fn telemetry_in(&self, from: f64, to: f64) -> impl Iterator<Item = &TelemetrySample> {
        self.telemetry
            .iter()
            .filter(move |s| s.t >= from && s.t < to)
    }
}
