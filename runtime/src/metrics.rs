//! Latency histograms (HdrHistogram, ns, 3 significant digits) and their text formats.
//!
//! Recording is allocation- and lock-free: the histogram's buckets are sized once at creation
//! and values beyond its range saturate at the top bucket instead of growing it.

use hdrhistogram::Histogram;
use std::fmt::Write as _;

/// Largest value a latency histogram holds before it saturates: 60 s in ns.
pub const MAX_TRACKABLE_NS: u64 = 60_000_000_000;

/// A latency histogram in ns.
#[derive(Debug, Clone)]
pub struct LatencyHistogram {
    hist: Histogram<u64>,
}

impl Default for LatencyHistogram {
    fn default() -> Self {
        Self::new()
    }
}

impl LatencyHistogram {
    /// An empty histogram from 1 ns to [`MAX_TRACKABLE_NS`], 3 significant digits.
    pub fn new() -> Self {
        // Bounds are constants that hdrhistogram accepts: 1 <= low, high >= 2 * low, sigfig 3.
        let hist = Histogram::new_with_bounds(1, MAX_TRACKABLE_NS, 3)
            .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"));
        LatencyHistogram { hist }
    }

    /// Record one value, ns. Allocation-free; values beyond the range saturate.
    #[inline]
    pub fn record(&mut self, ns: u64) {
        self.hist.saturating_record(ns.max(1));
    }

    /// Values recorded.
    pub fn len(&self) -> u64 {
        self.hist.len()
    }

    /// Add every value of another histogram (e.g. one interval of an interval log); values
    /// beyond this one's range saturate.
    pub fn add(&mut self, other: &Histogram<u64>) {
        for v in other.iter_recorded() {
            let value = other.highest_equivalent(v.value_iterated_to());
            let _ = self
                .hist
                .record_n(value.clamp(1, MAX_TRACKABLE_NS), v.count_at_value());
        }
    }

    /// Values above `ns` (at the histogram's resolution).
    pub fn count_above(&self, ns: u64) -> u64 {
        if self.hist.is_empty() {
            return 0;
        }
        self.hist.len() - self.hist.count_between(0, ns)
    }

    /// True when nothing was recorded.
    pub fn is_empty(&self) -> bool {
        self.hist.is_empty()
    }

    /// Value at quantile `q` in ns (0 when empty).
    pub fn quantile_ns(&self, q: f64) -> u64 {
        if self.hist.is_empty() {
            0
        } else {
            self.hist.value_at_quantile(q)
        }
    }

    /// Largest value recorded, ns (0 when empty).
    pub fn max_ns(&self) -> u64 {
        if self.hist.is_empty() {
            0
        } else {
            self.hist.max()
        }
    }

    /// Add another histogram's counts.
    pub fn merge(&mut self, other: &LatencyHistogram) {
        // Same bounds on both sides, so addition cannot fail.
        let _ = self.hist.add(&other.hist);
    }

    /// Percentile summary in µs.
    pub fn summary_us(&self) -> Percentiles {
        let us = |ns: u64| ns as f64 / 1000.0;
        Percentiles {
            p50: us(self.quantile_ns(0.5)),
            p90: us(self.quantile_ns(0.9)),
            p99: us(self.quantile_ns(0.99)),
            p999: us(self.quantile_ns(0.999)),
            max: us(self.max_ns()),
            mean: if self.is_empty() {
                0.0
            } else {
                self.hist.mean() / 1000.0
            },
            min: if self.is_empty() {
                0.0
            } else {
                us(self.hist.min())
            },
            std: if self.is_empty() {
                0.0
            } else {
                self.hist.stdev() / 1000.0
            },
            count: self.len(),
        }
    }

    /// The histogram in HdrHistogram's standard percentile-distribution text (`.hgrm`), values
    /// in µs (`outputValueUnitScalingRatio` 1000), 5 ticks per half distance: the format of
    /// `Histogram.outputPercentileDistribution` that HdrHistogram's plotters read.
    pub fn to_hgrm(&self) -> String {
        let scale = 1000.0;
        let mut out = String::new();
        let _ = writeln!(
            out,
            "{:>12} {:>14} {:>10} {:>14}\n",
            "Value", "Percentile", "TotalCount", "1/(1-Percentile)"
        );
        if !self.hist.is_empty() {
            let mut total = 0u64;
            for v in self.hist.iter_quantiles(5) {
                total += v.count_since_last_iteration();
                let p = v.quantile_iterated_to();
                let value = v.value_iterated_to() as f64 / scale;
                if p < 1.0 {
                    let _ = writeln!(
                        out,
                        "{:>12.3} {:>2.12} {:>10} {:>14.2}",
                        value,
                        p,
                        total,
                        1.0 / (1.0 - p)
                    );
                } else {
                    let _ = writeln!(out, "{:>12.3} {:>2.12} {:>10}", value, p, total);
                }
            }
        }
        let (mean, std, max) = if self.hist.is_empty() {
            (0.0, 0.0, 0.0)
        } else {
            (
                self.hist.mean() / scale,
                self.hist.stdev() / scale,
                self.hist.max() as f64 / scale,
            )
        };
        let _ = writeln!(
            out,
            "#[Mean    = {mean:>12.3}, StdDeviation   = {std:>12.3}]"
        );
        let _ = writeln!(
            out,
            "#[Max     = {max:>12.3}, Total count    = {:>12}]",
            self.hist.len()
        );
        let buckets = self.hist.buckets();
        // Sub-buckets per bucket for 3 significant digits: 2^ceil(log2(2·10³)) = 2048, as
        // HdrHistogram computes it (the Rust crate does not expose the number).
        let sub = 2048;
        let _ = writeln!(
            out,
            "#[Buckets = {buckets:>12}, SubBuckets     = {sub:>12}]"
        );
        out
    }
}

pub use crate::stats::Percentiles;

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn percentiles_of_a_known_distribution() {
        let mut h = LatencyHistogram::new();
        for v in 1..=1000u64 {
            h.record(v * 1000); // 1..1000 µs
        }
        let s = h.summary_us();
        assert_eq!(s.count, 1000);
        assert!((s.p50 - 500.0).abs() <= 1.0, "{s:?}");
        assert!((s.p99 - 990.0).abs() <= 1.0, "{s:?}");
        assert!((s.max - 1000.0).abs() <= 1.0, "{s:?}");
        assert!((s.mean - 500.5).abs() <= 1.0, "{s:?}");
    }

    #[test]
    fn values_beyond_the_range_saturate_instead_of_failing() {
        let mut h = LatencyHistogram::new();
        h.record(u64::MAX);
        h.record(0);
        assert_eq!(h.len(), 2);
        assert!(h.max_ns() >= MAX_TRACKABLE_NS / 2);
    }

    #[test]
    fn hgrm_has_the_standard_header_rows_and_footer() {
        let mut h = LatencyHistogram::new();
        for v in [10_000u64, 20_000, 30_000, 40_000] {
            h.record(v);
        }
        let text = h.to_hgrm();
        let mut lines = text.lines();
        let head = lines.next().unwrap();
        for col in ["Value", "Percentile", "TotalCount", "1/(1-Percentile)"] {
            assert!(head.contains(col));
        }
        let rows: Vec<&str> = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.trim().is_empty() && !l.contains("Value"))
            .collect();
        assert!(rows.len() >= 4, "{text}");
        // The last row is the max at percentile 1 with the total count.
        let last: Vec<&str> = rows.last().unwrap().split_whitespace().collect();
        assert!((last[0].parse::<f64>().unwrap() - 40.0).abs() < 0.05);
        assert_eq!(last[1].parse::<f64>().unwrap(), 1.0);
        assert_eq!(last[2], "4");
        assert!(text.contains("#[Mean    ="));
        assert!(text.contains("Total count    =            4]"));
    }
}

/// A time-resolved series of latency histograms (one per interval), for HdrHistogram's interval
/// log format (`.hlog`, readable by HistogramLogProcessor and HdrHistogram's plotters).
/// All slots are allocated at construction: recording and rotating allocate nothing. Past the
/// last slot, further intervals accumulate into it (its duration says so).
///
/// Interval histograms have 3 significant digits (as the `.hgrm` files) and hold values up to
/// [`INTERVAL_MAX_NS`]; a larger one is recorded as that bound (the whole-run histograms keep
/// it exactly). Counts are `u32`: an interval of a 1 kHz loop holds a few hundred samples.
#[derive(Debug, Clone)]
pub struct IntervalSeries {
    current: Histogram<u32>,
    slots: Vec<Histogram<u32>>,
    spans: Vec<(u64, u64)>,
    used: usize,
    interval_ns: u64,
    origin_ns: Option<u64>,
    wall_origin_ns: Option<u64>,
    interval_start_ns: u64,
}

/// Largest value an interval histogram holds: 1 s in ns. With 3 significant digits from 1 ns,
/// one slot is 86 KB.
pub const INTERVAL_MAX_NS: u64 = 1_000_000_000;

fn interval_histogram() -> Histogram<u32> {
    Histogram::new_with_bounds(1, INTERVAL_MAX_NS, 3)
        .unwrap_or_else(|_| unreachable!("constant histogram bounds are valid"))
}

impl IntervalSeries {
    /// A series of at most `max_intervals` intervals of `interval_ns` each, timed from its
    /// first sample.
    pub fn new(interval_ns: u64, max_intervals: usize) -> Self {
        let n = max_intervals.max(1);
        IntervalSeries {
            current: interval_histogram(),
            slots: (0..n).map(|_| interval_histogram()).collect(),
            spans: vec![(0, 0); n],
            used: 0,
            interval_ns: interval_ns.max(1),
            origin_ns: None,
            wall_origin_ns: None,
            interval_start_ns: 0,
        }
    }

    /// Time the intervals from `origin_ns` (the clock of [`IntervalSeries::record`]'s `t_ns`:
    /// the run epoch), which was `wall_origin_ns` on the wall clock (ns since the Unix epoch):
    /// the log's `StartTime` and `BaseTime`, so a reader places the intervals on the
    /// recording's timeline.
    pub fn with_origin(mut self, origin_ns: u64, wall_origin_ns: u64) -> Self {
        self.set_origin(origin_ns, wall_origin_ns);
        self
    }

    /// [`IntervalSeries::with_origin`] in place, before the first sample.
    pub fn set_origin(&mut self, origin_ns: u64, wall_origin_ns: u64) {
        self.origin_ns = Some(origin_ns);
        self.wall_origin_ns = Some(wall_origin_ns);
    }

    fn rotate(&mut self, end_ns: u64) {
        if self.current.is_empty() {
            self.interval_start_ns = end_ns;
            return;
        }
        let i = self.used.min(self.slots.len() - 1);
        if self.used < self.slots.len() {
            self.slots[i].reset();
            self.spans[i] = (self.interval_start_ns, end_ns);
            self.used += 1;
        } else {
            self.spans[i].1 = end_ns;
        }
        // Same bounds on both sides: the addition neither fails nor allocates.
        let _ = self.slots[i].add(&self.current);
        self.current.reset();
        self.interval_start_ns = end_ns;
    }

    /// Record `value_ns` observed at time `t_ns` (any monotonic clock).
    #[inline]
    pub fn record(&mut self, t_ns: u64, value_ns: u64) {
        let origin = *self.origin_ns.get_or_insert(t_ns);
        let t = t_ns.saturating_sub(origin);
        if t >= self.interval_start_ns + self.interval_ns {
            let boundary = t - (t - self.interval_start_ns) % self.interval_ns;
            self.rotate(boundary);
        }
        self.current.saturating_record(value_ns.max(1));
    }

    /// Intervals completed (after [`IntervalSeries::to_hlog`] also the last partial one).
    pub fn intervals(&self) -> usize {
        self.used
    }

    /// The series in HdrHistogram's interval log format, values in ns, each interval tagged
    /// `tag`; the last partial interval is closed first.
    pub fn to_hlog(&mut self, tag: &str) -> String {
        let end = self.interval_start_ns + self.interval_ns;
        self.rotate(end);
        let mut out = Vec::new();
        let mut serializer = hdrhistogram::serialization::V2DeflateSerializer::new();
        let tag = hdrhistogram::serialization::interval_log::Tag::new(tag);
        let mut builder =
            hdrhistogram::serialization::interval_log::IntervalLogWriterBuilder::new();
        builder
            .add_comment("Cadence loop latency, ns; interval maxima in µs")
            .with_max_value_divisor(1000.0);
        if let Some(wall) = self.wall_origin_ns {
            let at = std::time::UNIX_EPOCH + std::time::Duration::from_nanos(wall);
            builder.with_start_time(at).with_base_time(at);
        }
        if let Ok(mut w) = builder.begin_log_with(&mut out, &mut serializer) {
            for i in 0..self.used {
                let (a, b) = self.spans[i];
                let _ = w.write_histogram(
                    &self.slots[i],
                    std::time::Duration::from_nanos(a),
                    std::time::Duration::from_nanos(b.saturating_sub(a)),
                    tag,
                );
            }
        }
        String::from_utf8(out).unwrap_or_default()
    }
}

/// One interval read back from an interval log.
#[derive(Debug, Clone)]
pub struct LoggedInterval {
    /// Start, s after the log's origin (its `BaseTime`: the run epoch).
    pub start_s: f64,
    /// Length, s.
    pub duration_s: f64,
    /// The interval's histogram, ns.
    pub histogram: Histogram<u64>,
}

/// Read an interval log written by [`IntervalSeries::to_hlog`] (unreadable entries are
/// skipped).
pub fn read_hlog(text: &str) -> Vec<LoggedInterval> {
    use hdrhistogram::serialization::interval_log::{IntervalLogIterator, LogEntry};
    let mut out = Vec::new();
    for item in IntervalLogIterator::new(text.as_bytes()) {
        let Ok(LogEntry::Interval(h)) = item else {
            continue;
        };
        let Ok(bytes) = base64::Engine::decode(
            &base64::engine::general_purpose::STANDARD,
            h.encoded_histogram(),
        ) else {
            continue;
        };
        let Ok(histogram) =
            hdrhistogram::serialization::Deserializer::new().deserialize(&mut bytes.as_slice())
        else {
            continue;
        };
        out.push(LoggedInterval {
            start_s: h.start_timestamp().as_secs_f64(),
            duration_s: h.duration().as_secs_f64(),
            histogram,
        });
    }
    out
}

#[cfg(test)]
mod interval_tests {
    use super::*;

    #[test]
    fn intervals_rotate_on_time_and_read_back_with_their_counts() {
        let mut s = IntervalSeries::new(1_000_000, 8);
        // 3 ms of samples every 100 µs: 10 per interval; then a gap of 2 ms (no empty intervals).
        for k in 0..30u64 {
            s.record(5_000_000 + k * 100_000, 1_000 + k);
        }
        s.record(5_000_000 + 5_000_000, 7_000);
        let text = s.to_hlog("fast.wakeup");
        assert_eq!(s.intervals(), 4);
        let back: Vec<(u64, u64)> = read_hlog(&text)
            .iter()
            .map(|i| ((i.start_s * 1e3).round() as u64, i.histogram.len()))
            .collect();
        assert_eq!(back, vec![(0, 10), (1, 10), (2, 10), (5, 1)]);
        let mut counts = Vec::new();
        for item in
            hdrhistogram::serialization::interval_log::IntervalLogIterator::new(text.as_bytes())
        {
            if let Ok(hdrhistogram::serialization::interval_log::LogEntry::Interval(h)) = item {
                assert_eq!(h.tag().map(|t| t.as_str()), Some("fast.wakeup"));
                let bytes = base64::Engine::decode(
                    &base64::engine::general_purpose::STANDARD,
                    h.encoded_histogram(),
                )
                .unwrap();
                let hist: Histogram<u64> = hdrhistogram::serialization::Deserializer::new()
                    .deserialize(&mut bytes.as_slice())
                    .unwrap();
                counts.push(hist.len());
            }
        }
        assert_eq!(counts, vec![10, 10, 10, 1], "{text}");
    }

    #[test]
    fn intervals_merge_into_a_histogram_and_count_what_exceeds_a_deadline() {
        let mut s = IntervalSeries::new(1_000_000, 4);
        for k in 0..20u64 {
            s.record(k * 100_000, if k % 5 == 0 { 900_000 } else { 100_000 });
        }
        let ivs = read_hlog(&s.to_hlog("x"));
        let mut all = LatencyHistogram::new();
        for iv in &ivs {
            all.add(&iv.histogram);
        }
        assert_eq!(all.len(), 20);
        assert_eq!(all.count_above(500_000), 4);
        assert_eq!(all.count_above(1_000_000), 0);
        assert!((all.max_ns() as f64 - 900_000.0).abs() < 10_000.0);
    }

    #[test]
    fn past_the_last_slot_intervals_accumulate() {
        let mut s = IntervalSeries::new(1_000, 2);
        for k in 0..10u64 {
            s.record(k * 1_000, 5);
        }
        let _ = s.to_hlog("x");
        assert_eq!(s.intervals(), 2);
    }
}
