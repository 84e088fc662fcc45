//! The rest states of an elastic plant: with the unactuated coordinates (links, modes) at
//! given positions, where must the actuated ones (motors) stand so that the springs hold the
//! unactuated ones against gravity? At rest the unactuated rows of the equations of motion
//! read `g_u(q) + (K q)_u = 0`; for the actuated coordinates that is the linear system
//! `K_ua q_a = −g_u(q) − K_uu q_u`, solved here (by fixed-point iteration should gravity on
//! the unactuated rows depend on the actuated coordinates too).

use super::linalg::{JointVec, ZERO_VEC};
use super::Manipulator;

/// The rest state with the unactuated coordinates at `unactuated` (in model order), or why
/// there is none.
///
/// ```
/// use cadence::model::{equilibrium::rest_state, ElasticJoint, ElasticJointParams};
/// let arm = ElasticJoint::new(ElasticJointParams::default());
/// let q = rest_state(&arm, &[0.0, 0.0]).unwrap();
/// // Motor 1 where link 1 is, motor 2 winding spring 2 by p7/K2 to hold link 2 level.
/// assert!((q[2]).abs() < 1e-15 && (q[3] - 0.25).abs() < 1e-15);
/// ```
pub fn rest_state(model: &dyn Manipulator, unactuated: &[f64]) -> Result<JointVec, String> {
    let n = model.dof();
    let (Some(k), Some(b)) = (model.stiffness(), model.input_matrix()) else {
        return Err("the model has no elastic coordinates: every rest state is a choice".into());
    };
    let m = model.inputs();
    let actuated: Vec<usize> = (0..n).filter(|&i| (0..m).any(|j| b[i][j] != 0.0)).collect();
    let free: Vec<usize> = (0..n).filter(|i| !actuated.contains(i)).collect();
    if free.len() != unactuated.len() {
        return Err(format!(
            "{} positions given for {} unactuated coordinates",
            unactuated.len(),
            free.len()
        ));
    }
    if free.len() != actuated.len() {
        return Err(format!(
            "{} unactuated and {} actuated coordinates: the springs do not fix the rest state",
            free.len(),
            actuated.len()
        ));
    }
    let mut q = ZERO_VEC;
    for (i, &c) in free.iter().enumerate() {
        q[c] = unactuated[i];
        // Start each actuated coordinate where its unactuated partner is.
        q[actuated[i]] = unactuated[i];
    }
    let r = free.len();
    for _ in 0..50 {
        let mut g = ZERO_VEC;
        model.gravity(&q, &mut g);
        // a x = rhs with a = K_ua, rhs = −g_u − K_uu q_u.
        let mut a = [[0.0; 16]; 16];
        let mut rhs = [0.0; 16];
        for (row, &u) in free.iter().enumerate() {
            rhs[row] = -g[u] - free.iter().map(|&c| k[u][c] * q[c]).sum::<f64>();
            for (col, &c) in actuated.iter().enumerate() {
                a[row][col] = k[u][c];
            }
        }
        let x = solve(r, &mut a, &mut rhs)?;
        let mut change = 0.0f64;
        for (col, &c) in actuated.iter().enumerate() {
            change = change.max((q[c] - x[col]).abs());
            q[c] = x[col];
        }
        if change < 1e-14 {
            return Ok(q);
        }
    }
    Err("the fixed-point iteration for the rest state did not converge".into())
}

/// Gaussian elimination with partial pivoting on the leading `r` rows.
fn solve(r: usize, a: &mut [[f64; 16]; 16], b: &mut [f64; 16]) -> Result<[f64; 16], String> {
    for c in 0..r {
        let p = (c..r)
            .max_by(|&i, &j| a[i][c].abs().total_cmp(&a[j][c].abs()))
            .unwrap_or(c);
        if a[p][c].abs() < 1e-300 {
            return Err(
                "the springs between unactuated and actuated coordinates are singular".into(),
            );
        }
        a.swap(c, p);
        b.swap(c, p);
        for i in c + 1..r {
            let f = a[i][c] / a[c][c];
            for j in c..r {
                a[i][j] -= f * a[c][j];
            }
            b[i] -= f * b[c];
        }
    }
    let mut x = [0.0; 16];
    for c in (0..r).rev() {
        let s: f64 = (c + 1..r).map(|j| a[c][j] * x[j]).sum();
        x[c] = (b[c] - s) / a[c][c];
    }
    Ok(x)
}
