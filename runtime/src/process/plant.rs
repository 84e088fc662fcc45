//! The plant process: the plant task wired to its channels (commands in, states out) and to
//! the faults that act on them.

use super::control_loop::{ControlShell, Step, Stepped};
use super::driver::{Cycle, Shell};
use super::launched_faults::LaunchedFaults;
use super::lockstep::Lockstep;
use super::outputs::{rejects_by_name, Histograms};
use super::recorder_pace::RecorderPace;
use super::{ProcessError, Session};
use crate::channels::Writer;
use crate::config::{ClockMode, LoopTiming, Scenario};
use crate::faults::corrupt::Corruptor;
use crate::faults::link::Link;
use crate::faults::local::{PlantStep, PlantSteps, SensorFaults};
use crate::metrics::LatencyHistogram;
use crate::stats::PlantResults;
use crate::tasks::PlantTask;
use crate::time::monotonic_ns;
use crate::wire::{fault_kind, JointCommand, JointState, Role};
use core::cmp::Ordering;
use std::collections::BTreeMap;

/// Publish times of the last states, by seq, to measure sense-to-actuate latency.
const SENT_RING: usize = 64;

/// The plant's wiring.
pub struct PlantShell {
    task: PlantTask,
    state_out: Writer<JointState>,
    command_in: Link<JointCommand>,
    corruptor: Corruptor,
    sensor: SensorFaults,
    steps: PlantSteps,
    sent: [(u64, u64); SENT_RING],
    sense_to_actuate: LatencyHistogram,
    /// Lockstep only: the recording's progress, which bounds the plant's lead.
    pace: Option<RecorderPace>,
    /// Lockstep only: real-time pacing around the faults the launcher applies.
    launched: LaunchedFaults,
}

/// Offer a command to the plant; an adopted one closes a sense-to-actuate measurement.
fn offer(
    task: &mut PlantTask,
    sent: &[(u64, u64); SENT_RING],
    latency: &mut LatencyHistogram,
    cmd: &JointCommand,
) {
    if task.accept(cmd) {
        let (seq, published) = sent[(cmd.state_seq % SENT_RING as u64) as usize];
        if seq == cmd.state_seq {
            latency.record(cmd.header.publish_ns.saturating_sub(published));
        }
    }
}

impl PlantShell {
    fn offer(&mut self, cmd: &JointCommand) {
        offer(&mut self.task, &self.sent, &mut self.sense_to_actuate, cmd);
    }

    /// Fire the plan's payload and disturbance steps due at the current state's time.
    fn apply_steps(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        let t_ns = self.task.time_ns();
        while let Some((index, step)) = self.steps.due(t_ns) {
            match &step {
                PlantStep::Payload(kg) => {
                    self.task.set_payload(*kg);
                }
                PlantStep::Disturbance {
                    amplitude,
                    frequency_hz,
                    from_ns,
                    to_ns,
                } => self.task.set_fault_disturbance(
                    amplitude,
                    *frequency_hz,
                    *from_ns as f64 * 1e-9,
                    if *to_ns == u64::MAX {
                        f64::INFINITY
                    } else {
                        *to_ns as f64 * 1e-9
                    },
                ),
            }
            tracing::warn!("fault plan: {step:?} at {:.3} s", t_ns as f64 * 1e-9);
            s.fault(fault_kind::INJECTED, index as u32, None, t_ns as f64 * 1e-9)?;
        }
        Ok(())
    }

    /// The measured state, through the sensor faults, written in place and sent (corrupted if
    /// the plan says so).
    fn publish_state(&mut self) -> Result<(), ProcessError> {
        let mut state = self.state_out.loan()?;
        self.task.measure(&mut state);
        self.sensor.apply(&mut state);
        let sent = self.corruptor.send(&mut self.state_out, state)?;
        self.sent[(sent.seq % SENT_RING as u64) as usize] = (sent.seq, sent.publish_ns);
        Ok(())
    }
}

impl Shell for PlantShell {
    const ROLE: Role = Role::Plant;
    type Results = PlantResults;

    fn open(s: &Session) -> Result<Self, ProcessError> {
        Ok(PlantShell {
            task: PlantTask::new(&s.setup()?)?,
            state_out: s.writer()?,
            command_in: s.link()?,
            corruptor: Corruptor::for_channel(&s.scenario, "state"),
            sensor: SensorFaults::from_scenario(&s.scenario),
            steps: PlantSteps::from_scenario(&s.scenario),
            sent: [(u64::MAX, 0); SENT_RING],
            sense_to_actuate: LatencyHistogram::new(),
            pace: match s.args.clock {
                ClockMode::Lockstep => Some(RecorderPace::open(s)?),
                ClockMode::Realtime => None,
            },
            launched: match s.args.clock {
                ClockMode::Lockstep => LaunchedFaults::from_scenario(&s.scenario),
                ClockMode::Realtime => LaunchedFaults::default(),
            },
        })
    }

    fn timing(s: &Scenario) -> LoopTiming {
        s.plant.timing
    }

    fn start(&mut self, epoch_ns: u64) -> Result<(), ProcessError> {
        self.state_out.set_epoch(epoch_ns);
        if let Some(p) = self.pace.as_mut() {
            p.start();
        }
        Ok(())
    }

    fn finish(&self, h: &mut Histograms) -> (PlantResults, BTreeMap<String, u64>) {
        h.add("sense_to_actuate", &self.sense_to_actuate);
        let t = &self.task;
        let results = PlantResults {
            command_link: self.command_in.counters(),
            state_corrupted_sent: self.corruptor.corrupted,
            sensor_frozen_samples: self.sensor.frozen_samples,
            sensor_noisy_samples: self.sensor.noisy_samples,
            ticks: t.tick(),
            final_q: t.q().to_vec(),
            final_qd: t.qd().to_vec(),
            trajectory_hash: format!("{:016x}", t.trajectory_hash()),
            counters: t.counters(),
            energy: t.energy_report(),
            watchdog_active_at_end: t.watchdog_active(),
            safe_stop: t.safe_stop_report().clone(),
            commands_applied: t.commands_applied(),
            watchdog_entries_s: t.watchdog_entries_s().to_vec(),
            sense_to_actuate_us: self.sense_to_actuate.summary_us(),
            recorder_waits: self.pace.as_ref().map_or(0, |p| p.waits),
            recorder_wait_ms: self
                .pace
                .as_ref()
                .map_or(0.0, |p| p.waited_ns as f64 * 1e-6),
        };
        (results, rejects_by_name(&[self.command_in.rejects()]))
    }
}

impl ControlShell for PlantShell {
    fn realtime_cycle(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        if let Some(cmd) = self.command_in.drain_latest(cx.sim_ns())? {
            self.offer(&cmd);
        }
        // After an overrun the plant integrates every period that passed: physics does not skip.
        let ticks = cx.s.scenario.ticks();
        let behind = cx.k.min(ticks) - self.task.tick();
        if behind > 0 {
            self.apply_steps(cx.s)?;
            self.task.advance(behind)?;
        }
        self.publish_state()?;
        if let Some(c) = self.task.held() {
            cx.record_input_age(cx.now_rel(), c.header.publish_ns);
        }
        Ok(())
    }

    fn realtime_end(&mut self, cx: &mut Cycle<'_>) -> Result<(), ProcessError> {
        // An overrun at the very end may skip the last releases: physics still reaches the end
        // of the run, and the final state is published.
        let ticks = cx.s.scenario.ticks();
        if self.task.tick() < ticks {
            self.task.advance(ticks - self.task.tick())?;
            self.publish_state()?;
        }
        Ok(())
    }

    fn lockstep_cycle(&mut self, cx: &mut Cycle<'_>, ls: &mut Lockstep) -> Stepped {
        let k = cx.k;
        if k > 0 {
            // The fast loop's answer for tick k − 1; without one the held command ages and the
            // watchdog takes over once it is too old.
            let epoch = cx.epoch;
            let PlantShell {
                task,
                command_in,
                sent,
                sense_to_actuate,
                ..
            } = self;
            ls.side_input(cx.s, command_in, k - 1, Role::Fast, |order, cmd| {
                if order == Ordering::Equal {
                    let now_rel = monotonic_ns().saturating_sub(epoch);
                    cx.metrics
                        .record_input_age(now_rel.saturating_sub(cmd.header.publish_ns));
                }
                offer(task, sent, sense_to_actuate, cmd);
            })?;
            if let Some(late) = self.command_in.release_due(cx.sim_ns()) {
                self.offer(&late);
            }
        }
        if let Some(p) = self.pace.as_mut() {
            p.hold(cx.s, ls, k)?;
        }
        self.launched.pace(k);
        let start = monotonic_ns();
        if k > 0 {
            self.apply_steps(cx.s)?;
            self.task.advance(1)?;
        }
        self.publish_state()?;
        let end = monotonic_ns();
        if k == cx.s.scenario.ticks() {
            if let Some(p) = self.pace.as_mut() {
                p.drain_to(cx.s, ls, k)?;
            }
        }
        Ok(Step::Ran {
            cycle: cx.j,
            compute: Some((start, end)),
        })
    }

    fn rejects_total(&self) -> u64 {
        self.command_in.rejects().total()
    }

    fn report_rejects(&mut self, s: &mut Session) -> Result<(), ProcessError> {
        s.report_rejects(
            "command",
            self.command_in.take_new_rejects(),
            Some(Role::Fast),
        )
    }
}
