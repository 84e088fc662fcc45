//! The condensed problem's matrices, built once at setup: the prediction `S_u`, the weighted
//! prediction `S_uᵀ W`, the cost's Hessian `P` and the constraint matrix `A`, as triplets in
//! the order Clarabel's CSC is built from (the order is part of the numbers: a change moves
//! the solver's results in their last digits).

use super::JointBounds;
use crate::control::lqr::LqDesign;

/// A sparse matrix as (row, column, value) triplets.
pub(super) struct Triplets {
    pub rows: Vec<usize>,
    pub cols: Vec<usize>,
    pub vals: Vec<f64>,
}

impl Triplets {
    fn new() -> Self {
        Triplets {
            rows: Vec::new(),
            cols: Vec::new(),
            vals: Vec::new(),
        }
    }

    fn push(&mut self, row: usize, col: usize, val: f64) {
        self.rows.push(row);
        self.cols.push(col);
        self.vals.push(val);
    }
}

/// S_u (2N × N, row-major: q_1, q̇_1, …, q_N, q̇_N) of the double integrator with period `t`:
/// `q_k = … + Σ_{j<k} T²(k−1−j+½) u_j`, `q̇_k = … + Σ_{j<k} T u_j`.
pub(super) fn prediction(n: usize, t: f64) -> Vec<f64> {
    let mut su = vec![0.0; 2 * n * n];
    for k in 1..=n {
        for j in 0..k {
            su[(2 * (k - 1)) * n + j] = t * t * ((k - 1 - j) as f64 + 0.5);
            su[(2 * (k - 1) + 1) * n + j] = t;
        }
    }
    su
}

/// S_uᵀ W (N × 2N, row-major), W = blockdiag(Q, …, Q, Π) with Q = diag of the LQ design's
/// weights (kept explicit with the design rather than recovered from Π's equation).
pub(super) fn weighted_prediction(n: usize, su: &[f64], lq: &LqDesign) -> Vec<f64> {
    let q_diag = lq.q_diag;
    let w = |row: usize, col: usize| -> f64 {
        let k = row / 2;
        if row / 2 != col / 2 {
            return 0.0;
        }
        if k == n - 1 {
            lq.pi[(row % 2, col % 2)]
        } else if row == col {
            q_diag[row % 2]
        } else {
            0.0
        }
    };
    let mut sutw = vec![0.0; n * 2 * n];
    for i in 0..n {
        for c in 0..2 * n {
            let mut s = 0.0;
            for rrow in 0..2 * n {
                let wv = w(rrow, c);
                if wv != 0.0 {
                    s += su[rrow * n + i] * wv;
                }
            }
            sutw[i * 2 * n + c] = s;
        }
    }
    sutw
}

/// P = 2 (S_uᵀ W S_u + R I), its upper triangle column by column.
pub(super) fn hessian(n: usize, su: &[f64], sutw: &[f64], r: f64) -> Triplets {
    let mut p = Triplets::new();
    for col in 0..n {
        for row in 0..=col {
            let mut s = 0.0;
            for c in 0..2 * n {
                s += sutw[row * 2 * n + c] * su[c * n + col];
            }
            if row == col {
                s += r;
            }
            p.push(row, col, 2.0 * s);
        }
    }
    p
}

/// Rows of A: ±I for the inputs (2N), ±S_u for the states (4N), the cone (3).
pub(super) fn constraint_rows(n: usize) -> usize {
    6 * n + 3
}

/// A: ±I for the inputs, ±S_u rows for the states, then the cone rows −Lᵀ S_u,N (`lt` = Lᵀ,
/// Π = L Lᵀ; the cone's first row, the level, has no entry in A).
pub(super) fn constraints(n: usize, su: &[f64], lt: &[[f64; 2]; 2]) -> Triplets {
    let mut a = Triplets::new();
    for k in 0..n {
        a.push(k, k, 1.0);
        a.push(n + k, k, -1.0);
    }
    for row in 0..2 * n {
        for j in 0..n {
            let v = su[row * n + j];
            if v != 0.0 {
                a.push(2 * n + row, j, v);
                a.push(4 * n + row, j, -v);
            }
        }
    }
    for (cone_row, lrow) in lt.iter().enumerate() {
        for j in 0..n {
            let v =
                -(lrow[0] * su[(2 * (n - 1)) * n + j] + lrow[1] * su[(2 * (n - 1) + 1) * n + j]);
            if v != 0.0 {
                a.push(6 * n + 1 + cone_row, j, v);
            }
        }
    }
    a
}

/// b at rest on the reference: every bound slack, the cone's level √ρ.
pub(super) fn at_rest(n: usize, bounds: &JointBounds) -> Vec<f64> {
    let mut b = vec![0.0; constraint_rows(n)];
    b[..2 * n].fill(bounds.u_max);
    for k in 0..n {
        b[2 * n + 2 * k] = bounds.q_max;
        b[2 * n + 2 * k + 1] = bounds.qd_max;
        b[4 * n + 2 * k] = bounds.q_max;
        b[4 * n + 2 * k + 1] = bounds.qd_max;
    }
    b[6 * n] = bounds.rho.sqrt();
    b
}
