//! Seed 002's benchmarks: the backstepping law's step and the elastic arm's plant period.

use crate::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use crate::tasks::{PlantTask, Setup};
use crate::wire::JointCommand;
use serde_json::Value;

/// Its benchmarks.
pub const BENCHES: &[BenchEntry] = &[
    BenchEntry {
        name: "backstepping_step",
        about: "one fast-loop step: the flat output to its 8th derivative in Taylor jets, the errors, v, the torques",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: backstepping_step,
    },
    BenchEntry {
        name: "elastic_plant_period",
        about: "one plant period of the elastic-joint arm (10 RK4 substeps, 4 coordinates)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: elastic_plant_period,
    },
];

fn backstepping_step(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    cx.fast_step("elastic-joint.toml")
}

fn elastic_plant_period(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let s = cx.scenario("elastic-joint.toml")?;
    let mut plant = PlantTask::new(&Setup::new(&s, cx.catalog)?)?;
    let mut cmd = JointCommand {
        inputs: 2,
        ..Default::default()
    };
    cmd.tau[1] = 50.0;
    cx.plant_periods(&mut plant, &mut cmd, cx.samples)
}
