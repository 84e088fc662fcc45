//! The IPC benchmarks of `cadence-bench`: one-way latency between two processes on different
//! cores, from the moment the sender starts writing a message to the moment the receiver has
//! read it, so that what the transfer costs (a copy in, a copy out) is inside the figure.
//!
//! The benchmark process pings a peer (the same binary, `--echo`) with a joint state; the peer
//! answers each ping with a joint state too (state-sized each way, on the state channel of a
//! sibling run id, so the two directions are two services) or a plan, which it writes in place in a loaned sample (`InPlace`, how the runtime sends) or
//! builds on its stack and copies in (`Copy`, how it sent before), carrying the
//! CLOCK_MONOTONIC time it started writing. The benchmark process reads the answer where it lies
//! (`InPlace`) or copies it out first (`Copy`), then takes the time.

use cadence::channels::{clean_run, Endpoint, ReaderDepth, Writer};
use cadence::metrics::LatencyHistogram;
use cadence::rt::{self, RtRequest};
use cadence::time::monotonic_ns;
use cadence::wire::{Dims, JointState, Plan, Role, MAX_DOF};
use std::hint::black_box;

/// How a message is moved through a channel.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Transfer {
    /// Loaned and written in place by the sender, read in place by the receiver (the runtime).
    InPlace,
    /// Built on the stack and copied into the sample, copied out by the receiver (the runtime
    /// before it was zero-copy).
    Copy,
}

/// Which message the peer answers with.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Answer {
    /// A 6-joint state, every field written: the message each way of the 1 kHz loop is at
    /// most this big (the command is smaller).
    State,
    /// A plan (3 joints, 10 steps written; 25 KB in all): what the slow loop sends at 50 Hz.
    Plan,
}

const JOINTS: usize = 6;
const PLAN_JOINTS: usize = 3;
const PLAN_STEPS: usize = 10;

/// The run id of the answers' state channel: the ping's run id with bit 7 set.
fn answer_run(run_id: u64) -> u64 {
    run_id | 0x80
}

/// Write the answer to ping `seq` into `m`, stamped `t0`.
fn fill_state(m: &mut JointState, seq: u64, t0: u64) {
    m.dof = JOINTS as u32;
    m.inputs = JOINTS as u32;
    // the ping answered rides in the tick
    m.header.tick = seq;
    for i in 0..JOINTS {
        m.q[i] = i as f64;
        m.qd[i] = -(i as f64);
        m.tau_applied[i] = 0.5 * i as f64;
    }
    // The stamp rides in the last (unused) input: exact below 2^53 ns (104 days of uptime).
    m.tau_applied[MAX_DOF - 1] = t0 as f64;
}

/// Write a plan answering ping `seq` into `p`, stamped `t0` (in `solve_ns`).
fn fill_plan(p: &mut Plan, seq: u64, t0: u64) {
    p.header.tick = seq;
    p.dof = PLAN_JOINTS as u32;
    p.steps = PLAN_STEPS as u32;
    p.step_ns = 20_000_000;
    p.solve_ns = t0;
    for j in 0..=PLAN_STEPS {
        for i in 0..PLAN_JOINTS {
            let x = (j * PLAN_JOINTS + i) as f64 * 1e-3;
            p.q[j][i] = x;
            p.qd[j][i] = x;
            p.q_ref[j][i] = x;
            p.qd_ref[j][i] = x;
            if j < PLAN_STEPS {
                p.u[j][i] = x;
                p.u_ref[j][i] = x;
            }
        }
    }
}

fn answer_state(w: &mut Writer<JointState>, seq: u64, transfer: Transfer) -> Result<(), String> {
    let t0 = monotonic_ns();
    match transfer {
        Transfer::InPlace => {
            let mut m = w.loan().map_err(|e| e.to_string())?;
            fill_state(&mut m, seq, t0);
            w.send(m).map_err(|e| e.to_string())?;
        }
        Transfer::Copy => {
            let mut m = JointState::default();
            fill_state(&mut m, seq, t0);
            w.publish(black_box(m)).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

fn answer_plan(w: &mut Writer<Plan>, seq: u64, transfer: Transfer) -> Result<(), String> {
    let t0 = monotonic_ns();
    match transfer {
        Transfer::InPlace => {
            let mut p = w.loan().map_err(|e| e.to_string())?;
            fill_plan(&mut p, seq, t0);
            w.send(p).map_err(|e| e.to_string())?;
        }
        Transfer::Copy => {
            // Built on the stack and sent by value, as the slow loop did.
            let mut p = Plan::default();
            fill_plan(&mut p, seq, t0);
            w.publish(black_box(p)).map_err(|e| e.to_string())?;
        }
    }
    Ok(())
}

/// Wait for the peer: spin when it has a core of its own, give the core up when it shares
/// this one (it cannot answer while this process spins).
fn snooze(same_core: bool) {
    if same_core {
        std::thread::yield_now();
    } else {
        core::hint::spin_loop();
    }
}

/// The echo peer: pinned to core 1 (core 0 with `same_core`), answers every ping until the one
/// stamped `u64::MAX`.
pub fn echo(
    run_id: u64,
    transfer: Transfer,
    answer: Answer,
    same_core: bool,
) -> Result<(), String> {
    let _rt = rt::apply(&RtRequest {
        core: Some(if same_core { 0 } else { 1 }),
        cpu_dma_latency: true,
        ..Default::default()
    });
    let ep = Endpoint::create(Role::Fast, run_id).map_err(|e| e.to_string())?;
    let mut ping = ep
        .reader::<JointState>(ReaderDepth::Control, Dims::full(JOINTS))
        .map_err(|e| e.to_string())?;
    let answer_ep = Endpoint::create(Role::Plant, answer_run(run_id)).map_err(|e| e.to_string())?;
    let mut states = answer_ep
        .writer::<JointState>()
        .map_err(|e| e.to_string())?;
    let plan_ep = Endpoint::create(Role::Slow, run_id).map_err(|e| e.to_string())?;
    let mut plans = plan_ep.writer::<Plan>().map_err(|e| e.to_string())?;
    loop {
        let Some(s) = ping.next_valid().map_err(|e| e.to_string())? else {
            snooze(same_core);
            continue;
        };
        let (tick, seq) = (s.header.tick, s.header.seq);
        drop(s);
        if tick == u64::MAX {
            return Ok(());
        }
        match answer {
            Answer::State => answer_state(&mut states, seq, transfer)?,
            Answer::Plan => answer_plan(&mut plans, seq, transfer)?,
        }
    }
}

/// Read an answer: (its stamp, the seq of the ping it answers).
fn read_state(m: &JointState) -> (u64, u64) {
    let sum: f64 = (0..JOINTS)
        .map(|i| m.q[i] + m.qd[i] + m.tau_applied[i])
        .sum();
    black_box(sum);
    (m.tau_applied[MAX_DOF - 1] as u64, m.header.tick)
}

fn read_plan(p: &Plan) -> (u64, u64) {
    let mut sum = 0.0;
    for j in 0..PLAN_STEPS {
        for i in 0..PLAN_JOINTS {
            sum += p.u[j][i] + p.q[j][i];
        }
    }
    black_box(sum);
    (p.solve_ns, p.header.tick)
}

/// What one benchmark measured.
pub struct Measured {
    /// One-way latencies, ns.
    pub latency: LatencyHistogram,
    /// Allocations of this process during the measured samples.
    pub allocations: u64,
}

/// Measure `samples` one-way transfers of `answer` moved by `transfer`, the peer on the other
/// core or, with `same_core`, on this one (both then yield while they wait: a lockstep
/// hand-off between the plant and the fast loop). `peer` starts the echo
/// peer for a run id; `start_counting` is called where the measured part starts and returns
/// this process's allocation counter, which `allocations` reads at its end.
pub fn one_way(
    samples: u64,
    transfer: Transfer,
    answer: Answer,
    same_core: bool,
    peer: &dyn Fn(u64) -> Result<std::process::Child, String>,
    start_counting: &dyn Fn() -> u64,
    allocations: &dyn Fn() -> u64,
) -> Result<Measured, String> {
    let run_id = 0xBE4C_0000_0000_0000
        | (u64::from(std::process::id()) << 8)
        | (transfer as u64) << 4
        | (same_core as u64) << 2
        | answer as u64;
    let _rt = rt::apply(&RtRequest {
        core: Some(0),
        cpu_dma_latency: true,
        ..Default::default()
    });
    let ep = Endpoint::create(Role::Plant, run_id).map_err(|e| e.to_string())?;
    let answer_ep = Endpoint::create(Role::Fast, answer_run(run_id)).map_err(|e| e.to_string())?;
    let mut child = peer(run_id)?;
    let result = (|| {
        let mut ping = ep.writer::<JointState>().map_err(|e| e.to_string())?;
        let mut states = answer_ep
            .reader::<JointState>(ReaderDepth::Control, Dims::full(JOINTS))
            .map_err(|e| e.to_string())?;
        let mut plans = ep
            .reader::<Plan>(ReaderDepth::Control, Dims::full(PLAN_JOINTS))
            .map_err(|e| e.to_string())?;
        let mut send_ping = |tick: u64| -> Result<u64, String> {
            let mut m = ping.loan().map_err(|e| e.to_string())?;
            m.dof = JOINTS as u32;
            m.inputs = JOINTS as u32;
            m.header.tick = tick;
            Ok(ping.send(m).map_err(|e| e.to_string())?.seq)
        };
        // Where a copied-out plan goes (preallocated: the copy, not an allocation, is timed).
        let mut copy = Box::<Plan>::default();
        // The answer to ping `seq`: (its stamp, the time it was read), if it arrived.
        let mut take = |seq: u64| -> Result<Option<(u64, u64)>, String> {
            let got = match answer {
                Answer::State => states.next_valid().map_err(|e| e.to_string())?.map(|m| {
                    let (stamp, s) = match transfer {
                        Transfer::InPlace => read_state(&m),
                        Transfer::Copy => read_state(&black_box(*m)),
                    };
                    (stamp, s, monotonic_ns())
                }),
                Answer::Plan => plans.next_valid().map_err(|e| e.to_string())?.map(|p| {
                    let (stamp, s) = match transfer {
                        Transfer::InPlace => read_plan(&p),
                        Transfer::Copy => {
                            *copy = *p;
                            read_plan(black_box(&copy))
                        }
                    };
                    (stamp, s, monotonic_ns())
                }),
            };
            Ok(got.and_then(|(stamp, s, now)| (s == seq).then_some((stamp, now))))
        };
        // Handshake: ping every millisecond until the peer's first answer arrives (its ports
        // connect when it starts), for at most 10 s.
        let t0 = monotonic_ns();
        let mut connected = false;
        while !connected && monotonic_ns() - t0 < 10_000_000_000 {
            let seq = send_ping(0)?;
            let until = monotonic_ns() + 1_000_000;
            while monotonic_ns() < until && !connected {
                connected = take(seq)?.is_some();
            }
        }
        if !connected {
            return Err("echo peer did not answer within 10 s".to_string());
        }
        let mut hist = LatencyHistogram::new();
        let warmup = 1000;
        let mut before = 0;
        for i in 0..warmup + samples {
            if i == warmup {
                before = start_counting();
            }
            let seq = send_ping(i + 1)?;
            let t0 = monotonic_ns();
            loop {
                if let Some((stamp, now)) = take(seq)? {
                    if i >= warmup {
                        hist.record(now.saturating_sub(stamp));
                    }
                    break;
                }
                if monotonic_ns() - t0 > 1_000_000_000 {
                    return Err(format!("echo peer did not answer sample {i} within 1 s"));
                }
                snooze(same_core);
            }
            // Pace the samples so each one starts from an idle channel.
            let until = monotonic_ns() + 20_000;
            while monotonic_ns() < until {
                core::hint::spin_loop();
            }
        }
        let allocations = allocations() - before;
        let _ = send_ping(u64::MAX);
        Ok(Measured {
            latency: hist,
            allocations,
        })
    })();
    if result.is_err() {
        let _ = child.kill();
    }
    let _ = child.wait();
    drop(ep);
    drop(answer_ep);
    clean_run(run_id);
    clean_run(answer_run(run_id));
    result
}

/// The hidden arguments that make `cadence-bench` the echo peer of an IPC benchmark.
#[derive(clap::Args, Debug)]
pub struct EchoArgs {
    /// Internal: run as the echo peer of `ipc_one_way` for this run id.
    #[arg(long, hide = true)]
    echo: Option<String>,
    /// Internal: the echo peer copies messages in and out instead of working in place.
    #[arg(long, hide = true)]
    echo_copy: bool,
    /// Internal: the echo peer answers with plans.
    #[arg(long, hide = true)]
    echo_plan: bool,
    /// Internal: the echo peer shares core 0 and yields while it waits.
    #[arg(long, hide = true)]
    echo_same_core: bool,
}

impl EchoArgs {
    /// Serve as the echo peer when asked to: its exit status, or `None` for a benchmark run.
    pub fn serve(&self) -> Option<std::process::ExitCode> {
        let id = self.echo.as_ref()?;
        let id = match crate::parse_hex(id) {
            Ok(id) => id,
            Err(e) => {
                crate::note!("cadence-bench: {e}");
                return Some(std::process::ExitCode::from(2));
            }
        };
        let transfer = match self.echo_copy {
            true => Transfer::Copy,
            false => Transfer::InPlace,
        };
        let answer = match self.echo_plan {
            true => Answer::Plan,
            false => Answer::State,
        };
        Some(match echo(id, transfer, answer, self.echo_same_core) {
            Ok(()) => std::process::ExitCode::SUCCESS,
            Err(e) => {
                crate::note!("cadence-bench echo: {e}");
                std::process::ExitCode::FAILURE
            }
        })
    }
}
