//! Clocks: CLOCK_MONOTONIC readings and absolute-deadline sleeps.

fn clock_ns(clock: libc::clockid_t) -> u64 {
    let mut ts = libc::timespec {
        tv_sec: 0,
        tv_nsec: 0,
    };
    // SAFETY: `ts` is a valid, writable timespec; both clocks used here always exist on Linux.
    unsafe { libc::clock_gettime(clock, &mut ts) };
    ts.tv_sec as u64 * 1_000_000_000 + ts.tv_nsec as u64
}

/// CLOCK_MONOTONIC now, ns.
pub fn monotonic_ns() -> u64 {
    clock_ns(libc::CLOCK_MONOTONIC)
}

/// CLOCK_REALTIME now, ns since the Unix epoch (for log time stamps only; never for control).
pub fn wall_clock_ns() -> u64 {
    clock_ns(libc::CLOCK_REALTIME)
}

/// The wall-clock time (ns since the Unix epoch) of the CLOCK_MONOTONIC instant `mono_ns`.
/// The two clocks are read as a pair, between two monotonic reads, five times; the pair with
/// the tightest bracket wins, so a preemption between the reads (a VM stalls for ms) does not
/// shift the answer. Every process that maps the run's epoch this way agrees to within
/// microseconds.
pub fn wall_clock_of(mono_ns: u64) -> u64 {
    let mut best = (u64::MAX, 0u64, 0u64);
    for _ in 0..5 {
        let before = monotonic_ns();
        let wall = wall_clock_ns();
        let after = monotonic_ns();
        let width = after.saturating_sub(before);
        if width < best.0 {
            best = (width, wall, before + width / 2);
        }
    }
    let (_, wall, mono) = best;
    (wall as i128 - (mono as i128 - mono_ns as i128)).max(0) as u64
}

/// The CLOCK_MONOTONIC time of the wall-clock instant `wall_ns` (ns since the Unix epoch), on
/// this host: the inverse of [`wall_clock_of`], for an instant another host named on its wall
/// clock.
pub fn monotonic_of(wall_ns: u64) -> u64 {
    let now_mono = monotonic_ns();
    let now_wall = wall_clock_of(now_mono);
    (now_mono as i128 + (wall_ns as i128 - now_wall as i128)).max(0) as u64
}

/// Sleep until the absolute CLOCK_MONOTONIC time `t_ns` with `clock_nanosleep(TIMER_ABSTIME)`,
/// waking `spin_ns` early and busy-waiting the rest (a short spin trades CPU for a wake-up that
/// does not depend on the idle state of the core). Returns the time of waking.
pub fn sleep_until(t_ns: u64, spin_ns: u64) -> u64 {
    let sleep_to = t_ns.saturating_sub(spin_ns);
    loop {
        let now = monotonic_ns();
        if now >= sleep_to {
            break;
        }
        let ts = libc::timespec {
            tv_sec: (sleep_to / 1_000_000_000) as libc::time_t,
            tv_nsec: (sleep_to % 1_000_000_000) as libc::c_long,
        };
        // SAFETY: `ts` is a valid timespec; a null remainder is allowed with TIMER_ABSTIME.
        let rc = unsafe {
            libc::clock_nanosleep(
                libc::CLOCK_MONOTONIC,
                libc::TIMER_ABSTIME,
                &ts,
                core::ptr::null_mut(),
            )
        };
        // EINTR (a signal) sleeps again; anything else falls through to the spin.
        if rc != libc::EINTR {
            break;
        }
    }
    loop {
        let now = monotonic_ns();
        if now >= t_ns {
            return now;
        }
        core::hint::spin_loop();
    }
}

/// The time source a periodic loop runs on. Real loops use [`Monotonic`]; tests drive the loop
/// accounting with a fake clock.
pub trait Clock {
    /// Now, ns on this clock.
    fn now_ns(&mut self) -> u64;
    /// Block until `t_ns` (or later); return the time of waking.
    fn sleep_until(&mut self, t_ns: u64) -> u64;
}

/// CLOCK_MONOTONIC with an optional busy-spin tail before each release.
#[derive(Debug, Clone, Copy, Default)]
pub struct Monotonic {
    /// Busy-wait this long before each release, ns.
    pub spin_ns: u64,
}

impl Clock for Monotonic {
    fn now_ns(&mut self) -> u64 {
        monotonic_ns()
    }
    fn sleep_until(&mut self, t_ns: u64) -> u64 {
        sleep_until(t_ns, self.spin_ns)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sleep_until_never_wakes_early() {
        for spin in [0, 50_000] {
            let t = monotonic_ns() + 2_000_000;
            let woke = sleep_until(t, spin);
            assert!(woke >= t);
        }
        // A time in the past returns at once.
        let past = monotonic_ns().saturating_sub(1_000_000);
        assert!(sleep_until(past, 0) >= past);
    }

    #[test]
    fn an_instant_maps_to_the_wall_clock_and_two_mappings_agree() {
        let mono = monotonic_ns();
        let (a, b) = (wall_clock_of(mono), wall_clock_of(mono));
        // The same instant mapped twice: the tightest brackets differ by their widths only.
        assert!(a.abs_diff(b) < 1_000_000, "{a} against {b}");
        // An instant 1 s ago maps 1 s before one of now.
        let earlier = wall_clock_of(mono - 1_000_000_000);
        assert!((a - earlier).abs_diff(1_000_000_000) < 1_000_000);
        assert!(wall_clock_ns().abs_diff(a) < 60_000_000_000, "near now");
    }
}
