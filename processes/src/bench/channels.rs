//! The benchmarks across processes and channels: one message there and back between two
//! processes (in place or copied, a state or a plan answered, across cores or on one), and the
//! plant's whole cycle around its channels.

use super::fail;
use super::ipc_peer::{self, Answer, Transfer};
use super::meter::summary;
use cadence::channels::{clean_run, Endpoint, ReaderDepth};
use cadence::experiments::bench::{BenchContext, BenchEntry, BenchError, BenchKind, THIS_PROCESS};
use cadence::tasks::PlantTask;
use cadence::wire::{Dims, JointCommand, JointState, Role};
use serde_json::Value;
use std::hint::black_box;

/// The echo peer on the other core.
const PEER: &str = "this process on core 0, SCHED_OTHER; the echo process on core 1 (pinned, spins while it waits)";
/// The echo peer on this core.
const SAME_CORE: &str = "this process on core 0, SCHED_OTHER; the echo process on core 0 too (pinned, yields while it waits)";

const fn entry(
    name: &'static str,
    about: &'static str,
    placement: &'static str,
    run: fn(&BenchContext<'_>) -> Result<Value, BenchError>,
) -> BenchEntry {
    BenchEntry {
        name,
        about,
        kind: BenchKind::Latency,
        placement,
        run,
    }
}

/// The channels' benchmarks.
pub const BENCHES: &[BenchEntry] = &[
    entry(
        "ipc_one_way",
        "a state there and an answer back, zero-copy",
        PEER,
        |cx| ipc(cx, Transfer::InPlace, Answer::State, false),
    ),
    entry(
        "ipc_one_way_same_core",
        "the same with both processes on one core",
        SAME_CORE,
        |cx| ipc(cx, Transfer::InPlace, Answer::State, true),
    ),
    entry(
        "ipc_one_way_copy",
        "the same, each message copied in and out",
        PEER,
        |cx| ipc(cx, Transfer::Copy, Answer::State, false),
    ),
    entry(
        "ipc_plan_one_way",
        "a state there and a plan back, zero-copy",
        PEER,
        |cx| ipc(cx, Transfer::InPlace, Answer::Plan, false),
    ),
    entry("ipc_plan_one_way_copy", "the same, copied", PEER, |cx| {
        ipc(cx, Transfer::Copy, Answer::Plan, false)
    }),
    entry(
        "plant_cycle",
        "one plant cycle with its channels, zero-copy",
        THIS_PROCESS,
        |cx| plant_cycle(cx, Transfer::InPlace),
    ),
    entry("plant_cycle_copy", "the same, copied", THIS_PROCESS, |cx| {
        plant_cycle(cx, Transfer::Copy)
    }),
];

/// One plant cycle of the default scenario as the plant process runs it: a period integrated,
/// the measured state written to the state channel and sent (a control reader drains it), in
/// place or through a copy.
fn plant_cycle(cx: &BenchContext<'_>, transfer: Transfer) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let s = cx.scenario("default.toml")?;
    let setup = cadence::tasks::Setup::new(&s, cx.catalog)?;
    let mut plant = PlantTask::new(&setup)?;
    let run_id = 0xBE4D_0000_0000_0000 | (u64::from(std::process::id()) << 8);
    let dims = Dims::full(3);
    let ep = Endpoint::create(Role::Plant, run_id).map_err(|e| e.to_string())?;
    let reader_ep = Endpoint::create(Role::Fast, run_id).map_err(|e| e.to_string())?;
    let result = (|| {
        let mut out = ep.writer::<JointState>().map_err(|e| e.to_string())?;
        let mut inbox = reader_ep
            .reader::<JointState>(ReaderDepth::Control, dims)
            .map_err(|e| e.to_string())?;
        let mut cmd = JointCommand {
            inputs: 3,
            ..Default::default()
        };
        cmd.tau[1] = -37.0;
        let mut failure = None;
        let mut cycle = |plant: &mut PlantTask| -> Result<(), String> {
            cmd.header.tick = plant.tick();
            plant.accept(&cmd);
            plant.advance(1).map_err(|e| e.to_string())?;
            match transfer {
                Transfer::InPlace => {
                    let mut m = out.loan().map_err(|e| e.to_string())?;
                    plant.measure(&mut m);
                    out.send(m).map_err(|e| e.to_string())?;
                    if let Some(r) = inbox.drain_latest().map_err(|e| e.to_string())? {
                        black_box(r.q[0]);
                    }
                }
                Transfer::Copy => {
                    let m = plant.state();
                    out.publish(m).map_err(|e| e.to_string())?;
                    if let Some(r) = inbox.drain_latest().map_err(|e| e.to_string())? {
                        let copy: JointState = *r;
                        black_box(copy.q[0]);
                    }
                }
            }
            Ok(())
        };
        // Warm up: the first send connects the reader.
        for _ in 0..100 {
            cycle(&mut plant)?;
        }
        let v = cx.time(samples, 1, |_| {
            if let Err(e) = cycle(&mut plant) {
                failure = Some(e);
            }
        });
        match failure {
            Some(e) => Err(fail(e)),
            None => Ok(v),
        }
    })();
    drop((ep, reader_ep));
    clean_run(run_id);
    result
}

/// One-way latency of `answer` messages between two processes, moved by `transfer` (see
/// `cadence_processes::ipc_bench`).
fn ipc(
    cx: &BenchContext<'_>,
    transfer: Transfer,
    answer: Answer,
    same_core: bool,
) -> Result<Value, BenchError> {
    let samples = cx.samples;
    let peer = |run_id: u64| {
        let exe = std::env::current_exe().map_err(|e| e.to_string())?;
        let mut cmd = std::process::Command::new(exe);
        cmd.arg("--echo").arg(format!("{run_id:016x}"));
        if transfer == Transfer::Copy {
            cmd.arg("--echo-copy");
        }
        if answer == Answer::Plan {
            cmd.arg("--echo-plan");
        }
        if same_core {
            cmd.arg("--echo-same-core");
        }
        cmd.spawn()
            .map_err(|e| format!("cannot start the echo peer: {e}"))
    };
    let m = ipc_peer::one_way(
        samples,
        transfer,
        answer,
        same_core,
        &peer,
        &|| cx.meter.start(),
        &|| cx.meter.stop(),
    )?;
    Ok(summary(&m.latency, m.allocations))
}
