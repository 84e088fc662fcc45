//! `cadence compare`: seed 000's experiment — the same plant, seed and reference with MPC/ISM
//! and with MPC alone — side by side with the seed's TABLE II and its timing table.

use crate::launcher::{self, RunOutcome, RunRequest};
use crate::shard::Shard;
use cadence::config::ClockMode;
use serde::{Deserialize, Serialize};
use serde_json::{json, Value};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// The seed's TABLE II and timing table (MATLAB).
pub fn paper() -> Value {
    json!({
        "mpc_ism": {
            "rms_error": [0.0070, 0.0102, 0.0152],
            "control_effort": [8.0600, 13.4217, 34.8530],
        },
        "mpc_only": {
            "rms_error": [0.2105, 0.3749, 1.0458],
            "control_effort": [8.0303, 13.4839, 41.2172],
        },
        "mpc_solve_us": {"mean": 18000.0, "min": 17000.0, "max": 710000.0, "std": 11000.0},
        "ism_step_us": {"mean": 29.0, "min": 27.0, "max": 8600.0, "std": 140.0},
    })
}

fn timing(v: &Value) -> Value {
    json!({"mean": v["mean"], "min": v["min"], "max": v["max"], "std": v["std"], "p99": v["p99"]})
}

/// The compare.json entry of one run's report.
pub fn strategy(report: &Value) -> Value {
    json!({
        "rms_error": report["tracking"]["rms_error"],
        "control_effort": report["tracking"]["control_effort"],
        "control_effort_eq": report["tracking"]["control_effort_eq"],
        "violations": report["constraints"],
        "mpc_solve_us": timing(&report["mpc"]["solve_us"]),
        "ism_step_us": timing(&report["ism"]["step_us"]),
        "fallback_plans": report["mpc"]["fallback_plans"],
        "complete": report["complete"],
    })
}

fn f(v: &Value) -> f64 {
    v.as_f64().unwrap_or(f64::NAN)
}

fn joints(v: &Value, digits: usize) -> String {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| format!("{:.*}", digits, f(x)))
                .collect::<Vec<_>>()
                .join(" / ")
        })
        .unwrap_or_else(|| "–".into())
}

fn counts(v: &Value) -> String {
    v.as_array()
        .map(|a| {
            a.iter()
                .map(|x| x.to_string())
                .collect::<Vec<_>>()
                .join("/")
        })
        .unwrap_or_else(|| "–".into())
}

/// The Markdown table a person reads.
pub fn markdown(c: &Value, clock: ClockMode) -> String {
    let p = &c["paper"];
    let mut out = String::new();
    let _ = writeln!(out, "# Seed 000: MPC/ISM against MPC alone\n");
    let _ = writeln!(out, "Clock: {}. Same plant (perturbed PUMA 560, friction, η), seed and reference for both strategies. Per joint 1 / 2 / 3.\n", clock.name());
    if let Some(o) = c["overrides"].as_array().filter(|o| !o.is_empty()) {
        let _ = writeln!(
            out,
            "Overrides: {}\n",
            o.iter()
                .filter_map(|x| x.as_str())
                .collect::<Vec<_>>()
                .join(", ")
        );
    }
    let _ = writeln!(
        out,
        "| strategy | e_RMS (rad) | E_c = RMS(v) (rad/s²) | E_c,eq = RMS(u_MPC + ũ_eq) (rad/s²) | violations q / q̇ / v (samples) |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    for (name, key) in [
        ("MPC/ISM (Cadence)", "mpc_ism"),
        ("MPC alone (Cadence)", "mpc_only"),
    ] {
        let s = &c[key];
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} · {} · {} |",
            joints(&s["rms_error"], 4),
            joints(&s["control_effort"], 2),
            joints(&s["control_effort_eq"], 2),
            counts(&s["violations"]["q"]),
            counts(&s["violations"]["qd"]),
            counts(&s["violations"]["v"])
        );
    }
    for (name, key) in [
        ("MPC/ISM (paper)", "mpc_ism"),
        ("MPC alone (paper)", "mpc_only"),
    ] {
        let s = &p[key];
        let _ = writeln!(
            out,
            "| {name} | {} | {} (one index, E_c) | | {} |",
            joints(&s["rms_error"], 4),
            joints(&s["control_effort"], 2),
            if key == "mpc_ism" {
                "none"
            } else {
                "reported, not counted"
            }
        );
    }
    let _ = writeln!(
        out,
        "\nRMS-error ratio MPC alone / MPC-ISM: {}\n",
        joints(&c["rms_ratio"], 1)
    );
    if let Some(n) = c["summary"]["seeds"].as_u64() {
        let _ = writeln!(
            out,
            "The rows above are seed 1's. Over seeds 1..{n} (each a new draw of the plant's constants and noise), per joint mean ± std [worst]:\n"
        );
        let _ = writeln!(out, "| strategy | e_RMS (rad) | E_c (rad/s²) | E_c,eq (rad/s²) | violations q / q̇ / v, worst |");
        let _ = writeln!(out, "|---|---|---|---|---|");
        let cell = |v: &Value, digits: usize| -> String {
            (0..v["mean"].as_array().map_or(0, Vec::len))
                .map(|j| {
                    format!(
                        "{:.*} ± {:.*} [{:.*}]",
                        digits,
                        f(&v["mean"][j]),
                        digits,
                        f(&v["std"][j]),
                        digits,
                        f(&v["max"][j])
                    )
                })
                .collect::<Vec<_>>()
                .join(" / ")
        };
        for (name, key) in [("MPC/ISM", "mpc_ism"), ("MPC alone", "mpc_only")] {
            let s = &c["summary"][key];
            let _ = writeln!(
                out,
                "| {name} | {} | {} | {} | {} · {} · {} |",
                cell(&s["rms_error"], 5),
                cell(&s["control_effort"], 2),
                cell(&s["control_effort_eq"], 2),
                joints(&s["violations"]["q"]["max"], 0),
                joints(&s["violations"]["qd"]["max"], 0),
                joints(&s["violations"]["v"]["max"], 0)
            );
        }
        let _ = writeln!(
            out,
            "| MPC/ISM (paper) | {} | | | |\n",
            joints(&c["paper"]["mpc_ism"]["rms_error"], 4)
        );
    }
    let _ = writeln!(out, "| timing | mean | min | max | std | p99 |");
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    let row = |out: &mut String, name: &str, v: &Value| {
        let _ = writeln!(
            out,
            "| {name} | {:.1} µs | {:.1} µs | {:.1} µs | {:.1} µs | {} |",
            f(&v["mean"]),
            f(&v["min"]),
            f(&v["max"]),
            f(&v["std"]),
            if v["p99"].is_null() {
                "–".to_string()
            } else {
                format!("{:.1} µs", f(&v["p99"]))
            }
        );
    };
    row(
        &mut out,
        "MPC solve, 3 joints (Cadence, MPC/ISM run)",
        &c["mpc_ism"]["mpc_solve_us"],
    );
    row(&mut out, "MPC solve (paper, MATLAB)", &p["mpc_solve_us"]);
    row(
        &mut out,
        "ISM + inverse dynamics step (Cadence)",
        &c["mpc_ism"]["ism_step_us"],
    );
    row(&mut out, "ISM step (paper, MATLAB)", &p["ism_step_us"]);
    let _ = writeln!(out, "\nE_c = RMS(v), v = u_MPC + u_ISM: with ISM it is dominated by the switching term (|u_ISM| = U_max every cycle), so it sits near U_max. E_c,eq = RMS(u_MPC + ũ_eq) is the seed's own reading (its MPC slide writes v_i = u_i + ũ_ISM,eq, the switching term replaced by its filtered equivalent control): that is the one of the paper's magnitude. Without ISM the two are the same.");
    out
}

/// What a comparison was asked to do.
#[derive(Debug, Clone)]
pub struct CompareRequest {
    /// Directory with `default.toml` (MPC/ISM) and `mpc-only.toml` (MPC alone).
    pub config_dir: PathBuf,
    /// Directory of the binaries.
    pub bin_dir: PathBuf,
    /// Clock of both runs.
    pub clock: ClockMode,
    /// Output directory.
    pub out: PathBuf,
    /// `--set` overrides of both runs.
    pub overrides: Vec<String>,
    /// Clear a used output directory instead of refusing it.
    pub force: bool,
    /// Run both on seeds 1..=N (`None`: the scenario's own seed, once).
    pub seeds: Option<u64>,
    /// This command's part of the runs (`None`: all of them).
    pub shard: Option<Shard>,
}

/// The two strategies: the compare.json key and the scenario file of each.
const STRATEGIES: [(&str, &str); 2] = [("mpc_ism", "default.toml"), ("mpc_only", "mpc-only.toml")];

/// What decides a comparison's runs and their results, kept in a shard's `compare-part.json`:
/// parts merge only when these agree.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparePlan {
    /// Clock of every run.
    pub clock: ClockMode,
    /// `--set` overrides.
    pub overrides: Vec<String>,
    /// Seeds 1..=N, or the scenario's own seed.
    pub seeds: Option<u64>,
    /// FNV-1a of `default.toml` and `mpc-only.toml`, in that order.
    pub config_digests: Vec<String>,
}

/// One run of a comparison: its place in the fixed order (seed outermost, then MPC/ISM before
/// MPC alone) and its compare.json entry.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct CompareRun {
    /// Position among all runs of the comparison.
    pub index: usize,
    /// `scenario.seed` (`None`: the scenario's own).
    pub seed: Option<u64>,
    /// `mpc_ism` or `mpc_only`.
    pub strategy: String,
    /// Its compare.json entry ([`strategy`]).
    pub entry: Value,
}

/// A shard's output: its plan, its shard and its runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComparePart {
    /// The comparison it is part of.
    pub plan: ComparePlan,
    /// Which part.
    pub shard: Shard,
    /// The part's runs.
    pub runs: Vec<CompareRun>,
}

/// Every run of a comparison, in the fixed order: (index, seed, strategy key, scenario file).
fn all_runs(seeds: Option<u64>) -> Vec<(usize, Option<u64>, &'static str, &'static str)> {
    let seeds: Vec<Option<u64>> = match seeds {
        None => vec![None],
        Some(n) => (1..=n).map(Some).collect(),
    };
    seeds
        .into_iter()
        .flat_map(|seed| STRATEGIES.iter().map(move |(k, f)| (seed, *k, *f)))
        .enumerate()
        .map(|(i, (seed, k, f))| (i, seed, k, f))
        .collect()
}

/// Run both strategies and write `DIR/compare.json` and `DIR/compare.md`. With `seeds`, both
/// run on every realisation `scenario.seed = 1..=seeds` (in `DIR/seed<k>/`), and compare.json
/// gains `per_seed` and `summary` (mean, std, min, max over the seeds); the top-level entries
/// are then seed 1's. With a shard, only its runs are made and `DIR/compare-part.json` is
/// written instead, for [`merge`].
pub fn run(req: &CompareRequest) -> Result<Value, String> {
    if req.seeds == Some(0) {
        return Err("--seeds must be at least 1".into());
    }
    let digests = STRATEGIES
        .iter()
        .map(|(_, file)| crate::shard::digest_file(&req.config_dir.join(file)))
        .collect::<Result<Vec<_>, _>>()?;
    let plan = ComparePlan {
        clock: req.clock,
        overrides: req.overrides.clone(),
        seeds: req.seeds,
        config_digests: digests,
    };
    cadence::layout::prepare_run_dir(&req.out, req.force).map_err(|e| format!("--out {e}"))?;
    let mut runs = Vec::new();
    let mine: Vec<_> = all_runs(req.seeds)
        .into_iter()
        .filter(|(i, ..)| crate::shard::holds(req.shard, *i))
        .collect();
    for (n, (index, seed, key, file)) in mine.iter().enumerate() {
        let mut o = req.overrides.clone();
        let dir = match seed {
            Some(seed) => {
                o.push(format!("scenario.seed={seed}"));
                crate::note!(
                    "cadence: compare: seed {seed}, {key} ({} of {})",
                    n + 1,
                    mine.len()
                );
                req.out.join(format!("seed{seed}"))
            }
            None => req.out.clone(),
        };
        let run_req = RunRequest {
            config: req.config_dir.join(file),
            clock: Some(req.clock),
            duration_s: None,
            out: dir.join(key),
            bin_dir: req.bin_dir.clone(),
            overrides: o,
            faults: Vec::new(),
            force: false,
            split: Default::default(),
        };
        let report = run_to_report(&run_req, key)?;
        runs.push(CompareRun {
            index: *index,
            seed: *seed,
            strategy: key.to_string(),
            entry: strategy(&report),
        });
    }
    if let Some(shard) = req.shard {
        let part = ComparePart { plan, shard, runs };
        let path = req.out.join("compare-part.json");
        cadence::layout::write_file(
            &path,
            serde_json::to_string_pretty(&part)
                .unwrap_or_default()
                .as_bytes(),
        )
        .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
        crate::note!(
            "cadence: compare shard {shard}: {} runs in {}; combine the shards with `scripts/compare merge`",
            part.runs.len(),
            path.display()
        );
        return serde_json::to_value(&part).map_err(|e| e.to_string());
    }
    let c = assemble(&plan, &runs)?;
    let md = markdown(&c, req.clock);
    write_outputs(&req.out, "compare", &c, &md)?;
    crate::out!("{md}");
    Ok(c)
}

/// Combine the `compare-part.json` of every shard directory into exactly the compare.json
/// and compare.md one unsharded comparison writes, in `out` (new, or cleared with `force`).
/// Parts of another comparison (other scenario texts, overrides, seeds or clock) and an
/// incomplete set are refused.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<Value, String> {
    let mut plan: Option<ComparePlan> = None;
    let mut runs: Vec<CompareRun> = Vec::new();
    for d in dirs {
        let path = d.join("compare-part.json");
        let text =
            std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
        let part: ComparePart =
            serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))?;
        match &plan {
            None => plan = Some(part.plan),
            Some(p) if *p != part.plan => {
                return Err(format!(
                    "{} is a part of another comparison (scenario texts, overrides, seeds or clock differ)",
                    d.display()
                ))
            }
            Some(_) => {}
        }
        runs.extend(part.runs);
    }
    let Some(plan) = plan else {
        return Err("no directories given".into());
    };
    runs.sort_by_key(|r| r.index);
    runs.dedup_by_key(|r| r.index);
    let expected = all_runs(plan.seeds).len();
    if runs.len() != expected {
        return Err(format!(
            "the shards hold {} of the comparison's {expected} runs",
            runs.len()
        ));
    }
    crate::shard::prepare_merge_out(out, force)?;
    let c = assemble(&plan, &runs)?;
    let md = markdown(&c, plan.clock);
    write_outputs(out, "compare", &c, &md)?;
    crate::out!("{md}");
    Ok(c)
}

/// compare.json from all runs of a comparison, in their fixed order.
fn assemble(plan: &ComparePlan, runs: &[CompareRun]) -> Result<Value, String> {
    let entry = |seed: Option<u64>, key: &str| -> Result<Value, String> {
        runs.iter()
            .find(|r| r.seed == seed && r.strategy == key)
            .map(|r| r.entry.clone())
            .ok_or_else(|| format!("no {key} run for seed {seed:?}"))
    };
    let mut per_seed = Vec::new();
    let (a, b) = match plan.seeds {
        None => (entry(None, "mpc_ism")?, entry(None, "mpc_only")?),
        Some(n) => {
            for seed in 1..=n {
                per_seed.push(json!({
                    "seed": seed,
                    "mpc_ism": entry(Some(seed), "mpc_ism")?,
                    "mpc_only": entry(Some(seed), "mpc_only")?,
                }));
            }
            (entry(Some(1), "mpc_ism")?, entry(Some(1), "mpc_only")?)
        }
    };
    let ratio: Vec<f64> = (0..3)
        .map(|j| f(&b["rms_error"][j]) / f(&a["rms_error"][j]))
        .collect();
    let mut c = json!({"clock": plan.clock.name(), "overrides": plan.overrides, "paper": paper(), "mpc_ism": a, "mpc_only": b, "rms_ratio": ratio});
    if !per_seed.is_empty() {
        c["summary"] = json!({
            "seeds": per_seed.len(),
            "mpc_ism": summarise(&per_seed, "mpc_ism"),
            "mpc_only": summarise(&per_seed, "mpc_only"),
        });
        c["per_seed"] = Value::Array(per_seed);
    }
    Ok(c)
}

/// Per joint {mean, std, min, max} over the seeds of every per-joint figure of `key`.
fn summarise(per_seed: &[Value], key: &str) -> Value {
    let figure = |path: &[&str]| -> Value {
        let at = |v: &Value| path.iter().fold(v.clone(), |v, k| v[*k].clone());
        let joints = at(&per_seed[0][key]).as_array().map_or(0, Vec::len);
        let stats: Vec<[f64; 4]> = (0..joints)
            .map(|j| {
                let xs: Vec<f64> = per_seed.iter().map(|s| f(&at(&s[key])[j])).collect();
                let n = xs.len() as f64;
                let mean = xs.iter().sum::<f64>() / n;
                let var = if xs.len() > 1 {
                    xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)
                } else {
                    0.0
                };
                let min = xs.iter().copied().fold(f64::INFINITY, f64::min);
                let max = xs.iter().copied().fold(f64::NEG_INFINITY, f64::max);
                [mean, var.sqrt(), min, max]
            })
            .collect();
        let col = |i: usize| stats.iter().map(|s| s[i]).collect::<Vec<f64>>();
        json!({"mean": col(0), "std": col(1), "min": col(2), "max": col(3)})
    };
    json!({
        "rms_error": figure(&["rms_error"]),
        "control_effort": figure(&["control_effort"]),
        "control_effort_eq": figure(&["control_effort_eq"]),
        "violations": {
            "q": figure(&["violations", "q"]),
            "qd": figure(&["violations", "qd"]),
            "v": figure(&["violations", "v"]),
        },
    })
}

/// Runs `req` end to end and reads its report.json; a failed or interrupted run is an error
/// naming `key`.
pub fn run_to_report(req: &RunRequest, key: &str) -> Result<Value, String> {
    let (outcome, path) = launcher::run(req).map_err(|e| format!("{key}: {e}"))?;
    match outcome {
        RunOutcome::Completed => {}
        RunOutcome::Failed(p) => return Err(format!("{key} run failed: {}", p.join("; "))),
        RunOutcome::Interrupted => return Err(format!("{key} run interrupted")),
    }
    let text = std::fs::read_to_string(&path).map_err(|e| format!("{}: {e}", path.display()))?;
    serde_json::from_str(&text).map_err(|e| format!("{}: {e}", path.display()))
}

/// Writes `<stem>.json` (pretty) and `<stem>.md` into `out`.
pub fn write_outputs(out: &Path, stem: &str, json: &Value, md: &str) -> Result<(), String> {
    for (name, data) in [
        (
            format!("{stem}.json"),
            serde_json::to_string_pretty(json).unwrap_or_default(),
        ),
        (format!("{stem}.md"), md.to_string()),
    ] {
        let path = out.join(name);
        cadence::layout::write_file(&path, data.as_bytes())
            .map_err(|e| format!("cannot write {}: {e}", path.display()))?;
    }
    Ok(())
}
