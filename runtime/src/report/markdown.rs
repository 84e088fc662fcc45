//! `report.md`: the tables a person reads, from the typed report: the run, the machine and what
//! it granted, tracking per joint, constraints, the loops with percentiles and miss rates, the
//! MPC, the experiments' tables, the plant, the faults and the recording.

use super::document::{GrantSummary, Report};
use crate::section::{number, ExperimentSection};
use std::fmt::Write as _;

/// A per-joint row: `a / b / c` with `digits` decimals.
fn per_joint(v: &[f64], digits: usize) -> String {
    match v.is_empty() {
        true => "–".into(),
        false => v
            .iter()
            .map(|x| number(*x, digits))
            .collect::<Vec<_>>()
            .join(" / "),
    }
}

/// A per-joint row of counts.
fn counts(v: &[u64]) -> String {
    v.iter()
        .map(|x| x.to_string())
        .collect::<Vec<_>>()
        .join(" / ")
}

/// `report.md` of `r` with the experiments' `sections`.
pub fn markdown(r: &Report, sections: &[ExperimentSection]) -> String {
    let mut o = String::new();
    run(&mut o, r);
    tracking(&mut o, r);
    loops(&mut o, r);
    mpc(&mut o, r);
    for section in sections {
        o.push_str(&section.markdown);
    }
    plant(&mut o, r);
    faults(&mut o, r);
    recording(&mut o, r);
    o
}

fn run(o: &mut String, r: &Report) {
    let _ = writeln!(o, "# Run report: {}\n", r.scenario);
    let _ = writeln!(o, "{}\n", r.description);
    let _ = writeln!(o, "| run | |\n|---|---|");
    for (k, v) in [
        ("clock", r.clock.name().to_string()),
        ("duration (s)", number(r.duration_s, 3)),
        ("wall time (s)", number(r.wall_s, 3)),
        ("run id", r.run_id.clone()),
        ("complete", r.complete.to_string()),
    ] {
        let _ = writeln!(o, "| {k} | {v} |");
    }
    if !r.problems.is_empty() {
        let _ = writeln!(o, "| problems | {} |", r.problems.join("; "));
    }
    let m = &r.machine;
    let _ = writeln!(
        o,
        "\n## Machine\n\n| | |\n|---|---|\n| kernel | {} |\n| CPUs | {} |",
        m.kernel, m.cpus
    );
    for (k, g) in [
        ("sched_fifo", &m.sched_fifo),
        ("mlockall", &m.mlockall),
        ("cpu_dma_latency", &m.cpu_dma_latency),
        ("pinning", &m.pinning),
    ] {
        let extra = match g {
            GrantSummary::Refused { refusals } => format!(
                " ({})",
                refusals
                    .iter()
                    .map(|x| format!("{}: errno {} {}", x.role, x.errno, x.error))
                    .collect::<Vec<_>>()
                    .join("; ")
            ),
            _ => String::new(),
        };
        let _ = writeln!(o, "| {k} | {}{extra} |", g.status());
    }
}

fn tracking(o: &mut String, r: &Report) {
    if let Some(t) = &r.tracking {
        let _ = writeln!(
            o,
            "\n## Tracking (e = q − q_ref, per joint)\n\n| | |\n|---|---|"
        );
        let _ = writeln!(
            o,
            "| RMS error | {} |\n| max abs error | {} |\n| final error | {} |",
            per_joint(&t.rms_error, 5),
            per_joint(&t.max_abs_error, 5),
            per_joint(&t.final_error, 5)
        );
        let _ = writeln!(o, "| E_c = RMS(v) | {} |", per_joint(&t.control_effort, 3));
        if !t.control_effort_eq.is_empty() {
            let _ = writeln!(
                o,
                "| E_c,eq = RMS(v with ũ_eq for the switching term) | {} |",
                per_joint(&t.control_effort_eq, 3)
            );
        }
    }
    if let Some(c) = &r.constraints {
        let _ = writeln!(o, "\n## Constraint violations (samples, per joint)\n\n| q | q̇ | v |\n|---|---|---|\n| {} | {} | {} |", counts(&c.q), counts(&c.qd), counts(&c.v));
    }
}

fn loops(o: &mut String, r: &Report) {
    let _ = writeln!(o, "\n## Loops (µs)\n\n| loop | period | core | policy | cycles | misses | miss rate | overruns | wake-up p50 / p99 / p99.9 / max | compute p50 / p99 / max | response p99 |\n|---|---|---|---|---|---|---|---|---|---|---|");
    for (name, l) in &r.loops {
        let rate = match l.cycles {
            0 => "–".into(),
            c => format!("{:.2e}", l.deadline_misses as f64 / c as f64),
        };
        let (w, c) = (&l.wakeup_latency_us, &l.compute_us);
        let core = l.core.map(|c| c.to_string()).unwrap_or_else(|| "–".into());
        let _ = writeln!(
            o,
            "| {name} | {} | {core} | {} | {} | {} | {rate} | {} | {} / {} / {} / {} | {} / {} / {} | {} |",
            l.period_us, l.policy, l.cycles, l.deadline_misses, l.overruns,
            number(w.p50, 1), number(w.p99, 1), number(w.p999, 1), number(w.max, 1),
            number(c.p50, 1), number(c.p99, 1), number(c.max, 1), number(l.response_us.p99, 1)
        );
    }
    if let Some(ipc) = &r.ipc.sense_to_actuate_us {
        let _ = writeln!(o, "\nSense to actuate (state k published → τ from it published): p50 {} µs, p99 {} µs, max {} µs.", number(ipc.p50, 1), number(ipc.p99, 1), number(ipc.max, 1));
    }
}

fn mpc(o: &mut String, r: &Report) {
    if let Some(m) = &r.mpc {
        let s = &m.solve_us;
        let status = serde_json::to_string(&m.status).unwrap_or_default();
        let _ = writeln!(o, "\n## MPC\n\n| | |\n|---|---|\n| solve, all joints (µs) | mean {} · p50 {} · p99 {} · max {} |\n| iterations | mean {} · max {} |\n| status | {status} |\n| joint solves: unconstrained minimiser · Clarabel | {} · {} |\n| fallback plans | {} |",
            number(s.mean, 1), number(s.p50, 1), number(s.p99, 1), number(s.max, 1), number(m.iterations.mean, 2), m.iterations.max, m.unconstrained_solves, m.interior_point_solves, m.fallback_plans);
    }
}

fn plant(o: &mut String, r: &Report) {
    if let Some(p) = &r.plant {
        let c = &p.counters;
        let _ = writeln!(o, "\n## Plant\n\n| saturated periods | watchdog periods (engagements) | periods outside joint limits (entries) |\n|---|---|---|\n| {} | {} ({}) | {} ({}) |",
            c.saturations, c.watchdog_periods, c.watchdog_engagements, c.limit_periods, c.limit_entries);
    }
}

fn faults(o: &mut String, r: &Report) {
    if r.faults.is_empty() {
        return;
    }
    let _ = writeln!(o, "\n## Faults\n\n| kind | target | at (s) | detected after (ms) | recovered after (ms) | max error during / before (rad) | violations | outcome |\n|---|---|---|---|---|---|---|---|");
    let opt = |v: Option<f64>, d: usize| v.map(|x| number(x, d)).unwrap_or_else(|| "–".into());
    for f in &r.faults {
        let _ = writeln!(
            o,
            "| {} | {} | {} | {} | {} | {} / {} | {} | {}: {} |",
            f.kind.name(),
            f.target,
            number(f.at_s, 3),
            opt(f.detected_after_ms, 1),
            opt(f.recovered_after_ms, 1),
            opt(f.max_error_during, 4),
            opt(f.max_error_before, 4),
            f.violations_during,
            f.outcome.name(),
            f.why
        );
    }
}

fn recording(o: &mut String, r: &Report) {
    let Some(lg) = &r.logger else {
        return;
    };
    let rec = &r.recording;
    let size = match rec.bytes_per_s {
        Some(ps) => format!(
            " {:.2} MB in {} segment(s), {:.0} kB per simulated second ({});",
            rec.bytes as f64 / 1e6,
            rec.segments,
            ps / 1e3,
            rec.compression
        ),
        None => String::new(),
    };
    let _ = writeln!(o, "\n## Recording\n\n`log.mcap`:{size} {} messages lost by the logger in all. Per channel (received / lost / rejected):\n", lg.lost_total);
    for (k, v) in &lg.channels {
        let _ = writeln!(o, "- {k}: {} / {} / {}", v.received, v.lost, v.rejected);
    }
}
