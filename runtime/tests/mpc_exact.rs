//! The MPC's fast paths are exact. On every MPC cycle of the default scenario and of a scenario
//! whose constraints are active (`seed000-fast-quintic.toml`), against a tight Clarabel solve
//! (Clarabel on every problem at 1e-12, or at the tightest tolerance at which it reports
//! Solved, equilibration and iterative refinement on, no refinement of ours):
//! - the plan keeps every constraint and its cost is no higher than the tight solve's, judged
//!   here from the plan itself (predicted states, references, Q, Π, R);
//! - u₀ is within 1e-6 rad/s² of the tight solve's wherever Clarabel solves at 1e-12, and
//!   within Clarabel's own accuracy (about √tolerance) on the few cycles with an active bound
//!   where it stops short of 1e-12; Clarabel's u₀ converges to ours as its tolerance tightens;
//! - the closed loop's tracking does not move beyond that.

// Joint loops index several per-joint arrays at once, as the equations do.
#![allow(clippy::needless_range_loop)]

use cadence::config::{Scenario, SolverSection};
use cadence::control::lqr::LqDesign;
use cadence::tasks::SlowTask;
use cadence::wire::{JointState, Plan};

fn scenario(name: &str) -> Scenario {
    Scenario::load(
        &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config")).join(name),
    )
    .unwrap()
}

fn with_solver(s: &Scenario, solver: SolverSection) -> Scenario {
    let mut s = s.clone();
    s.slow.mpc.as_mut().unwrap().solver = solver;
    s
}

/// Clarabel alone on every problem, at `tolerance`, with its own accuracy aids on.
fn clarabel(tolerance: f64) -> SolverSection {
    SolverSection {
        tolerance,
        max_iter: 200,
        time_limit_ms: f64::INFINITY,
        equilibrate: true,
        iterative_refinement: true,
        unconstrained_shortcut: false,
        polish: false,
    }
}

/// The states the closed loop visits at the MPC's instants (every `slow_ratio`-th tick).
fn mpc_instants(s: &Scenario) -> Vec<JointState> {
    let mut states = Vec::new();
    cadence::sim::simulate_observed(s, &cadence::experiments::catalog(), |st| states.push(*st))
        .unwrap();
    states
        .into_iter()
        .step_by(s.slow_ratio() as usize)
        .collect()
}

/// The plan's cost for joint `j`: Σ_{k=1}^{N−1} ‖e_k‖²_Q + ‖e_N‖²_Π + R Σ_k (u_k − u_ref,k)².
fn cost(p: &Plan, j: usize, lq: &LqDesign, r: f64) -> f64 {
    let n = p.steps as usize;
    let e = |k: usize| (p.q[k][j] - p.q_ref[k][j], p.qd[k][j] - p.qd_ref[k][j]);
    let mut c = 0.0;
    for k in 1..n {
        let (a, b) = e(k);
        c += lq.q_diag[0] * a * a + lq.q_diag[1] * b * b;
    }
    let (a, b) = e(n);
    c += lq.pi[(0, 0)] * a * a + 2.0 * lq.pi[(0, 1)] * a * b + lq.pi[(1, 1)] * b * b;
    for k in 0..n {
        let d = p.u[k][j] - p.u_ref[k][j];
        c += r * d * d;
    }
    c
}

/// Whether the plan keeps joint `j`'s bounds and terminal set (to 1e-9, relative).
fn feasible(p: &Plan, j: usize, s: &Scenario, lq: &LqDesign, rho: f64) -> bool {
    feasible_within(p, j, s, lq, rho, 1e-9)
}

fn feasible_within(p: &Plan, j: usize, s: &Scenario, lq: &LqDesign, rho: f64, tol: f64) -> bool {
    let n = p.steps as usize;
    let c = s.constraints.as_ref().unwrap();
    let u_max = cadence::config::rules::mpc_input_bound(s, j);
    let inputs = (0..n).all(|k| p.u[k][j].abs() <= u_max * (1.0 + tol));
    let states = (1..=n).all(|k| {
        p.q[k][j].abs() <= c.q_max[j] * (1.0 + tol) && p.qd[k][j].abs() <= c.qd_max[j] * (1.0 + tol)
    });
    let (a, b) = (p.q[n][j] - p.q_ref[n][j], p.qd[n][j] - p.qd_ref[n][j]);
    let level = lq.pi[(0, 0)] * a * a + 2.0 * lq.pi[(0, 1)] * a * b + lq.pi[(1, 1)] * b * b;
    inputs && states && level <= rho * (1.0 + tol)
}

/// What one scenario's comparison found.
struct Compared {
    /// Per reference tolerance, tightest first: (tolerance, cycles it was the reference of,
    /// largest |Δu₀| over those cycles and every joint).
    levels: Vec<(f64, u64, f64)>,
    /// Largest |Δu₀| over every cycle.
    worst: f64,
    /// Largest |Δu₀| on the cycles where every joint took the unconstrained path.
    worst_unconstrained: f64,
    unconstrained: u64,
    solves: u64,
}

impl Compared {
    /// The row of `tolerance`.
    fn at(&self, tolerance: f64) -> (u64, f64) {
        self.levels
            .iter()
            .find(|l| l.0 == tolerance)
            .map_or((0, 0.0), |l| (l.1, l.2))
    }
}

/// Compare the shipped MPC with Clarabel alone on every MPC cycle of `file`. The reference of
/// a cycle is the tightest of `tolerances` (tightest first) at which Clarabel reports every
/// joint Solved: near the edge of double precision it sometimes stops short, and then the
/// next one is the tight solve there.
fn compare(file: &str, tolerances: &[f64]) -> Compared {
    let s = scenario(file);
    let at = mpc_instants(&s);
    let mpc = s.slow.mpc.as_ref().unwrap();
    let t = s.slow.plan_step_ns() as f64 * 1e-9;
    let lq =
        LqDesign::double_integrator(t, mpc.q_weight[0], mpc.q_weight[1], mpc.r_weight).unwrap();
    let catalog = cadence::experiments::catalog();
    let setup = cadence::tasks::Setup::new(&s, &catalog).unwrap();
    let mut fast = SlowTask::new(&setup).unwrap();
    let mut references: Vec<SlowTask> = tolerances
        .iter()
        .map(|&tol| {
            let tight = with_solver(&s, clarabel(tol));
            SlowTask::new(&cadence::tasks::Setup::new(&tight, &catalog).unwrap()).unwrap()
        })
        .collect();
    let rho: Vec<f64> = fast
        .mpc_report()
        .unwrap()
        .terminal_level
        .iter()
        .map(|l| l.rho)
        .collect();
    let mut p = Box::<Plan>::default();
    let mut plans: Vec<Box<Plan>> = tolerances.iter().map(|_| Box::default()).collect();
    let mut levels: Vec<(f64, u64, f64)> = tolerances.iter().map(|&t| (t, 0, 0.0)).collect();
    let (mut worst, mut worst_unconstrained): (f64, f64) = (0.0, 0.0);
    let mut reference_infeasible = 0;
    let fallback = cadence::wire::plan_status::FALLBACK;
    for st in &at {
        fast.step(st, &mut p);
        for (task, plan) in references.iter_mut().zip(plans.iter_mut()) {
            task.step(st, plan);
        }
        let tick = st.header.tick;
        // the tightest solved reference, or the loosest one (whose fallback must then agree)
        let level = plans
            .iter()
            .position(|r| r.status & fallback == 0)
            .unwrap_or(plans.len() - 1);
        let r = &plans[level];
        assert_eq!(
            p.status & fallback,
            r.status & fallback,
            "{file}: tick {tick}: the fallback differs"
        );
        levels[level].1 += 1;
        for j in 0..s.robot.dof {
            let d = (p.u[0][j] - r.u[0][j]).abs();
            worst = worst.max(d);
            levels[level].2 = levels[level].2.max(d);
            if p.iterations == 0 {
                worst_unconstrained = worst_unconstrained.max(d);
            }
            if p.status & fallback != 0 {
                continue;
            }
            assert!(
                feasible(&p, j, &s, &lq, rho[j]),
                "{file}: tick {tick} joint {j}: the plan leaves its constraints"
            );
            let (ours, theirs) = (
                cost(&p, j, &lq, mpc.r_weight),
                cost(r, j, &lq, mpc.r_weight),
            );
            // An interior-point answer may leave a constraint by its tolerance and so cost
            // less than the optimum: the costs compare only where the tight solve is feasible.
            if !feasible_within(r, j, &s, &lq, rho[j], 1e-12) {
                reference_infeasible += 1;
                continue;
            }
            assert!(
                ours <= theirs * (1.0 + 1e-12) + 1e-12,
                "{file}: tick {tick} joint {j}: cost {ours:e} above the tight solve's {theirs:e}"
            );
        }
    }
    let m = fast.mpc_report().unwrap();
    assert_eq!(m.solves, at.len() as u64 * s.robot.dof as u64);
    assert_eq!(m.unconstrained_solves + m.interior_point_solves, m.solves);
    assert_eq!(
        m.polished_solves, m.interior_point_solves,
        "{file}: every Clarabel answer of a solved problem is refined"
    );
    let rows: Vec<String> = levels
        .iter()
        .map(|(t, n, w)| format!("at {t:e}: {n} cycles, max |Δu0| {w:e}"))
        .collect();
    eprintln!(
        "{file}: {} cycles, {} joint solves: {} unconstrained, {} Clarabel ({} polished); against Clarabel {}; unconstrained cycles max |Δu0| {worst_unconstrained:e}; {reference_infeasible} reference plans outside a constraint by > 1e-12",
        at.len(),
        m.solves,
        m.unconstrained_solves,
        m.interior_point_solves,
        m.polished_solves,
        rows.join("; ")
    );
    Compared {
        levels,
        worst,
        worst_unconstrained,
        unconstrained: m.unconstrained_solves,
        solves: m.solves,
    }
}

#[test]
fn the_first_move_equals_a_tight_clarabel_solve_on_every_cycle_of_the_default_scenario() {
    let c = compare("default.toml", &[1e-12, 1e-10]);
    assert!(c.worst <= 1e-6, "max |Δu0| = {:e} rad/s²", c.worst);
    // Seed 000's arm tracks well inside its bounds: the shortcut answers almost every solve.
    assert!(
        c.unconstrained * 10 >= c.solves * 9,
        "{} of {} joint solves unconstrained",
        c.unconstrained,
        c.solves
    );
}

#[test]
fn with_the_constraints_active_the_first_move_equals_the_tightest_clarabel_solve() {
    let c = compare("seed000-fast-quintic.toml", &[1e-12, 1e-11, 1e-10]);
    // The scenario must exercise Clarabel, or it tests nothing.
    let interior = c.solves - c.unconstrained;
    assert!(
        interior * 5 >= c.solves,
        "only {interior} of {} joint solves needed Clarabel",
        c.solves
    );
    assert!(c.worst_unconstrained <= 1e-6, "{:e}", c.worst_unconstrained);
    // Where Clarabel solves at 1e-12, u0 agrees to 1e-6 (measured 6.3e-7 on 43 of 51 cycles).
    let (n12, w12) = c.at(1e-12);
    assert!(w12 <= 1e-6, "max |Δu0| against Clarabel at 1e-12: {w12:e}");
    assert!(
        n12 * 4 >= c.levels.iter().map(|l| l.1).sum::<u64>() * 3,
        "{n12} cycles solved at 1e-12"
    );
    // Where it stops short of 1e-12, its answer at 1e-11 is within its own accuracy there: an
    // interior point's u0 on an active bound is off by about √tolerance (measured 3.4e-6).
    let (_, w11) = c.at(1e-11);
    assert!(w11 <= 5e-6, "max |Δu0| against Clarabel at 1e-11: {w11:e}");
    assert_eq!(c.at(1e-10).0, 0, "every cycle solves at 1e-11 or tighter");
}

#[test]
fn clarabel_converges_to_the_refined_first_move_as_its_tolerance_tightens() {
    // measured: 8.5e-4, 9.5e-5, 9.5e-6 rad/s² at 1e-6, 1e-8, 1e-10: √tolerance
    let w = |tol: f64| compare("seed000-fast-quintic.toml", &[tol]).worst;
    let (c6, c8, c10) = (w(1e-6), w(1e-8), w(1e-10));
    assert!(
        c6 > c8 && c8 > c10 && c10 <= 2e-5,
        "max |Δu0| at 1e-6, 1e-8, 1e-10: {c6:e} {c8:e} {c10:e}"
    );
}

#[test]
fn the_shortcut_leaves_the_closed_loop_s_tracking_where_clarabel_puts_it() {
    for file in ["default.toml", "seed000-fast-quintic.toml"] {
        let s = scenario(file);
        let mut off = s.slow.mpc.as_ref().unwrap().solver;
        off.unconstrained_shortcut = false;
        let a = cadence::sim::simulate(&s, &cadence::experiments::catalog()).unwrap();
        let b = cadence::sim::simulate(&with_solver(&s, off), &cadence::experiments::catalog())
            .unwrap();
        for j in 0..s.robot.dof {
            let (x, y) = (a.tracking.rms_error[j], b.tracking.rms_error[j]);
            assert!(
                (x - y).abs() <= 1e-6 * (1.0 + y.abs()),
                "{file}: joint {j}: RMS error {x:e} with the shortcut, {y:e} without"
            );
        }
    }
}
