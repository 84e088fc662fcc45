/// Release times of a periodic loop: `r_k = epoch + phase + k·period`, ns.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct ReleaseSchedule {
    /// Run epoch, absolute ns on the loop's clock.
    pub epoch_ns: u64,
    /// Offset of this loop's releases from the epoch, ns.
    pub phase_ns: u64,
    /// Period, ns (> 0).
    pub period_ns: u64,
}

impl ReleaseSchedule {
    /// Release time of cycle `k`.
    pub fn release_time(&self, k: u64) -> u64 {
        self.epoch_ns + self.phase_ns + k * self.period_ns
    }

    /// The first cycle whose release is strictly after `t_ns`.
    pub fn first_release_after(&self, t_ns: u64) -> u64 {
        let origin = self.epoch_ns + self.phase_ns;
        if t_ns < origin {
            0
        } else {
            (t_ns - origin) / self.period_ns + 1
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn releases_are_absolute_and_first_after_is_strict() {
        let s = ReleaseSchedule {
            epoch_ns: 1_000,
            phase_ns: 200,
            period_ns: 1_000,
        };
        assert_eq!(s.release_time(0), 1_200);
        assert_eq!(s.release_time(3), 4_200);
        assert_eq!(s.first_release_after(0), 0);
        assert_eq!(s.first_release_after(1_199), 0);
        assert_eq!(s.first_release_after(1_200), 1);
        assert_eq!(s.first_release_after(4_199), 3);
        assert_eq!(s.first_release_after(4_200), 4);
    }
}
