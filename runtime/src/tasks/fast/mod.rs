//! The fast task: follows the newest plan with its law; without a plan that covers the current
//! time it runs the law's fallback toward the last planned reference. It also owns the fast
//! loop's safety policy: the frozen-sensor monitor (commands computed on a frozen sensor are
//! flagged, and the plant does not apply them) and the fallback bookkeeping the report judges.

mod frozen;
mod plan_follower;

pub use frozen::{FrozenSensorMonitor, FROZEN_AFTER};
pub use plan_follower::PlanFollower;

use super::laws::{Law, LawInput, LawOutput};
use super::{Setup, Tick, TrackingStats};
use crate::config::ConfigError;
use crate::control::ReferencePoint;
use crate::model::linalg::{vec_from, JointVec, ZERO_VEC};
use crate::stats::{FastResults, Violations};
use crate::wire::signals::check_signals;
use crate::wire::{
    command_flags, plan_status, Dims, JointCommand, JointState, Plan, Signal, Telemetry,
    LAW_SIGNALS, MAX_DOF,
};

/// Engagement times kept for the report (preallocated; later ones are counted only).
pub const ENTRIES_KEPT: usize = 64;

/// What changed in a fast-loop step that the process reports as a fault event.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq)]
pub struct FastEvents {
    /// The fallback law engaged (`Some(true)`) or ended (`Some(false)`).
    pub fallback: Option<bool>,
    /// The sensor was judged frozen (`Some(true)`) or live again (`Some(false)`).
    pub sensor_frozen: Option<bool>,
}

/// The fast loop of a scenario: a law from the registry, the plan follower, the fallback and
/// the frozen-sensor monitor, and the tracking statistics. Allocation-free after construction.
pub struct FastTask {
    dof: usize,
    inputs: usize,
    law_name: String,
    law: Box<dyn Law>,
    follower: PlanFollower,
    hold: Option<ReferencePoint>,
    period_s: f64,
    last_t: Option<u64>,
    bounds: Option<(JointVec, JointVec, JointVec)>,
    tracking: TrackingStats,
    signals: &'static [Signal],
    signal_lanes: [usize; LAW_SIGNALS],
    signal_abs_max: [JointVec; LAW_SIGNALS],
    violations: [[u64; MAX_DOF]; 3],
    frozen: FrozenSensorMonitor,
    last_v: JointVec,
    in_fallback: bool,
    fallback_cycles: u64,
    fallback_entries: u64,
    fallback_entry_times: Vec<f64>,
    plans_adopted: u64,
    startup_until_ns: u64,
    startup_over: bool,
    startup_cycles: u64,
}

impl core::fmt::Debug for FastTask {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("FastTask")
            .field("law", &self.law_name)
            .field("dof", &self.dof)
            .field("plans_adopted", &self.plans_adopted)
            .finish_non_exhaustive()
    }
}

impl FastTask {
    /// The fast loop of a (validated) scenario, with the law `fast.law` names.
    pub fn new(setup: &Setup<'_>) -> Result<Self, ConfigError> {
        let s = setup.scenario;
        let entry = setup.law_entry()?;
        let law = (entry.build)(setup)?;
        check_signals(entry.signals)
            .map_err(|why| ConfigError::invalid("fast.law", &s.fast.law, why))?;
        let dims = Dims::new(s.robot.dof, s.robot.inputs());
        let mut signal_lanes = [0; LAW_SIGNALS];
        for (lanes, signal) in signal_lanes.iter_mut().zip(entry.signals) {
            *lanes = signal.lanes.count(dims);
        }
        Ok(FastTask {
            dof: s.robot.dof,
            inputs: s.robot.inputs(),
            law_name: s.fast.law.clone(),
            law,
            follower: PlanFollower::default(),
            hold: None,
            period_s: s.fast.timing.period_us as f64 * 1e-6,
            last_t: None,
            bounds: s
                .constraints
                .as_ref()
                .map(|c| (vec_from(&c.q_max), vec_from(&c.qd_max), vec_from(&c.v_max))),
            tracking: TrackingStats::new(s.robot.dof),
            signals: entry.signals,
            signal_lanes,
            signal_abs_max: [ZERO_VEC; LAW_SIGNALS],
            violations: [[0; MAX_DOF]; 3],
            frozen: FrozenSensorMonitor::default(),
            last_v: ZERO_VEC,
            in_fallback: false,
            fallback_cycles: 0,
            fallback_entries: 0,
            fallback_entry_times: Vec::with_capacity(ENTRIES_KEPT),
            plans_adopted: 0,
            // The first plan is due one slow period after the slow loop's first release.
            startup_until_ns: s.slow.timing.phase_ns() + s.slow.timing.period_ns(),
            startup_over: false,
            startup_cycles: 0,
        })
    }

    /// Offer a validated plan; returns whether it was adopted. A lockstep HOLD (no new plan
    /// this cycle) is not a plan.
    pub fn accept_plan(&mut self, plan: &Plan) -> bool {
        if plan.status & plan_status::HOLD != 0 {
            return false;
        }
        self.follower.update(plan);
        self.plans_adopted += 1;
        if let Some(q) = self.follower.terminal_reference() {
            self.hold = Some(ReferencePoint::at_rest(&q));
        }
        true
    }

    /// A plan came and was rejected: from now on a missing plan is a fault, also before the
    /// first valid one.
    pub fn plan_rejected(&mut self) {
        self.startup_over = true;
    }

    /// True while the sensor is judged frozen.
    pub fn sensor_frozen(&self) -> bool {
        self.frozen.frozen
    }

    /// One cycle on a validated state: the command for the plant and the telemetry of what the
    /// law did, both written in place (every field the messages carry). Allocation-free.
    pub fn step(
        &mut self,
        state: &JointState,
        command: &mut JointCommand,
        telemetry: &mut Telemetry,
    ) -> FastEvents {
        let t = state.header.sample_time_ns;
        let dt = match self.last_t {
            Some(prev) if t > prev => (t - prev) as f64 * 1e-9,
            _ => self.period_s,
        };
        let first = self.last_t.is_none();
        self.last_t = Some(t);
        let (reference, fallback) = match self.follower.sample(t) {
            Some(r) => (r, false),
            None => (
                *self.hold.get_or_insert(ReferencePoint::at_rest(&state.q)),
                true,
            ),
        };
        // Before the first plan the fallback holds the start: the start-up, not a fault, as
        // long as the first plan is not overdue.
        let startup =
            fallback && self.plans_adopted == 0 && !self.startup_over && t < self.startup_until_ns;
        self.startup_cycles += startup as u64;
        self.fallback_cycles += (fallback && !startup) as u64;
        let input = LawInput {
            q: state.q,
            qd: state.qd,
            reference,
            fallback,
            dt,
            first,
        };
        let mut out = LawOutput {
            v_eq: [f64::NAN; MAX_DOF],
            ..LawOutput::default()
        };
        let tick = Tick {
            k: state.header.tick,
            t_ns: t,
        };
        self.law.step(tick, &input, &mut out);
        for (eq, v) in out.v_eq.iter_mut().zip(&out.v) {
            if eq.is_nan() {
                *eq = *v;
            }
        }
        let (q, v) = (&state.q, &out.v);
        if !first {
            for (k, lanes) in self.signal_lanes.iter().enumerate() {
                for i in 0..*lanes {
                    let m = &mut self.signal_abs_max[k][i];
                    *m = m.max(out.signals[k][i].abs());
                }
            }
        }
        self.tracking.record(
            &q[..self.dof],
            &reference.q_ref[..self.dof],
            &v[..self.dof],
            &out.v_eq[..self.dof],
        );
        if let Some((q_max, qd_max, v_max)) = &self.bounds {
            for i in 0..self.dof {
                self.violations[0][i] += (q[i].abs() > q_max[i]) as u64;
                self.violations[1][i] += (state.qd[i].abs() > qd_max[i]) as u64;
                self.violations[2][i] += (v[i].abs() > v_max[i] * (1.0 + 1e-12)) as u64;
            }
        }
        let mut events = FastEvents {
            sensor_frozen: self.frozen.observe(state, &self.last_v),
            ..Default::default()
        };
        self.last_v = out.v;
        let mut flags = if fallback {
            command_flags::FALLBACK_LAW
        } else {
            0
        };
        if self.frozen.frozen {
            flags |= command_flags::SENSOR_FROZEN;
        }
        if startup {
            flags |= command_flags::STARTUP;
        } else if fallback != self.in_fallback {
            self.in_fallback = fallback;
            self.fallback_entries += fallback as u64;
            if fallback && self.fallback_entry_times.len() < ENTRIES_KEPT {
                self.fallback_entry_times.push(tick.t_s());
            }
            events.fallback = Some(fallback);
        }
        command.header.tick = state.header.tick;
        command.header.sample_time_ns = t;
        command.inputs = self.inputs as u32;
        command.flags = flags;
        command.state_seq = state.header.seq;
        command.tau = out.tau;
        telemetry.header.tick = state.header.tick;
        telemetry.header.sample_time_ns = t;
        telemetry.dof = self.dof as u32;
        telemetry.flags = flags;
        telemetry.q_ref = reference.q_ref;
        telemetry.qd_ref = reference.qd_ref;
        telemetry.v = out.v;
        telemetry.signals = out.signals;
        telemetry.v_eq = out.v_eq;
        for i in 0..self.dof {
            telemetry.error[i] = state.q[i] - reference.q_ref[i];
        }
        events
    }

    /// What the task reports; the process fills in what it measured (links, timing, faults).
    pub fn results(&self) -> FastResults {
        let take = |k: usize| self.violations[k][..self.dof].to_vec();
        FastResults {
            law: self.law_name.clone(),
            tracking: self.tracking.summary(),
            constraints: Violations {
                q: take(0),
                qd: take(1),
                v: take(2),
            },
            signal_abs_max: self
                .signals
                .iter()
                .enumerate()
                .map(|(k, x)| {
                    let lanes = self.signal_lanes[k];
                    (x.name.to_string(), self.signal_abs_max[k][..lanes].to_vec())
                })
                .collect(),
            fallback_cycles: self.fallback_cycles,
            startup_cycles: self.startup_cycles,
            fallback_entries: self.fallback_entries,
            fallback_entries_s: self.fallback_entry_times.clone(),
            plans_adopted: self.plans_adopted,
            sensor_frozen_detections: self.frozen.detections,
            state_link: Default::default(),
            plan_link: Default::default(),
            command_corrupted_sent: 0,
            delayed_cycles: 0,
            law_step_us: Default::default(),
            cycles_without_state: 0,
            plan_age_us: Default::default(),
        }
    }
}
