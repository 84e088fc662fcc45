//! Bounds of a model over a box of configurations: the largest diagonal inertia `M_ii(q)` and
//! the largest gravity load `|g_i(q)|` per coordinate. They size what a coordinate's actuator
//! can do at worst: the acceleration left after holding gravity, `(τ_max − g_max) / M_max`.
//!
//! The box is sampled (a grid for up to four coordinates, seeded pseudo-random points beyond),
//! not searched: a bound between samples can be a little higher, which the users of these
//! bounds cover with a margin.
//!
//! ```
//! use cadence::model::bounds::over_box;
//! use cadence::model::DoubleIntegrator;
//! use cadence::model::linalg::vec_from;
//! let m = DoubleIntegrator::new(&[2.0, 4.0]);
//! let b = over_box(&m, &vec_from(&[-1.0, -1.0]), &vec_from(&[1.0, 1.0]));
//! assert_eq!((b.inertia_max[0], b.inertia_max[1]), (2.0, 4.0));
//! assert_eq!(b.gravity_max[0], 0.0);
//! ```

use super::linalg::{JointVec, ZERO_MAT, ZERO_VEC};
use super::Manipulator;
use crate::rng::SplitMix64;

/// Grid points per coordinate for up to [`GRID_DOF`] coordinates.
const GRID_POINTS: usize = 9;
/// The largest system sampled on a full grid.
const GRID_DOF: usize = 4;
/// Pseudo-random samples beyond [`GRID_DOF`] coordinates (plus the box's centre).
const RANDOM_SAMPLES: usize = 8192;

/// What [`over_box`] found.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ConfigurationBounds {
    /// Largest `M_ii(q)` per coordinate.
    pub inertia_max: JointVec,
    /// Largest `|g_i(q)|` per coordinate.
    pub gravity_max: JointVec,
    /// Configurations evaluated.
    pub samples: usize,
}

/// Bounds of `model` over the box `lo ≤ q ≤ hi` (finite bounds).
pub fn over_box(model: &dyn Manipulator, lo: &JointVec, hi: &JointVec) -> ConfigurationBounds {
    let n = model.dof();
    let mut b = ConfigurationBounds {
        inertia_max: ZERO_VEC,
        gravity_max: ZERO_VEC,
        samples: 0,
    };
    let mut visit = |q: &JointVec| {
        let mut m = ZERO_MAT;
        let mut g = ZERO_VEC;
        model.mass_matrix(q, &mut m);
        model.gravity(q, &mut g);
        for i in 0..n {
            b.inertia_max[i] = b.inertia_max[i].max(m[i][i]);
            b.gravity_max[i] = b.gravity_max[i].max(g[i].abs());
        }
        b.samples += 1;
    };
    let at = |i: usize, s: f64| lo[i] + s * (hi[i] - lo[i]);
    if n <= GRID_DOF {
        let total = GRID_POINTS.pow(n as u32);
        for k in 0..total {
            let mut q = ZERO_VEC;
            let mut rest = k;
            for i in 0..n {
                q[i] = at(i, (rest % GRID_POINTS) as f64 / (GRID_POINTS - 1) as f64);
                rest /= GRID_POINTS;
            }
            visit(&q);
        }
    } else {
        let mut rng = SplitMix64::new(0x5afe_5709, 0);
        let mut q = ZERO_VEC;
        for i in 0..n {
            q[i] = at(i, 0.5);
        }
        visit(&q);
        for _ in 0..RANDOM_SAMPLES {
            for i in 0..n {
                q[i] = at(i, rng.unit());
            }
            visit(&q);
        }
    }
    b
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::linalg::vec_from;
    use crate::model::{Puma560, Puma560Params};

    #[test]
    fn the_puma_bounds_hold_at_the_configurations_where_they_peak() {
        let m = Puma560::new(Puma560Params::default());
        let (lo, hi) = (
            vec_from(&[-1.83, -2.71, -3.49]),
            vec_from(&[1.83, 2.71, 3.49]),
        );
        let b = over_box(&m, &lo, &hi);
        assert_eq!(b.samples, 729);
        // A finer search finds no gravity load more than 2 % above the grid's bound, and none
        // of the grid's values exceeds what the model gives there.
        let mut finest: f64 = 0.0;
        for k2 in 0..=60 {
            for k3 in 0..=60 {
                let q = vec_from(&[
                    0.0,
                    lo[1] + k2 as f64 * (hi[1] - lo[1]) / 60.0,
                    lo[2] + k3 as f64 * (hi[2] - lo[2]) / 60.0,
                ]);
                let mut g = ZERO_VEC;
                m.gravity(&q, &mut g);
                finest = finest.max(g[1].abs());
            }
        }
        assert!(
            b.gravity_max[1] <= finest * (1.0 + 1e-12),
            "{} > {finest}",
            b.gravity_max[1]
        );
        assert!(
            b.gravity_max[1] >= finest * 0.98,
            "{} < {finest}",
            b.gravity_max[1]
        );
        assert_eq!(b.gravity_max[0], 0.0, "joint 1 turns about the vertical");
        for q in [[0.3, -1.0, 2.0], [1.8, 2.7, -3.4], [-0.5, 0.1, 0.2]] {
            let mut mm = ZERO_MAT;
            m.mass_matrix(&vec_from(&q), &mut mm);
            for i in 0..3 {
                assert!(mm[i][i] <= b.inertia_max[i] * 1.05, "{q:?} joint {i}");
            }
        }
    }
}
