//! Seed 001's maneuver flown in one process: the flexible robot (RK4) under the feedforward Q0
//! alone ("uncontrolled") or under the perturbation controller ("controlled"), the input held
//! over each control period as a 1 kHz loop holds it. For the planner's check and the tests;
//! the scenarios fly the same robot as separate processes. Offline: it allocates its record.

use super::perturbation::ZeroOrder;
use super::redundancy::DockingPath;
use super::tvlqr::Schedule;
use crate::model::space_robot::modes::MODES;
use crate::model::space_robot::rigid::RIGID_DOF;
use crate::model::space_robot::{SpaceRobot, DOF};
use crate::model::{rk4_step, ForwardDynamics, Manipulator};
use serde::Serialize;

/// Peak and RMS of one signal over the flight.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct PeakRms {
    /// max |x|.
    pub peak: f64,
    /// √(mean x²).
    pub rms: f64,
}

impl PeakRms {
    fn of(x: &[f64]) -> Self {
        let n = x.len().max(1) as f64;
        PeakRms {
            peak: x.iter().fold(0.0, |m, v| m.max(v.abs())),
            rms: (x.iter().map(|v| v * v).sum::<f64>() / n).sqrt(),
        }
    }
}

/// The quantities of the paper's Fig. 4 a–d, each over the flight.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct Perturbations {
    /// |(x0, y0) − (x0, y0)_maneuver|, m (Fig. 4a).
    pub translation: PeakRms,
    /// θ1 − θ1,maneuver, rad (Fig. 4b; θ0 ≡ 0 in the example).
    pub rotation_0_1: PeakRms,
    /// max(|θ2 − θ2,m|, |θ3 − θ3,m|), rad (Fig. 4c).
    pub rotation_2_3: PeakRms,
    /// Arm 1's tip elastic displacement Φ1(L1)ᵀ z1, m (Fig. 4d).
    pub tip_elastic_arm1: PeakRms,
    /// Arm 2's, Φ2(L2)ᵀ z2, m.
    pub tip_elastic_arm2: PeakRms,
}

/// What a flight recorded: per control period, and the summaries.
#[derive(Debug, Clone, Default, PartialEq, Serialize)]
pub struct Flight {
    /// Times, s.
    pub t_s: Vec<f64>,
    /// The payload tip's distance from the docking path, m.
    pub tip_path_error: Vec<f64>,
    /// Per period: translation, θ1, θ2, θ3 deviations, tip elastic displacements of arms 1, 2.
    pub deviations: Vec<[f64; 6]>,
    /// The tip-path error's RMS and max.
    pub tip_path: PeakRms,
    /// Fig. 4's quantities.
    pub perturbations: Perturbations,
    /// Largest |u| applied on any input (N or N·m).
    pub peak_input: f64,
    /// Whether the flexible model failed (a singular M) before the end.
    pub diverged: bool,
}

struct Held<'a> {
    robot: &'a SpaceRobot,
}

impl ForwardDynamics for Held<'_> {
    fn dof(&self) -> usize {
        DOF
    }
    fn accel(
        &self,
        q: &[f64; crate::dims::MAX_DOF],
        qd: &[f64; crate::dims::MAX_DOF],
        u: &[f64; crate::dims::MAX_DOF],
        qdd: &mut [f64; crate::dims::MAX_DOF],
    ) {
        if self.robot.forward_dynamics(q, qd, u, qdd).is_err() {
            *qdd = [f64::NAN; crate::dims::MAX_DOF];
        }
    }
}

/// One period of the flexible robot: RK4 over `dt` with the inputs `u` held (a singular M
/// makes the state NaN). Allocation-free.
pub fn period(
    robot: &SpaceRobot,
    q: &mut [f64; crate::dims::MAX_DOF],
    qd: &mut [f64; crate::dims::MAX_DOF],
    u: &[f64; crate::dims::MAX_DOF],
    dt: f64,
) {
    rk4_step(&Held { robot }, q, qd, u, dt);
}

/// Flies the flexible robot from the maneuver's start (modes at rest) over `zero`, one period
/// of `period_s` at a time (integrated in steps of at most 0.5 ms): Q0 at the period's start
/// alone, or the controller's input.
pub fn fly(
    robot: &SpaceRobot,
    zero: &ZeroOrder<'_>,
    controller: Option<&Schedule>,
    period_s: f64,
) -> Flight {
    let m = zero.maneuver;
    let step = m.t.get(1).map(|t1| t1 - m.t[0]).unwrap_or(period_s);
    let start = zero.at(0);
    let (mut q, mut qd) = (start.q, start.qd);
    let (a1, a2) = (robot.arm(0), robot.arm(1));
    let periods =
        ((m.t.last().copied().unwrap_or(0.0) - m.t[0]) / period_s + 1e-9).floor() as usize;
    // RK4 is stable to |λ h| ≈ 2.8; the arms' stiffest mode is at 824 rad/s: steps ≤ 0.5 ms
    let substeps = (period_s / 5e-4 - 1e-9).ceil().max(1.0) as usize;
    let mut f = Flight::default();
    for k in 0..periods {
        let t = k as f64 * period_s;
        let mut u = [0.0; crate::dims::MAX_DOF];
        match controller.and_then(|c| c.sample_at(t).map(|s| (c, s))) {
            Some((c, s)) => c.input(s, &q, &qd, &mut u),
            None => {
                let z = zero.at((t / step + 1e-9).round() as usize);
                u[..RIGID_DOF].copy_from_slice(&z.u[..RIGID_DOF]);
            }
        }
        f.peak_input = u.iter().fold(f.peak_input, |a, v| a.max(v.abs()));
        for _ in 0..substeps {
            period(robot, &mut q, &mut qd, &u, period_s / substeps as f64);
        }
        if !q.iter().chain(qd.iter()).all(|v| v.is_finite()) {
            f.diverged = true;
            break;
        }
        let t1 = t + period_s;
        let z = zero.at((t1 / step + 1e-9).round() as usize);
        let qq: [f64; DOF] = std::array::from_fn(|i| q[i]);
        let (tip, _) = robot.tip(&qq);
        let (r, _, _) = DockingPath.sample(t1);
        let u12: f64 = (0..MODES).map(|i| a1.tip[i] * q[5 + i]).sum();
        let u23: f64 = (0..MODES).map(|i| a2.tip[i] * q[5 + MODES + i]).sum();
        f.t_s.push(t1);
        f.tip_path_error.push((tip[0] - r[0]).hypot(tip[1] - r[1]));
        f.deviations.push([
            (q[0] - z.q[0]).hypot(q[1] - z.q[1]),
            q[2] - z.q[2],
            q[3] - z.q[3],
            q[4] - z.q[4],
            u12,
            u23,
        ]);
    }
    let col = |i: usize| -> Vec<f64> { f.deviations.iter().map(|d| d[i]).collect() };
    let rot23: Vec<f64> = f
        .deviations
        .iter()
        .map(|d| d[2].abs().max(d[3].abs()))
        .collect();
    f.perturbations = Perturbations {
        translation: PeakRms::of(&col(0)),
        rotation_0_1: PeakRms::of(&col(1)),
        rotation_2_3: PeakRms::of(&rot23),
        tip_elastic_arm1: PeakRms::of(&col(4)),
        tip_elastic_arm2: PeakRms::of(&col(5)),
    };
    f.tip_path = PeakRms::of(&f.tip_path_error);
    f
}
