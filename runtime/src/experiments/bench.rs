//! Benchmarks: each an entry of one table (the runtime's own in the bench binary, an
//! experiment's in its folder), a function that measures with the bench binary's [`Meter`]
//! (its clock, its histogram and its allocation counter) and returns its figures as JSON.
//! Speed goals live there, never in pass/fail tests.

use crate::config::{ConfigError, Scenario};
use crate::tasks::{Catalog, FastTask, PlantTask, Setup, SlowTask};
use crate::wire::{JointCommand, JointState, Telemetry};
use serde_json::Value;
use std::hint::black_box;
use std::path::Path;

/// What a benchmark is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum BenchKind {
    /// A latency distribution of one operation (mean, percentiles, samples, allocations),
    /// printed on one line.
    Latency,
    /// A study: several runs or settings, its own JSON.
    Study,
}

/// One benchmark.
pub struct BenchEntry {
    /// Its name (`scripts/bench --only NAME`, its key in bench.json).
    pub name: &'static str,
    /// What it measures, in one line.
    pub about: &'static str,
    /// A latency or a study.
    pub kind: BenchKind,
    /// Where it runs, as bench.json states beside its figures.
    pub placement: &'static str,
    /// Measure.
    pub run: fn(&BenchContext<'_>) -> Result<Value, BenchError>,
}

/// Where a benchmark of one process runs.
pub const THIS_PROCESS: &str = "this process on core 0, SCHED_OTHER";

/// Why a benchmark measured nothing worth reporting.
#[derive(Debug, thiserror::Error)]
pub enum BenchError {
    /// Its scenario did not load or its tasks did not build.
    #[error(transparent)]
    Config(#[from] ConfigError),
    /// What it measured failed (a solve that did not converge, a state not finite, ...).
    #[error("{0}")]
    Failed(String),
}

impl From<String> for BenchError {
    fn from(why: String) -> BenchError {
        BenchError::Failed(why)
    }
}

/// The bench binary's clock, histogram and allocation counter.
pub trait Meter {
    /// Time `f(i)` for `samples` samples of `batch` calls each (a sample is the mean of its
    /// batch: one call may be too short for the clock), after a warm-up of ten batches; the
    /// allocations of every timed call counted. The summary: mean, p50, p99, p999, max (µs),
    /// samples, allocations.
    fn batched(&self, samples: u64, batch: u64, f: &mut dyn FnMut(u64)) -> Value;
    /// Allocations so far (the counter's value), for a benchmark that counts its own parts.
    fn allocations(&self) -> u64;
    /// A measured part starts (the first allocation's backtrace armed when asked for): the
    /// count now.
    fn start(&self) -> u64;
    /// It ended: the count now.
    fn stop(&self) -> u64;
}

/// What a benchmark is run with.
pub struct BenchContext<'a> {
    /// The directory of the scenario files.
    pub config_dir: &'a Path,
    /// Samples asked for.
    pub samples: u64,
    /// The clock and the counter.
    pub meter: &'a dyn Meter,
    /// The catalog the scenarios' names resolve in.
    pub catalog: &'a Catalog,
}

impl BenchContext<'_> {
    /// Scenario `file` of the config directory.
    pub fn scenario(&self, file: &str) -> Result<Scenario, BenchError> {
        Ok(Scenario::load(&self.config_dir.join(file))?)
    }

    /// [`Meter::batched`] over `f`.
    pub fn time(&self, samples: u64, batch: u64, mut f: impl FnMut(u64)) -> Value {
        self.meter.batched(samples, batch, &mut f)
    }

    /// [`BenchContext::time`] over a step that can fail: any failure, counted and named by
    /// `what`, is an error (a benchmark of a failing computation times nothing worth
    /// reporting).
    pub fn time_checked(
        &self,
        samples: u64,
        batch: u64,
        what: &str,
        mut ok: impl FnMut(u64) -> bool,
    ) -> Result<Value, BenchError> {
        let mut failed = 0u64;
        let v = self.time(samples, batch, |i| {
            if !ok(i) {
                failed += 1;
            }
        });
        match failed {
            0 => Ok(v),
            n => Err(BenchError::Failed(format!("{n} {what}"))),
        }
    }

    /// `samples` plant periods under a held command, timed; the plant's first error ends it.
    pub fn plant_periods(
        &self,
        plant: &mut PlantTask,
        cmd: &mut JointCommand,
        samples: u64,
    ) -> Result<Value, BenchError> {
        let mut failure = None;
        let v = self.time(samples, 1, |_| {
            cmd.header.tick = plant.tick();
            plant.accept(black_box(cmd));
            if let Err(e) = plant.advance(1) {
                failure = Some(e.to_string());
            }
        });
        match failure {
            Some(e) => Err(BenchError::Failed(e)),
            None => Ok(v),
        }
    }

    /// The states of a scenario's closed loop (the lockstep rule, in-process), every tick.
    pub fn closed_loop_states(&self, s: &Scenario) -> Result<Vec<JointState>, BenchError> {
        let mut states = Vec::new();
        crate::sim::simulate_observed(s, self.catalog, |st| states.push(*st))
            .map_err(|e| BenchError::Failed(e.to_string()))?;
        Ok(states)
    }

    /// One fast-loop step of `file`'s scenario on the states its closed loop visits, within
    /// the first plan's horizon (so the law, not its fallback, is timed).
    pub fn fast_step(&self, file: &str) -> Result<Value, BenchError> {
        let s = self.scenario(file)?;
        let states = self.closed_loop_states(&s)?;
        let setup = Setup::new(&s, self.catalog)?;
        let mut slow = SlowTask::new(&setup)?;
        let mut fast = FastTask::new(&setup)?;
        let plan = slow.plan(&states[0]);
        fast.accept_plan(&plan);
        let window = (plan.horizon_ns() / (s.plant.timing.period_ns())) as usize;
        let mut command = JointCommand::default();
        let mut telemetry = Telemetry::default();
        Ok(self.time(self.samples, 100, |i| {
            let st = &states[i as usize % window];
            let events = fast.step(black_box(st), &mut command, &mut telemetry);
            black_box((&events, &command, &telemetry));
        }))
    }
}
