use super::*;
use crate::model::linalg::{vec_from, ZERO_VEC};
use crate::model::{rk4_step, ForwardDynamics};
use crate::rng::SplitMix64;

fn robot() -> SpaceRobot {
    SpaceRobot::new(SpaceRobotParams::default())
}

fn state(rng: &mut SplitMix64) -> (JointVec, JointVec) {
    let mut q = ZERO_VEC;
    let mut qd = ZERO_VEC;
    for i in 0..DOF {
        let scale = if i < 2 {
            5.0
        } else if i < 5 {
            3.0
        } else {
            0.05
        };
        q[i] = scale * rng.symmetric();
        qd[i] = 0.3 * scale * rng.symmetric();
    }
    (q, qd)
}

#[test]
fn m_is_symmetric_positive_definite() {
    let r = robot();
    let mut rng = SplitMix64::new(7, 0);
    for _ in 0..20 {
        let (q, _) = state(&mut rng);
        let mut m = ZERO_MAT;
        r.mass_matrix(&q, &mut m);
        let mm = nalgebra::SMatrix::<f64, DOF, DOF>::from_fn(|i, j| m[i][j]);
        assert!((mm - mm.transpose()).norm() < 1e-10 * mm.norm());
        let e = mm.symmetric_eigenvalues();
        assert!(e.iter().all(|x| *x > 0.0), "eigenvalues {e}");
    }
}

#[test]
fn m_dot_minus_2c_is_skew_and_the_fast_coriolis_torque_is_the_christoffel_one() {
    let r = robot();
    let mut rng = SplitMix64::new(8, 0);
    for _ in 0..5 {
        let (q, qd) = state(&mut rng);
        let h = 1e-6;
        let (mut qp, mut qm) = (q, q);
        for i in 0..DOF {
            qp[i] += h * qd[i];
            qm[i] -= h * qd[i];
        }
        let (mut mp, mut mmn) = (ZERO_MAT, ZERO_MAT);
        r.mass_matrix(&qp, &mut mp);
        r.mass_matrix(&qm, &mut mmn);
        let mut c = ZERO_MAT;
        r.coriolis_matrix(&q, &qd, &mut c);
        let mut big = 0.0f64;
        let mut worst = 0.0f64;
        for i in 0..DOF {
            for j in 0..DOF {
                let nij = (mp[i][j] - mmn[i][j]) / (2.0 * h) - 2.0 * c[i][j];
                let nji = (mp[j][i] - mmn[j][i]) / (2.0 * h) - 2.0 * c[j][i];
                worst = worst.max((nij + nji).abs());
                big = big.max(c[i][j].abs());
            }
        }
        assert!(
            worst < 1e-6 * big.max(1.0),
            "Ṁ − 2C not skew: {worst} (scale {big})"
        );
        let mut fast = ZERO_VEC;
        r.coriolis_torque(&q, &qd, &mut fast);
        for i in 0..DOF {
            let slow: f64 = (0..DOF).map(|j| c[i][j] * qd[j]).sum();
            assert!(
                (fast[i] - slow).abs() < 1e-9 * big.max(1.0),
                "C q̇[{i}]: {} vs {slow}",
                fast[i]
            );
        }
    }
}

struct Free<'a>(&'a SpaceRobot);
impl ForwardDynamics for Free<'_> {
    fn dof(&self) -> usize {
        DOF
    }
    fn accel(&self, q: &JointVec, qd: &JointVec, u: &JointVec, qdd: &mut JointVec) {
        self.0.forward_dynamics(q, qd, u, qdd).unwrap();
    }
}

fn energy_drift(r: &SpaceRobot, dt: f64, duration: f64) -> f64 {
    let mut q = ZERO_VEC;
    q[3] = 0.4;
    q[4] = 0.8;
    q[5] = 0.02;
    q[5 + MODES] = -0.01;
    let mut qd = vec_from(&[
        0.1, -0.2, 0.3, -0.2, 0.4, 0.05, 0.0, 0.0, 0.0, 0.0, -0.03, 0.0, 0.0, 0.0, 0.0,
    ]);
    let e0 = r.energy(&q, &qd);
    let steps = (duration / dt).round() as usize;
    for _ in 0..steps {
        rk4_step(&Free(r), &mut q, &mut qd, &ZERO_VEC, dt);
    }
    (r.energy(&q, &qd) - e0).abs() / e0
}

#[test]
fn an_unforced_run_keeps_its_energy_and_the_error_falls_as_h4() {
    // The five functions hold a stiff mode (926 rad/s for one clamped arm: the clamped-free
    // second and clamped-clamped first shapes are nearly alike), so RK4 needs h ≲ 1 ms.
    let r = robot();
    let e4 = energy_drift(&r, 1e-3, 0.5);
    let e2 = energy_drift(&r, 5e-4, 0.5);
    let e1 = energy_drift(&r, 2.5e-4, 0.5);
    assert!(e2 < 1e-6, "relative energy error at 0.5 ms: {e2}");
    // fourth order: halving h divides the error by ≈ 16
    let (r1, r2) = (e4 / e2, e2 / e1);
    println!("relative energy error over 0.5 s: {e4:e} (1 ms), {e2:e} (0.5 ms), {e1:e} (0.25 ms); ratios {r1:.1}, {r2:.1}");
    assert!(
        r1 > 10.0 && r2 > 10.0,
        "error ratios {r1}, {r2} ({e4:e}, {e2:e}, {e1:e})"
    );
}

#[test]
fn with_the_modes_frozen_the_model_is_the_rigid_one() {
    let r = robot();
    let mut rng = SplitMix64::new(9, 0);
    for _ in 0..10 {
        let (mut q, mut qd) = state(&mut rng);
        for i in 5..DOF {
            q[i] = 0.0;
            qd[i] = 0.0;
        }
        let mut m = ZERO_MAT;
        r.mass_matrix(&q, &mut m);
        let qr: [f64; 5] = std::array::from_fn(|i| q[i]);
        let mr = rigid::mass_matrix(r.params(), &qr);
        for i in 0..5 {
            for j in 0..5 {
                assert!(
                    (m[i][j] - mr[i][j]).abs() < 1e-9 * mr[i][i].abs().max(1.0),
                    "M[{i}][{j}]: {} vs {}",
                    m[i][j],
                    mr[i][j]
                );
            }
        }
        // the rigid velocity terms: Ṁ_r q̇ − ½ ∂(q̇ᵀ M_r q̇)/∂q by central differences of M_r
        let mut fast = ZERO_VEC;
        r.coriolis_torque(&q, &qd, &mut fast);
        let h = 1e-6;
        let mr_at =
            |dq: &[f64; 5]| rigid::mass_matrix(r.params(), &std::array::from_fn(|i| qr[i] + dq[i]));
        let qdr: [f64; 5] = std::array::from_fn(|i| qd[i]);
        let plus = mr_at(&std::array::from_fn(|i| h * qdr[i]));
        let minus = mr_at(&std::array::from_fn(|i| -h * qdr[i]));
        for i in 0..5 {
            let mdot: f64 = (0..5)
                .map(|j| (plus[i][j] - minus[i][j]) / (2.0 * h) * qdr[j])
                .sum();
            let mut e = [0.0; 5];
            e[i] = h;
            let (p, mm) = (mr_at(&e), mr_at(&e.map(|x| -x)));
            let grad: f64 = (0..5)
                .map(|a| {
                    (0..5)
                        .map(|b| qdr[a] * (p[a][b] - mm[a][b]) / (2.0 * h) * qdr[b])
                        .sum::<f64>()
                })
                .sum();
            let want = mdot - 0.5 * grad;
            assert!(
                (fast[i] - want).abs() < 1e-5 * want.abs().max(1.0),
                "C q̇[{i}]: {} vs {want}",
                fast[i]
            );
        }
        // and the tip is eq. 57's
        let (tip, psi) = r.tip(&std::array::from_fn(|i| q[i]));
        let t = rigid::tip(r.params(), &qr);
        assert!(
            (tip[0] - t[0]).abs() < 1e-12
                && (tip[1] - t[1]).abs() < 1e-12
                && (psi - t[2]).abs() < 1e-15
        );
    }
}

#[test]
fn a_clamped_arm_s_first_two_frequencies_are_within_one_percent_above_euler_bernoulli() {
    let arm = modes::ArmIntegrals::uniform(10.0, 10.0, 1e4);
    let lam = nalgebra::SMatrix::<f64, MODES, MODES>::from_fn(|i, j| arm.lambda[i][j]);
    let k = nalgebra::SMatrix::<f64, MODES, MODES>::from_fn(|i, j| arm.stiffness[i][j]);
    let l = lam.cholesky().expect("Λ positive definite").l();
    let li = l.try_inverse().unwrap();
    let a = li * k * li.transpose();
    let mut w: Vec<f64> = a.symmetric_eigenvalues().iter().map(|x| x.sqrt()).collect();
    w.sort_by(f64::total_cmp);
    // ω_n = (β_n L)² √(EI / (ρ L⁴)), ρ = 1 kg/m, L = 10 m, EI = 1e4 N·m²
    println!("clamped arm, Rayleigh–Ritz with the five functions: ω = {w:?} rad/s");
    for (n, bl) in [
        (0usize, modes::beam_root(1, -1.0)),
        (1, modes::beam_root(2, -1.0)),
    ] {
        let want = bl * bl * (1e4f64 / (1.0 * 10f64.powi(4))).sqrt();
        println!(
            "mode {}: {} rad/s, Euler–Bernoulli {want} rad/s",
            n + 1,
            w[n]
        );
        assert!(
            w[n] >= want * (1.0 - 1e-9) && w[n] <= want * 1.01,
            "mode {}: {} vs {want}",
            n + 1,
            w[n]
        );
    }
}

#[test]
fn the_inputs_work_through_the_tip_slopes_as_eq_34_says() {
    let r = robot();
    let mut u = ZERO_VEC;
    u[3] = 1.0; // τ2
    let mut f = ZERO_VEC;
    r.generalized_force(&ZERO_VEC, &u, &mut f);
    assert_eq!(f[3], 1.0);
    for i in 0..MODES {
        assert_eq!(f[5 + i], r.arm(0).tip_slope[i]);
        assert_eq!(f[5 + MODES + i], 0.0);
    }
}

#[test]
fn an_arm_force_works_through_its_points_velocity_along_the_arms_normal() {
    // B_f(q)'s force columns against the virtual work of the point's position by central
    // differences, at a deflected, turned configuration
    let r = robot();
    let mut q = [0.0; DOF];
    for (i, v) in q.iter_mut().enumerate() {
        *v = 0.3 * ((i as f64) * 1.7).sin();
    }
    let mut b = ZERO_MAT;
    r.input_map(&q, &mut b);
    let n = r.params().stations;
    assert_eq!(r.inputs(), 5 + 2 * n);
    for arm in 0..2 {
        for i in 0..n {
            let x = r.params().arm_length[arm] * (i + 1) as f64 / n as f64;
            let (_, normal) = r.arm_point(&q, arm, x);
            for j in 0..DOF {
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[j] += h;
                qm[j] -= h;
                let (rp, _) = r.arm_point(&qp, arm, x);
                let (rm, _) = r.arm_point(&qm, arm, x);
                let want = ((rp[0] - rm[0]) * normal[0] + (rp[1] - rm[1]) * normal[1]) / (2.0 * h);
                let got = b[j][5 + arm * n + i];
                assert!(
                    (got - want).abs() < 1e-7 * want.abs().max(1.0),
                    "arm {arm} station {i} q{j}: {got} vs {want}"
                );
            }
        }
    }
}
