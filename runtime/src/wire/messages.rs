use iceoryx2::prelude::ZeroCopySend;

/// Version of the wire layout. Bump on any change to a payload type.
pub const SCHEMA_VERSION: u32 = 6;
use super::signals::LAW_SIGNALS;
pub use crate::dims::{MAX_DOF, MAX_PLAN_STEPS};

/// How many entries of a run's messages are in use: `coordinates` generalized coordinates (q,
/// q̇, plans, telemetry) and `inputs` actuator inputs (commands, applied torques). A fully
/// actuated arm has as many of each.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub struct Dims {
    /// Generalized coordinates n.
    pub coordinates: u32,
    /// Actuator inputs m (≤ n).
    pub inputs: u32,
}

impl Dims {
    /// n coordinates and m inputs.
    pub fn new(coordinates: usize, inputs: usize) -> Self {
        Dims {
            coordinates: coordinates as u32,
            inputs: inputs as u32,
        }
    }

    /// A fully actuated system of n joints.
    pub fn full(n: usize) -> Self {
        Dims::new(n, n)
    }
}

/// Which process published a message.
#[derive(
    Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, serde::Serialize, serde::Deserialize,
)]
#[serde(rename_all = "snake_case")]
#[repr(u32)]
pub enum Role {
    /// The simulated (or real) robot.
    Plant = 1,
    /// The fast inner loop (inverse dynamics + sliding mode, or PD).
    Fast = 2,
    /// The slow outer loop (MPC or planner).
    Slow = 3,
    /// The logger.
    Logger = 4,
    /// The launcher that starts and stops a run.
    Launcher = 5,
    /// The live view: serves the run to Foxglove over WebSocket (optional, off the control
    /// path like the logger).
    Live = 6,
    /// The Zenoh bridge: carries named channels to and from other hosts (optional, off the
    /// control path like the logger).
    Bridge = 7,
}

impl Role {
    /// Every role, in launch order.
    pub const ALL: [Role; 7] = [
        Role::Plant,
        Role::Fast,
        Role::Slow,
        Role::Logger,
        Role::Launcher,
        Role::Live,
        Role::Bridge,
    ];
    /// The four processes of every run (not the launcher).
    pub const PROCESSES: [Role; 4] = [Role::Plant, Role::Fast, Role::Slow, Role::Logger];
    /// The processes a run starts only when its config asks (`[live] port`, a `[bridge]`
    /// channel).
    pub const OPTIONAL: [Role; 2] = [Role::Live, Role::Bridge];

    /// Wire code.
    pub fn code(self) -> u32 {
        self as u32
    }

    /// Role from its wire code.
    pub fn from_code(code: u32) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.code() == code)
    }

    /// Short name, as used for binaries, config sections and report keys.
    pub fn name(self) -> &'static str {
        match self {
            Role::Plant => "plant",
            Role::Fast => "fast",
            Role::Slow => "slow",
            Role::Logger => "logger",
            Role::Launcher => "launcher",
            Role::Live => "live",
            Role::Bridge => "bridge",
        }
    }

    /// Role from its short name.
    pub fn from_name(name: &str) -> Option<Role> {
        Role::ALL.into_iter().find(|r| r.name() == name)
    }
}

impl core::fmt::Display for Role {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.write_str(self.name())
    }
}

/// Common header of every payload.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.Header.v2")]
pub struct Header {
    /// [`SCHEMA_VERSION`] of the writer.
    pub schema: u32,
    /// [`Role::code`] of the writer.
    pub source: u32,
    /// OS process id of the writer: a restarted writer starts a new sequence.
    pub pid: u32,
    /// Padding, always 0.
    pub reserved: u32,
    /// Run the message belongs to.
    pub run_id: u64,
    /// Per-publisher sequence number, strictly increasing from 0.
    pub seq: u64,
    /// Plant tick the data refers to (state: measured at; command: computed from; plan: start;
    /// heartbeat, loop statistics and fault event: the tick of the publisher's cycle).
    pub tick: u64,
    /// Simulated time of the data, ns since the run epoch (`tick × plant period`): the time
    /// base of the recording.
    pub sample_time_ns: u64,
    /// CLOCK_MONOTONIC when the message was published, ns since the run epoch (data age); 0 for
    /// a message published before the start barrier.
    pub publish_ns: u64,
}

impl Header {
    /// A header for `source` in `run_id`; `seq`, `tick` and times are filled in per message.
    pub fn new(source: Role, run_id: u64) -> Self {
        Header {
            schema: SCHEMA_VERSION,
            source: source.code(),
            pid: std::process::id(),
            run_id,
            ..Default::default()
        }
    }
}

/// Bits of [`JointState::flags`].
pub mod state_flags {
    /// The plant is on its safe stop (no fresh command): braking, then holding its position.
    pub const WATCHDOG: u32 = 1 << 0;
    /// A joint is outside its limits.
    pub const LIMIT: u32 = 1 << 1;
    /// The applied torque was saturated on some joint.
    pub const SATURATED: u32 = 1 << 2;
}

/// Measured joint state, published by the plant every plant period.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.JointState.v2")]
pub struct JointState {
    /// Common header; `tick` is the plant tick of the measurement.
    pub header: Header,
    /// Generalized coordinates in use (the first `dof` entries of `q` and `qd`).
    pub dof: u32,
    /// [`state_flags`] bits.
    pub flags: u32,
    /// Actuator inputs in use (the first `inputs` entries of `tau_applied`).
    pub inputs: u32,
    /// Padding, always 0.
    pub reserved: u32,
    /// Joint positions, rad (or m for prismatic joints).
    pub q: [f64; MAX_DOF],
    /// Joint velocities.
    pub qd: [f64; MAX_DOF],
    /// Input the plant applied over the previous period (after saturation).
    pub tau_applied: [f64; MAX_DOF],
}

impl Default for JointState {
    fn default() -> Self {
        JointState {
            header: Header::default(),
            dof: 0,
            flags: 0,
            inputs: 0,
            reserved: 0,
            q: [0.0; MAX_DOF],
            qd: [0.0; MAX_DOF],
            tau_applied: [0.0; MAX_DOF],
        }
    }
}

/// Bits of [`JointCommand::flags`].
pub mod command_flags {
    /// The fast loop had no valid plan and used its fallback law.
    pub const FALLBACK_LAW: u32 = 1 << 0;
    /// Lockstep: the fast loop had no usable state for this tick (lost, late or rejected) and
    /// sends no new torque; the plant keeps the command it holds (its watchdog ages it).
    pub const HOLD: u32 = 1 << 1;
    /// The fast loop judges the sensor frozen (state unchanged while motion is commanded).
    pub const SENSOR_FROZEN: u32 = 1 << 2;
    /// Start-up: no plan has come yet and the first is not overdue (one slow period after the
    /// slow loop's first release); the fallback law holds the start (with
    /// [`FALLBACK_LAW`]), and no fault event is sent for it.
    pub const STARTUP: u32 = 1 << 3;
}

/// Joint torque command, published by the fast loop every fast period.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.JointCommand.v2")]
pub struct JointCommand {
    /// Common header; `tick` is the plant tick of the state it was computed from.
    pub header: Header,
    /// Actuator inputs in use (the first `inputs` entries of `tau`).
    pub inputs: u32,
    /// [`command_flags`] bits.
    pub flags: u32,
    /// Sequence number of the state this command was computed from.
    pub state_seq: u64,
    /// Actuator inputs: joint torques (forces for prismatic joints).
    pub tau: [f64; MAX_DOF],
}

impl Default for JointCommand {
    fn default() -> Self {
        JointCommand {
            header: Header::default(),
            inputs: 0,
            flags: 0,
            state_seq: 0,
            tau: [0.0; MAX_DOF],
        }
    }
}

/// Bits of [`Plan::status`].
pub mod plan_status {
    /// The plan is a fallback (solver failed or infeasible); follow it but count it.
    pub const FALLBACK: u32 = 1 << 0;
    /// The solver hit its iteration or time bound.
    pub const LIMIT_HIT: u32 = 1 << 1;
    /// Lockstep: the slow loop had no usable state for this cycle and sends no new plan; the
    /// fast loop keeps the plan it holds.
    pub const HOLD: u32 = 1 << 2;
}

/// A planned trajectory: piecewise-constant acceleration `u[j]` over steps of `step_ns`, with the
/// states `q[j]`, `qd[j]` at the step boundaries. Between boundaries the reference is the exact
/// double-integrator motion, so the fast loop can pick the element for any time (zero-order hold
/// on `u`) and a late plan degrades gracefully instead of stopping the arm.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.Plan.v3")]
pub struct Plan {
    /// Common header; `sample_time_ns` is the plan's start time, `tick` the state it used.
    pub header: Header,
    /// Joints in use.
    pub dof: u32,
    /// Steps in use (`1..=MAX_PLAN_STEPS`).
    pub steps: u32,
    /// Length of one step, ns.
    pub step_ns: u64,
    /// [`plan_status`] bits.
    pub status: u32,
    /// Solver iterations used (0 for a planner without iterations).
    pub iterations: u32,
    /// How long the plan took to compute, ns (wall clock; in lockstep a delay fault's emulated
    /// compute time included).
    pub solve_ns: u64,
    /// Planned acceleration per step and joint.
    pub u: [[f64; MAX_DOF]; MAX_PLAN_STEPS],
    /// Planned positions at the step boundaries (`steps + 1` used).
    pub q: [[f64; MAX_DOF]; MAX_PLAN_STEPS + 1],
    /// Planned velocities at the step boundaries (`steps + 1` used).
    pub qd: [[f64; MAX_DOF]; MAX_PLAN_STEPS + 1],
    /// The reference the plan tracks, at the step boundaries (`steps + 1` used): what tracking
    /// errors are measured against, and what the fast loop's terminal law holds.
    pub q_ref: [[f64; MAX_DOF]; MAX_PLAN_STEPS + 1],
    /// Reference velocities at the step boundaries.
    pub qd_ref: [[f64; MAX_DOF]; MAX_PLAN_STEPS + 1],
    /// Reference acceleration per step.
    pub u_ref: [[f64; MAX_DOF]; MAX_PLAN_STEPS],
}

impl Default for Plan {
    fn default() -> Self {
        Plan {
            header: Header::default(),
            dof: 0,
            steps: 0,
            step_ns: 0,
            status: 0,
            iterations: 0,
            solve_ns: 0,
            u: [[0.0; MAX_DOF]; MAX_PLAN_STEPS],
            q: [[0.0; MAX_DOF]; MAX_PLAN_STEPS + 1],
            qd: [[0.0; MAX_DOF]; MAX_PLAN_STEPS + 1],
            q_ref: [[0.0; MAX_DOF]; MAX_PLAN_STEPS + 1],
            qd_ref: [[0.0; MAX_DOF]; MAX_PLAN_STEPS + 1],
            u_ref: [[0.0; MAX_DOF]; MAX_PLAN_STEPS],
        }
    }
}

impl Plan {
    /// Time covered by the plan, ns.
    pub fn horizon_ns(&self) -> u64 {
        self.step_ns.saturating_mul(self.steps as u64)
    }
}

/// What the fast loop did in one cycle, for the logger and the reports.
#[derive(Debug, Clone, Copy, PartialEq, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.Telemetry.v2")]
pub struct Telemetry {
    /// Common header; `tick` as the command of the same cycle.
    pub header: Header,
    /// Joints in use.
    pub dof: u32,
    /// [`command_flags`] bits of the same cycle.
    pub flags: u32,
    /// Reference position used this cycle.
    pub q_ref: [f64; MAX_DOF],
    /// Reference velocity used this cycle.
    pub qd_ref: [f64; MAX_DOF],
    /// Commanded acceleration (the outer-loop input v).
    pub v: [f64; MAX_DOF],
    /// The law's own signals, as it declares them ([`super::signals::Signal`]: the sliding
    /// variable σ, u_ISM and ũ_eq for ISM; the chain errors and V for backstepping; ...);
    /// lanes a law does not declare stay 0. The names are the law's, carried by the run's
    /// catalog, not by the message.
    pub signals: [[f64; MAX_DOF]; LAW_SIGNALS],
    /// The commanded acceleration with the switching term replaced by its equivalent control
    /// (u_MPC + ũ_eq for ISM; `v` for a law without a switching term).
    pub v_eq: [f64; MAX_DOF],
    /// Tracking error e = q − q_ref of the state this cycle acted on.
    pub error: [f64; MAX_DOF],
}

impl Default for Telemetry {
    fn default() -> Self {
        Telemetry {
            header: Header::default(),
            dof: 0,
            flags: 0,
            q_ref: [0.0; MAX_DOF],
            qd_ref: [0.0; MAX_DOF],
            v: [0.0; MAX_DOF],
            signals: [[0.0; MAX_DOF]; LAW_SIGNALS],
            v_eq: [0.0; MAX_DOF],
            error: [0.0; MAX_DOF],
        }
    }
}

/// A loop's running totals and recent percentiles, published about once a second.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.LoopStats.v1")]
pub struct LoopStats {
    /// Common header; `source` says which loop.
    pub header: Header,
    /// Cycles run so far.
    pub cycles: u64,
    /// Cycles whose response time exceeded the deadline.
    pub deadline_misses: u64,
    /// Cycles that ran past the next release (releases were skipped).
    pub overruns: u64,
    /// Messages rejected by validation so far.
    pub rejects: u64,
    /// Wake-up latency p50 / p99 / max, ns.
    pub wakeup_ns: [u64; 3],
    /// Compute time p50 / p99 / max, ns.
    pub compute_ns: [u64; 3],
    /// Response time p50 / p99 / max, ns.
    pub response_ns: [u64; 3],
}

/// Lifecycle of a process, as published in its heartbeat.
pub mod process_state {
    /// Channels open, waiting for the start barrier.
    pub const READY: u32 = 1;
    /// Running its loop.
    pub const RUNNING: u32 = 2;
    /// Finished its loop, writing its statistics.
    pub const STOPPING: u32 = 3;
}

/// Liveness of a process, published while it waits for the start and then about once a second.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.Heartbeat.v1")]
pub struct Heartbeat {
    /// Common header; `source` says which process.
    pub header: Header,
    /// OS process id.
    pub pid: u32,
    /// [`process_state`] value.
    pub state: u32,
}

/// Kinds of [`FaultEvent`].
pub mod fault_kind {
    /// A message was rejected by validation (`code` = [`crate::wire::Reject::code`]).
    pub const REJECT: u32 = 1;
    /// A loop switched to its fallback law (`code` = 1 on entry, 0 on exit).
    pub const FALLBACK: u32 = 2;
    /// The plant's watchdog engaged (`code` = 1) or released (`code` = 0).
    pub const WATCHDOG: u32 = 3;
    /// The fast loop judged the sensor frozen (`code` = 1) or live again (`code` = 0).
    pub const SENSOR_FROZEN: u32 = 4;
    /// A planned fault was applied by this process (`code` = index in the plan, `value` = the
    /// simulated time, s).
    pub const INJECTED: u32 = 5;
    /// A peer's input stopped arriving in lockstep (`code` = 1) or came back (`code` = 0).
    pub const PEER_ABSENT: u32 = 6;
}

/// Something a process detected that a person should see in the log.
#[derive(Debug, Clone, Copy, PartialEq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.FaultEvent.v1")]
pub struct FaultEvent {
    /// Common header; `source` is the detector.
    pub header: Header,
    /// [`fault_kind`] value.
    pub kind: u32,
    /// Kind-specific code.
    pub code: u32,
    /// Role code of the peer involved (0 if none).
    pub peer: u32,
    /// Padding, always 0.
    pub reserved: u32,
    /// Kind-specific value (for a reject: the offending value if numeric).
    pub value: f64,
}

/// Launcher commands.
pub mod lifecycle_command {
    /// Start the loops at `epoch_ns`.
    pub const START: u32 = 1;
    /// Finish the current cycle, write statistics and exit.
    pub const STOP: u32 = 2;
}

/// The start barrier and the stop request, published by the launcher.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default, ZeroCopySend)]
#[repr(C)]
#[type_name("cadence.Lifecycle.v2")]
pub struct Lifecycle {
    /// Common header.
    pub header: Header,
    /// [`lifecycle_command`] value.
    pub command: u32,
    /// Padding, always 0.
    pub reserved: u32,
    /// The run epoch: absolute CLOCK_MONOTONIC time, ns, at which tick 0 is released.
    pub epoch_ns: u64,
    /// The same instant on the writer's wall clock (CLOCK_REALTIME, ns since the Unix epoch):
    /// another host's CLOCK_MONOTONIC has its own origin, so a bridge re-expresses the epoch
    /// on its host's clock through the wall clock, which the hosts keep in step (NTP, PTP).
    pub epoch_wall_ns: u64,
    /// The epoch less the writer's CLOCK_MONOTONIC when it published this message, ns
    /// (negative once the epoch is past): what a receiver on another host falls back on when
    /// the two wall clocks are not in step.
    pub lead_ns: i64,
}
