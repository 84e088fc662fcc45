//! The link owns arrival: in lockstep every message a receiver takes goes through its channel's
//! link faults, whatever its tick. A drop and a delay fault are driven over every channel
//! (state, command, plan) and every arrival class (an earlier tick, the awaited one, a later
//! one), and each message of each class must be hit: withheld from the receiver and counted,
//! a delayed one released once its delay has passed. Real channels, real lockstep waits.

use cadence::channels::{clean_run, Endpoint, Topic, Writer};
use cadence::config::{parse_fault_arg, ClockMode, Scenario};
use cadence::process::lockstep::{Answer, Lockstep};
use cadence::process::{ProcessArgs, Session};
use cadence::wire::{JointCommand, JointState, Plan, Role};
use core::cmp::Ordering;
use std::path::PathBuf;

/// Removes a test run's shared memory and files however the test ends.
struct Cleanup(u64, PathBuf);

impl Drop for Cleanup {
    fn drop(&mut self) {
        clean_run(self.0);
        let _ = std::fs::remove_dir_all(&self.1);
    }
}

const AWAITED: u64 = 5;
const MS: u64 = 1_000_000;

/// The receiving process's session, on the default scenario with `fault` in its plan.
fn session(role: Role, fault: &str, run_id: u64, dir: &std::path::Path) -> Session {
    let path = concat!(env!("CARGO_MANIFEST_DIR"), "/../config/default.toml");
    let mut s = Scenario::load(std::path::Path::new(path)).unwrap();
    std::fs::create_dir_all(dir).unwrap();
    let config = dir.join("config.toml");
    std::fs::write(&config, s.to_toml()).unwrap();
    let args = ProcessArgs {
        config,
        out: dir.to_path_buf(),
        run_id,
        clock: ClockMode::Lockstep,
        join_epoch_ns: None,
        namespace: String::new(),
    };
    let mut session = Session::open(role, &args, cadence::experiments::catalog()).unwrap();
    // The plan is set here, after validation: a late state is no fault a scenario may plan (a
    // lockstep answer must carry its own tick), but the link must still hold it back.
    s.faults = vec![parse_fault_arg(fault).unwrap()];
    session.scenario.faults = s.faults;
    session
}

/// A valid message of each channel, stamped with `tick`, written in place and sent.
trait Stamp: Topic {
    fn send_at(w: &mut Writer<Self>, tick: u64);
}

impl Stamp for JointState {
    fn send_at(w: &mut Writer<Self>, tick: u64) {
        let mut m = w.loan().unwrap();
        m.header.tick = tick;
        m.header.sample_time_ns = tick * MS;
        m.dof = 3;
        m.inputs = 3;
        w.send(m).unwrap();
    }
}

impl Stamp for JointCommand {
    fn send_at(w: &mut Writer<Self>, tick: u64) {
        let mut m = w.loan().unwrap();
        m.header.tick = tick;
        m.header.sample_time_ns = tick * MS;
        m.inputs = 3;
        w.send(m).unwrap();
    }
}

impl Stamp for Plan {
    fn send_at(w: &mut Writer<Self>, tick: u64) {
        let mut m = w.loan().unwrap();
        m.header.tick = tick;
        m.header.sample_time_ns = tick * MS;
        m.dof = 3;
        m.steps = 10;
        m.step_ns = 20 * MS;
        w.send(m).unwrap();
    }
}

/// Send one message of each class to `receiver` through a link with a `kind` fault on the
/// channel and check each is withheld and counted (and, for a delay, released late).
fn drive<T: Stamp>(receiver: Role, writer: Role, kind: &str, tag: u64) {
    let run_id = 0x11AA_0000_0000_0000 | (u64::from(std::process::id()) << 8) | tag;
    let dir = std::env::temp_dir().join(format!("cadence-link-{run_id:016x}"));
    let _cleanup = Cleanup(run_id, dir.clone());
    let delay = if kind == "delay_msgs" {
        ",delay_ms=3"
    } else {
        ""
    };
    let fault = format!(
        "kind={kind},target={},at_s=0,duration_s=1,share=1{delay}",
        T::NAME
    );
    let mut s = session(receiver, &fault, run_id, &dir);
    let peer = Endpoint::create(writer, run_id).unwrap();
    let mut w = peer.writer::<T>().unwrap();
    let mut link = s.link::<T>().unwrap();
    let mut ls = Lockstep::new(500, MS);
    for (tick, class) in [
        (AWAITED - 1, Ordering::Less),
        (AWAITED, Ordering::Equal),
        (AWAITED + 1, Ordering::Greater),
    ] {
        let before = link.counters();
        T::send_at(&mut w, tick);
        match ls.answer(&mut s, &mut link, AWAITED, writer).unwrap() {
            Answer::Message {
                order,
                tick: got,
                message,
            } => {
                assert_eq!((order, got), (class, tick), "{} {kind}", T::NAME);
                assert!(
                    message.is_none(),
                    "{} {kind}: the {class:?} message got past the fault",
                    T::NAME
                );
            }
            Answer::Absent => panic!("{} {kind}: no answer for tick {tick}", T::NAME),
        }
        let after = link.counters();
        let hit = after.hit() - before.hit();
        assert_eq!(hit, 1, "{} {kind} {class:?}: {after:?}", T::NAME);
        match kind {
            "drop" => assert_eq!(after.dropped, before.dropped + 1),
            _ => assert_eq!(after.delayed, before.delayed + 1),
        }
    }
    if kind == "delay_msgs" {
        // Held back 3 ms: nothing is due before, the newest of the three when it is.
        assert!(link.release_due((AWAITED + 1) * MS).is_none());
        let late = link.release_due((AWAITED + 1) * MS + 3 * MS).unwrap();
        assert_eq!(late.header().tick, AWAITED + 1);
        assert!(link.release_due(u64::MAX).is_none(), "released once");
    }
    // Outside the fault's window (2 s) a message arrives as it is.
    let before = link.counters();
    T::send_at(&mut w, 2000);
    match ls.answer(&mut s, &mut link, 2000, writer).unwrap() {
        Answer::Message { order, message, .. } => {
            assert_eq!(order, Ordering::Equal);
            assert_eq!(
                message.map(|m| m.header().tick),
                Some(2000),
                "{} {kind}",
                T::NAME
            );
        }
        Answer::Absent => panic!("{} {kind}: no answer for tick 2000", T::NAME),
    }
    assert_eq!(link.counters(), before);
}

#[test]
fn a_drop_hits_every_arrival_class_on_every_channel() {
    drive::<JointState>(Role::Fast, Role::Plant, "drop", 1);
    drive::<JointCommand>(Role::Plant, Role::Fast, "drop", 2);
    drive::<Plan>(Role::Fast, Role::Slow, "drop", 3);
}

#[test]
fn a_delay_hits_every_arrival_class_on_every_channel_and_releases_late() {
    drive::<JointState>(Role::Fast, Role::Plant, "delay_msgs", 4);
    drive::<JointCommand>(Role::Plant, Role::Fast, "delay_msgs", 5);
    drive::<Plan>(Role::Fast, Role::Slow, "delay_msgs", 6);
}
