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
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
/// Set when the measured part starts and `CADENCE_BENCH_TRACE_ALLOC` is set: the next
/// allocation prints its backtrace (to find which call allocates).
static TRACE_NEXT: AtomicBool = AtomicBool::new(false);

/// Count an allocation; print the backtrace of the first one after [`arm_trace`].
fn counted() {
    ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    if TRACE_NEXT.swap(false, Ordering::Relaxed) {
        // The capture allocates too; the flag is already down, so it does not recurse.
        let bt = std::backtrace::Backtrace::force_capture();
        eprintln!("cadence-bench: first allocation of the measured part:\n{bt}");
    }
}

/// Start counting allocations of a measured part (and arm the trace when asked for).
fn arm_trace() -> u64 {
    if std::env::var_os("CADENCE_BENCH_TRACE_ALLOC").is_some() {
        TRACE_NEXT.store(true, Ordering::Relaxed);
    }
    ALLOCATIONS.load(Ordering::Relaxed)
}

/// End the measured part: disarm the trace (what allocates afterwards, a teardown, is not
/// the measured part's) and read the counter.
fn end_counting() -> u64 {
    TRACE_NEXT.store(false, Ordering::Relaxed);
    ALLOCATIONS.load(Ordering::Relaxed)
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        counted();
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
    /// Internal: the echo peer shares core 0 and yields while it waits.
    #[arg(long, hide = true)]
    echo_same_core: bool,
}

/// Names of every benchmark, in run order.
const BENCHES: [&str; 32] = [
    "ipc_one_way",
    "ipc_one_way_same_core",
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
    "mpc_solve_3joints_constrained",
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
    "plant_substeps",
    "cost_growth",
    "lockstep_realtime_factor",
    "lockstep_factor_by_duration",
    "logger_compression",
    "zenoh_one_way",
];

/// The states of the default scenario's closed loop (lockstep rule, in-process), every tick.
fn closed_loop_states(s: &cadence::config::Scenario) -> Result<Vec<JointState>, String> {
    let mut states = Vec::new();
    cadence::sim::simulate_observed(s, &cadence::experiments::catalog(), |st| states.push(*st))
        .map_err(|e| e.to_string())?;
    Ok(states)
}

/// One MPC cycle of `file`'s scenario (3 joints, persistent solvers), on the states the
/// closed loop visits at the MPC's instants, cycled. Beside the whole distribution: the cycles
/// each path answered (every joint by the unconstrained minimiser, or at least one Clarabel
/// solve: a plan's `iterations` is then > 0), their mean and their allocations.
fn mpc_solve(dir: &std::path::Path, file: &str, samples: u64) -> Result<Value, String> {
    let s = load(dir, file)?;
    let states = closed_loop_states(&s)?;
    let ratio = s.slow_ratio() as usize;
    let at: Vec<JointState> = states.iter().step_by(ratio).copied().collect();
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut slow = cadence::tasks::SlowTask::new(&setup).map_err(|e| e.to_string())?;
    let mut plan = Box::<cadence::wire::Plan>::default();
    for st in at.iter().take(50) {
        slow.step(st, &mut plan);
    }
    let mut all = LatencyHistogram::new();
    // [unconstrained, interior point]: cycles, time sum (ns), allocations
    let mut cycles = [0u64; 2];
    let mut time_ns = [0u64; 2];
    let mut allocs = [0u64; 2];
    let before = arm_trace();
    for i in 0..samples.min(5000) {
        let st = &at[i as usize % at.len()];
        let a0 = ALLOCATIONS.load(Ordering::Relaxed);
        let t0 = monotonic_ns();
        slow.step(black_box(st), &mut plan);
        let t1 = monotonic_ns();
        let a1 = ALLOCATIONS.load(Ordering::Relaxed);
        let path = usize::from(black_box(&plan).iterations > 0);
        cycles[path] += 1;
        time_ns[path] += t1 - t0;
        allocs[path] += a1 - a0;
        all.record(t1 - t0);
    }
    let total = end_counting() - before;
    let mut v = summary(&all, total);
    let mean_us = |k: usize| time_ns[k] as f64 / cycles[k].max(1) as f64 / 1e3;
    v["cycles_unconstrained"] = json!(cycles[0]);
    v["cycles_interior_point"] = json!(cycles[1]);
    v["mean_unconstrained"] = json!(mean_us(0));
    v["mean_interior_point"] = json!(mean_us(1));
    v["allocations_unconstrained"] = json!(allocs[0]);
    v["allocations_interior_point"] = json!(allocs[1]);
    cadence_processes::note!(
        "  {file}: {} cycles unconstrained (mean {:.2} µs, {} allocations), {} with Clarabel (mean {:.1} µs, {} allocations)",
        cycles[0], mean_us(0), allocs[0], cycles[1], mean_us(1), allocs[1]
    );
    Ok(v)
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
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut slow = cadence::tasks::SlowTask::new(&setup).map_err(|e| e.to_string())?;
    let mut fast = cadence::tasks::FastTask::new(&setup).map_err(|e| e.to_string())?;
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
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut plant = PlantTask::new(&setup).map_err(|e| e.to_string())?;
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
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut plant = PlantTask::new(&setup).map_err(|e| e.to_string())?;
    let g = cadence::tasks::models::nominal(&setup).map_err(|e| e.to_string())?;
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
        let catalog = cadence::experiments::catalog();
        let setup = cadence::tasks::Setup::new(&sc, &catalog).map_err(|e| e.to_string())?;
        cadence::tasks::SlowTask::new(&setup).map_err(|e| e.to_string())
    };
    let tight = MpcSolverSettings {
        tolerance: 1e-10,
        max_iter: 200,
        time_limit_ms: f64::INFINITY,
        equilibrate: true,
        iterative_refinement: true,
        unconstrained_shortcut: false,
        polish: false,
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
    // Clarabel's own settings on every solve (the shortcut off), then the chosen combination.
    let clarabel =
        |tolerance: f64, equilibrate: bool, iterative_refinement: bool| MpcSolverSettings {
            tolerance,
            equilibrate,
            iterative_refinement,
            unconstrained_shortcut: false,
            polish: false,
            ..Default::default()
        };
    for (name, st) in [
        ("clarabel tol1e-5", clarabel(1e-5, false, false)),
        ("clarabel tol1e-6", clarabel(1e-6, false, false)),
        ("clarabel tol1e-7", clarabel(1e-7, false, false)),
        ("clarabel tol1e-8", clarabel(1e-8, false, false)),
        ("clarabel tol1e-6 equilibrate", clarabel(1e-6, true, false)),
        ("clarabel tol1e-6 refinement", clarabel(1e-6, false, true)),
        (
            "clarabel defaults (tol 1e-8, both on)",
            clarabel(1e-8, true, true),
        ),
        (
            "tol1e-6 + unconstrained shortcut (chosen)",
            MpcSolverSettings::default(),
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

/// The plant's RK4 sub-steps per 1 ms period against the cost of a period and how far the
/// default scenario's closed loop moves from a reference integration (40 sub-steps): the
/// largest |Δq| over the run (rad), and the tracking RMS error per joint.
fn plant_substeps(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let base = load(dir, "default.toml")?;
    let trajectory = |substeps: u32| -> Result<(Vec<JointState>, Vec<f64>), String> {
        let mut s = base.clone();
        s.plant.substeps = substeps;
        let mut states = Vec::new();
        let out = cadence::sim::simulate_observed(&s, &cadence::experiments::catalog(), |st| {
            states.push(*st)
        })
        .map_err(|e| e.to_string())?;
        Ok((states, out.tracking.rms_error))
    };
    let (reference, rms_ref) = trajectory(40)?;
    let mut rows = Map::new();
    for substeps in [1u32, 2, 4, 5, 10, 20] {
        let (states, rms) = trajectory(substeps)?;
        let mut dq: f64 = 0.0;
        for (a, b) in states.iter().zip(&reference) {
            for i in 0..base.robot.dof {
                dq = dq.max((a.q[i] - b.q[i]).abs());
            }
        }
        let mut s = base.clone();
        s.plant.substeps = substeps;
        let catalog = cadence::experiments::catalog();
        let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
        let mut plant = PlantTask::new(&setup).map_err(|e| e.to_string())?;
        let mut cmd = JointCommand {
            inputs: 3,
            ..Default::default()
        };
        cmd.tau[1] = -37.0;
        let period = plant_periods(&mut plant, &mut cmd, samples.min(5000))?;
        let mean = period["mean"].as_f64().unwrap_or(f64::NAN);
        cadence_processes::note!(
            "  plant_substeps {substeps:>2}: period mean {mean:>6.2} µs  max |Δq| vs 40 sub-steps {dq:.2e} rad  tracking RMS {rms:.4?} (40: {rms_ref:.4?})"
        );
        rows.insert(
            substeps.to_string(),
            json!({"period_mean_us": mean, "max_dq_rad": dq, "tracking_rms": rms, "tracking_rms_40": rms_ref}),
        );
    }
    Ok(Value::Object(rows))
}

/// One joint's MPC of the default scenario's joint 1 (T = 20 ms, Q, R, bounds, ρ as there)
/// for horizon `n`, with the settings of the default scenario (`shortcut` on or off).
fn joint_mpc(
    s: &cadence::config::Scenario,
    n: usize,
    shortcut: bool,
) -> Result<cadence::control::mpc::JointMpc, String> {
    use cadence::control::mpc::{JointBounds, JointMpc, MpcSolverSettings};
    let m = s.slow.mpc.as_ref().ok_or("no [slow.mpc]")?;
    let c = s.constraints.as_ref().ok_or("no [constraints]")?;
    let t = s.slow.plan_step_ns() as f64 * 1e-9;
    let lq = cadence::control::lqr::LqDesign::double_integrator(
        t,
        m.q_weight[0],
        m.q_weight[1],
        m.r_weight,
    )
    .map_err(|e| e.to_string())?;
    let u_max = cadence::config::rules::mpc_input_bound(s, 0);
    let level = lq.terminal_level(u_max, 0.0, c.q_max[0], c.qd_max[0]);
    let st = &m.solver;
    JointMpc::new(
        n,
        lq,
        m.r_weight,
        JointBounds {
            u_max,
            q_max: c.q_max[0],
            qd_max: c.qd_max[0],
            rho: level.rho,
        },
        &MpcSolverSettings {
            tolerance: st.tolerance,
            max_iter: st.max_iter,
            time_limit_ms: f64::INFINITY,
            equilibrate: st.equilibrate,
            iterative_refinement: st.iterative_refinement,
            unconstrained_shortcut: shortcut,
            polish: st.polish,
        },
    )
    .map_err(|e| e.to_string())
}

/// How cost grows (docs/performance.md): one joint's MPC against its horizon N (10, 20, 40)
/// on both paths; J joints' solves (3, 6, 12) at N = 10, as the planner runs one per joint;
/// the plant period of the PUMA closed form (3 joints), the AKB chain with its wrist locked
/// (3) and unlocked (6), and the flexible space robot (15 coordinates). Mean µs each.
fn cost_growth(dir: &std::path::Path, samples: u64) -> Result<Value, String> {
    let s = load(dir, "default.toml")?;
    let samples = samples.min(2000);
    // Errors of a joint at rest near a reference at rest: states the default run visits.
    let mut rng = cadence::rng::SplitMix64::new(9, 0);
    let starts: Vec<(f64, f64)> = (0..64)
        .map(|_| (0.05 * rng.symmetric(), 0.2 * rng.symmetric()))
        .collect();
    let mut per_horizon = Map::new();
    for n in [10usize, 20, 40] {
        let mut row = Map::new();
        for (path, shortcut) in [("unconstrained_us", true), ("clarabel_us", false)] {
            let mut m = joint_mpc(&s, n, shortcut)?;
            let zeros = vec![0.0; n + 1];
            let v = time_batched(samples, 1, |i| {
                let (q0, qd0) = starts[i as usize % starts.len()];
                black_box(m.solve(q0, qd0, &zeros, &zeros, &zeros));
            });
            row.insert(path.into(), v["mean"].clone());
        }
        cadence_processes::note!(
            "  cost_growth MPC N = {n:>2}: unconstrained {:.2} µs, Clarabel {:.1} µs per joint",
            row["unconstrained_us"].as_f64().unwrap_or(0.0),
            row["clarabel_us"].as_f64().unwrap_or(0.0)
        );
        per_horizon.insert(n.to_string(), Value::Object(row));
    }
    let mut per_joints = Map::new();
    for joints in [3usize, 6, 12] {
        let mut row = Map::new();
        for (path, shortcut) in [("unconstrained_us", true), ("clarabel_us", false)] {
            let mut ms = (0..joints)
                .map(|_| joint_mpc(&s, 10, shortcut))
                .collect::<Result<Vec<_>, _>>()?;
            let zeros = vec![0.0; 11];
            let v = time_batched(samples, 1, |i| {
                for (j, m) in ms.iter_mut().enumerate() {
                    let (q0, qd0) = starts[(i as usize + j) % starts.len()];
                    black_box(m.solve(q0, qd0, &zeros, &zeros, &zeros));
                }
            });
            row.insert(path.into(), v["mean"].clone());
        }
        cadence_processes::note!("  cost_growth MPC {joints:>2} joints, N = 10: unconstrained {:.2} µs, Clarabel {:.1} µs per plan", row["unconstrained_us"].as_f64().unwrap_or(0.0), row["clarabel_us"].as_f64().unwrap_or(0.0));
        per_joints.insert(joints.to_string(), Value::Object(row));
    }
    // Plant periods: 10 RK4 sub-steps of 0.1 ms, as the default plant integrates.
    let mut plants = Map::new();
    let closed = plant_period(dir, samples)?;
    plants.insert("puma560_closed_form_3".into(), closed["mean"].clone());
    let text =
        std::fs::read_to_string(dir.join("robots/puma560-akb.toml")).map_err(|e| e.to_string())?;
    for (name, text) in [
        ("puma560_chain_3", text.clone()),
        (
            "puma560_chain_6",
            text.replace("locked = true", "locked = false"),
        ),
    ] {
        let chain = cadence::config::ChainSection::from_text(&text, "bench", "puma560-akb.toml")
            .map_err(|e| e.to_string())?;
        let model = cadence::tasks::builders::chain(&chain, "bench").map_err(|e| e.to_string())?;
        let n = cadence::model::Manipulator::dof(&model);
        let physics = cadence::model::physics::PlantPhysics {
            model: Box::new(model),
            friction: None,
            disturbance: cadence::model::physics::Disturbance::new(None, 1, 0),
            t: 0.0,
        };
        let mut tau = [0.0; cadence::wire::MAX_DOF];
        tau[1] = -37.0;
        let (mut q, mut qd) = ([0.0; cadence::wire::MAX_DOF], [0.0; cadence::wire::MAX_DOF]);
        let v = time_batched(samples, 1, |i| {
            if i % 500 == 0 {
                (q, qd) = ([0.0; cadence::wire::MAX_DOF], [0.0; cadence::wire::MAX_DOF]);
            }
            for _ in 0..10 {
                cadence::model::rk4_step_fused(n, &mut q, &mut qd, 1e-4, |qs, vs, a| {
                    physics.accel_and_power(qs, vs, &tau, a)
                });
            }
            black_box(&q);
        });
        plants.insert(name.to_string(), v["mean"].clone());
    }
    let space = space_robot_plant_period(samples)?;
    plants.insert("space_robot_15".into(), space["mean"].clone());
    cadence_processes::note!(
        "  cost_growth plant period (µs): {}",
        Value::Object(plants.clone())
    );
    Ok(
        json!({"mpc_per_joint_by_horizon": per_horizon, "mpc_plan_by_joints": per_joints, "plant_period_us": plants}),
    )
}

/// Let this process (and what it starts) run on every online core: a lockstep run places its
/// processes itself, and its launcher must not inherit the benchmark's pinning to core 0.
fn unpin() {
    // SAFETY: a zeroed cpu_set_t is an empty set; CPU_SET writes inside it for cores below
    // CPU_SETSIZE; pid 0 is this thread.
    unsafe {
        let online = libc::sysconf(libc::_SC_NPROCESSORS_ONLN).max(1) as usize;
        let mut set: libc::cpu_set_t = std::mem::zeroed();
        for c in 0..online.min(libc::CPU_SETSIZE as usize) {
            libc::CPU_SET(c, &mut set);
        }
        libc::sched_setaffinity(0, std::mem::size_of::<libc::cpu_set_t>(), &set);
    }
}

/// The `cadence` binary beside this one.
fn cadence_exe() -> Result<PathBuf, String> {
    let me = std::env::current_exe().map_err(|e| e.to_string())?;
    let exe = me.with_file_name("cadence");
    if exe.exists() {
        Ok(exe)
    } else {
        Err(format!("{} not found (build the workspace)", exe.display()))
    }
}

/// Simulated seconds per wall second of `runs` lockstep runs of the default scenario (MPC/ISM,
/// every process separate) lasting `duration_s`: wall time is `report.json` → `wall_s`, from
/// the start barrier to the last tick. Not µs: a ratio.
/// A state-sized message (the state) and a plan through two bridges on loopback: a realtime
/// split run of seed 000, the ages from each receiving bridge's histogram (the message's
/// publication on one side to its publication on the other).
fn zenoh_one_way(dir: &std::path::Path, duration_s: f64) -> Result<Value, String> {
    let exe = cadence_exe()?;
    unpin();
    let port = std::net::TcpListener::bind("127.0.0.1:0")
        .and_then(|l| l.local_addr())
        .map(|a| a.port())
        .map_err(|e| format!("no free port: {e}"))?;
    let base = std::env::temp_dir().join(format!("cadence-bench-zenoh-{}", std::process::id()));
    let (pa, pb) = (base.join("plant-side"), base.join("mpc-side"));
    let _ = std::fs::remove_dir_all(&base);
    let side = |out: &std::path::Path, roles: &str, ns: &str, sets: &[String]| {
        let mut c = std::process::Command::new(&exe);
        c.args(["run", "--clock", "realtime", "--duration"])
            .arg(duration_s.to_string())
            .arg("--config")
            .arg(dir.join("default.toml"))
            .arg("--out")
            .arg(out)
            .args(["--roles", roles, "--namespace", ns])
            .stdout(std::process::Stdio::null())
            .stderr(std::process::Stdio::null());
        for s in sets {
            c.arg("--set").arg(s);
        }
        c.spawn()
            .map_err(|e| format!("cannot start {}: {e}", exe.display()))
    };
    let mut a = side(
        &pa,
        "plant,fast,logger,bridge",
        "bench-plant",
        &[
            format!("bridge.listen=[\"tcp/127.0.0.1:{port}\"]"),
            "bridge.connect=[]".into(),
            r#"bridge.export=["state", "heartbeat", "lifecycle"]"#.into(),
            r#"bridge.import=["plan", "heartbeat"]"#.into(),
        ],
    )?;
    let mut b = match side(
        &pb,
        "slow,bridge",
        "bench-mpc",
        &[
            "bridge.listen=[]".into(),
            format!("bridge.connect=[\"tcp/127.0.0.1:{port}\"]"),
            r#"bridge.export=["plan", "heartbeat"]"#.into(),
            r#"bridge.import=["state", "lifecycle", "heartbeat"]"#.into(),
        ],
    ) {
        Ok(b) => b,
        Err(e) => {
            let _ = a.kill();
            let _ = a.wait();
            return Err(e);
        }
    };
    let sa = a.wait().map_err(|e| e.to_string())?;
    let sb = b.wait().map_err(|e| e.to_string())?;
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    if !(sa.success() && sb.success()) {
        return Err(format!(
            "the split run failed (plant side {sa}, MPC side {sb}); see {}",
            base.display()
        ));
    }
    let read = |d: &std::path::Path| -> Result<Value, String> {
        std::fs::read_to_string(d.join("report.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| format!("no report.json in {}", d.display()))
    };
    let (ra, rb) = (read(&pa)?, read(&pb)?);
    let pick = |v: &Value| json!({"p50": v["p50"], "p99": v["p99"], "max": v["max"], "mean": v["mean"], "samples": v["count"]});
    let state = pick(&rb["bridge"]["imported"]["state"]["age_us"]);
    let plan = pick(&ra["bridge"]["imported"]["plan"]["age_us"]);
    cadence_processes::note!(
        "  zenoh_one_way: state through two bridges p50 {} µs, p99 {} µs, max {} µs; plan p50 {} µs, p99 {} µs, max {} µs",
        state["p50"], state["p99"], state["max"], plan["p50"], plan["p99"], plan["max"]
    );
    let _ = std::fs::remove_dir_all(&base);
    Ok(json!({
        "unit": "µs, publication on one side to publication on the other, through both bridges",
        "state": state,
        "plan": plan,
        "plan_age_at_fast_us": pick(&ra["fast"]["plan_age_us"]),
        "plans_adopted": ra["fast"]["plans_adopted"],
        "rms_error": ra["tracking"]["rms_error"],
        "duration_s": duration_s,
    }))
}

fn lockstep_factor(dir: &std::path::Path, duration_s: f64, runs: usize) -> Result<Value, String> {
    let exe = cadence_exe()?;
    // The machine's speed at this moment, beside the factor (a shared VM's speed varies from
    // day to day): the plant's period, measured as its own benchmark is, just before the runs.
    let speed = plant_period(dir, 5000)?;
    unpin();
    let out = std::env::temp_dir().join(format!("cadence-bench-lockstep-{}", std::process::id()));
    let mut factors = Vec::new();
    let mut last_report = Value::Null;
    for _ in 0..runs {
        let (r, wall) = lockstep_run(&exe, dir, duration_s, &out, &[])?;
        factors.push(duration_s / wall);
        last_report = r;
    }
    let _ = std::fs::remove_dir_all(&out);
    // back on core 0 for whatever runs next
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    factors.sort_by(f64::total_cmp);
    let median = factors[factors.len() / 2];
    cadence_processes::note!(
        "  lockstep_realtime_factor {duration_s} s: median {median:.1}× real time (min {:.1}, max {:.1}, {runs} runs); plant waited for the logger {} times in the last",
        factors[0],
        factors[factors.len() - 1],
        last_report["plant"]["recorder_waits"]
    );
    let lost = last_report["logger"]["lost_total"].clone();
    // CPU per tick of the two cores' processes (plant and fast loop on core 0, slow loop and
    // logger on core 1, setup included): where the wall time per tick goes.
    let ticks = duration_s * 1e9 / load(dir, "default.toml")?.plant.timing.period_ns() as f64;
    let cpu_per_tick = |roles: [&str; 2]| {
        roles
            .iter()
            .map(|r| last_report["loops"][r]["cpu_s"].as_f64().unwrap_or(0.0))
            .sum::<f64>()
            * 1e6
            / ticks
    };
    Ok(json!({
        "median": median, "min": factors[0], "max": factors[factors.len() - 1], "runs": runs,
        "duration_s": duration_s, "unit": "simulated s per wall s",
        "plant_period_mean_us_before": speed["mean"],
        "last_run": {
            "wall_us_per_tick": last_report["wall_s"].as_f64().unwrap_or(0.0) * 1e6 / ticks,
            "core0_cpu_us_per_tick": cpu_per_tick(["plant", "fast"]),
            "core1_cpu_us_per_tick": cpu_per_tick(["slow", "logger"]),
            "slow_input_age_mean_us": last_report["loops"]["slow"]["input_age_us"]["mean"],
            "plant_compute_mean_us": last_report["loops"]["plant"]["compute_us"]["mean"],
            "fast_compute_mean_us": last_report["loops"]["fast"]["compute_us"]["mean"],
            "logger_compute_total_ms": last_report["loops"]["logger"]["compute_us"]["mean"].as_f64().unwrap_or(0.0)
                * last_report["loops"]["logger"]["cycles"].as_f64().unwrap_or(0.0) / 1e3,
            "plant_waited_for_logger_ms": last_report["plant"]["recorder_wait_ms"],
            "logger_lost": lost,
        },
    }))
}

/// One lockstep run of the default scenario in `out` (cleared first), with `--set` overrides:
/// its `report.json` and its wall time (start barrier to last tick), s.
fn lockstep_run(
    exe: &std::path::Path,
    dir: &std::path::Path,
    duration_s: f64,
    out: &std::path::Path,
    sets: &[String],
) -> Result<(Value, f64), String> {
    let mut cmd = std::process::Command::new(exe);
    cmd.args(["run", "--clock", "lockstep", "--force", "--duration"])
        .arg(duration_s.to_string())
        .arg("--config")
        .arg(dir.join("default.toml"))
        .arg("--out")
        .arg(out);
    for set in sets {
        cmd.arg("--set").arg(set);
    }
    let st = cmd
        .stdout(std::process::Stdio::null())
        .stderr(std::process::Stdio::null())
        .status()
        .map_err(|e| format!("cannot start {}: {e}", exe.display()))?;
    if !st.success() {
        return Err(format!(
            "the lockstep run failed ({st}); see {}",
            out.display()
        ));
    }
    let r: Value = std::fs::read_to_string(out.join("report.json"))
        .ok()
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or("no report.json")?;
    let wall = r["wall_s"]
        .as_f64()
        .filter(|w| *w > 0.0)
        .ok_or("report.json has no wall_s")?;
    Ok((r, wall))
}

/// The recording's chunk compression against the logger's CPU, the file's size and the
/// lockstep factor: 5 s lockstep runs of the default scenario, the three settings of
/// `logger.compression` taken in turn, five rounds; medians per setting.
fn logger_compression(dir: &std::path::Path) -> Result<Value, String> {
    const MODES: [&str; 3] = ["zstd", "lz4", "none"];
    const ROUNDS: usize = 5;
    let duration_s = 5.0;
    let exe = cadence_exe()?;
    unpin();
    let out =
        std::env::temp_dir().join(format!("cadence-bench-compression-{}", std::process::id()));
    // per mode: (factor, logger CPU ms, bytes, plant's wait for the recording ms, the
    // logger's drain work ms)
    let mut runs: Vec<Vec<[f64; 5]>> = vec![Vec::new(); MODES.len()];
    for _ in 0..ROUNDS {
        for (m, mode) in MODES.iter().enumerate() {
            let set = format!("logger.compression=\"{mode}\"");
            let (r, wall) = lockstep_run(&exe, dir, duration_s, &out, &[set])?;
            if r["recording"]["compression"] != json!(mode) {
                return Err(format!(
                    "the run recorded with {} instead of {mode}",
                    r["recording"]["compression"]
                ));
            }
            runs[m].push([
                duration_s / wall,
                r["loops"]["logger"]["cpu_s"].as_f64().unwrap_or(f64::NAN) * 1e3,
                r["recording"]["bytes"].as_f64().unwrap_or(f64::NAN),
                r["plant"]["recorder_wait_ms"].as_f64().unwrap_or(f64::NAN),
                r["loops"]["logger"]["compute_us"]["mean"]
                    .as_f64()
                    .unwrap_or(f64::NAN)
                    * r["loops"]["logger"]["cycles"].as_f64().unwrap_or(f64::NAN)
                    / 1e3,
            ]);
        }
    }
    let _ = std::fs::remove_dir_all(&out);
    core_affinity::set_for_current(core_affinity::CoreId { id: 0 });
    let median = |v: &[[f64; 5]], k: usize| {
        let mut x: Vec<f64> = v.iter().map(|r| r[k]).collect();
        x.sort_by(f64::total_cmp);
        x[x.len() / 2]
    };
    let mut rows = Map::new();
    for (m, mode) in MODES.iter().enumerate() {
        let v = &runs[m];
        let row = json!({
            "lockstep_factor_median": median(v, 0),
            "logger_cpu_ms_median": median(v, 1),
            "logger_drain_ms_median": median(v, 4),
            "logger_drain_ms_range": [
                v.iter().map(|r| r[4]).fold(f64::INFINITY, f64::min),
                v.iter().map(|r| r[4]).fold(0.0, f64::max),
            ],
            "bytes_median": median(v, 2),
            "plant_waited_for_recording_ms_median": median(v, 3),
            "runs": v.len(),
        });
        cadence_processes::note!(
            "  logger_compression {mode:>4}: logger CPU {:.0} ms per 5 s run (drains {:.0} ms), {:.2} MB, lockstep {:.1}× (medians of {})",
            median(v, 1),
            median(v, 4),
            median(v, 2) / 1e6,
            median(v, 0),
            v.len()
        );
        rows.insert((*mode).into(), row);
    }
    Ok(json!({
        "unit": "medians over the runs of each setting; logger CPU in ms per run (set-up included), its drains' compute in ms per run, bytes of log.mcap",
        "duration_s": duration_s,
        "by_compression": rows,
    }))
}

/// The lockstep factor against the run's length (1, 5, 20 s; 3 runs each).
fn lockstep_by_duration(dir: &std::path::Path) -> Result<Value, String> {
    let mut rows = Map::new();
    for d in [1.0, 5.0, 20.0] {
        rows.insert(format!("{d}"), lockstep_factor(dir, d, 3)?);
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
    let before = arm_trace();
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
    let allocations = end_counting() - before;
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
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut plant = PlantTask::new(&setup).map_err(|e| e.to_string())?;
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
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).map_err(|e| e.to_string())?;
    let mut plant = PlantTask::new(&setup).map_err(|e| e.to_string())?;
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
    let model = cadence::tasks::models::plant(
        &cadence::tasks::Setup::new(&s, &cadence::experiments::catalog())
            .map_err(|e| e.to_string())?,
    )
    .map_err(|e| e.to_string())?;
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
fn ipc(samples: u64, transfer: Transfer, answer: Answer, same_core: bool) -> Result<Value, String> {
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
        if same_core {
            cmd.arg("--echo-same-core");
        }
        cmd.spawn()
            .map_err(|e| format!("cannot start the echo peer: {e}"))
    };
    let m = ipc_bench::one_way(
        samples,
        transfer,
        answer,
        same_core,
        &peer,
        &arm_trace,
        &end_counting,
    )?;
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
            Answer::State
        };
        return match ipc_bench::echo(id, transfer, answer, cli.echo_same_core) {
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
    // Single-process benchmarks run on core 0 with the idle states held off, as the fast loop
    // does; what was granted goes beside every number.
    let session = cadence::rt::apply(&cadence::rt::RtRequest {
        core: Some(0),
        cpu_dma_latency: true,
        timer_slack_ns: Some(1),
        ..Default::default()
    });
    for refusal in session.grants.refusals() {
        cadence_processes::note!(
            "cadence-bench: WARNING: {refusal}: figures are not representative"
        );
    }
    // SAFETY: sysconf has no preconditions.
    let cores = unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }.max(1);
    let grants = serde_json::to_value(&session.grants).unwrap_or(Value::Null);
    let mut results = Map::new();
    let mut failed = false;
    for name in BENCHES {
        if cli.only.as_deref().is_some_and(|o| o != name) {
            continue;
        }
        let r = match name {
            "ipc_one_way" => ipc(cli.samples, Transfer::InPlace, Answer::State, false),
            "ipc_one_way_same_core" => ipc(cli.samples, Transfer::InPlace, Answer::State, true),
            "ipc_one_way_copy" => ipc(cli.samples, Transfer::Copy, Answer::State, false),
            "ipc_plan_one_way" => ipc(cli.samples, Transfer::InPlace, Answer::Plan, false),
            "ipc_plan_one_way_copy" => ipc(cli.samples, Transfer::Copy, Answer::Plan, false),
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
            "mpc_solve_3joints" => mpc_solve(&cli.config_dir, "default.toml", cli.samples),
            "mpc_solve_3joints_constrained" => {
                mpc_solve(&cli.config_dir, "seed000-fast-quintic.toml", cli.samples)
            }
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
            "plant_substeps" => plant_substeps(&cli.config_dir, cli.samples),
            "cost_growth" => cost_growth(&cli.config_dir, cli.samples),
            "lockstep_realtime_factor" => lockstep_factor(&cli.config_dir, 5.0, 5),
            "lockstep_factor_by_duration" => lockstep_by_duration(&cli.config_dir),
            "logger_compression" => logger_compression(&cli.config_dir),
            "zenoh_one_way" => zenoh_one_way(&cli.config_dir, 5.0),
            _ => Err(format!("no runner for {name}")),
        };
        let peer = match name {
            "ipc_one_way_same_core" => {
                json!("echo process on core 0 too (pinned, yields while it waits)")
            }
            n if n.starts_with("ipc_") => {
                json!("echo process on core 1 (pinned, spins while it waits)")
            }
            _ => Value::Null,
        };
        let placement = if name == "zenoh_one_way" {
            json!("a realtime split run of seed 000 on this machine: the plant side (plant, fast, logger, bridge) and the MPC side (slow, bridge) as two launchers in namespaces of their own, their bridges on tcp/127.0.0.1; each process on its loop's core, the bridges on core 1; the runs' grants are in their report.json → machine")
        } else if name.starts_with("lockstep_") || name == "logger_compression" {
            json!("a whole lockstep run: each process pinned to its loop's core (lockstep.pin), SCHED_OTHER; the run's grants are in its report.json → machine")
        } else {
            json!("this process on core 0, SCHED_OTHER")
        };
        let conditions = json!({
            "cores_online": cores, "placement": placement, "this_process": grants.clone(), "peer": peer,
            "build": if cfg!(debug_assertions) { "debug" } else { "release" },
        });
        let r = r.map(|mut v| {
            if let Value::Object(m) = &mut v {
                m.insert("conditions".into(), conditions);
            }
            v
        });
        match r {
            Ok(v)
                if matches!(
                    name,
                    "mpc_settings"
                        | "plant_substeps"
                        | "cost_growth"
                        | "lockstep_realtime_factor"
                        | "lockstep_factor_by_duration"
                        | "logger_compression"
                        | "zenoh_one_way"
                ) =>
            {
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
