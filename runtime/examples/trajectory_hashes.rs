//! Every shipped scenario (`config/*.toml`) closed in one process in lockstep, and the
//! fingerprint of its plant trajectory (every true state's tick, q and q̇ bit patterns): the
//! number a refactoring must leave unchanged. `scripts/trajectory-hashes [--duration S]`
//! prints one line per scenario: file, simulated seconds, hash.
//!
//! The multi-process lockstep run of each scenario equals this in-process run bit for bit (the
//! `the_lockstep_processes_match_the_in_process_run_bit_for_bit` test), so these are also the
//! hashes the processes' `report.json → plant.trajectory_hash` shows.

use std::process::ExitCode;

fn main() -> ExitCode {
    let mut args = std::env::args().skip(1);
    let mut duration: Option<f64> = None;
    while let Some(a) = args.next() {
        match a.as_str() {
            "--duration" => match args.next().and_then(|v| v.parse::<f64>().ok()) {
                Some(d) if d.is_finite() && d > 0.0 => duration = Some(d),
                _ => {
                    eprintln!("trajectory-hashes: --duration takes a positive number of seconds");
                    return ExitCode::from(2);
                }
            },
            "-h" | "--help" => {
                println!(
                    "usage: trajectory-hashes [--duration S]   (default: each scenario's own)"
                );
                return ExitCode::SUCCESS;
            }
            other => {
                eprintln!("trajectory-hashes: unknown argument '{other}' (see --help)");
                return ExitCode::from(2);
            }
        }
    }
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../config");
    let mut files: Vec<_> = match std::fs::read_dir(&dir) {
        Ok(d) => d
            .flatten()
            .map(|e| e.path())
            .filter(|p| p.extension().is_some_and(|x| x == "toml"))
            .collect(),
        Err(e) => {
            eprintln!("trajectory-hashes: {}: {e}", dir.display());
            return ExitCode::FAILURE;
        }
    };
    files.sort();
    let mut failed = false;
    for path in files {
        let name = path.file_name().unwrap_or_default().to_string_lossy();
        let mut s = match cadence::config::Scenario::load(&path) {
            Ok(s) => s,
            Err(e) => {
                eprintln!("{name}: {e}");
                failed = true;
                continue;
            }
        };
        if let Some(d) = duration {
            s.scenario.duration_s = d;
        }
        match cadence::sim::simulate(&s, &cadence::experiments::catalog()) {
            Ok(o) => println!(
                "{name:<32} {:>6.2} s  {:016x}",
                s.scenario.duration_s, o.trajectory_hash
            ),
            Err(e) => {
                eprintln!("{name}: {e}");
                failed = true;
            }
        }
    }
    match failed {
        true => ExitCode::FAILURE,
        false => ExitCode::SUCCESS,
    }
}
