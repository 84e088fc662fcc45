//! Forward-mode automatic differentiation: truncated Taylor series ([`Jet`]) over any
//! [`Scalar`], so a model written once over `S: Scalar` evaluates in plain numbers, with a
//! derivative (a dual number is `Jet<2>`), or with every time derivative up to an order
//! (`Jet<N>`), and jets nest (`Jet<N, Jet<2>>` differentiates a Taylor expansion).
//!
//! Why our own type and not the `num-dual` crate: the backstepping law needs the time
//! derivatives of the flat output up to order 8 in every cycle. `num-dual` offers derivatives
//! up to third order (`Dual3`) or nested first-order duals, and nesting a first-order dual eight
//! deep carries 2⁸ = 256 components per number; a jet of order 8 carries 9 and multiplies in
//! 45 products. `Jet` is `Copy`, lives on the stack and never allocates.
//!
//! ```
//! use cadence::ad::{Jet, Scalar};
//! // d/dt sin(t²) at t = 1 from a jet of t: coefficient k is the k-th derivative over k!.
//! let t = Jet::<3>::variable(1.0);
//! let y = (t * t).sin();
//! assert!((y.derivative(1) - 2.0 * 1f64.cos()).abs() < 1e-15);
//! ```

mod double_double;
mod jet;

pub use double_double::DoubleDouble;
pub use jet::Jet;

use std::ops::{Add, Div, Mul, Neg, Sub};

/// A number a model can be evaluated in: `f64`, or a [`Jet`] over a scalar.
pub trait Scalar:
    Copy
    + Add<Output = Self>
    + Sub<Output = Self>
    + Mul<Output = Self>
    + Div<Output = Self>
    + Neg<Output = Self>
    + std::fmt::Debug
{
    /// The constant `c`.
    fn constant(c: f64) -> Self;
    /// The value (the coefficient of order 0, all the way down).
    fn value(&self) -> f64;
    /// `self · c` for a plain number `c`.
    fn scale(self, c: f64) -> Self;
    /// sin and cos together (they share the recurrence).
    fn sin_cos(self) -> (Self, Self);
    /// sin.
    fn sin(self) -> Self {
        self.sin_cos().0
    }
    /// cos.
    fn cos(self) -> Self {
        self.sin_cos().1
    }
    /// The square root (of a positive value).
    fn sqrt(self) -> Self;
    /// The zero.
    fn zero() -> Self {
        Self::constant(0.0)
    }
}

impl Scalar for f64 {
    #[inline]
    fn constant(c: f64) -> Self {
        c
    }
    #[inline]
    fn value(&self) -> f64 {
        *self
    }
    #[inline]
    fn scale(self, c: f64) -> Self {
        self * c
    }
    #[inline]
    fn sin_cos(self) -> (Self, Self) {
        f64::sin_cos(self)
    }
    #[inline]
    fn sqrt(self) -> Self {
        f64::sqrt(self)
    }
}
