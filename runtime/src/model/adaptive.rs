//! An adaptive Runge–Kutta integrator (Dormand–Prince 5(4), with step-size control) for the
//! references that must be exact in continuous time: a law evaluated at every stage, through
//! transients whose rates span many decades. Not for the plant's fixed-period loop (that is
//! [`super::rk4_step`]). Generic over the [`Scalar`], so a reference can run in
//! double-double.

use crate::ad::Scalar;

/// Error tolerances: a step is accepted when every component's error estimate is below
/// `abs + rel·|x|` (in the RMS sense).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Tolerance {
    /// Relative tolerance.
    pub rel: f64,
    /// Absolute tolerance.
    pub abs: f64,
}

/// Why an adaptive integration stopped early.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum AdaptiveError {
    /// The step fell below `min_step` (the solution blows up or is too stiff).
    #[error("step {step:e} s below the minimum at t = {t} s")]
    StepTooSmall {
        /// Time reached, s.
        t: f64,
        /// The step asked, s.
        step: f64,
    },
    /// The vector field returned a non-finite number.
    #[error("non-finite state at t = {t} s")]
    NonFinite {
        /// Time reached, s.
        t: f64,
    },
    /// More steps than allowed.
    #[error("{steps} steps reached at t = {t} s")]
    TooManySteps {
        /// Time reached, s.
        t: f64,
        /// Steps taken.
        steps: usize,
    },
}

/// What an integration did.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct AdaptiveStats {
    /// Accepted steps.
    pub accepted: usize,
    /// Rejected steps.
    pub rejected: usize,
    /// Smallest accepted step, s.
    pub min_step: f64,
}

// Dormand–Prince coefficients.
const C: [f64; 7] = [0.0, 0.2, 0.3, 0.8, 8.0 / 9.0, 1.0, 1.0];
const A: [[f64; 6]; 7] = [
    [0.0; 6],
    [0.2, 0.0, 0.0, 0.0, 0.0, 0.0],
    [3.0 / 40.0, 9.0 / 40.0, 0.0, 0.0, 0.0, 0.0],
    [44.0 / 45.0, -56.0 / 15.0, 32.0 / 9.0, 0.0, 0.0, 0.0],
    [
        19372.0 / 6561.0,
        -25360.0 / 2187.0,
        64448.0 / 6561.0,
        -212.0 / 729.0,
        0.0,
        0.0,
    ],
    [
        9017.0 / 3168.0,
        -355.0 / 33.0,
        46732.0 / 5247.0,
        49.0 / 176.0,
        -5103.0 / 18656.0,
        0.0,
    ],
    [
        35.0 / 384.0,
        0.0,
        500.0 / 1113.0,
        125.0 / 192.0,
        -2187.0 / 6784.0,
        11.0 / 84.0,
    ],
];
const B5: [f64; 7] = [
    35.0 / 384.0,
    0.0,
    500.0 / 1113.0,
    125.0 / 192.0,
    -2187.0 / 6784.0,
    11.0 / 84.0,
    0.0,
];
const B4: [f64; 7] = [
    5179.0 / 57600.0,
    0.0,
    7571.0 / 16695.0,
    393.0 / 640.0,
    -92097.0 / 339200.0,
    187.0 / 2100.0,
    1.0 / 40.0,
];

/// Integrate `ẋ = f(t, x)` from `t0` to `t1`, calling `observe(t, x)` after every accepted
/// step (and at `t0`). The step adapts to `tol`; it never exceeds `max_step`.
///
/// ```
/// use cadence::model::adaptive::{dopri5, Tolerance};
/// // ẋ = −x from 1: x(2) = e⁻².
/// let mut x = [1.0];
/// let tol = Tolerance { rel: 1e-10, abs: 1e-14 };
/// dopri5(|_, x: &[f64; 1]| [-x[0]], &mut x, 0.0, 2.0, tol, 0.1, |_, _| {}).unwrap();
/// assert!((x[0] - (-2.0f64).exp()).abs() < 1e-10);
/// ```
pub fn dopri5<S: Scalar, const N: usize>(
    mut f: impl FnMut(f64, &[S; N]) -> [S; N],
    x: &mut [S; N],
    t0: f64,
    t1: f64,
    tol: Tolerance,
    max_step: f64,
    mut observe: impl FnMut(f64, &[S; N]),
) -> Result<AdaptiveStats, AdaptiveError> {
    let mut stats = AdaptiveStats {
        min_step: f64::INFINITY,
        ..Default::default()
    };
    let mut t = t0;
    let mut h = (max_step * 1e-3).min(t1 - t0);
    let mut k = [[S::zero(); N]; 7];
    k[0] = f(t, x);
    observe(t, x);
    let min_step = (t1 - t0).abs() * 1e-15;
    while t < t1 {
        if stats.accepted + stats.rejected > 50_000_000 {
            return Err(AdaptiveError::TooManySteps {
                t,
                steps: stats.accepted,
            });
        }
        h = h.min(t1 - t).min(max_step);
        if h < min_step {
            return Err(AdaptiveError::StepTooSmall { t, step: h });
        }
        for s in 1..7 {
            let mut xs = *x;
            for i in 0..N {
                let mut acc = S::zero();
                for j in 0..s {
                    acc = acc + k[j][i].scale(A[s][j]);
                }
                xs[i] = xs[i] + acc.scale(h);
            }
            k[s] = f(t + C[s] * h, &xs);
        }
        let mut x5 = *x;
        let mut err = 0.0;
        for i in 0..N {
            let mut d5 = S::zero();
            let mut d4 = 0.0;
            for s in 0..7 {
                d5 = d5 + k[s][i].scale(B5[s]);
                d4 += B4[s] * k[s][i].value();
            }
            x5[i] = x5[i] + d5.scale(h);
            let scale = tol.abs + tol.rel * x[i].value().abs().max(x5[i].value().abs());
            let e = h * (d5.value() - d4) / scale;
            err += e * e;
        }
        let err = (err / N as f64).sqrt();
        if !err.is_finite() {
            if x5.iter().all(|v| v.value().is_finite()) && h > min_step {
                h *= 0.1;
                stats.rejected += 1;
                continue;
            }
            return Err(AdaptiveError::NonFinite { t });
        }
        if err <= 1.0 {
            t += h;
            *x = x5;
            // First same as last: stage 7 is f at the new point.
            k[0] = k[6];
            stats.accepted += 1;
            stats.min_step = stats.min_step.min(h);
            observe(t, x);
        } else {
            stats.rejected += 1;
        }
        let factor = if err == 0.0 {
            5.0
        } else {
            (0.9 * err.powf(-0.2)).clamp(0.2, 5.0)
        };
        h *= factor;
    }
    Ok(stats)
}
