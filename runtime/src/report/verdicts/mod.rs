//! The judgement: for every fault of a plan, what happened around it, from the recording and
//! the processes' typed statistics, against what the safety contract expects. One function per
//! fault kind; a verdict that needs a process's statistics and finds none fails, saying so.
//!
//! Times are simulated time. External faults (kill, pause, cpu load) are judged from the time
//! the launcher carried them out; the others from their planned time, which the processes use.

mod absorbed;
mod corrupt;
mod cpu_load;
mod delay;
mod evidence;
mod freeze;
mod link;
mod outage;
pub mod safe_stop;

use super::document::AppliedFault;
use super::{ReferenceFn, RunStats};
use crate::config::{FaultKind, FaultSpec, Scenario};
use crate::recording::series::RunSeries;
use crate::stats::{FastResults, PlantResults, SlowResults};
use crate::wire::Role;
use evidence::{applied_at, max_error, violations, Window};
use serde::{Deserialize, Serialize};
use serde_json::Value;

/// A fault's verdict.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Outcome {
    /// The safety contract held.
    Pass,
    /// It did not (the why says how).
    Fail,
    /// This host carried the fault out for the other host to judge (the fast loop's evidence
    /// is there): neither a pass nor a failure here.
    JudgedOnTheOtherHost,
}

impl Outcome {
    /// `pass`, `fail` or `judged_on_the_other_host`.
    pub fn name(self) -> &'static str {
        match self {
            Outcome::Pass => "pass",
            Outcome::Fail => "fail",
            Outcome::JudgedOnTheOtherHost => JUDGED_THERE,
        }
    }
}

/// What happened around one fault, and the verdict.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FaultOutcome {
    /// Fault kind.
    pub kind: FaultKind,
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
    /// The verdict.
    pub outcome: Outcome,
    /// Why, in words.
    pub why: String,
    /// Kind-specific counts behind the verdict.
    pub details: Value,
}

/// The outcome of a fault this host carried out for the other host to judge (the fast loop's
/// evidence is there): neither a pass nor a failure here.
pub const JUDGED_THERE: &str = "judged_on_the_other_host";

impl FaultOutcome {
    /// Nothing observed yet.
    fn unjudged() -> Self {
        FaultOutcome {
            kind: FaultKind::Kill,
            target: String::new(),
            at_s: 0.0,
            detected: false,
            detected_after_ms: None,
            fallback: None,
            recovered: None,
            recovered_after_ms: None,
            max_error_during: None,
            max_error_before: None,
            violations_during: 0,
            outcome: Outcome::Fail,
            why: String::new(),
            details: Value::Null,
        }
    }
}

/// Everything the judgement reads.
pub struct Evidence<'a> {
    /// The run's scenario (with fault times resolved).
    pub scenario: &'a Scenario,
    /// The recording.
    pub series: &'a RunSeries,
    /// The processes' statistics.
    pub stats: &'a RunStats,
    /// The launcher's applied actions.
    pub applied: &'a [AppliedFault],
    /// The run directory (interval logs).
    pub dir: &'a std::path::Path,
    /// The reference the run tracks.
    pub reference: ReferenceFn<'a>,
    /// Roles of the run on the other host (a split run): their evidence is in its report.
    pub remote_roles: &'a [Role],
}

/// One fault being judged: the evidence, the fault, its window, and the verdict so far.
pub(super) struct Judging<'a> {
    ev: &'a Evidence<'a>,
    index: usize,
    f: &'a FaultSpec,
    /// When it acted, s.
    at: f64,
    /// When the launcher undid it (restart, resume, load off), s.
    resumed: Option<f64>,
    w: Window,
    o: FaultOutcome,
    failures: Vec<String>,
    /// Said beside the verdict without changing it.
    notes: Vec<String>,
}

impl Judging<'_> {
    fn plant(&mut self) -> Option<&PlantResults> {
        self.need(Role::Plant);
        self.ev.stats.plant.as_ref().map(|s| &s.results)
    }

    fn fast(&mut self) -> Option<&FastResults> {
        self.need(Role::Fast);
        self.ev.stats.fast.as_ref().map(|s| &s.results)
    }

    fn slow(&mut self) -> Option<&SlowResults> {
        self.need(Role::Slow);
        self.ev.stats.slow.as_ref().map(|s| &s.results)
    }

    /// A verdict that rests on `role`'s statistics fails without them.
    fn need(&mut self, role: Role) {
        let present = match role {
            Role::Plant => self.ev.stats.plant.is_some(),
            Role::Fast => self.ev.stats.fast.is_some(),
            Role::Slow => self.ev.stats.slow.is_some(),
            _ => true,
        };
        let why = format!("no statistics from {role} to judge by");
        if !present && !self.failures.contains(&why) {
            self.failures.push(why);
        }
    }

    fn fail(&mut self, why: String) {
        self.failures.push(why);
    }

    /// Watchdog engagements the machine caused (`(time s, wake-up latency µs)`): named in the
    /// verdict's words, not held against the fault.
    fn host_stalls(&mut self, stalls: &[(f64, f64)]) {
        for (t, us) in stalls {
            self.notes.push(format!(
                "a watchdog engagement at {t:.3} s came with a host stall (loop wake-up {:.1} ms, more than the watchdog time less a period), not from the fault",
                us * 1e-3
            ));
        }
    }

    fn plant_period_ms(&self) -> f64 {
        self.ev.scenario.plant.timing.period_us as f64 * 1e-3
    }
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

fn judge(ev: &Evidence<'_>, index: usize, f: &FaultSpec) -> FaultOutcome {
    if let Some(elsewhere) = judged_elsewhere(ev, f) {
        return elsewhere;
    }
    let times = FaultTimes::of(ev, index, f);
    let w = Window {
        end: times.end,
        run_end: ev.scenario.scenario.duration_s,
    };
    let at = times.at;
    let len = (w.judged_until() - at).max(0.001);
    let mut j = Judging {
        ev,
        index,
        f,
        at,
        resumed: times.resumed,
        o: FaultOutcome {
            kind: f.kind,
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
            outcome: Outcome::Fail,
            why: String::new(),
            details: Value::Null,
        },
        w,
        failures: Vec::new(),
        notes: Vec::new(),
    };
    if times.carried_out.is_none() && f.kind.is_external() {
        j.fail("the launcher never carried it out (the run ended first?)".into());
    }
    judge_kind(&mut j);
    judge_contract(&mut j);
    conclude(j)
}

/// An outage of the slow loop or of the link is judged by the fast loop's evidence: where the
/// fast loop runs on the other host, that side's report judges it.
fn judged_elsewhere(ev: &Evidence<'_>, f: &FaultSpec) -> Option<FaultOutcome> {
    let fast_judges = matches!(f.target.as_str(), "slow" | "bridge" | "remote_bridge");
    (fast_judges && ev.remote_roles.contains(&Role::Fast)).then(|| FaultOutcome {
        kind: f.kind,
        target: f.target.clone(),
        at_s: f.at_ns() as f64 * 1e-9,
        outcome: Outcome::JudgedOnTheOtherHost,
        why: "carried out here; judged on the other host, where the fast loop runs (its report)"
            .into(),
        ..FaultOutcome::unjudged()
    })
}

/// When a fault acted and ended (s): for one the launcher carries out, when its log says it
/// did; for one a process carries out, the plan's times.
struct FaultTimes {
    /// When the launcher carried it out (None: never, or not the launcher's to do).
    carried_out: Option<f64>,
    /// When the launcher undid it (a restart, a continue, the load off).
    resumed: Option<f64>,
    at: f64,
    end: f64,
}

impl FaultTimes {
    fn of(ev: &Evidence<'_>, index: usize, f: &FaultSpec) -> Self {
        let run_end = ev.scenario.scenario.duration_s;
        // The other host's bridge: its launcher carries the fault out at the same simulated
        // time (its own `bridge` fault); here it is judged at the planned times.
        let remote = f.target == "remote_bridge";
        let (acted, undone) = match f.kind {
            FaultKind::Kill => ("kill", "restart"),
            FaultKind::Pause => ("stop", "cont"),
            FaultKind::CpuLoad => ("load_on", "load_off"),
            _ => ("", ""),
        };
        let planned_end = (f.end_ns() != u64::MAX).then(|| f.end_ns() as f64 * 1e-9);
        let logged = |action: &str| {
            f.kind
                .is_external()
                .then(|| applied_at(ev, index, action))
                .flatten()
        };
        let carried_out = match remote {
            true => Some(f.at_ns() as f64 * 1e-9),
            false => logged(acted),
        };
        let resumed = match remote {
            true => planned_end,
            false => logged(undone),
        };
        let end = match f.kind {
            k if k.is_external() => resumed.unwrap_or(run_end),
            _ if f.end_ns() == u64::MAX => run_end,
            _ => (f.end_ns() as f64 * 1e-9).min(run_end),
        };
        FaultTimes {
            carried_out,
            resumed,
            at: carried_out.unwrap_or(f.at_ns() as f64 * 1e-9),
            end,
        }
    }
}

/// What the fault's own contract asks (detection, fallback, recovery), by kind.
fn judge_kind(j: &mut Judging<'_>) {
    match j.f.kind {
        FaultKind::Kill => outage::kill(j),
        FaultKind::Pause => outage::pause(j),
        FaultKind::Delay => delay::delay(j),
        FaultKind::Drop => link::drop(j),
        FaultKind::DelayMsgs => link::delay_msgs(j),
        FaultKind::Corrupt => corrupt::corrupt(j),
        FaultKind::Freeze => freeze::freeze(j),
        FaultKind::CpuLoad => cpu_load::cpu_load(j),
        FaultKind::NoiseBurst => absorbed::noise_burst(j),
        FaultKind::Payload => absorbed::payload(j),
        FaultKind::Disturbance => absorbed::disturbance(j),
    }
}

/// What every fault is held to: the safe stop wherever commands stopped, the operating
/// constraints while a controller runs, the expected error bound, and evidence at all.
fn judge_contract(j: &mut Judging<'_>) {
    let f = j.f;
    let stops = safe_stop::judge(j);
    if !stops.is_null() {
        if !j.o.details.is_object() {
            j.o.details = Value::Object(Default::default());
        }
        j.o.details["safe_stop"] = stops;
    }
    // With the fast loop gone nothing keeps the operating constraints; the contract there is
    // the safe stop's, judged above.
    let controller_gone = (matches!(f.kind, FaultKind::Kill | FaultKind::Pause)
        && f.target == "fast")
        || f.kind == FaultKind::Freeze;
    if j.o.violations_during > 0 && f.kind != FaultKind::CpuLoad && !controller_gone {
        let why = format!("{} constraint violation(s)", j.o.violations_during);
        j.fail(why);
    }
    if let (Some(limit), Some(e)) = (f.expect.max_error, j.o.max_error_during) {
        if e > limit {
            j.fail(format!("tracking error {e:.4} rad, more than {limit} rad"));
        }
    }
    if j.o.max_error_during.is_none() && f.target != "logger" {
        j.fail("no states recorded during the fault".into());
    }
}

/// Pass when nothing failed; the reasons and the notes, in order.
fn conclude(j: Judging<'_>) -> FaultOutcome {
    let mut o = j.o;
    if j.failures.is_empty() {
        o.outcome = Outcome::Pass;
        o.why = "as the contract expects".into();
    } else {
        o.why = j.failures.join("; ");
    }
    for n in &j.notes {
        o.why.push_str("; ");
        o.why.push_str(n);
    }
    o
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::recording::series::StateSample;

    #[test]
    fn a_verdict_that_rests_on_missing_statistics_fails_saying_so() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default.toml");
        let mut s = Scenario::load(std::path::Path::new(path)).unwrap();
        s.add_faults(&["kind=drop,target=plan,at_s=1,duration_s=0.5,share=0.5".into()])
            .unwrap();
        let series = RunSeries {
            states: (0..3000)
                .map(|k| StateSample {
                    t: k as f64 * 1e-3,
                    q: vec![0.0; 3],
                    qd: vec![0.0; 3],
                    tau: vec![0.0; 3],
                    flags: 0,
                })
                .collect(),
            ..Default::default()
        };
        let stats = RunStats::default();
        let ev = Evidence {
            scenario: &s,
            series: &series,
            stats: &stats,
            applied: &[],
            dir: std::path::Path::new("/nonexistent"),
            reference: &|_, _| 0.0,
            remote_roles: &[],
        };
        let o = &evaluate(&ev)[0];
        assert_eq!(o.outcome, Outcome::Fail);
        assert!(o.why.contains("no statistics from fast"), "{}", o.why);
        // Nothing read from absent statistics counts as "0 messages hit".
        assert!(!o.why.contains("no message was hit"), "{}", o.why);
    }

    #[test]
    fn an_engagement_is_the_hosts_only_where_the_loops_woke_late_by_the_watchdog_time() {
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default.toml");
        let s = Scenario::load(std::path::Path::new(path)).unwrap();
        let dir = std::env::temp_dir().join(format!("cadence-stall-{}", std::process::id()));
        std::fs::create_dir_all(dir.join(crate::layout::HGRM_DIR)).unwrap();
        // The fast loop woke 9 ms late once, at 1.05 s; otherwise 20 µs late.
        let mut series = crate::metrics::IntervalSeries::new(100_000_000, 64);
        for k in 0..3000u64 {
            let late = if k == 1050 { 9_000_000 } else { 20_000 };
            series.record(k * 1_000_000, late);
        }
        std::fs::write(
            crate::layout::hlog_file(&dir, "fast", "wakeup_latency"),
            series.to_hlog("fast"),
        )
        .unwrap();
        let (series_rec, stats) = (RunSeries::default(), RunStats::default());
        let ev = Evidence {
            scenario: &s,
            series: &series_rec,
            stats: &stats,
            applied: &[],
            dir: &dir,
            reference: &|_, _| 0.0,
            remote_roles: &[],
        };
        let (own, stalls) = evidence::engagements_within(&ev, &[0.5, 1.06, 2.5], 0.0, 3.0);
        assert_eq!(own, vec![0.5, 2.5]);
        assert_eq!(stalls.len(), 1);
        assert!((stalls[0].1 - 9000.0).abs() < 100.0, "{stalls:?}");
        // Without interval logs (lockstep) nothing is the host's.
        let ev = Evidence {
            dir: std::path::Path::new("/nonexistent"),
            ..ev
        };
        assert_eq!(
            evidence::engagements_within(&ev, &[1.06], 0.0, 3.0).1,
            vec![]
        );
        let _ = std::fs::remove_dir_all(dir);
    }
}
