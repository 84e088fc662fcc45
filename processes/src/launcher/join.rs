//! A follower's run id: learnt from the other side's heartbeats over Zenoh.

use super::{say, LaunchError};
use cadence::config::Scenario;
use cadence::process::stop_signalled;
use cadence::time::monotonic_ns;
use cadence::wire::Heartbeat;
use std::time::Duration;

/// How long a follower waits for the other side's run.
const JOIN_TIMEOUT_NS: u64 = 60_000_000_000;

/// A follower's run id: that of the first heartbeat the other side's bridge publishes (its
/// processes beat at the start barrier; its `[bridge] export` holds `heartbeat`), read over a
/// Zenoh session of the launcher's own that only connects, so `listen` stays the bridge's.
pub(super) fn learn_run_id(s: &Scenario) -> Result<u64, LaunchError> {
    let mut section = s.bridge.clone();
    section.listen.clear();
    let prefix = section.prefix_for(&s.scenario.name);
    let join = |e: cadence::bridge::BridgeError| LaunchError::Join(e.to_string());
    let settings = cadence::process::bridge::link_settings(&section);
    let link = cadence::bridge::ZenohLink::open(&settings, &prefix).map_err(join)?;
    let mut beats = link.importer::<Heartbeat>().map_err(join)?;
    say!(
        "cadence: waiting for the other side's run on {prefix}/heartbeat via {}",
        section.connect.join(", ")
    );
    let t0 = monotonic_ns();
    loop {
        if stop_signalled() {
            return Err(LaunchError::Join(
                "interrupted while waiting for the other side".into(),
            ));
        }
        while let Some(m) = beats.try_next().map_err(join)? {
            match m {
                Ok(hb) if hb.header.schema == cadence::wire::SCHEMA_VERSION => {
                    say!(
                        "cadence: joining run {:016x} of the other side",
                        hb.header.run_id
                    );
                    return Ok(hb.header.run_id);
                }
                Ok(hb) => say!(
                    "cadence: a heartbeat of schema {} (this side speaks {}): ignored",
                    hb.header.schema,
                    cadence::wire::SCHEMA_VERSION
                ),
                Err(why) => say!("cadence: a message on {prefix}/heartbeat ignored: {why}"),
            }
        }
        if monotonic_ns() - t0 > JOIN_TIMEOUT_NS {
            return Err(LaunchError::Join(format!(
                "no heartbeat on {prefix}/heartbeat within {} s: is the other side running, \
                 with `heartbeat` in its bridge.export, reachable at {}?",
                JOIN_TIMEOUT_NS / 1_000_000_000,
                section.connect.join(", ")
            )));
        }
        std::thread::sleep(Duration::from_millis(2));
    }
}
