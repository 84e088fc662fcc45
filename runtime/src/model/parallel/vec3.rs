//! Three-vectors and 3 × 3 matrices over any [`Scalar`], on the stack: the parallel
//! manipulator's kernels are written once over them and run in f64 and in jets.

use crate::ad::Scalar;

/// A 3-vector.
pub type V3<S> = [S; 3];
/// A 3 × 3 matrix, row-major.
pub type M3<S> = [[S; 3]; 3];

/// A constant vector.
pub fn v3<S: Scalar>(x: f64, y: f64, z: f64) -> V3<S> {
    [S::constant(x), S::constant(y), S::constant(z)]
}

/// a + b.
pub fn add<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] + b[0], a[1] + b[1], a[2] + b[2]]
}

/// a − b.
pub fn sub<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

/// k a.
pub fn mul<S: Scalar>(k: S, a: V3<S>) -> V3<S> {
    [k * a[0], k * a[1], k * a[2]]
}

/// a · b.
pub fn dot<S: Scalar>(a: V3<S>, b: V3<S>) -> S {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// a × b.
pub fn cross<S: Scalar>(a: V3<S>, b: V3<S>) -> V3<S> {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// |a|.
pub fn norm<S: Scalar>(a: V3<S>) -> S {
    dot(a, a).sqrt()
}

/// m a.
pub fn mat_vec<S: Scalar>(m: &M3<S>, a: V3<S>) -> V3<S> {
    [dot(m[0], a), dot(m[1], a), dot(m[2], a)]
}

/// mᵀ a.
pub fn mat_t_vec<S: Scalar>(m: &M3<S>, a: V3<S>) -> V3<S> {
    let mut out = [S::zero(); 3];
    for (j, o) in out.iter_mut().enumerate() {
        *o = m[0][j] * a[0] + m[1][j] * a[1] + m[2][j] * a[2];
    }
    out
}

/// a b.
pub fn mat_mul<S: Scalar>(a: &M3<S>, b: &M3<S>) -> M3<S> {
    let mut out = [[S::zero(); 3]; 3];
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = a[i][0] * b[0][j] + a[i][1] * b[1][j] + a[i][2] * b[2][j];
        }
    }
    out
}

/// mᵀ.
pub fn transpose<S: Scalar>(m: &M3<S>) -> M3<S> {
    let mut out = *m;
    for i in 0..3 {
        for j in 0..3 {
            out[i][j] = m[j][i];
        }
    }
    out
}

/// det m.
pub fn det<S: Scalar>(m: &M3<S>) -> S {
    m[0][0] * (m[1][1] * m[2][2] - m[1][2] * m[2][1])
        - m[0][1] * (m[1][0] * m[2][2] - m[1][2] * m[2][0])
        + m[0][2] * (m[1][0] * m[2][1] - m[1][1] * m[2][0])
}

/// m⁻¹ by the adjugate, or `None` when |det m| ≤ `tol` (relative to the norm of m cubed).
pub fn inverse<S: Scalar>(m: &M3<S>, tol: f64) -> Option<M3<S>> {
    let d = det(m);
    let scale: f64 = m
        .iter()
        .flatten()
        .map(|x| x.value().abs())
        .fold(0.0, f64::max);
    if d.value().abs() <= tol * scale * scale * scale || d.value().is_nan() {
        return None;
    }
    let c =
        |r0: usize, c0: usize, r1: usize, c1: usize| m[r0][c0] * m[r1][c1] - m[r0][c1] * m[r1][c0];
    let adj = [
        [c(1, 1, 2, 2), -c(0, 1, 2, 2), c(0, 1, 1, 2)],
        [-c(1, 0, 2, 2), c(0, 0, 2, 2), -c(0, 0, 1, 2)],
        [c(1, 0, 2, 1), -c(0, 0, 2, 1), c(0, 0, 1, 1)],
    ];
    let mut out = adj;
    for row in out.iter_mut() {
        for x in row.iter_mut() {
            *x = *x / d;
        }
    }
    Some(out)
}

/// The values of a vector over jets.
pub fn values<S: Scalar>(a: V3<S>) -> [f64; 3] {
    [a[0].value(), a[1].value(), a[2].value()]
}
