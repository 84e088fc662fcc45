//! `cadence-bench`: the benchmarks behind `scripts/bench`. Each writes its percentiles, sample
//! count and allocations (counted by this binary's global allocator during the measured part)
//! into `DIR/bench.json`. Speed goals live here, never in pass/fail tests.

use cadence::channels::{clean_run, Endpoint, ReaderDepth};
use cadence::metrics::LatencyHistogram;
use cadence::model::JointVec;
use cadence::tasks::PlantTask;
use cadence::time::monotonic_ns;
use cadence::wire::{Dims, JointCommand, JointState, Role};
use cadence_processes::ipc_bench::{self, Answer, Transfer};
use clap::Parser;
use serde_json::{json, Map, Value};
use std::alloc::{GlobalAlloc, Layout, System};
use std::hint::black_box;
use std::path::PathBuf;
use std::process::ExitCode;
use std::sync::atomic::{AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

#[derive(Parser)]
#[command(
    name = "cadence-bench",
    about = "Cadence benchmarks; writes DIR/bench.json"
)]
struct Cli {
    /// Output directory.
    #[arg(long, default_value = "bench")]
    out: PathBuf,
    /// Run only this benchmark.
    #[arg(long)]
    only: Option<String>,
    /// Samples per benchmark.
    #[arg(long, default_value_t = 20_000)]
    samples: u64,
    /// Directory of the scenario files (the model benchmarks use `default.toml` and
    /// `puma560-chain.toml` from it).
    #[arg(long, default_value = "config")]
    config_dir: PathBuf,
    /// Internal: run as the echo peer of `ipc_one_way` for this run id.
    #[arg(long, hide = true)]
    echo: Option<String>,
    /// Internal: the echo peer copies messages in and out instead of working in place.
    #[arg(long, hide = true)]
    echo_copy: bool,
    /// Internal: the echo peer answers with plans.
    #[arg(long, hide = true)]
    echo_plan: bool,
}

/// Names of every benchmark, in run order.
const BENCHES: [&str; 24] = [
    "ipc_one_way",
    "ipc_one_way_copy",
    "ipc_plan_one_way",
    "ipc_plan_one_way_copy",
    "plant_period",
    "plant_cycle",
    "plant_cycle_copy",
    "mass_matrix",
    "inverse_dynamics",
    "chain_mass_matrix",
    "chain_inverse_dynamics",
    "mpc_solve_3joints",
    "ism_step",
    "backstepping_step",
    "elastic_plant_period",
    "pm_inverse",
    "pm_forward_all_roots",
    "pm_forward_newton",
    "pm_stiffness",
    "pm_plant_period",
    "space_robot_forward_dynamics",
    "space_robot_plant_period",
    "tvlqr_step",
    "mpc_settings",
];

/// The states of the default scenario's closed loop (lockstep rule, in-process), every tick.
fn closed_loop_states(s: &cadence::config::Scenario) -> Result<Vec<JointState>, String> {
    let mut states = Vec::new();
    cadence::sim::simulate_observed(s, |st| states.push(*st)).map_err(|e| e.to_string())?;
    Ok(states)
}

/// One MPC cycle of the default scenario (3 joints, persistent solvers), on the states the
/// closed loop visits at the MPC's instants, cycled.
fn mpc_solve(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let s = load(dir, "default.toml")?;
    let states = closed_loop_states(&s)?;
    let ratio = s.slow_ratio() as usize;
    let at: Vec<JointState> = states.iter().step_by(ratio).copied().collect();
    let mut slow = cadence::tasks::SlowTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let mut plan = Box::<cadence::wire::Plan>::default();
    Ok(time_batched(samples.min(5000), 1, |i| {
        slow.step(black_box(&at[i as usize % at.len()]), &mut plan);
        black_box(&plan);
    }))
}

/// One fast-loop step of the default scenario: plan sampling, ISM on 3 joints, inverse dynamics
/// with the nominal model.
fn ism_step(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    fast_step(dir, "default.toml", samples)
}

/// One fast-loop step of `file`'s scenario on the states its closed loop visits (seed 002's
/// `backstepping_step`: the flat output to its 8th derivative in Taylor jets, the errors, v,
/// the torques through the chain form).
fn fast_step(dir: &std::path::Path, file: &str, samples: u64) -> Result<Value, String> {
    let s = load(dir, file)?;
    let states = closed_loop_states(&s)?;
    let mut slow = cadence::tasks::SlowTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let mut fast = cadence::tasks::FastTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let plan = slow.plan(&states[0]);
    fast.accept_plan(&plan);
    // States inside the first plan's horizon, so the law (not the fallback) is timed.
    let window = (plan.horizon_ns() / (s.plant.timing.period_ns())) as usize;
    let mut command = cadence::wire::JointCommand::default();
    let mut telemetry = cadence::wire::Telemetry::default();
    Ok(time_batched(samples, 100, |i| {
        let st = &states[i as usize % window];
        let events = fast.step(black_box(st), &mut command, &mut telemetry);
        black_box((&events, &command, &telemetry));
    }))
}

/// `samples` plant periods under a held command, timed; the plant's first error ends it.
fn plant_periods(
    plant: &mut PlantTask,
    cmd: &mut JointCommand,
    samples: u64,
) -> Result<Value, String> {
    let mut failure = None;
    let v = time_batched(samples, 1, |_| {
        cmd.header.tick = plant.tick();
        plant.accept(black_box(cmd));
        if let Err(e) = plant.advance(1) {
            failure = Some(e.to_string());
        }
    });
    match failure {
        Some(e) => Err(e),
        None => Ok(v),
    }
}

/// `time_batched` over a step that can fail: the count of failures, named by `what`, is an
/// error (a benchmark of a failing computation times nothing worth reporting).
fn time_checked(
    samples: u64,
    batch: u64,
    what: &str,
    mut ok: impl FnMut(u64) -> bool,
) -> Result<Value, String> {
    let mut failed = 0u64;
    let v = time_batched(samples, batch, |i| {
        if !ok(i) {
            failed += 1;
        }
    });
    if failed > 0 {
        return Err(format!("{failed} {what}"));
    }
    Ok(v)
}

/// One plant period of seed 002's elastic-joint arm (10 RK4 substeps, 4 coordinates).
fn elastic_plant_period(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let s = load(dir, "elastic-joint.toml")?;
    let mut plant = PlantTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let mut cmd = JointCommand {
        inputs: 2,
        ..Default::default()
    };
    cmd.tau[1] = 50.0;
    plant_periods(&mut plant, &mut cmd, samples)
}

/// Poses along seed 004's scenario move (E = 0.6 m, e = 0.4 m), and their leg lengths.
fn pm_poses() -> (
    cadence::model::parallel::Geometry,
    Vec<cadence::model::parallel::Pose>,
    Vec<[f64; 3]>,
) {
    use cadence::model::parallel::{Geometry, Pose};
    let g = Geometry {
        base: 0.6,
        platform: 0.4,
    };
    let poses: Vec<Pose> = (0..64)
        .map(|k| {
            let s = k as f64 / 63.0;
            Pose {
                alpha: 0.05 + 0.2 * s,
                lambda: -0.25 + 0.05 * s,
                zo: 1.15 + 0.15 * s,
            }
        })
        .collect();
    // every pose of the move has legs (|λ| < 90°): the inverse model refuses none
    let legs = poses.iter().filter_map(|p| g.inverse(p).ok()).collect();
    (g, poses, legs)
}

/// seed 004: the leg lengths of a pose (eq. 10–11).
fn pm_inverse(samples: u64) -> Result<Value, String> {
    let (g, poses, _) = pm_poses();
    Ok(time_batched(samples, 100, |i| {
        black_box(g.inverse(black_box(&poses[i as usize % poses.len()])).ok());
    }))
}

/// seed 004: every pose of the leg lengths by the t2 polynomial (|Q| at 32 points, DFT,
/// companion eigenvalues, Newton on the eliminant, t1, Z_o, the residual of each).
fn pm_forward_all_roots(samples: u64) -> Result<Value, String> {
    let (g, _, legs) = pm_poses();
    time_checked(
        samples.min(20_000),
        1,
        "forward solves found no pose",
        |i| {
            cadence::model::parallel::forward_all(&g, black_box(legs[i as usize % legs.len()]))
                .is_ok()
        },
    )
}

/// seed 004: Newton's method on the inverse model from the previous pose along the move.
fn pm_forward_newton(samples: u64) -> Result<Value, String> {
    let (g, poses, legs) = pm_poses();
    time_checked(samples, 10, "Newton solves did not converge", |i| {
        let k = i as usize % legs.len();
        let guess = &poses[(k + legs.len() - 1) % legs.len()];
        cadence::model::parallel::forward_newton(&g, black_box(legs[k]), guess).is_ok()
    })
}

/// seed 004: J, W, C^r, the compliance and the stiffness at a pose (the paper's material).
fn pm_stiffness(samples: u64) -> Result<Value, String> {
    let (g, poses, _) = pm_poses();
    let m = cadence::model::parallel::Material::default();
    Ok(time_batched(samples, 10, |i| {
        black_box(
            cadence::model::parallel::stiffness(
                &g,
                black_box(&poses[i as usize % poses.len()]),
                &m,
            )
            .ok(),
        );
    }))
}

/// One plant period of seed 004's scenario (4 RK4 substeps in leg coordinates, each
/// derivative a forward Newton solve and M, C from dual numbers), holding the nominal
/// gravity force: the perturbed platform drifts, so 400 periods (0.4 s) at most, near home.
fn pm_plant_period(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let s = load(dir, "pm-mpc-ism.toml")?;
    let mut plant = PlantTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let g = cadence::tasks::models::nominal(&s).map_err(|e| e.to_string())?;
    let mut hold = cadence::model::linalg::ZERO_VEC;
    let mut q = cadence::model::linalg::ZERO_VEC;
    q[..3].copy_from_slice(&s.robot.q0);
    g.gravity(&q, &mut hold);
    let mut cmd = JointCommand {
        inputs: 3,
        ..Default::default()
    };
    cmd.tau[..3].copy_from_slice(&hold[..3]);
    plant_periods(&mut plant, &mut cmd, samples.min(400))
}

/// seed 001: one evaluation of the flexible space robot's forward dynamics (15 coordinates:
/// M from the kinetic energy, C q̇ by dual numbers, a Cholesky solve), at varied states.
fn space_robot_forward_dynamics(samples: u64) -> Result<Value, String> {
    use cadence::model::space_robot::{SpaceRobot, SpaceRobotParams, DOF};
    use cadence::model::Manipulator;
    let robot = SpaceRobot::new(SpaceRobotParams::default());
    let mut rng = cadence::rng::SplitMix64::new(3, 0);
    let states: Vec<(JointVec, JointVec)> = (0..32)
        .map(|_| {
            let mut q = [0.0; cadence::wire::MAX_DOF];
            let mut qd = q;
            for i in 0..DOF {
                let scale = if i < 5 { 1.0 } else { 0.02 };
                q[i] = scale * rng.symmetric();
                qd[i] = 0.3 * scale * rng.symmetric();
            }
            (q, qd)
        })
        .collect();
    let u = [0.0; cadence::wire::MAX_DOF];
    let mut qdd = [0.0; cadence::wire::MAX_DOF];
    time_checked(
        samples.min(5000),
        1,
        "evaluations met a mass matrix that is not positive definite",
        |i| {
            let (q, qd) = &states[i as usize % states.len()];
            robot
                .forward_dynamics(black_box(q), qd, &u, &mut qdd)
                .is_ok()
        },
    )
}

/// seed 001: one 1 ms period of the flexible space robot (RK4: four forward dynamics, each
/// with B_f(q) for the arms' forces), inputs on every actuator, from a deflected state.
fn space_robot_plant_period(samples: u64) -> Result<Value, String> {
    use cadence::control::flight::period;
    use cadence::model::space_robot::{SpaceRobot, SpaceRobotParams};
    use cadence::model::Manipulator;
    let robot = SpaceRobot::new(SpaceRobotParams::default());
    let start = {
        let mut q = [0.0; cadence::wire::MAX_DOF];
        q[2] = 0.1;
        q[4] = 0.785;
        q[5] = 0.05;
        q[10] = -0.03;
        q
    };
    let mut u = [0.0; cadence::wire::MAX_DOF];
    for (i, v) in u.iter_mut().enumerate().take(robot.inputs()) {
        *v = 20.0 * ((i as f64) * 0.9).sin();
    }
    let (mut q, mut qd) = (start, [0.0; cadence::wire::MAX_DOF]);
    time_checked(
        samples.min(5000),
        1,
        "periods left the state not finite",
        |i| {
            if i % 500 == 0 {
                (q, qd) = (start, [0.0; cadence::wire::MAX_DOF]);
            }
            period(&robot, &mut q, &mut qd, black_box(&u), 1e-3);
            q.iter().all(|v| v.is_finite())
        },
    )
}

/// seed 001: one step of the perturbation controller (u = Q0 + u_o − G x with the 15 × 30
/// gain), at varied states; the schedule's samples are synthetic (the step's cost does not
/// depend on their values).
fn tvlqr_step(samples: u64) -> Result<Value, String> {
    use cadence::control::tvlqr::{Gain, Schedule, ScheduleSample};
    let mut rng = cadence::rng::SplitMix64::new(5, 0);
    let samples_vec: Vec<ScheduleSample> = (0..64)
        .map(|k| ScheduleSample {
            t_s: k as f64 * 1e-3,
            q: std::array::from_fn(|_| rng.symmetric()),
            qd: std::array::from_fn(|_| rng.symmetric()),
            qdd: std::array::from_fn(|_| rng.symmetric()),
            force: std::array::from_fn(|_| 100.0 * rng.symmetric()),
            open_loop: std::array::from_fn(|_| 10.0 * rng.symmetric()),
            gain: Gain::from_fn(|_, _| 100.0 * rng.symmetric()),
        })
        .collect();
    let schedule = Schedule {
        period_s: 1e-3,
        inputs: 15,
        samples: samples_vec,
    };
    let states: Vec<(JointVec, JointVec)> = (0..32)
        .map(|_| {
            (
                std::array::from_fn(|_| rng.symmetric()),
                std::array::from_fn(|_| rng.symmetric()),
            )
        })
        .collect();
    let mut u = [0.0; cadence::wire::MAX_DOF];
    time_checked(samples, 1, "steps found no schedule sample", |i| {
        let (q, qd) = &states[i as usize % states.len()];
        match schedule.sample_at((i % 64) as f64 * 1e-3) {
            Some(s) => {
                schedule.input(s, black_box(q), qd, &mut u);
                true
            }
            None => false,
        }
    })
}

/// Clarabel settings against speed and accuracy of the first move u₀ (what the fast loop
/// applies), on the default scenario's MPC instants. The reference u₀ is a tight solve
/// (tolerance 1e-10, equilibration and iterative refinement on).
fn mpc_settings(dir: &std::path::Path) -> Result<Value, String> {
    use cadence::config::SolverSection as MpcSolverSettings;
    let s = load(dir, "default.toml")?;
    let states = closed_loop_states(&s)?;
    let ratio = s.slow_ratio() as usize;
    let at: Vec<JointState> = states.iter().step_by(ratio).copied().collect();
    let with = |st: MpcSolverSettings| -> Result<cadence::tasks::SlowTask, String> {
        let mut sc = s.clone();
        sc.scenario.clock = cadence::config::ClockMode::Lockstep;
        if let Some(m) = sc.slow.mpc.as_mut() {
            m.solver = st;
        }
        cadence::tasks::SlowTask::from_scenario(&sc).map_err(|e| e.to_string())
    };
    let tight = MpcSolverSettings {
        tolerance: 1e-10,
        max_iter: 200,
        time_limit_ms: f64::INFINITY,
        equilibrate: true,
        iterative_refinement: true,
    };
    let mut reference = with(tight)?;
    let u0_ref: Vec<[f64; 3]> = at
        .iter()
        .map(|st| {
            let p = reference.plan(st);
            [p.u[0][0], p.u[0][1], p.u[0][2]]
        })
        .collect();
    let mut rows = Map::new();
    for (name, st) in [
        (
            "tol1e-5",
            MpcSolverSettings {
                tolerance: 1e-5,
                ..Default::default()
            },
        ),
        ("tol1e-6 (chosen)", MpcSolverSettings::default()),
        (
            "tol1e-7",
            MpcSolverSettings {
                tolerance: 1e-7,
                ..Default::default()
            },
        ),
        (
            "tol1e-8",
            MpcSolverSettings {
                tolerance: 1e-8,
                ..Default::default()
            },
        ),
        (
            "tol1e-6 equilibrate",
            MpcSolverSettings {
                equilibrate: true,
                ..Default::default()
            },
        ),
        (
            "tol1e-6 refinement",
            MpcSolverSettings {
                iterative_refinement: true,
                ..Default::default()
            },
        ),
        (
            "clarabel defaults (tol 1e-8, both on)",
            MpcSolverSettings {
                tolerance: 1e-8,
                equilibrate: true,
                iterative_refinement: true,
                ..Default::default()
            },
        ),
    ] {
        let mut task = with(st)?;
        let mut hist = LatencyHistogram::new();
        let mut worst: f64 = 0.0;
        for _ in 0..4 {
            for (k, state) in at.iter().enumerate() {
                let t0 = monotonic_ns();
                let p = task.plan(state);
                hist.record(monotonic_ns() - t0);
                for (j, u_ref) in u0_ref[k].iter().enumerate() {
                    worst = worst.max((p.u[0][j] - u_ref).abs());
                }
            }
        }
        let c = task
            .mpc_report()
            .map(|c| (c.iterations.mean, c.fallback_plans))
            .unwrap_or((0.0, 0));
        let sm = hist.summary_us();
        cadence_processes::note!("  mpc_settings {name:<40} mean {:>7.1} µs  p99 {:>7.1} µs  max |Δu0| {worst:.2e} rad/s²  iterations {:.1}  fallback plans {}", sm.mean, sm.p99, c.0, c.1);
        rows.insert(name.into(), json!({"mean_us": sm.mean, "p99_us": sm.p99, "max_u0_error": worst, "iterations_mean": c.0, "fallback_plans": c.1}));
    }
    Ok(Value::Object(rows))
}

/// Time `f` in batches of `batch` calls; each sample is the mean time of one call in a batch
/// (a single call is too short for the clock to resolve). Allocations are counted over all
/// timed calls.
fn time_batched(samples: u64, batch: u64, mut f: impl FnMut(u64)) -> Value {
    for i in 0..batch * 10 {
        f(i);
    }
    let mut hist = LatencyHistogram::new();
    let before = ALLOCATIONS.load(Ordering::Relaxed);
    let mut i = 0;
    for _ in 0..samples {
        let t0 = monotonic_ns();
        for _ in 0..batch {
            f(i);
            i += 1;
        }
        let t1 = monotonic_ns();
        hist.record((t1 - t0) / batch);
    }
    let allocations = ALLOCATIONS.load(Ordering::Relaxed) - before;
    summary(&hist, allocations)
}

fn load(dir: &std::path::Path, name: &str) -> Result<cadence::config::Scenario, String> {
    cadence::config::Scenario::load(&dir.join(name)).map_err(|e| e.to_string())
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
fn plant_period(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let s = load(dir, "default.toml")?;
    let mut plant = PlantTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let mut cmd = JointCommand {
        inputs: 3,
        ..Default::default()
    };
    cmd.tau[1] = -37.0;
    let mut failure = None;
    let v = time_batched(samples, 1, |_| {
        cmd.header.tick = plant.tick();
        plant.accept(black_box(&cmd));
        if let Err(e) = plant.advance(1) {
            failure = Some(e.to_string());
        }
    });
    match failure {
        Some(e) => Err(e),
        None => Ok(v),
    }
}

/// One plant cycle of the default scenario as the plant process runs it: a period integrated,
/// the measured state written to the state channel and sent (a control reader drains it), in
/// place or through a copy.
fn plant_cycle(dir: &std::path::Path, samples: u64, transfer: Transfer) -> Result<Value, String> {
    let s = load(dir, "default.toml")?;
    let mut plant = PlantTask::from_scenario(&s).map_err(|e| e.to_string())?;
    let run_id = 0xBE4D_0000_0000_0000 | (u64::from(std::process::id()) << 8);
    let dims = Dims::full(3);
    let ep = Endpoint::create(Role::Plant, run_id).map_err(|e| e.to_string())?;
    let reader_ep = Endpoint::create(Role::Fast, run_id).map_err(|e| e.to_string())?;
    let result = (|| {
        let mut out = ep.writer::<JointState>().map_err(|e| e.to_string())?;
        let mut inbox = reader_ep
            .reader::<JointState>(ReaderDepth::Control, dims)
            .map_err(|e| e.to_string())?;
        let mut cmd = JointCommand {
            inputs: 3,
            ..Default::default()
        };
        cmd.tau[1] = -37.0;
        let mut failure = None;
        let mut cycle = |plant: &mut PlantTask| -> Result<(), String> {
            cmd.header.tick = plant.tick();
            plant.accept(&cmd);
            plant.advance(1).map_err(|e| e.to_string())?;
            match transfer {
                Transfer::InPlace => {
                    let mut m = out.loan().map_err(|e| e.to_string())?;
                    plant.measure(&mut m);
                    out.send(m).map_err(|e| e.to_string())?;
                    if let Some(r) = inbox.drain_latest().map_err(|e| e.to_string())? {
                        black_box(r.q[0]);
                    }
                }
                Transfer::Copy => {
                    let m = plant.state();
                    out.publish(m).map_err(|e| e.to_string())?;
                    if let Some(r) = inbox.drain_latest().map_err(|e| e.to_string())? {
                        let copy: JointState = *r;
                        black_box(copy.q[0]);
                    }
                }
            }
            Ok(())
        };
        // Warm up: the first send connects the reader.
        for _ in 0..100 {
            cycle(&mut plant)?;
        }
        let v = time_batched(samples, 1, |_| {
            if let Err(e) = cycle(&mut plant) {
                failure = Some(e);
            }
        });
        match failure {
            Some(e) => Err(e),
            None => Ok(v),
        }
    })();
    drop((ep, reader_ep));
    clean_run(run_id);
    result
}

fn model_bench(
    dir: &std::path::Path,
    file: &str,
    what: &str,
    samples: u64,
) -> Result<Value, String> {
    let s = load(dir, file)?;
    let model =
        cadence::tasks::models::plant(&s.robot, s.scenario.seed).map_err(|e| e.to_string())?;
    let st = states();
    let mut m = [[0.0; cadence::wire::MAX_DOF]; cadence::wire::MAX_DOF];
    let mut tau = [0.0; cadence::wire::MAX_DOF];
    Ok(match what {
        "mass_matrix" => time_batched(samples, 100, |i| {
            let (q, _, _) = &st[(i % 64) as usize];
            model.mass_matrix(black_box(q), &mut m);
            black_box(&m);
        }),
        _ => time_batched(samples, 100, |i| {
            let (q, qd, qdd) = &st[(i % 64) as usize];
            model.inverse_dynamics(black_box(q), black_box(qd), black_box(qdd), &mut tau);
            black_box(&tau);
        }),
    })
}

fn summary(h: &LatencyHistogram, allocations: u64) -> Value {
    let s = h.summary_us();
    json!({
        "mean": s.mean, "p50": s.p50, "p99": s.p99, "p999": s.p999, "max": s.max,
        "samples": s.count, "allocations": allocations,
    })
}

/// One-way latency of `answer` messages between two processes, moved by `transfer` (see
/// `cadence_processes::ipc_bench`).
fn ipc(samples: u64, transfer: Transfer, answer: Answer) -> Result<Value, String> {
    let peer = |run_id: u64| {
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut cmd = std::process::Command::new(exe);
        cmd.arg("--echo").arg(format!("{run_id:016x}"));
        if transfer == Transfer::Copy {
            cmd.arg("--echo-copy");
        }
        if answer == Answer::Plan {
            cmd.arg("--echo-plan");
        }
        cmd.spawn()
            .map_err(|e| format!("cannot start the echo peer: {e}"))
    };
    let m = ipc_bench::one_way(samples, transfer, answer, &peer, &|| {
        ALLOCATIONS.load(Ordering::Relaxed)
    })?;
    Ok(summary(&m.latency, m.allocations))
}

fn main() -> ExitCode {
    cadence::channels::quiet_iceoryx_logging();
    let cli = Cli::parse();
    if let Some(id) = cli.echo {
        let id = match cadence_processes::parse_hex(&id) {
            Ok(id) => id,
            Err(e) => {
                cadence_processes::note!("cadence-bench: {e}");
                return ExitCode::from(2);
            }
        };
        let transfer = if cli.echo_copy {
            Transfer::Copy
        } else {
            Transfer::InPlace
        };
        let answer = if cli.echo_plan {
            Answer::Plan
        } else {
            Answer::Command
        };
        return match ipc_bench::echo(id, transfer, answer) {
            Ok(()) => ExitCode::SUCCESS,
            Err(e) => {
                cadence_processes::note!("cadence-bench echo: {e}");
                ExitCode::FAILURE
            }
        };
    }
    if let Some(only) = &cli.only {
        if !BENCHES.contains(&only.as_str()) {
            cadence_processes::note!(
                "cadence-bench: unknown benchmark '{only}'; known: {}",
                BENCHES.join(", ")
            );
            return ExitCode::from(2);
        }
    }
    let mut results = Map::new();
    let mut failed = false;
    for name in BENCHES {
        if cli.only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let r = match name {
            "ipc_one_way" => ipc(cli.samples, Transfer::InPlace, Answer::Command),
            "ipc_one_way_copy" => ipc(cli.samples, Transfer::Copy, Answer::Command),
            "ipc_plan_one_way" => ipc(cli.samples, Transfer::InPlace, Answer::Plan),
            "ipc_plan_one_way_copy" => ipc(cli.samples, Transfer::Copy, Answer::Plan),
            "plant_period" => plant_period(&cli.config_dir, cli.samples),
            "plant_cycle" => plant_cycle(&cli.config_dir, cli.samples, Transfer::InPlace),
            "plant_cycle_copy" => plant_cycle(&cli.config_dir, cli.samples, Transfer::Copy),
            "mass_matrix" | "inverse_dynamics" => {
                model_bench(&cli.config_dir, "default.toml", name, cli.samples)
            }
            "chain_mass_matrix" => model_bench(
                &cli.config_dir,
                "puma560-chain.toml",
                "mass_matrix",
                cli.samples,
            ),
            "chain_inverse_dynamics" => model_bench(
                &cli.config_dir,
                "puma560-chain.toml",
                "inverse_dynamics",
                cli.samples,
            ),
            "mpc_solve_3joints" => mpc_solve(&cli.config_dir, cli.samples),
            "ism_step" => ism_step(&cli.config_dir, cli.samples),
            "backstepping_step" => fast_step(&cli.config_dir, "elastic-joint.toml", cli.samples),
            "elastic_plant_period" => elastic_plant_period(&cli.config_dir, cli.samples),
            "pm_inverse" => pm_inverse(cli.samples),
            "pm_forward_all_roots" => pm_forward_all_roots(cli.samples),
            "pm_forward_newton" => pm_forward_newton(cli.samples),
            "pm_stiffness" => pm_stiffness(cli.samples),
            "pm_plant_period" => pm_plant_period(&cli.config_dir, cli.samples),
            "space_robot_forward_dynamics" => space_robot_forward_dynamics(cli.samples),
            "space_robot_plant_period" => space_robot_plant_period(cli.samples),
            "tvlqr_step" => tvlqr_step(cli.samples),
            "mpc_settings" => mpc_settings(&cli.config_dir),
            _ => Err(format!("no runner for {name}")),
        };
        match r {
            Ok(v) if name == "mpc_settings" => {
                results.insert(name.into(), v);
            }
            Ok(v) => {
                cadence_processes::note!(
                    "{name:<24} mean {:>8.3} µs  p50 {:>8.2}  p99 {:>8.2}  p99.9 {:>8.2}  max {:>9.2}  samples {}  allocations {}",
                    v["mean"].as_f64().unwrap_or(0.0),
                    v["p50"].as_f64().unwrap_or(0.0),
                    v["p99"].as_f64().unwrap_or(0.0),
                    v["p999"].as_f64().unwrap_or(0.0),
                    v["max"].as_f64().unwrap_or(0.0),
                    v["samples"],
                    v["allocations"]
                );
                results.insert(name.into(), v);
            }
            Err(e) => {
                cadence_processes::note!("cadence-bench: {name} failed: {e}");
                failed = true;
            }
        }
    }
    if let Err(e) = std::fs::create_dir_all(&cli.out) {
        cadence_processes::note!("cadence-bench: cannot create {}: {e}", cli.out.display());
        return ExitCode::FAILURE;
    }
    let path = cli.out.join("bench.json");
    let mut all = std::fs::read_to_string(&path)
        .ok()
        .and_then(|t| serde_json::from_str::<Map<String, Value>>(&t).ok())
        .unwrap_or_default();
    all.extend(results);
    if let Err(e) = cadence::layout::write_file(
        &path,
        serde_json::to_string_pretty(&Value::Object(all))
            .unwrap_or_default()
            .as_bytes(),
    ) {
        cadence_processes::note!("cadence-bench: cannot write {}: {e}", path.display());
        return ExitCode::FAILURE;
    }
    cadence_processes::note!("cadence-bench: wrote {}", path.display());
    if failed {
        ExitCode::FAILURE
    } else {
        ExitCode::SUCCESS
    }
}
