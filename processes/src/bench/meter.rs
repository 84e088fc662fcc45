//! The bench binary's meter: the clock, the histogram, and the allocation counter of its
//! global allocator (which only the binary can install; it lends it here as [`Allocations`]).

use cadence::experiments::bench::Meter;
use cadence::metrics::LatencyHistogram;
use cadence::time::monotonic_ns;
use serde_json::{json, Value};

/// The binary's allocation counter.
pub trait Allocations: Sync {
    /// Allocations so far.
    fn count(&self) -> u64;
    /// A measured part starts: arm the backtrace of its first allocation (when asked for).
    fn arm(&self);
    /// It ended: disarm.
    fn disarm(&self);
}

/// A latency distribution as bench.json holds it: mean, p50, p99, p999, max (µs), samples,
/// allocations.
pub fn summary(h: &LatencyHistogram, allocations: u64) -> Value {
    let s = h.summary_us();
    json!({
        "mean": s.mean, "p50": s.p50, "p99": s.p99, "p999": s.p999, "max": s.max,
        "samples": s.count, "allocations": allocations,
    })
}

/// The meter over the binary's counter.
pub struct CountingMeter<'a> {
    /// The counter.
    pub allocations: &'a dyn Allocations,
}

impl CountingMeter<'_> {
    /// Start counting a measured part: the count now.
    pub fn start(&self) -> u64 {
        self.allocations.arm();
        self.allocations.count()
    }

    /// End it: the count now.
    pub fn stop(&self) -> u64 {
        self.allocations.disarm();
        self.allocations.count()
    }
}

impl Meter for CountingMeter<'_> {
    fn batched(&self, samples: u64, batch: u64, f: &mut dyn FnMut(u64)) -> Value {
        for i in 0..batch * 10 {
            f(i);
        }
        let mut hist = LatencyHistogram::new();
        let before = self.start();
        let mut i = 0;
        for _ in 0..samples {
            let t0 = monotonic_ns();
            for _ in 0..batch {
                f(i);
                i += 1;
            }
            let t1 = monotonic_ns();
            hist.record((t1 - t0) / batch);
        }
        let allocations = self.stop() - before;
        summary(&hist, allocations)
    }

    fn allocations(&self) -> u64 {
        self.allocations.count()
    }

    fn start(&self) -> u64 {
        CountingMeter::start(self)
    }

    fn stop(&self) -> u64 {
        CountingMeter::stop(self)
    }
}
