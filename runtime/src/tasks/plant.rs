//! The plant task: integrates the robot's physics over each period with the held input, and
//! owns the plant's safety policy: which commands it accepts, input saturation, the safe stop
//! when commands stop (brake within the torque limit, then hold the position), joint-limit
//! flags, and the measured state.

use super::{models, Fingerprint, Setup};
use crate::config::{ConfigError, Scenario, SensorSpec};
use crate::control::SafeStop;
use crate::model::bounds::over_box;
use crate::model::linalg::{mat_vec, vec_from, JointVec, ZERO_MAT, ZERO_VEC};
use crate::model::physics::PlantPhysics;
use crate::model::{rk4_step_fused, Model};
use crate::rng::SplitMix64;
use crate::stats::{EnergyReport, PlantCounters, SafeStopReport};
use crate::wire::{command_flags, state_flags, JointCommand, JointState, MAX_DOF};

/// Watchdog engagement times kept for the report (preallocated; later ones are counted only).
pub const ENTRIES_KEPT: usize = 64;

/// The plant's state diverged (a NaN or an infinity): the run cannot go on meaningfully.
#[derive(Debug, Clone, Copy, PartialEq, thiserror::Error)]
#[error("plant state diverged at tick {tick}: joint {joint} = {value}")]
pub struct Diverged {
    /// Tick.
    pub tick: u64,
    /// Joint.
    pub joint: usize,
    /// The value.
    pub value: f64,
}

/// The plant's energy books: `E(t) − E(0)` against `∫(B u)·q̇ dt − ∫τ_f·q̇ dt`, both integrated
/// by the same RK4 stages, so they agree to integration accuracy when no disturbance acts.
#[derive(Debug, Clone, Copy, Default, PartialEq)]
pub struct EnergyBalance {
    /// Mechanical energy at the start, J.
    pub initial: f64,
    /// Work of the inputs, J.
    pub input_work: f64,
    /// Energy dissipated by friction, J.
    pub friction_loss: f64,
}

/// The plant of a scenario. Allocation-free after construction.
pub struct PlantTask {
    physics: PlantPhysics,
    nominal: Model,
    dof: usize,
    inputs: usize,
    q: JointVec,
    qd: JointVec,
    held: Option<JointCommand>,
    tau_applied: JointVec,
    tau_max: JointVec,
    q_min: JointVec,
    q_max: JointVec,
    safe: SafeStop,
    safe_report: SafeStopReport,
    substeps: u32,
    period_ns: u64,
    watchdog_ticks: u64,
    tick: u64,
    sensor: SensorSpec,
    sensor_rng: SplitMix64,
    flags: u32,
    counters: PlantCounters,
    energy: EnergyBalance,
    disturbed: bool,
    fingerprint: Fingerprint,
    commands_applied: u64,
    watchdog_entries: Vec<f64>,
}

impl core::fmt::Debug for PlantTask {
    fn fmt(&self, f: &mut core::fmt::Formatter<'_>) -> core::fmt::Result {
        f.debug_struct("PlantTask")
            .field("dof", &self.dof)
            .field("inputs", &self.inputs)
            .field("tick", &self.tick)
            .field("q", &&self.q[..self.dof])
            .finish_non_exhaustive()
    }
}

impl PlantTask {
    /// The plant of a (validated) scenario, at tick 0 in its initial state.
    pub fn new(setup: &Setup<'_>) -> Result<Self, ConfigError> {
        Self::with_physics(
            setup.scenario,
            models::physics(setup)?,
            models::nominal(setup)?,
        )
    }

    /// The plant of a scenario around given physics and nominal model (the scenario gives the
    /// initial state, the limits and the loop).
    fn with_physics(
        s: &Scenario,
        physics: PlantPhysics,
        nominal: Model,
    ) -> Result<Self, ConfigError> {
        let r = &s.robot;
        let (dof, inputs) = (physics.model.dof(), physics.model.inputs());
        if dof != r.dof || inputs != r.inputs() {
            return Err(ConfigError::invalid(
                "robot.inputs",
                r.inputs(),
                format!(
                    "{} has {dof} coordinates and {inputs} inputs (robot.dof = {}, robot.inputs = {})",
                    r.model,
                    r.dof,
                    r.inputs()
                ),
            ));
        }
        let (q_min, q_max) = if r.q_min.is_empty() {
            ([f64::NEG_INFINITY; MAX_DOF], [f64::INFINITY; MAX_DOF])
        } else {
            (vec_from(&r.q_min), vec_from(&r.q_max))
        };
        let period_ns = s.plant.timing.period_ns();
        let (safe, safe_report) = safe_stop(s, &*physics.model, &*nominal, &q_min, &q_max)?;
        let mut p = PlantTask {
            physics,
            nominal,
            dof,
            inputs,
            q: vec_from(&r.q0),
            qd: vec_from(&s.qd0()),
            held: None,
            tau_applied: ZERO_VEC,
            tau_max: vec_from(&r.tau_max),
            q_min,
            q_max,
            safe,
            safe_report,
            substeps: s.plant.substeps,
            period_ns,
            watchdog_ticks: s.plant.watchdog_ticks(),
            tick: 0,
            sensor: r.sensor.unwrap_or_default(),
            sensor_rng: SplitMix64::new(s.scenario.seed, super::builders::streams::SENSOR),
            flags: 0,
            counters: PlantCounters::default(),
            energy: EnergyBalance::default(),
            disturbed: r.disturbance.as_ref().is_some_and(|d| d.acts()),
            fingerprint: Fingerprint::default(),
            commands_applied: 0,
            watchdog_entries: Vec::with_capacity(ENTRIES_KEPT),
        };
        p.energy.initial = p.physics.model.energy(&p.q, &p.qd);
        p.check_limits();
        p.mix_state();
        Ok(p)
    }

    fn mix_state(&mut self) {
        self.fingerprint.mix(self.tick);
        for i in 0..self.dof {
            self.fingerprint.mix(self.q[i].to_bits());
            self.fingerprint.mix(self.qd[i].to_bits());
        }
    }

    fn check_limits(&mut self) {
        let outside = (0..self.dof).any(|i| self.q[i] < self.q_min[i] || self.q[i] > self.q_max[i]);
        if outside {
            self.counters.limit_periods += 1;
            if self.flags & state_flags::LIMIT == 0 {
                self.counters.limit_entries += 1;
            }
            self.flags |= state_flags::LIMIT;
        } else {
            self.flags &= !state_flags::LIMIT;
        }
    }

    /// Offer a validated command; returns whether it is adopted (held from now on). Not
    /// adopted: a lockstep HOLD (no new command), one computed on a sensor the fast loop judges
    /// frozen (the held command ages and the safe stop takes over), or one older
    /// than the command held.
    pub fn accept(&mut self, cmd: &JointCommand) -> bool {
        if cmd.flags & (command_flags::HOLD | command_flags::SENSOR_FROZEN) != 0
            || self
                .held
                .as_ref()
                .is_some_and(|h| h.header.tick > cmd.header.tick)
        {
            return false;
        }
        self.held = Some(*cmd);
        self.commands_applied += 1;
        true
    }

    /// The command held, if any.
    pub fn held(&self) -> Option<&JointCommand> {
        self.held.as_ref()
    }

    /// Tick of the current state.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Simulated time of the current state, ns.
    pub fn time_ns(&self) -> u64 {
        self.tick * self.period_ns
    }

    /// Generalized coordinates.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// True while the safe stop acts (no fresh command).
    pub fn watchdog_active(&self) -> bool {
        self.flags & state_flags::WATCHDOG != 0
    }

    /// The measured state (true state plus sensor noise and quantisation), written into `s`
    /// (every field but the header's stamps).
    pub fn measure(&mut self, s: &mut JointState) {
        s.header.tick = self.tick;
        s.header.sample_time_ns = self.tick * self.period_ns;
        s.dof = self.dof as u32;
        s.inputs = self.inputs as u32;
        s.flags = self.flags;
        let sn = self.sensor;
        for i in 0..self.dof {
            let mut q = self.q[i];
            let mut qd = self.qd[i];
            if sn.q_noise_std > 0.0 {
                q += sn.q_noise_std * self.sensor_rng.gaussian();
            }
            if sn.qd_noise_std > 0.0 {
                qd += sn.qd_noise_std * self.sensor_rng.gaussian();
            }
            if sn.q_quantum > 0.0 {
                q = (q / sn.q_quantum).round() * sn.q_quantum;
            }
            s.q[i] = q;
            s.qd[i] = qd;
        }
        s.tau_applied = self.tau_applied;
    }

    /// The measured state as a new message.
    pub fn state(&mut self) -> JointState {
        let mut s = JointState::default();
        self.measure(&mut s);
        s
    }

    /// The safe stop's input for the coming period: its acceleration (brake, then hold) as
    /// generalized forces of the nominal model, `f = M̂(q) a + Ĉ(q, q̇) q̇ + ĝ(q)`, through
    /// the input map, `u = Bᵀ f` (what the actuators can do of it). The elastic forces are
    /// not cancelled: a held motor yields to its spring, and the hold's damping drains the
    /// elastic coordinates it couples to. Allocation-free.
    fn safe_input(&mut self) -> JointVec {
        let n = self.dof;
        let dt = self.period_ns as f64 * 1e-9;
        let mut a = ZERO_VEC;
        self.safe.acceleration(&self.q, &self.qd, dt, &mut a);
        let mut m = ZERO_MAT;
        let mut f = ZERO_VEC;
        let mut bias = ZERO_VEC;
        self.nominal.mass_matrix(&self.q, &mut m);
        mat_vec(n, &m, &a, &mut f);
        self.nominal.bias(&self.q, &self.qd, &mut bias);
        for i in 0..n {
            f[i] += bias[i];
        }
        match self.physics.model.input_matrix() {
            None => f,
            Some(b) => {
                let mut u = ZERO_VEC;
                for j in 0..self.inputs {
                    u[j] = (0..n).map(|i| b[i][j] * f[i]).sum();
                }
                u
            }
        }
    }

    /// The safe stop as derived for this plant.
    pub fn safe_stop_report(&self) -> &SafeStopReport {
        &self.safe_report
    }

    /// The input for the coming period: the held command if fresh (computed from a state at
    /// most the watchdog time old), else the safe stop's; saturated to ±tau_max.
    fn input_for_period(&mut self) -> JointVec {
        let inputs = self.inputs;
        let fresh = self.held.filter(|c| {
            self.tick <= c.header.tick + self.watchdog_ticks
                && c.tau.iter().take(inputs).all(|t| t.is_finite())
        });
        let mut tau = match fresh {
            Some(c) => {
                self.flags &= !state_flags::WATCHDOG;
                self.safe.release();
                c.tau
            }
            None => {
                let u = self.safe_input();
                if self.flags & state_flags::WATCHDOG == 0 {
                    self.counters.watchdog_engagements += 1;
                    if self.watchdog_entries.len() < ENTRIES_KEPT {
                        self.watchdog_entries
                            .push(self.tick as f64 * self.period_ns as f64 * 1e-9);
                    }
                }
                self.flags |= state_flags::WATCHDOG;
                self.counters.watchdog_periods += 1;
                u
            }
        };
        let mut saturated = false;
        for i in 0..inputs {
            let lim = self.tau_max[i];
            let t = tau[i].clamp(-lim, lim);
            saturated |= t != tau[i];
            tau[i] = t;
        }
        if saturated {
            self.counters.saturations += 1;
            self.flags |= state_flags::SATURATED;
        } else {
            self.flags &= !state_flags::SATURATED;
        }
        tau
    }

    /// Integrate `periods` plant periods holding the input (zero-order hold) and advance the
    /// tick.
    pub fn advance(&mut self, periods: u64) -> Result<(), Diverged> {
        let dt = self.period_ns as f64 * 1e-9 / self.substeps as f64;
        for _ in 0..periods {
            let tau = self.input_for_period();
            self.tau_applied = tau;
            self.physics.disturbance.resample(self.dof);
            let t0 = self.tick as f64 * self.period_ns as f64 * 1e-9;
            let n = self.dof;
            for s in 0..self.substeps {
                self.physics.t = t0 + s as f64 * dt;
                // Input power (B u)·q̇ and friction power τ_f·q̇, integrated with the state
                // (at each stage's configuration: an input map may turn with the bodies).
                let physics = &self.physics;
                let w = rk4_step_fused(n, &mut self.q, &mut self.qd, dt, |qs, vs, a| {
                    physics.accel_and_power(qs, vs, &tau, a)
                });
                self.energy.input_work += w[0];
                self.energy.friction_loss += w[1];
            }
            self.tick += 1;
            for i in 0..self.dof {
                for v in [self.q[i], self.qd[i]] {
                    if !v.is_finite() {
                        return Err(Diverged {
                            tick: self.tick,
                            joint: i,
                            value: v,
                        });
                    }
                }
            }
            self.check_limits();
            self.mix_state();
        }
        Ok(())
    }

    /// Add a fault-plan disturbance (see [`crate::model::physics::Disturbance::set_fault`]);
    /// the energy balance no longer closes, and the report says so.
    pub fn set_fault_disturbance(
        &mut self,
        amplitude: &[f64],
        frequency_hz: f64,
        from_s: f64,
        to_s: f64,
    ) {
        self.physics
            .disturbance
            .set_fault(amplitude, frequency_hz, from_s, to_s);
        self.disturbed = true;
    }

    /// Set the payload (models with a tool point); false if the model has none.
    pub fn set_payload(&mut self, kg: f64) -> bool {
        self.physics.model.set_payload(kg)
    }

    /// True positions now.
    pub fn q(&self) -> &[f64] {
        &self.q[..self.dof]
    }

    /// True velocities now.
    pub fn qd(&self) -> &[f64] {
        &self.qd[..self.dof]
    }

    /// Saturation, watchdog and limit counters.
    pub fn counters(&self) -> PlantCounters {
        self.counters
    }

    /// Commands adopted so far.
    pub fn commands_applied(&self) -> u64 {
        self.commands_applied
    }

    /// Simulated times the watchdog engaged, s (the first [`ENTRIES_KEPT`]).
    pub fn watchdog_entries_s(&self) -> &[f64] {
        &self.watchdog_entries
    }

    /// The energy books now.
    pub fn energy_report(&self) -> EnergyReport {
        let current = self.physics.model.energy(&self.q, &self.qd);
        let e = &self.energy;
        let residual = (current - e.initial) - (e.input_work - e.friction_loss);
        let scale = e
            .initial
            .abs()
            .max(current.abs())
            .max(e.input_work.abs())
            .max(1.0);
        EnergyReport {
            initial: e.initial,
            current,
            input_work: e.input_work,
            friction_loss: e.friction_loss,
            residual,
            relative_residual: residual.abs() / scale,
            disturbance_active: self.disturbed,
        }
    }

    /// Fingerprint of every true state produced so far (tick, q, q̇ bit patterns).
    pub fn trajectory_hash(&self) -> u64 {
        self.fingerprint.value()
    }
}

/// The plant's safe stop: which coordinates an actuator drives, what each can do at worst
/// over the joint range (the nominal model's largest inertia and gravity load against the
/// torque limit), the braking deceleration and the hold gains of `[plant.safe_stop]`, and the
/// longest time to standstill from the velocity bound.
fn safe_stop(
    s: &Scenario,
    plant: &dyn crate::model::Manipulator,
    nominal: &dyn crate::model::Manipulator,
    q_min: &JointVec,
    q_max: &JointVec,
) -> Result<(SafeStop, SafeStopReport), ConfigError> {
    let (n, m) = (plant.dof(), plant.inputs());
    let cfg = s.plant.safe_stop;
    let tau_max = &s.robot.tau_max;
    // The force the inputs can put on coordinate i at most, and whether they can at all.
    let mut force = [0.0; MAX_DOF];
    let mut actuated = [false; MAX_DOF];
    for i in 0..n {
        force[i] = match plant.input_matrix() {
            None => tau_max.get(i).copied().unwrap_or(0.0),
            Some(b) => (0..m)
                .map(|j| b[i][j].abs() * tau_max.get(j).copied().unwrap_or(0.0))
                .sum(),
        };
        actuated[i] = force[i] > 0.0;
    }
    // The joint range, or a turn either side of the start where a coordinate has no limits.
    let q0 = vec_from(&s.robot.q0);
    let mut lo = ZERO_VEC;
    let mut hi = ZERO_VEC;
    for i in 0..n {
        lo[i] = if q_min[i].is_finite() {
            q_min[i]
        } else {
            q0[i] - std::f64::consts::PI
        };
        hi[i] = if q_max[i].is_finite() {
            q_max[i]
        } else {
            q0[i] + std::f64::consts::PI
        };
    }
    let bounds = over_box(nominal, &lo, &hi);
    let mut available = ZERO_VEC;
    let mut brake = ZERO_VEC;
    for i in (0..n).filter(|&i| actuated[i]) {
        let left = force[i] - bounds.gravity_max[i];
        if left <= 0.0 || bounds.inertia_max[i] <= 0.0 {
            return Err(ConfigError::invalid(
                "robot.tau_max",
                format!("{:?}", tau_max),
                format!(
                    "coordinate {i} can exert {:.3} at most, and gravity needs up to {:.3} over the joint range: the plant could not brake or hold it",
                    force[i], bounds.gravity_max[i]
                ),
            ));
        }
        available[i] = left / bounds.inertia_max[i];
        brake[i] = cfg.brake_fraction * available[i];
    }
    let mut safe = SafeStop::new(
        n,
        &actuated[..n],
        &brake[..n],
        &available[..n],
        cfg.hold_kp,
        cfg.hold_kd,
        q_min,
        q_max,
    );
    // An unactuated elastic coordinate is damped (ζ = 0.7 of its own spring and largest
    // inertia) through the actuated coordinate its spring couples it to most.
    let mut free_damping = vec![0.0; n];
    let mut free_settle_s = 0.0f64;
    if let Some(k) = nominal.stiffness() {
        for j in (0..n).filter(|&j| !actuated[j] && k[j][j] > 0.0) {
            let via = (0..n)
                .filter(|&i| actuated[i] && k[i][j] != 0.0)
                .max_by(|&a, &b| k[a][j].abs().total_cmp(&k[b][j].abs()));
            if let Some(i) = via {
                let c = 2.0 * 0.7 * (k[j][j] * bounds.inertia_max[j]).sqrt();
                safe.damp_through(i, j, c / k[i][j]);
                free_damping[j] = c;
                // The slowest decay: rate c / (2 M_jj) at the largest inertia.
                free_settle_s = free_settle_s.max(16.0 * bounds.inertia_max[j] / c);
            }
        }
    }
    let bound = s
        .constraints
        .as_ref()
        .map(|c| c.qd_max.clone())
        .filter(|v| v.len() == n)
        .unwrap_or_default();
    let settle_s = safe.settle_s().max(free_settle_s);
    let stop_time_s = bound
        .iter()
        .enumerate()
        .map(|(i, v)| {
            if actuated[i] {
                safe.stop_time_s(i, *v) - safe.settle_s() + settle_s
            } else {
                0.0
            }
        })
        .collect();
    let report = SafeStopReport {
        actuated: actuated[..n].to_vec(),
        accel_available: available[..n].to_vec(),
        brake_decel: brake[..n].to_vec(),
        hold_kp: cfg.hold_kp,
        hold_kd: cfg.hold_kd,
        free_damping,
        // The actuated coordinates come to standstill only once the springs they damp have.
        settle_s,
        free_settle_s,
        velocity_bound: bound,
        stop_time_s,
        bound_samples: bounds.samples,
    };
    Ok((safe, report))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Manipulator;
    use crate::tasks::Catalog;

    fn scenario() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        )))
        .unwrap()
    }

    fn command(tick: u64, tau: [f64; 3]) -> JointCommand {
        let mut c = JointCommand {
            inputs: 3,
            ..Default::default()
        };
        c.header.tick = tick;
        c.tau[..3].copy_from_slice(&tau);
        c
    }

    /// Hold `cmd` and integrate `periods`.
    fn drive(p: &mut PlantTask, cmd: &JointCommand, periods: u64) {
        assert!(p.accept(cmd));
        p.advance(periods).unwrap();
    }

    #[test]
    fn without_commands_the_watchdog_holds_the_arm_and_releases_on_a_fresh_one() {
        let s = scenario();
        let mut p = PlantTask::new(&Setup::new(&s, &Catalog::core()).unwrap()).unwrap();
        p.advance(1000).unwrap();
        assert!(p.watchdog_active());
        assert_eq!(p.counters().watchdog_engagements, 1);
        assert_eq!(p.counters().watchdog_periods, 1000);
        assert_eq!(p.watchdog_entries_s(), &[0.0]);
        assert!(p.state().flags & state_flags::WATCHDOG != 0);
        // The safe stop holds the perturbed arm where it was against the seed-000 disturbance
        // it does not know (up to 68 rad/s² on joint 3): within d / k_p = 68 / 10⁴ rad, far
        // inside the 0.05 rad the contract allows.
        for (i, q) in p.q().iter().enumerate() {
            assert!(
                q.abs() < 0.01,
                "joint {i} drifted to {q} under the safe stop"
            );
        }
        let tick = p.tick();
        drive(&mut p, &command(tick, [0.0, -40.0, 0.0]), 1);
        assert!(!p.watchdog_active());
        assert_eq!(p.counters().watchdog_engagements, 1);
    }

    #[test]
    fn a_command_older_than_the_watchdog_time_is_not_applied() {
        let s = scenario();
        let mut p = PlantTask::new(&Setup::new(&s, &Catalog::core()).unwrap()).unwrap();
        drive(&mut p, &command(0, [0.0, 0.0, 0.0]), 5); // ages 0..4 ticks: fresh (5 ms)
        assert!(!p.watchdog_active());
        p.advance(2).unwrap(); // 5 ms old, then 6: stale
        assert!(p.watchdog_active());
        assert_eq!(p.counters().watchdog_periods, 1);
    }

    #[test]
    fn holds_frozen_sensor_and_older_commands_are_not_adopted() {
        let s = scenario();
        let mut p = PlantTask::new(&Setup::new(&s, &Catalog::core()).unwrap()).unwrap();
        assert!(p.accept(&command(5, [1.0, 0.0, 0.0])));
        let mut older = command(4, [2.0, 0.0, 0.0]);
        assert!(!p.accept(&older), "older than the one held");
        older.header.tick = 6;
        older.flags = command_flags::HOLD;
        assert!(!p.accept(&older), "a lockstep HOLD is no command");
        older.flags = command_flags::SENSOR_FROZEN;
        assert!(!p.accept(&older), "computed on a frozen sensor");
        assert_eq!(p.held().unwrap().tau[0], 1.0);
        assert_eq!(p.commands_applied(), 1);
    }

    #[test]
    fn torques_are_saturated_and_counted_and_non_finite_ones_never_applied() {
        let s = scenario();
        let mut p = PlantTask::new(&Setup::new(&s, &Catalog::core()).unwrap()).unwrap();
        drive(&mut p, &command(0, [1e4, 0.0, -1e4]), 1);
        let st = p.state();
        assert_eq!(st.tau_applied[0], 600.0);
        assert_eq!(st.tau_applied[2], -300.0);
        assert!(st.flags & state_flags::SATURATED != 0);
        assert_eq!(p.counters().saturations, 1);
        drive(&mut p, &command(1, [f64::NAN, 0.0, 0.0]), 1);
        assert!(
            p.watchdog_active(),
            "a NaN command falls back to the safe stop"
        );
        assert!(p.state().tau_applied[..3].iter().all(|t| t.is_finite()));
    }

    #[test]
    fn leaving_the_joint_limits_is_flagged_and_counted_and_the_run_goes_on() {
        let mut s = scenario();
        s.robot.q_max[2] = 0.05;
        let mut p = PlantTask::new(&Setup::new(&s, &Catalog::core()).unwrap()).unwrap();
        // Push joint 3 up against gravity for 0.3 s.
        for k in 0..300 {
            drive(&mut p, &command(k, [0.0, -40.0, 80.0]), 1);
        }
        assert!(p.q()[2] > 0.05, "{:?}", p.q());
        assert!(p.state().flags & state_flags::LIMIT != 0);
        assert_eq!(p.counters().limit_entries, 1);
        assert!(p.counters().limit_periods > 0);
    }

    /// A motor and a link joined by a spring, the motor alone driven: an under-actuated plant
    /// (`K ≠ 0`, `B ≠ I`) of 2 coordinates and 1 input.
    struct MotorSpringLink {
        k: crate::model::JointMat,
        b: crate::model::JointMat,
    }

    impl Manipulator for MotorSpringLink {
        fn dof(&self) -> usize {
            2
        }
        fn inputs(&self) -> usize {
            1
        }
        fn mass_matrix(&self, _q: &JointVec, m: &mut crate::model::JointMat) {
            m[0][0] = 0.5;
            m[1][1] = 2.0;
            m[0][1] = 0.0;
            m[1][0] = 0.0;
        }
        fn coriolis_matrix(&self, _q: &JointVec, _qd: &JointVec, c: &mut crate::model::JointMat) {
            *c = [[0.0; MAX_DOF]; MAX_DOF];
        }
        fn gravity(&self, _q: &JointVec, g: &mut JointVec) {
            *g = ZERO_VEC;
        }
        fn potential_energy(&self, _q: &JointVec) -> f64 {
            0.0
        }
        fn stiffness(&self) -> Option<&crate::model::JointMat> {
            Some(&self.k)
        }
        fn input_matrix(&self) -> Option<&crate::model::JointMat> {
            Some(&self.b)
        }
    }

    fn motor_spring_link() -> Model {
        let mut k = [[0.0; MAX_DOF]; MAX_DOF];
        (k[0][0], k[0][1], k[1][0], k[1][1]) = (100.0, -100.0, -100.0, 100.0);
        let mut b = [[0.0; MAX_DOF]; MAX_DOF];
        b[0][0] = 1.0;
        Box::new(MotorSpringLink { k, b })
    }

    fn under_actuated() -> PlantTask {
        let text = std::fs::read_to_string(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/double-integrator.toml"
        ))
        .unwrap();
        let mut s = Scenario::from_toml(&text).unwrap();
        s.robot.dof = 2;
        s.robot.inputs = Some(1);
        s.robot.inertia = vec![1.0, 1.0];
        s.robot.q0 = vec![0.0, 0.0];
        s.robot.tau_max = vec![5.0];
        let physics = PlantPhysics {
            model: motor_spring_link(),
            friction: None,
            disturbance: crate::model::physics::Disturbance::new(None, 1, 2),
            t: 0.0,
        };
        PlantTask::with_physics(&s, physics, motor_spring_link()).unwrap()
    }

    #[test]
    fn an_under_actuated_plant_is_driven_through_its_input_map_and_keeps_its_books() {
        let mut p = under_actuated();
        let mut c = JointCommand {
            inputs: 1,
            ..Default::default()
        };
        c.tau[0] = 9.0; // beyond tau_max = 5: saturated
        for k in 0..400 {
            c.header.tick = k;
            assert!(p.accept(&c));
            p.advance(1).unwrap();
            if k == 0 {
                // The motor starts alone; the link only through the spring that winds up.
                assert!(p.qd()[0] > 0.0 && p.qd()[1].abs() < 1e-3 * p.qd()[0]);
            }
        }
        let st = p.state();
        assert_eq!((st.dof, st.inputs), (2, 1));
        assert_eq!(st.tau_applied[0], 5.0);
        assert!(st.flags & state_flags::SATURATED != 0);
        assert!(p.qd()[1] != 0.0, "the spring drives the link: {:?}", p.qd());
        // ΔE = ∫ (B u)·q̇ dt to integration accuracy: the books close for K and B too.
        let e = p.energy_report();
        assert!(e.input_work > 0.1, "{e:?}");
        assert!(e.relative_residual < 1e-9, "{e:?}");
    }

    #[test]
    fn the_safe_stop_of_an_under_actuated_plant_holds_the_motor_and_damps_the_link() {
        let mut p = under_actuated();
        let r = p.safe_stop_report().clone();
        assert_eq!(r.actuated, vec![true, false]);
        // A = τ_max / J = 5 / 0.5 on the motor, nothing on the link; a_b = A / 2.
        let tm = 5.0;
        assert_eq!(r.accel_available, vec![tm / 0.5, 0.0]);
        assert_eq!(r.brake_decel, vec![tm, 0.0]);
        assert!(r.free_damping[1] > 0.0 && r.free_damping[0] == 0.0, "{r:?}");
        p.qd[0] = 0.4;
        p.qd[1] = -1.0;
        let mut link_peak_late: f64 = 0.0;
        for k in 0..4000 {
            p.advance(1).unwrap();
            assert!(p.watchdog_active());
            assert!(p.state().tau_applied[0].abs() <= tm);
            if k >= 3000 {
                link_peak_late = link_peak_late.max(p.qd()[1].abs());
            }
        }
        // Within 4 s the link has come to rest through the motor, and both stand still where
        // the motor's hold settled: the braking ramp's 0.4² / (2 a_b) on, less the damping's
        // motion S·q̇_link (up to 0.2 rad here), and less what a weak motor gave way by.
        assert!(
            link_peak_late < 0.01,
            "the link still moves: {link_peak_late}"
        );
        assert!(p.qd()[0].abs() < 0.01, "{:?}", p.qd());
        assert!(p.q()[0].abs() < 0.3, "{:?}", p.q());
        assert!(
            (p.q()[0] - p.q()[1]).abs() < 0.01,
            "the spring relaxed: {:?}",
            p.q()
        );
    }

    #[test]
    fn the_same_seed_gives_the_same_plant_and_another_seed_another() {
        let s = scenario();
        let run = |s: &Scenario| {
            let mut p = PlantTask::new(&Setup::new(s, &Catalog::core()).unwrap()).unwrap();
            for k in 0..100 {
                drive(&mut p, &command(k, [0.0, -37.0, 0.0]), 1);
            }
            p.trajectory_hash()
        };
        assert_eq!(run(&s), run(&s));
        let mut t = s.clone();
        t.scenario.seed += 1;
        assert_ne!(run(&s), run(&t));
    }
}
