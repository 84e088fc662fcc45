//! The sines of joint angles that one evaluation of the dynamics has already computed, kept
//! for the other terms of the same evaluation (the seed-000 η disturbance needs sin q_i, and
//! the PUMA's closed form computes sin q₂ and sin q₃ for its own terms): each sine is computed
//! once per evaluation instead of twice.
//!
//! A kept sine is the very value `q.sin()` returns: the model keeps the sine of its
//! `sin_cos`, which is `(q.sin(), q.cos())` by definition, so a term that reads a kept sine
//! computes what it computed before, to the bit (the unit tests check both).

use super::linalg::{JointVec, ZERO_VEC};

/// Sines of joint angles kept by one evaluation, for joints `0..MAX_DOF`.
///
/// ```
/// use cadence::model::JointSines;
/// let mut s = JointSines::default();
/// s.keep(1, 0.5f64.sin());
/// assert_eq!(s.sin(1, 0.5), 0.5f64.sin()); // kept
/// assert_eq!(s.sin(0, 0.25), 0.25f64.sin()); // computed
/// ```
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct JointSines {
    /// Bit i set: `s[i]` holds sin q_i of this evaluation.
    kept: u32,
    s: JointVec,
}

impl Default for JointSines {
    fn default() -> Self {
        JointSines {
            kept: 0,
            s: ZERO_VEC,
        }
    }
}

impl JointSines {
    /// Keep `sin_q`, the sine of joint `i`'s angle in this evaluation.
    #[inline]
    pub fn keep(&mut self, i: usize, sin_q: f64) {
        self.kept |= 1 << i;
        self.s[i] = sin_q;
    }

    /// sin q for joint `i` at angle `q`: the kept value if the model computed it in this
    /// evaluation (at this same `q`), else computed here.
    #[inline]
    pub fn sin(&self, i: usize, q: f64) -> f64 {
        if self.kept & (1 << i) != 0 {
            self.s[i]
        } else {
            q.sin()
        }
    }

    /// Which joints have a kept sine (bit i for joint i).
    pub fn kept(&self) -> u32 {
        self.kept
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn nothing_is_kept_by_default_and_every_sine_is_computed() {
        let s = JointSines::default();
        assert_eq!(s.kept(), 0);
        for (i, q) in [0.3, -1.2, 2.9].iter().enumerate() {
            assert_eq!(s.sin(i, *q).to_bits(), q.sin().to_bits());
        }
    }

    /// What the models keep is the first half of `sin_cos`; reading it must give what
    /// `sin` gives, to the bit, over the angles an arm reaches and far beyond.
    #[test]
    fn the_sine_of_sin_cos_is_the_sine_to_the_bit() {
        let mut x: u64 = 0x9e37_79b9_7f4a_7c15;
        for k in 0..200_000 {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            let scale = [0.01, 1.0, 4.0, 40.0, 1e4][k % 5];
            let q = ((x >> 11) as f64 / (1u64 << 53) as f64 - 0.5) * 2.0 * scale;
            let q = core::hint::black_box(q);
            let mut s = JointSines::default();
            s.keep(2, q.sin_cos().0);
            let direct = core::hint::black_box(q).sin();
            assert_eq!(s.sin(2, q).to_bits(), direct.to_bits(), "q = {q:e}");
        }
    }
}
