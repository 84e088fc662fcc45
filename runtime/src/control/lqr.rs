//! Discrete LQ for the sampled double integrator `x_{k+1} = Ã x_k + B̃ u_k`,
//! `Ã = [[1, T], [0, 1]]`, `B̃ = [T²/2, T]`: the Riccati solution Π, the gain K, and the
//! terminal level ρ of the MPC's terminal set `‖e‖²_Π ≤ ρ`.

use nalgebra::{Matrix2, RowVector2, Vector2};

/// Why the Riccati iteration failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum RiccatiError {
    /// Weights not positive (Q ⪰ 0 diagonal and R > 0 are required).
    #[error("LQ weights invalid: q = [{q_pos}, {q_vel}], r = {r}")]
    Weights {
        /// Position weight.
        q_pos: f64,
        /// Velocity weight.
        q_vel: f64,
        /// Input weight.
        r: f64,
    },
    /// No convergence within the iteration bound.
    #[error(
        "Riccati iteration did not converge in {iterations} iterations (residual {residual:e})"
    )]
    NoConvergence {
        /// Iterations run.
        iterations: usize,
        /// Last change.
        residual: f64,
    },
}

/// The LQ design for one joint.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LqDesign {
    /// Sampling period T, s.
    pub period: f64,
    /// Ã.
    pub a: Matrix2<f64>,
    /// B̃.
    pub b: Vector2<f64>,
    /// Stabilising solution of the discrete algebraic Riccati equation.
    pub pi: Matrix2<f64>,
    /// LQ gain: u = −K e.
    pub k: RowVector2<f64>,
    /// The state weight Q = diag(q_pos, q_vel).
    pub q_diag: [f64; 2],
}

impl LqDesign {
    /// Solve the DARE `Π = Q + ÃᵀΠÃ − ÃᵀΠB̃ (R + B̃ᵀΠB̃)⁻¹ B̃ᵀΠÃ` by fixed-point iteration
    /// from Π = Q (converges monotonically for a stabilisable, detectable pair).
    pub fn double_integrator(
        period: f64,
        q_pos: f64,
        q_vel: f64,
        r: f64,
    ) -> Result<Self, RiccatiError> {
        if !(q_pos >= 0.0 && q_vel >= 0.0 && q_pos + q_vel > 0.0 && r > 0.0 && period > 0.0) {
            return Err(RiccatiError::Weights { q_pos, q_vel, r });
        }
        let t = period;
        let a = Matrix2::new(1.0, t, 0.0, 1.0);
        let b = Vector2::new(0.5 * t * t, t);
        let q = Matrix2::new(q_pos, 0.0, 0.0, q_vel);
        let mut pi = q;
        let mut residual = f64::INFINITY;
        for it in 0..100_000 {
            let bt_pi = b.transpose() * pi;
            let s = r + (bt_pi * b)[(0, 0)];
            let next = q + a.transpose() * pi * a - a.transpose() * pi * b * (bt_pi * a) / s;
            residual = (next - pi).abs().max() / (1.0 + next.abs().max());
            pi = next;
            if residual < 1e-15 {
                let k = (b.transpose() * pi * a) / (r + (b.transpose() * pi * b)[(0, 0)]);
                return Ok(LqDesign {
                    period,
                    a,
                    b,
                    pi,
                    k,
                    q_diag: [q_pos, q_vel],
                });
            }
            let _ = it;
        }
        Err(RiccatiError::NoConvergence {
            iterations: 100_000,
            residual,
        })
    }

    /// Lower-triangular L with Π = L Lᵀ (for the SOC form ‖Lᵀ e‖ ≤ √ρ).
    pub fn pi_cholesky(&self) -> Matrix2<f64> {
        let l11 = self.pi[(0, 0)].sqrt();
        let l21 = self.pi[(1, 0)] / l11;
        let l22 = (self.pi[(1, 1)] - l21 * l21).max(0.0).sqrt();
        Matrix2::new(l11, 0.0, l21, l22)
    }

    /// The largest ρ such that on `{e : eᵀ Π e ≤ ρ}` the LQ law `u = u_ref − K e` keeps
    /// |u| ≤ `input_bound` and the state within `q_margin`, `qd_margin` of the reference, given
    /// the reference itself uses at most `u_ref_max` of the input. The set is invariant under
    /// the LQ closed loop (Π is its Lyapunov matrix), so the terminal law keeps every
    /// constraint from there on. On the ellipse, max |cᵀe| = √(ρ cᵀΠ⁻¹c), so each bound m on
    /// cᵀe gives ρ ≤ m² / (cᵀΠ⁻¹c).
    pub fn terminal_level(
        &self,
        input_bound: f64,
        u_ref_max: f64,
        q_margin: f64,
        qd_margin: f64,
    ) -> TerminalLevel {
        let inv = self.pi.try_inverse().unwrap_or_else(Matrix2::zeros);
        let u_margin = (input_bound - u_ref_max).max(0.0);
        let by_input = u_margin * u_margin / (self.k * inv * self.k.transpose())[(0, 0)];
        let by_q = q_margin.max(0.0).powi(2) / inv[(0, 0)];
        let by_qd = qd_margin.max(0.0).powi(2) / inv[(1, 1)];
        TerminalLevel {
            rho: by_input.min(by_q).min(by_qd),
            by_input,
            by_q,
            by_qd,
        }
    }
}

/// The terminal level and which constraint set it.
#[derive(Debug, Clone, Copy, PartialEq, serde::Serialize)]
pub struct TerminalLevel {
    /// ρ: the minimum of the three.
    pub rho: f64,
    /// The level the input bound allows.
    pub by_input: f64,
    /// The level the position bound allows.
    pub by_q: f64,
    /// The level the velocity bound allows.
    pub by_qd: f64,
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn riccati_and_gain_match_the_seed_check_values() {
        let d = LqDesign::double_integrator(0.02, 100.0, 100.0, 0.1).unwrap();
        let want = [[5213.41, 165.83], [165.83, 221.25]];
        for i in 0..2 {
            for j in 0..2 {
                assert!(
                    (d.pi[(i, j)] - want[i][j]).abs() <= 0.1,
                    "Π[{i}][{j}] = {}",
                    d.pi[(i, j)]
                );
            }
        }
        assert!((d.k[0] - 22.94).abs() <= 0.01, "K = {}", d.k);
        assert!((d.k[1] - 23.92).abs() <= 0.01, "K = {}", d.k);
        // Π solves the DARE.
        let (a, b) = (d.a, d.b);
        let q = Matrix2::new(100.0, 0.0, 0.0, 100.0);
        let s = 0.1 + (b.transpose() * d.pi * b)[(0, 0)];
        let rhs = q + a.transpose() * d.pi * a
            - a.transpose() * d.pi * b * (b.transpose() * d.pi * a) / s;
        assert!((rhs - d.pi).abs().max() < 1e-8);
        let l = d.pi_cholesky();
        assert!((l * l.transpose() - d.pi).abs().max() < 1e-9);
    }

    #[test]
    fn the_closed_loop_is_stable_and_the_terminal_set_keeps_its_constraints() {
        let d = LqDesign::double_integrator(0.02, 100.0, 100.0, 0.1).unwrap();
        let acl = d.a - d.b * d.k;
        let eig = acl.complex_eigenvalues();
        assert!(eig.iter().all(|z| z.norm() < 1.0), "{eig:?}");
        let lvl = d.terminal_level(265.0, 5.0, 1.0, 3.0);
        assert!(lvl.rho > 0.0 && lvl.rho == lvl.by_input.min(lvl.by_q).min(lvl.by_qd));
        // Walk the boundary of the ellipse: every point satisfies the bounds, and the LQ law
        // keeps the state inside the ellipse.
        let l = d.pi_cholesky();
        let linv = l.try_inverse().unwrap();
        for k in 0..360 {
            let th = (k as f64).to_radians();
            // e with eᵀΠe = ρ: e = L⁻ᵀ √ρ (cos, sin).
            let e = linv.transpose() * Vector2::new(th.cos(), th.sin()) * lvl.rho.sqrt();
            assert!(((e.transpose() * d.pi * e)[(0, 0)] - lvl.rho).abs() < 1e-6 * lvl.rho);
            let u = -(d.k * e)[(0, 0)];
            assert!(u.abs() <= 260.0 + 1e-9, "u = {u}");
            assert!(e[0].abs() <= 1.0 + 1e-9 && e[1].abs() <= 3.0 + 1e-9);
            let next = acl * e;
            assert!((next.transpose() * d.pi * next)[(0, 0)] <= lvl.rho);
        }
    }

    #[test]
    fn bad_weights_are_rejected() {
        assert!(matches!(
            LqDesign::double_integrator(0.02, 100.0, 100.0, 0.0),
            Err(RiccatiError::Weights { .. })
        ));
        assert!(matches!(
            LqDesign::double_integrator(0.02, -1.0, 100.0, 0.1),
            Err(RiccatiError::Weights { .. })
        ));
    }
}
