//! Parameter sweeps and Monte Carlo runs: one scenario over a grid of config values × seeds,
//! every run a whole lockstep run of separate processes (`cadence run` as a child), several
//! at once, resumable, shardable across machines; the runs' figures summarised per grid point.
//!
//! Layout of a sweep directory:
//! - `sweep-plan.json`: what was asked (scenario, grid, seeds, duration, shard). A directory
//!   with the same plan is resumed; another plan is refused.
//! - `runs/<name>/`: one run directory per run (its report, recording, histograms);
//!   `logs/<name>.txt`: what its launcher printed.
//! - `sweep.json`, `sweep.csv`, `sweep.html`: the runs and their statistics
//!   (`sweep_outputs.rs`).
//!
//! A run is done when its `report.json` is there; an interrupted sweep runs only the others.

use cadence::report::verdicts::Outcome;
use cadence::report::Report;
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::io::IsTerminal;
use std::path::{Path, PathBuf};
use std::process::{Child, Command, Stdio};
use std::time::Duration;

use crate::batch::shard::fnv1a;
pub use crate::batch::shard::Shard;

/// Runs at once by default (measured on 2 cores: see docs/sweeps.md).
pub const DEFAULT_JOBS: usize = 2;

/// One swept config key and its values (TOML, as `--set` takes them).
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Param {
    /// Dotted config key.
    pub key: String,
    /// Values in TOML syntax.
    pub values: Vec<String>,
}

impl std::str::FromStr for Param {
    type Err = SweepError;

    /// `KEY=V1;V2;...` (`;` separates values, since TOML arrays hold commas).
    fn from_str(s: &str) -> Result<Self, SweepError> {
        let bad = |why: &str| SweepError::BadParam(s.to_string(), why.to_string());
        let (key, values) = s.split_once('=').ok_or_else(|| bad("no '='"))?;
        let key = key.trim();
        if key.is_empty() {
            return Err(bad("empty key"));
        }
        let values: Vec<String> = values.split(';').map(|v| v.trim().to_string()).collect();
        if values.iter().any(String::is_empty) {
            return Err(bad("an empty value"));
        }
        Ok(Param {
            key: key.to_string(),
            values,
        })
    }
}

/// What a sweep was asked to do: the part that decides its runs (kept in `sweep-plan.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepPlan {
    /// The scenario every run starts from, as given.
    pub config: PathBuf,
    /// FNV-1a of the scenario file's bytes: a sweep resumes or merges only with runs of the
    /// same scenario text, wherever the file lies.
    pub config_digest: String,
    /// The grid: the product of every parameter's values, the first one outermost.
    pub params: Vec<Param>,
    /// Seeds 1..=seeds per grid point (`scenario.seed`).
    pub seeds: u64,
    /// Simulated seconds per run (`None`: the scenario's own).
    pub duration_s: Option<f64>,
    /// This directory's part of the sweep (`None`: all of it).
    pub shard: Option<Shard>,
}

impl SweepPlan {
    /// A plan for `config` (read now, for its digest).
    pub fn new(
        config: PathBuf,
        params: Vec<Param>,
        seeds: u64,
        duration_s: Option<f64>,
        shard: Option<Shard>,
    ) -> Result<SweepPlan, SweepError> {
        let bytes = std::fs::read(&config).map_err(io(&config))?;
        Ok(SweepPlan {
            config,
            config_digest: fnv1a(&bytes),
            params,
            seeds,
            duration_s,
            shard,
        })
    }

    /// The same sweep as `other` (shard and the scenario's path aside).
    fn same_sweep(&self, other: &SweepPlan) -> bool {
        self.config_digest == other.config_digest
            && self.params == other.params
            && self.seeds == other.seeds
            && self.duration_s == other.duration_s
    }
}

/// A sweep to run.
#[derive(Debug, Clone)]
pub struct SweepRequest {
    /// Its runs.
    pub plan: SweepPlan,
    /// Runs at once.
    pub jobs: usize,
    /// Output directory.
    pub out: PathBuf,
    /// Directory of the binaries (`cadence`).
    pub bin_dir: PathBuf,
    /// Clear a directory that holds another sweep (or anything else) first.
    pub force: bool,
}

/// One run of the sweep.
#[derive(Debug, Clone, PartialEq)]
pub struct PlannedRun {
    /// Position in the whole sweep (shards keep it).
    pub index: usize,
    /// Its grid point.
    pub point: usize,
    /// The grid point's values, by key.
    pub params: Vec<(String, String)>,
    /// `scenario.seed`.
    pub seed: u64,
}

impl PlannedRun {
    /// Its directory name under `runs/`.
    pub fn name(&self) -> String {
        format!(
            "run{:05}-point{:03}-seed{}",
            self.index, self.point, self.seed
        )
    }

    fn overrides(&self) -> Vec<String> {
        let mut o: Vec<String> = self
            .params
            .iter()
            .map(|(k, v)| format!("{k}={v}"))
            .collect();
        o.push(format!("scenario.seed={}", self.seed));
        o
    }
}

/// The grid points of `params`, the first parameter outermost.
pub fn grid(params: &[Param]) -> Vec<Vec<(String, String)>> {
    let mut points: Vec<Vec<(String, String)>> = vec![Vec::new()];
    for p in params {
        points = points
            .into_iter()
            .flat_map(|pt| {
                p.values.iter().map(move |v| {
                    let mut next = pt.clone();
                    next.push((p.key.clone(), v.clone()));
                    next
                })
            })
            .collect();
    }
    points
}

/// Every run of the whole sweep (grid point outermost, then seeds), before sharding.
pub fn all_runs(plan: &SweepPlan) -> Vec<PlannedRun> {
    let mut runs = Vec::new();
    for (point, params) in grid(&plan.params).into_iter().enumerate() {
        for seed in 1..=plan.seeds {
            runs.push(PlannedRun {
                index: runs.len(),
                point,
                params: params.clone(),
                seed,
            });
        }
    }
    runs
}

/// The runs of this directory's part.
pub fn planned_runs(plan: &SweepPlan) -> Vec<PlannedRun> {
    all_runs(plan)
        .into_iter()
        .filter(|r| crate::batch::shard::holds(plan.shard, r.index))
        .collect()
}

/// Errors of a sweep itself (a run whose faults fail is a result, not an error).
#[derive(Debug, thiserror::Error)]
pub enum SweepError {
    /// `--param` is not `KEY=V1;V2`.
    #[error("--param '{0}': {1} (expected KEY=V1;V2;..., values in TOML syntax)")]
    BadParam(String, String),
    /// `--shard` is not `I/N`.
    #[error(transparent)]
    BadShard(#[from] crate::batch::shard::ShardParseError),
    /// `--seeds` or `--jobs` is zero.
    #[error("{0} must be at least 1")]
    Zero(&'static str),
    /// A key is swept twice.
    #[error("--param {0} is given twice")]
    DuplicateKey(String),
    /// A grid point's config is invalid (nothing was run).
    #[error("grid point {point} ({params}): {error}")]
    BadPoint {
        /// Its index.
        point: usize,
        /// Its values.
        params: String,
        /// What the config check said.
        error: crate::launcher::LaunchError,
    },
    /// The output directory holds another sweep, or something else.
    #[error("--out {0}: {1}")]
    OutDir(String, String),
    /// File system.
    #[error("{0}: {1}")]
    Io(String, String),
    /// A run could not be started or its launcher failed to run it at all.
    #[error("run {0}: {1}")]
    Run(String, String),
    /// Interrupted (Ctrl-C): the finished runs stay, a new start resumes.
    #[error("interrupted after {0} of {1} runs; run the same command again to resume")]
    Interrupted(usize, usize),
    /// `merge` was given shards of different sweeps, or not all of them.
    #[error("merge: {0}")]
    Merge(String),
    /// A trend's series do not fit its x values or hold no such figure.
    #[error("sweep-trend: {0}")]
    Trend(String),
}

pub(crate) fn io(path: &Path) -> impl Fn(std::io::Error) -> SweepError + '_ {
    move |e| SweepError::Io(path.display().to_string(), e.to_string())
}

/// The figures of one run, by name, from its `report.json`: tracking per joint (RMS, maximum
/// and final error, E_c), constraint violations per joint, the MPC's solve statistics and
/// paths, deadline misses per loop, and whether the run completed and its faults passed.
/// Names are flat (`rms_error[0]`, `mpc.solve_us.mean`, `deadline_misses.fast`).
pub fn figures(report: &Report) -> BTreeMap<String, f64> {
    let mut f = BTreeMap::new();
    let mut per_joint = |name: &str, v: &[f64]| {
        for (j, x) in v.iter().enumerate() {
            f.insert(format!("{name}[{j}]"), *x);
        }
    };
    if let Some(t) = &report.tracking {
        per_joint("rms_error", &t.rms_error);
        per_joint("max_abs_error", &t.max_abs_error);
        per_joint("final_error", &t.final_error);
        per_joint("control_effort", &t.control_effort);
        per_joint("control_effort_eq", &t.control_effort_eq);
    }
    if let Some(c) = &report.constraints {
        let float = |v: &[u64]| v.iter().map(|x| *x as f64).collect::<Vec<_>>();
        per_joint("violations.q", &float(&c.q));
        per_joint("violations.qd", &float(&c.qd));
        per_joint("violations.v", &float(&c.v));
    }
    if let Some(m) = &report.mpc {
        for (name, x) in [
            ("mpc.solve_us.mean", m.solve_us.mean),
            ("mpc.solve_us.p99", m.solve_us.p99),
            ("mpc.solve_us.max", m.solve_us.max),
            ("mpc.fallback_plans", m.fallback_plans as f64),
            ("mpc.interior_point_solves", m.interior_point_solves as f64),
            ("mpc.solves", m.solves as f64),
        ] {
            f.insert(name.to_string(), x);
        }
    }
    for (role, l) in &report.loops {
        f.insert(format!("deadline_misses.{role}"), l.deadline_misses as f64);
    }
    if !report.faults.is_empty() {
        let passed = report
            .faults
            .iter()
            .filter(|x| x.outcome == Outcome::Pass)
            .count();
        f.insert("faults".into(), report.faults.len() as f64);
        f.insert("faults_passed".into(), passed as f64);
    }
    f.insert("complete".into(), f64::from(u8::from(report.complete)));
    f
}

/// Whether a figure depends on the machine's speed (wall-clock times, deadline misses): it
/// differs between two executions of one lockstep run; every other figure is reproduced bit
/// for bit.
pub fn is_timing(name: &str) -> bool {
    name.starts_with("mpc.solve_us") || name.starts_with("deadline_misses")
}

/// Statistics of one figure over a grid point's runs.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Stats {
    /// Mean.
    pub mean: f64,
    /// Sample standard deviation (0 for one run).
    pub std: f64,
    /// Smallest.
    pub min: f64,
    /// Largest.
    pub max: f64,
    /// 95th percentile (nearest rank).
    pub p95: f64,
    /// Runs it is over.
    pub n: usize,
}

impl Stats {
    /// Of `xs` (not empty).
    pub fn of(xs: &[f64]) -> Option<Stats> {
        if xs.is_empty() {
            return None;
        }
        let n = xs.len();
        let mean = xs.iter().sum::<f64>() / n as f64;
        let var = if n > 1 {
            xs.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1) as f64
        } else {
            0.0
        };
        let mut s = xs.to_vec();
        s.sort_by(f64::total_cmp);
        let rank = ((0.95 * n as f64).ceil() as usize).clamp(1, n);
        Some(Stats {
            mean,
            std: var.sqrt(),
            min: s[0],
            max: s[n - 1],
            p95: s[rank - 1],
            n,
        })
    }
}

/// One finished run in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunFigures {
    /// Position in the whole sweep.
    pub index: usize,
    /// Its grid point.
    pub point: usize,
    /// The point's values.
    pub params: BTreeMap<String, String>,
    /// `scenario.seed`.
    pub seed: u64,
    /// Its run directory, relative to the sweep directory that ran it.
    pub dir: String,
    /// Its figures.
    pub figures: BTreeMap<String, f64>,
}

/// One grid point in `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PointStats {
    /// Its index.
    pub point: usize,
    /// Its values.
    pub params: BTreeMap<String, String>,
    /// Runs of it.
    pub runs: usize,
    /// Per figure.
    pub figures: BTreeMap<String, Stats>,
}

/// `sweep.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepSummary {
    /// Format version.
    pub schema: u32,
    /// What was run.
    pub plan: SweepPlan,
    /// Every run, by index.
    pub runs: Vec<RunFigures>,
    /// Every grid point with a run.
    pub points: Vec<PointStats>,
}

impl SweepSummary {
    /// Every figure name of any run, sorted.
    pub fn figure_names(&self) -> Vec<&str> {
        let mut names: Vec<&str> = self
            .runs
            .iter()
            .flat_map(|r| r.figures.keys().map(String::as_str))
            .collect();
        names.sort_unstable();
        names.dedup();
        names
    }
}

/// Statistics per grid point of `runs`.
pub fn points(runs: &[RunFigures]) -> Vec<PointStats> {
    let mut by_point: BTreeMap<usize, Vec<&RunFigures>> = BTreeMap::new();
    for r in runs {
        by_point.entry(r.point).or_default().push(r);
    }
    by_point
        .into_iter()
        .map(|(point, rs)| {
            let mut values: BTreeMap<&str, Vec<f64>> = BTreeMap::new();
            for r in &rs {
                for (k, v) in &r.figures {
                    values.entry(k).or_default().push(*v);
                }
            }
            PointStats {
                point,
                params: rs[0].params.clone(),
                runs: rs.len(),
                figures: values
                    .into_iter()
                    .filter_map(|(k, xs)| Stats::of(&xs).map(|s| (k.to_string(), s)))
                    .collect(),
            }
        })
        .collect()
}

fn summary(plan: &SweepPlan, mut runs: Vec<RunFigures>) -> SweepSummary {
    runs.sort_by_key(|r| r.index);
    let points = points(&runs);
    SweepSummary {
        schema: 1,
        plan: plan.clone(),
        runs,
        points,
    }
}

const PLAN_FILE: &str = "sweep-plan.json";

/// Prepare `out`: a new directory, one that holds this very plan (resume), or, with
/// `force`, one cleared of anything else. Returns whether it resumes.
fn prepare(req: &SweepRequest) -> Result<bool, SweepError> {
    let out = &req.out;
    let plan_path = out.join(PLAN_FILE);
    let used = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
    if used {
        let same = std::fs::read_to_string(&plan_path)
            .ok()
            .and_then(|t| serde_json::from_str::<SweepPlan>(&t).ok())
            .is_some_and(|p| p == req.plan);
        if same {
            return Ok(true);
        }
        if !req.force {
            return Err(SweepError::OutDir(
                out.display().to_string(),
                "holds another sweep or other files: refused (--force clears it)".into(),
            ));
        }
        std::fs::remove_dir_all(out).map_err(io(out))?;
    }
    std::fs::create_dir_all(out.join("runs")).map_err(io(out))?;
    std::fs::create_dir_all(out.join("logs")).map_err(io(out))?;
    let text = serde_json::to_string_pretty(&req.plan).unwrap_or_default();
    std::fs::write(&plan_path, text + "\n").map_err(io(&plan_path))?;
    Ok(false)
}

/// Check every grid point's config before anything runs.
fn validate(req: &SweepRequest) -> Result<(), SweepError> {
    for (point, params) in grid(&req.plan.params).into_iter().enumerate() {
        let run = PlannedRun {
            index: 0,
            point,
            params: params.clone(),
            seed: 1,
        };
        let r = crate::launcher::RunRequest {
            config: req.plan.config.clone(),
            clock: Some(cadence::config::ClockMode::Lockstep),
            duration_s: req.plan.duration_s,
            out: req.out.join("runs").join("validate"),
            bin_dir: req.bin_dir.clone(),
            overrides: run.overrides(),
            faults: Vec::new(),
            force: false,
            split: Default::default(),
        };
        if let Err(error) = crate::launcher::resolve(&r) {
            return Err(SweepError::BadPoint {
                point,
                params: run.overrides()[..params.len()].join(", "),
                error,
            });
        }
    }
    Ok(())
}

/// A finished run's figures, if its report is there and no signal cut the run short (an
/// interrupted run's partial report says so among its problems; it runs again).
fn finished(out: &Path, run: &PlannedRun) -> Option<RunFigures> {
    let dir = format!("runs/{}", run.name());
    let report = crate::reports::read(&out.join(&dir).join("report.json")).ok()?;
    let cut_short = report
        .problems
        .iter()
        .any(|t| t.starts_with("interrupted by"));
    if cut_short {
        return None;
    }
    Some(RunFigures {
        index: run.index,
        point: run.point,
        params: run.params.iter().cloned().collect(),
        seed: run.seed,
        dir,
        figures: figures(&report),
    })
}

fn start(req: &SweepRequest, run: &PlannedRun) -> Result<Child, SweepError> {
    let name = run.name();
    let log_path = req.out.join("logs").join(format!("{name}.txt"));
    let log = std::fs::File::create(&log_path).map_err(io(&log_path))?;
    let err = log.try_clone().map_err(io(&log_path))?;
    let mut cmd = Command::new(req.bin_dir.join("cadence"));
    cmd.arg("run")
        .arg("--config")
        .arg(&req.plan.config)
        .args(["--clock", "lockstep", "--force", "--out"])
        .arg(req.out.join("runs").join(&name));
    if let Some(d) = req.plan.duration_s {
        cmd.arg("--duration").arg(d.to_string());
    }
    for o in run.overrides() {
        cmd.arg("--set").arg(o);
    }
    cmd.stdin(Stdio::null()).stdout(log).stderr(err);
    cmd.spawn()
        .map_err(|e| SweepError::Run(name, format!("cannot start cadence: {e}")))
}

/// Set by the Ctrl-C handler: start no new run, let the running ones end.
static INTERRUPTED: std::sync::atomic::AtomicBool = std::sync::atomic::AtomicBool::new(false);

extern "C" fn on_interrupt(_: libc::c_int) {
    INTERRUPTED.store(true, std::sync::atomic::Ordering::Relaxed);
}

/// Stop every child still running (by PID: SIGTERM, so each launcher stops its processes
/// and removes their shared memory), then wait for them.
fn stop_all(running: &mut Vec<(PlannedRun, Child)>) {
    for (_, c) in running.iter() {
        // SAFETY: kill with a PID of our own child.
        unsafe { libc::kill(c.id() as libc::pid_t, libc::SIGTERM) };
    }
    for (_, c) in running.iter_mut() {
        let _ = c.wait();
    }
    running.clear();
}

/// Run the sweep (what is not done yet) and return its summary, which
/// `sweep_outputs::write` turns into `sweep.json`, `sweep.csv` and `sweep.html`.
pub fn run(req: &SweepRequest) -> Result<SweepSummary, SweepError> {
    if req.plan.seeds == 0 {
        return Err(SweepError::Zero("--seeds"));
    }
    if req.jobs == 0 {
        return Err(SweepError::Zero("--jobs"));
    }
    for (i, p) in req.plan.params.iter().enumerate() {
        if req.plan.params[..i].iter().any(|q| q.key == p.key) {
            return Err(SweepError::DuplicateKey(p.key.clone()));
        }
    }
    validate(req)?;
    let resumed = prepare(req)?;
    let runs = planned_runs(&req.plan);
    let total = runs.len();
    let mut done: Vec<RunFigures> = Vec::new();
    let mut todo: Vec<PlannedRun> = Vec::new();
    for r in runs {
        match finished(&req.out, &r) {
            Some(f) => done.push(f),
            None => todo.push(r),
        }
    }
    if resumed && !done.is_empty() {
        crate::note!(
            "cadence: resuming {}: {} of {total} runs done",
            req.out.display(),
            done.len()
        );
    }
    // SAFETY: installs a handler that only stores to an atomic.
    unsafe {
        libc::signal(
            libc::SIGINT,
            on_interrupt as *const () as libc::sighandler_t,
        )
    };
    let tty = std::io::stderr().is_terminal();
    let mut running: Vec<(PlannedRun, Child)> = Vec::new();
    let mut queue = todo.into_iter();
    crate::batch::progress::bar(done.len(), total, "", tty);
    loop {
        while running.len() < req.jobs && !INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
            let Some(r) = queue.next() else { break };
            match start(req, &r) {
                Ok(c) => running.push((r, c)),
                Err(e) => {
                    stop_all(&mut running);
                    return Err(e);
                }
            }
        }
        if running.is_empty() {
            break;
        }
        std::thread::sleep(Duration::from_millis(20));
        let mut i = 0;
        while i < running.len() {
            let exited = match running[i].1.try_wait() {
                Ok(s) => s,
                Err(e) => {
                    let name = running[i].0.name();
                    stop_all(&mut running);
                    return Err(SweepError::Run(name, e.to_string()));
                }
            };
            let Some(status) = exited else {
                i += 1;
                continue;
            };
            let (r, _) = running.swap_remove(i);
            match finished(&req.out, &r) {
                Some(f) => {
                    done.push(f);
                    crate::batch::progress::bar(done.len(), total, &r.name(), tty);
                }
                // A run cut short by the Ctrl-C that reached it too runs again on resumption.
                None if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) => {}
                // Exit 1 with a report is a result (a failed fault); no report at all is not.
                None => {
                    stop_all(&mut running);
                    return Err(SweepError::Run(
                        r.name(),
                        format!(
                            "ended ({status}) without a report; see {}",
                            req.out
                                .join("logs")
                                .join(format!("{}.txt", r.name()))
                                .display()
                        ),
                    ));
                }
            }
        }
    }
    if INTERRUPTED.load(std::sync::atomic::Ordering::Relaxed) {
        return Err(SweepError::Interrupted(done.len(), total));
    }
    Ok(summary(&req.plan, done))
}

/// Combine shard directories into the summary of the whole sweep, for `out` (a new or, with
/// `force`, cleared directory): written by `sweep_outputs::write`, exactly what one unsharded
/// sweep writes (the run directories stay in the shards).
pub fn merge(dirs: &[PathBuf], out: &Path, force: bool) -> Result<SweepSummary, SweepError> {
    let mut plan: Option<SweepPlan> = None;
    let mut runs: Vec<RunFigures> = Vec::new();
    for d in dirs {
        let path = d.join("sweep.json");
        let text = std::fs::read_to_string(&path).map_err(io(&path))?;
        let s: SweepSummary = serde_json::from_str(&text)
            .map_err(|e| SweepError::Merge(format!("{}: {e}", path.display())))?;
        let mut whole = s.plan.clone();
        whole.shard = None;
        match &plan {
            None => plan = Some(whole),
            Some(p) if !p.same_sweep(&whole) => {
                return Err(SweepError::Merge(format!(
                    "{} is a part of another sweep (scenario text, grid, seeds or duration differ)",
                    d.display()
                )))
            }
            Some(_) => {}
        }
        runs.extend(s.runs);
    }
    let Some(plan) = plan else {
        return Err(SweepError::Merge("no directories given".into()));
    };
    let expected = all_runs(&plan).len();
    runs.sort_by_key(|r| r.index);
    runs.dedup_by_key(|r| r.index);
    if runs.len() != expected {
        return Err(SweepError::Merge(format!(
            "the shards hold {} of the sweep's {expected} runs",
            runs.len()
        )));
    }
    crate::batch::shard::prepare_merge_out(out, force).map_err(SweepError::Merge)?;
    Ok(summary(&plan, runs))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn plan(params: &[&str], seeds: u64, shard: Option<&str>) -> SweepPlan {
        SweepPlan {
            config: "config/default.toml".into(),
            config_digest: fnv1a(b"x"),
            params: params.iter().map(|p| p.parse().unwrap()).collect(),
            seeds,
            duration_s: Some(1.0),
            shard: shard.map(|s| s.parse().unwrap()),
        }
    }

    #[test]
    fn a_param_takes_toml_values_separated_by_semicolons() {
        let p: Param = "fast.ism.boundary_layer=[0,0,0];[0.02,0.035,0.085]"
            .parse()
            .unwrap();
        assert_eq!(p.key, "fast.ism.boundary_layer");
        assert_eq!(p.values, ["[0,0,0]", "[0.02,0.035,0.085]"]);
        for bad in ["no-equals", "=1;2", "k=1;;2", "k="] {
            let e = bad.parse::<Param>().unwrap_err().to_string();
            assert!(e.contains(bad), "{e}");
        }
    }

    #[test]
    fn the_grid_is_the_product_with_the_first_parameter_outermost() {
        let p = plan(&["a=1;2", "b=x;y;z"], 2, None);
        let g = grid(&p.params);
        assert_eq!(g.len(), 6);
        assert_eq!(g[0], [("a".into(), "1".into()), ("b".into(), "x".into())]);
        assert_eq!(g[5], [("a".into(), "2".into()), ("b".into(), "z".into())]);
        let runs = all_runs(&p);
        assert_eq!(runs.len(), 12);
        assert_eq!((runs[3].point, runs[3].seed), (1, 2));
        assert_eq!(runs[3].overrides(), ["a=1", "b=y", "scenario.seed=2"]);
    }

    #[test]
    fn shards_partition_the_runs() {
        let whole = all_runs(&plan(&["a=1;2;3"], 5, None));
        let mut seen: Vec<usize> = (1..=3)
            .flat_map(|i| planned_runs(&plan(&["a=1;2;3"], 5, Some(&format!("{i}/3")))))
            .map(|r| r.index)
            .collect();
        seen.sort_unstable();
        assert_eq!(seen, (0..whole.len()).collect::<Vec<_>>());
        for bad in ["0/3", "4/3", "1/0", "a/b", "2"] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
    }

    #[test]
    fn statistics_are_the_usual_ones() {
        let s = Stats::of(&[1.0, 2.0, 3.0, 4.0]).unwrap();
        assert_eq!((s.mean, s.min, s.max, s.n), (2.5, 1.0, 4.0, 4));
        assert!((s.std - (5.0f64 / 3.0).sqrt()).abs() < 1e-15);
        assert_eq!(s.p95, 4.0);
        let xs: Vec<f64> = (1..=20).map(f64::from).collect();
        assert_eq!(Stats::of(&xs).unwrap().p95, 19.0);
        assert_eq!(Stats::of(&[7.0]).unwrap().std, 0.0);
        assert!(Stats::of(&[]).is_none());
    }

    #[test]
    fn figures_come_from_the_report_by_flat_names() {
        // A report as a run writes it, read back with its types.
        let empty = Report::empty("sweep", cadence::config::ClockMode::Lockstep);
        let mut v = serde_json::to_value(&empty).unwrap();
        v["tracking"] = serde_json::json!({"source": "fast loop", "samples": 10,
            "rms_error": [0.1, 0.2], "max_abs_error": [0.3, 0.4], "final_error": [0.0, 0.0],
            "control_effort": [3.0, 4.0], "control_effort_eq": []});
        v["constraints"] = serde_json::json!({"q": [0, 1], "qd": [0, 0], "v": [2, 0]});
        let spread = serde_json::json!({"p50": 0.0, "p90": 0.0, "p99": 0.0, "p999": 0.0,
            "max": 0.0, "mean": 0.0, "count": 0});
        let mut percentiles = spread.clone();
        percentiles["min"] = 0.0.into();
        percentiles["std"] = 0.0.into();
        let mut solve = percentiles.clone();
        (solve["mean"], solve["p99"], solve["max"]) = (1.5.into(), 3.0.into(), 9.0.into());
        v["mpc"] = serde_json::json!({"solve_us": solve, "iterations": {"mean": 0.0, "max": 0},
            "status": {}, "fallback_plans": 0, "solves": 10, "unconstrained_solves": 9,
            "interior_point_solves": 1, "polished_solves": 1, "terminal_level": []});
        let lp = |misses: u64| {
            serde_json::json!({"period_us": 1000, "phase_us": 0,
            "deadline_us": 1000, "core": null, "policy": "SCHED_OTHER", "priority": null,
            "cycles": 10, "deadline_misses": misses, "overruns": 0, "skipped_releases": 0,
            "wakeup_latency_us": spread, "compute_us": spread, "response_us": spread,
            "input_age_us": spread, "rejects": {}, "max_rss_kb": null, "cpu_s": null,
            "busy_percent": null})
        };
        v["loops"] = serde_json::json!({"fast": lp(0), "plant": lp(2)});
        let fault = |outcome: &str| {
            serde_json::json!({"kind": "kill", "target": "slow",
            "at_s": 1.0, "detected": true, "detected_after_ms": null, "fallback": null,
            "recovered": null, "recovered_after_ms": null, "max_error_during": null,
            "max_error_before": null, "violations_during": 0, "outcome": outcome, "why": "",
            "details": null})
        };
        v["faults"] = serde_json::json!([fault("pass"), fault("fail")]);
        v["complete"] = true.into();
        let report: Report = serde_json::from_value(v).unwrap();
        let f = figures(&report);
        assert_eq!(f["rms_error[1]"], 0.2);
        assert_eq!(f["control_effort[0]"], 3.0);
        assert_eq!(f["violations.v[0]"], 2.0);
        assert_eq!(f["mpc.solve_us.mean"], 1.5);
        assert_eq!(f["deadline_misses.plant"], 2.0);
        assert_eq!(
            (f["faults"], f["faults_passed"], f["complete"]),
            (2.0, 1.0, 1.0)
        );
        assert!(is_timing("mpc.solve_us.p99") && !is_timing("rms_error[0]"));
    }

    #[test]
    fn merging_shard_summaries_gives_the_whole_summary() {
        let whole_plan = plan(&["a=1;2"], 3, None);
        let runs: Vec<RunFigures> = all_runs(&whole_plan)
            .into_iter()
            .map(|r| RunFigures {
                index: r.index,
                point: r.point,
                params: r.params.iter().cloned().collect(),
                seed: r.seed,
                dir: format!("runs/{}", r.name()),
                figures: BTreeMap::from([("x".to_string(), r.index as f64 * 0.5)]),
            })
            .collect();
        let whole = summary(&whole_plan, runs.clone());
        let tmp = std::env::temp_dir().join(format!("cadence-sweep-merge-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&tmp);
        let mut dirs = Vec::new();
        for i in 1..=3u64 {
            let p = plan(&["a=1;2"], 3, Some(&format!("{i}/3")));
            let part: Vec<RunFigures> = runs
                .iter()
                .filter(|r| p.shard.is_some_and(|s| s.holds(r.index)))
                .cloned()
                .collect();
            let d = tmp.join(format!("shard{i}"));
            std::fs::create_dir_all(&d).unwrap();
            let s = summary(&p, part);
            std::fs::write(d.join("sweep.json"), serde_json::to_string(&s).unwrap()).unwrap();
            dirs.push(d);
        }
        let merged = merge(&dirs, &tmp.join("merged"), false).unwrap();
        assert_eq!(merged, whole);
        // a missing shard is refused
        let e = merge(&dirs[..2], &tmp.join("m2"), false)
            .unwrap_err()
            .to_string();
        assert!(e.contains("of the sweep's 6 runs"), "{e}");
        let _ = std::fs::remove_dir_all(&tmp);
    }
}
