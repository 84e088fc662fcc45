//! Seed 003's printed dynamics against the PRRR chain built from its table (RNEA/CRBA), and the
//! closed form we derived for the same lumped-mass arm: which entries the seed got right.
//! docs/seed-003.md lists the outcome; these tests keep it true.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

use cadence::config::ChainSection;
use cadence::model::linalg::{vec_from, ZERO_MAT, ZERO_VEC};
use cadence::model::{Manipulator, SerialChain};
use cadence::rng::SplitMix64;

fn prrr() -> SerialChain {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/robots/prrr.toml");
    let spec = ChainSection::from_file(std::path::Path::new(path), "robot.chain_file").unwrap();
    cadence::tasks::builders::chain(&spec, "robot").unwrap()
}

/// The seed's D(q) as printed (rows/columns d1, θ1, θ2, θ3; c2 = cos θ2, c3 = cos θ3,
/// c23 = cos(θ2 + θ3)), its 5-column first row read as [1, 0, 0, 0].
fn seed_d(t2: f64, t3: f64) -> [[f64; 4]; 4] {
    let (c2, c3, c23) = (t2.cos(), t3.cos(), (t2 + t3).cos());
    let d11 = 1.408 * c2 + 0.24 * c3 + 0.24 * c23 + 1.5735;
    let d12 = 0.96 * c2 + 0.4 * c3 + 0.12 * c23 + 1.1255;
    let d13 = 0.12 * c3 + 0.12 * c23 + 0.1125;
    let d22 = 0.24 * c3 + 0.8695;
    let d23 = 0.12 * c3 + 0.1125;
    [
        [1.0, 0.0, 0.0, 0.0],
        [0.0, d11, d12, d13],
        [0.0, d12, d22, d23],
        [0.0, d13, d23, 0.1125],
    ]
}

/// Our derivation for the same arm (masses m1..m4 = 1, 1.2, 1, 0.6 kg; centres 0.4, 0.4,
/// 0.25 m from each revolute joint; I = 0.256, 0.213, 0.05 kg·m² about the centres).
fn derived_d(t2: f64, t3: f64) -> [[f64; 4]; 4] {
    let (c2, c3, c23) = (t2.cos(), t3.cos(), (t2 + t3).cos());
    let d11 = 2.3165 + 1.408 * c2 + 0.24 * c3 + 0.24 * c23;
    let d12 = 0.8445 + 0.704 * c2 + 0.24 * c3 + 0.12 * c23;
    let d13 = 0.0875 + 0.12 * c3 + 0.12 * c23;
    let d22 = 0.8445 + 0.24 * c3;
    let d23 = 0.0875 + 0.12 * c3;
    [
        [3.8, 0.0, 0.0, 0.0],
        [0.0, d11, d12, d13],
        [0.0, d12, d22, d23],
        [0.0, d13, d23, 0.0875],
    ]
}

#[test]
fn the_chain_equals_our_derivation_exactly() {
    let c = prrr();
    let mut rng = SplitMix64::new(30, 0);
    for _ in 0..200 {
        let q = [
            0.5 * rng.symmetric(),
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
        ];
        let mut m = ZERO_MAT;
        c.mass_matrix(&vec_from(&q), &mut m);
        let d = derived_d(q[2], q[3]);
        for i in 0..4 {
            for j in 0..4 {
                assert!(
                    (m[i][j] - d[i][j]).abs() < 1e-12,
                    "M[{i}][{j}] = {} vs derived {}",
                    m[i][j],
                    d[i][j]
                );
            }
        }
        let mut g = ZERO_VEC;
        c.gravity(&vec_from(&q), &mut g);
        assert!((g[0] - 3.8 * 9.81).abs() < 1e-12 && g[1..4].iter().all(|x| x.abs() < 1e-12));
    }
}

/// Entry by entry: where the seed's D agrees with the chain and where it does not.
#[test]
fn the_seed_d_is_right_in_its_trigonometric_terms_of_d11_and_the_d13_c23_term_and_wrong_elsewhere()
{
    let c = prrr();
    let mut rng = SplitMix64::new(31, 0);
    let mut worst = [[0.0f64; 4]; 4];
    for _ in 0..200 {
        let q = [
            0.0,
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
        ];
        let mut m = ZERO_MAT;
        c.mass_matrix(&vec_from(&q), &mut m);
        let s = seed_d(q[2], q[3]);
        for i in 0..4 {
            for j in 0..4 {
                worst[i][j] = worst[i][j].max((m[i][j] - s[i][j]).abs());
            }
        }
    }
    // D_{d1 d1}: the seed has m1 alone; the whole arm rides the lift, so it is Σm = 3.8.
    assert!((worst[0][0] - 2.8).abs() < 1e-12);
    // The lift does not couple to the planar joints: zeros agree.
    for k in 1..4 {
        assert!(worst[0][k] < 1e-12 && worst[k][0] < 1e-12);
    }
    // D11: right trigonometric terms, constant 1.5735 instead of 2.3165 (a constant offset).
    assert!((worst[1][1] - 0.743).abs() < 1e-9, "{}", worst[1][1]);
    // D22, D33 and D13, D23: constant offsets only (0.025 each; 0.1125 uses m3 where m4 sits).
    for (i, j) in [(2, 2), (3, 3), (1, 3), (2, 3)] {
        assert!(
            (worst[i][j] - 0.025).abs() < 1e-9,
            "D[{i}][{j}] {}",
            worst[i][j]
        );
    }
    // D12: wrong c2 and c3 coefficients and constant (0.96, 0.4, 1.1255 instead of 0.704, 0.24,
    // 0.8445): an error that varies with the configuration, up to 0.281 + 0.256 + 0.16.
    assert!(worst[1][2] > 0.5, "{}", worst[1][2]);
    // The seed's D is not even the Hessian of its own kinetic energy: its C uses 0.704 sin θ2
    // in the θ1 row, the coefficient of our D12, not its printed 0.96.
}

/// Our Christoffel matrix C(q, q̇) of the arm's revolute block (rows/columns θ1..θ3; the lift
/// couples to nothing). Indices as in the doc's table.
fn derived_c(t2: f64, t3: f64, w: [f64; 3]) -> [[f64; 3]; 3] {
    let (s2, s3, s23) = (t2.sin(), t3.sin(), (t2 + t3).sin());
    let a = 0.704 * s2 + 0.12 * s23;
    let b = 0.12 * s3 + 0.12 * s23;
    let c = 0.12 * s3;
    [
        [
            -a * w[1] - b * w[2],
            -a * w[0] - a * w[1] - b * w[2],
            -b * w[0] - b * w[1] - b * w[2],
        ],
        [
            a * w[0] - c * w[2],
            -c * w[2],
            -c * w[0] - c * w[1] - c * w[2],
        ],
        [b * w[0] + c * w[1], c * w[0] + c * w[1], 0.0],
    ]
}

#[test]
fn our_christoffel_matrix_is_the_chains() {
    let ch = prrr();
    let mut rng = SplitMix64::new(32, 0);
    for _ in 0..100 {
        let q = [
            0.3 * rng.symmetric(),
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
            3.0 * rng.symmetric(),
        ];
        let qd = [
            0.5 * rng.symmetric(),
            2.0 * rng.symmetric(),
            2.0 * rng.symmetric(),
            2.0 * rng.symmetric(),
        ];
        let mut c = ZERO_MAT;
        ch.coriolis_matrix(&vec_from(&q), &vec_from(&qd), &mut c);
        let d = derived_c(q[2], q[3], [qd[1], qd[2], qd[3]]);
        for i in 0..3 {
            for j in 0..3 {
                assert!(
                    (c[i + 1][j + 1] - d[i][j]).abs() < 1e-7,
                    "C[{i}][{j}] chain {} vs derived {}",
                    c[i + 1][j + 1],
                    d[i][j]
                );
            }
            assert!(c[0][i + 1].abs() < 1e-7 && c[i + 1][0].abs() < 1e-7);
        }
    }
}

/// Scenario `name` closed in one process in lockstep: the same trajectory as the processes
/// give, bit for bit (`tests/multiprocess`'s identity test holds that for every scenario).
fn closed(name: &str) -> cadence::sim::SimOutcome {
    let path = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name);
    let s = cadence::config::Scenario::load(&path).unwrap();
    cadence::sim::simulate(&s, &cadence::experiments::catalog()).unwrap()
}

#[test]
fn the_seed_003_scenarios_do_what_the_seed_says() {
    // Computed-torque PID on the sinusoids: joint 3 starts 0.3 rad off and converges.
    let r = closed("prrr-pid.toml");
    for j in 0..4 {
        let fin = r.tracking.final_error[j].abs();
        assert!(fin < 1e-3, "prrr-pid joint {j} final error {fin}");
    }
    assert!(
        r.tracking.max_abs_error[2] >= 0.29,
        "joint 3 started 0.3 rad away"
    );
    // The quintic planner's move, followed closely.
    let r = closed("prrr-quintic.toml");
    for j in 0..4 {
        assert!(r.tracking.max_abs_error[j] < 1e-4, "{:?}", r.tracking);
    }
    assert!((r.final_q[3] - std::f64::consts::FRAC_PI_2).abs() < 1e-4);
    // Open loop: the energy books close to integration accuracy, friction included.
    let e = closed("prrr-open-loop.toml").energy;
    assert!(!e.disturbance_active);
    assert!(e.friction_loss > 0.1, "{e:?}");
    assert!(e.relative_residual < 1e-9, "{e:?}");
    // ISM + MPC on this arm from config alone: accurate, every constraint kept, every solve
    // solved.
    let r = closed("prrr-mpc-ism.toml");
    let v = &r.violations;
    assert!(
        v.q.iter().chain(&v.qd).chain(&v.v).all(|n| *n == 0),
        "{v:?}"
    );
    assert_eq!(r.mpc.as_ref().map(|m| m.fallback_plans), Some(0));
    for j in 0..4 {
        assert!(r.tracking.rms_error[j] < 5e-3, "{:?}", r.tracking);
    }
}
