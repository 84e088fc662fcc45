//! The benchmarks of one operation of the runtime's own: the plant period, the models'
//! dynamics, the MPC solve and the fast loop's step.

use super::meter::summary;
use cadence::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use cadence::metrics::LatencyHistogram;
use cadence::model::JointVec;
use cadence::tasks::PlantTask;
use cadence::time::monotonic_ns;
use cadence::wire::{JointCommand, JointState};
use serde_json::{json, Value};
use std::hint::black_box;

const fn entry(
    name: &'static str,
    about: &'static str,
    run: fn(&BenchContext<'_>) -> Result<Value, BenchError>,
) -> BenchEntry {
    BenchEntry {
        name,
        about,
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run,
    }
}

/// The operations.
pub const BENCHES: &[BenchEntry] = &[
    entry(
        "plant_period",
        "one plant period of the default scenario (10 RK4 sub-steps)",
        |cx| plant_period(cx, cx.samples),
    ),
    entry("mass_matrix", "M(q) of the closed-form PUMA", |cx| {
        model_bench(cx, "default.toml", "mass_matrix")
    }),
    entry("inverse_dynamics", "τ of the closed-form PUMA", |cx| {
        model_bench(cx, "default.toml", "inverse_dynamics")
    }),
    entry(
        "chain_mass_matrix",
        "M(q) of the PUMA as a D-H chain (CRBA)",
        |cx| model_bench(cx, "puma560-chain.toml", "mass_matrix"),
    ),
    entry(
        "chain_inverse_dynamics",
        "τ of the PUMA as a D-H chain (RNEA)",
        |cx| model_bench(cx, "puma560-chain.toml", "inverse_dynamics"),
    ),
    entry(
        "mpc_solve_3joints",
        "one MPC cycle of the default scenario (3 joints)",
        |cx| mpc_solve(cx, "default.toml"),
    ),
    entry(
        "mpc_solve_3joints_constrained",
        "one MPC cycle with the constraints active",
        |cx| mpc_solve(cx, "seed000-fast-quintic.toml"),
    ),
    entry(
        "ism_step",
        "one fast-loop step of the default scenario (ISM, inverse dynamics)",
        ism_step,
    ),
];

/// One MPC cycle of `file`'s scenario (3 joints, persistent solvers), on the states the
/// closed loop visits at the MPC's instants, cycled. Beside the whole distribution: the cycles
/// each path answered (every joint by the unconstrained minimiser, or at least one Clarabel
/// solve: a plan's `iterations` is then > 0), their mean and their allocations.
fn mpc_solve(cx: &BenchContext<'_>, file: &str) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let s = cx.scenario(file)?;
    let states = cx.closed_loop_states(&s)?;
    let ratio = s.slow_ratio() as usize;
    let at: Vec<JointState> = states.iter().step_by(ratio).copied().collect();
    let setup = cadence::tasks::Setup::new(&s, cx.catalog)?;
    let mut slow = cadence::tasks::SlowTask::new(&setup)?;
    let mut plan = Box::<cadence::wire::Plan>::default();
    for st in at.iter().take(50) {
        slow.step(st, &mut plan);
    }
    let mut all = LatencyHistogram::new();
    // [unconstrained, interior point]: cycles, time sum (ns), allocations
    let mut cycles = [0u64; 2];
    let mut time_ns = [0u64; 2];
    let mut allocs = [0u64; 2];
    let before = cx.meter.start();
    for i in 0..samples.min(5000) {
        let st = &at[i as usize % at.len()];
        let a0 = cx.meter.allocations();
        let t0 = monotonic_ns();
        slow.step(black_box(st), &mut plan);
        let t1 = monotonic_ns();
        let a1 = cx.meter.allocations();
        let path = usize::from(black_box(&plan).iterations > 0);
        cycles[path] += 1;
        time_ns[path] += t1 - t0;
        allocs[path] += a1 - a0;
        all.record(t1 - t0);
    }
    let total = cx.meter.stop() - before;
    let mut v = summary(&all, total);
    let mean_us = |k: usize| time_ns[k] as f64 / cycles[k].max(1) as f64 / 1e3;
    v["cycles_unconstrained"] = json!(cycles[0]);
    v["cycles_interior_point"] = json!(cycles[1]);
    v["mean_unconstrained"] = json!(mean_us(0));
    v["mean_interior_point"] = json!(mean_us(1));
    v["allocations_unconstrained"] = json!(allocs[0]);
    v["allocations_interior_point"] = json!(allocs[1]);
    crate::note!(
        "  {file}: {} cycles unconstrained (mean {:.2} µs, {} allocations), {} with Clarabel (mean {:.1} µs, {} allocations)",
        cycles[0], mean_us(0), allocs[0], cycles[1], mean_us(1), allocs[1]
    );
    Ok(v)
}

/// One fast-loop step of the default scenario: plan sampling, ISM on 3 joints, inverse dynamics
/// with the nominal model.
fn ism_step(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    cx.fast_step("default.toml")
}

/// States to evaluate models at: fixed, varied, so no call is answered from a cache.
fn states() -> Vec<(JointVec, JointVec, JointVec)> {
    let mut rng = cadence::rng::SplitMix64::new(42, 0);
    (0..64)
        .map(|_| {
            let mut q = [0.0; cadence::wire::MAX_DOF];
            let mut qd = q;
            let mut qdd = q;
            for i in 0..3 {
                q[i] = 3.0 * rng.symmetric();
                qd[i] = 2.0 * rng.symmetric();
                qdd[i] = 5.0 * rng.symmetric();
            }
            (q, qd, qdd)
        })
        .collect()
}

/// One plant period of the default scenario: RK4 with its sub-steps (10), perturbed PUMA,
/// friction and the seed-000 disturbance.
pub(super) fn plant_period(cx: &BenchContext<'_>, samples: u64) -> Result<Value, BenchError> {
    let s = cx.scenario("default.toml")?;
    let setup = cadence::tasks::Setup::new(&s, cx.catalog)?;
    let mut plant = PlantTask::new(&setup)?;
    let mut cmd = JointCommand {
        inputs: 3,
        ..Default::default()
    };
    cmd.tau[1] = -37.0;
    let mut failure = None;
    let v = cx.time(samples, 1, |_| {
        cmd.header.tick = plant.tick();
        plant.accept(black_box(&cmd));
        if let Err(e) = plant.advance(1) {
            failure = Some(e.to_string());
        }
    });
    match failure {
        Some(e) => Err(e.into()),
        None => Ok(v),
    }
}

fn model_bench(cx: &BenchContext<'_>, file: &str, what: &str) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let s = cx.scenario(file)?;
    let model = cadence::tasks::models::plant(
        &cadence::tasks::Setup::new(&s, &cadence::experiments::catalog())
            .map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
    let st = states();
    let mut m = [[0.0; cadence::wire::MAX_DOF]; cadence::wire::MAX_DOF];
    let mut tau = [0.0; cadence::wire::MAX_DOF];
    Ok(match what {
        "mass_matrix" => cx.time(samples, 100, |i| {
            let (q, _, _) = &st[(i % 64) as usize];
            model.mass_matrix(black_box(q), &mut m);
            black_box(&m);
        }),
        _ => cx.time(samples, 100, |i| {
            let (q, qd, qdd) = &st[(i % 64) as usize];
            model.inverse_dynamics(black_box(q), black_box(qd), black_box(qdd), &mut tau);
            black_box(&tau);
        }),
    })
}
