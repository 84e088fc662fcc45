//! `cadence compare`: seed 000's experiment — the same plant, seed and reference with MPC/ISM
//! and with MPC alone — side by side with the seed's TABLE II and its timing table.

use crate::batch::shard::Shard;
use crate::launcher::{self, RunOutcome, RunRequest};
use cadence::config::ClockMode;
use cadence::report::Report;
use cadence::stats::{Percentiles, Violations};
use serde::{Deserialize, Serialize};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// A timing as compare.json holds it, µs.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Mean.
    pub mean: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// Standard deviation.
    pub std: f64,
    /// 99th percentile (`None` for the paper's, which gives none).
    pub p99: Option<f64>,
}

impl From<&Percentiles> for Timing {
    fn from(p: &Percentiles) -> Timing {
        Timing {
            mean: p.mean,
            min: p.min,
            max: p.max,
            std: p.std,
            p99: Some(p.p99),
        }
    }
}

/// One strategy's row of the paper's TABLE II.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PaperRow {
    /// e_RMS per joint, rad.
    pub rms_error: Vec<f64>,
    /// E_c per joint, rad/s².
    pub control_effort: Vec<f64>,
}

/// The seed's TABLE II and timing table (MATLAB).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Paper {
    /// MPC/ISM.
    pub mpc_ism: PaperRow,
    /// MPC alone.
    pub mpc_only: PaperRow,
    /// One MPC solve.
    pub mpc_solve_us: Timing,
    /// One ISM step.
    pub ism_step_us: Timing,
}

/// The seed's TABLE II and timing table (MATLAB).
pub fn paper() -> Paper {
    let t = |mean, min, max, std| Timing {
        mean,
        min,
        max,
        std,
        p99: None,
    };
    Paper {
        mpc_ism: PaperRow {
            rms_error: vec![0.0070, 0.0102, 0.0152],
            control_effort: vec![8.0600, 13.4217, 34.8530],
        },
        mpc_only: PaperRow {
            rms_error: vec![0.2105, 0.3749, 1.0458],
            control_effort: vec![8.0303, 13.4839, 41.2172],
        },
        mpc_solve_us: t(18000.0, 17000.0, 710000.0, 11000.0),
        ism_step_us: t(29.0, 27.0, 8600.0, 140.0),
    }
}

/// One run's entry of compare.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Strategy {
    /// e_RMS per joint, rad.
    pub rms_error: Vec<f64>,
    /// E_c = RMS(v) per joint.
    pub control_effort: Vec<f64>,
    /// E_c,eq = RMS(u_MPC + ũ_eq) per joint.
    pub control_effort_eq: Vec<f64>,
    /// Constraint violations.
    pub violations: Option<Violations>,
    /// One plan's solve, all joints.
    pub mpc_solve_us: Option<Timing>,
    /// The fast loop's step.
    pub ism_step_us: Option<Timing>,
    /// Plans on the fallback.
    pub fallback_plans: Option<u64>,
    /// The run was complete.
    pub complete: bool,
}

/// The compare.json entry of one run's report; a report without tracking is an error naming
/// the run.
pub fn strategy(report: &Report, key: &str) -> Result<Strategy, String> {
    let t = report
        .tracking
        .as_ref()
        .ok_or_else(|| format!("{key}: report.json has no tracking (`tracking` is null)"))?;
    Ok(Strategy {
        rms_error: t.rms_error.clone(),
        control_effort: t.control_effort.clone(),
        control_effort_eq: t.control_effort_eq.clone(),
        violations: report.constraints.clone(),
        mpc_solve_us: report.mpc.as_ref().map(|m| Timing::from(&m.solve_us)),
        ism_step_us: report.ism.as_ref().map(|m| Timing::from(&m.step_us)),
        fallback_plans: report.mpc.as_ref().map(|m| m.fallback_plans),
        complete: report.complete,
    })
}

/// Per joint mean, standard deviation, smallest and largest over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct JointStats {
    /// Mean per joint.
    pub mean: Vec<f64>,
    /// Standard deviation per joint (n − 1).
    pub std: Vec<f64>,
    /// Smallest per joint.
    pub min: Vec<f64>,
    /// Largest per joint.
    pub max: Vec<f64>,
}

/// The violations' statistics over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ViolationStats {
    /// Position.
    pub q: JointStats,
    /// Velocity.
    pub qd: JointStats,
    /// Commanded acceleration.
    pub v: JointStats,
}

/// One strategy over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StrategySummary {
    /// e_RMS.
    pub rms_error: JointStats,
    /// E_c.
    pub control_effort: JointStats,
    /// E_c,eq.
    pub control_effort_eq: JointStats,
    /// Violations.
    pub violations: ViolationStats,
}

/// Both strategies over the seeds.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// Seeds.
    pub seeds: usize,
    /// MPC/ISM.
    pub mpc_ism: StrategySummary,
    /// MPC alone.
    pub mpc_only: StrategySummary,
}

/// Both strategies on one seed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SeedEntry {
    /// `scenario.seed`.
    pub seed: u64,
    /// MPC/ISM.
    pub mpc_ism: Strategy,
    /// MPC alone.
    pub mpc_only: Strategy,
}

/// compare.json.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Comparison {
    /// Clock of both runs.
    pub clock: ClockMode,
    /// `--set` overrides of both runs.
    pub overrides: Vec<String>,
    /// The paper's tables.
    pub paper: Paper,
    /// MPC/ISM (seed 1's with `--seeds`).
    pub mpc_ism: Strategy,
    /// MPC alone (seed 1's with `--seeds`).
    pub mpc_only: Strategy,
    /// e_RMS of MPC alone over MPC/ISM, per joint.
    pub rms_ratio: Vec<f64>,
    /// Over the seeds (with `--seeds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub summary: Option<Summary>,
    /// Every seed's entries (with `--seeds`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub per_seed: Option<Vec<SeedEntry>>,
}

fn joints(v: &[f64], digits: usize) -> String {
    match v.is_empty() {
        true => "–".into(),
        false => v
            .iter()
            .map(|x| format!("{x:.digits$}"))
            .collect::<Vec<_>>()
            .join(" / "),
    }
}

fn counts(v: Option<&Vec<u64>>) -> String {
    v.map(|a| {
        a.iter()
            .map(|x| x.to_string())
            .collect::<Vec<_>>()
            .join("/")
    })
    .unwrap_or_else(|| "–".into())
}

/// The Markdown table a person reads.
pub fn markdown(c: &Comparison, clock: ClockMode) -> String {
    let p = &c.paper;
    let mut out = String::new();
    let _ = writeln!(out, "# Seed 000: MPC/ISM against MPC alone\n");
    let _ = writeln!(out, "Clock: {}. Same plant (perturbed PUMA 560, friction, η), seed and reference for both strategies. Per joint 1 / 2 / 3.\n", clock.name());
    if !c.overrides.is_empty() {
        let _ = writeln!(out, "Overrides: {}\n", c.overrides.join(", "));
    }
    let _ = writeln!(
        out,
        "| strategy | e_RMS (rad) | E_c = RMS(v) (rad/s²) | E_c,eq = RMS(u_MPC + ũ_eq) (rad/s²) | violations q / q̇ / v (samples) |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    for (name, s) in [
        ("MPC/ISM (Cadence)", &c.mpc_ism),
        ("MPC alone (Cadence)", &c.mpc_only),
    ] {
        let v = s.violations.as_ref();
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} · {} · {} |",
            joints(&s.rms_error, 4),
            joints(&s.control_effort, 2),
            joints(&s.control_effort_eq, 2),
            counts(v.map(|v| &v.q)),
            counts(v.map(|v| &v.qd)),
            counts(v.map(|v| &v.v))
        );
    }
    for (name, s, violations) in [
        ("MPC/ISM (paper)", &p.mpc_ism, "none"),
        ("MPC alone (paper)", &p.mpc_only, "reported, not counted"),
    ] {
        let _ = writeln!(
            out,
            "| {name} | {} | {} (one index, E_c) | | {violations} |",
            joints(&s.rms_error, 4),
            joints(&s.control_effort, 2),
        );
    }
    let _ = writeln!(
        out,
        "\nRMS-error ratio MPC alone / MPC-ISM: {}\n",
        joints(&c.rms_ratio, 1)
    );
    if let Some(summary) = &c.summary {
        seeds_table(&mut out, summary, p);
    }
    timing_table(&mut out, c);
    let _ = writeln!(out, "\nE_c = RMS(v), v = u_MPC + u_ISM: with ISM it is dominated by the switching term (|u_ISM| = U_max every cycle), so it sits near U_max. E_c,eq = RMS(u_MPC + ũ_eq) is the seed's own reading (its MPC slide writes v_i = u_i + ũ_ISM,eq, the switching term replaced by its filtered equivalent control): that is the one of the paper's magnitude. Without ISM the two are the same.");
    out
}

/// Over the seeds: per joint mean ± std [worst].
fn seeds_table(out: &mut String, summary: &Summary, p: &Paper) {
    let n = summary.seeds;
    let _ = writeln!(
        out,
        "The rows above are seed 1's. Over seeds 1..{n} (each a new draw of the plant's constants and noise), per joint mean ± std [worst]:\n"
    );
    let _ = writeln!(
        out,
        "| strategy | e_RMS (rad) | E_c (rad/s²) | E_c,eq (rad/s²) | violations q / q̇ / v, worst |"
    );
    let _ = writeln!(out, "|---|---|---|---|---|");
    let cell = |v: &JointStats, digits: usize| -> String {
        (0..v.mean.len())
            .map(|j| {
                format!(
                    "{:.*} ± {:.*} [{:.*}]",
                    digits, v.mean[j], digits, v.std[j], digits, v.max[j]
                )
            })
            .collect::<Vec<_>>()
            .join(" / ")
    };
    for (name, s) in [
        ("MPC/ISM", &summary.mpc_ism),
        ("MPC alone", &summary.mpc_only),
    ] {
        let _ = writeln!(
            out,
            "| {name} | {} | {} | {} | {} · {} · {} |",
            cell(&s.rms_error, 5),
            cell(&s.control_effort, 2),
            cell(&s.control_effort_eq, 2),
            joints(&s.violations.q.max, 0),
            joints(&s.violations.qd.max, 0),
            joints(&s.violations.v.max, 0)
        );
    }
    let _ = writeln!(
        out,
        "| MPC/ISM (paper) | {} | | | |\n",
        joints(&p.mpc_ism.rms_error, 4)
    );
}

fn timing_table(out: &mut String, c: &Comparison) {
    let p = &c.paper;
    let _ = writeln!(out, "| timing | mean | min | max | std | p99 |");
    let _ = writeln!(out, "|---|---|---|---|---|---|");
    let row = |out: &mut String, name: &str, v: Option<&Timing>| {
        let nan = Timing {
            mean: f64::NAN,
            min: f64::NAN,
            max: f64::NAN,
            std: f64::NAN,
            p99: None,
        };
        let v = v.unwrap_or(&nan);
        let _ = writeln!(
            out,
            "| {name} | {:.1} µs | {:.1} µs | {:.1} µs | {:.1} µs | {} |",
            v.mean,
            v.min,
            v.max,
            v.std,
            v.p99
                .map(|x| format!("{x:.1} µs"))
                .unwrap_or_else(|| "–".into())
        );
    };
    row(
        out,
        "MPC solve, 3 joints (Cadence, MPC/ISM run)",
        c.mpc_ism.mpc_solve_us.as_ref(),
    );
    row(out, "MPC solve (paper, MATLAB)", Some(&p.mpc_solve_us));
    row(
        out,
        "ISM + inverse dynamics step (Cadence)",
        c.mpc_ism.ism_step_us.as_ref(),
    );
    row(out, "ISM step (paper, MATLAB)", Some(&p.ism_step_us));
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
    pub entry: Strategy,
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
pub fn run(req: &CompareRequest) -> Result<Option<Comparison>, String> {
    if req.seeds == Some(0) {
        return Err("--seeds must be at least 1".into());
    }
    let digests = STRATEGIES
        .iter()
        .map(|(_, file)| crate::batch::shard::digest_file(&req.config_dir.join(file)))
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
        .filter(|(i, ..)| crate::batch::shard::holds(req.shard, *i))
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
            entry: strategy(&report, key)?,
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
        return Ok(None);
    }
    let c = assemble(&plan, &runs)?;
    let md = markdown(&c, req.clock);
    write_outputs(&req.out, "compare", &c, &md)?;
    crate::out!("{md}");
    Ok(Some(c))
}

/// Combine the `compare-part.json` of every shard directory into exactly the compare.json
/// and compare.md one unsharded comparison writes, in `out` (new, or cleared with `force`).
/// Parts of another comparison (other scenario texts, overrides, seeds or clock) and an
/// incomplete set are refused.
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<Comparison, String> {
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
    crate::batch::shard::prepare_merge_out(out, force)?;
    let c = assemble(&plan, &runs)?;
    let md = markdown(&c, plan.clock);
    write_outputs(out, "compare", &c, &md)?;
    crate::out!("{md}");
    Ok(c)
}

/// compare.json from all runs of a comparison, in their fixed order.
fn assemble(plan: &ComparePlan, runs: &[CompareRun]) -> Result<Comparison, String> {
    let entry = |seed: Option<u64>, key: &str| -> Result<Strategy, String> {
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
                per_seed.push(SeedEntry {
                    seed,
                    mpc_ism: entry(Some(seed), "mpc_ism")?,
                    mpc_only: entry(Some(seed), "mpc_only")?,
                });
            }
            (entry(Some(1), "mpc_ism")?, entry(Some(1), "mpc_only")?)
        }
    };
    let at = |v: &[f64], j: usize| v.get(j).copied().unwrap_or(f64::NAN);
    let ratio: Vec<f64> = (0..3)
        .map(|j| at(&b.rms_error, j) / at(&a.rms_error, j))
        .collect();
    let summary = (!per_seed.is_empty()).then(|| Summary {
        seeds: per_seed.len(),
        mpc_ism: summarise(per_seed.iter().map(|s| &s.mpc_ism)),
        mpc_only: summarise(per_seed.iter().map(|s| &s.mpc_only)),
    });
    Ok(Comparison {
        clock: plan.clock,
        overrides: plan.overrides.clone(),
        paper: paper(),
        mpc_ism: a,
        mpc_only: b,
        rms_ratio: ratio,
        summary,
        per_seed: (!per_seed.is_empty()).then_some(per_seed),
    })
}

/// Per joint mean, std (n − 1), min and max of `xs` (one vector per seed).
fn joint_stats(xs: &[Vec<f64>]) -> JointStats {
    let joints = xs.first().map_or(0, Vec::len);
    let mut out = JointStats {
        mean: Vec::new(),
        std: Vec::new(),
        min: Vec::new(),
        max: Vec::new(),
    };
    for j in 0..joints {
        let v: Vec<f64> = xs
            .iter()
            .map(|x| x.get(j).copied().unwrap_or(f64::NAN))
            .collect();
        let n = v.len() as f64;
        let mean = v.iter().sum::<f64>() / n;
        let var = match v.len() > 1 {
            true => v.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0),
            false => 0.0,
        };
        out.mean.push(mean);
        out.std.push(var.sqrt());
        out.min
            .push(v.iter().copied().fold(f64::INFINITY, f64::min));
        out.max
            .push(v.iter().copied().fold(f64::NEG_INFINITY, f64::max));
    }
    out
}

/// Every per-joint figure of one strategy over the seeds.
fn summarise<'a>(seeds: impl Iterator<Item = &'a Strategy> + Clone) -> StrategySummary {
    let figure =
        |f: fn(&Strategy) -> Vec<f64>| joint_stats(&seeds.clone().map(f).collect::<Vec<_>>());
    let counts = |f: fn(&Violations) -> &Vec<u64>| {
        let xs: Vec<Vec<f64>> = seeds
            .clone()
            .map(|s| {
                s.violations
                    .as_ref()
                    .map(|v| f(v).iter().map(|x| *x as f64).collect())
                    .unwrap_or_default()
            })
            .collect();
        joint_stats(&xs)
    };
    StrategySummary {
        rms_error: figure(|s| s.rms_error.clone()),
        control_effort: figure(|s| s.control_effort.clone()),
        control_effort_eq: figure(|s| s.control_effort_eq.clone()),
        violations: ViolationStats {
            q: counts(|v| &v.q),
            qd: counts(|v| &v.qd),
            v: counts(|v| &v.v),
        },
    }
}

/// Runs `req` end to end and reads its report.json; a failed or interrupted run is an error
/// naming `key`.
pub fn run_to_report(req: &RunRequest, key: &str) -> Result<Report, String> {
    let (outcome, path) = launcher::run(req).map_err(|e| format!("{key}: {e}"))?;
    match outcome {
        RunOutcome::Completed => {}
        RunOutcome::Failed(p) => return Err(format!("{key} run failed: {}", p.join("; "))),
        RunOutcome::Interrupted => return Err(format!("{key} run interrupted")),
    }
    crate::reports::read(&path).map_err(|e| e.to_string())
}

/// Writes `<stem>.json` (pretty) and `<stem>.md` into `out`.
pub fn write_outputs<T: Serialize>(
    out: &Path,
    stem: &str,
    json: &T,
    md: &str,
) -> Result<(), String> {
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
