//! Tasks: each layer as a step function, independent of transport and clock.
//!
//! A process wraps one task with channels and a clock ([`crate::process`]); [`crate::sim`]
//! wires the same tasks in one process. In lockstep both produce bit-identical results.

mod fast;
mod plant;
mod slow;

pub use fast::{FastOutput, FastTask, Violations};
pub use plant::{Diverged, EnergyBalance, EnergyReport, PlantCounters, PlantTask};
pub use slow::{reference, MpcCounters, SlowTask};

/// FNV-1a over 64-bit words: a cheap, allocation-free fingerprint of a trajectory.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Fingerprint(u64);

impl Default for Fingerprint {
    fn default() -> Self {
        Fingerprint(0xcbf2_9ce4_8422_2325)
    }
}

impl Fingerprint {
    /// Mix in one word.
    #[inline]
    pub fn mix(&mut self, word: u64) {
        for b in word.to_le_bytes() {
            self.0 ^= b as u64;
            self.0 = self.0.wrapping_mul(0x0000_0100_0000_01b3);
        }
    }

    /// The fingerprint so far.
    pub fn value(&self) -> u64 {
        self.0
    }
}
