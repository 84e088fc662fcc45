//! Shards: one deterministic part of N of a batch of runs (a sweep, a comparison over seeds,
//! a fault campaign), so the parts run on different machines and merge into the whole.
//!
//! The runs of a batch are numbered in one fixed order; run k belongs to shard k mod N + 1
//! (round robin, so every shard gets a share of every grid point, fault and seed). Nothing
//! here schedules the shards: each is an independent command for an existing scheduler.

use serde::{Deserialize, Serialize};
use std::path::Path;

/// Part `index` (1-based) of `count`, given as `I/N`.
///
/// ```
/// use cadence_processes::batch::shard::Shard;
/// let s: Shard = "2/3".parse().unwrap();
/// assert!(s.holds(1) && s.holds(4) && !s.holds(0));
/// ```
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct Shard {
    /// 1..=count.
    pub index: u64,
    /// Number of shards.
    pub count: u64,
}

/// `--shard` is not `I/N` with 1 ≤ I ≤ N.
#[derive(Debug, Clone, PartialEq, Eq, thiserror::Error)]
#[error("--shard '{0}': expected I/N with 1 ≤ I ≤ N")]
pub struct ShardParseError(pub String);

impl std::str::FromStr for Shard {
    type Err = ShardParseError;

    fn from_str(s: &str) -> Result<Self, ShardParseError> {
        let bad = || ShardParseError(s.to_string());
        let (i, n) = s.split_once('/').ok_or_else(bad)?;
        let (index, count): (u64, u64) = (
            i.trim().parse().map_err(|_| bad())?,
            n.trim().parse().map_err(|_| bad())?,
        );
        if count == 0 || index == 0 || index > count {
            return Err(bad());
        }
        Ok(Shard { index, count })
    }
}

impl std::fmt::Display for Shard {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl Shard {
    /// Whether run `index` (0-based, in the batch's fixed order) belongs to this shard.
    pub fn holds(&self, index: usize) -> bool {
        index as u64 % self.count == self.index - 1
    }
}

/// Whether run `index` is in `shard` (every run when there is no shard).
pub fn holds(shard: Option<Shard>, index: usize) -> bool {
    shard.is_none_or(|s| s.holds(index))
}

/// FNV-1a of `bytes`, as 16 hex digits: a batch merges only with parts run from the same
/// scenario text, wherever its file lies on each machine.
pub fn fnv1a(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for b in bytes {
        h ^= u64::from(*b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}

/// The digest of a file's bytes, or an error naming the file.
pub fn digest_file(path: &Path) -> Result<String, String> {
    std::fs::read(path)
        .map(|b| fnv1a(&b))
        .map_err(|e| format!("{}: {e}", path.display()))
}

/// Makes `out` an empty directory for a merge's outputs: a used one is refused unless `force`
/// clears it.
pub fn prepare_merge_out(out: &Path, force: bool) -> Result<(), String> {
    let used = std::fs::read_dir(out).is_ok_and(|mut d| d.next().is_some());
    if used && !force {
        return Err(format!(
            "--out {}: holds files: refused (--force clears it)",
            out.display()
        ));
    }
    if used {
        std::fs::remove_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))?;
    }
    std::fs::create_dir_all(out).map_err(|e| format!("{}: {e}", out.display()))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shards_parse_and_partition_in_round_robin() {
        for bad in ["0/3", "4/3", "1/0", "x/2", "2", "1/2/3", ""] {
            assert!(bad.parse::<Shard>().is_err(), "{bad}");
        }
        let shards: Vec<Shard> = (1..=3).map(|i| format!("{i}/3").parse().unwrap()).collect();
        for k in 0..20 {
            assert_eq!(shards.iter().filter(|s| s.holds(k)).count(), 1, "run {k}");
            assert!(shards[k % 3].holds(k));
        }
        assert!(holds(None, 7));
        assert_eq!(shards[1].to_string(), "2/3");
    }

    #[test]
    fn the_digest_is_fnv1a() {
        // Reference values of 64-bit FNV-1a.
        assert_eq!(fnv1a(b""), "cbf29ce484222325");
        assert_eq!(fnv1a(b"a"), "af63dc4c8601ec8c");
    }
}
