//! The studies of one process: the MPC's solver settings against speed and accuracy, the
//! plant's RK4 sub-steps against cost and accuracy, and how cost grows with the horizon, the
//! joints and the model.

use super::fail;
use cadence::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use cadence::metrics::LatencyHistogram;
use cadence::tasks::PlantTask;
use cadence::time::monotonic_ns;
use cadence::wire::{JointCommand, JointState};
use serde_json::{json, Map, Value};
use std::hint::black_box;

/// The studies.
pub const BENCHES: &[BenchEntry] = &[
    BenchEntry {
        name: "mpc_settings",
        about: "Clarabel's settings against the speed and the accuracy of u₀",
        kind: BenchKind::Study,
        placement: THIS_PROCESS,
        run: mpc_settings,
    },
    BenchEntry {
        name: "plant_substeps",
        about: "RK4 sub-steps per period against the period's cost and the trajectory's accuracy",
        kind: BenchKind::Study,
        placement: THIS_PROCESS,
        run: plant_substeps,
    },
    BenchEntry {
        name: "cost_growth",
        about: "the MPC against its horizon and the joints, the plant period against the model",
        kind: BenchKind::Study,
        placement: THIS_PROCESS,
        run: cost_growth,
    },
];

/// Clarabel settings against speed and accuracy of the first move u₀ (what the fast loop
/// applies), on the default scenario's MPC instants. The reference u₀ is a tight solve
/// (tolerance 1e-10, equilibration and iterative refinement on).
fn mpc_settings(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    use cadence::config::SolverSection as MpcSolverSettings;
    let s = cx.scenario("default.toml")?;
    let states = cx.closed_loop_states(&s)?;
    let ratio = s.slow_ratio() as usize;
    let at: Vec<JointState> = states.iter().step_by(ratio).copied().collect();
    let with = |st: MpcSolverSettings| -> Result<cadence::tasks::SlowTask, String> {
        let mut sc = s.clone();
        sc.scenario.clock = cadence::config::ClockMode::Lockstep;
        if let Some(m) = sc.slow.mpc.as_mut() {
            m.solver = st;
        }
        let setup = cadence::tasks::Setup::new(&sc, cx.catalog).map_err(|e| e.to_string())?;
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
        crate::note!("  mpc_settings {name:<40} mean {:>7.1} µs  p99 {:>7.1} µs  max |Δu0| {worst:.2e} rad/s²  iterations {:.1}  fallback plans {}", sm.mean, sm.p99, c.0, c.1);
        rows.insert(name.into(), json!({"mean_us": sm.mean, "p99_us": sm.p99, "max_u0_error": worst, "iterations_mean": c.0, "fallback_plans": c.1}));
    }
    Ok(Value::Object(rows))
}

/// The plant's RK4 sub-steps per 1 ms period against the cost of a period and how far the
/// default scenario's closed loop moves from a reference integration (40 sub-steps): the
/// largest |Δq| over the run (rad), and the tracking RMS error per joint.
fn plant_substeps(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let base = cx.scenario("default.toml")?;
    let trajectory = |substeps: u32| -> Result<(Vec<JointState>, Vec<f64>), String> {
        let mut s = base.clone();
        s.plant.substeps = substeps;
        let mut states = Vec::new();
        let out = cadence::sim::simulate_observed(&s, cx.catalog, |st| states.push(*st))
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
        let setup = cadence::tasks::Setup::new(&s, cx.catalog)?;
        let mut plant = PlantTask::new(&setup)?;
        let mut cmd = JointCommand {
            inputs: 3,
            ..Default::default()
        };
        cmd.tau[1] = -37.0;
        let period = cx.plant_periods(&mut plant, &mut cmd, samples.min(5000))?;
        let mean = period["mean"].as_f64().unwrap_or(f64::NAN);
        crate::note!(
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
fn cost_growth(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let dir = cx.config_dir;
    let s = cx.scenario("default.toml")?;
    let samples = cx.samples.min(2000);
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
            let v = cx.time(samples, 1, |i| {
                let (q0, qd0) = starts[i as usize % starts.len()];
                black_box(m.solve(q0, qd0, &zeros, &zeros, &zeros));
            });
            row.insert(path.into(), v["mean"].clone());
        }
        crate::note!(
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
            let v = cx.time(samples, 1, |i| {
                for (j, m) in ms.iter_mut().enumerate() {
                    let (q0, qd0) = starts[(i as usize + j) % starts.len()];
                    black_box(m.solve(q0, qd0, &zeros, &zeros, &zeros));
                }
            });
            row.insert(path.into(), v["mean"].clone());
        }
        crate::note!("  cost_growth MPC {joints:>2} joints, N = 10: unconstrained {:.2} µs, Clarabel {:.1} µs per plan", row["unconstrained_us"].as_f64().unwrap_or(0.0), row["clarabel_us"].as_f64().unwrap_or(0.0));
        per_joints.insert(joints.to_string(), Value::Object(row));
    }
    // Plant periods: 10 RK4 sub-steps of 0.1 ms, as the default plant integrates.
    let mut plants = Map::new();
    let closed = super::micro::plant_period(cx, samples)?;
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
        let v = cx.time(samples, 1, |i| {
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
    // The space robot's own benchmark, through the table.
    let space = super::find("space_robot_plant_period")
        .ok_or_else(|| fail("the table has no space_robot_plant_period"))?;
    let space = (space.run)(&BenchContext {
        samples,
        config_dir: cx.config_dir,
        meter: cx.meter,
        catalog: cx.catalog,
    })?;
    plants.insert("space_robot_15".into(), space["mean"].clone());
    crate::note!(
        "  cost_growth plant period (µs): {}",
        Value::Object(plants.clone())
    );
    Ok(
        json!({"mpc_per_joint_by_horizon": per_horizon, "mpc_plan_by_joints": per_joints, "plant_period_us": plants}),
    )
}
