//! Constrained linear MPC for one joint of the decoupled double integrator, as a condensed QP
//! with a second-order-cone terminal set, solved by a persistent Clarabel solver.
//!
//! Decision: the inputs `U = [u_0 … u_{N−1}]`. Prediction `X = S_x x_0 + S_u U`. Cost
//! `Σ_{k=1}^{N−1} ‖e_k‖²_Q + ‖e_N‖²_Π + R Σ_{k=0}^{N−1} (u_k − u_ref,k)²`, `e = x − x_ref`
//! (the cost on u is taken on its deviation from the reference acceleration: a reference that
//! moves costs nothing to follow). Constraints: `|u_k| ≤ ū`, `|q_k| ≤ q̄`, `|q̇_k| ≤ q̄̇` for
//! k = 1..N, and `‖Lᵀ e_N‖ ≤ √ρ` (Π = L Lᵀ) as a 3-dimensional second-order cone.
//!
//! P and A never change; each solve only rewrites q and b (`update_q` / `update_b`, presolve
//! off), so setup (factorisation structure, allocations) happens once.
//!
//! The unconstrained shortcut: the cost is a strictly convex quadratic, so its unconstrained
//! minimiser `U* = −P⁻¹ q` (P⁻¹ computed once at setup) is the optimum of the constrained
//! problem whenever it satisfies every constraint, the cone included. Each solve first forms
//! U*, rolls it out and checks the bounds and the terminal set; only when one is violated does
//! Clarabel (the solver of record) run. Clarabel 0.11 has no warm start, so that path starts
//! cold, and its answer is then refined on its active set ([`polish`]) to the optimum itself.
//! The shortcut allocates nothing; a Clarabel solve allocates one table of its timers.

mod condensed;
mod polish;

use super::lqr::LqDesign;
use clarabel::algebra::CscMatrix;
use clarabel::solver::{DefaultSettings, DefaultSolver, IPSolver, SolverStatus, SupportedConeT};

/// Most horizon steps of one joint's problem (a plan carries at most
/// [`crate::dims::MAX_PLAN_STEPS`]; longer horizons are for studies of the solver's cost).
pub const MAX_HORIZON: usize = 64;

/// The solver settings of the MPC: one plain struct; `Default` is what was measured (see
/// docs/seed-000.md).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSolverSettings {
    /// Absolute and relative gap and feasibility tolerance.
    pub tolerance: f64,
    /// Iteration bound.
    pub max_iter: u32,
    /// Time bound per solve, ms (infinite: none, so a result never depends on speed).
    pub time_limit_ms: f64,
    /// Ruiz equilibration.
    pub equilibrate: bool,
    /// Iterative refinement of the KKT solves.
    pub iterative_refinement: bool,
    /// Try the unconstrained minimiser first and call Clarabel only when it violates a
    /// constraint (off: Clarabel solves every problem).
    pub unconstrained_shortcut: bool,
    /// Refine Clarabel's answer on its active set to the optimum (see [`polish`]).
    pub polish: bool,
}

impl Default for MpcSolverSettings {
    fn default() -> Self {
        MpcSolverSettings {
            tolerance: 1e-6,
            max_iter: 50,
            time_limit_ms: 5.0,
            equilibrate: false,
            iterative_refinement: false,
            unconstrained_shortcut: true,
            polish: true,
        }
    }
}

/// Which way a solve found its plan.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum SolvePath {
    /// The unconstrained minimiser satisfied every constraint: it is the optimum.
    Unconstrained,
    /// Clarabel's interior-point method, refined on its active set to a verified KKT point.
    Polished,
    /// Clarabel's interior-point answer as it stands (the refinement did not verify).
    InteriorPoint,
}

/// Bounds of one joint's problem.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointBounds {
    /// |u| ≤ this (the MPC's share of the acceleration budget), rad/s².
    pub u_max: f64,
    /// |q| ≤ this, rad.
    pub q_max: f64,
    /// |q̇| ≤ this, rad/s.
    pub qd_max: f64,
    /// Terminal level ρ.
    pub rho: f64,
}

/// How a solve ended.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord)]
pub enum MpcStatus {
    /// Clarabel: Solved.
    Solved,
    /// Solved to reduced accuracy (treated as a failure: fallback).
    AlmostSolved,
    /// Infeasible (primal or dual, full or reduced accuracy).
    Infeasible,
    /// Iteration bound.
    MaxIterations,
    /// Time bound.
    MaxTime,
    /// Numerical trouble or no progress.
    NumericalError,
}

impl MpcStatus {
    /// Every status, for counters.
    pub const ALL: [MpcStatus; 6] = [
        MpcStatus::Solved,
        MpcStatus::AlmostSolved,
        MpcStatus::Infeasible,
        MpcStatus::MaxIterations,
        MpcStatus::MaxTime,
        MpcStatus::NumericalError,
    ];

    /// Report name.
    pub fn name(self) -> &'static str {
        match self {
            MpcStatus::Solved => "solved",
            MpcStatus::AlmostSolved => "almost_solved",
            MpcStatus::Infeasible => "infeasible",
            MpcStatus::MaxIterations => "max_iterations",
            MpcStatus::MaxTime => "max_time",
            MpcStatus::NumericalError => "numerical_error",
        }
    }

    fn from_clarabel(s: SolverStatus) -> Self {
        match s {
            SolverStatus::Solved => MpcStatus::Solved,
            SolverStatus::AlmostSolved => MpcStatus::AlmostSolved,
            SolverStatus::PrimalInfeasible
            | SolverStatus::DualInfeasible
            | SolverStatus::AlmostPrimalInfeasible
            | SolverStatus::AlmostDualInfeasible => MpcStatus::Infeasible,
            SolverStatus::MaxIterations => MpcStatus::MaxIterations,
            SolverStatus::MaxTime => MpcStatus::MaxTime,
            _ => MpcStatus::NumericalError,
        }
    }
}

/// Errors setting up a joint's MPC.
#[derive(Debug, thiserror::Error)]
pub enum MpcSetupError {
    /// Horizon out of range.
    #[error("MPC horizon {0} must be in 1..={MAX_HORIZON}")]
    Horizon(usize),
    /// A bound is not positive.
    #[error("MPC bound {field} = {value} must be > 0")]
    Bound {
        /// Which.
        field: &'static str,
        /// Value.
        value: f64,
    },
    /// Clarabel refused the problem.
    #[error("Clarabel setup failed: {0}")]
    Solver(String),
}

/// One solve's result: the planned inputs and predicted states (`steps + 1`).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct MpcSolution {
    /// Planned inputs u_0..u_{N−1}.
    pub u: [f64; MAX_HORIZON],
    /// Predicted positions q_0..q_N.
    pub q: [f64; MAX_HORIZON + 1],
    /// Predicted velocities.
    pub qd: [f64; MAX_HORIZON + 1],
    /// How the solve ended.
    pub status: MpcStatus,
    /// The plan is the saturated terminal law, not the QP's solution.
    pub fallback: bool,
    /// Interior-point iterations (0 on the unconstrained path).
    pub iterations: u32,
    /// Which way the plan was found.
    pub path: SolvePath,
}

impl MpcSolution {
    /// A plan of zeros, to be filled, found by `path`.
    fn blank(status: MpcStatus, fallback: bool, iterations: u32, path: SolvePath) -> Self {
        MpcSolution {
            u: [0.0; MAX_HORIZON],
            q: [0.0; MAX_HORIZON + 1],
            qd: [0.0; MAX_HORIZON + 1],
            status,
            fallback,
            iterations,
            path,
        }
    }
}

/// The MPC of one joint with its persistent solver.
pub struct JointMpc {
    n: usize,
    lq: LqDesign,
    bounds: JointBounds,
    r: f64,
    /// Suᵀ W (N × 2N, row-major).
    sutw: Vec<f64>,
    /// Lᵀ (2×2).
    lt: [[f64; 2]; 2],
    /// P⁻¹ (N × N, row-major), when the shortcut is on.
    p_inv: Option<Vec<f64>>,
    /// P (N × N, row-major).
    p_dense: Vec<f64>,
    refine: bool,
    /// S_u (2N × N, row-major: q_1, q̇_1, …, q_N, q̇_N).
    su: Vec<f64>,
    polish: polish::Workspace,
    q_buf: Vec<f64>,
    b_buf: Vec<f64>,
    solver: DefaultSolver<f64>,
}

impl core::fmt::Debug for JointMpc {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("JointMpc")
            .field("n", &self.n)
            .field("bounds", &self.bounds)
            .finish_non_exhaustive()
    }
}

impl JointMpc {
    /// Set up the problem for horizon `n`, weights (Q = diag(q_pos, q_vel), R) through `lq`,
    /// bounds, and solver settings.
    pub fn new(
        n: usize,
        lq: LqDesign,
        r: f64,
        bounds: JointBounds,
        settings: &MpcSolverSettings,
    ) -> Result<Self, MpcSetupError> {
        if n == 0 || n > MAX_HORIZON {
            return Err(MpcSetupError::Horizon(n));
        }
        for (field, value) in [
            ("u_max", bounds.u_max),
            ("q_max", bounds.q_max),
            ("qd_max", bounds.qd_max),
            ("rho", bounds.rho),
        ] {
            if !(value.is_finite() && value > 0.0) {
                return Err(MpcSetupError::Bound { field, value });
            }
        }
        let su = condensed::prediction(n, lq.period);
        let sutw = condensed::weighted_prediction(n, &su, &lq);
        let p = condensed::hessian(n, &su, &sutw, r);
        let mut p_dense = vec![0.0; n * n];
        for ((&r, &c), &v) in p.rows.iter().zip(&p.cols).zip(&p.vals) {
            p_dense[r * n + c] = v;
            p_dense[c * n + r] = v;
        }
        let p_inv = if settings.unconstrained_shortcut {
            Some(inverse_of_upper(n, &p.rows, &p.cols, &p.vals)?)
        } else {
            None
        };
        let p = CscMatrix::new_from_triplets(n, n, p.rows, p.cols, p.vals);
        let l = lq.pi_cholesky();
        let lt = [[l[(0, 0)], l[(1, 0)]], [l[(0, 1)], l[(1, 1)]]];
        let m = condensed::constraint_rows(n);
        let a = condensed::constraints(n, &su, &lt);
        let a = CscMatrix::new_from_triplets(m, n, a.rows, a.cols, a.vals);
        let cones = [
            SupportedConeT::NonnegativeConeT(6 * n),
            SupportedConeT::SecondOrderConeT(3),
        ];
        let q0 = vec![0.0; n];
        let b0 = vec![0.0; m];
        let mut solver = DefaultSolver::new(&p, &q0, &a, &b0, &cones, clarabel_settings(settings))
            .map_err(|e| MpcSetupError::Solver(e.to_string()))?;
        // One solve at setup (at rest on the reference, every bound slack): Clarabel's first
        // solve builds its timer tree, which is setup, not a control cycle's work.
        if solver.update_b(&condensed::at_rest(n, &bounds)).is_ok() {
            solver.solve();
        }
        Ok(JointMpc {
            n,
            lq,
            bounds,
            r,
            sutw,
            lt,
            p_inv,
            p_dense,
            refine: settings.polish,
            su,
            polish: polish::Workspace::new(n),
            q_buf: q0,
            b_buf: b0,
            solver,
        })
    }

    /// Horizon.
    pub fn horizon(&self) -> usize {
        self.n
    }

    /// Bounds.
    pub fn bounds(&self) -> &JointBounds {
        &self.bounds
    }

    /// The LQ design behind the terminal cost and law.
    pub fn lq(&self) -> &LqDesign {
        &self.lq
    }

    /// Solve from state (q0, q̇0) for the reference `q_ref[0..=N]`, `qd_ref[0..=N]`,
    /// `u_ref[0..N]`. A failed solve (any status but Solved) returns the saturated terminal law's
    /// plan, flagged. Allocation-free.
    pub fn solve(
        &mut self,
        q0: f64,
        qd0: f64,
        q_ref: &[f64],
        qd_ref: &[f64],
        u_ref: &[f64],
    ) -> MpcSolution {
        let n = self.n;
        let t = self.lq.period;
        // Free response S_x x0 and the error it leaves, per step k = 1..N.
        let free = |k: usize| (q0 + k as f64 * t * qd0, qd0);
        for i in 0..n {
            let mut s = 0.0;
            for k in 1..=n {
                let (fq, fqd) = free(k);
                s += self.sutw[i * 2 * n + 2 * (k - 1)] * (fq - q_ref[k])
                    + self.sutw[i * 2 * n + 2 * (k - 1) + 1] * (fqd - qd_ref[k]);
            }
            self.q_buf[i] = 2.0 * s - 2.0 * self.r * u_ref[i];
        }
        if let Some(sol) = self.unconstrained(q0, qd0, q_ref, qd_ref) {
            return sol;
        }
        let bd = self.bounds;
        for k in 0..n {
            self.b_buf[k] = bd.u_max;
            self.b_buf[n + k] = bd.u_max;
        }
        for k in 1..=n {
            let (fq, fqd) = free(k);
            let (rq, rqd) = (2 * (k - 1), 2 * (k - 1) + 1);
            self.b_buf[2 * n + rq] = bd.q_max - fq;
            self.b_buf[2 * n + rqd] = bd.qd_max - fqd;
            self.b_buf[4 * n + rq] = bd.q_max + fq;
            self.b_buf[4 * n + rqd] = bd.qd_max + fqd;
        }
        let (fq, fqd) = free(n);
        let (eq, eqd) = (fq - q_ref[n], fqd - qd_ref[n]);
        self.b_buf[6 * n] = bd.rho.sqrt();
        self.b_buf[6 * n + 1] = self.lt[0][0] * eq + self.lt[0][1] * eqd;
        self.b_buf[6 * n + 2] = self.lt[1][0] * eq + self.lt[1][1] * eqd;
        let updated = self
            .solver
            .update_q(&self.q_buf)
            .and_then(|_| self.solver.update_b(&self.b_buf));
        let status = if updated.is_ok() {
            self.solver.solve();
            MpcStatus::from_clarabel(self.solver.solution.status)
        } else {
            MpcStatus::NumericalError
        };
        let iterations = self.solver.solution.iterations;
        let finite = self.solver.solution.x.iter().all(|x| x.is_finite());
        if status == MpcStatus::Solved && finite {
            let mut sol = MpcSolution::blank(status, false, iterations, SolvePath::Polished);
            if !(self.refine && self.polish(&mut sol.u)) {
                sol.path = SolvePath::InteriorPoint;
                sol.u[..n].copy_from_slice(&self.solver.solution.x[..n]);
            }
            self.rollout(q0, qd0, &mut sol);
            sol
        } else {
            let mut sol = self.terminal_law_plan(q0, qd0, q_ref, qd_ref, u_ref);
            sol.status = status;
            sol.iterations = iterations;
            sol
        }
    }

    /// The unconstrained minimiser `U* = −P⁻¹ q` as the plan, if it satisfies every constraint
    /// (then it is the constrained optimum); `None` when the shortcut is off or a constraint
    /// is violated. Reads `q_buf`.
    fn unconstrained(
        &self,
        q0: f64,
        qd0: f64,
        q_ref: &[f64],
        qd_ref: &[f64],
    ) -> Option<MpcSolution> {
        let p_inv = self.p_inv.as_ref()?;
        let n = self.n;
        let bd = self.bounds;
        let mut sol = MpcSolution::blank(MpcStatus::Solved, false, 0, SolvePath::Unconstrained);
        for (i, u) in sol.u[..n].iter_mut().enumerate() {
            let row = &p_inv[i * n..(i + 1) * n];
            *u = -row.iter().zip(&self.q_buf).map(|(a, b)| a * b).sum::<f64>();
            if !keeps(u.abs(), bd.u_max) {
                return None;
            }
        }
        self.rollout(q0, qd0, &mut sol);
        for k in 1..=n {
            if !(keeps(sol.q[k].abs(), bd.q_max) && keeps(sol.qd[k].abs(), bd.qd_max)) {
                return None;
            }
        }
        let (eq, eqd) = (sol.q[n] - q_ref[n], sol.qd[n] - qd_ref[n]);
        let c0 = self.lt[0][0] * eq + self.lt[0][1] * eqd;
        let c1 = self.lt[1][0] * eq + self.lt[1][1] * eqd;
        // ‖Lᵀ e_N‖ ≤ √ρ, compared squared.
        if !keeps(c0 * c0 + c1 * c1, bd.rho) {
            return None;
        }
        Some(sol)
    }

    fn rollout(&self, q0: f64, qd0: f64, sol: &mut MpcSolution) {
        let t = self.lq.period;
        sol.q[0] = q0;
        sol.qd[0] = qd0;
        for k in 0..self.n {
            let u = sol.u[k];
            sol.q[k + 1] = sol.q[k] + t * sol.qd[k] + 0.5 * t * t * u;
            sol.qd[k + 1] = sol.qd[k] + t * u;
        }
    }

    /// The saturated terminal law `u = sat(u_ref − K e)` rolled out over the horizon.
    pub fn terminal_law_plan(
        &self,
        q0: f64,
        qd0: f64,
        q_ref: &[f64],
        qd_ref: &[f64],
        u_ref: &[f64],
    ) -> MpcSolution {
        let t = self.lq.period;
        let mut sol = MpcSolution::blank(MpcStatus::Solved, true, 0, SolvePath::InteriorPoint);
        sol.q[0] = q0;
        sol.qd[0] = qd0;
        for k in 0..self.n {
            let u = terminal_law(
                &self.lq,
                self.bounds.u_max,
                sol.q[k] - q_ref[k],
                sol.qd[k] - qd_ref[k],
                u_ref[k],
            );
            sol.u[k] = u;
            sol.q[k + 1] = sol.q[k] + t * sol.qd[k] + 0.5 * t * t * u;
            sol.qd[k + 1] = sol.qd[k] + t * u;
        }
        sol
    }
}

/// The saturated terminal law κ_f: `u = clamp(u_ref − K e, ±u_max)`.
#[inline]
pub fn terminal_law(lq: &LqDesign, u_max: f64, e_q: f64, e_qd: f64, u_ref: f64) -> f64 {
    (u_ref - lq.k[0] * e_q - lq.k[1] * e_qd).clamp(-u_max, u_max)
}

/// `x ≤ bound`, false for a NaN (a bound check that a NaN fails).
#[inline]
fn keeps(x: f64, bound: f64) -> bool {
    x <= bound
}

/// Clarabel's settings from the MPC's: presolve and zero-dropping off, so that P and A keep
/// their structure and every solve only rewrites q and b.
fn clarabel_settings(settings: &MpcSolverSettings) -> DefaultSettings<f64> {
    DefaultSettings::<f64> {
        verbose: false,
        presolve_enable: false,
        input_sparse_dropzeros: false,
        equilibrate_enable: settings.equilibrate,
        iterative_refinement_enable: settings.iterative_refinement,
        tol_gap_abs: settings.tolerance,
        tol_gap_rel: settings.tolerance,
        tol_feas: settings.tolerance,
        max_iter: settings.max_iter,
        time_limit: settings.time_limit_ms * 1e-3,
        ..Default::default()
    }
}

/// The inverse of the symmetric positive definite matrix given by its upper triangle as
/// triplets (row, column, value), row-major N × N. Setup only.
fn inverse_of_upper(
    n: usize,
    rows: &[usize],
    cols: &[usize],
    vals: &[f64],
) -> Result<Vec<f64>, MpcSetupError> {
    let mut m = nalgebra::DMatrix::<f64>::zeros(n, n);
    for ((&r, &c), &v) in rows.iter().zip(cols).zip(vals) {
        m[(r, c)] = v;
        m[(c, r)] = v;
    }
    let chol = m.cholesky().ok_or_else(|| {
        MpcSetupError::Solver("the cost's Hessian P is not positive definite".into())
    })?;
    let inv = chol.inverse();
    Ok((0..n * n).map(|k| inv[(k / n, k % n)]).collect())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn mpc() -> JointMpc {
        let lq = LqDesign::double_integrator(0.02, 100.0, 100.0, 0.1).unwrap();
        let lvl = lq.terminal_level(125.0, 0.0, 1.83, 2.0);
        JointMpc::new(
            10,
            lq,
            0.1,
            JointBounds {
                u_max: 125.0,
                q_max: 1.83,
                qd_max: 2.0,
                rho: lvl.rho,
            },
            &MpcSolverSettings {
                time_limit_ms: f64::INFINITY,
                ..Default::default()
            },
        )
        .unwrap()
    }

    #[test]
    fn with_constraints_inactive_the_first_move_is_the_lq_law() {
        let mut m = mpc();
        let zeros = [0.0; 11];
        for (q0, qd0) in [(0.01, 0.0), (-0.02, 0.05), (0.0, -0.1)] {
            let sol = m.solve(q0, qd0, &zeros, &zeros, &zeros);
            assert_eq!(
                sol.status,
                MpcStatus::Solved,
                "{}",
                m.solver.solution.solve_time
            );
            assert!(!sol.fallback);
            let lq = m.lq();
            let u_lq = -(lq.k[0] * q0 + lq.k[1] * qd0);
            assert!(
                (sol.u[0] - u_lq).abs() < 1e-4 * (1.0 + u_lq.abs()),
                "u0 {} vs −K e0 {u_lq}",
                sol.u[0]
            );
        }
    }

    #[test]
    fn the_prediction_keeps_every_constraint_on_random_feasible_states() {
        let mut m = mpc();
        let mut rng = crate::rng::SplitMix64::new(5, 0);
        let b = *m.bounds();
        let mut solved = 0;
        for _ in 0..200 {
            // A reference at rest somewhere inside the bounds, the arm near it.
            let r = 1.2 * rng.symmetric();
            let q0 = (r + 0.3 * rng.symmetric()).clamp(-1.8, 1.8);
            let qd0 = 1.5 * rng.symmetric();
            let q_ref = [r; 11];
            let zeros = [0.0; 11];
            let sol = m.solve(q0, qd0, &q_ref, &zeros, &zeros);
            for k in 0..10 {
                assert!(sol.u[k].abs() <= b.u_max + 1e-6, "u[{k}] = {}", sol.u[k]);
            }
            if !sol.fallback {
                solved += 1;
                let lq = *m.lq();
                for k in 1..=10 {
                    assert!(
                        sol.q[k].abs() <= b.q_max + 1e-6 && sol.qd[k].abs() <= b.qd_max + 1e-6,
                        "state {k}: {} {}",
                        sol.q[k],
                        sol.qd[k]
                    );
                }
                let e = nalgebra::Vector2::new(sol.q[10] - r, sol.qd[10]);
                let level = (e.transpose() * lq.pi * e)[(0, 0)];
                assert!(
                    level <= b.rho * (1.0 + 1e-5) + 1e-9,
                    "terminal level {level} > ρ {}",
                    b.rho
                );
            }
        }
        assert!(solved > 150, "only {solved} of 200 solved");
    }

    #[test]
    fn an_infeasible_problem_falls_back_to_the_saturated_terminal_law() {
        let mut m = mpc();
        let zeros = [0.0; 11];
        // Beyond the position bound and racing outward: no input keeps the state bounds.
        let sol = m.solve(1.82, 2.0, &zeros, &zeros, &zeros);
        assert!(sol.fallback);
        assert_ne!(sol.status, MpcStatus::Solved);
        for k in 0..10 {
            assert!(sol.u[k].abs() <= 125.0);
        }
        let lq = *m.lq();
        assert_eq!(sol.u[0], terminal_law(&lq, 125.0, 1.82, 2.0, 0.0));
        assert!(
            sol.u[0] < -80.0,
            "the law pushes back toward the reference: {}",
            sol.u[0]
        );
    }
}
