//! Polynomials in one variable on the stack, exact arithmetic on their coefficients, and all
//! their roots (companion-matrix eigenvalues, polished by Newton's method).

use nalgebra::{Complex, DMatrix};
use std::ops::{Add, Mul, Neg, Sub};

/// Coefficients a polynomial can hold (degree ≤ 63).
pub const CAPACITY: usize = 64;

/// `Σ c_k t^k`, k < `len`.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Poly {
    c: [f64; CAPACITY],
    len: usize,
}

impl Poly {
    /// The zero polynomial.
    pub fn zero() -> Self {
        Poly {
            c: [0.0; CAPACITY],
            len: 0,
        }
    }

    /// From coefficients by ascending power (at most [`CAPACITY`] are kept).
    pub fn new(coefficients: &[f64]) -> Self {
        let mut p = Poly::zero();
        p.len = coefficients.len().min(CAPACITY);
        p.c[..p.len].copy_from_slice(&coefficients[..p.len]);
        p
    }

    /// The constant `x`.
    pub fn constant(x: f64) -> Self {
        Poly::new(&[x])
    }

    /// The coefficients by ascending power.
    pub fn coefficients(&self) -> &[f64] {
        &self.c[..self.len]
    }

    /// The degree of the stored coefficients (leading zeros included until [`Poly::trim`]).
    pub fn degree(&self) -> usize {
        self.len.saturating_sub(1)
    }

    /// Drops leading coefficients below `rel` times the largest.
    pub fn trim(mut self, rel: f64) -> Self {
        let big = self.max_abs();
        while self.len > 1 && self.c[self.len - 1].abs() <= rel * big {
            self.c[self.len - 1] = 0.0;
            self.len -= 1;
        }
        self
    }

    /// The largest coefficient's magnitude.
    pub fn max_abs(&self) -> f64 {
        self.coefficients().iter().fold(0.0, |m, x| m.max(x.abs()))
    }

    /// `k p`.
    pub fn scale(mut self, k: f64) -> Self {
        for x in &mut self.c[..self.len] {
            *x *= k;
        }
        self
    }

    /// p(t) by Horner's rule.
    pub fn eval(&self, t: f64) -> f64 {
        self.coefficients()
            .iter()
            .rev()
            .fold(0.0, |acc, c| acc * t + c)
    }

    /// p(z) and p'(z) at a complex point.
    pub fn eval_complex(&self, z: Complex<f64>) -> (Complex<f64>, Complex<f64>) {
        let mut p = Complex::new(0.0, 0.0);
        let mut d = Complex::new(0.0, 0.0);
        for c in self.coefficients().iter().rev() {
            d = d * z + p;
            p = p * z + Complex::new(*c, 0.0);
        }
        (p, d)
    }

    /// The quotient of `self / divisor` if the remainder is below `rel` times the largest
    /// term the long division subtracted (an exact factor up to rounding: for a divisor
    /// t − r the remainder is p(r), whose rounding grows with |r|ᵏ), else `None`.
    pub fn divide_exact(&self, divisor: &Poly, rel: f64) -> Option<Poly> {
        let d = divisor.trim(0.0);
        let (n, m) = (self.len, d.len);
        if m == 0 || n < m || d.c[m - 1] == 0.0 {
            return None;
        }
        let mut r = self.c;
        let mut q = Poly::zero();
        q.len = n - m + 1;
        let mut scale = self.max_abs();
        for k in (0..q.len).rev() {
            let f = r[k + m - 1] / d.c[m - 1];
            q.c[k] = f;
            for j in 0..m {
                scale = scale.max((f * d.c[j]).abs());
                r[k + j] -= f * d.c[j];
            }
        }
        let residue = r[..m - 1].iter().fold(0.0f64, |a, x| a.max(x.abs()));
        (residue <= rel * scale).then_some(q)
    }

    /// Every root, by the eigenvalues of the companion matrix, each polished by Newton's
    /// method on the polynomial. The companion matrix is a heap matrix (nalgebra's Schur
    /// decomposition); nothing else here allocates.
    pub fn roots(&self) -> Vec<Complex<f64>> {
        let p = self.trim(1e-15);
        let n = p.degree();
        if n == 0 {
            return Vec::new();
        }
        let lead = p.c[n];
        let mut companion = DMatrix::<f64>::zeros(n, n);
        for i in 1..n {
            companion[(i, i - 1)] = 1.0;
        }
        for i in 0..n {
            companion[(i, n - 1)] = -p.c[i] / lead;
        }
        let mut roots: Vec<Complex<f64>> =
            companion.complex_eigenvalues().iter().copied().collect();
        for z in roots.iter_mut() {
            *z = p.polish(*z);
        }
        roots
    }

    /// Newton's method from `z` while it lowers |p|.
    pub fn polish(&self, mut z: Complex<f64>) -> Complex<f64> {
        let (mut value, _) = self.eval_complex(z);
        for _ in 0..8 {
            let (v, d) = self.eval_complex(z);
            if d.norm() == 0.0 {
                break;
            }
            let next = z - v / d;
            let (vn, _) = self.eval_complex(next);
            if vn.norm() >= value.norm() || vn.norm().is_nan() {
                break;
            }
            z = next;
            value = vn;
        }
        z
    }
}

impl Add for Poly {
    type Output = Poly;
    fn add(mut self, o: Poly) -> Poly {
        let len = self.len.max(o.len);
        for k in 0..len {
            self.c[k] += o.c[k];
        }
        self.len = len;
        self
    }
}

impl Sub for Poly {
    type Output = Poly;
    fn sub(self, o: Poly) -> Poly {
        self + (-o)
    }
}

impl Neg for Poly {
    type Output = Poly;
    fn neg(self) -> Poly {
        self.scale(-1.0)
    }
}

impl Mul for Poly {
    type Output = Poly;
    /// The product; terms beyond [`CAPACITY`] are dropped (the eliminant stays below it
    /// by construction: degree 52 at most).
    fn mul(self, o: Poly) -> Poly {
        let mut out = Poly::zero();
        if self.len == 0 || o.len == 0 {
            return out;
        }
        out.len = (self.len + o.len - 1).min(CAPACITY);
        for i in 0..self.len {
            for j in 0..o.len {
                if i + j < CAPACITY {
                    out.c[i + j] += self.c[i] * o.c[j];
                }
            }
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn roots_of_a_known_product_are_found_to_full_precision() {
        // (t − 1)(t + 2)(t − 0.5)(t² + 1)
        let mut p = Poly::new(&[1.0]);
        for f in [[-1.0, 1.0], [2.0, 1.0], [-0.5, 1.0]] {
            p = p * Poly::new(&f);
        }
        p = p * Poly::new(&[1.0, 0.0, 1.0]);
        let mut roots = p.roots();
        roots.sort_by(|a, b| a.re.total_cmp(&b.re).then(a.im.total_cmp(&b.im)));
        let want = [(-2.0, 0.0), (0.0, -1.0), (0.0, 1.0), (0.5, 0.0), (1.0, 0.0)];
        for (z, w) in roots.iter().zip(want) {
            assert!(
                (z.re - w.0).abs() < 1e-13 && (z.im - w.1).abs() < 1e-13,
                "{z} vs {w:?}"
            );
        }
    }

    #[test]
    fn exact_division_finds_factors_and_refuses_non_factors() {
        let f = Poly::new(&[1.0, 0.0, 1.0]);
        let p = Poly::new(&[3.0, -1.0, 2.0]) * f;
        let q = p.divide_exact(&f, 1e-12).unwrap();
        assert_eq!(q.trim(0.0).coefficients(), &[3.0, -1.0, 2.0]);
        assert!(p.divide_exact(&Poly::new(&[1.0, 1.0]), 1e-12).is_none());
    }
}
