//! Small dense linear algebra on fixed-capacity joint arrays: no heap, no dimension generics.
//! Only the leading `n × n` block is touched.

use crate::dims::MAX_DOF;

/// A joint-space vector on the stack (the first `dof` entries are used).
pub type JointVec = [f64; MAX_DOF];
/// A joint-space matrix on the stack (the leading `dof × dof` block is used).
pub type JointMat = [[f64; MAX_DOF]; MAX_DOF];

/// The zero vector.
pub const ZERO_VEC: JointVec = [0.0; MAX_DOF];
/// The zero matrix.
pub const ZERO_MAT: JointMat = [[0.0; MAX_DOF]; MAX_DOF];

/// Why a factorisation failed.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
pub enum LinalgError {
    /// A pivot was not positive: the matrix is not positive definite.
    #[error("matrix is not positive definite (pivot {index} = {pivot:e})")]
    NotPositiveDefinite {
        /// Row of the failing pivot.
        index: usize,
        /// Its value.
        pivot: f64,
    },
}

/// `y = A x` for the leading `n × n` block.
pub fn mat_vec(n: usize, a: &JointMat, x: &JointVec, y: &mut JointVec) {
    for i in 0..n {
        let mut s = 0.0;
        for j in 0..n {
            s += a[i][j] * x[j];
        }
        y[i] = s;
    }
}

/// [`solve_spd`] for a fixed size N on N × N storage: the same operations in the same order
/// (so the same result to the bit), without zeroing a [`JointMat`] per call.
pub fn solve_spd_fixed<const N: usize>(
    a: &[[f64; N]; N],
    b: &mut JointVec,
) -> Result<(), LinalgError> {
    let mut l = [[0.0; N]; N];
    cholesky_solve(N, a, &mut l, b)
}

/// Solve `A x = b` for symmetric positive definite `A` by Cholesky (A = L Lᵀ). `b` is replaced by
/// `x`; `a` is left untouched.
pub fn solve_spd(n: usize, a: &JointMat, b: &mut JointVec) -> Result<(), LinalgError> {
    let mut l = ZERO_MAT;
    cholesky_solve(n, a, &mut l, b)
}

/// The leading n × n block of `a` factored into `l` (rows of C, zeroed by the caller), then
/// `b` solved in place.
fn cholesky_solve<const C: usize>(
    n: usize,
    a: &[[f64; C]],
    l: &mut [[f64; C]],
    b: &mut JointVec,
) -> Result<(), LinalgError> {
    for j in 0..n {
        let mut d = a[j][j];
        for k in 0..j {
            d -= l[j][k] * l[j][k];
        }
        if d <= 0.0 || !d.is_finite() {
            return Err(LinalgError::NotPositiveDefinite { index: j, pivot: d });
        }
        let d = d.sqrt();
        l[j][j] = d;
        for i in j + 1..n {
            let mut s = a[i][j];
            for k in 0..j {
                s -= l[i][k] * l[j][k];
            }
            l[i][j] = s / d;
        }
    }
    for i in 0..n {
        let mut s = b[i];
        for k in 0..i {
            s -= l[i][k] * b[k];
        }
        b[i] = s / l[i][i];
    }
    for i in (0..n).rev() {
        let mut s = b[i];
        for k in i + 1..n {
            s -= l[k][i] * b[k];
        }
        b[i] = s / l[i][i];
    }
    Ok(())
}

/// Smallest eigenvalue bound check: true when the leading block is symmetric to `tol` and its
/// Cholesky factorisation succeeds.
pub fn is_spd(n: usize, a: &JointMat, tol: f64) -> bool {
    for i in 0..n {
        for j in 0..i {
            if (a[i][j] - a[j][i]).abs() > tol * (1.0 + a[i][j].abs()) {
                return false;
            }
        }
    }
    let mut b = ZERO_VEC;
    b[0] = 1.0;
    solve_spd(n, a, &mut b).is_ok()
}

/// A vector from a slice (missing entries zero, extra ignored).
pub fn vec_from(s: &[f64]) -> JointVec {
    let mut v = ZERO_VEC;
    for (d, x) in v.iter_mut().zip(s) {
        *d = *x;
    }
    v
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn cholesky_solves_and_refuses_indefinite() {
        let mut a = ZERO_MAT;
        a[0][0] = 4.0;
        a[0][1] = 2.0;
        a[1][0] = 2.0;
        a[1][1] = 3.0;
        a[2][2] = 2.0;
        let x = vec_from(&[1.0, -2.0, 0.5]);
        let mut b = ZERO_VEC;
        mat_vec(3, &a, &x, &mut b);
        solve_spd(3, &a, &mut b).unwrap();
        for i in 0..3 {
            assert!((b[i] - x[i]).abs() < 1e-14);
        }
        a[1][1] = 0.5; // det < 0
        let mut b = vec_from(&[1.0, 1.0, 1.0]);
        assert!(matches!(
            solve_spd(3, &a, &mut b),
            Err(LinalgError::NotPositiveDefinite { index: 1, .. })
        ));
        assert!(!is_spd(3, &a, 1e-12));
    }
}
