use super::Fingerprint;
use crate::config::{RobotModel, Scenario};
use crate::model::{rk4_step, DoubleIntegrator, ForwardDynamics, JointVec};
use crate::wire::{state_flags, Header, JointState, MAX_DOF};

/// The plant: integrates the robot model over each period with the held torque and produces the
/// measured state. Allocation-free after construction.
#[derive(Debug, Clone)]
pub struct PlantTask {
    model: DoubleIntegrator,
    dof: usize,
    q: JointVec,
    qd: JointVec,
    tau_applied: JointVec,
    tau_max: JointVec,
    substeps: u32,
    period_ns: u64,
    tick: u64,
    saturated_now: bool,
    /// Periods in which some joint's torque was saturated.
    pub saturations: u64,
    /// Periods integrated with no command (zero torque).
    pub periods_without_command: u64,
    fingerprint: Fingerprint,
}

impl PlantTask {
    /// The plant of a (validated) scenario, at tick 0 in its initial state.
    pub fn from_scenario(s: &Scenario) -> Self {
        let model = match s.robot.model {
            RobotModel::DoubleIntegrator => DoubleIntegrator::new(&s.robot.inertia),
        };
        let dof = s.robot.dof;
        let mut q = [0.0; MAX_DOF];
        let mut qd = [0.0; MAX_DOF];
        let mut tau_max = [0.0; MAX_DOF];
        q[..dof].copy_from_slice(&s.robot.q0);
        qd[..dof].copy_from_slice(&s.qd0());
        tau_max[..dof].copy_from_slice(&s.robot.tau_max);
        let mut p = PlantTask {
            model,
            dof,
            q,
            qd,
            tau_applied: [0.0; MAX_DOF],
            tau_max,
            substeps: s.plant.substeps,
            period_ns: s.plant.timing.period_ns(),
            tick: 0,
            saturated_now: false,
            saturations: 0,
            periods_without_command: 0,
            fingerprint: Fingerprint::default(),
        };
        p.mix_state();
        p
    }

    fn mix_state(&mut self) {
        self.fingerprint.mix(self.tick);
        for i in 0..self.dof {
            self.fingerprint.mix(self.q[i].to_bits());
            self.fingerprint.mix(self.qd[i].to_bits());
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

    /// The current state as a message (header: tick and sample time; the writer stamps the rest).
    pub fn state(&self) -> JointState {
        let mut s = JointState {
            header: Header {
                tick: self.tick,
                sample_time_ns: self.tick * self.period_ns,
                ..Default::default()
            },
            dof: self.dof as u32,
            flags: if self.saturated_now {
                state_flags::SATURATED
            } else {
                0
            },
            ..Default::default()
        };
        s.q = self.q;
        s.qd = self.qd;
        s.tau_applied = self.tau_applied;
        s
    }

    /// Apply `tau` (saturated to ±tau_max; `None`: no command, zero torque) with zero-order hold
    /// for `periods` plant periods, and advance the tick.
    pub fn advance(&mut self, tau: Option<&JointVec>, periods: u64) {
        let mut applied = [0.0; MAX_DOF];
        self.saturated_now = false;
        match tau {
            Some(t) => {
                for i in 0..self.dof {
                    let lim = self.tau_max[i];
                    applied[i] = t[i].clamp(-lim, lim);
                    self.saturated_now |= applied[i] != t[i];
                }
            }
            None => self.periods_without_command += periods,
        }
        if self.saturated_now {
            self.saturations += periods;
        }
        self.tau_applied = applied;
        let dt = self.period_ns as f64 * 1e-9 / self.substeps as f64;
        for _ in 0..periods * self.substeps as u64 {
            rk4_step(&self.model, &mut self.q, &mut self.qd, &applied, dt);
        }
        self.tick += periods;
        self.mix_state();
    }

    /// Positions now.
    pub fn q(&self) -> &[f64] {
        &self.q[..self.dof]
    }

    /// Velocities now.
    pub fn qd(&self) -> &[f64] {
        &self.qd[..self.dof]
    }

    /// Fingerprint of every state produced so far (tick, q, q̇ bit patterns).
    pub fn trajectory_hash(&self) -> u64 {
        self.fingerprint.value()
    }

    /// The model's dof, for checks.
    pub fn model_dof(&self) -> usize {
        self.model.dof()
    }
}
