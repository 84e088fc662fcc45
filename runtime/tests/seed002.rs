//! Seed 002: the elastic-joint arm and the backstepping law on its chain form. The chain form
//! and the law are derived in code (runtime/src/control/backstepping); these are the checks
//! that hold them to the design: a diffeomorphism, the designed error dynamics, the report's
//! design in continuous time, the same law sampled at 1 kHz, the time-scaled law that works
//! there, and the plant's energy balance.

use cadence::ad::{DoubleDouble, Jet, Scalar};
use cadence::config::Scenario;
use cadence::control::backstepping::{
    chain_state, coordinates, lyapunov, Backstepping, BacksteppingGains, ChainForm, STATES,
};
use cadence::model::adaptive::{dopri5, Tolerance};
use cadence::model::linalg::{vec_from, JointVec, ZERO_VEC};
use cadence::model::{
    rk4_step, rk4_step_with_power, ElasticJoint, ElasticJointParams, ForwardDynamics, Manipulator,
};
use cadence::rng::SplitMix64;
use std::f64::consts::PI;

fn arm() -> ElasticJoint {
    ElasticJoint::new(ElasticJointParams::default())
}

fn law(omega: f64) -> Backstepping {
    Backstepping::new(
        ChainForm::new(arm()).unwrap(),
        BacksteppingGains::time_scaled(omega),
    )
}

/// The report's initial condition, read as q = (q_l1, q_l2, q_m1, q_m2) = (0, π/4, 0, π/8).
const X0: [f64; STATES] = [0.0, 0.0, PI / 4.0, 0.0, PI / 8.0, 0.0, 0.0, 0.0];
/// The equilibrium in chain order: q_m2 = p7/K2.
const X_EQ: [f64; STATES] = [0.0, 0.0, 0.0, 0.0, 0.25, 0.0, 0.0, 0.0];

fn random_state(rng: &mut SplitMix64, spread: f64) -> [f64; STATES] {
    let mut x = X_EQ;
    for v in x.iter_mut() {
        *v += spread * rng.symmetric();
    }
    x
}

#[test]
fn the_change_of_coordinates_is_a_diffeomorphism_near_the_equilibrium() {
    let l = law(1.0);
    let mut rng = SplitMix64::new(7, 0);
    for _ in 0..50 {
        let x = random_state(&mut rng, 0.5);
        let e = l.errors(&x);
        let back = l.state_of_errors(&e);
        for i in 0..STATES {
            assert!(
                (back[i] - x[i]).abs() < 1e-9,
                "x{}: {} vs {}",
                i + 1,
                back[i],
                x[i]
            );
        }
        // ∂e/∂x by dual numbers: lower triangular (e_k depends on x_1..x_k) with a non-zero
        // diagonal, so invertible.
        let mut det = 1.0;
        for j in 0..STATES {
            let mut xd = x.map(Jet::<2>::constant);
            xd[j] = Jet::variable(x[j]);
            let y = l.chain().flat_output(&xd, Jet::constant(0.0));
            let col = l.design().errors_of(&y);
            for (k, c) in col.iter().enumerate() {
                if k < j {
                    assert!(c.c[1].abs() < 1e-9, "∂e{}/∂x{} = {}", k + 1, j + 1, c.c[1]);
                }
            }
            det *= col[j].c[1];
        }
        assert!(det.abs() > 1e3, "det ∂e/∂x = {det}");
    }
}

#[test]
fn the_closed_loop_moves_the_errors_as_the_design_says() {
    // ė from the model: the law's torques into the full 4-coordinate dynamics, and the
    // directional derivative of e(x) along that motion by dual numbers; the design says
    // ė_k = −e_{k−1} − e_k + e_{k+1} (and ė_8 = −e_7 − e_8).
    let a = arm();
    for omega in [1.0, 5.0] {
        let l = law(omega);
        let mut rng = SplitMix64::new(11, 0);
        for _ in 0..50 {
            let x = random_state(&mut rng, 0.5);
            let step = l.step_chain(&x);
            let (q, qd) = coordinates(&x);
            let mut qdd = ZERO_VEC;
            a.forward_dynamics(
                &vec_from(&q),
                &vec_from(&qd),
                &vec_from(&step.tau),
                &mut qdd,
            )
            .unwrap();
            let xdot = [x[1], qdd[0], x[3], qdd[1], x[5], qdd[3], x[7], qdd[2]];
            let mut xd = [Jet::<2>::constant(0.0); STATES];
            for i in 0..STATES {
                xd[i] = Jet { c: [x[i], xdot[i]] };
            }
            let y = l.chain().flat_output(&xd, Jet::constant(0.0));
            let e = l.design().errors_of(&y);
            let want = l.design().designed_rate(&step.e);
            let scale = want.iter().fold(1.0f64, |m, w| m.max(w.abs()));
            for k in 0..STATES {
                assert!(
                    (e[k].c[1] - want[k]).abs() < 1e-8 * scale,
                    "ω = {omega}: ė{} = {} from the model, {} designed",
                    k + 1,
                    e[k].c[1],
                    want[k]
                );
            }
        }
    }
}

/// The closed loop of the report's law in continuous time, in double-double (the law
/// cancels terms near 10¹⁶ down to errors near 10³ during the transient; f64 loses it).
#[test]
fn the_report_s_design_in_continuous_time_decays_as_its_lyapunov_function_says() {
    let a = arm();
    let l = law(1.0);
    type D = DoubleDouble;
    let mut x = X0.map(D::constant);
    let v0 = lyapunov(&l.errors(&X0));
    let mut worst = 0.0f64;
    let mut peak = [0.0f64; STATES];
    let mut v_peak = 0.0f64;
    let mut last_outside = [0.0f64; STATES];
    let field = |_t: f64, x: &[D; STATES]| {
        let (v, _) = l.input_of(x);
        let tau = l.chain().torques_of(x, v);
        let (q, qd) = coordinates(x);
        let acc = a.accelerations_of(&q, &qd, &tau);
        [x[1], acc[0], x[3], acc[1], x[5], acc[3], x[7], acc[2]]
    };
    let tol = Tolerance {
        rel: 1e-11,
        abs: 1e-14,
    };
    let stats = dopri5(field, &mut x, 0.0, 20.0, tol, 0.01, |t, x| {
        let (v, e) = l.input_of(x);
        let vl: f64 = 0.5 * e.iter().map(|e| (*e * *e).value()).sum::<f64>();
        worst = worst.max((vl / (v0 * (-2.0 * t).exp()) - 1.0).abs());
        v_peak = v_peak.max(v.value().abs());
        for i in 0..STATES {
            let d = x[i].value() - X_EQ[i];
            peak[i] = peak[i].max(d.abs());
            if d.abs() > 1e-3 {
                last_outside[i] = t;
            }
        }
    })
    .unwrap();
    println!(
        "V(0) = {v0:.4e}; max |V/(V(0)e^-2t) - 1| = {worst:.2e}; {} steps\npeak |x - x_eq| = {peak:.4?}\npeak |v| = {v_peak:.3e}\nlast outside 1e-3 (s) = {last_outside:.2?}",
        stats.accepted
    );
    // The integration accuracy at this tolerance: V follows V(0) e^{−2t} to 1 %.
    assert!(worst < 1e-2, "V departs from V(0) e^(-2t) by {worst:e}");
    // Every state converges to the chain's origin: q_m2 → p7/K2, the rest → 0.
    for i in 0..STATES {
        let d = (x[i].value() - X_EQ[i]).abs();
        assert!(d < 1e-3, "x{} ends {d:e} from the equilibrium", i + 1);
    }
    // Through the transient the reference simulation described: link 1 hundreds of radians
    // out, v near 10¹⁰.
    assert!(
        peak[0] > 100.0 && v_peak > 1e9,
        "peaks {peak:?}, v {v_peak:e}"
    );
}

struct Plant<'a>(&'a ElasticJoint);
impl ForwardDynamics for Plant<'_> {
    fn dof(&self) -> usize {
        4
    }
    fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
        self.0.forward_dynamics(q, qd, u, qdd).unwrap();
    }
}

/// The law sampled every `period` with the torques held, the plant integrated by RK4 with 10
/// steps per period. Returns the V of every sample and the largest |τ|.
fn sampled(l: &Backstepping, period: f64, t_end: f64) -> (Vec<f64>, f64) {
    let a = arm();
    let (q, qd) = coordinates(&X0);
    let (mut q, mut qd) = (vec_from(&q), vec_from(&qd));
    let mut vs = Vec::new();
    let mut tau_peak = 0.0f64;
    for _ in 0..(t_end / period).round() as usize {
        let s = l.step(&q[..4], &qd[..4], 0.0);
        vs.push(s.lyapunov);
        if !s.lyapunov.is_finite() || s.lyapunov > 1e20 {
            break;
        }
        tau_peak = tau_peak.max(s.tau[0].abs()).max(s.tau[1].abs());
        for _ in 0..10 {
            rk4_step(
                &Plant(&a),
                &mut q,
                &mut qd,
                &vec_from(&s.tau),
                period / 10.0,
            );
        }
    }
    (vs, tau_peak)
}

#[test]
fn the_report_s_law_sampled_at_1_khz_diverges_within_about_a_second() {
    // Documented, not hidden: with the torques held over each 1 ms the report's law (ω = 1)
    // loses the exponential decay and V grows past V(0) within 1.2 s.
    let (vs, _) = sampled(&law(1.0), 1e-3, 2.0);
    let v0 = vs[0];
    let first_above = vs.iter().position(|v| !v.is_finite() || *v > v0);
    println!(
        "V(0) = {v0:.3e}; V exceeds V(0) at sample {first_above:?}; last V = {:.3e}",
        vs[vs.len() - 1]
    );
    let k = first_above.expect("the sampled report's law did not diverge within 2 s");
    assert!(k < 1200, "diverged only at sample {k}");
}

#[test]
fn the_time_scaled_law_converges_at_1_khz_inside_the_torque_limit() {
    // ω = 5 rad/s (0.7 × the slowest spring mode √(K1/(p1+p2)) = 7.07 rad/s): from the
    // report's initial condition, the motor torques stay inside 200 N·m, V falls in every
    // sample but by rounding, and every state is within 1e-3 of the equilibrium by 4 s.
    let l = law(5.0);
    let (vs, tau_peak) = sampled(&l, 1e-3, 4.0);
    let max_increase = vs.windows(2).map(|w| w[1] - w[0]).fold(0.0f64, f64::max);
    println!(
        "V(0) = {:.4e}, V(4 s) = {:.3e}, largest increase {max_increase:.3e}, peak |τ| = {tau_peak:.2}",
        vs[0],
        vs[vs.len() - 1]
    );
    assert!(tau_peak < 200.0, "peak torque {tau_peak}");
    assert!(max_increase < 1e-5 * vs[0], "V rose by {max_increase:e}");
    assert!(vs[vs.len() - 1] < 1e-8 * vs[0]);
}

#[test]
fn the_shipped_scenario_converges_in_the_in_process_simulation() {
    let s = Scenario::load(std::path::Path::new(concat!(
        env!("CARGO_MANIFEST_DIR"),
        "/../config/elastic-joint.toml"
    )))
    .unwrap();
    let out = cadence::sim::simulate(&s, &cadence::experiments::catalog()).unwrap();
    let x = chain_state(&out.final_q, &out.final_qd);
    for i in 0..STATES {
        assert!((x[i] - X_EQ[i]).abs() < 1e-3, "x{} = {}", i + 1, x[i]);
    }
    assert_eq!(out.plant.saturations, 0);
}

/// Energy error of an unforced run of 1 s with RK4 step `h`.
fn energy_drift(h: f64) -> f64 {
    let a = arm();
    let mut q = vec_from(&[0.1, PI / 4.0, -0.2, PI / 8.0]);
    // Fast enough that the Coriolis and gravity terms dominate the springs' harmonic motion
    // (on a linear oscillator RK4's energy error falls as h⁵).
    let mut qd = vec_from(&[6.0, -5.0, 2.0, 0.3]);
    let e0 = a.energy(&q, &qd);
    for _ in 0..(1.0 / h).round() as usize {
        rk4_step(&Plant(&a), &mut q, &mut qd, &ZERO_VEC, h);
    }
    (a.energy(&q, &qd) - e0).abs()
}

#[test]
fn an_open_loop_run_closes_its_energy_balance_and_the_error_falls_as_h_to_the_fourth() {
    // Unforced: kinetic + spring + gravity energy is conserved to integration accuracy.
    let (e1, e2) = (energy_drift(2e-3), energy_drift(1e-3));
    let order = (e1 / e2).log2();
    println!("|ΔE| = {e1:.3e} at h = 2 ms, {e2:.3e} at 1 ms: order {order:.2}");
    assert!(e2 < 1e-6, "energy drifts {e2:e} J in 1 s at h = 1 ms");
    // At least fourth order (RK4); measured 4.85 here: the energy error of a nearly harmonic
    // motion falls faster than the state error.
    assert!(order > 3.8 && order < 6.0, "order {order}");
    // Forced by the motors: ΔE equals the work of the torques, integrated with the same
    // stages.
    let a = arm();
    let mut q = vec_from(&[0.0, PI / 4.0, 0.0, PI / 8.0]);
    let mut qd = ZERO_VEC;
    let e0 = a.energy(&q, &qd);
    let tau = vec_from(&[3.0, -20.0]);
    let mut work = 0.0;
    for _ in 0..2000 {
        let w = rk4_step_with_power(&Plant(&a), &mut q, &mut qd, &tau, 5e-4, |_, v| {
            [tau[0] * v[2] + tau[1] * v[3], 0.0]
        });
        work += w[0];
    }
    let de = a.energy(&q, &qd) - e0;
    assert!(
        (de - work).abs() < 1e-7 * work.abs().max(1.0),
        "ΔE {de} vs work {work}"
    );
}
