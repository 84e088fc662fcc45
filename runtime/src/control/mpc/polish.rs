//! Active-set refinement ("polishing") of Clarabel's answer to one joint's problem.
//!
//! An interior-point method stops at a duality gap of its tolerance: u₀ is then off the optimum
//! by about the square root of it (1e-4 rad/s² at tolerance 1e-6 where the terminal cone is
//! active). The optimum itself is the solution of a small system once the active constraints
//! are known, and Clarabel's slacks and duals name them (a row is active where its dual
//! exceeds its slack). With them, Newton's method on the KKT conditions
//!
//! ```text
//! P U + q + Σ_a λ_a a_a + μ Gᵀ r = 0,   a_aᵀ U = b_a,   ½ (‖r‖² − ρ) = 0,   r = c + G U
//! ```
//!
//! (`r` the terminal error Lᵀ e_N, the last equation only when the cone is active) converges
//! in one to three steps from Clarabel's point. The result is accepted only if it is a KKT
//! point of the convex problem: every constraint kept, every multiplier non-negative, the
//! residual at rounding level. Then it is the unique optimum; otherwise Clarabel's answer
//! stands. Allocation-free: the buffers are sized at setup.

use super::{keeps, JointMpc};

/// Newton steps at most.
const MAX_STEPS: usize = 8;
/// Relative tolerance of the acceptance checks (feasibility, multiplier signs, residual).
const ACCEPT: f64 = 1e-9;

/// Buffers of the refinement, sized for a horizon at setup.
#[derive(Debug, Clone, Default)]
pub(super) struct Workspace {
    /// Linear rows taken as active.
    active: Vec<usize>,
    /// KKT matrix (k × k, row-major, k = N + active + cone).
    kkt: Vec<f64>,
    /// Residual, then the Newton step.
    rhs: Vec<f64>,
    /// Iterate: U, then λ per active row, then μ.
    y: Vec<f64>,
}

impl Workspace {
    pub(super) fn new(n: usize) -> Self {
        // At most N independent active rows plus the cone: more is degenerate, not refined.
        let k = 2 * n + 1;
        Workspace {
            active: Vec::with_capacity(6 * n),
            kkt: vec![0.0; k * k],
            rhs: vec![0.0; k],
            y: vec![0.0; k],
        }
    }
}

impl JointMpc {
    /// Coefficient j of linear row i of `a_iᵀ U ≤ b_i` (rows: +I, −I, +S_u, −S_u).
    fn row(&self, i: usize, j: usize) -> f64 {
        let n = self.n;
        match i / n {
            0 => f64::from(u8::from(i == j)),
            1 => -f64::from(u8::from(i - n == j)),
            2 | 3 => self.su[(i - 2 * n) * n + j],
            _ => -self.su[(i - 4 * n) * n + j],
        }
    }

    /// Row `k` (0: q_N, 1: q̇_N) of G = Lᵀ S_u,N, column j.
    fn g(&self, k: usize, j: usize) -> f64 {
        let n = self.n;
        self.lt[k][0] * self.su[(2 * (n - 1)) * n + j]
            + self.lt[k][1] * self.su[(2 * (n - 1) + 1) * n + j]
    }

    /// Refine Clarabel's solution (in `self.solver.solution`) for the data in `q_buf` and
    /// `b_buf`; on success the optimum's inputs are in `out` and `true` is returned.
    pub(super) fn polish(&mut self, out: &mut [f64]) -> bool {
        let n = self.n;
        let m = 6 * n;
        let sol = &self.solver.solution;
        if sol.x.len() < n || sol.s.len() < m + 3 || sol.z.len() < m + 3 {
            return false;
        }
        let mut ws = std::mem::take(&mut self.polish);
        ws.active.clear();
        for i in 0..m {
            if sol.s[i] < sol.z[i] {
                ws.active.push(i);
            }
        }
        let rho = self.bounds.rho;
        let (s0, z0) = (sol.s[m], sol.z[m]);
        let cone = s0 - sol.s[m + 1].hypot(sol.s[m + 2]) < z0;
        let na = ws.active.len();
        let k = n + na + usize::from(cone);
        let ok = k <= ws.rhs.len() && {
            ws.y[..n].copy_from_slice(&sol.x[..n]);
            for (a, &i) in ws.active.iter().enumerate() {
                ws.y[n + a] = sol.z[i];
            }
            if cone {
                // z = κ (‖w‖, −w) on the boundary, and μ Gᵀ r stands for −Gᵀ z_w: μ = κ.
                ws.y[n + na] = z0 / rho.sqrt();
            }
            self.newton(&mut ws, k, cone) && self.accept(&mut ws, cone)
        };
        if ok {
            out[..n].copy_from_slice(&ws.y[..n]);
        }
        self.polish = ws;
        ok
    }

    /// The terminal error r = c + G U for the iterate's U.
    fn terminal_error(&self, u: &[f64]) -> [f64; 2] {
        let m = 6 * self.n;
        let mut r = [self.b_buf[m + 1], self.b_buf[m + 2]];
        for (j, uj) in u.iter().enumerate().take(self.n) {
            r[0] += self.g(0, j) * uj;
            r[1] += self.g(1, j) * uj;
        }
        r
    }

    /// The KKT residual at `ws.y` into `ws.rhs` (negated: the Newton right-hand side); its
    /// largest magnitude.
    fn residual(&self, ws: &mut Workspace, cone: bool) -> f64 {
        let n = self.n;
        let na = ws.active.len();
        let r = self.terminal_error(&ws.y[..n]);
        let mu = if cone { ws.y[n + na] } else { 0.0 };
        let mut worst: f64 = 0.0;
        for i in 0..n {
            let mut f = self.q_buf[i];
            for j in 0..n {
                f += self.p_dense[i * n + j] * ws.y[j];
            }
            for (a, &row) in ws.active.iter().enumerate() {
                f += ws.y[n + a] * self.row(row, i);
            }
            f += mu * (self.g(0, i) * r[0] + self.g(1, i) * r[1]);
            ws.rhs[i] = -f;
            worst = worst.max(f.abs());
        }
        for (a, &row) in ws.active.iter().enumerate() {
            let mut f = -self.b_buf[row];
            for j in 0..n {
                f += self.row(row, j) * ws.y[j];
            }
            ws.rhs[n + a] = -f;
            worst = worst.max(f.abs());
        }
        if cone {
            let f = 0.5 * (r[0] * r[0] + r[1] * r[1] - self.bounds.rho);
            ws.rhs[n + na] = -f;
            worst = worst.max(f.abs());
        }
        worst
    }

    /// Newton's method on the KKT system of size `k`; false if a step found it singular.
    fn newton(&self, ws: &mut Workspace, k: usize, cone: bool) -> bool {
        let n = self.n;
        let na = ws.active.len();
        for _ in 0..MAX_STEPS {
            self.residual(ws, cone);
            let r = self.terminal_error(&ws.y[..n]);
            let mu = if cone { ws.y[n + na] } else { 0.0 };
            ws.kkt[..k * k].fill(0.0);
            for i in 0..n {
                for j in 0..n {
                    let ggt = self.g(0, i) * self.g(0, j) + self.g(1, i) * self.g(1, j);
                    ws.kkt[i * k + j] = self.p_dense[i * n + j] + mu * ggt;
                }
                for (a, &row) in ws.active.iter().enumerate() {
                    let v = self.row(row, i);
                    ws.kkt[i * k + n + a] = v;
                    ws.kkt[(n + a) * k + i] = v;
                }
                if cone {
                    let v = self.g(0, i) * r[0] + self.g(1, i) * r[1];
                    ws.kkt[i * k + n + na] = v;
                    ws.kkt[(n + na) * k + i] = v;
                }
            }
            if !solve_in_place(&mut ws.kkt[..k * k], &mut ws.rhs[..k], k) {
                return false;
            }
            let mut step: f64 = 0.0;
            let mut size: f64 = 1.0;
            for i in 0..k {
                ws.y[i] += ws.rhs[i];
                step = step.max(ws.rhs[i].abs());
                size = size.max(ws.y[i].abs());
            }
            if step <= 1e-15 * size {
                break;
            }
        }
        true
    }

    /// Whether `ws.y` is a KKT point of the convex problem: stationary, every constraint
    /// kept, every multiplier non-negative.
    fn accept(&self, ws: &mut Workspace, cone: bool) -> bool {
        let n = self.n;
        let na = ws.active.len();
        let scale = 1.0 + self.q_buf[..n].iter().fold(0.0f64, |a, v| a.max(v.abs()));
        if !keeps(self.residual(ws, cone), ACCEPT * scale) {
            return false;
        }
        let u = &ws.y[..n];
        for i in 0..6 * n {
            let mut a = 0.0;
            for (j, uj) in u.iter().enumerate() {
                a += self.row(i, j) * uj;
            }
            let b = self.b_buf[i];
            if !keeps(a, b + ACCEPT * (1.0 + b.abs())) {
                return false;
            }
        }
        let r = self.terminal_error(u);
        let rho = self.bounds.rho;
        if !keeps(r[0] * r[0] + r[1] * r[1], rho * (1.0 + ACCEPT)) {
            return false;
        }
        let multipliers = &ws.y[n..n + na + usize::from(cone)];
        let big = 1.0 + multipliers.iter().fold(0.0f64, |a, v| a.max(v.abs()));
        multipliers.iter().all(|l| *l >= -ACCEPT * big)
    }
}

/// Solve `a x = b` (k × k, row-major) in place by Gaussian elimination with partial pivoting;
/// `b` becomes x. False if a pivot is negligible (the active set is degenerate).
fn solve_in_place(a: &mut [f64], b: &mut [f64], k: usize) -> bool {
    let norm = a.iter().fold(0.0f64, |m, v| m.max(v.abs()));
    for c in 0..k {
        let (mut p, mut best) = (c, a[c * k + c].abs());
        for r in c + 1..k {
            let v = a[r * k + c].abs();
            if v > best {
                (p, best) = (r, v);
            }
        }
        if !(best.is_finite() && best > 1e-13 * norm) {
            return false;
        }
        if p != c {
            for j in 0..k {
                a.swap(c * k + j, p * k + j);
            }
            b.swap(c, p);
        }
        let d = a[c * k + c];
        for r in c + 1..k {
            let f = a[r * k + c] / d;
            if f != 0.0 {
                for j in c..k {
                    a[r * k + j] -= f * a[c * k + j];
                }
                b[r] -= f * b[c];
            }
        }
    }
    for c in (0..k).rev() {
        let mut s = b[c];
        for j in c + 1..k {
            s -= a[c * k + j] * b[j];
        }
        b[c] = s / a[c * k + c];
    }
    true
}

#[cfg(test)]
mod tests {
    use super::solve_in_place;

    #[test]
    fn gaussian_elimination_solves_a_pivoting_system_and_refuses_a_singular_one() {
        // Needs a row swap: the first pivot is 0.
        let mut a = [0.0, 2.0, 1.0, 1.0, 1.0, 0.0, 2.0, 0.0, 3.0];
        let x = [1.0, -2.0, 0.5];
        let mut b = [2.0 * x[1] + x[2], x[0] + x[1], 2.0 * x[0] + 3.0 * x[2]];
        assert!(solve_in_place(&mut a, &mut b, 3));
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14, "{b:?}");
        }
        let mut s = [1.0, 2.0, 2.0, 4.0];
        let mut r = [1.0, 2.0];
        assert!(!solve_in_place(&mut s, &mut r, 2));
    }
}
