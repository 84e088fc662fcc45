//! `cadence-bench`: the benchmarks behind `scripts/bench` (`cadence_processes::bench`), with the
//! global allocator that counts their allocations during each measured part.

use std::alloc::{GlobalAlloc, Layout, System};
use std::process::ExitCode;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};

struct Counting;
static ALLOCATIONS: AtomicU64 = AtomicU64::new(0);
/// Set when the measured part starts and `CADENCE_BENCH_TRACE_ALLOC` is set: the next
/// allocation prints its backtrace (to find which call allocates).
static TRACE_NEXT: AtomicBool = AtomicBool::new(false);

/// Count an allocation; print the backtrace of the first one after [`arm_trace`].
fn counted() {
    ALLOCATIONS.fetch_add(1, Ordering::Relaxed);
    if TRACE_NEXT.swap(false, Ordering::Relaxed) {
        // The capture allocates too; the flag is already down, so it does not recurse.
        let bt = std::backtrace::Backtrace::force_capture();
        eprintln!("cadence-bench: first allocation of the measured part:\n{bt}");
    }
}

/// The counter, as the benchmarks see it.
struct Counter;

impl cadence_processes::bench::meter::Allocations for Counter {
    fn count(&self) -> u64 {
        ALLOCATIONS.load(Ordering::Relaxed)
    }

    /// Arm the trace when asked for (`CADENCE_BENCH_TRACE_ALLOC`).
    fn arm(&self) {
        if std::env::var_os("CADENCE_BENCH_TRACE_ALLOC").is_some() {
            TRACE_NEXT.store(true, Ordering::Relaxed);
        }
    }

    /// Disarm: what allocates afterwards (a teardown) is not the measured part's.
    fn disarm(&self) {
        TRACE_NEXT.store(false, Ordering::Relaxed);
    }
}

unsafe impl GlobalAlloc for Counting {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        counted();
        unsafe { System.alloc(layout) }
    }
    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        unsafe { System.dealloc(ptr, layout) }
    }
    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        counted();
        unsafe { System.realloc(ptr, layout, new_size) }
    }
}

#[global_allocator]
static GLOBAL: Counting = Counting;

fn main() -> ExitCode {
    cadence_processes::bench::main(&Counter)
}
