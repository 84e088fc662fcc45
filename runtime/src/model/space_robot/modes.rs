//! The assumed modes of one arm (eq. 22–23): quasi-comparison functions, the clamped-free
//! beam's eigenfunctions for odd k and the clamped-clamped beam's for even k, and the body
//! integrals of eq. 30 and the stiffness of eq. 33, by Gauss–Legendre quadrature once.

/// Modes per arm.
pub const MODES: usize = 5;

/// λ_k of the k-th quasi-comparison function and its σ_k.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ModeShape {
    /// λ_k: the root of cos λ cosh λ = −1 (clamped-free, odd k) or = +1 (clamped-clamped,
    /// even k).
    pub lambda: f64,
    /// σ_k.
    pub sigma: f64,
}

/// The n-th root (n = 1, 2, ...) of cos λ cosh λ = s (s = −1 clamped-free, +1 clamped-clamped),
/// by Newton from the asymptote (2n − 1)π/2 (clamped-free) or (2n + 1)π/2 (clamped-clamped).
pub fn beam_root(n: usize, s: f64) -> f64 {
    let k = if s < 0.0 { 2 * n - 1 } else { 2 * n + 1 } as f64;
    let mut x = k * std::f64::consts::FRAC_PI_2;
    for _ in 0..50 {
        let f = x.cos() * x.cosh() - s;
        let d = -x.sin() * x.cosh() + x.cos() * x.sinh();
        let step = f / d;
        x -= step;
        if step.abs() < 1e-15 * x {
            break;
        }
    }
    x
}

/// The five shapes of eq. 23 in order: CF1, CC1, CF2, CC2, CF3.
pub fn shapes() -> [ModeShape; MODES] {
    let mut out = [ModeShape {
        lambda: 0.0,
        sigma: 0.0,
    }; MODES];
    for (k, o) in out.iter_mut().enumerate() {
        let n = k / 2 + 1;
        let (lambda, sigma) = if k % 2 == 0 {
            let l = beam_root(n, -1.0);
            (l, (l.sinh() - l.sin()) / (l.cosh() + l.cos()))
        } else {
            let l = beam_root(n, 1.0);
            (l, (l.cosh() - l.cos()) / (l.sinh() - l.sin()))
        };
        *o = ModeShape { lambda, sigma };
    }
    out
}

/// φ_k, φ_k' and φ_k'' at x on an arm of length `len`.
pub fn eval(shape: &ModeShape, x: f64, len: f64) -> [f64; 3] {
    let a = shape.lambda / len;
    let s = a * x;
    let (ch, sh, c, sn) = (s.cosh(), s.sinh(), s.cos(), s.sin());
    let sg = shape.sigma;
    [
        ch - c - sg * (sh - sn),
        a * (sh + sn - sg * (ch - c)),
        a * a * (ch + c - sg * (sh + sn)),
    ]
}

/// What the dynamics needs of one arm (eq. 30, 33), uniform: mass per length ρ, bending
/// stiffness EI, length L.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ArmIntegrals {
    /// m = ∫ρ.
    pub mass: f64,
    /// S = ∫ρx.
    pub first_moment: f64,
    /// I = ∫ρx².
    pub inertia: f64,
    /// Φ̄ = ∫ρΦ.
    pub phi_bar: [f64; MODES],
    /// Φ̃ = ∫ρxΦ.
    pub phi_tilde: [f64; MODES],
    /// Λ = ∫ρΦΦᵀ.
    pub lambda: [[f64; MODES]; MODES],
    /// K = ∫EI Φ''Φ''ᵀ.
    pub stiffness: [[f64; MODES]; MODES],
    /// Φ(L): the tip displacement per mode.
    pub tip: [f64; MODES],
    /// Φ'(L): the tip slope per mode.
    pub tip_slope: [f64; MODES],
    /// L.
    pub length: f64,
}

/// 10-point Gauss–Legendre nodes and weights on [−1, 1].
const GAUSS: [(f64, f64); 10] = [
    (-0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
    (-0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (-0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (-0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (-0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.148_874_338_981_631_2, 0.295_524_224_714_752_9),
    (0.433_395_394_129_247_2, 0.269_266_719_309_996_4),
    (0.679_409_568_299_024_4, 0.219_086_362_515_982),
    (0.865_063_366_688_984_5, 0.149_451_349_150_580_6),
    (0.973_906_528_517_171_7, 0.066_671_344_308_688_14),
];

/// Panels of the composite rule: 10 points each, exact for polynomials to degree 19 per
/// panel; the shapes vary on the scale L/λ₅ ≈ L/8.
const PANELS: usize = 16;

impl ArmIntegrals {
    /// The integrals of a uniform arm.
    pub fn uniform(mass: f64, length: f64, ei: f64) -> Self {
        let rho = mass / length;
        let sh = shapes();
        let mut out = ArmIntegrals {
            mass,
            first_moment: mass * length / 2.0,
            inertia: mass * length * length / 3.0,
            phi_bar: [0.0; MODES],
            phi_tilde: [0.0; MODES],
            lambda: [[0.0; MODES]; MODES],
            stiffness: [[0.0; MODES]; MODES],
            tip: [0.0; MODES],
            tip_slope: [0.0; MODES],
            length,
        };
        let h = length / PANELS as f64;
        for p in 0..PANELS {
            for (node, weight) in GAUSS {
                let x = h * (p as f64 + 0.5 * (node + 1.0));
                let w = 0.5 * h * weight;
                let v: Vec<[f64; 3]> = sh.iter().map(|s| eval(s, x, length)).collect();
                for i in 0..MODES {
                    out.phi_bar[i] += w * rho * v[i][0];
                    out.phi_tilde[i] += w * rho * x * v[i][0];
                    for j in 0..MODES {
                        out.lambda[i][j] += w * rho * v[i][0] * v[j][0];
                        out.stiffness[i][j] += w * ei * v[i][2] * v[j][2];
                    }
                }
            }
        }
        for (i, s) in sh.iter().enumerate() {
            let v = eval(s, length, length);
            out.tip[i] = v[0];
            out.tip_slope[i] = v[1];
        }
        out
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_beam_roots_are_the_textbook_ones() {
        assert!((beam_root(1, -1.0) - 1.875_104_068_711_961).abs() < 1e-12);
        assert!((beam_root(2, -1.0) - 4.694_091_132_974_175).abs() < 1e-12);
        assert!((beam_root(1, 1.0) - 4.730_040_744_862_704).abs() < 1e-12);
        assert!((beam_root(2, 1.0) - 7.853_204_624_095_838).abs() < 1e-12);
    }

    #[test]
    fn the_shapes_meet_their_boundary_conditions() {
        let len = 10.0;
        for (k, s) in shapes().iter().enumerate() {
            let at0 = eval(s, 0.0, len);
            assert!(
                at0[0].abs() < 1e-12 && at0[1].abs() < 1e-12,
                "clamped at 0: {k}"
            );
            let tip = eval(s, len, len);
            if k % 2 == 0 {
                // free: no moment, no shear (φ''' = a³(sh − sn − σ(ch + c)))
                let a = s.lambda / len;
                let x = s.lambda;
                let third = a * a * a * (x.sinh() - x.sin() - s.sigma * (x.cosh() + x.cos()));
                assert!(
                    tip[2].abs() < 1e-9 * a * a && third.abs() < 1e-9 * a * a * a,
                    "free at L: {k}"
                );
            } else {
                assert!(
                    tip[0].abs() < 1e-9 && tip[1].abs() < 1e-9,
                    "clamped at L: {k}"
                );
            }
        }
    }
}
