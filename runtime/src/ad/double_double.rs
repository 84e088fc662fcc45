//! Double-double arithmetic: a number as an unevaluated sum `hi + lo` of two `f64`, about 32
//! significant digits (the algorithms of Hida, Li and Bailey's QD library). For references that
//! f64 cannot carry: the report's backstepping law in continuous time cancels terms of order
//! 10¹⁶ to leave errors of order 10³, so its f64 evaluation injects more error than the
//! design removes once the transient grows.

use super::Scalar;
use std::ops::{Add, Div, Mul, Neg, Sub};

/// `hi + lo` with `|lo| ≤ ulp(hi)/2`.
///
/// ```
/// use cadence::ad::{DoubleDouble, Scalar};
/// // 1 + 1e-20 − 1 is lost in f64 and kept here.
/// let x = DoubleDouble::constant(1.0) + DoubleDouble::constant(1e-20) - DoubleDouble::constant(1.0);
/// assert!((x.value() - 1e-20).abs() < 1e-35);
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct DoubleDouble {
    /// Leading part.
    pub hi: f64,
    /// Trailing part.
    pub lo: f64,
}

#[inline]
fn two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    let bb = s - a;
    (s, (a - (s - bb)) + (b - bb))
}

#[inline]
fn quick_two_sum(a: f64, b: f64) -> (f64, f64) {
    let s = a + b;
    (s, b - (s - a))
}

#[inline]
fn two_prod(a: f64, b: f64) -> (f64, f64) {
    let p = a * b;
    (p, a.mul_add(b, -p))
}

/// π/2 to double-double precision.
const HALF_PI: DoubleDouble = DoubleDouble {
    hi: std::f64::consts::FRAC_PI_2,
    lo: 6.123_233_995_736_766e-17,
};

impl DoubleDouble {
    /// The double-double nearest `hi + lo`.
    pub fn new(hi: f64, lo: f64) -> Self {
        let (h, l) = quick_two_sum(hi, lo);
        DoubleDouble { hi: h, lo: l }
    }

    /// The value rounded to f64.
    pub fn to_f64(self) -> f64 {
        self.hi + self.lo
    }

    /// sin and cos of a reduced argument |r| ≤ π/4 by their Taylor series.
    fn sin_cos_reduced(r: Self) -> (Self, Self) {
        let r2 = r * r;
        let (mut s, mut c) = (r, Self::constant(1.0));
        let mut term_s = r;
        let mut term_c = Self::constant(1.0);
        for n in 1..20 {
            let (a, b) = ((2 * n) as f64, (2 * n + 1) as f64);
            term_c = -(term_c * r2) / Self::constant((a - 1.0) * a);
            term_s = -(term_s * r2) / Self::constant(a * b);
            c = c + term_c;
            s = s + term_s;
            if term_c.hi.abs() < 1e-34 && term_s.hi.abs() < 1e-34 {
                break;
            }
        }
        (s, c)
    }
}

impl Add for DoubleDouble {
    type Output = Self;
    #[inline]
    fn add(self, b: Self) -> Self {
        let (s, e) = two_sum(self.hi, b.hi);
        let (t, f) = two_sum(self.lo, b.lo);
        let (s, e) = quick_two_sum(s, e + t);
        let (hi, lo) = quick_two_sum(s, e + f);
        DoubleDouble { hi, lo }
    }
}

impl Neg for DoubleDouble {
    type Output = Self;
    #[inline]
    fn neg(self) -> Self {
        DoubleDouble {
            hi: -self.hi,
            lo: -self.lo,
        }
    }
}

impl Sub for DoubleDouble {
    type Output = Self;
    #[inline]
    fn sub(self, b: Self) -> Self {
        self + (-b)
    }
}

impl Mul for DoubleDouble {
    type Output = Self;
    #[inline]
    fn mul(self, b: Self) -> Self {
        let (p, e) = two_prod(self.hi, b.hi);
        let e = e + (self.hi * b.lo + self.lo * b.hi);
        let (hi, lo) = quick_two_sum(p, e);
        DoubleDouble { hi, lo }
    }
}

impl Div for DoubleDouble {
    type Output = Self;
    #[inline]
    fn div(self, b: Self) -> Self {
        let q1 = self.hi / b.hi;
        let r = self - b * Self::constant(q1);
        let q2 = r.hi / b.hi;
        let r = r - b * Self::constant(q2);
        let q3 = r.hi / b.hi;
        let (hi, lo) = quick_two_sum(q1, q2);
        DoubleDouble { hi, lo } + Self::constant(q3)
    }
}

impl Scalar for DoubleDouble {
    #[inline]
    fn constant(c: f64) -> Self {
        DoubleDouble { hi: c, lo: 0.0 }
    }
    #[inline]
    fn value(&self) -> f64 {
        self.hi + self.lo
    }
    #[inline]
    fn scale(self, c: f64) -> Self {
        self * Self::constant(c)
    }
    fn sin_cos(self) -> (Self, Self) {
        // x = k π/2 + r, |r| ≤ π/4; the quadrant k rotates (sin r, cos r).
        let k = (self.hi / HALF_PI.hi).round();
        let r = self - HALF_PI * Self::constant(k);
        let (s, c) = Self::sin_cos_reduced(r);
        match (k as i64).rem_euclid(4) {
            0 => (s, c),
            1 => (c, -s),
            2 => (-s, -c),
            _ => (-c, s),
        }
    }
    /// One Newton step from the f64 root doubles its digits: `y + (x − y²) / (2y)`.
    fn sqrt(self) -> Self {
        if self.hi <= 0.0 {
            return Self::constant(self.hi.sqrt());
        }
        let y = Self::constant(self.hi.sqrt());
        y + (self - y * y) / y.scale(2.0)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn products_and_quotients_keep_thirty_digits() {
        let third = DoubleDouble::constant(1.0) / DoubleDouble::constant(3.0);
        let back = third * DoubleDouble::constant(3.0) - DoubleDouble::constant(1.0);
        assert!(back.value().abs() < 1e-31, "{back:?}");
        // (1 + 2⁻⁴⁰)² − 1 − 2⁻³⁹ = 2⁻⁸⁰, invisible in f64.
        let e = 2f64.powi(-40);
        let x = DoubleDouble::constant(1.0) + DoubleDouble::constant(e);
        let y = x * x - DoubleDouble::constant(1.0) - DoubleDouble::constant(2.0 * e);
        assert!((y.value() - e * e).abs() < 1e-40);
    }

    #[test]
    fn sine_and_cosine_satisfy_the_pythagorean_identity_and_agree_with_f64() {
        for &x in &[0.0, 0.3, -1.2, 2.5, 10.0, -250.7, 1234.5] {
            let (s, c) = DoubleDouble::constant(x).sin_cos();
            let one = s * s + c * c - DoubleDouble::constant(1.0);
            assert!(one.value().abs() < 1e-30, "x = {x}: {one:?}");
            assert!((s.value() - x.sin()).abs() < 1e-15 * x.abs().max(1.0));
            assert!((c.value() - x.cos()).abs() < 1e-15 * x.abs().max(1.0));
        }
        // sin(π/6 in double-double) = 1/2 to double-double precision.
        let pi6 = HALF_PI / DoubleDouble::constant(3.0);
        let half = pi6.sin() - DoubleDouble::constant(0.5);
        assert!(half.value().abs() < 1e-31, "{half:?}");
    }

    #[test]
    fn square_root_keeps_thirty_digits() {
        let two = DoubleDouble::constant(2.0);
        let r = two.sqrt();
        let err = r * r - two;
        assert!(err.value().abs() < 1e-30, "√2² − 2 = {err:?}");
    }
}
