use super::*;
use crate::control::flight::fly;
use crate::control::perturbation::{linearize, ZeroOrder};
use crate::control::redundancy::{
    initial_configuration, plan, rigid_forces, Maneuver, ManeuverSettings,
};
use crate::model::space_robot::SpaceRobotParams;
use std::sync::OnceLock;

/// Case 1 planned on a 0.5 ms grid (the schedule's RK4 stages), with its feedforward.
fn case1() -> &'static (Maneuver, Vec<[f64; RIGID_DOF]>) {
    static PLAN: OnceLock<(Maneuver, Vec<[f64; RIGID_DOF]>)> = OnceLock::new();
    PLAN.get_or_init(|| {
        let p = SpaceRobotParams::default();
        let s = ManeuverSettings {
            step_s: 5e-4,
            ..ManeuverSettings::default()
        };
        let m = plan(&p, initial_configuration(1).unwrap(), &s).unwrap();
        let f = rigid_forces(&p, &m);
        (m, f)
    })
}

/// Case 1's zero-order motion.
fn zero_order() -> ZeroOrder<'static> {
    let (maneuver, forces) = case1();
    ZeroOrder { maneuver, forces }
}

fn robot(stations: usize) -> SpaceRobot {
    SpaceRobot::new(SpaceRobotParams {
        stations,
        ..SpaceRobotParams::default()
    })
}

/// The first-order model flown by RK4 over the schedule's periods (the stages on the plan's
/// samples) from `x0`, with d̄ if `disturbed` and u_c = −G x if `gain` is given; `observe`
/// sees each period's index and end state.
fn linear_flight(
    lin: &[crate::control::perturbation::FirstOrder],
    x0: State,
    disturbed: bool,
    gain: Option<&Schedule>,
    mut observe: impl FnMut(usize, &State),
) {
    let h = 1e-3;
    let mut x = x0;
    for (i, j) in (0..lin.len() - 2).step_by(2).enumerate() {
        let uc = gain
            .map(|s| -(s.samples[i].gain * x))
            .unwrap_or_else(SVector::zeros);
        let f = |k: usize, x: &State| {
            let d = if disturbed {
                lin[k].dbar
            } else {
                State::zeros()
            };
            lin[k].a * x + lin[k].b * uc + d
        };
        let k1 = f(j, &x);
        let k2 = f(j + 1, &(x + k1 * (h / 2.0)));
        let k3 = f(j + 1, &(x + k2 * (h / 2.0)));
        let k4 = f(j + 2, &(x + k3 * h));
        x += (k1 + k2 * 2.0 + k3 * 2.0 + k4) * (h / 6.0);
        observe(i, &x);
    }
}

fn first_order(
    robot: &SpaceRobot,
    zero: &ZeroOrder<'_>,
) -> Vec<crate::control::perturbation::FirstOrder> {
    (0..zero.len())
        .map(|k| linearize(robot, zero, k).unwrap())
        .collect()
}

/// The first-order model flown from x = 0 under d̄ alone (u = 0): the peak tip elastic
/// displacements of both arms.
fn linear_open_loop(robot: &SpaceRobot, zero: &ZeroOrder<'_>) -> [f64; 2] {
    let (a1, a2) = (robot.arm(0), robot.arm(1));
    let mut peak = [0.0f64; 2];
    linear_flight(
        &first_order(robot, zero),
        State::zeros(),
        true,
        None,
        |_, x| {
            let u12: f64 = (0..5).map(|i| a1.tip[i] * x[5 + i]).sum();
            let u23: f64 = (0..5).map(|i| a2.tip[i] * x[10 + i]).sum();
            peak = [peak[0].max(u12.abs()), peak[1].max(u23.abs())];
        },
    );
    peak
}

#[test]
fn the_first_order_model_predicts_the_flexible_robots_response_to_the_feedforward() {
    let zero = zero_order();
    let r = robot(0);
    let linear = linear_open_loop(&r, &zero);
    let flexible = fly(&r, &zero, None, 1e-3).perturbations;
    let nonlinear = [
        flexible.tip_elastic_arm1.peak,
        flexible.tip_elastic_arm2.peak,
    ];
    println!("peak tip elastic displacement under Q0: first-order {linear:?} m, flexible {nonlinear:?} m");
    // metre-sized deflections of 10 m arms: the first-order model is an approximation, but
    // it must be the same response (a wrong linearisation grows without bound: 1e23 m)
    for i in 0..2 {
        let ratio = linear[i] / nonlinear[i];
        assert!(
            (0.7..1.5).contains(&ratio),
            "arm {}: {} vs {}",
            i + 1,
            linear[i],
            nonlinear[i]
        );
    }
}

#[test]
fn with_an_actuator_per_mode_the_open_loop_cancels_the_persistent_disturbance() {
    let zero = zero_order();
    for stations in [0, 5] {
        let r = robot(stations);
        let fo = linearize(&r, &zero, 2000).unwrap();
        let left = fo.d + fo.bf * open_loop(&fo);
        println!(
            "{stations} per arm: |d| {:.3e}, |d + B_f u_o| {:.3e}",
            fo.d.norm(),
            left.norm()
        );
        if stations == 5 {
            // B_f is square and invertible, if ill-conditioned (Φ at nearby stations)
            assert!(left.norm() < 1e-5 * fo.d.norm(), "{}", left.norm());
        } else {
            // five inputs cannot span ten modal forces
            assert!(left.norm() > 0.1 * fo.d.norm());
        }
    }
}

#[test]
fn the_riccati_solution_ends_at_h_f_and_only_the_robots_inputs_get_gains() {
    let zero = zero_order();
    let r = robot(5);
    let s = schedule(&r, &zero, &Weights::default()).unwrap();
    assert_eq!(s.samples.len(), (zero.len() - 1) / 2 + 1);
    assert!((s.period_s - 1e-3).abs() < 1e-15);
    assert_eq!(
        s.samples.last().unwrap().gain.norm(),
        0.0,
        "K(t_f) = H_f = 0"
    );
    assert!(s.samples[0].gain.norm() > 0.0);
    // G = R⁻¹BᵀK: the inputs beyond the robot's have no gain
    let r0 = robot(0);
    let s0 = schedule(&r0, &zero, &Weights::default()).unwrap();
    for i in 5..INPUTS {
        assert_eq!(s0.samples[100].gain.row(i).norm(), 0.0);
        assert_eq!(s0.samples[100].open_loop[i], 0.0);
    }
    let bad = Weights {
        input: 0.0,
        ..Weights::default()
    };
    let err = schedule(&r, &zero, &bad).unwrap_err().to_string();
    assert!(err.contains("input") && err.contains('0'), "{err}");
}

#[test]
fn the_controller_keeps_the_flexible_robot_on_the_maneuver() {
    let zero = zero_order();
    let r = robot(5);
    let s = schedule(&r, &zero, &Weights::default()).unwrap();
    let open = fly(&r, &zero, None, 1e-3);
    let closed = fly(&r, &zero, Some(&s), 1e-3);
    assert!(!open.diverged && !closed.diverged);
    let (o, c) = (open.perturbations, closed.perturbations);
    println!(
        "uncontrolled {o:?}\ncontrolled {c:?}\ntip path: {:?} vs {:?}; peak input {} vs {}",
        open.tip_path, closed.tip_path, open.peak_input, closed.peak_input
    );
    for (name, a, b) in [
        ("translation", o.translation, c.translation),
        ("rotation_0_1", o.rotation_0_1, c.rotation_0_1),
        ("rotation_2_3", o.rotation_2_3, c.rotation_2_3),
        ("tip_elastic_arm1", o.tip_elastic_arm1, c.tip_elastic_arm1),
        ("tip_elastic_arm2", o.tip_elastic_arm2, c.tip_elastic_arm2),
    ] {
        assert!(
            b.peak < 0.1 * a.peak && b.rms < 0.1 * a.rms,
            "{name}: {a:?} vs {b:?}"
        );
    }
    assert!(closed.tip_path.peak < 0.1 * open.tip_path.peak);
}

#[test]
fn the_feedback_damps_an_initial_deflection_that_the_feedforward_leaves_ringing() {
    // the regulator alone: the first-order model, no disturbance, arm 1's first mode
    // deflected by 0.1; the amplitude over the last second, with and without u_c
    let zero = zero_order();
    let r = robot(0);
    let w = Weights {
        open_loop: false,
        ..Weights::default()
    };
    let s = schedule(&r, &zero, &w).unwrap();
    let lin = first_order(&r, &zero);
    let late = |feedback: bool| {
        let mut x0 = State::zeros();
        x0[5] = 0.1;
        let mut amp = 0.0f64;
        linear_flight(&lin, x0, false, feedback.then_some(&s), |i, x| {
            if i >= 4000 {
                amp = amp.max(x.fixed_rows::<10>(5).amax());
            }
        });
        amp
    };
    let (open, closed) = (late(false), late(true));
    println!(
        "modal amplitude over the last second: {open:e} without, {closed:e} with the feedback"
    );
    assert!(closed < 0.5 * open, "{closed} vs {open}");
}

#[test]
fn the_naive_jacobian_has_a_growth_rate_that_the_first_order_model_does_not() {
    // A(0) as the Jacobian of the flexible model's q̈ = M⁻¹(B_f Q0 − C q̇ − K q) against the
    // first-order model's (q̈0 held): the former carries −M⁻¹ ∂M/∂q M⁻¹ d
    use crate::model::Manipulator;
    let zero = zero_order();
    let r = robot(0);
    let z = zero.at(0);
    let flow = |q: &[f64; crate::dims::MAX_DOF], qd: &[f64; crate::dims::MAX_DOF]| {
        let mut qdd = [0.0; crate::dims::MAX_DOF];
        r.forward_dynamics(q, qd, &z.u, &mut qdd).unwrap();
        State::from_fn(|i, _| if i < DOF { qd[i] } else { qdd[i - DOF] })
    };
    let mut naive = StateMatrix::zeros();
    for j in 0..STATES {
        let h = 1e-6;
        let (mut qp, mut qm, mut vp, mut vm) = (z.q, z.q, z.qd, z.qd);
        if j < DOF {
            qp[j] += h;
            qm[j] -= h;
        } else {
            vp[j - DOF] += h;
            vm[j - DOF] -= h;
        }
        naive.set_column(j, &((flow(&qp, &vp) - flow(&qm, &vm)) / (2.0 * h)));
    }
    let growth = |a: &StateMatrix| {
        a.complex_eigenvalues()
            .iter()
            .map(|l| l.re)
            .fold(f64::MIN, f64::max)
    };
    let first_order = linearize(&r, &zero, 0).unwrap().a;
    let (g_naive, g_first) = (growth(&naive), growth(&first_order));
    println!(
        "largest Re λ(A(0)): naive Jacobian {g_naive:.2} s⁻¹, first-order model {g_first:.3} s⁻¹"
    );
    assert!(g_naive > 20.0 && g_first < 1.0, "{g_naive} vs {g_first}");
}
