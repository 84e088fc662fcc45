//! Truncated Taylor series: `N` coefficients `c_k = f⁽ᵏ⁾(t₀)/k!` of a function of one
//! variable, with the arithmetic of power series cut at order `N − 1`.

use super::Scalar;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// A truncated Taylor series of order `N − 1` with coefficients in `S`. `Jet<2>` is a dual
/// number; `Jet<N, Jet<2>>` carries a first derivative through a Taylor expansion.
///
/// ```
/// use cadence::ad::{Jet, Scalar};
/// // The Taylor coefficients of 1/(1 − t) at 0 are all 1.
/// let t = Jet::<5>::variable(0.0);
/// let y = Jet::constant(1.0) / (Jet::constant(1.0) - t);
/// assert!(y.coefficients().iter().all(|c| (c - 1.0).abs() < 1e-15));
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Jet<const N: usize, S = f64> {
    /// Coefficients by order.
    pub c: [S; N],
}

impl<const N: usize, S: Scalar> Jet<N, S> {
    /// The jet of the independent variable at `t0`: `t0 + 1·(t − t0)`.
    pub fn variable(t0: f64) -> Self {
        let mut c = [S::zero(); N];
        c[0] = S::constant(t0);
        if N > 1 {
            c[1] = S::constant(1.0);
        }
        Jet { c }
    }

    /// A jet with value `x` (a scalar that is itself a jet, for nesting) and no variation.
    pub fn from_value(x: S) -> Self {
        let mut c = [S::zero(); N];
        c[0] = x;
        Jet { c }
    }

    /// The k-th derivative's value, `k! · c_k` (of the innermost value, for nested jets).
    pub fn derivative(&self, k: usize) -> f64 {
        let fact: f64 = (1..=k).map(|i| i as f64).product();
        self.c[k].value() * fact
    }
}

impl<const N: usize> Jet<N, f64> {
    /// The coefficients.
    pub fn coefficients(&self) -> &[f64; N] {
        &self.c
    }
}

impl<const N: usize, S: Scalar> Add for Jet<N, S> {
    type Output = Self;
    #[inline]
    fn add(mut self, o: Self) -> Self {
        for k in 0..N {
            self.c[k] = self.c[k] + o.c[k];
        }
        self
    }
}

impl<const N: usize, S: Scalar> Sub for Jet<N, S> {
    type Output = Self;
    #[inline]
    fn sub(mut self, o: Self) -> Self {
        for k in 0..N {
            self.c[k] = self.c[k] - o.c[k];
        }
        self
    }
}

impl<const N: usize, S: Scalar> Neg for Jet<N, S> {
    type Output = Self;
    #[inline]
    fn neg(mut self) -> Self {
        for k in 0..N {
            self.c[k] = -self.c[k];
        }
        self
    }
}

impl<const N: usize, S: Scalar> Mul for Jet<N, S> {
    type Output = Self;
    /// Cauchy product, cut at order N − 1.
    #[inline]
    fn mul(self, o: Self) -> Self {
        let mut c = [S::zero(); N];
        for k in 0..N {
            let mut s = self.c[0] * o.c[k];
            for j in 1..=k {
                s = s + self.c[j] * o.c[k - j];
            }
            c[k] = s;
        }
        Jet { c }
    }
}

impl<const N: usize, S: Scalar> Div for Jet<N, S> {
    type Output = Self;
    /// `q = a / b` from `q b = a`: `q_k = (a_k − Σ_{j≥1} b_j q_{k−j}) / b₀`.
    #[inline]
    fn div(self, b: Self) -> Self {
        let mut q = [S::zero(); N];
        for k in 0..N {
            let mut s = self.c[k];
            for j in 1..=k {
                s = s - b.c[j] * q[k - j];
            }
            q[k] = s / b.c[0];
        }
        Jet { c: q }
    }
}

impl<const N: usize, S: Scalar> Scalar for Jet<N, S> {
    #[inline]
    fn constant(x: f64) -> Self {
        Jet::from_value(S::constant(x))
    }
    #[inline]
    fn value(&self) -> f64 {
        self.c[0].value()
    }
    #[inline]
    fn scale(mut self, x: f64) -> Self {
        for k in 0..N {
            self.c[k] = self.c[k].scale(x);
        }
        self
    }
    /// `s' = c u'`, `c' = −s u'`: `k s_k = Σ_{j=1..k} j u_j c_{k−j}` and the same for c.
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        let mut s = [S::zero(); N];
        let mut c = [S::zero(); N];
        let (s0, c0) = self.c[0].sin_cos();
        s[0] = s0;
        c[0] = c0;
        for k in 1..N {
            let mut ss = S::zero();
            let mut cc = S::zero();
            for j in 1..=k {
                let ju = self.c[j].scale(j as f64);
                ss = ss + ju * c[k - j];
                cc = cc + ju * s[k - j];
            }
            let inv = 1.0 / k as f64;
            s[k] = ss.scale(inv);
            c[k] = (-cc).scale(inv);
        }
        (Jet { c: s }, Jet { c })
    }
    /// `y = √u` from `y² = u`: `y_k = (u_k − Σ_{j=1..k−1} y_j y_{k−j}) / (2 y₀)`.
    #[inline]
    fn sqrt(self) -> Self {
        let mut y = [S::zero(); N];
        y[0] = self.c[0].sqrt();
        let twice = y[0].scale(2.0);
        for k in 1..N {
            let mut s = self.c[k];
            for j in 1..k {
                s = s - y[j] * y[k - j];
            }
            y[k] = s / twice;
        }
        Jet { c: y }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn t(t0: f64) -> Jet<7> {
        Jet::variable(t0)
    }

    #[test]
    fn products_quotients_and_trigonometry_match_the_closed_form_derivatives() {
        let x = t(0.3);
        // f = sin(2t) cos(t)² / (1 + t²): compare every derivative with finite differences of
        // lower-order closed forms is fragile; compare with known series instead.
        let one = Jet::<7>::constant(1.0);
        let f = (x.scale(2.0)).sin() * x.cos() * x.cos() / (one + x * x);
        let g = |t: f64| (2.0 * t).sin() * t.cos().powi(2) / (1.0 + t * t);
        // Finite differences of g: first and second derivative.
        let h = 1e-4;
        let d1 = (g(0.3 + h) - g(0.3 - h)) / (2.0 * h);
        let d2 = (g(0.3 + h) - 2.0 * g(0.3) + g(0.3 - h)) / (h * h);
        assert!((f.derivative(0) - g(0.3)).abs() < 1e-15);
        assert!(
            (f.derivative(1) - d1).abs() < 1e-7,
            "{} vs {d1}",
            f.derivative(1)
        );
        assert!(
            (f.derivative(2) - d2).abs() < 1e-5,
            "{} vs {d2}",
            f.derivative(2)
        );
    }

    #[test]
    fn high_orders_are_exact_where_the_series_is_known() {
        // sin(t) at 0: coefficients 0, 1, 0, −1/6, 0, 1/120, 0.
        let s = t(0.0).sin();
        let want = [0.0, 1.0, 0.0, -1.0 / 6.0, 0.0, 1.0 / 120.0, 0.0];
        for (k, w) in want.iter().enumerate() {
            assert!((s.c[k] - w).abs() < 1e-16, "order {k}");
        }
        // exp-free check of division: (1 + t)³ / (1 + t) = (1 + t)².
        let one = Jet::<7>::constant(1.0);
        let a = (one + t(0.0)) * (one + t(0.0)) * (one + t(0.0));
        let q = a / (one + t(0.0));
        assert_eq!(&q.c[..4], &[1.0, 2.0, 1.0, 0.0]);
        // √(1 + t) at 0: binomial series 1, 1/2, −1/8, 1/16, −5/128.
        let r = (one + t(0.0)).sqrt();
        let want = [1.0, 0.5, -0.125, 0.0625, -5.0 / 128.0];
        for (k, w) in want.iter().enumerate() {
            assert!((r.c[k] - w).abs() < 1e-16, "sqrt order {k}");
        }
        // and it squares back along a non-trivial series.
        let u = (t(0.3) * t(0.3)).sin() + one.scale(2.0);
        let back = u.sqrt() * u.sqrt();
        for k in 0..7 {
            assert!((back.c[k] - u.c[k]).abs() < 1e-14, "sqrt² order {k}");
        }
    }

    #[test]
    fn nested_jets_differentiate_a_taylor_coefficient() {
        // The 3rd derivative of sin(a t) in t at t = 0 is −a³; its derivative in a is −3a².
        let a = Jet::<2>::variable(1.5);
        let mut tv = Jet::<4, Jet<2>>::from_value(Jet::constant(0.0));
        tv.c[1] = Jet::constant(1.0);
        let y = (tv * Jet::from_value(a)).sin();
        let third = y.c[3].scale(6.0);
        assert!((third.c[0] + 1.5f64.powi(3)).abs() < 1e-14);
        assert!((third.c[1] + 3.0 * 1.5f64.powi(2)).abs() < 1e-14);
    }
}
