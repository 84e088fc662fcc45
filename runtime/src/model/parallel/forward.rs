//! The forward position model two ways: the paper's elimination (eq. 12–16) to one
//! polynomial in t2 = tan(λ/2) with every root, and Newton's method on the inverse model
//! from a guess. Each must reproduce the other.
//!
//! The elimination, derived (the printed eq. 12 is garbled): with c = cos α, s = sin α and
//! z = Z_o, leg i gives `r_i² = (c p_i − B_ix)² + q_i² + (z − s u_i)²`, where
//! u_i = cos λ ᵐA_ix − sin λ ᵐA_iy, w_i = sin λ ᵐA_ix + cos λ ᵐA_iy, p_i = P(λ) + u_i,
//! q_i = Y_o + w_i − B_iy (X_o = c P(λ)). The differences of two legs are linear in ζ = s z;
//! equating ζ from legs (1, 2) and (1, 3) cancels the c² terms and leaves `A c + B = 0`,
//! which is eq. 13a in t1 = tan(α/2): `(B − A) t1² + (A + B) = 0`. Putting ζ into leg 1's
//! equation times s² gives a quartic in c whose c⁴ terms cancel: a cubic, eq. 13b in t1².
//! Their resultant is |Q| of eq. 15. Every quantity is a polynomial in t2 over a power of
//! L = (1 + t2²)(1 − t2²) = 1 − t2⁴ (sin λ = 2t(1−t²)/L, cos λ = (1−t²)²/L), so |Q| = 0 is a
//! polynomial equation; the factors 1 + t2² and 1 ∓ t2 that the substitution brings (λ = ±90°
//! or complex) are divided out where they divide exactly.

use super::geometry::{frame, FullPose, Geometry, Pose};
use super::polynomial::Poly;
use super::vec3::{inverse, mat_vec};
use super::velocity::leg_rate_jacobian;
use nalgebra::Complex;
use thiserror::Error;

/// A forward solve that found no pose.
#[derive(Debug, Clone, PartialEq, Error)]
pub enum ForwardError {
    /// A leg length that is not a positive finite number.
    #[error("leg {leg} length = {value}: must be a positive finite length (m)")]
    Leg {
        /// 1, 2 or 3.
        leg: usize,
        /// The value given.
        value: f64,
    },
    /// No real root of the eliminant gives a pose with these leg lengths.
    #[error("legs {legs:?}: no assembly of the mechanism has these lengths ({real_roots} real roots of the t2 polynomial, none a pose)")]
    NoAssembly {
        /// The lengths given.
        legs: [f64; 3],
        /// Real roots the polynomial had.
        real_roots: usize,
    },
    /// Newton's method met a singular leg-rate Jacobian.
    #[error(
        "Newton forward solve: the leg-rate Jacobian is singular at {pose:?} (a singular pose)"
    )]
    Singular {
        /// Where.
        pose: [f64; 3],
    },
    /// Newton's method did not converge.
    #[error("Newton forward solve from {guess:?} did not converge in {iterations} iterations (residual {residual:e} m)")]
    NotConverged {
        /// The guess.
        guess: [f64; 3],
        /// Iterations spent.
        iterations: usize,
        /// The last leg-length residual (m).
        residual: f64,
    },
}

/// One pose of the forward model.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ForwardSolution {
    /// The root t2 = tan(λ/2).
    pub t2: f64,
    /// t1 = tan(α/2) from eq. 13a.
    pub t1: f64,
    /// (α, λ, Z_o).
    pub pose: Pose,
    /// All six coordinates.
    pub full: FullPose,
    /// max_i |r_i(pose) − r_i| (m).
    pub residual: f64,
}

/// What the elimination found: the polynomial, its roots, the poses.
#[derive(Debug, Clone)]
pub struct ForwardAnalysis {
    /// The polynomial in t2 (normalized: largest coefficient 1), spurious factors divided out.
    pub polynomial: Poly,
    /// Its real roots, ascending.
    pub real_roots: Vec<f64>,
    /// Its complex roots as (re, im), im > 0 first of each pair, ascending by re.
    pub complex_roots: Vec<[f64; 2]>,
    /// Every pose that reproduces the leg lengths (relative residual ≤ [`ACCEPT`]), sorted
    /// by t2, then by α.
    pub solutions: Vec<ForwardSolution>,
}

/// A forward solution must reproduce the leg lengths to this, relative to the longest leg.
pub const ACCEPT: f64 = 1e-9;

/// |Q| and d|Q|/dt2 at t2, evaluated directly (no expanded coefficients).
fn eliminant_at(g: &Geometry, rho: [f64; 3], t: f64) -> (f64, f64) {
    let jet = crate::ad::Jet::<2>::variable(t);
    let d = determinant(&eliminant(g, rho, numeric_trig(g, jet)));
    (d.c[0], d.c[1])
}

/// Newton's method on the eliminant itself from a root of the expanded polynomial, while
/// |Q| falls.
fn polish_on_eliminant(g: &Geometry, rho: [f64; 3], mut t: f64) -> f64 {
    let (mut value, _) = eliminant_at(g, rho, t);
    for _ in 0..20 {
        let (v, d) = eliminant_at(g, rho, t);
        if d == 0.0 || !d.is_finite() {
            break;
        }
        let next = t - v / d;
        let (vn, _) = eliminant_at(g, rho, next);
        if vn.abs() >= value.abs() || vn.is_nan() {
            break;
        }
        t = next;
        value = vn;
    }
    t
}

/// The arithmetic the elimination needs: done once on rational functions of t2 (to expand
/// the polynomial) and once on numbers or jets at a given t2 (to polish its roots on the
/// eliminant itself, free of the expansion's cancellation).
trait Ring: Copy {
    fn constant(x: f64) -> Self;
    fn add(self, o: Self) -> Self;
    fn mul(self, o: Self) -> Self;
    fn scale(self, k: f64) -> Self;
    fn sub(self, o: Self) -> Self {
        self.add(o.scale(-1.0))
    }
}

impl<S: crate::ad::Scalar> Ring for S {
    fn constant(x: f64) -> Self {
        S::constant(x)
    }
    fn add(self, o: Self) -> Self {
        self + o
    }
    fn mul(self, o: Self) -> Self {
        self * o
    }
    fn scale(self, k: f64) -> Self {
        crate::ad::Scalar::scale(self, k)
    }
}

impl Ring for Complex<f64> {
    fn constant(x: f64) -> Self {
        Complex::new(x, 0.0)
    }
    fn add(self, o: Self) -> Self {
        self + o
    }
    fn mul(self, o: Self) -> Self {
        self * o
    }
    fn scale(self, k: f64) -> Self {
        self * k
    }
}

/// A rational function `num(t) / L(t)^pow`, L = 1 − t⁴.
#[derive(Debug, Clone, Copy)]
struct Frac {
    num: Poly,
    pow: u32,
}

fn l_poly() -> Poly {
    Poly::new(&[1.0, 0.0, 0.0, 0.0, -1.0])
}

impl Frac {
    fn raised(self, pow: u32) -> Poly {
        let mut n = self.num;
        for _ in self.pow..pow {
            n = n * l_poly();
        }
        n
    }
    #[cfg_attr(not(test), allow(dead_code))]
    fn eval(&self, t: f64) -> f64 {
        self.num.eval(t) / l_poly().eval(t).powi(self.pow as i32)
    }
}

impl Ring for Frac {
    fn constant(x: f64) -> Self {
        Frac {
            num: Poly::constant(x),
            pow: 0,
        }
    }
    fn add(self, o: Frac) -> Frac {
        let pow = self.pow.max(o.pow);
        Frac {
            num: self.raised(pow) + o.raised(pow),
            pow,
        }
    }
    fn mul(self, o: Frac) -> Frac {
        Frac {
            num: self.num * o.num,
            pow: self.pow + o.pow,
        }
    }
    fn scale(mut self, k: f64) -> Frac {
        self.num = self.num.scale(k);
        self
    }
}

/// A polynomial in c = cos α with coefficients in a ring, degree ≤ 4.
type CPoly<R> = [R; 5];

fn c_add<R: Ring>(a: &CPoly<R>, b: &CPoly<R>) -> CPoly<R> {
    let mut out = *a;
    for k in 0..5 {
        out[k] = a[k].add(b[k]);
    }
    out
}

fn c_mul<R: Ring>(a: &CPoly<R>, b: &CPoly<R>) -> CPoly<R> {
    let mut out = [R::constant(0.0); 5];
    for i in 0..5 {
        for j in 0..5 - i {
            out[i + j] = out[i + j].add(a[i].mul(b[j]));
        }
    }
    out
}

fn c_of<R: Ring>(coefficients: &[R]) -> CPoly<R> {
    let mut out = [R::constant(0.0); 5];
    out[..coefficients.len()].copy_from_slice(coefficients);
    out
}

/// The coefficients of eq. 13a (a1 t1² + a2) and eq. 13b (b1 t1⁶ + b2 t1⁴ + b3 t1² + b4).
struct Eliminant<R> {
    a: [R; 2],
    b: [R; 4],
    /// The c⁴ coefficient that must cancel (kept for the test).
    #[cfg_attr(not(test), allow(dead_code))]
    quartic: R,
}

/// sin λ, cos λ and P(λ) as rational functions of t2.
#[cfg_attr(not(test), allow(dead_code))]
fn symbolic_trig(g: &Geometry) -> [Frac; 3] {
    let sq3 = 3f64.sqrt();
    let (big, e) = (g.base, g.platform);
    let t2 = Poly::new(&[1.0, 0.0, -1.0]); // 1 − t²
    let sin_l = Frac {
        num: Poly::new(&[0.0, 2.0]) * t2,
        pow: 1,
    };
    let cos_l = Frac {
        num: t2 * t2,
        pow: 1,
    };
    // P = t (3E (1 + t²) + 2√3 e t − e (1 − t²)) / L
    let p = Frac {
        num: Poly::new(&[0.0, 1.0]) * Poly::new(&[3.0 * big - e, 2.0 * sq3 * e, 3.0 * big + e]),
        pow: 1,
    };
    [sin_l, cos_l, p]
}

/// sin λ, cos λ and P(λ) at t2, in any scalar (P written as in `symbolic_trig`, so the
/// function polished is exactly the one expanded).
fn numeric_trig<S: crate::ad::Scalar>(g: &Geometry, t: S) -> [S; 3] {
    let sq3 = 3f64.sqrt();
    let (big, e) = (g.base, g.platform);
    let one = S::constant(1.0);
    let tt = t * t;
    let l = one - tt * tt;
    let m = one - tt;
    let sin_l = t.scale(2.0) * m / l;
    let cos_l = m * m / l;
    let p = t * (S::constant(3.0 * big - e) + t.scale(2.0 * sq3 * e) + tt.scale(3.0 * big + e)) / l;
    [sin_l, cos_l, p]
}

/// sin λ, cos λ and P(λ) at a complex t2 (the same expressions).
fn complex_trig(g: &Geometry, t: Complex<f64>) -> [Complex<f64>; 3] {
    let sq3 = 3f64.sqrt();
    let (big, e) = (g.base, g.platform);
    let one = Complex::new(1.0, 0.0);
    let tt = t * t;
    let l = one - tt * tt;
    let m = one - tt;
    let sin_l = t * 2.0 * m / l;
    let cos_l = m * m / l;
    let p = t * (tt * (3.0 * big + e) + t * (2.0 * sq3 * e) + (3.0 * big - e)) / l;
    [sin_l, cos_l, p]
}

/// Newton's method on the eliminant itself at a complex root (the derivative by a central
/// difference), while |Q| falls.
fn polish_complex_on_eliminant(g: &Geometry, rho: [f64; 3], mut z: Complex<f64>) -> Complex<f64> {
    let d_at = |z: Complex<f64>| determinant(&eliminant(g, rho, complex_trig(g, z)));
    let mut value = d_at(z).norm();
    for _ in 0..20 {
        let h = 1e-6 * z.norm().max(1.0);
        let d = (d_at(z + h) - d_at(z - h)) / (2.0 * h);
        if d.norm() == 0.0 || !d.norm().is_finite() {
            break;
        }
        let next = z - d_at(z) / d;
        let vn = d_at(next).norm();
        if vn >= value || vn.is_nan() {
            break;
        }
        z = next;
        value = vn;
    }
    z
}

fn eliminant<R: Ring>(g: &Geometry, rho: [f64; 3], trig: [R; 3]) -> Eliminant<R> {
    let sq3 = 3f64.sqrt();
    let (big, e) = (g.base, g.platform);
    let [sin_l, cos_l, p] = trig;
    let y = R::constant(-big)
        .sub(sin_l.scale(sq3 * e))
        .add(cos_l.scale(e))
        .scale(0.5);
    let mut u = [R::constant(0.0); 3];
    let mut pp = u;
    let mut q = u;
    let mut bx = [0.0; 3];
    for i in 0..3 {
        let a = g.platform_vertex(i);
        let b = g.base_vertex(i);
        u[i] = cos_l.scale(a[0]).sub(sin_l.scale(a[1]));
        let w = sin_l.scale(a[0]).add(cos_l.scale(a[1]));
        pp[i] = p.add(u[i]);
        q[i] = y.add(w).add(R::constant(-b[1]));
        bx[i] = b[0];
    }
    let lin = |i: usize, j: usize| pp[i].scale(bx[i]).sub(pp[j].scale(bx[j]));
    let k = |i: usize, j: usize| {
        R::constant(bx[i] * bx[i] - bx[j] * bx[j])
            .add(q[i].mul(q[i]))
            .sub(q[j].mul(q[j]))
            .add(u[i].mul(u[i]))
            .sub(u[j].mul(u[j]))
            .add(R::constant(-(rho[i] - rho[j])))
    };
    let (d12, d13) = (u[0].sub(u[1]), u[0].sub(u[2]));
    let (l12, l13) = (lin(0, 1), lin(0, 2));
    let (n12, n13) = (k(0, 1), k(0, 2));
    // A c + B = 0
    let big_a = d12.mul(l13).sub(d13.mul(l12)).scale(2.0);
    let big_b = d13.mul(n12).sub(d12.mul(n13));
    let a = [big_b.sub(big_a), big_a.add(big_b)];

    // ζ' = 2Δ12 ζ = 2Δ12 P c² − 2 L12 c + N12
    let zeta = c_of(&[n12, l12.scale(-2.0), d12.mul(p).scale(2.0)]);
    let s2 = c_of(&[R::constant(1.0), R::constant(0.0), R::constant(-1.0)]);
    let two_d = d12.scale(2.0);
    // ρ1 − a1(c) − s² u1², a1(c) = c² p1² − 2 c p1 B1x + B1x² + q1²
    let u1sq = u[0].mul(u[0]);
    let inner = c_of(&[
        R::constant(rho[0] - bx[0] * bx[0])
            .sub(q[0].mul(q[0]))
            .sub(u1sq),
        pp[0].scale(2.0 * bx[0]),
        u1sq.sub(pp[0].mul(pp[0])),
    ]);
    let dd = c_of(&[two_d.mul(two_d)]);
    let term1 = c_mul(&c_mul(&dd, &s2), &inner);
    let term2 = c_mul(&c_mul(&zeta, &c_of(&[two_d.mul(u[0]).scale(2.0)])), &s2);
    let term3 = c_mul(&zeta, &zeta);
    let mut gc = c_add(&term1, &term2);
    for (g, t) in gc.iter_mut().zip(term3) {
        *g = g.sub(t);
    }
    // c^k (1 + T)³ = (1 − T)^k (1 + T)^(3−k), T = t1².
    let b1 = gc[0].sub(gc[1]).add(gc[2]).sub(gc[3]);
    let b2 = gc[0].scale(3.0).sub(gc[1]).sub(gc[2]).add(gc[3].scale(3.0));
    let b3 = gc[0].scale(3.0).add(gc[1]).sub(gc[2]).sub(gc[3].scale(3.0));
    let b4 = gc[0].add(gc[1]).add(gc[2]).add(gc[3]);
    Eliminant {
        a,
        b: [b1, b2, b3, b4],
        quartic: gc[4],
    }
}

/// |Q| of eq. 15 expanded along its first column:
/// `−a1³ b4 + a1² a2 b3 − a1 a2² b2 + a2³ b1`.
fn determinant<R: Ring>(el: &Eliminant<R>) -> R {
    let [a1, a2] = el.a;
    let [b1, b2, b3, b4] = el.b;
    let a11 = a1.mul(a1);
    let a22 = a2.mul(a2);
    a11.mul(a1)
        .mul(b4)
        .scale(-1.0)
        .add(a11.mul(a2).mul(b3))
        .sub(a1.mul(a22).mul(b2))
        .add(a22.mul(a2).mul(b1))
}

/// The polynomial in t2 whose roots are the forward solutions' λ = 2 atan t2, normalized
/// (largest coefficient 1), of degree [`DEGREE`].
///
/// |Q| expanded as a rational function of t2 is a numerator of degree 52 over L¹³. The
/// numerator vanishes to order 10 at t2 = ±1 and to order 5 at ±i (the half-angle
/// substitution: λ = ±90°, λ complex), and to order 2 at the roots of t2² − 2√3 t2 − 1
/// (λ = −30°, 150°, where Δ12 = u1 − u2 vanishes and clearing (2Δ12)² made roots): 52 −
/// 20 − 10 − 4 = 18 (a test measures each order). The paper's polynomial of degree 28 keeps
/// (1 + t2²)⁵, ten roots ±i that are no pose. Dividing these out of expanded coefficients
/// loses digits (a tenfold root spreads by ε^(1/10)), so the polynomial
/// `q = |Q| L³ (1 + t2²)⁵ / (t2² − 2√3 t2 − 1)²` is taken from |Q| evaluated directly at 32
/// points of the circle |t2| = 1.25 and an inverse DFT, which is well conditioned; the
/// coefficients above degree 18 come out at rounding level (a test checks).
pub fn t2_polynomial(g: &Geometry, legs: [f64; 3]) -> Poly {
    let c = t2_coefficients(g, legs);
    let p = Poly::new(&c[..=DEGREE]);
    let big = p.max_abs();
    if big > 0.0 {
        p.scale(1.0 / big)
    } else {
        p
    }
}

/// Points of the DFT.
const DFT_POINTS: usize = 32;

/// All 32 coefficients the DFT gives (those above [`DEGREE`] are rounding).
fn t2_coefficients(g: &Geometry, legs: [f64; 3]) -> [f64; DFT_POINTS] {
    let rho = [legs[0] * legs[0], legs[1] * legs[1], legs[2] * legs[2]];
    const RADIUS: f64 = 1.25;
    let sq3 = 3f64.sqrt();
    let one = Complex::new(1.0, 0.0);
    let n = DFT_POINTS;
    let mut values = [Complex::new(0.0, 0.0); DFT_POINTS];
    for (j, v) in values.iter_mut().enumerate() {
        let z = Complex::from_polar(RADIUS, 2.0 * std::f64::consts::PI * j as f64 / n as f64);
        let z2 = z * z;
        let l = one - z2 * z2;
        let d = determinant(&eliminant(g, rho, complex_trig(g, z)));
        let quad = z2 - z * (2.0 * sq3) - one;
        *v = d * l * l * l * (one + z2).powu(5) / (quad * quad);
    }
    let mut c = [0.0; DFT_POINTS];
    for (k, ck) in c.iter_mut().enumerate() {
        let mut sum = Complex::new(0.0, 0.0);
        for (j, v) in values.iter().enumerate() {
            sum += v * Complex::from_polar(
                1.0,
                -2.0 * std::f64::consts::PI * ((j * k) % n) as f64 / n as f64,
            );
        }
        *ck = sum.re / (n as f64 * RADIUS.powi(k as i32));
    }
    c
}

/// The degree of the t2 polynomial.
pub const DEGREE: usize = 18;

fn check_legs(legs: [f64; 3]) -> Result<(), ForwardError> {
    for (i, &r) in legs.iter().enumerate() {
        if !(r.is_finite() && r > 0.0) {
            return Err(ForwardError::Leg {
                leg: i + 1,
                value: r,
            });
        }
    }
    Ok(())
}

fn residual(g: &Geometry, pose: [f64; 3], legs: [f64; 3]) -> f64 {
    let r = frame(g, pose).length;
    (0..3).map(|i| (r[i] - legs[i]).abs()).fold(0.0, f64::max)
}

/// Every pose with these leg lengths, by the elimination (eq. 12–16): all roots of the t2
/// polynomial, then t1 from eq. 13a (both signs: (α, Z_o) and (−α, −Z_o) mirror through the
/// base plane), then Z_o from leg 2's eq. 11 (both signs, kept if they reproduce the legs).
///
/// ```
/// use cadence::model::parallel::{forward_all, Geometry, Pose};
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let pose = Pose { alpha: 0.2, lambda: -0.1, zo: 1.5 };
/// let legs = g.inverse(&pose).unwrap();
/// let found = forward_all(&g, legs).unwrap();
/// assert!(found.solutions.iter().any(|s| (s.pose.alpha - 0.2).abs() < 1e-9
///     && (s.pose.lambda + 0.1).abs() < 1e-9 && (s.pose.zo - 1.5).abs() < 1e-9));
/// ```
pub fn forward_all(g: &Geometry, legs: [f64; 3]) -> Result<ForwardAnalysis, ForwardError> {
    check_legs(legs)?;
    let rho = [legs[0] * legs[0], legs[1] * legs[1], legs[2] * legs[2]];
    let polynomial = t2_polynomial(g, legs);
    let roots = polynomial.roots();
    let mut real_roots: Vec<f64> = Vec::new();
    let mut complex_roots = Vec::new();
    for z in &roots {
        if z.im.abs() <= 1e-7 * (1.0 + z.re.abs()) {
            real_roots.push(polish_on_eliminant(g, rho, polish_real(&polynomial, z.re)));
        } else if z.im > 0.0 {
            // A double real root (a symmetric pose, α = 0) splits into a pair with a small
            // imaginary part under rounding: its real part, polished, is kept as real when
            // |Q| vanishes there.
            if z.im.abs() <= 1e-3 * (1.0 + z.re.abs()) {
                let t = polish_on_eliminant(g, rho, z.re);
                let (v, _) = eliminant_at(g, rho, t);
                let (v_near, _) = eliminant_at(g, rho, t + 1e-3 * (1.0 + t.abs()));
                if v.abs() <= 1e-8 * v_near.abs() {
                    real_roots.push(t);
                    real_roots.push(t);
                    continue;
                }
            }
            let z = polish_complex_on_eliminant(g, rho, *z);
            complex_roots.push([z.re, z.im.abs()]);
            complex_roots.push([z.re, -z.im.abs()]);
        }
    }
    real_roots.sort_by(f64::total_cmp);
    complex_roots.sort_by(|a, b| a[0].total_cmp(&b[0]).then(b[1].total_cmp(&a[1])));
    let scale = legs.iter().fold(0.0f64, |m, r| m.max(*r));
    let mut solutions: Vec<ForwardSolution> = Vec::new();
    for &t2 in &real_roots {
        let lambda = 2.0 * t2.atan();
        let el = eliminant(g, rho, numeric_trig(g, t2));
        let (a1, a2) = (el.a[0], el.a[1]);
        // t1² from eq. 13a; where 13a degenerates (a1 = a2 = 0: a symmetric pose, α = 0 with
        // λ = 0), from the real roots of the cubic 13b instead.
        let mut squares: Vec<f64> = Vec::new();
        if a1 != 0.0 && a1.is_finite() && (-a2 / a1).is_finite() {
            squares.push(-a2 / a1);
        }
        let before = solutions.len();
        for pass in 0..2 {
            if pass == 1 {
                if solutions.len() > before {
                    break;
                }
                let cubic = Poly::new(&[el.b[3], el.b[2], el.b[1], el.b[0]]);
                squares = cubic
                    .roots()
                    .into_iter()
                    .filter(|z| z.im.abs() <= 1e-9 * (1.0 + z.re.abs()))
                    .map(|z| z.re)
                    .collect();
            }
            for &big_t in &squares {
                if big_t < -1e-9 {
                    continue; // α complex
                }
                let t1s = big_t.max(0.0).sqrt();
                for t1 in [t1s, -t1s] {
                    let alpha = 2.0 * t1.atan();
                    // leg 2 at Z_o = 0 gives the rest of eq. 11: r2² = |l_xy|² + (l_z + Z_o)².
                    let l = frame(g, [alpha, lambda, 0.0]).leg[1];
                    let rest = rho[1] - l[0] * l[0] - l[1] * l[1];
                    if rest < -1e-9 * rho[1] {
                        continue;
                    }
                    let root = rest.max(0.0).sqrt();
                    for zo in [-l[2] + root, -l[2] - root] {
                        let pose = [alpha, lambda, zo];
                        let res = residual(g, pose, legs);
                        if res > ACCEPT * scale {
                            continue;
                        }
                        let duplicate = solutions.iter().any(|s| {
                            (s.pose.alpha - alpha).abs() < 1e-9
                                && (s.pose.lambda - lambda).abs() < 1e-9
                                && (s.pose.zo - zo).abs() < 1e-9
                        });
                        if !duplicate {
                            let pose = Pose::from_array(pose);
                            solutions.push(ForwardSolution {
                                t2,
                                t1,
                                pose,
                                full: g.full_pose(&pose),
                                residual: res,
                            });
                        }
                    }
                }
            }
        }
    }
    if solutions.is_empty() {
        return Err(ForwardError::NoAssembly {
            legs,
            real_roots: real_roots.len(),
        });
    }
    solutions.sort_by(|a, b| {
        a.t2.total_cmp(&b.t2)
            .then(a.pose.alpha.total_cmp(&b.pose.alpha))
    });
    Ok(ForwardAnalysis {
        polynomial,
        real_roots,
        complex_roots,
        solutions,
    })
}

fn polish_real(p: &Poly, t: f64) -> f64 {
    p.polish(Complex::new(t, 0.0)).re
}

/// The index of the solution nearest `near` (α and λ in rad, Z_o in m, weighed alike): the
/// continuity choice along a motion.
pub fn nearest(solutions: &[ForwardSolution], near: &Pose) -> Option<usize> {
    let d = |s: &ForwardSolution| {
        (s.pose.alpha - near.alpha).powi(2)
            + (s.pose.lambda - near.lambda).powi(2)
            + (s.pose.zo - near.zo).powi(2)
    };
    (0..solutions.len()).min_by(|&i, &j| d(&solutions[i]).total_cmp(&d(&solutions[j])))
}

/// A converged Newton forward solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSolution {
    /// The pose.
    pub pose: Pose,
    /// Iterations spent.
    pub iterations: usize,
    /// max_i |r_i(pose) − r_i| (m).
    pub residual: f64,
}

/// The forward position by Newton's method on the inverse model from `guess`:
/// θ ← θ − J_θ⁻¹ (r(θ) − r), J_θ = ∂r/∂θ the leg-rate Jacobian, with step halving while the
/// residual does not fall. Allocation-free.
///
/// ```
/// use cadence::model::parallel::{forward_newton, Geometry, Pose};
/// let g = Geometry::new(0.60, 0.40).unwrap();
/// let legs = g.inverse(&Pose { alpha: 0.2, lambda: -0.2, zo: 1.3 }).unwrap();
/// let s = forward_newton(&g, legs, &Pose { alpha: 0.15, lambda: -0.25, zo: 1.25 }).unwrap();
/// assert!((s.pose.alpha - 0.2).abs() < 1e-10 && s.residual < 1e-12);
/// ```
pub fn forward_newton(
    g: &Geometry,
    legs: [f64; 3],
    guess: &Pose,
) -> Result<NewtonSolution, ForwardError> {
    check_legs(legs)?;
    const MAX_ITER: usize = 50;
    let mut theta = guess.as_array();
    let scale = legs.iter().fold(0.0f64, |m, r| m.max(*r));
    let mut res = residual(g, theta, legs);
    for iteration in 0..MAX_ITER {
        if res <= 1e-13 * scale {
            return Ok(NewtonSolution {
                pose: Pose::from_array(theta),
                iterations: iteration,
                residual: res,
            });
        }
        let r = frame(g, theta).length;
        let jac = leg_rate_jacobian(g, theta);
        let inv = inverse(&jac, 1e-12).ok_or(ForwardError::Singular { pose: theta })?;
        let step = mat_vec(&inv, [r[0] - legs[0], r[1] - legs[1], r[2] - legs[2]]);
        let mut k = 1.0;
        loop {
            let trial = [
                theta[0] - k * step[0],
                theta[1] - k * step[1],
                theta[2] - k * step[2],
            ];
            let ok = trial[1].cos().abs() > 1e-9;
            let trial_res = if ok {
                residual(g, trial, legs)
            } else {
                f64::INFINITY
            };
            if trial_res < res || k < 1e-4 {
                if trial_res.is_finite() {
                    theta = trial;
                    res = trial_res;
                }
                break;
            }
            k *= 0.5;
        }
    }
    if res <= 1e-11 * scale {
        return Ok(NewtonSolution {
            pose: Pose::from_array(theta),
            iterations: MAX_ITER,
            residual: res,
        });
    }
    Err(ForwardError::NotConverged {
        guess: guess.as_array(),
        iterations: MAX_ITER,
        residual: res,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn g() -> Geometry {
        Geometry::new(0.60, 0.40).unwrap()
    }

    #[test]
    fn the_c4_terms_cancel_and_q_is_the_resultant() {
        let g = g();
        let rho = [1.65f64.powi(2), 1.62f64.powi(2), 1.63f64.powi(2)];
        let el = eliminant(&g, rho, symbolic_trig(&g));
        for &t in &[-0.7, -0.2, 0.1, 0.45] {
            let scale = el.b.iter().map(|b| b.eval(t).abs()).fold(0.0, f64::max);
            assert!(el.quartic.eval(t).abs() < 1e-12 * scale, "c⁴ at t = {t}");
            // |Q| as a 4 × 4 determinant, numerically.
            let (a1, a2) = (el.a[0].eval(t), el.a[1].eval(t));
            let b: Vec<f64> = el.b.iter().map(|b| b.eval(t)).collect();
            let q = nalgebra::Matrix4::new(
                0.0, 0.0, a1, a2, 0.0, a1, a2, 0.0, a1, a2, 0.0, 0.0, b[0], b[1], b[2], b[3],
            );
            let d = determinant(&el).eval(t);
            assert!(
                (q.determinant() - d).abs() < 1e-9 * d.abs().max(1e-300),
                "{} vs {d}",
                q.determinant()
            );
            // and the direct evaluation agrees with the expansion.
            let (direct, _) = eliminant_at(&g, rho, t);
            assert!((direct - d).abs() < 1e-6 * d.abs(), "{direct} vs {d}");
        }
    }

    #[test]
    fn the_numerator_vanishes_to_the_stated_orders_and_the_dft_polynomial_is_all_of_it() {
        let g = g();
        let legs = [1.65, 1.62, 1.63];
        let rho = legs.map(|r: f64| r * r);
        let det = determinant(&eliminant(&g, rho, symbolic_trig(&g)));
        assert_eq!((det.num.trim(1e-14).degree(), det.pow), (52, 13));
        // order of vanishing of |Q| L¹³ at each spurious root, from |f(z + δ)| ∝ δ^order.
        let sq3 = 3f64.sqrt();
        for (at, order) in [
            (Complex::new(1.0, 0.0), 10.0),
            (Complex::new(-1.0, 0.0), 10.0),
            (Complex::new(0.0, 1.0), 5.0),
            (Complex::new(2.0 + sq3, 0.0), 2.0),
            (Complex::new(sq3 - 2.0, 0.0), 2.0),
        ] {
            let f = |d: f64| {
                let z = at + Complex::new(d, 0.37 * d);
                let l = Complex::new(1.0, 0.0) - z * z * z * z;
                (determinant(&eliminant(&g, rho, complex_trig(&g, z))) * l.powu(13)).norm()
            };
            let measured = (f(1e-2) / f(1e-3)).log10();
            assert!((measured - order).abs() < 0.2, "order at {at}: {measured}");
        }
        // nothing above degree 18.
        let c = t2_coefficients(&g, legs);
        let big = c.iter().fold(0.0f64, |m, x| m.max(x.abs()));
        for (k, x) in c.iter().enumerate().skip(DEGREE + 1) {
            assert!(x.abs() < 1e-12 * big, "coefficient {k} = {x:e} of {big:e}");
        }
        // and the polynomial is |Q| L³ (1 + t²)⁵ / (t² − 2√3 t − 1)² up to scale.
        let p = t2_polynomial(&g, legs);
        let q = |t: f64| {
            let l = 1.0 - t.powi(4);
            eliminant_at(&g, rho, t).0 * l.powi(3) * (1.0 + t * t).powi(5)
                / (t * t - 2.0 * sq3 * t - 1.0).powi(2)
        };
        let k = q(0.7) / p.eval(0.7);
        for &t in &[0.3f64, -0.8, 1.7, -2.2] {
            let scale: f64 = p
                .coefficients()
                .iter()
                .enumerate()
                .map(|(i, c)| c.abs() * t.abs().powi(i as i32))
                .sum();
            assert!(
                (q(t) / k - p.eval(t)).abs() < 1e-10 * scale,
                "t {t}: q/k {} p {}",
                q(t) / k,
                p.eval(t)
            );
        }
    }

    #[test]
    fn every_root_reported_zeroes_the_eliminant_itself_and_the_example_has_8_real() {
        let g = g();
        let legs = [1.65, 1.62, 1.63];
        let rho = legs.map(|r: f64| r * r);
        let found = forward_all(&g, legs).unwrap();
        assert_eq!(found.polynomial.degree(), 18);
        assert_eq!(found.real_roots.len(), 8, "{:?}", found.real_roots);
        assert_eq!(found.complex_roots.len(), 10);
        let d = |z: Complex<f64>| determinant(&eliminant(&g, rho, complex_trig(&g, z))).norm();
        for z in found
            .real_roots
            .iter()
            .map(|r| Complex::new(*r, 0.0))
            .chain(found.complex_roots.iter().map(|c| Complex::new(c[0], c[1])))
        {
            let near = d(z * (1.0 + 1e-4));
            assert!(d(z) < 1e-6 * near, "|Q({z})| = {:e}, nearby {near:e}", d(z));
        }
        // 6 of the 8 real roots give a real α (t1² ≥ 0), each with its mirror: 12 poses.
        assert_eq!(found.solutions.len(), 12);
    }

    #[test]
    fn every_pose_of_a_sweep_is_found_and_newton_agrees_on_every_solution() {
        let g = g();
        let mut n = 0;
        for &(a, l, z) in &[
            (0.2, -0.1, 1.5),
            (-0.5, 0.3, 1.2),
            (0.8, 0.6, 1.8),
            (0.0, 0.0, 1.4),
            (-0.1, -0.9, 1.1),
        ] {
            let legs = g
                .inverse(&Pose {
                    alpha: a,
                    lambda: l,
                    zo: z,
                })
                .unwrap();
            let found = forward_all(&g, legs).unwrap();
            let k = nearest(
                &found.solutions,
                &Pose {
                    alpha: a,
                    lambda: l,
                    zo: z,
                },
            )
            .unwrap();
            let s = found.solutions[k];
            assert!(
                (s.pose.alpha - a).abs() < 1e-8
                    && (s.pose.lambda - l).abs() < 1e-8
                    && (s.pose.zo - z).abs() < 1e-8,
                "{a} {l} {z}: nearest {s:?}"
            );
            for s in &found.solutions {
                let newton = forward_newton(&g, legs, &s.pose).unwrap();
                for (x, y) in newton.pose.as_array().iter().zip(s.pose.as_array()) {
                    // 1e-8: at a symmetric pose (α = 0) t1 = ±√T is a double root, good to √ε.
                    assert!((x - y).abs() < 1e-8, "Newton left {s:?} for {newton:?}");
                }
                n += 1;
            }
            // from a guess a little away from the working pose, Newton comes back to it (at
            // (0.8, 0.6, 1.8) another mode lies 0.014 rad away: the guess must be closer).
            let off = Pose {
                alpha: a + 0.004,
                lambda: l - 0.004,
                zo: z + 0.002,
            };
            let back = forward_newton(&g, legs, &off).unwrap();
            assert!(
                (back.pose.zo - z).abs() < 1e-9
                    && (back.pose.alpha - a).abs() < 1e-9
                    && (back.pose.lambda - l).abs() < 1e-9,
                "{a} {l} {z}: Newton from {off:?} went to {back:?}; solutions {:?}",
                found.solutions.iter().map(|s| s.pose).collect::<Vec<_>>()
            );
            // the mirror through the base plane is always there.
            assert!(found
                .solutions
                .iter()
                .any(|m| (m.pose.alpha + a).abs() < 1e-8 && (m.pose.zo + z).abs() < 1e-8));
        }
        assert!(n >= 10, "{n} solutions checked");
    }

    #[test]
    fn the_paper_s_forward_example_has_real_solutions_that_reproduce_the_legs() {
        let g = Geometry::new(0.60, 0.40).unwrap();
        let found = forward_all(&g, [1.65, 1.62, 1.63]).unwrap();
        assert!(found.solutions.len() >= 2);
        for s in &found.solutions {
            assert!(s.residual <= ACCEPT * 1.65);
        }
        // roots in cm give the same t2 (the eliminant is homogeneous in length).
        let cm = forward_all(&Geometry::new(60.0, 40.0).unwrap(), [165.0, 162.0, 163.0]).unwrap();
        assert_eq!(cm.solutions.len(), found.solutions.len());
        for (a, b) in cm.solutions.iter().zip(&found.solutions) {
            assert!((a.t2 - b.t2).abs() < 1e-9 && (a.pose.zo - 100.0 * b.pose.zo).abs() < 1e-6);
        }
    }

    #[test]
    fn impossible_legs_are_refused_with_the_reason() {
        let g = g();
        assert!(matches!(
            forward_all(&g, [1.6, -1.0, 1.6]),
            Err(ForwardError::Leg { leg: 2, .. })
        ));
        // legs far too different for any pose
        let e = forward_all(&g, [0.1, 3.0, 0.1]).unwrap_err();
        assert!(e.to_string().contains("no assembly"), "{e}");
    }
}
