use crate::metrics::{IntervalSeries, LatencyHistogram};

/// The four instants of one cycle, ns on the loop's clock.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub struct CycleTimes {
    /// Planned release r_k.
    pub release_ns: u64,
    /// When the loop woke.
    pub wake_ns: u64,
    /// When computing started (inputs read).
    pub start_ns: u64,
    /// When outputs were published.
    pub end_ns: u64,
}

/// What one cycle was.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct CycleVerdict {
    /// Response time exceeded the deadline.
    pub deadline_miss: bool,
    /// The cycle ended past the next release.
    pub overrun: bool,
}

/// Per-loop histograms and counters. Recording allocates nothing and takes no lock.
#[derive(Debug, Clone)]
pub struct LoopMetrics {
    /// Period, ns.
    pub period_ns: u64,
    /// Relative deadline D, ns.
    pub deadline_ns: u64,
    /// wake − release.
    pub wakeup: LatencyHistogram,
    /// end − start.
    pub compute: LatencyHistogram,
    /// end − release.
    pub response: LatencyHistogram,
    /// now − publish time of the newest primary input.
    pub input_age: LatencyHistogram,
    /// Cycles run.
    pub cycles: u64,
    /// Cycles with response > deadline.
    pub deadline_misses: u64,
    /// Cycles that ended past the next release.
    pub overruns: u64,
    /// Releases skipped after overruns.
    pub skipped_releases: u64,
    /// Time-resolved wake-up latency and response time (interval log), when enabled.
    pub intervals: Option<Box<[IntervalSeries; 2]>>,
}

impl LoopMetrics {
    /// Also keep wake-up latency and response time per interval of `interval_ns`, for at most
    /// `max_intervals` intervals (allocated now, so recording stays allocation-free), timed
    /// from the run epoch `epoch_ns` (CLOCK_MONOTONIC), which was `wall_epoch_ns` on the wall
    /// clock.
    pub fn enable_intervals(
        &mut self,
        interval_ns: u64,
        max_intervals: usize,
        epoch_ns: u64,
        wall_epoch_ns: u64,
    ) {
        self.reserve_intervals(interval_ns, max_intervals);
        self.time_intervals_from(epoch_ns, wall_epoch_ns);
    }

    /// Allocate the interval series of [`LoopMetrics::enable_intervals`] now, before the run
    /// (64 intervals of two series are 11 MB: faulted in at the epoch they would hold up the
    /// first cycles); [`LoopMetrics::time_intervals_from`] times them once the epoch is known.
    pub fn reserve_intervals(&mut self, interval_ns: u64, max_intervals: usize) {
        let series = || IntervalSeries::new(interval_ns, max_intervals);
        self.intervals = Some(Box::new([series(), series()]));
    }

    /// Time the reserved interval series from the run epoch (see
    /// [`LoopMetrics::enable_intervals`]).
    pub fn time_intervals_from(&mut self, epoch_ns: u64, wall_epoch_ns: u64) {
        if let Some(iv) = self.intervals.as_mut() {
            for s in iv.iter_mut() {
                s.set_origin(epoch_ns, wall_epoch_ns);
            }
        }
    }

    /// Empty metrics for a loop with this period and deadline.
    pub fn new(period_ns: u64, deadline_ns: u64) -> Self {
        LoopMetrics {
            period_ns,
            deadline_ns,
            wakeup: LatencyHistogram::new(),
            compute: LatencyHistogram::new(),
            response: LatencyHistogram::new(),
            input_age: LatencyHistogram::new(),
            cycles: 0,
            deadline_misses: 0,
            overruns: 0,
            skipped_releases: 0,
            intervals: None,
        }
    }

    /// Record one cycle.
    #[inline]
    pub fn record(&mut self, t: &CycleTimes) -> CycleVerdict {
        let response = t.end_ns.saturating_sub(t.release_ns);
        self.wakeup.record(t.wake_ns.saturating_sub(t.release_ns));
        self.compute.record(t.end_ns.saturating_sub(t.start_ns));
        self.response.record(response);
        if let Some(iv) = self.intervals.as_mut() {
            iv[0].record(t.release_ns, t.wake_ns.saturating_sub(t.release_ns));
            iv[1].record(t.release_ns, response);
        }
        self.cycles += 1;
        let verdict = CycleVerdict {
            deadline_miss: response > self.deadline_ns,
            overrun: response >= self.period_ns,
        };
        self.deadline_misses += verdict.deadline_miss as u64;
        self.overruns += verdict.overrun as u64;
        verdict
    }

    /// Record the age of the newest input, ns.
    #[inline]
    pub fn record_input_age(&mut self, age_ns: u64) {
        self.input_age.record(age_ns);
    }

    /// Totals and percentiles for the report.
    pub fn summary(&self) -> LoopSummary {
        LoopSummary {
            period_us: self.period_ns as f64 / 1000.0,
            deadline_us: self.deadline_ns as f64 / 1000.0,
            cycles: self.cycles,
            deadline_misses: self.deadline_misses,
            overruns: self.overruns,
            skipped_releases: self.skipped_releases,
            wakeup_latency_us: self.wakeup.summary_us(),
            compute_us: self.compute.summary_us(),
            response_us: self.response.summary_us(),
            input_age_us: self.input_age.summary_us(),
        }
    }
}

pub use crate::stats::LoopSummary;
