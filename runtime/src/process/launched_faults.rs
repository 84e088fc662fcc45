//! Lockstep: real-time pacing around the faults the launcher applies from outside.
//!
//! The launcher kills, pauses, restarts and loads processes on the wall clock, when the newest
//! state it reads has reached the fault's simulated time. A lockstep run goes tens of times
//! faster than real time, so between the launcher's look and its signal landing the plant has
//! moved on by milliseconds of simulated time, and a detection measured from the fault's time
//! would count them. Within [`MARGIN_NS`] of every such moment (a kill, a restart, a pause and
//! its end, a load and its end) the plant therefore takes one plant period of wall time per
//! tick, as it does while a peer is absent: the launcher's action lands within its polling
//! interval (50 µs) of the planned time, as in a realtime run.

use crate::config::Scenario;
use crate::time::monotonic_ns;

/// Simulated time on each side of a launcher-applied moment that runs at real time.
pub const MARGIN_NS: u64 = 20_000_000;

/// The tick windows that run at real time.
#[derive(Debug, Default)]
pub struct LaunchedFaults {
    /// [first, last] tick of each window.
    windows: Vec<(u64, u64)>,
    period_ns: u64,
    deadline_ns: u64,
}

impl LaunchedFaults {
    /// The windows of `s`'s external faults (their resolved times).
    pub fn from_scenario(s: &Scenario) -> Self {
        let period_ns = s.plant.timing.period_ns().max(1);
        let mut windows = Vec::new();
        for f in s.faults.iter().filter(|f| f.kind.is_external()) {
            let Some(at) = f.at_s else { continue };
            let mut moments = vec![at];
            if let Some(r) = f.restart_after_s {
                moments.push(at + r);
            }
            if f.duration_s > 0.0 {
                moments.push(at + f.duration_s);
            }
            for t in moments {
                if !(t.is_finite() && t >= 0.0) {
                    continue;
                }
                let t_ns = (t * 1e9) as u64;
                windows.push((
                    t_ns.saturating_sub(MARGIN_NS) / period_ns,
                    (t_ns + MARGIN_NS) / period_ns,
                ));
            }
        }
        LaunchedFaults {
            windows,
            period_ns,
            deadline_ns: 0,
        }
    }

    /// Before tick `k`: inside a window, wait until one period after the previous tick.
    pub fn pace(&mut self, k: u64) {
        if !self.windows.iter().any(|(a, b)| (*a..=*b).contains(&k)) {
            self.deadline_ns = 0;
            return;
        }
        let now = monotonic_ns();
        if self.deadline_ns > now {
            crate::time::sleep_until(self.deadline_ns, 0);
        }
        self.deadline_ns = self.deadline_ns.max(now) + self.period_ns;
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_windows_cover_a_kill_its_restart_and_a_pause_s_end() {
        let mut s = Scenario::load(
            &std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/../config"))
                .join("default.toml"),
        )
        .unwrap();
        s.add_faults(&[
            "kind=kill,target=fast,at_s=1,restart_after_s=0.5".into(),
            "kind=pause,target=slow,at_s=2,duration_s=0.25".into(),
            "kind=drop,target=command,at_s=3,duration_s=0.1".into(),
        ])
        .unwrap();
        let w = LaunchedFaults::from_scenario(&s);
        assert_eq!(
            w.windows,
            vec![(980, 1020), (1480, 1520), (1980, 2020), (2230, 2270)],
            "the drop is applied by the receiver, not the launcher: no window"
        );
    }
}
