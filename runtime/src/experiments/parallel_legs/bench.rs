//! Seed 004's benchmarks: the mechanism's inverse and forward position, its stiffness, and
//! the plant period in leg coordinates.

use crate::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use crate::tasks::PlantTask;
use crate::wire::JointCommand;
use serde_json::Value;
use std::hint::black_box;

/// Its benchmarks.
pub const BENCHES: &[BenchEntry] = &[
    BenchEntry {
        name: "pm_inverse",
        about: "the leg lengths of a pose (eq. 10–11)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: pm_inverse,
    },
    BenchEntry {
        name: "pm_forward_all_roots",
        about: "every pose of given leg lengths by the t2 polynomial",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: pm_forward_all_roots,
    },
    BenchEntry {
        name: "pm_forward_newton",
        about: "Newton on the inverse model from the previous pose",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: pm_forward_newton,
    },
    BenchEntry {
        name: "pm_stiffness",
        about: "J, W, C^r, the compliance and the stiffness at a pose",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: pm_stiffness,
    },
    BenchEntry {
        name: "pm_plant_period",
        about: "one plant period in leg coordinates (4 RK4 substeps)",
        kind: BenchKind::Latency,
        placement: THIS_PROCESS,
        run: pm_plant_period,
    },
];

/// Poses along seed 004's scenario move (E = 0.6 m, e = 0.4 m), and their leg lengths.
fn pm_poses() -> (
    crate::model::parallel::Geometry,
    Vec<crate::model::parallel::Pose>,
    Vec<[f64; 3]>,
) {
    use crate::model::parallel::{Geometry, Pose};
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

/// the leg lengths of a pose (eq. 10–11).
fn pm_inverse(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let (g, poses, _) = pm_poses();
    Ok(cx.time(samples, 100, |i| {
        black_box(g.inverse(black_box(&poses[i as usize % poses.len()])).ok());
    }))
}

/// every pose of the leg lengths by the t2 polynomial (|Q| at 32 points, DFT,
/// companion eigenvalues, Newton on the eliminant, t1, Z_o, the residual of each).
fn pm_forward_all_roots(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let (g, _, legs) = pm_poses();
    cx.time_checked(
        samples.min(20_000),
        1,
        "forward solves found no pose",
        |i| {
            crate::model::parallel::forward_all(&g, black_box(legs[i as usize % legs.len()]))
                .is_ok()
        },
    )
}

/// Newton's method on the inverse model from the previous pose along the move.
fn pm_forward_newton(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let (g, poses, legs) = pm_poses();
    cx.time_checked(samples, 10, "Newton solves did not converge", |i| {
        let k = i as usize % legs.len();
        let guess = &poses[(k + legs.len() - 1) % legs.len()];
        crate::model::parallel::forward_newton(&g, black_box(legs[k]), guess).is_ok()
    })
}

/// J, W, C^r, the compliance and the stiffness at a pose (the paper's material).
fn pm_stiffness(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let (g, poses, _) = pm_poses();
    let m = crate::model::parallel::Material::default();
    Ok(cx.time(samples, 10, |i| {
        black_box(
            crate::model::parallel::stiffness(&g, black_box(&poses[i as usize % poses.len()]), &m)
                .ok(),
        );
    }))
}

/// One plant period of seed 004's scenario (4 RK4 substeps in leg coordinates, each
/// derivative a forward Newton solve and M, C from dual numbers), holding the nominal
/// gravity force: the perturbed platform drifts, so 400 periods (0.4 s) at most, near home.
fn pm_plant_period(cx: &BenchContext<'_>) -> Result<Value, BenchError> {
    let s = cx.scenario("pm-mpc-ism.toml")?;
    let setup = crate::tasks::Setup::new(&s, cx.catalog)?;
    let mut plant = PlantTask::new(&setup)?;
    let g = crate::tasks::models::nominal(&setup)?;
    let mut hold = crate::model::linalg::ZERO_VEC;
    let mut q = crate::model::linalg::ZERO_VEC;
    q[..3].copy_from_slice(&s.robot.q0);
    g.gravity(&q, &mut hold);
    let mut cmd = JointCommand {
        inputs: 3,
        ..Default::default()
    };
    cmd.tau[..3].copy_from_slice(&hold[..3]);
    cx.plant_periods(&mut plant, &mut cmd, cx.samples.min(400))
}
