//! The bridge process: carries the channels `[bridge] export` names from this host's
//! iceoryx2 services to Zenoh, and those `import` names from Zenoh into this host's services,
//! each message validated first as a local reader would (a corrupted or mismatched remote
//! message is rejected, counted and reported, never delivered). Off the control path like the
//! logger: deep queues of its own on the way out, on the wall clock in both clocks until the
//! launcher's stop, and it forwards the start barrier's messages while it waits for the start.
//!
//! It never sends back what it brought in: a message whose writer (role and pid) arrived
//! through the bridge is not exported again, so heartbeats, loop statistics and fault events
//! can go both ways without a loop. The state goes out at the slow loop's rate (every
//! `slow_ratio`-th tick, the ones the MPC plans from): the 1 kHz stream plant → fast loop stays
//! on its host.

use super::driver::{Cycle, Shell};
use super::outputs::{rejects_by_name, Histograms};
use super::wall_clock::WallClockShell;
use super::{ProcessError, Session};
use crate::bridge::{Exporter, ImportReject, Importer, LinkSettings, ZenohLink};
use crate::channels::{Reader, ReaderDepth, Topic, Writer};
use crate::config::{BridgeMode, BridgeSection, LoopTiming, Scenario};
use crate::metrics::LatencyHistogram;
use crate::recording::LogRecord;
use crate::stats::{BridgeResults, ImportedChannel};
use crate::time::monotonic_ns;
use crate::wire::bytes::WireBytes;
use crate::wire::validate::{Expect, SeqTracker};
use crate::wire::*;
use std::cell::RefCell;
use std::collections::{BTreeMap, BTreeSet};
use std::rc::Rc;

/// Writers (role code, pid) whose messages came in through the bridge.
type RemoteWriters = Rc<RefCell<BTreeSet<(u32, u32)>>>;

/// A message that names instants of its writer's host clock: on another host they are
/// re-expressed on this host's clock before delivery.
trait HostTime {
    /// Move the instants onto this host's clock; this host's wall clock is taken to be
    /// `offset_ns` ahead of the writer's.
    fn to_this_host(&mut self, _offset_ns: i64) {}
}

impl HostTime for JointState {}
impl HostTime for JointCommand {}
impl HostTime for Telemetry {}
impl HostTime for Plan {}
impl HostTime for LoopStats {}
impl HostTime for Heartbeat {}
impl HostTime for FaultEvent {}

impl HostTime for Lifecycle {
    /// The epoch is an absolute CLOCK_MONOTONIC time of the writer's host, whose origin is its
    /// own (its boot). Through the wall clock it is exact on hosts kept in step; when that
    /// reading is further than [`CLOCKS_APART_NS`] from the one the message's own lead gives
    /// (now plus the lead, off by the link's latency), the wall clocks are not in step and
    /// the lead is taken.
    fn to_this_host(&mut self, offset_ns: i64) {
        if self.epoch_wall_ns == 0 {
            return;
        }
        let now = crate::time::monotonic_ns();
        let by_lead = (now as i128 + self.lead_ns as i128).max(0) as u64;
        let wall = (self.epoch_wall_ns as i128 + offset_ns as i128).max(0) as u64;
        let by_wall = crate::time::monotonic_of(wall);
        self.epoch_ns = match by_wall.abs_diff(by_lead) > CLOCKS_APART_NS {
            true => {
                tracing::warn!(
                    "bridge: this host's wall clock is {:.3} s off the other side's: the run's \
                     epoch is taken from the start's arrival (within the link's latency), and \
                     ages across the link are not measured right",
                    (by_wall as f64 - by_lead as f64) * 1e-9
                );
                by_lead
            }
            false => by_wall,
        };
        self.epoch_wall_ns = crate::time::wall_clock_of(self.epoch_ns);
    }
}

/// Beyond this, two readings of the epoch on this host's clock say its wall clock is not in
/// step with the other side's: 100 ms, beyond a LAN's latency (under 2 ms through both
/// bridges here, docs/distributed.md) and NTP's error (milliseconds).
const CLOCKS_APART_NS: u64 = 100_000_000;

/// One direction of one channel.
trait Pump {
    /// The channel's name.
    fn name(&self) -> &'static str;
    /// Move everything waiting; `epoch` is the run epoch once known (0 before the start).
    fn pump(&mut self, s: &mut Session, epoch: u64) -> Result<(), ProcessError>;
    /// Messages sent (export) or delivered (import).
    fn count(&self) -> u64;
    /// Samples its own queue lost (export).
    fn lost(&self) -> u64 {
        0
    }
    /// What an import saw, for the results (at the end: it builds maps and percentiles).
    fn imported(&self) -> Option<ImportedChannel> {
        None
    }
    /// Messages an import rejected so far (every second, for the loop's statistics: a count,
    /// nothing built).
    fn rejected(&self) -> u64 {
        0
    }
    /// The age histogram of an import, or of an export when it goes out (its wait on this
    /// host).
    fn age(&self) -> Option<&LatencyHistogram> {
        None
    }
    /// Set the run epoch on the writer of an import.
    fn set_epoch(&mut self, _epoch: u64) {}
    /// Whether the other side listens, where it must before the start (an export of a control
    /// channel).
    fn matched(&self) -> bool {
        true
    }
}

/// The names of the rejects before validation, in `Import::framing`'s order.
const FRAMING: [&str; 2] = ["encoding", "length"];

/// The channels whose first message must not be lost: the start and the control exchange.
const MUST_MATCH: [&str; 3] = ["lifecycle", "state", "plan"];

struct Export<T: Topic + WireBytes + LogRecord> {
    reader: Reader<T>,
    out: Exporter<T>,
    every: u64,
    remote: RemoteWriters,
    wait: LatencyHistogram,
    /// A restarted bridge sends nothing published before it joined (what its predecessor sent
    /// already, still in the channel's history): ns since the epoch.
    from_ns: u64,
}

impl<T: Topic + WireBytes + LogRecord> Pump for Export<T> {
    fn name(&self) -> &'static str {
        T::NAME
    }

    fn pump(&mut self, _s: &mut Session, epoch: u64) -> Result<(), ProcessError> {
        while let Some(m) = self.reader.next_valid()? {
            let h = m.header();
            if self.remote.borrow().contains(&(h.source, h.pid))
                || h.tick % self.every != 0
                || h.publish_ns < self.from_ns
            {
                continue;
            }
            let publish_ns = h.publish_ns;
            self.out.send(&m)?;
            if epoch != 0 && publish_ns != 0 {
                let now = monotonic_ns().saturating_sub(epoch);
                self.wait.record(now.saturating_sub(publish_ns));
            }
        }
        Ok(())
    }

    fn age(&self) -> Option<&LatencyHistogram> {
        Some(&self.wait)
    }

    fn count(&self) -> u64 {
        self.out.sent()
    }

    fn lost(&self) -> u64 {
        self.reader.gaps()
    }

    fn matched(&self) -> bool {
        !MUST_MATCH.contains(&T::NAME) || self.out.matched()
    }
}

struct Import<T: Topic + WireBytes + HostTime> {
    input: Importer<T>,
    out: Writer<T>,
    expect: Expect,
    seq: SeqTracker,
    rejects: RejectCounters,
    /// Rejected before validation: [encoding, length].
    framing: [u64; 2],
    delivered: u64,
    age: LatencyHistogram,
    remote: RemoteWriters,
    peer: Option<Role>,
    clock_offset_ns: i64,
}

impl<T: Topic + WireBytes + HostTime> Pump for Import<T> {
    fn name(&self) -> &'static str {
        T::NAME
    }

    fn pump(&mut self, s: &mut Session, epoch: u64) -> Result<(), ProcessError> {
        while let Some(m) = self.input.try_next()? {
            let mut msg = match m {
                Ok(msg) => msg,
                Err(why) => {
                    let kind = match why {
                        ImportReject::Encoding { .. } => 0,
                        ImportReject::Bytes(_) => 1,
                    };
                    self.framing[kind] += 1;
                    // Reported (not counted) as a schema reject: not of this channel's type.
                    let reject = Reject::Schema {
                        found: 0,
                        expected: SCHEMA_VERSION,
                    };
                    tracing::warn!(
                        channel = T::NAME,
                        "bridge: rejected a remote message: {why}"
                    );
                    s.report_rejects(T::NAME, Some((1, reject)), self.peer)?;
                    continue;
                }
            };
            let verdict = msg
                .validate(&self.expect)
                .and_then(|_| self.seq.accept(msg.header()));
            if let Err(reject) = verdict {
                self.rejects.count(&reject);
                s.report_rejects(T::NAME, Some((1, reject)), self.peer)?;
                continue;
            }
            let h = *msg.header();
            self.remote.borrow_mut().insert((h.source, h.pid));
            msg.to_this_host(self.clock_offset_ns);
            self.out.forward(&msg)?;
            self.delivered += 1;
            if epoch != 0 && h.publish_ns != 0 {
                let now = monotonic_ns().saturating_sub(epoch);
                self.age.record(now.saturating_sub(h.publish_ns));
            }
        }
        Ok(())
    }

    fn count(&self) -> u64 {
        self.delivered
    }

    fn imported(&self) -> Option<ImportedChannel> {
        // Validation rejects by kind, and the framing ones (encoding, length) by their own name.
        let mut rejected = rejects_by_name(&[&self.rejects]);
        for (name, n) in FRAMING.iter().zip(self.framing) {
            if n > 0 {
                rejected.insert(name.to_string(), n);
            }
        }
        Some(ImportedChannel {
            received: self.input.received(),
            delivered: self.delivered,
            rejected,
            age_us: self.age.summary_us(),
        })
    }

    fn rejected(&self) -> u64 {
        self.rejects.total() + self.framing.iter().sum::<u64>()
    }

    fn age(&self) -> Option<&LatencyHistogram> {
        Some(&self.age)
    }

    fn set_epoch(&mut self, epoch: u64) {
        self.out.set_epoch(epoch);
    }
}

/// The Zenoh session's settings of a `[bridge]` section.
pub fn link_settings(b: &BridgeSection) -> LinkSettings {
    LinkSettings {
        client: b.mode == BridgeMode::Client,
        listen: b.listen.clone(),
        connect: b.connect.clone(),
        scouting: b.scouting,
    }
}

/// The bridge's wiring.
pub struct BridgeShell {
    link: ZenohLink,
    exports: Vec<Box<dyn Pump>>,
    imports: Vec<Box<dyn Pump>>,
    epoch: u64,
    was_connected: bool,
    link_losses: u64,
    announced_ready: bool,
    results: BridgeResults,
}

fn export<T: Topic + WireBytes + LogRecord>(
    s: &Session,
    link: &ZenohLink,
    every: u64,
    remote: &RemoteWriters,
) -> Result<Box<dyn Pump>, ProcessError> {
    Ok(Box::new(Export::<T> {
        reader: s.reader(ReaderDepth::Log)?,
        out: link.exporter::<T>(match s.scenario.bridge.json {
            true => Some(s.record_names()?),
            false => None,
        })?,
        every,
        remote: remote.clone(),
        wait: LatencyHistogram::new(),
        from_ns: s
            .args
            .join_epoch_ns
            .map_or(0, |epoch| monotonic_ns().saturating_sub(epoch)),
    }))
}

fn import<T: Topic + WireBytes + HostTime>(
    s: &Session,
    link: &ZenohLink,
    remote: &RemoteWriters,
) -> Result<Box<dyn Pump>, ProcessError> {
    Ok(Box::new(Import::<T> {
        input: link.importer::<T>()?,
        out: s.writer::<T>()?,
        expect: Expect {
            run_id: s.args.run_id,
            source: T::WRITER,
            dims: s.dims(),
        },
        seq: SeqTracker::default(),
        rejects: RejectCounters::default(),
        framing: [0; 2],
        delivered: 0,
        age: LatencyHistogram::new(),
        remote: remote.clone(),
        peer: T::WRITER,
        clock_offset_ns: s.scenario.bridge.clock_offset_us * 1000,
    }))
}

impl BridgeShell {
    fn pump_all(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        for p in self.imports.iter_mut() {
            p.pump(s, self.epoch)?;
        }
        for p in self.exports.iter_mut() {
            p.pump(s, self.epoch)?;
        }
        let connected = self.link.connected();
        if self.was_connected && !connected {
            self.link_losses += 1;
            tracing::warn!("bridge: the link to the other side is down");
        } else if !self.was_connected && connected {
            tracing::info!("bridge: the link to the other side is up");
        }
        self.was_connected = connected;
        Ok(())
    }
}

impl Shell for BridgeShell {
    const ROLE: Role = Role::Bridge;
    type Results = BridgeResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        let b = &s.scenario.bridge;
        let prefix = b.prefix_for(&s.scenario.scenario.name);
        let link = ZenohLink::open(&link_settings(b), &prefix)?;
        let remote: RemoteWriters = Rc::default();
        let ratio = s.scenario.slow_ratio().max(1);
        let mut exports = Vec::new();
        for name in &b.export {
            exports.push(match name.as_str() {
                "state" => export::<JointState>(s, &link, ratio, &remote)?,
                "command" => export::<JointCommand>(s, &link, 1, &remote)?,
                "telemetry" => export::<Telemetry>(s, &link, 1, &remote)?,
                "plan" => export::<Plan>(s, &link, 1, &remote)?,
                "loop_stats" => export::<LoopStats>(s, &link, 1, &remote)?,
                "heartbeat" => export::<Heartbeat>(s, &link, 1, &remote)?,
                "fault" => export::<FaultEvent>(s, &link, 1, &remote)?,
                "lifecycle" => export::<Lifecycle>(s, &link, 1, &remote)?,
                // The config refused any other name before the run started.
                _ => continue,
            });
        }
        let mut imports = Vec::new();
        for name in &b.import {
            imports.push(match name.as_str() {
                "state" => import::<JointState>(s, &link, &remote)?,
                "telemetry" => import::<Telemetry>(s, &link, &remote)?,
                "plan" => import::<Plan>(s, &link, &remote)?,
                "loop_stats" => import::<LoopStats>(s, &link, &remote)?,
                "heartbeat" => import::<Heartbeat>(s, &link, &remote)?,
                "fault" => import::<FaultEvent>(s, &link, &remote)?,
                "lifecycle" => import::<Lifecycle>(s, &link, &remote)?,
                // `command` is never imported (the config says why); no other name passes.
                _ => continue,
            });
        }
        tracing::info!(
            "bridge: {} on {:?} → {:?}, prefix {prefix}, export {:?}, import {:?}",
            b.mode.name(),
            b.listen,
            b.connect,
            b.export,
            b.import
        );
        let results = BridgeResults {
            prefix,
            mode: b.mode.name().into(),
            listen: b.listen.clone(),
            connect: b.connect.clone(),
            ..Default::default()
        };
        Ok(BridgeShell {
            link,
            exports,
            imports,
            epoch: 0,
            was_connected: false,
            link_losses: 0,
            announced_ready: false,
            results,
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.bridge.timing
    }

    fn start(&mut self, epoch: u64) -> Result<(), ProcessError> {
        self.epoch = epoch;
        for p in self.imports.iter_mut() {
            p.set_epoch(epoch);
        }
        Ok(())
    }

    fn finish(&self, h: &mut Histograms) -> (BridgeResults, BTreeMap<String, u64>) {
        let mut r = self.results.clone();
        r.exported = self
            .exports
            .iter()
            .map(|p| (p.name().to_string(), p.count()))
            .collect();
        r.lost = self.exports.iter().map(|p| p.lost()).sum();
        for p in &self.exports {
            if let Some(wait) = p.age() {
                r.export_wait_us
                    .insert(p.name().to_string(), wait.summary_us());
                h.add(&format!("export_wait_{}", p.name()), wait);
            }
        }
        let mut rejects = BTreeMap::new();
        for p in &self.imports {
            if let Some(i) = p.imported() {
                for (k, n) in &i.rejected {
                    *rejects.entry(k.clone()).or_default() += n;
                }
                r.imported.insert(p.name().to_string(), i);
            }
            if let Some(age) = p.age() {
                h.add(&format!("age_{}", p.name()), age);
            }
        }
        r.link_losses = self.link_losses;
        (r, rejects)
    }
}

impl WallClockShell for BridgeShell {
    // Zenoh's threads, started when the session opens, carry the messages between the socket
    // and this loop: at the normal policy they wait behind everything else on the core.
    const REALTIME_BEFORE_OPEN: bool = true;

    fn waiting(&mut self, s: &mut Session) -> Result<bool, ProcessError> {
        // The barrier's messages (heartbeats, the start) cross before the run starts. Ready
        // (heartbeats say so) only once the other side subscribes to each control channel
        // exported here: Zenoh delivers a put only to the subscribers it knows of, so a start
        // or a first state sent before then would reach nobody.
        // A bridge that only exports (to dashboards) waits for nobody.
        self.pump_all(s)?;
        let ready = self.imports.is_empty() || self.exports.iter().all(|p| p.matched());
        if ready && !self.announced_ready {
            tracing::info!("bridge: the other side subscribes to every control channel exported");
            self.announced_ready = true;
        }
        Ok(ready)
    }

    fn cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.pump_all(cx.s)
    }

    fn end(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        self.pump_all(cx.s)
    }

    fn rejects_total(&self) -> u64 {
        self.imports.iter().map(|p| p.rejected()).sum()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::bridge::free_port;
    use crate::channels::Endpoint;
    use crate::config::ClockMode;
    use crate::process::ProcessArgs;

    #[test]
    fn the_epoch_crosses_hosts_through_the_wall_clock_or_else_through_its_lead() {
        let lead = 50_000_000;
        let epoch = monotonic_ns() + lead as u64;
        let start = Lifecycle {
            command: lifecycle_command::START,
            epoch_ns: epoch,
            epoch_wall_ns: crate::time::wall_clock_of(epoch),
            lead_ns: lead,
            ..Default::default()
        };
        // One clock: the same instant, to the reading of two clocks.
        let mut m = start;
        m.to_this_host(0);
        assert!(
            m.epoch_ns.abs_diff(epoch) < 20_000,
            "{}",
            m.epoch_ns as i64 - epoch as i64
        );
        // This host's wall clock 40 ms ahead, within what sync and latency explain: taken.
        let mut m = start;
        m.to_this_host(40_000_000);
        let d = m.epoch_ns as i64 - epoch as i64;
        assert!((d - 40_000_000).abs() < 20_000, "{d}");
        // 30 s ahead or behind: not in step; the lead, from now (the test's own few µs late).
        for offset in [30_000_000_000, -30_000_000_000] {
            let mut m = start;
            m.to_this_host(offset);
            let d = m.epoch_ns as i64 - epoch as i64;
            assert!((0..5_000_000).contains(&d), "{offset}: {d}");
            let wall_d = m.epoch_wall_ns as i64 - start.epoch_wall_ns as i64;
            assert!(
                (wall_d - d).abs() < 20_000,
                "{offset}: wall {wall_d}, monotonic {d}"
            );
        }
        // The stop carries no epoch.
        let mut stop = Lifecycle {
            command: lifecycle_command::STOP,
            ..Default::default()
        };
        stop.to_this_host(30_000_000_000);
        assert_eq!(stop.epoch_ns, 0);
    }

    #[test]
    fn the_bridge_config_names_the_channels_as_the_channels_do() {
        assert_eq!(crate::config::BRIDGE_CHANNELS, crate::channels::CHANNELS);
    }

    #[test]
    fn a_remote_message_that_fails_validation_is_counted_and_never_delivered() {
        let dir =
            std::env::temp_dir().join(format!("cadence-bridge-import-{}", std::process::id()));
        let _ = std::fs::remove_dir_all(&dir);
        std::fs::create_dir_all(&dir).unwrap();
        let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default.toml");
        let scenario = Scenario::load(std::path::Path::new(path)).unwrap();
        let config = dir.join("config.toml");
        std::fs::write(&config, scenario.to_toml()).unwrap();
        let run_id = 0xb1d6_e000_0000_0000 | std::process::id() as u64;
        let args = ProcessArgs {
            config,
            out: dir.clone(),
            run_id,
            clock: ClockMode::Lockstep,
            join_epoch_ns: None,
            namespace: "import-test".into(),
        };
        let mut s = Session::open(Role::Bridge, &args, crate::tasks::Catalog::core()).unwrap();
        let port = free_port();
        let here = LinkSettings {
            listen: vec![format!("tcp/127.0.0.1:{port}")],
            ..Default::default()
        };
        let there = LinkSettings {
            connect: vec![format!("tcp/127.0.0.1:{port}")],
            ..Default::default()
        };
        let prefix = format!("cadence/import-test-{}", std::process::id());
        let link = ZenohLink::open(&here, &prefix).unwrap();
        let remote_link = ZenohLink::open(&there, &prefix).unwrap();
        let remote = RemoteWriters::default();
        let mut pump = import::<JointState>(&s, &link, &remote).unwrap();
        let local = Endpoint::create_in(Role::Fast, run_id, "import-test").unwrap();
        let mut reader = local
            .reader::<JointState>(ReaderDepth::Log, s.dims())
            .unwrap();
        let mut out = remote_link.exporter::<JointState>(None).unwrap();
        let t0 = std::time::Instant::now();
        while !out.matched() {
            assert!(
                t0.elapsed().as_secs() < 10,
                "the two sessions never matched"
            );
            std::thread::sleep(std::time::Duration::from_millis(5));
        }
        let state = |seq: u64, run: u64| {
            let mut header = Header::new(Role::Plant, run);
            header.pid = 4242;
            header.seq = seq;
            header.tick = seq * 20;
            JointState {
                header,
                dof: 3,
                inputs: 3,
                ..Default::default()
            }
        };
        // The first puts after the sessions match may still reach nobody: probe with valid
        // states until one is delivered, then let the stragglers in.
        let mut seq = 0;
        while pump.count() == 0 {
            assert!(t0.elapsed().as_secs() < 10, "no probe arrived");
            seq += 1;
            out.send(&state(seq, run_id)).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(5));
            pump.pump(&mut s, 0).unwrap();
        }
        std::thread::sleep(std::time::Duration::from_millis(100));
        pump.pump(&mut s, 0).unwrap();
        while reader.next_valid().unwrap().is_some() {}
        let before = pump.imported().unwrap();
        assert!(before.rejected.is_empty(), "{before:?}");
        let mut nan = state(seq + 1, run_id);
        nan.q[1] = f64::NAN;
        let other_run = state(seq + 2, run_id ^ 1);
        let stale = state(0, run_id);
        let good = state(seq + 3, run_id);
        for m in [&nan, &other_run, &stale, &good] {
            out.send(m).unwrap();
        }
        let t0 = std::time::Instant::now();
        while pump.imported().unwrap().received < before.received + 4 {
            assert!(t0.elapsed().as_secs() < 10, "not every message arrived");
            pump.pump(&mut s, 0).unwrap();
            std::thread::sleep(std::time::Duration::from_millis(2));
        }
        let seen = pump.imported().unwrap();
        assert_eq!(seen.delivered, before.delivered + 1, "{seen:?}");
        assert_eq!(
            seen.rejected,
            BTreeMap::from([
                ("non_finite".to_string(), 1),
                ("run_id".to_string(), 1),
                ("stale_seq".to_string(), 1)
            ])
        );
        let mut delivered = Vec::new();
        while let Some(m) = reader.next_valid().unwrap() {
            delivered.push(m.header.seq);
        }
        assert_eq!(
            delivered,
            vec![seq + 3],
            "only the valid one reaches this host's readers"
        );
        assert!(remote.borrow().contains(&(Role::Plant.code(), 4242)));
        drop(reader);
        drop(local);
        drop(s);
        crate::channels::clean_run(crate::channels::channel_id(run_id, "import-test"));
        let _ = std::fs::remove_dir_all(&dir);
    }
}
