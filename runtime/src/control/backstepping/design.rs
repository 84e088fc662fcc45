//! The recursive backstepping design on a chain with flat output `y`, as linear algebra on
//! the derivatives of `y`.
//!
//! Error coordinates `e_1 = y` and, step by step,
//! `e_{k+1} = (ė_k + κ_k e_k + σ_{k−1} e_{k−1}) / σ_k` (σ₀ = 0), so that
//! `ė_k = −σ_{k−1} e_{k−1} − κ_k e_k + σ_k e_{k+1}`; the last step asks
//! `ė_8 = −σ_7 e_7 − κ_8 e_8`. With `V = ½ Σ e_k²` each step leaves
//! `V̇_k = −Σ_{j≤k} κ_j e_j² + σ_k e_k e_{k+1}` and the last `V̇ = −Σ κ_k e_k²`.
//! The report's design is κ = σ = 1 (`V(t) = V(0) e^{−2t}` exactly).
//!
//! Because every `e_k` is `ė_{k−1}` plus earlier errors, each is a fixed linear combination of
//! `y, ẏ, …, y⁽ᵏ⁻¹⁾`: `e = T Y` with `T` lower triangular, computed once here; the last step is
//! the closed-loop equation `y⁽⁸⁾ = −a · Y`. The law only needs `Y` at the current state.

use super::chain::{ORDERS, STATES};
use crate::ad::Scalar;

/// Per-step gains: damping `κ_k` (k = 1..8) and coupling scales `σ_k` (k = 1..7).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct BacksteppingGains {
    /// κ_1..κ_8 (> 0).
    pub kappa: [f64; STATES],
    /// σ_1..σ_7 (> 0).
    pub sigma: [f64; STATES - 1],
}

impl BacksteppingGains {
    /// The report's gains: every κ and σ 1.
    pub fn unit() -> Self {
        BacksteppingGains {
            kappa: [1.0; STATES],
            sigma: [1.0; STATES - 1],
        }
    }

    /// The report's design on the time scale `τ = ω t`: κ = σ = ω. The error coordinates
    /// weigh `y⁽ʲ⁾` by `ω⁻ʲ` and `V(t) = V(0) e^{−2ωt}`.
    pub fn time_scaled(omega: f64) -> Self {
        BacksteppingGains {
            kappa: [omega; STATES],
            sigma: [omega; STATES - 1],
        }
    }

    /// Why these gains make no design, or `None`.
    pub fn invalid(&self) -> Option<String> {
        for (k, g) in self.kappa.iter().enumerate() {
            if !g.is_finite() || *g <= 0.0 {
                return Some(format!("kappa[{k}] = {g} must be finite and positive"));
            }
        }
        for (k, g) in self.sigma.iter().enumerate() {
            if !g.is_finite() || *g <= 0.0 {
                return Some(format!("sigma[{k}] = {g} must be finite and positive"));
            }
        }
        None
    }
}

/// The design: the map from `Y = (y, …, y⁽⁷⁾)` to the errors and the closed-loop `y⁽⁸⁾`.
#[derive(Debug, Clone, PartialEq)]
pub struct BacksteppingDesign {
    gains: BacksteppingGains,
    /// `e = T Y` (row k holds e_{k+1}).
    t: [[f64; ORDERS]; STATES],
    /// `y⁽⁸⁾ = −Σ a_j y⁽ʲ⁾` closes the loop.
    a: [f64; STATES],
}

impl BacksteppingDesign {
    /// The design of `gains` (check them with [`BacksteppingGains::invalid`]).
    pub fn new(gains: BacksteppingGains) -> Self {
        let (kappa, sigma) = (&gains.kappa, &gains.sigma);
        let mut t = [[0.0; ORDERS]; STATES];
        t[0][0] = 1.0;
        // D shifts a combination of derivatives up one order.
        let d = |row: &[f64; ORDERS]| {
            let mut out = [0.0; ORDERS];
            out[1..].copy_from_slice(&row[..ORDERS - 1]);
            out
        };
        for k in 0..STATES - 1 {
            let de = d(&t[k]);
            let mut next = [0.0; ORDERS];
            for j in 0..ORDERS {
                let prev = if k > 0 {
                    sigma[k - 1] * t[k - 1][j]
                } else {
                    0.0
                };
                next[j] = (de[j] + kappa[k] * t[k][j] + prev) / sigma[k];
            }
            t[k + 1] = next;
        }
        let de = d(&t[STATES - 1]);
        let mut p = [0.0; ORDERS];
        for j in 0..ORDERS {
            p[j] =
                de[j] + kappa[STATES - 1] * t[STATES - 1][j] + sigma[STATES - 2] * t[STATES - 2][j];
        }
        let lead = p[STATES];
        let mut a = [0.0; STATES];
        for j in 0..STATES {
            a[j] = p[j] / lead;
        }
        BacksteppingDesign { gains, t, a }
    }

    /// The gains.
    pub fn gains(&self) -> &BacksteppingGains {
        &self.gains
    }

    /// The error coordinates `e = T Y` of the flat-output derivatives `y` (orders 0..7 used).
    #[inline]
    pub fn errors(&self, y: &[f64; ORDERS]) -> [f64; STATES] {
        let mut e = [0.0; STATES];
        for k in 0..STATES {
            e[k] = (0..=k).map(|j| self.t[k][j] * y[j]).sum();
        }
        e
    }

    /// [`Self::errors`] over any scalar.
    #[inline]
    pub fn errors_of<S: Scalar>(&self, y: &[S; ORDERS]) -> [S; STATES] {
        let mut e = [S::zero(); STATES];
        for k in 0..STATES {
            let mut s = S::zero();
            for j in 0..=k {
                s = s + y[j].scale(self.t[k][j]);
            }
            e[k] = s;
        }
        e
    }

    /// [`Self::commanded_top_derivative`] over any scalar.
    #[inline]
    pub fn commanded_top_derivative_of<S: Scalar>(&self, y: &[S; ORDERS]) -> S {
        let mut s = S::zero();
        for j in 0..STATES {
            s = s - y[j].scale(self.a[j]);
        }
        s
    }

    /// The flat-output derivatives of errors `e` (inverse of [`Self::errors`]).
    pub fn derivatives_of(&self, e: &[f64; STATES]) -> [f64; STATES] {
        let mut y = [0.0; STATES];
        for k in 0..STATES {
            let s: f64 = (0..k).map(|j| self.t[k][j] * y[j]).sum();
            y[k] = (e[k] - s) / self.t[k][k];
        }
        y
    }

    /// The closed-loop `y⁽⁸⁾` the design asks at `y`.
    #[inline]
    pub fn commanded_top_derivative(&self, y: &[f64; ORDERS]) -> f64 {
        -(0..STATES).map(|j| self.a[j] * y[j]).sum::<f64>()
    }

    /// The designed error dynamics `ė` at `e`.
    pub fn designed_rate(&self, e: &[f64; STATES]) -> [f64; STATES] {
        let (kappa, sigma) = (&self.gains.kappa, &self.gains.sigma);
        let mut de = [0.0; STATES];
        for k in 0..STATES {
            let below = if k > 0 { sigma[k - 1] * e[k - 1] } else { 0.0 };
            let above = if k + 1 < STATES {
                sigma[k] * e[k + 1]
            } else {
                0.0
            };
            de[k] = -below - kappa[k] * e[k] + above;
        }
        de
    }

    /// The closed loop's characteristic polynomial in `y`, monic: coefficients of
    /// `s⁰..s⁷` (the `s⁸` coefficient is 1).
    pub fn characteristic_polynomial(&self) -> [f64; STATES] {
        self.a
    }
}

/// `V = ½ Σ e_k²`.
#[inline]
pub fn lyapunov(e: &[f64; STATES]) -> f64 {
    0.5 * e.iter().map(|x| x * x).sum::<f64>()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_unit_design_reproduces_the_report_s_first_error_coordinates() {
        // e2 = x1 + x2, e3 = x3 + 2 e2, e4 = x4 + 3 e3 − e2 − 2 x1 (report, section 4.2),
        // with y⁽ʲ⁾ = x_{j+1} for j < 4.
        let d = BacksteppingDesign::new(BacksteppingGains::unit());
        let y = [0.3, -0.2, 0.7, 1.1, 0.0, 0.0, 0.0, 0.0, 0.0];
        let e = d.errors(&y);
        let e2 = y[0] + y[1];
        let e3 = y[2] + 2.0 * e2;
        let e4 = y[3] + 3.0 * e3 - e2 - 2.0 * y[0];
        assert!((e[1] - e2).abs() < 1e-15);
        assert!((e[2] - e3).abs() < 1e-15);
        assert!((e[3] - e4).abs() < 1e-14);
    }

    #[test]
    fn the_errors_invert_and_the_closed_loop_matches_the_designed_rates() {
        let gains = BacksteppingGains {
            kappa: [1.0, 2.0, 0.5, 3.0, 1.5, 2.5, 1.0, 4.0],
            sigma: [0.7, 1.3, 2.0, 0.4, 1.1, 3.0, 0.9],
        };
        let d = BacksteppingDesign::new(gains);
        let mut y = [0.0; ORDERS];
        for (j, v) in y.iter_mut().enumerate().take(STATES) {
            *v = (j as f64 * 0.37).sin();
        }
        y[STATES] = d.commanded_top_derivative(&y);
        let e = d.errors(&y);
        let back = d.derivatives_of(&e);
        for j in 0..STATES {
            assert!(
                (back[j] - y[j]).abs() < 1e-9,
                "{j}: {} vs {}",
                back[j],
                y[j]
            );
        }
        // ė = T Ẏ with Ẏ = y shifted up one order.
        let mut ydot = [0.0; ORDERS];
        ydot[..STATES].copy_from_slice(&y[1..]);
        let de = d.errors(&ydot);
        let want = d.designed_rate(&e);
        for k in 0..STATES {
            assert!(
                (de[k] - want[k]).abs() < 1e-10,
                "e{} : {} vs {}",
                k + 1,
                de[k],
                want[k]
            );
        }
    }
}
