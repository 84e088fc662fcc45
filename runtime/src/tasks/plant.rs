use super::Fingerprint;
use crate::config::{ConfigError, Scenario, SensorSpec};
use crate::model::build::{build_model, plant_model, streams};
use crate::model::linalg::{vec_from, JointVec, ZERO_VEC};
use crate::model::physics::{Disturbance, Friction, PlantPhysics};
use crate::model::{rk4_step_with_power, AnyModel, Manipulator};
use crate::rng::SplitMix64;
use crate::wire::{state_flags, Header, JointCommand, JointState};
use serde::Serialize;

/// The plant's counters, as reported.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize)]
pub struct PlantCounters {
    /// Periods in which some joint's torque was saturated.
    pub saturations: u64,
    /// Periods run on the safe torque (no fresh command).
    pub watchdog_periods: u64,
    /// Times the watchdog engaged.
    pub watchdog_engagements: u64,
    /// Periods ended with a joint outside its limits.
    pub limit_periods: u64,
    /// Times a joint left its limits.
    pub limit_entries: u64,
}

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

/// The plant: integrates the robot's physics over each period with the held torque, saturates
/// torques, falls back to a safe torque when commands stop, flags joint-limit violations and
/// produces the measured state. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct PlantTask {
    physics: PlantPhysics,
    nominal: AnyModel,
    dof: usize,
    q: JointVec,
    qd: JointVec,
    tau_applied: JointVec,
    tau_max: JointVec,
    q_min: JointVec,
    q_max: JointVec,
    damping: JointVec,
    substeps: u32,
    period_ns: u64,
    watchdog_ticks: u64,
    tick: u64,
    sensor: SensorSpec,
    sensor_rng: SplitMix64,
    flags: u32,
    /// Counters for the report.
    pub counters: PlantCounters,
    /// Energy bookkeeping.
    pub energy: EnergyBalance,
    disturbed: bool,
    fingerprint: Fingerprint,
}

/// The plant's energy books: `E(t) − E(0)` against `∫τ·q̇ dt − ∫τ_f·q̇ dt`, both integrated by
/// the same RK4 stages, so they agree to integration accuracy when no disturbance acts.
#[derive(Debug, Clone, Copy, Default, PartialEq, Serialize)]
pub struct EnergyBalance {
    /// Mechanical energy ½q̇ᵀMq̇ + V at the start, J.
    pub initial: f64,
    /// Work of the applied torques, J.
    pub input_work: f64,
    /// Energy dissipated by friction, J.
    pub friction_loss: f64,
}

/// The energy books at a point in the run, as reported.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct EnergyReport {
    /// E(0), J.
    pub initial: f64,
    /// E(now), J.
    pub current: f64,
    /// ∫τ·q̇ dt, J.
    pub input_work: f64,
    /// ∫τ_f·q̇ dt, J.
    pub friction_loss: f64,
    /// (E(now) − E(0)) − (input_work − friction_loss), J.
    pub residual: f64,
    /// |residual| / max(|E(0)|, |E(now)|, input_work magnitude, 1 J).
    pub relative_residual: f64,
    /// A disturbance acts on the plant: its work is not booked, the balance does not close.
    pub disturbance_active: bool,
}

impl PlantTask {
    /// The plant of a (validated) scenario, at tick 0 in its initial state.
    pub fn from_scenario(s: &Scenario) -> Result<Self, ConfigError> {
        let r = &s.robot;
        let dof = r.dof;
        let seed = s.scenario.seed;
        let physics = PlantPhysics {
            model: plant_model(r, seed)?,
            friction: r.friction.as_ref().map(Friction::new),
            disturbance: Disturbance::new(r.disturbance.as_ref(), seed, streams::DISTURBANCE),
            t: 0.0,
        };
        let (q_min, q_max) = if r.q_min.is_empty() {
            (
                [f64::NEG_INFINITY; crate::wire::MAX_DOF],
                [f64::INFINITY; crate::wire::MAX_DOF],
            )
        } else {
            (vec_from(&r.q_min), vec_from(&r.q_max))
        };
        let period_ns = s.plant.timing.period_ns();
        let mut p = PlantTask {
            physics,
            nominal: build_model(s.nominal_model(), "nominal")?,
            dof,
            q: vec_from(&r.q0),
            qd: vec_from(&s.qd0()),
            tau_applied: ZERO_VEC,
            tau_max: vec_from(&r.tau_max),
            q_min,
            q_max,
            damping: vec_from(&s.safe_damping()),
            substeps: s.plant.substeps,
            period_ns,
            watchdog_ticks: ((s.plant.watchdog_ms * 1e6) / period_ns as f64)
                .ceil()
                .max(1.0) as u64,
            tick: 0,
            sensor: r.sensor.unwrap_or_default(),
            sensor_rng: SplitMix64::new(seed, streams::SENSOR),
            flags: 0,
            counters: PlantCounters::default(),
            energy: EnergyBalance::default(),
            disturbed: r.disturbance.as_ref().is_some_and(|d| {
                d.eta_amplitude
                    .iter()
                    .chain(&d.sine_amplitude)
                    .chain(&d.step_amplitude)
                    .any(|a| *a != 0.0)
            }),
            fingerprint: Fingerprint::default(),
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

    /// Tick of the current state.
    pub fn tick(&self) -> u64 {
        self.tick
    }

    /// Joints.
    pub fn dof(&self) -> usize {
        self.dof
    }

    /// True while the safe torque is applied.
    pub fn watchdog_active(&self) -> bool {
        self.flags & state_flags::WATCHDOG != 0
    }

    /// The measured state (true state plus sensor noise and quantisation) as a message.
    pub fn state(&mut self) -> JointState {
        let mut s = JointState {
            header: Header {
                tick: self.tick,
                sample_time_ns: self.tick * self.period_ns,
                ..Default::default()
            },
            dof: self.dof as u32,
            flags: self.flags,
            ..Default::default()
        };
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
        s
    }

    /// The torque for the coming period: the command if fresh (computed from a state at most
    /// the watchdog time old), else the safe torque ĝ(q) − D q̇; saturated to ±tau_max.
    fn torque_for_period(&mut self, command: Option<&JointCommand>) -> JointVec {
        let fresh = command.filter(|c| {
            self.tick <= c.header.tick + self.watchdog_ticks
                && c.tau.iter().take(self.dof).all(|t| t.is_finite())
        });
        let mut tau = ZERO_VEC;
        match fresh {
            Some(c) => {
                tau = c.tau;
                self.flags &= !state_flags::WATCHDOG;
            }
            None => {
                self.nominal.gravity(&self.q, &mut tau);
                for i in 0..self.dof {
                    tau[i] -= self.damping[i] * self.qd[i];
                }
                if self.flags & state_flags::WATCHDOG == 0 {
                    self.counters.watchdog_engagements += 1;
                }
                self.flags |= state_flags::WATCHDOG;
                self.counters.watchdog_periods += 1;
            }
        }
        let mut saturated = false;
        for i in 0..self.dof {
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

    /// Integrate `periods` plant periods holding the newest command (zero-order hold), or the
    /// safe torque when it is stale or absent, and advance the tick.
    pub fn advance(
        &mut self,
        command: Option<&JointCommand>,
        periods: u64,
    ) -> Result<(), Diverged> {
        let dt = self.period_ns as f64 * 1e-9 / self.substeps as f64;
        for _ in 0..periods {
            let tau = self.torque_for_period(command);
            self.tau_applied = tau;
            self.physics.disturbance.resample(self.dof);
            let t0 = self.tick as f64 * self.period_ns as f64 * 1e-9;
            let n = self.dof;
            let friction = self.physics.friction;
            for s in 0..self.substeps {
                self.physics.t = t0 + s as f64 * dt;
                // Input power τ·q̇ and friction power τ_f·q̇, integrated with the state.
                let w = rk4_step_with_power(
                    &self.physics,
                    &mut self.q,
                    &mut self.qd,
                    &tau,
                    dt,
                    |_, v| {
                        let mut p_in = 0.0;
                        let mut p_f = 0.0;
                        for i in 0..n {
                            p_in += tau[i] * v[i];
                            if let Some(f) = &friction {
                                p_f += f.torque(i, v[i]) * v[i];
                            }
                        }
                        [p_in, p_f]
                    },
                );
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

    /// True positions now.
    pub fn q(&self) -> &[f64] {
        &self.q[..self.dof]
    }

    /// True velocities now.
    pub fn qd(&self) -> &[f64] {
        &self.qd[..self.dof]
    }

    /// Set the payload (serial-chain plants; ignored otherwise). For payload-step faults.
    pub fn set_payload(&mut self, kg: f64) {
        if let AnyModel::SerialChain(c) = &mut self.physics.model {
            c.set_payload(kg);
        }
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::wire::MAX_DOF;

    fn scenario() -> Scenario {
        Scenario::load(std::path::Path::new(concat!(
            env!("CARGO_MANIFEST_DIR"),
            "/../config/default.toml"
        )))
        .unwrap()
    }

    fn command(tick: u64, tau: [f64; 3]) -> JointCommand {
        let mut c = JointCommand {
            dof: 3,
            ..Default::default()
        };
        c.header.tick = tick;
        c.tau[..3].copy_from_slice(&tau);
        c
    }

    #[test]
    fn without_commands_the_watchdog_holds_the_arm_and_releases_on_a_fresh_one() {
        let s = scenario();
        let mut p = PlantTask::from_scenario(&s).unwrap();
        p.advance(None, 1000).unwrap();
        assert!(p.watchdog_active());
        assert_eq!(p.counters.watchdog_engagements, 1);
        assert_eq!(p.counters.watchdog_periods, 1000);
        assert!(p.state().flags & state_flags::WATCHDOG != 0);
        // Nominal gravity compensation plus damping against the perturbed, disturbed arm: it
        // drifts slowly instead of falling (falling from q2 = 0 under 37 N·m moves it by radians).
        for (i, q) in p.q().iter().enumerate() {
            assert!(
                q.abs() < 0.5,
                "joint {i} drifted to {q} under the safe torque"
            );
        }
        let tick = p.tick();
        p.advance(Some(&command(tick, [0.0, -40.0, 0.0])), 1)
            .unwrap();
        assert!(!p.watchdog_active());
        assert_eq!(p.counters.watchdog_engagements, 1);
    }

    #[test]
    fn a_command_older_than_the_watchdog_time_is_not_applied() {
        let s = scenario();
        let mut p = PlantTask::from_scenario(&s).unwrap();
        let c = command(0, [0.0, 0.0, 0.0]);
        p.advance(Some(&c), 5).unwrap(); // ages 0..4 ticks: fresh (5 ms watchdog)
        assert!(!p.watchdog_active());
        p.advance(Some(&c), 2).unwrap(); // 5 ms old, then 6: stale
        assert!(p.watchdog_active());
        assert_eq!(p.counters.watchdog_periods, 1);
    }

    #[test]
    fn torques_are_saturated_and_counted_and_non_finite_ones_never_applied() {
        let s = scenario();
        let mut p = PlantTask::from_scenario(&s).unwrap();
        p.advance(Some(&command(0, [1e4, 0.0, -1e4])), 1).unwrap();
        let st = p.state();
        assert_eq!(st.tau_applied[0], 600.0);
        assert_eq!(st.tau_applied[2], -300.0);
        assert!(st.flags & state_flags::SATURATED != 0);
        assert_eq!(p.counters.saturations, 1);
        p.advance(Some(&command(1, [f64::NAN, 0.0, 0.0])), 1)
            .unwrap();
        assert!(
            p.watchdog_active(),
            "a NaN command falls back to the safe torque"
        );
        assert!(p.state().tau_applied[..3].iter().all(|t| t.is_finite()));
    }

    #[test]
    fn leaving_the_joint_limits_is_flagged_and_counted_and_the_run_goes_on() {
        let mut s = scenario();
        s.robot.q_max[2] = 0.05;
        let mut p = PlantTask::from_scenario(&s).unwrap();
        // Push joint 3 up against gravity for 0.3 s.
        for k in 0..300 {
            p.advance(Some(&command(k, [0.0, -40.0, 80.0])), 1).unwrap();
        }
        assert!(p.q()[2] > 0.05, "{:?}", p.q());
        assert!(p.state().flags & state_flags::LIMIT != 0);
        assert_eq!(p.counters.limit_entries, 1);
        assert!(p.counters.limit_periods > 0);
    }

    #[test]
    fn the_same_seed_gives_the_same_plant_and_another_seed_another() {
        let s = scenario();
        let run = |s: &Scenario| {
            let mut p = PlantTask::from_scenario(s).unwrap();
            for k in 0..100 {
                p.advance(Some(&command(k, [0.0, -37.0, 0.0])), 1).unwrap();
            }
            p.trajectory_hash()
        };
        assert_eq!(run(&s), run(&s));
        let mut t = s.clone();
        t.scenario.seed += 1;
        assert_ne!(run(&s), run(&t));
        let _ = MAX_DOF;
    }
}
