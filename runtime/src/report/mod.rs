//! The run report: `report.json` assembled from what each process left in `stats/` (read back
//! with its types), `report.md` and `report.html`, and the verdict on every fault of the plan.
//!
//! Keys are stable (`schema` says which layout): scenario, clock, duration, the machine and what
//! it granted, per-loop timing percentiles and counts, IPC latency, tracking, and each process's
//! role-specific results.

pub mod html;
pub mod plots;
pub mod rebuild;
pub mod recorded;
mod run_stats;
pub mod verdicts;

pub use run_stats::RunStats;

use crate::config::{ClockMode, Scenario};
use crate::layout;
use crate::recording::RunSeries;
use crate::section::ExperimentSection;
use crate::wire::Role;
use serde_json::{json, Map, Value};
use std::path::Path;
use verdicts::{evaluate, Evidence};

/// Layout version of `report.json`.
pub const REPORT_SCHEMA: u32 = 1;

/// How each process ended, as the launcher saw it.
#[derive(Debug, Clone, PartialEq, Eq, serde::Serialize, serde::Deserialize)]
pub struct ProcessExit {
    /// Role.
    pub role: Role,
    /// OS process id.
    pub pid: u32,
    /// Exit code, if it exited.
    pub code: Option<i32>,
    /// Signal that killed it, if one did.
    pub signal: Option<i32>,
}

impl ProcessExit {
    /// Exited with status 0.
    pub fn success(&self) -> bool {
        self.code == Some(0)
    }

    /// How it ended, in words.
    pub fn describe(&self) -> String {
        match (self.code, self.signal) {
            (Some(c), _) => format!("exited with status {c}"),
            (None, Some(s)) => format!("was killed by signal {s} ({})", signal_name(s)),
            (None, None) => "did not exit".into(),
        }
    }
}

/// Conventional name of a signal number.
pub fn signal_name(sig: i32) -> &'static str {
    match sig {
        libc::SIGKILL => "SIGKILL",
        libc::SIGTERM => "SIGTERM",
        libc::SIGINT => "SIGINT",
        libc::SIGSEGV => "SIGSEGV",
        libc::SIGABRT => "SIGABRT",
        libc::SIGBUS => "SIGBUS",
        libc::SIGSTOP => "SIGSTOP",
        _ => "signal",
    }
}

/// What the launcher knows of a run beyond the processes' statistics. Written to `run.json`
/// when the control processes have ended (before the logger stops, so the logger attaches it
/// to the recording and the reports can be rebuilt from the log alone).
#[derive(Debug, Clone, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct RunRecord {
    /// Run id.
    pub run_id: u64,
    /// Clock used.
    pub clock: ClockMode,
    /// Wall-clock seconds from the start to the end of the control processes.
    pub wall_s: f64,
    /// Process exits (restarted processes appear once per incarnation).
    pub exits: Vec<ProcessExit>,
    /// No process failed and no signal interrupted the run.
    pub complete: bool,
    /// Why not complete.
    pub problems: Vec<String>,
    /// Fault-plan actions the launcher carried out (JSON list).
    pub applied_faults: Value,
    /// The run's processes another launcher started (a split run): their statistics are in
    /// that side's run directory.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pub remote_roles: Vec<Role>,
}

/// A report could not be written.
#[derive(Debug, thiserror::Error)]
#[error("cannot write {path}: {reason}")]
pub struct ReportError {
    /// File.
    pub path: String,
    /// OS reason.
    pub reason: String,
}

/// The reports of a run, as written.
#[derive(Debug, Clone)]
pub struct Reports {
    /// `report.json`.
    pub json: Value,
    /// One line per fault whose expected outcome failed (each also among `problems`).
    pub failed_faults: Vec<String>,
    /// Statistics files missing (a process ended without writing its own) or unreadable (each
    /// also among `problems`).
    pub stats_problems: Vec<String>,
}

/// Assemble the reports of the run in `dir` (its `stats/`, `hgrm/` and recording) and write
/// `report.json`, `report.md` and `report.html` there. A fault whose expected outcome failed
/// is added to the problems. The launcher calls this at the end of a run; `cadence report`
/// calls it on a directory rebuilt from the recording alone.
pub fn write_reports(dir: &Path, info: &RunInfo<'_>) -> Result<Reports, ReportError> {
    let stats = RunStats::load(dir);
    let stats_problems = stats_problems(&stats, info.record);
    let series = RunSeries::load(dir);
    let sections = (info.sections)(&series);
    let mut r = assemble(dir, info, &stats, &series, &sections);
    let failed_faults: Vec<String> = r["faults"]
        .as_array()
        .map(|a| {
            a.iter()
                .filter(|f| f["outcome"] != "pass" && f["outcome"] != verdicts::JUDGED_THERE)
                .map(|f| {
                    format!(
                        "fault {} {} at {} s: {}",
                        f["kind"].as_str().unwrap_or("?"),
                        f["target"].as_str().unwrap_or("?"),
                        f["at_s"],
                        f["why"].as_str().unwrap_or("?")
                    )
                })
                .collect()
        })
        .unwrap_or_default();
    r["faults_passed"] = json!(failed_faults.is_empty());
    let mut problems = info.record.problems.clone();
    problems.extend(stats_problems.iter().cloned());
    problems.extend(failed_faults.iter().cloned());
    if !stats_problems.is_empty() {
        r["complete"] = json!(false);
    }
    r["problems"] = json!(problems);
    let write = |name: &str, text: String| {
        let path = dir.join(name);
        layout::write_file(&path, text.as_bytes()).map_err(|e| ReportError {
            path: path.display().to_string(),
            reason: e.to_string(),
        })
    };
    write(
        layout::REPORT_JSON,
        serde_json::to_string_pretty(&r).unwrap_or_default(),
    )?;
    write(layout::REPORT_MD, markdown(&r, &sections))?;
    write(
        layout::REPORT_HTML,
        html::page(&r, info, &series, dir, &sections),
    )?;
    Ok(Reports {
        json: r,
        failed_faults,
        stats_problems,
    })
}

/// The processes that left no statistics, other than one the fault plan killed for good, and
/// the statistics files that did not parse.
fn stats_problems(stats: &RunStats, record: &RunRecord) -> Vec<String> {
    let killed_for_good = |role: Role| {
        let last = record.exits.iter().rfind(|e| e.role == role);
        let applied = record.applied_faults.as_array();
        last.zip(applied).is_some_and(|(e, a)| {
            a.iter()
                .any(|x| x["action"] == "kill" && x["pid"].as_u64() == Some(e.pid as u64))
        })
    };
    let mut out = stats.problems.clone();
    for role in &stats.missing {
        if !killed_for_good(*role) && !record.remote_roles.contains(role) {
            out.push(format!(
                "{role} left no statistics ({} missing): it ended without writing them, so the report lacks its results",
                layout::stats_name(role.name())
            ));
        }
    }
    out
}

/// The reference trajectory a run tracks: q_ref of joint `i` at `t` s. The launcher passes the
/// scenario's (the task layer evaluates it); the report only reads it.
pub type ReferenceFn<'a> = &'a dyn Fn(usize, f64) -> f64;

/// The experiments' sections of a run from its recording: the launcher hands the function in
/// (what an experiment computes is its own; the report writes what it gets).
pub type SectionsFn<'a> = &'a dyn Fn(&RunSeries) -> Vec<ExperimentSection>;

/// What a report is assembled from.
pub struct RunInfo<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// The launcher's record.
    pub record: &'a RunRecord,
    /// The reference the run tracks.
    pub reference: ReferenceFn<'a>,
    /// The experiments' sections.
    pub sections: SectionsFn<'a>,
}

fn kernel() -> String {
    std::fs::read_to_string("/proc/sys/kernel/osrelease")
        .map(|s| s.trim().to_string())
        .unwrap_or_else(|_| "unknown".into())
}

/// The machine's CPU count as the process sees it.
pub fn cpus() -> usize {
    std::thread::available_parallelism()
        .map(|n| n.get())
        .unwrap_or(1)
}

/// Summarise one kind of grant over the processes: "granted" if every process that asked got
/// it, "refused" if any was refused, "not_requested" if none asked.
fn grant_summary(stats: &[Value], key: &str) -> Value {
    let mut asked = 0;
    let mut refused = Vec::new();
    for s in stats {
        let g = &s["grants"][key];
        match g["status"].as_str() {
            Some("granted") => asked += 1,
            Some("refused") => {
                asked += 1;
                refused.push(json!({"role": s["role"], "errno": g["errno"], "error": g["error"]}));
            }
            _ => {}
        }
    }
    if !refused.is_empty() {
        json!({"status": "refused", "refusals": refused})
    } else if asked > 0 {
        json!({"status": "granted"})
    } else {
        json!({"status": "not_requested"})
    }
}

const PERCENTILE_KEYS: [&str; 5] = ["p50", "p90", "p99", "p999", "max"];

fn percentiles(v: &Value) -> Value {
    let mut m = Map::new();
    for k in PERCENTILE_KEYS {
        m.insert(k.into(), v.get(k).cloned().unwrap_or(json!(0.0)));
    }
    for k in ["mean", "count"] {
        if let Some(x) = v.get(k) {
            m.insert(k.into(), x.clone());
        }
    }
    Value::Object(m)
}

/// Build `report.json` for the run in `dir` from its statistics, its recording and the
/// experiments' sections.
pub fn assemble(
    dir: &Path,
    info: &RunInfo<'_>,
    stats: &RunStats,
    series: &RunSeries,
    sections: &[ExperimentSection],
) -> Value {
    let s = info.scenario;
    let mut envelopes = Vec::new();
    let mut loops = Map::new();
    let mut processes = Map::new();
    // The optional processes where the run started them (they left statistics or an exit).
    let optional = Role::OPTIONAL
        .into_iter()
        .filter(|r| stats.envelope(*r).is_some() || info.record.exits.iter().any(|e| e.role == *r));
    for role in Role::PROCESSES.into_iter().chain(optional) {
        let st = stats.envelope(role);
        let exit = info.record.exits.iter().rfind(|e| e.role == role);
        processes.insert(
            role.name().into(),
            json!({
                "pid": exit.map(|e| e.pid),
                "exit": exit.map(|e| e.describe()),
                "stats_written": stats.written(role),
                "complete": st.as_ref().map(|v| v["complete"].clone()),
                "error": st.as_ref().map(|v| v["error"].clone()),
            }),
        );
        let Some(st) = st else { continue };
        let timing = match role {
            Role::Plant => s.plant.timing,
            Role::Fast => s.fast.timing,
            Role::Slow => s.slow.timing,
            Role::Live => s.live.timing,
            Role::Bridge => s.bridge.timing,
            _ => s.logger.timing,
        };
        let l = &st["loop"];
        loops.insert(
            role.name().into(),
            json!({
                "period_us": timing.period_us,
                "phase_us": timing.phase_us,
                "deadline_us": timing.deadline_ns() / 1000,
                "core": st["core"],
                "policy": st["policy"],
                "priority": st["grants"]["priority"],
                "cycles": l["cycles"],
                "deadline_misses": l["deadline_misses"],
                "overruns": l["overruns"],
                "skipped_releases": l["skipped_releases"],
                "wakeup_latency_us": percentiles(&l["wakeup_latency_us"]),
                "compute_us": percentiles(&l["compute_us"]),
                "response_us": percentiles(&l["response_us"]),
                "input_age_us": percentiles(&l["input_age_us"]),
                "rejects": st["rejects"],
                "max_rss_kb": st["max_rss_kb"],
                "cpu_s": st["cpu_s"],
                // what the loop costs its core over the run (set-up included, spinning too)
                "busy_percent": st["cpu_s"].as_f64().filter(|_| info.record.wall_s > 0.0)
                    .map(|c| 100.0 * c / info.record.wall_s),
            }),
        );
        envelopes.push(st);
    }
    let fast = stats.fast.as_ref().map(|f| &f.results);
    let faults = match s.faults.is_empty() {
        false => json!(evaluate(&Evidence {
            scenario: s,
            series,
            stats,
            applied: &info.record.applied_faults,
            dir,
            reference: info.reference,
            remote_roles: &info.record.remote_roles,
        })),
        _ => Value::Array(Vec::new()),
    };
    let tracking = match fast {
        Some(f) => {
            let mut t = json!(f.tracking);
            t["source"] = json!("fast loop");
            t
        }
        None => match recorded::tracking(series) {
            Some(tr) => {
                let mut t = json!(tr);
                t["source"] = json!("recording");
                t
            }
            None => Value::Null,
        },
    };
    let value = |v: Option<Value>| v.unwrap_or(Value::Null);
    let plant = stats.plant.as_ref().map(|p| &p.results);
    let slow = stats.slow.as_ref().map(|f| &f.results);
    let mut r = json!({
        "schema": REPORT_SCHEMA,
        "scenario": s.scenario.name,
        "description": s.scenario.description,
        "clock": info.record.clock.name(),
        "duration_s": s.scenario.duration_s,
        "wall_s": info.record.wall_s,
        "run_id": format!("{:016x}", info.record.run_id),
        "complete": info.record.complete,
        "problems": info.record.problems,
        "machine": {
            "kernel": kernel(),
            "cpus": cpus(),
            "sched_fifo": grant_summary(&envelopes, "sched_fifo"),
            "mlockall": grant_summary(&envelopes, "mlockall"),
            "cpu_dma_latency": grant_summary(&envelopes, "cpu_dma_latency"),
            "pinning": grant_summary(&envelopes, "pinned"),
        },
        "loops": loops,
        "ipc": {
            "sense_to_actuate_us": value(plant.map(|p| percentiles(&json!(p.sense_to_actuate_us)))),
        },
        "tracking": tracking,
        "constraints": value(fast.map(|f| json!(f.constraints))),
        "mpc": value(slow.and_then(|p| p.mpc.as_ref()).map(|m| json!(m))),
        "ism": value(fast.map(|f| json!({
            "step_us": f.law_step_us,
            "sigma_abs_max": f.sigma_abs_max,
        }))),
        "plant": value(plant.map(|p| json!(p))),
        "fast": value(fast.map(|p| json!(p))),
        "slow": value(slow.map(|p| json!(p))),
        "logger": value(stats.logger.as_ref().map(|p| json!(p.results))),
        "live": value(stats.live.as_ref().map(|p| json!(p.results))),
        "bridge": value(stats.bridge.as_ref().map(|p| json!(p.results))),
        "recording": recording_size(dir, s.scenario.duration_s, s.logger.compression.name()),
        "processes": processes,
        "faults": faults,
        "fault_actions": info.record.applied_faults,
    });
    for section in sections {
        r[section.key] = section.value.clone();
    }
    r
}

/// The recording's size on disk: every segment, in bytes and per simulated second.
fn recording_size(dir: &Path, duration_s: f64, compression: &str) -> Value {
    let segments = crate::layout::segments(dir);
    let bytes: u64 = segments
        .iter()
        .filter_map(|p| std::fs::metadata(p).ok())
        .map(|m| m.len())
        .sum();
    json!({
        "segments": segments.len(),
        "bytes": bytes,
        "bytes_per_s": if duration_s > 0.0 { json!((bytes as f64 / duration_s).round()) } else { Value::Null },
        "compression": compression,
    })
}

fn num(v: &Value, digits: usize) -> String {
    if let Some(b) = v.as_bool() {
        return b.to_string();
    }
    if let Some(i) = v.as_u64() {
        return i.to_string();
    }
    match v.as_f64() {
        Some(x) if x.abs() >= 1e4 || (x != 0.0 && x.abs() < 1e-3) => format!("{x:.3e}"),
        Some(x) => format!("{x:.digits$}"),
        None => v
            .as_u64()
            .map(|x| x.to_string())
            .unwrap_or_else(|| "–".into()),
    }
}

fn per_joint(v: &Value, digits: usize) -> String {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| num(x, digits))
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .unwrap_or_else(|| "–".into())
}

/// The tables a person reads, from `report.json`: scenario, machine and what was granted,
/// tracking per joint, constraints, loops with percentiles and miss rates, MPC, plant.
pub fn markdown(r: &Value, sections: &[ExperimentSection]) -> String {
    use std::fmt::Write as _;
    let mut o = String::new();
    let _ = writeln!(
        o,
        "# Run report: {}\n",
        r["scenario"].as_str().unwrap_or("?")
    );
    let _ = writeln!(o, "{}\n", r["description"].as_str().unwrap_or(""));
    let _ = writeln!(o, "| run | |\n|---|---|");
    for (k, v) in [
        ("clock", &r["clock"]),
        ("duration (s)", &r["duration_s"]),
        ("wall time (s)", &r["wall_s"]),
        ("run id", &r["run_id"]),
        ("complete", &r["complete"]),
    ] {
        let _ = writeln!(
            o,
            "| {k} | {} |",
            v.as_str().map(String::from).unwrap_or_else(|| num(v, 3))
        );
    }
    if let Some(p) = r["problems"].as_array().filter(|p| !p.is_empty()) {
        let _ = writeln!(
            o,
            "| problems | {} |",
            p.iter()
                .filter_map(|x| x.as_str())
                .collect::<Vec<_>>()
                .join("; ")
        );
    }
    let m = &r["machine"];
    let _ = writeln!(
        o,
        "\n## Machine\n\n| | |\n|---|---|\n| kernel | {} |\n| CPUs | {} |",
        m["kernel"].as_str().unwrap_or("?"),
        m["cpus"]
    );
    for k in ["sched_fifo", "mlockall", "cpu_dma_latency", "pinning"] {
        let st = m[k]["status"].as_str().unwrap_or("?");
        let extra = if st == "refused" {
            format!(" ({})", m[k]["refusals"])
        } else {
            String::new()
        };
        let _ = writeln!(o, "| {k} | {st}{extra} |");
    }
    let t = &r["tracking"];
    if t.is_object() {
        let _ = writeln!(
            o,
            "\n## Tracking (e = q − q_ref, per joint)\n\n| | |\n|---|---|"
        );
        let _ = writeln!(
            o,
            "| RMS error | {} |\n| max abs error | {} |\n| final error | {} |",
            per_joint(&t["rms_error"], 5),
            per_joint(&t["max_abs_error"], 5),
            per_joint(&t["final_error"], 5)
        );
        if t["control_effort"].is_array() {
            let _ = writeln!(
                o,
                "| E_c = RMS(v) | {} |",
                per_joint(&t["control_effort"], 3)
            );
        }
        if t["control_effort_eq"]
            .as_array()
            .is_some_and(|a| !a.is_empty())
        {
            let _ = writeln!(
                o,
                "| E_c,eq = RMS(v with ũ_eq for the switching term) | {} |",
                per_joint(&t["control_effort_eq"], 3)
            );
        }
    }
    let c = &r["constraints"];
    if c.is_object() {
        let _ = writeln!(o, "\n## Constraint violations (samples, per joint)\n\n| q | q̇ | v |\n|---|---|---|\n| {} | {} | {} |", per_joint(&c["q"], 0), per_joint(&c["qd"], 0), per_joint(&c["v"], 0));
    }
    let _ = writeln!(o, "\n## Loops (µs)\n\n| loop | period | core | policy | cycles | misses | miss rate | overruns | wake-up p50 / p99 / p99.9 / max | compute p50 / p99 / max | response p99 |\n|---|---|---|---|---|---|---|---|---|---|---|");
    if let Some(loops) = r["loops"].as_object() {
        for (name, l) in loops {
            let cycles = l["cycles"].as_f64().unwrap_or(0.0);
            let misses = l["deadline_misses"].as_f64().unwrap_or(0.0);
            let rate = if cycles > 0.0 {
                format!("{:.2e}", misses / cycles)
            } else {
                "–".into()
            };
            let w = &l["wakeup_latency_us"];
            let cm = &l["compute_us"];
            let _ = writeln!(
                o,
                "| {name} | {} | {} | {} | {} | {} | {rate} | {} | {} / {} / {} / {} | {} / {} / {} | {} |",
                num(&l["period_us"], 0), num(&l["core"], 0), l["policy"].as_str().unwrap_or("?"), l["cycles"], l["deadline_misses"], l["overruns"],
                num(&w["p50"], 1), num(&w["p99"], 1), num(&w["p999"], 1), num(&w["max"], 1),
                num(&cm["p50"], 1), num(&cm["p99"], 1), num(&cm["max"], 1), num(&l["response_us"]["p99"], 1)
            );
        }
    }
    let ipc = &r["ipc"]["sense_to_actuate_us"];
    if ipc.is_object() {
        let _ = writeln!(o, "\nSense to actuate (state k published → τ from it published): p50 {} µs, p99 {} µs, max {} µs.", num(&ipc["p50"], 1), num(&ipc["p99"], 1), num(&ipc["max"], 1));
    }
    let mpc = &r["mpc"];
    if mpc.is_object() {
        let s = &mpc["solve_us"];
        let _ = writeln!(o, "\n## MPC\n\n| | |\n|---|---|\n| solve, all joints (µs) | mean {} · p50 {} · p99 {} · max {} |\n| iterations | mean {} · max {} |\n| status | {} |\n| joint solves: unconstrained minimiser · Clarabel | {} · {} |\n| fallback plans | {} |",
            num(&s["mean"], 1), num(&s["p50"], 1), num(&s["p99"], 1), num(&s["max"], 1), num(&mpc["iterations"]["mean"], 2), mpc["iterations"]["max"], mpc["status"], mpc["unconstrained_solves"], mpc["interior_point_solves"], mpc["fallback_plans"]);
    }
    for section in sections {
        o.push_str(&section.markdown);
    }
    let pc = &r["plant"]["counters"];
    if pc.is_object() {
        let _ = writeln!(o, "\n## Plant\n\n| saturated periods | watchdog periods (engagements) | periods outside joint limits (entries) |\n|---|---|---|\n| {} | {} ({}) | {} ({}) |",
            pc["saturations"], pc["watchdog_periods"], pc["watchdog_engagements"], pc["limit_periods"], pc["limit_entries"]);
    }
    if let Some(faults) = r["faults"].as_array().filter(|f| !f.is_empty()) {
        let _ = writeln!(o, "\n## Faults\n\n| kind | target | at (s) | detected after (ms) | recovered after (ms) | max error during / before (rad) | violations | outcome |\n|---|---|---|---|---|---|---|---|");
        for f in faults {
            let _ = writeln!(
                o,
                "| {} | {} | {} | {} | {} | {} / {} | {} | {}: {} |",
                f["kind"].as_str().unwrap_or("?"),
                f["target"].as_str().unwrap_or("?"),
                num(&f["at_s"], 3),
                num(&f["detected_after_ms"], 1),
                num(&f["recovered_after_ms"], 1),
                num(&f["max_error_during"], 4),
                num(&f["max_error_before"], 4),
                f["violations_during"],
                f["outcome"].as_str().unwrap_or("?"),
                f["why"].as_str().unwrap_or("")
            );
        }
    }
    let lg = &r["logger"];
    if lg.is_object() {
        let rec = &r["recording"];
        let size = match (rec["bytes"].as_f64(), rec["bytes_per_s"].as_f64()) {
            (Some(b), Some(ps)) => format!(
                " {:.2} MB in {} segment(s), {:.0} kB per simulated second ({});",
                b / 1e6,
                rec["segments"],
                ps / 1e3,
                rec["compression"].as_str().unwrap_or("?")
            ),
            _ => String::new(),
        };
        let _ = writeln!(o, "\n## Recording\n\n`log.mcap`:{size} {} messages lost by the logger in all. Per channel (received / lost / rejected):\n", lg["lost_total"]);
        if let Some(ch) = lg["channels"].as_object() {
            for (k, v) in ch {
                let _ = writeln!(
                    o,
                    "- {k}: {} / {} / {}",
                    v["received"], v["lost"], v["rejected"]
                );
            }
        }
    }
    o
}
