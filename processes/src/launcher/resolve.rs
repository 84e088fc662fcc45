//! The first step of a run: the scenario loaded with the command line's overrides, its
//! duration and faults, its clock, every task built once (so a bad value stops the run before
//! anything starts), the machine and the split checked, the offline plans made.

use super::{LaunchError, RunRequest};
use cadence::config::{ClockMode, Scenario, SlowRelease};
use cadence::tasks::{Plans, Setup};
use cadence::time::monotonic_ns;

/// A scenario resolved for a run: checked, its clock chosen, its offline plans made.
pub struct Resolved {
    /// The scenario as the processes will read it (but for the plans' files).
    pub scenario: Scenario,
    /// The clock it runs on.
    pub clock: ClockMode,
    /// What its planning steps made, for the run directory.
    pub plans: Plans,
}

/// Load the scenario and apply the command-line overrides; validates everything and builds
/// every task once (making the offline plans).
pub fn resolve(req: &RunRequest) -> Result<Resolved, LaunchError> {
    let mut s = Scenario::load_with(&req.config, &req.overrides)?;
    if let Some(d) = req.duration_s {
        if !(d.is_finite() && d > 0.0) {
            return Err(LaunchError::Override {
                flag: "duration",
                value: d.to_string(),
                why: "must be a positive number of seconds".into(),
            });
        }
        s.scenario.duration_s = d;
        s.validate()?;
    }
    s.add_faults(&req.faults)?;
    let clock = req.clock.unwrap_or(s.scenario.clock);
    s.check_faults_for_clock(clock)?;
    // The resolved scenario records the clock it runs on.
    s.scenario.clock = clock;
    // Every task is built once here, as each process will build it: an unknown law, a missing
    // table a plug-in needs, or parameters it rejects stop the run before anything starts.
    let catalog = cadence::experiments::catalog();
    let setup = Setup::new(&s, &catalog)?;
    cadence::tasks::check(&setup)?;
    let plans = setup.plans().clone();
    cadence::config::rules::check_machine(&s, online_cpus())?;
    req.split.check(&s)?;
    // A side without the plant runs on another host's epoch, re-expressed on its own clock
    // through the wall clock: its slow loop follows the states as they arrive instead.
    if s.slow.release == SlowRelease::Auto {
        s.slow.release = match req.split.follower() && clock == ClockMode::Realtime {
            true => SlowRelease::Arrival,
            false => SlowRelease::Clock,
        };
    }
    Ok(Resolved {
        scenario: s,
        clock,
        plans,
    })
}

/// Cores online on this machine.
fn online_cpus() -> usize {
    // SAFETY: sysconf has no preconditions.
    (unsafe { libc::sysconf(libc::_SC_NPROCESSORS_ONLN) }).max(1) as usize
}

pub(super) fn new_run_id() -> u64 {
    let mut x = cadence::time::wall_clock_ns()
        ^ ((std::process::id() as u64) << 40)
        ^ monotonic_ns().rotate_left(17);
    // splitmix64 finaliser: spread the bits.
    x ^= x >> 30;
    x = x.wrapping_mul(0xbf58_476d_1ce4_e5b9);
    x ^= x >> 27;
    x = x.wrapping_mul(0x94d0_49bb_1331_11eb);
    x ^ (x >> 31)
}
