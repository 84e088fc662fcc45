use super::{CycleTimes, CycleVerdict, LoopMetrics, ReleaseSchedule};
use crate::time::Clock;

/// One release of a periodic loop.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct Release {
    /// Cycle index k.
    pub k: u64,
    /// Planned release time r_k.
    pub release_ns: u64,
    /// When the loop woke.
    pub wake_ns: u64,
}

/// A periodic loop on clock `C`: sleeps to each absolute release, accounts each cycle, and after
/// an overrun skips to the first release after the cycle's end.
///
/// ```
/// use cadence::loops::{PeriodicLoop, ReleaseSchedule};
/// use cadence::time::{monotonic_ns, Monotonic};
/// let schedule = ReleaseSchedule { epoch_ns: monotonic_ns(), phase_ns: 0, period_ns: 1_000_000 };
/// let mut lp = PeriodicLoop::new(Monotonic::default(), schedule, 1_000_000);
/// for _ in 0..3 {
///     let r = lp.wait_release();
///     let start = lp.now_ns();
///     // ... read inputs, compute, publish ...
///     lp.finish(&r, start);
/// }
/// assert_eq!(lp.metrics.cycles, 3);
/// ```
pub struct PeriodicLoop<C: Clock> {
    clock: C,
    /// The release times.
    pub schedule: ReleaseSchedule,
    /// Per-cycle accounting.
    pub metrics: LoopMetrics,
    next_k: u64,
}

impl<C: Clock> PeriodicLoop<C> {
    /// A loop starting at cycle 0 of `schedule`, with relative deadline `deadline_ns`.
    pub fn new(clock: C, schedule: ReleaseSchedule, deadline_ns: u64) -> Self {
        PeriodicLoop {
            clock,
            schedule,
            metrics: LoopMetrics::new(schedule.period_ns, deadline_ns),
            next_k: 0,
        }
    }

    /// Time the releases, and the interval logs if reserved, from the run epoch `epoch_ns`,
    /// which was `wall_epoch_ns` on the wall clock: a loop built before the start barrier (its
    /// histograms allocated there, not at the epoch) learns its epoch here.
    pub fn start_at(&mut self, epoch_ns: u64, wall_epoch_ns: u64) {
        self.schedule.epoch_ns = epoch_ns;
        self.metrics.time_intervals_from(epoch_ns, wall_epoch_ns);
    }

    /// Now on the loop's clock.
    pub fn now_ns(&mut self) -> u64 {
        self.clock.now_ns()
    }

    /// Index of the next release.
    pub fn next_k(&self) -> u64 {
        self.next_k
    }

    /// Sleep until the next release and return it.
    pub fn wait_release(&mut self) -> Release {
        let k = self.next_k;
        let release_ns = self.schedule.release_time(k);
        let wake_ns = self.clock.sleep_until(release_ns);
        Release {
            k,
            release_ns,
            wake_ns,
        }
    }

    /// Close the cycle of `release` that started computing at `start_ns`; the end is now.
    pub fn finish(&mut self, release: &Release, start_ns: u64) -> CycleVerdict {
        let end_ns = self.clock.now_ns();
        self.finish_at(release, start_ns, end_ns)
    }

    /// Close the cycle with an explicit end time.
    pub fn finish_at(&mut self, release: &Release, start_ns: u64, end_ns: u64) -> CycleVerdict {
        let verdict = self.metrics.record(&CycleTimes {
            release_ns: release.release_ns,
            wake_ns: release.wake_ns,
            start_ns,
            end_ns,
        });
        let next = release.k + 1;
        if end_ns >= self.schedule.release_time(next) {
            // Overrun: run the next cycle at the first release still ahead, never late ones.
            let resume = self.schedule.first_release_after(end_ns);
            self.metrics.skipped_releases += resume - next;
            self.next_k = resume;
        } else {
            self.next_k = next;
        }
        verdict
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A clock that jumps to each requested wake time plus a scripted lateness, and advances by
    /// scripted compute times when read.
    struct FakeClock {
        now: u64,
        lateness: Vec<u64>,
        compute: Vec<u64>,
        cycle: usize,
    }

    impl Clock for FakeClock {
        fn now_ns(&mut self) -> u64 {
            self.now
        }
        fn sleep_until(&mut self, t: u64) -> u64 {
            let late = self.lateness.get(self.cycle).copied().unwrap_or(0);
            self.now = self.now.max(t) + late;
            self.now
        }
    }

    impl FakeClock {
        fn compute(&mut self) {
            self.now += self.compute.get(self.cycle).copied().unwrap_or(0);
            self.cycle += 1;
        }
    }

    fn run(
        lateness: Vec<u64>,
        compute: Vec<u64>,
        deadline: u64,
    ) -> (PeriodicLoop<FakeClock>, Vec<Release>) {
        let n = compute.len();
        let clock = FakeClock {
            now: 0,
            lateness,
            compute,
            cycle: 0,
        };
        let schedule = ReleaseSchedule {
            epoch_ns: 10_000,
            phase_ns: 100,
            period_ns: 1_000,
        };
        let mut lp = PeriodicLoop::new(clock, schedule, deadline);
        let mut releases = Vec::new();
        for _ in 0..n {
            let r = lp.wait_release();
            let start = lp.now_ns();
            lp.clock.compute();
            lp.finish(&r, start);
            releases.push(r);
        }
        (lp, releases)
    }

    #[test]
    fn on_time_cycles_follow_the_absolute_schedule() {
        let (lp, rel) = run(vec![5; 4], vec![200; 4], 1_000);
        let ks: Vec<u64> = rel.iter().map(|r| r.k).collect();
        assert_eq!(ks, [0, 1, 2, 3]);
        assert_eq!(rel[3].release_ns, 10_000 + 100 + 3_000);
        assert_eq!(lp.metrics.cycles, 4);
        assert_eq!(lp.metrics.deadline_misses, 0);
        assert_eq!(lp.metrics.overruns, 0);
        assert_eq!(lp.metrics.wakeup.max_ns(), 5);
        assert_eq!(lp.metrics.compute.max_ns(), 200);
        assert_eq!(lp.metrics.response.max_ns(), 205);
    }

    #[test]
    fn a_late_cycle_inside_the_period_is_a_miss_but_not_an_overrun() {
        // Deadline 500 ns: a 600 ns response misses it, the next release is still ahead.
        let (lp, rel) = run(vec![0; 3], vec![100, 600, 100], 500);
        assert_eq!(lp.metrics.deadline_misses, 1);
        assert_eq!(lp.metrics.overruns, 0);
        assert_eq!(rel.iter().map(|r| r.k).collect::<Vec<_>>(), [0, 1, 2]);
    }

    #[test]
    fn an_overrun_skips_to_the_next_release_ahead_without_drift() {
        // Cycle 1 computes 2.5 periods: it ends at r_1 + 2500, past r_2 and r_3, before r_4.
        let (lp, rel) = run(vec![0; 4], vec![100, 2_500, 100, 100], 1_000);
        let ks: Vec<u64> = rel.iter().map(|r| r.k).collect();
        assert_eq!(ks, [0, 1, 4, 5]);
        assert_eq!(lp.metrics.overruns, 1);
        assert_eq!(lp.metrics.deadline_misses, 1);
        assert_eq!(lp.metrics.skipped_releases, 2);
        // Releases after the overrun are still on the original grid.
        assert_eq!(rel[2].release_ns, 10_100 + 4 * 1_000);
    }

    #[test]
    fn a_late_wake_is_wakeup_latency_and_counts_toward_response() {
        let (lp, _) = run(vec![0, 700, 0], vec![400, 400, 400], 1_000);
        assert_eq!(lp.metrics.wakeup.max_ns(), 700);
        assert_eq!(lp.metrics.response.max_ns(), 1_100);
        assert_eq!(lp.metrics.deadline_misses, 1);
        assert_eq!(lp.metrics.overruns, 1);
        // 1100 ns after r_1 is past r_2 but before r_3: r_2 is skipped.
        assert_eq!(lp.metrics.skipped_releases, 1);
    }

    #[test]
    fn ending_exactly_at_the_next_release_is_an_overrun() {
        let (lp, rel) = run(vec![0; 2], vec![1_000, 0], 2_000);
        assert_eq!(lp.metrics.overruns, 1);
        assert_eq!(lp.metrics.deadline_misses, 0);
        assert_eq!(rel[1].k, 2);
    }
}
