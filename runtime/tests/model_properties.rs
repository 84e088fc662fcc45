//! Properties every model must have, checked over seeded random states, and the PUMA 560 check
//! values of `spec/puma560.md`.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

use cadence::config::ChainSection;
use cadence::model::linalg::{is_spd, mat_vec, vec_from, JointMat, JointVec, ZERO_MAT, ZERO_VEC};
use cadence::model::*;
use cadence::rng::SplitMix64;

type AnyModel = Model;

fn chain(file: &str) -> SerialChain {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/").to_string() + file;
    let spec = ChainSection::from_file(std::path::Path::new(&path), "chain_file").unwrap();
    cadence::tasks::builders::chain(&spec, "robot").unwrap()
}

fn perturbed_puma(seed: u64) -> Puma560 {
    let mut rng = SplitMix64::new(seed, 1);
    let mut d = [0.0; AKB_UNCERTAINTY.len()];
    for (x, u) in d.iter_mut().zip(AKB_UNCERTAINTY.iter()) {
        *x = u.range * rng.symmetric();
    }
    Puma560::new(Puma560Params::default().perturbed(&d))
}

fn models() -> Vec<(&'static str, AnyModel)> {
    vec![
        (
            "double_integrator",
            Box::new(DoubleIntegrator::new(&[1.0, 2.0, 0.5])) as Model,
        ),
        ("puma560_3dof", Box::new(Puma560::default())),
        ("puma560_3dof perturbed", Box::new(perturbed_puma(3))),
        ("puma560 AKB chain", Box::new(chain("puma560-akb.toml"))),
        ("prrr chain", Box::new(chain("prrr.toml"))),
    ]
}

fn random_state(rng: &mut SplitMix64, n: usize) -> (JointVec, JointVec) {
    let mut q = ZERO_VEC;
    let mut qd = ZERO_VEC;
    for i in 0..n {
        q[i] = std::f64::consts::PI * rng.symmetric();
        qd[i] = 2.0 * rng.symmetric();
    }
    (q, qd)
}

fn assert_close(a: f64, b: f64, tol: f64, what: &str) {
    assert!((a - b).abs() <= tol, "{what}: {a} vs {b} (tol {tol})");
}

#[test]
fn puma_check_values_case_1_and_2_to_1e_6() {
    let m = Puma560::default();
    let mut mm = ZERO_MAT;
    let mut g = ZERO_VEC;
    m.mass_matrix(&ZERO_VEC, &mut mm);
    m.gravity(&ZERO_VEC, &mut g);
    let want = [
        [3.95, -0.1102, -0.134],
        [-0.1102, 6.79, 0.322],
        [-0.134, 0.322, 1.16],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert_close(mm[i][j], want[i][j], 1e-6, &format!("case 1 M[{i}][{j}]"));
        }
    }
    for (i, w) in [0.0, -36.951, 0.249].iter().enumerate() {
        assert_close(g[i], *w, 1e-6, &format!("case 1 g[{i}]"));
    }

    let q = vec_from(&[0.3, -0.5, 0.8]);
    let qd = vec_from(&[0.5, -0.4, 0.3]);
    let qdd = vec_from(&[1.0, -2.0, 0.5]);
    m.mass_matrix(&q, &mut mm);
    let want = [
        [3.851959724, -0.437932246, -0.129135111],
        [-0.437932246, 7.323712932, 0.592192692],
        [-0.129135111, 0.592192692, 1.16],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert_close(mm[i][j], want[i][j], 1e-6, &format!("case 2 M[{i}][{j}]"));
        }
    }
    m.gravity(&q, &mut g);
    for (i, w) in [0.0, -35.391397110, -2.256311758].iter().enumerate() {
        assert_close(g[i], *w, 1e-6, &format!("case 2 g[{i}]"));
    }
    let mut c = ZERO_VEC;
    m.coriolis_torque(&q, &qd, &mut c);
    for (i, w) in [-0.193770200, -0.295096972, -0.139887889]
        .iter()
        .enumerate()
    {
        assert_close(c[i], *w, 1e-6, &format!("case 2 Cq̇[{i}]"));
    }
    let mut tau = ZERO_VEC;
    m.inverse_dynamics(&q, &qd, &qdd, &mut tau);
    for (i, w) in [4.469486460, -50.475755846, -3.129720142]
        .iter()
        .enumerate()
    {
        assert_close(tau[i], *w, 1e-6, &format!("case 2 τ[{i}]"));
    }
}

#[test]
fn puma_check_values_case_3() {
    let m = Puma560::default();
    let q = vec_from(&[
        0.0,
        std::f64::consts::FRAC_PI_2,
        -std::f64::consts::FRAC_PI_2,
    ]);
    let qd = vec_from(&[0.5, -0.4, 0.3]);
    let qdd = vec_from(&[1.0, -2.0, 0.5]);
    let mut mm = ZERO_MAT;
    m.mass_matrix(&q, &mut mm);
    let want = [
        [2.570, 0.556, -0.134],
        [0.556, 6.046, -0.039],
        [-0.134, -0.039, 1.160],
    ];
    for i in 0..3 {
        for j in 0..3 {
            assert_close(mm[i][j], want[i][j], 5e-4, &format!("case 3 M[{i}][{j}]"));
        }
    }
    let mut g = ZERO_VEC;
    m.gravity(&q, &mut g);
    assert_close(g[1], 1.269, 5e-4, "case 3 g[1]");
    assert_close(g[2], 0.249, 5e-4, "case 3 g[2]");
    let mut tau = ZERO_VEC;
    m.inverse_dynamics(&q, &qd, &qdd, &mut tau);
    for (i, w) in [1.3873057, -10.2869215, 0.773758].iter().enumerate() {
        assert_close(tau[i], *w, 1e-6, &format!("case 3 τ[{i}]"));
    }
}

#[test]
fn mass_matrices_are_symmetric_positive_definite() {
    let mut rng = SplitMix64::new(11, 0);
    for (name, m) in models() {
        for _ in 0..200 {
            let (q, _) = random_state(&mut rng, m.dof());
            let mut mm = ZERO_MAT;
            m.mass_matrix(&q, &mut mm);
            assert!(
                is_spd(m.dof(), &mm, 1e-12),
                "{name}: M not SPD at {:?}",
                &q[..m.dof()]
            );
        }
    }
}

fn mass_matrix_along(m: &AnyModel, q: &JointVec, dir: &JointVec, h: f64) -> JointMat {
    let mut qp = *q;
    for i in 0..m.dof() {
        qp[i] += h * dir[i];
    }
    let mut mm = ZERO_MAT;
    m.mass_matrix(&qp, &mut mm);
    mm
}

#[test]
fn mdot_minus_2c_is_skew_symmetric() {
    let mut rng = SplitMix64::new(12, 0);
    for (name, m) in models() {
        let n = m.dof();
        for _ in 0..50 {
            let (q, qd) = random_state(&mut rng, n);
            let h = 1e-6;
            let mp = mass_matrix_along(&m, &q, &qd, h);
            let mm = mass_matrix_along(&m, &q, &qd, -h);
            let mut c = ZERO_MAT;
            m.coriolis_matrix(&q, &qd, &mut c);
            for i in 0..n {
                for j in 0..n {
                    let nij = (mp[i][j] - mm[i][j]) / (2.0 * h) - 2.0 * c[i][j];
                    let nji = (mp[j][i] - mm[j][i]) / (2.0 * h) - 2.0 * c[j][i];
                    assert!(
                        (nij + nji).abs() < 1e-5,
                        "{name}: (Ṁ−2C) not skew at [{i}][{j}]: {nij} vs {nji}"
                    );
                }
            }
        }
    }
}

#[test]
fn coriolis_torque_matches_the_christoffel_matrix_and_gravity_is_the_gradient_of_v() {
    let mut rng = SplitMix64::new(13, 0);
    for (name, m) in models() {
        let n = m.dof();
        for _ in 0..50 {
            let (q, qd) = random_state(&mut rng, n);
            let mut c = ZERO_MAT;
            let mut cq = ZERO_VEC;
            let mut cq_direct = ZERO_VEC;
            m.coriolis_matrix(&q, &qd, &mut c);
            mat_vec(n, &c, &qd, &mut cq);
            m.coriolis_torque(&q, &qd, &mut cq_direct);
            let mut g = ZERO_VEC;
            m.gravity(&q, &mut g);
            for i in 0..n {
                assert!(
                    (cq[i] - cq_direct[i]).abs() < 1e-6 * (1.0 + cq[i].abs()),
                    "{name}: Cq̇[{i}] {} vs {}",
                    cq[i],
                    cq_direct[i]
                );
                let h = 1e-6;
                let (mut qp, mut qm) = (q, q);
                qp[i] += h;
                qm[i] -= h;
                let dv = (m.potential_energy(&qp) - m.potential_energy(&qm)) / (2.0 * h);
                assert!(
                    (dv - g[i]).abs() < 1e-6 * (1.0 + g[i].abs()),
                    "{name}: g[{i}] = {} but ∂V/∂q = {dv}",
                    g[i]
                );
            }
        }
    }
}

#[test]
fn forward_dynamics_inverts_inverse_dynamics() {
    let mut rng = SplitMix64::new(14, 0);
    for (name, m) in models() {
        let n = m.dof();
        for _ in 0..100 {
            let (q, qd) = random_state(&mut rng, n);
            let mut qdd = ZERO_VEC;
            for x in qdd.iter_mut().take(n) {
                *x = 5.0 * rng.symmetric();
            }
            let mut tau = ZERO_VEC;
            m.inverse_dynamics(&q, &qd, &qdd, &mut tau);
            let mut back = ZERO_VEC;
            m.forward_dynamics(&q, &qd, &tau, &mut back).unwrap();
            for i in 0..n {
                assert!(
                    (back[i] - qdd[i]).abs() < 1e-9 * (1.0 + qdd[i].abs()),
                    "{name}: q̈[{i}] {} vs {}",
                    back[i],
                    qdd[i]
                );
            }
        }
    }
}

struct Free<'a>(&'a AnyModel);
impl ForwardDynamics for Free<'_> {
    fn dof(&self) -> usize {
        self.0.dof()
    }
    fn accel(&self, q: &JointVec, qd: &JointVec, tau: &JointVec, qdd: &mut JointVec) {
        self.0.forward_dynamics(q, qd, tau, qdd).unwrap();
    }
}

#[test]
fn energy_is_conserved_without_torque_or_friction() {
    let mut rng = SplitMix64::new(15, 0);
    for (name, m) in models() {
        let n = m.dof();
        let (mut q, mut qd) = random_state(&mut rng, n);
        for x in qd.iter_mut().take(n) {
            *x *= 0.5;
        }
        let e0 = m.energy(&q, &qd);
        let scale = e0.abs().max(1.0);
        let mut worst: f64 = 0.0;
        for _ in 0..10_000 {
            rk4_step(&Free(&m), &mut q, &mut qd, &ZERO_VEC, 1e-3);
            worst = worst.max((m.energy(&q, &qd) - e0).abs() / scale);
        }
        assert!(
            worst <= 1e-6,
            "{name}: relative energy drift {worst:e} over 10 s"
        );
    }
}

#[test]
fn crba_mass_matrix_equals_rnea_columns() {
    let mut rng = SplitMix64::new(16, 0);
    for file in ["puma560-akb.toml", "prrr.toml"] {
        let c = chain(file);
        let n = c.dof();
        for _ in 0..50 {
            let (q, _) = random_state(&mut rng, n);
            let mut mm = ZERO_MAT;
            c.crba(&q, &mut mm);
            for j in 0..n {
                let mut e = ZERO_VEC;
                e[j] = 1.0;
                let mut col = ZERO_VEC;
                c.rnea(&q, &ZERO_VEC, &e, false, &mut col);
                for i in 0..n {
                    assert!(
                        (col[i] - mm[i][j]).abs() < 1e-12,
                        "{file}: M[{i}][{j}] CRBA {} vs RNEA {}",
                        mm[i][j],
                        col[i]
                    );
                }
            }
        }
    }
}

#[test]
fn the_prrr_arm_feels_gravity_only_on_its_lift() {
    let c = chain("prrr.toml");
    assert_eq!(c.dof(), 4);
    let mut rng = SplitMix64::new(17, 0);
    for _ in 0..20 {
        let (q, _) = random_state(&mut rng, 4);
        let mut g = ZERO_VEC;
        c.gravity(&q, &mut g);
        assert_close(g[0], (1.0 + 1.2 + 1.0 + 0.6) * 9.81, 1e-9, "G[0]");
        for (i, gi) in g.iter().enumerate().take(4).skip(1) {
            assert_close(*gi, 0.0, 1e-12, &format!("G[{i}]"));
        }
    }
}

/// The AKB link data through the generic chain against the AKB closed form: the same structure
/// (which entries depend on which joints, and how) with a small residual from the abbreviation
/// (dropped terms and rounded constants). Measured residuals are printed with `--nocapture`.
#[test]
fn the_akb_chain_agrees_with_the_closed_form_in_structure() {
    // M and g of the 3-DOF PUMA depend on q2 and q3 only (joint 1 turns about gravity): a
    // 61 × 61 grid of both over [−π, π] covers them. The figures of docs/models.md are these.
    let closed = Puma560::default();
    let c = chain("puma560-akb.toml");
    let (mut worst_g, mut per_entry) = (0.0f64, [[0.0f64; 3]; 3]);
    let (mut m11_closed, mut m11_chain) = ((f64::INFINITY, 0.0f64), (f64::INFINITY, 0.0f64));
    let steps = 61;
    for i2 in 0..steps {
        for i3 in 0..steps {
            let at = |i: usize| {
                -std::f64::consts::PI + std::f64::consts::TAU * i as f64 / (steps - 1) as f64
            };
            let mut q = ZERO_VEC;
            (q[1], q[2]) = (at(i2), at(i3));
            let (mut a, mut b) = (ZERO_MAT, ZERO_MAT);
            closed.mass_matrix(&q, &mut a);
            c.mass_matrix(&q, &mut b);
            let (mut ga, mut gb) = (ZERO_VEC, ZERO_VEC);
            closed.gravity(&q, &mut ga);
            c.gravity(&q, &mut gb);
            for i in 0..3 {
                for j in 0..3 {
                    per_entry[i][j] = per_entry[i][j].max((a[i][j] - b[i][j]).abs());
                }
                worst_g = worst_g.max((ga[i] - gb[i]).abs());
            }
            m11_closed = (m11_closed.0.min(a[0][0]), m11_closed.1.max(a[0][0]));
            m11_chain = (m11_chain.0.min(b[0][0]), m11_chain.1.max(b[0][0]));
        }
    }
    let off_m11 = (0..9)
        .filter(|k| *k != 0)
        .map(|k| per_entry[k / 3][k % 3])
        .fold(0.0, f64::max);
    println!(
        "AKB chain vs closed form on a {steps}x{steps} grid of q2, q3 in [-pi, pi]: \
         max |dm11| = {:.4} kg m^2, every other M entry within {off_m11:.4} kg m^2, \
         max |dg_i| = {worst_g:.4} N m; m11 ranges {:.3}..{:.3} (closed form), \
         {:.3}..{:.3} (chain); per entry {per_entry:.4?}",
        per_entry[0][0], m11_closed.0, m11_closed.1, m11_chain.0, m11_chain.1
    );
    // Measured: Δm11 0.3750, the rest within 0.038 kg·m², g within 0.078 N·m; m11 2.570–4.994
    // (closed form) and 2.693–5.343 (chain). AKB's composite I1 (1.43) and the dropped I10/I11
    // terms are not the link table's Izz1 + link 2–3 contributions. See docs/models.md.
    assert!(
        (0.37..0.38).contains(&per_entry[0][0]),
        "m11 residual {}",
        per_entry[0][0]
    );
    assert!(off_m11 < 0.05, "{off_m11}");
    assert!(worst_g < 0.1, "g residual {worst_g}");
    assert!((2.56..2.58).contains(&m11_closed.0) && (4.98..5.0).contains(&m11_closed.1));
    assert!((2.68..2.70).contains(&m11_chain.0) && (5.33..5.35).contains(&m11_chain.1));
}
