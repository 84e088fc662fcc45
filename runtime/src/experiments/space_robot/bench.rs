//! Seed 001's benchmarks: the flexible robot's forward dynamics and plant period, and the
//! perturbation controller's step.

use crate::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use crate::model::JointVec;
use serde_json::Value;
use std::hint::black_box;

/// Its benchmarks.
pub const BENCHES: &[BenchEntry] = &[
    BenchEntry {
        name: "space_robot_forward_dynamics",
        about: "one forward dynamics of the flexible space robot (15 coordinates)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: space_robot_forward_dynamics,
    },
    BenchEntry {
        name: "space_robot_plant_period",
        about: "one 1 ms period of the flexible space robot (RK4)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: space_robot_plant_period,
    },
    BenchEntry {
        name: "tvlqr_step",
        about: "one step of the perturbation controller (the 15 × 30 gain)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: tvlqr_step,
    },
];

/// one evaluation of the flexible space robot's forward dynamics (15 coordinates:
/// M from the kinetic energy, C q̇ by dual numbers, a Cholesky solve), at varied states.
fn space_robot_forward_dynamics(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    use crate::model::space_robot::{SpaceRobot, SpaceRobotParams, DOF};
    use crate::model::Manipulator;
    let robot = SpaceRobot::new(SpaceRobotParams::default());
    let mut rng = crate::rng::SplitMix64::new(3, 0);
    let states: Vec<(JointVec, JointVec)> = (0..32)
        .map(|_| {
            let mut q = [0.0; crate::wire::MAX_DOF];
            let mut qd = q;
            for i in 0..DOF {
                let scale = if i < 5 { 1.0 } else { 0.02 };
                q[i] = scale * rng.symmetric();
                qd[i] = 0.3 * scale * rng.symmetric();
            }
            (q, qd)
        })
        .collect();
    let u = [0.0; crate::wire::MAX_DOF];
    let mut qdd = [0.0; crate::wire::MAX_DOF];
    cx.time_checked(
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

/// one 1 ms period of the flexible space robot (RK4: four forward dynamics, each
/// with B_f(q) for the arms' forces), inputs on every actuator, from a deflected state.
fn space_robot_plant_period(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    use crate::control::flight::period;
    use crate::model::space_robot::{SpaceRobot, SpaceRobotParams};
    use crate::model::Manipulator;
    let robot = SpaceRobot::new(SpaceRobotParams::default());
    let start = {
        let mut q = [0.0; crate::wire::MAX_DOF];
        q[2] = 0.1;
        q[4] = 0.785;
        q[5] = 0.05;
        q[10] = -0.03;
        q
    };
    let mut u = [0.0; crate::wire::MAX_DOF];
    for (i, v) in u.iter_mut().enumerate().take(robot.inputs()) {
        *v = 20.0 * ((i as f64) * 0.9).sin();
    }
    let (mut q, mut qd) = (start, [0.0; crate::wire::MAX_DOF]);
    cx.time_checked(
        samples.min(5000),
        1,
        "periods left the state not finite",
        |i| {
            if i % 500 == 0 {
                (q, qd) = (start, [0.0; crate::wire::MAX_DOF]);
            }
            period(&robot, &mut q, &mut qd, black_box(&u), 1e-3);
            q.iter().all(|v| v.is_finite())
        },
    )
}

/// one step of the perturbation controller (u = Q0 + u_o − G x with the 15 × 30
/// gain), at varied states; the schedule's samples are synthetic (the step's cost does not
/// depend on their values).
fn tvlqr_step(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    use crate::control::tvlqr::{Gain, Schedule, ScheduleSample};
    let mut rng = crate::rng::SplitMix64::new(5, 0);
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
    let mut u = [0.0; crate::wire::MAX_DOF];
    cx.time_checked(samples, 1, "steps found no schedule sample", |i| {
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
